//! The Armv7E-M kernels (feature `arm-dsp`): Cortex-M4F and Cortex-M7 with their DSP
//! extension and FPU.
//!
//! **Why assembly.** `core::arch::arm`'s DSP intrinsics (`__smlad`, `__sxtb16`) are not
//! stable Rust, and the int8 loop needs 14 registers at once: four accumulators, the input's
//! two pair words, one tile's four weight words, a scratch register and three pointers.
//! Inline `asm!` cannot name r6, r7 (Thumb's frame pointer) or sp, so the compiler's
//! allocator has 12 at most; a `global_asm!` function saves and uses them all. Both loops are
//! leaf functions under the AAPCS: r0-r3 arguments, r4-r11 and s16-s31 saved.
//!
//! **int8** (`mow_qlayer_s8`): per group of 4 inputs and 4 outputs (16 multiply-adds): one
//! LDRD of the input pairs (expanded once per tick, [`crate::quant::expand_pairs`]), one LDM of
//! the tile's 4 weight words, per output two SXTB16 and two SMLAD: 18 instructions, and the
//! loop's 2 per four groups; up to 16 blocks of 4 outputs a call.
//!
//! **f32** (`mow_block8_f32`): per 4 inputs and 8 outputs (32 multiply-adds): one VLDM of the
//! inputs, per input one VLDM of 8 weights and 8 VMLA (multiply, round, add, round: the
//! host's `acc += w * x`, not a fused multiply-add): 37 instructions and the loop's 2. Each
//! accumulator starts at +0 and adds its products in input order, as the host's does; the
//! host skips zero inputs, which adds nothing (a +0-based sum never becomes -0), so the bits
//! agree.

#![allow(unsafe_code, reason = "the calls into the two assembly loops; see the module doc")]
#![allow(
    clippy::indexing_slicing,
    clippy::arithmetic_side_effects,
    reason = "lengths checked before each call; see the module doc"
)]

#[cfg(not(target_arch = "arm"))]
compile_error!(
    "the `arm-dsp` feature of mow-core is for Armv7E-M cores (Cortex-M4F, Cortex-M7: thumbv7em-none-eabihf)"
);

use crate::nn::F32_BLOCK;
use crate::quant::TILE;

/// One tile of `mow_qlayer_s8`: the input pairs, the 4 weight words, 4 x (2 SXTB16, 2 SMLAD).
macro_rules! tile {
    () => {
        concat!(
            "ldrd r3, lr, [r1], #8\n",
            "ldm r0!, {{r4-r7}}\n",
            "sxtb16 r12, r4\n",
            "smlad r8, r12, r3, r8\n",
            "sxtb16 r4, r4, ror #8\n",
            "smlad r8, r4, lr, r8\n",
            "sxtb16 r12, r5\n",
            "smlad r9, r12, r3, r9\n",
            "sxtb16 r5, r5, ror #8\n",
            "smlad r9, r5, lr, r9\n",
            "sxtb16 r12, r6\n",
            "smlad r10, r12, r3, r10\n",
            "sxtb16 r6, r6, ror #8\n",
            "smlad r10, r6, lr, r10\n",
            "sxtb16 r12, r7\n",
            "smlad r11, r12, r3, r11\n",
            "sxtb16 r7, r7, ror #8\n",
            "smlad r11, r7, lr, r11\n",
        )
    };
}

/// One input of `mow_block8_f32`: 8 weights by VLDM, 8 VMLA with the input register `$x`.
#[rustfmt::skip] // one instruction a line
macro_rules! input8 {
    ($x:literal) => {
        concat!(
            "vldmia r0!, {{s8-s15}}\n",
            "vmla.f32 s16, s8, ", $x, "\n",
            "vmla.f32 s17, s9, ", $x, "\n",
            "vmla.f32 s18, s10, ", $x, "\n",
            "vmla.f32 s19, s11, ", $x, "\n",
            "vmla.f32 s20, s12, ", $x, "\n",
            "vmla.f32 s21, s13, ", $x, "\n",
            "vmla.f32 s22, s14, ", $x, "\n",
            "vmla.f32 s23, s15, ", $x, "\n",
        )
    };
}

core::arch::global_asm!(
    ".syntax unified",
    ".thumb",
    ".arch armv7e-m",
    ".fpu fpv4-sp-d16",
    ".section .text.mow_block8_f32,\"ax\",%progbits",
    ".global mow_block8_f32",
    ".type mow_block8_f32,%function",
    ".p2align 2",
    ".thumb_func",
    // r0: the block's weights (8 per input, 4-byte aligned), r1: inputs (4-byte aligned),
    // r2: input count, r3: 8 accumulators (+0 on entry; the sums on return).
    "mow_block8_f32:",
    "vpush {{s16-s23}}",
    "vldm r3, {{s16-s23}}",
    "lsrs r12, r2, #2",
    "beq 3f",
    "2:",
    "vldmia r1!, {{s0-s3}}",
    input8!("s0"),
    input8!("s1"),
    input8!("s2"),
    input8!("s3"),
    "subs r12, r12, #1",
    "bne 2b",
    "3:",
    "ands r2, r2, #3",
    "beq 5f",
    "4:",
    "vldmia r1!, {{s0}}",
    input8!("s0"),
    "subs r2, r2, #1",
    "bne 4b",
    "5:",
    "vstm r3, {{s16-s23}}",
    "vpop {{s16-s23}}",
    "bx lr",
    ".size mow_block8_f32, . - mow_block8_f32",
);

core::arch::global_asm!(
    ".syntax unified",
    ".thumb",
    ".arch armv7e-m",
    ".section .text.mow_qlayer_s8,\"ax\",%progbits",
    ".global mow_qlayer_s8",
    ".type mow_qlayer_s8,%function",
    ".p2align 2",
    ".thumb_func",
    // r0: tiles (4-byte aligned; the row blocks one after another), r1: the inputs as pairs
    // (4-byte aligned: per group of 4 inputs the words (x0, x2) and (x1, x3) as i16),
    // r2: groups, r3: row blocks (>= 1), [sp]: the accumulators out (4 per row block),
    // [sp, #4]: bytes of tiles to skip after each block's `groups` tiles. The outer loop's
    // state on the stack: [sp] x, [sp, #4] groups, [sp, #8] blocks left, [sp, #12] out,
    // [sp, #16] skip.
    "mow_qlayer_s8:",
    "push {{r4-r11, lr}}",
    "sub sp, sp, #24",
    "ldr r12, [sp, #60]",
    "str r12, [sp, #12]",
    "ldr r12, [sp, #64]",
    "str r12, [sp, #16]",
    "str r1, [sp]",
    "str r2, [sp, #4]",
    "str r3, [sp, #8]",
    "10:",
    "ldr r1, [sp]",
    "ldr r12, [sp, #4]",
    "add r2, r1, r12, lsl #3",
    "mov.w r8, #0",
    "mov.w r9, #0",
    "mov.w r10, #0",
    "mov.w r11, #0",
    // The groups past a multiple of 4 one at a time (their count at [sp, #20]), then four a
    // round.
    "ands r12, r12, #3",
    "beq 11f",
    "str r12, [sp, #20]",
    "14:",
    tile!(),
    "ldr r12, [sp, #20]",
    "subs r12, r12, #1",
    "str r12, [sp, #20]",
    "bne 14b",
    "11:",
    "cmp r1, r2",
    "beq 13f",
    "12:",
    tile!(),
    tile!(),
    tile!(),
    tile!(),
    "cmp r1, r2",
    "bne 12b",
    "13:",
    "ldr r12, [sp, #12]",
    "stm r12!, {{r8-r11}}",
    "str r12, [sp, #12]",
    "ldr r12, [sp, #16]",
    "add r0, r0, r12",
    "ldr r12, [sp, #8]",
    "subs r12, r12, #1",
    "str r12, [sp, #8]",
    "bne 10b",
    "add sp, sp, #24",
    "pop {{r4-r11, pc}}",
    ".size mow_qlayer_s8, . - mow_qlayer_s8",
);

unsafe extern "C" {
    fn mow_block8_f32(w: *const u8, x: *const f32, n: u32, acc: *mut f32);
    fn mow_qlayer_s8(tiles: *const u8, pairs: *const i16, groups: u32, blocks: u32, acc: *mut i32, skip: u32);
}

/// Most row blocks (of 4 outputs) one call of [`qlayer_s8`] takes: its accumulators are on the
/// caller's stack (256 bytes).
pub const QLAYER_BLOCKS: usize = 16;

/// The accumulators of `blocks` (at most [`QLAYER_BLOCKS`]) groups of 4 outputs, over the first
/// `groups` groups of 4 inputs, into `acc` (4 per block): `tiles` holds the blocks' tiles, each
/// block's `tiles_per_block` tiles (16 bytes each) in input order (the slice may start inside
/// the first block and end after the last tile read), and `pairs` the inputs
/// expanded by [`crate::quant::expand_pairs`]. `false` (nothing written) when the lengths or the
/// alignment do not fit; the caller then computes them itself.
#[inline]
pub fn qlayer_s8(
    tiles: &[u8],
    tiles_per_block: usize,
    pairs: &[i16],
    groups: usize,
    blocks: usize,
    acc: &mut [i32; 4 * QLAYER_BLOCKS],
) -> bool {
    // The last byte read: block `blocks - 1`'s tile `groups - 1` (a block's tiles start
    // `tiles_per_block` tiles after the previous block's).
    let fits = groups <= tiles_per_block
        && (1..=QLAYER_BLOCKS).contains(&blocks)
        && tiles_per_block
            .checked_mul(blocks - 1)
            .and_then(|t| t.checked_add(groups))
            .and_then(|t| t.checked_mul(TILE * TILE))
            .is_some_and(|n| n <= tiles.len())
        && groups.checked_mul(TILE).is_some_and(|n| n <= pairs.len())
        && u32::try_from(groups).is_ok();
    if !fits || !(tiles.as_ptr() as usize).is_multiple_of(4) || !(pairs.as_ptr() as usize).is_multiple_of(4) {
        return false;
    }
    let skip = ((tiles_per_block - groups) * TILE * TILE) as u32;
    // SAFETY: the loop reads the first `groups * 16` bytes of each block's
    // `tiles_per_block * 16` in `tiles` (the last of them within the slice, checked above) and,
    // for each block,
    // `groups * 8` bytes of `pairs`, all within the slices and 4-byte aligned as LDM and LDRD
    // need (checked above), and writes `4 * blocks <= acc.len()` accumulators. It saves and
    // restores every callee-saved register it uses and leaves the stack as it found it.
    unsafe { mow_qlayer_s8(tiles.as_ptr(), pairs.as_ptr(), groups as u32, blocks as u32, acc.as_mut_ptr(), skip) };
    true
}

/// One block of 8 outputs of [`crate::nn::dense_blocked`] over the inputs `x`: the 8 sums,
/// each from +0 in input order, through `mow_block8_f32`. `w` is the layer's weights as
/// little-endian bytes and `base` the block's first weight (in f32s); `None` (nothing run)
/// when they or `x` do not fit or are not 4-byte aligned.
#[inline]
pub fn block8_f32(w: &[u8], base: usize, x: &[f32]) -> Option<[f32; F32_BLOCK]> {
    let start = base.checked_mul(4)?;
    let len = x.len().checked_mul(F32_BLOCK * 4)?;
    let w = w.get(start..start.checked_add(len)?)?;
    let n = u32::try_from(x.len()).ok()?;
    if x.is_empty() || !(w.as_ptr() as usize).is_multiple_of(4) || !(x.as_ptr() as usize).is_multiple_of(4) {
        return None;
    }
    let mut acc = [0.0f32; F32_BLOCK];
    // SAFETY: the loop reads `x.len() * 8` weights (the slice `w`, checked above) and
    // `x.len()` inputs, both 4-byte aligned as VLDM needs (checked above), and writes the 8
    // accumulators of `acc`. It saves and restores s16-s23.
    unsafe { mow_block8_f32(w.as_ptr(), x.as_ptr(), n, acc.as_mut_ptr()) };
    Some(acc)
}
