//! mow controller firmware for an RV32IMAC core (integer multiply, atomics, compressed; no
//! FPU), linked to the memory map of its crate's `memory.x`: QEMU's `virt` board in a stated
//! microcontroller map (4 MiB flash, 64 KiB RAM; crate `riscv-virt-rv32imac`), or the FE310-G002
//! of the HiFive1 Rev B on QEMU's `sifive_e` (16 KiB of RAM; crate `sifive-fe310`, which builds
//! this file).
//!
//! Boots the policy blob embedded at build time (`MOW_FIRMWARE_BLOB`, in flash through
//! `include_bytes!`) into `firmware_sim::core::ControlLoop` in static RAM, then serves the
//! processor-in-the-loop protocol (`firmware_sim::pil`) over semihosting. The int8 path is
//! integer-only between input and output layer; the normaliser and the input/output scaling are
//! f32 in software (compiler-builtins' soft float, IEEE-exact), so the actions equal the
//! host's bit for bit.
//!
//! - `minstret`: the tick's retired instructions (exact under `qemu -icount`).
//! - Stack painting: the free RAM between the end of .bss and the stack pointer is filled with
//!   a pattern at reset; the deepest word overwritten is the stack's high-water mark.
#![no_std]
#![no_main]

use core::ptr::addr_of;

unsafe extern "C" {
    static __estack: u32;
    static _stack_start: u32;
}

include!("../../semihosting_link.rs");
include!("../../stack_paint.rs");
include!("../../firmware_main.rs");

/// The RISC-V semihosting trap: `ebreak` between the two marker instructions (uncompressed,
/// in one aligned block), operation in a0, argument block in a1.
fn semihost(op: u32, args: &[u32]) -> i32 {
    let r: i32;
    // SAFETY: QEMU's semihosting reads `args` (valid for the call) and writes a0.
    unsafe {
        core::arch::asm!(
            ".option push",
            ".option norvc",
            ".balign 16",
            "slli x0, x0, 0x1f",
            "ebreak",
            "srai x0, x0, 7",
            ".option pop",
            inout("a0") op as i32 => r,
            in("a1") args.as_ptr(),
            options(nostack)
        )
    };
    r
}

struct Rv32imac;

fn stack_bounds() -> (usize, usize) {
    // Linker symbols of riscv-rt's link.x; only their addresses are used.
    (addr_of!(__estack) as usize, addr_of!(_stack_start) as usize)
}

fn sp() -> usize {
    let sp: usize;
    // SAFETY: reads the stack pointer register.
    unsafe { core::arch::asm!("mv {0}, sp", out(reg) sp) };
    sp
}

impl Board for Rv32imac {
    fn counter(&mut self) -> u32 {
        let n: u32;
        // SAFETY: reads the retired-instruction counter (low 32 bits).
        unsafe { core::arch::asm!("csrr {0}, minstret", out(reg) n) };
        n
    }
    fn stack(&self) -> (u32, u32) {
        stack_usage()
    }
}

#[riscv_rt::entry]
fn main() -> ! {
    paint_stack();
    let mut board = Rv32imac;
    boot_and_serve(&mut board)
}

/// Waits for an interrupt (none is enabled: the core idles).
fn idle() {
    // SAFETY: `wfi` only waits.
    unsafe { core::arch::asm!("wfi") };
}
