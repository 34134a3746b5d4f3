//! The RV32IMAC kernel (feature `rv32-asm`): cores with the integer multiply of the M extension
//! and no multiply-accumulate, no SIMD (SiFive E31 of the FE310, ESP32-C3/C6, GD32VF103).
//!
//! **int8, input-major** (`mow_qblock16_rv32`, formats 2 and 3): 16 outputs of a layer at a
//! time, one accumulator register each, over every input: per input one byte load of the input,
//! a skip when it is 0 (a ReLU unit that did not fire adds nothing), per output one byte load of
//! the weight (at an immediate offset: the 16 weights of an input are contiguous), one multiply
//! and one add; then the weight pointer advances a row. 53 instructions for 16 multiply-adds
//! (3.31 a MAC) where the compiler's blocks of 10 outputs took 3.6: without a multiply-accumulate
//! a product costs a load, a multiply and an add, so 3 a MAC is the floor of this layout.
//!
//! **Why assembly.** 16 accumulators, two scratch registers, the input and four pointers are 23
//! live values; the compiler's allocator spills at 16 accumulators (its best were blocks of 10:
//! `crate::quant`'s `MID_BLOCK`). A leaf `global_asm!` function under the RISC-V calling
//! convention (a0-a4 arguments, s0-s11 saved) keeps them all in registers.
//!
//! The sums are the portable loop's integers (integer addition in any order), so the outputs
//! are the host's bit for bit.

#![allow(unsafe_code, reason = "the call into the assembly loop; see the module doc")]
#![allow(
    clippy::indexing_slicing,
    clippy::arithmetic_side_effects,
    reason = "lengths checked before each call; see the module doc"
)]

#[cfg(not(target_arch = "riscv32"))]
compile_error!(
    "the `rv32-asm` feature of mow-core is for RV32 cores with the M extension (riscv32imac-unknown-none-elf)"
);

/// Outputs a call of the kernel computes.
pub const QBLOCK: usize = 16;

/// One output of the block: the weight byte at `$k` past the row pointer, times the input, into
/// the accumulator `$acc` (two scratch registers alternate, so neighbouring outputs do not wait
/// on each other's load).
macro_rules! mac {
    ($k:literal, $acc:literal, $t:literal) => {
        concat!("lb ", $t, ", ", $k, "(a0)\n", "mul ", $t, ", ", $t, ", t1\n", "add ", $acc, ", ", $acc, ", ", $t, "\n")
    };
}

core::arch::global_asm!(
    // A module-level block does not inherit the crate's target features: the M extension is
    // named here (the caller's build has it: riscv32imac).
    ".option push",
    ".option arch, +m",
    ".section .text.mow_qblock16_rv32,\"ax\",@progbits",
    ".globl mow_qblock16_rv32",
    ".p2align 2",
    ".type mow_qblock16_rv32,@function",
    // a0: the block's weights at input 0 (output r0), a1: the row stride (the layer's outputs),
    // a2: the inputs, a3: their count (> 0), a4: the 16 accumulators out.
    "mow_qblock16_rv32:",
    "addi sp, sp, -48",
    "sw s0, 0(sp)",
    "sw s1, 4(sp)",
    "sw s2, 8(sp)",
    "sw s3, 12(sp)",
    "sw s4, 16(sp)",
    "sw s5, 20(sp)",
    "sw s6, 24(sp)",
    "sw s7, 28(sp)",
    "sw s8, 32(sp)",
    "sw s9, 36(sp)",
    "sw s10, 40(sp)",
    "sw s11, 44(sp)",
    "li s0, 0",
    "li s1, 0",
    "li s2, 0",
    "li s3, 0",
    "li s4, 0",
    "li s5, 0",
    "li s6, 0",
    "li s7, 0",
    "li s8, 0",
    "li s9, 0",
    "li s10, 0",
    "li s11, 0",
    "li t3, 0",
    "li t4, 0",
    "li t5, 0",
    "li t6, 0",
    "add t2, a2, a3",
    "1:",
    "lb t1, 0(a2)",
    "addi a2, a2, 1",
    "beqz t1, 2f",
    mac!("0", "s0", "t0"),
    mac!("1", "s1", "a5"),
    mac!("2", "s2", "t0"),
    mac!("3", "s3", "a5"),
    mac!("4", "s4", "t0"),
    mac!("5", "s5", "a5"),
    mac!("6", "s6", "t0"),
    mac!("7", "s7", "a5"),
    mac!("8", "s8", "t0"),
    mac!("9", "s9", "a5"),
    mac!("10", "s10", "t0"),
    mac!("11", "s11", "a5"),
    mac!("12", "t3", "t0"),
    mac!("13", "t4", "a5"),
    mac!("14", "t5", "t0"),
    mac!("15", "t6", "a5"),
    "2:",
    "add a0, a0, a1",
    "bne a2, t2, 1b",
    "sw s0, 0(a4)",
    "sw s1, 4(a4)",
    "sw s2, 8(a4)",
    "sw s3, 12(a4)",
    "sw s4, 16(a4)",
    "sw s5, 20(a4)",
    "sw s6, 24(a4)",
    "sw s7, 28(a4)",
    "sw s8, 32(a4)",
    "sw s9, 36(a4)",
    "sw s10, 40(a4)",
    "sw s11, 44(a4)",
    "sw t3, 48(a4)",
    "sw t4, 52(a4)",
    "sw t5, 56(a4)",
    "sw t6, 60(a4)",
    "lw s0, 0(sp)",
    "lw s1, 4(sp)",
    "lw s2, 8(sp)",
    "lw s3, 12(sp)",
    "lw s4, 16(sp)",
    "lw s5, 20(sp)",
    "lw s6, 24(sp)",
    "lw s7, 28(sp)",
    "lw s8, 32(sp)",
    "lw s9, 36(sp)",
    "lw s10, 40(sp)",
    "lw s11, 44(sp)",
    "addi sp, sp, 48",
    "ret",
    ".size mow_qblock16_rv32, . - mow_qblock16_rv32",
    ".option pop",
);

unsafe extern "C" {
    fn mow_qblock16_rv32(w: *const u8, stride: usize, x: *const i8, n: usize, acc: *mut i32);
}

/// Outputs `r0..r0 + 16` of an input-major int8 layer of `rows` outputs over the inputs `x`
/// (weights `w`, `x.len() x rows` bytes): `acc[k] = sum_i w[i * rows + r0 + k] * x[i]`. `None`
/// (nothing run) when the lengths do not fit.
#[inline]
pub fn qblock16(w: &[u8], rows: usize, r0: usize, x: &[i8]) -> Option<[i32; QBLOCK]> {
    let fits = r0.checked_add(QBLOCK).is_some_and(|end| end <= rows)
        && x.len().checked_mul(rows).is_some_and(|need| need <= w.len());
    if x.is_empty() || !fits {
        return None;
    }
    let mut acc = [0i32; QBLOCK];
    // SAFETY: the loop reads `w[i * rows + r0 + k]` for i < x.len(), k < 16, all below
    // `x.len() * rows <= w.len()` since `r0 + 16 <= rows`; `x[i]` for i < x.len(); and writes
    // the 16 words of `acc`. It saves every callee-saved register it uses (s0-s11).
    unsafe { mow_qblock16_rv32(w.as_ptr().add(r0), rows, x.as_ptr(), x.len(), acc.as_mut_ptr()) };
    Some(acc)
}
