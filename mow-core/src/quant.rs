//! Integer-only int8 inference: the arithmetic of format v2's `Int8` networks.
//!
//! The scheme is TFLite's full-integer one, symmetric (every zero point is 0):
//!
//! - **Input.** The normalised observation `x` (f32) becomes `q = clamp(round(x / s_x), -127, 127)`
//!   with the network's input scale `s_x` ([`quantize_input`]). This is the only float step
//!   before the output layer.
//! - **Dense layer.** Weights are int8 with one scale per output channel; the bias is int32 in
//!   the accumulator's scale. `acc_o = bias_o + sum_i w_io * q_i` in int32 ([`qdense`]).
//! - **Hidden layer, ReLU.** `acc_o` is requantised to the next layer's int8 input by the real
//!   factor `M_o = s_in * s_w,o / s_out`, stored as an int32 multiplier `m_o` and a right shift
//!   `n_o` (`M_o = m_o / 2^n_o`): `clamp((acc_o * m_o + 2^(n_o - 1)) >> n_o, 0, 127)` in 64-bit
//!   integers ([`requantize_relu`]); the clamp at 0 is the ReLU. No floating point.
//! - **Output layer.** `acc_o` times the per-output f32 `out_scale_o = s_in * s_w,o` is the
//!   network's output in real units (the actor's mean, a critic's value).
//!
//! Integer sums do not depend on their order, so any loop order gives the same bits: the
//! trainer's reference, this crate and a controller agree exactly. The accumulator cannot
//! overflow: the blob loader bounds `|bias| <= 2^30` and a layer's inputs to `u16`, so
//! `|acc| <= 2^30 + 65535 * 127 * 127 < 2^31`.
//!
//! **Indexing and arithmetic.** As in [`crate::nn`]: the crate denies `indexing_slicing` and
//! `arithmetic_side_effects`, this module allows them, because every length it indexes was
//! checked once by the decoder against the layer shapes and the integer bounds above keep the
//! accumulator and the requantisation in range.
#![allow(
    clippy::indexing_slicing,
    clippy::arithmetic_side_effects,
    reason = "shapes and integer ranges checked once by the decoder; see the module doc"
)]

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Largest magnitude of an int8 value in this scheme (symmetric: -128 is never produced).
pub const Q_MAX: i32 = 127;
/// Largest `|bias|` a blob may carry (keeps the int32 accumulator from overflowing).
pub const BIAS_LIMIT: i32 = 1 << 30;
/// The right shift `n` of a requantisation multiplier is in `1..=MAX_SHIFT`.
pub const MAX_SHIFT: u8 = 62;

/// Bytes read as `i8`s, in place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct I8s<'a>(pub &'a [u8]);

impl<'a> I8s<'a> {
    pub fn len(&self) -> usize {
        self.0.len()
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// Element `i` (callers guarantee `i < len()`).
    #[inline]
    pub fn at(&self, i: usize) -> i8 {
        self.0[i] as i8
    }
    pub fn iter(&self) -> impl Iterator<Item = i8> + 'a {
        self.0.iter().map(|&b| b as i8)
    }
    pub fn bytes(&self) -> &'a [u8] {
        self.0
    }
}

/// `i32`s stored as little-endian bytes (4 per value), read in place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LeI32s<'a>(&'a [u8]);

impl<'a> LeI32s<'a> {
    /// No values.
    pub const EMPTY: LeI32s<'static> = LeI32s(&[]);
    /// `None` unless `bytes.len()` is a multiple of 4.
    pub fn new(bytes: &'a [u8]) -> Option<Self> {
        if bytes.len().is_multiple_of(4) { Some(LeI32s(bytes)) } else { None }
    }
    pub fn len(&self) -> usize {
        self.0.len() / 4
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    /// Element `i` (callers guarantee `i < len()`).
    #[inline]
    pub fn at(&self, i: usize) -> i32 {
        let b = &self.0[4 * i..4 * i + 4];
        i32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
    pub fn iter(&self) -> impl Iterator<Item = i32> + 'a {
        self.0.chunks_exact(4).map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
    }
    pub fn bytes(&self) -> &'a [u8] {
        self.0
    }
}

impl Serialize for I8s<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(self.0)
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for I8s<'a> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(I8s(<&'de [u8]>::deserialize(d)?))
    }
}

impl Serialize for LeI32s<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(self.0)
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for LeI32s<'a> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let bytes: &'de [u8] = <&'de [u8]>::deserialize(d)?;
        LeI32s::new(bytes).ok_or_else(|| serde::de::Error::custom("int32 array length is not a multiple of 4"))
    }
}

/// `clamp(round(x / scale), -127, 127)`, rounding half away from zero. `scale > 0` (checked at
/// load); a NaN becomes 0 (callers refuse non-finite observations first).
#[inline]
pub fn quantize_input(x: f32, scale: f32) -> i8 {
    round_clamp(x / scale)
}

/// `clamp(round(q), -127, 127)`, rounding half away from zero (libm's `roundf`), a NaN 0:
/// without `roundf`'s bit manipulation. A `q` at or beyond +-127.5 rounds to +-128 or further
/// and clamps to +-127, so it is replaced by +-127 first; what is left is below 127.5 in
/// magnitude, where the truncation `t = q as i32` (one conversion on an FPU) is exact, `q - t`
/// is exact too (Sterbenz's lemma for `|q| >= 1`, and `t = 0` below), and the fraction decides
/// the rounding exactly, into -127..=127 with no clamp after. Equal to `roundf` then the clamp
/// on every f32 (`cargo run --release -p mow-core --example quantizer_exhaustive` checks all
/// 2^32).
#[inline]
pub fn round_clamp(q: f32) -> i8 {
    let q = if q >= 127.5 {
        127.0
    } else if q <= -127.5 {
        -127.0
    } else {
        q
    };
    let t = q as i32; // toward zero; NaN: 0
    let f = q - t as f32;
    let r = if f >= 0.5 {
        t + 1
    } else if f <= -0.5 {
        t - 1
    } else {
        t
    };
    r as i8
}

/// The rounding of [`round_clamp`] as libm's `roundf` and comparisons do it (the reference it
/// is checked against).
pub fn round_clamp_reference(q: f32) -> i8 {
    let r = libm::roundf(q);
    let c = if r > Q_MAX as f32 {
        Q_MAX as f32
    } else if r < -(Q_MAX as f32) {
        -(Q_MAX as f32)
    } else {
        r
    };
    c as i8
}

/// The bits of +infinity: the largest non-negative non-NaN f32 bit pattern.
const INF_BITS: u32 = 0x7f80_0000;

/// [`quantize_input`] for one scale, as 127 thresholds instead of a division: `steps[k - 1]`
/// holds the bits of the smallest non-negative f32 `a` with `quantize_input(a, scale) >= k`.
/// `quantize_input(a, scale)` is non-decreasing in `a` (the quotient is correctly rounded,
/// the rounding and the clamp are monotone), and non-negative floats order as their bits, so
/// the number of thresholds at or below `|x|`'s bits, with `x`'s sign, is the same integer
/// bit for bit (the quotient, the rounding and the clamp are all odd in `x`). On a core
/// without an FPU that is a 7-step integer search in place of a soft-float division, a
/// rounding, two comparisons and a conversion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputQuantizer {
    /// The bits of the scale the steps are for (0: none; a valid scale is > 0).
    scale_bits: u32,
    steps: [u32; Q_MAX as usize],
}

impl InputQuantizer {
    /// A quantiser for no scale ([`InputQuantizer::is_for`] is false for every valid scale).
    pub const NONE: InputQuantizer = InputQuantizer { scale_bits: 0, steps: [INF_BITS; Q_MAX as usize] };

    /// The thresholds of `scale` (finite and > 0; else [`InputQuantizer::NONE`]), found by
    /// bisection over the bit patterns next to `(k - 0.5) * scale`: about a thousand
    /// evaluations of [`quantize_input`] in all.
    pub fn new(scale: f32) -> Self {
        if !(scale.is_finite() && scale > 0.0) {
            return Self::NONE;
        }
        let reaches = |bits: u32, k: i8| quantize_input(f32::from_bits(bits), scale) >= k;
        let mut steps = [INF_BITS; Q_MAX as usize];
        for (i, step) in steps.iter_mut().enumerate() {
            let k = i as i8 + 1;
            // An upper end that reaches k (infinity always does: inf / scale = inf -> 127).
            let mut hi = ((k as f32 - 0.5) * scale).to_bits().min(INF_BITS);
            let mut d = 1u32;
            while !reaches(hi, k) {
                hi = hi.saturating_add(d).min(INF_BITS);
                d = d.saturating_mul(2);
            }
            // A lower end that does not (0 never does: it quantises to 0).
            let mut lo = hi;
            d = 1;
            while lo > 0 && reaches(lo, k) {
                lo = lo.saturating_sub(d);
                d = d.saturating_mul(2);
            }
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if reaches(mid, k) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            *step = hi;
        }
        InputQuantizer { scale_bits: scale.to_bits(), steps }
    }

    /// Whether these are the thresholds of `scale`.
    #[inline]
    pub fn is_for(&self, scale: f32) -> bool {
        self.scale_bits != 0 && self.scale_bits == scale.to_bits()
    }

    /// `quantize_input(x, scale)`, bit for bit, for every `x` (NaN included: 0).
    #[inline]
    pub fn quantize(&self, x: f32) -> i8 {
        let bits = x.to_bits();
        let mag = bits & 0x7fff_ffff;
        if mag > INF_BITS {
            return 0;
        }
        let q = self.steps.partition_point(|&t| t <= mag) as i8;
        if bits >> 31 == 1 { -q } else { q }
    }
}

/// `clamp((acc * multiplier + 2^(shift - 1)) >> shift, 0, 127)` in 64-bit integers: the
/// accumulator requantised by `multiplier / 2^shift`, rounded half up, then ReLU and int8
/// saturation. `shift` outside `1..=62` is clamped into it (the loader refuses such blobs).
#[inline]
pub fn requantize_relu(acc: i32, multiplier: i32, shift: u8) -> i8 {
    let n = shift.clamp(1, MAX_SHIFT) as u32;
    let p = acc as i64 * multiplier as i64;
    if n >= 33 {
        // On 32-bit words: `2^(n-1)` has a zero low word, so adding it carries nothing out of
        // the low word, and floor division by 2^32 then by 2^(n-32) is floor division by 2^n.
        // `|p| <= 2^62` keeps the high word within +-2^30 and the sum below 2^31.
        let hi = (p >> 32) as i32;
        return ((hi + (1 << (n - 33))) >> (n - 32)).clamp(0, Q_MAX) as i8;
    }
    ((p + (1i64 << (n - 1))) >> n).clamp(0, Q_MAX as i64) as i8
}

/// [`requantize_relu`] in 64-bit integers throughout (the reference it is checked against).
pub fn requantize_relu_reference(acc: i32, multiplier: i32, shift: u8) -> i8 {
    let n = shift.clamp(1, MAX_SHIFT) as u32;
    let p = acc as i64 * multiplier as i64 + (1i64 << (n - 1));
    (p >> n).clamp(0, Q_MAX as i64) as i8
}

/// The int32 accumulators of one dense layer: `acc_o = bias_o + sum_i w[i * rows + o] * x_i`
/// (weights input-major, as f32 layers), handed to `out(o, acc_o)` for every output in order.
/// Inputs equal to 0 (every ReLU-clipped unit) are skipped: an exact shortcut for integers.
/// Callers guarantee `w.len() == x.len() * rows` and `b.len() == rows`.
#[inline]
pub fn qdense<F: FnMut(usize, i32)>(w: I8s, b: LeI32s, x: &[i8], rows: usize, out: F) {
    qdense_blocks(w, b, x, rows, out, crate::nn::WIDE_BLOCKS, MID_BLOCK)
}

/// [`qdense`]'s block width on 32-bit cores, below the hosts' 32: 16 on Arm (its `smlabb`
/// multiply-accumulates need no register for the product); 10 on RV32, whose 31 integer
/// registers hold 10 accumulators with 10 weights in flight, where 16 accumulators spill
/// (measured on the Humanoid int8 demo policy, monitor every tick: median 641,218
/// instructions a tick with 10, 785,715 with 16; 8 took more than 16).
const MID_BLOCK: usize = if cfg!(target_arch = "riscv32") { 10 } else { 16 };

/// [`qdense`] over the inputs `x` followed by `tail` (`w` has `x.len() + tail.len()` rows): a
/// conditioned network's first layer (observation, then preference). Integer sums do not
/// depend on their order, so the tail's products join each output's accumulator after
/// [`qdense`]'s blocks, leaving those untouched.
#[inline]
pub fn qdense_tail<F: FnMut(usize, i32)>(w: I8s, b: LeI32s, x: &[i8], tail: &[i8], rows: usize, mut out: F) {
    if tail.is_empty() {
        return qdense(w, b, x, rows, out);
    }
    let n = x.len();
    qdense(w, b, x, rows, |o, acc| {
        let mut t = 0i32;
        for (j, &q) in tail.iter().enumerate() {
            t += w.0.get((n + j) * rows + o).map_or(0, |&v| v as i8 as i32) * q as i32;
        }
        out(o, acc + t)
    })
}

/// [`qdense`] with its block sizes chosen by `wide` and `mid` (constants per target; the tests
/// run every choice, since the integers must not depend on it).
/// 32 accumulators fit the registers of x86-64 and AArch64 vector units; on 32-bit Arm and
/// RISC-V they spill to the stack on every multiply-add, so blocks of 16 run there.
#[inline(always)]
fn qdense_blocks<F: FnMut(usize, i32)>(w: I8s, b: LeI32s, x: &[i8], rows: usize, mut out: F, wide: bool, mid: usize) {
    let mut r0 = 0;
    while wide && r0 + 32 <= rows {
        let (mut a0, mut a1, mut a2, mut a3) = ([0i32; 8], [0i32; 8], [0i32; 8], [0i32; 8]);
        for (row, &xi) in w.0.chunks_exact(rows.max(1)).zip(x) {
            if xi == 0 {
                continue;
            }
            let xi = xi as i32;
            let Ok(ws) = <[u8; 32]>::try_from(&row[r0..r0 + 32]) else { continue };
            for k in 0..8 {
                a0[k] += (ws[k] as i8 as i32) * xi;
                a1[k] += (ws[8 + k] as i8 as i32) * xi;
                a2[k] += (ws[16 + k] as i8 as i32) * xi;
                a3[k] += (ws[24 + k] as i8 as i32) * xi;
            }
        }
        for (c, a) in [a0, a1, a2, a3].iter().enumerate() {
            for (k, v) in a.iter().enumerate() {
                let o = r0 + 8 * c + k;
                out(o, v + b.at(o));
            }
        }
        r0 += 32;
    }
    // RV32 with its kernel: blocks of 16 in registers.
    #[cfg(feature = "rv32-asm")]
    while r0 + crate::kernels::riscv::QBLOCK <= rows {
        let Some(acc) = crate::kernels::riscv::qblock16(w.0, rows, r0, x) else { break };
        for (k, a) in acc.iter().enumerate() {
            out(r0 + k, a + b.at(r0 + k));
        }
        r0 += crate::kernels::riscv::QBLOCK;
    }
    // Between the wide blocks (hosts) and the blocks of 8: blocks of `mid`.
    while !wide && mid == 16 && r0 + 16 <= rows {
        qblock::<16, F>(w, b, x, rows, r0, &mut out);
        r0 += 16;
    }
    while !wide && mid == 10 && r0 + 10 <= rows {
        qblock::<10, F>(w, b, x, rows, r0, &mut out);
        r0 += 10;
    }
    while r0 + 8 <= rows {
        qblock::<8, F>(w, b, x, rows, r0, &mut out);
        r0 += 8;
    }
    while r0 < rows {
        let mut acc = 0i32;
        for (row, &xi) in w.0.chunks_exact(rows.max(1)).zip(x) {
            acc += (row[r0] as i8 as i32) * (xi as i32);
        }
        out(r0, acc + b.at(r0));
        r0 += 1;
    }
}

/// Outputs `r0..r0 + N` of [`qdense`]: `N` accumulators, one pass over the inputs.
#[inline(always)]
fn qblock<const N: usize, F: FnMut(usize, i32)>(w: I8s, b: LeI32s, x: &[i8], rows: usize, r0: usize, out: &mut F) {
    let mut acc = [0i32; N];
    for (row, &xi) in w.0.chunks_exact(rows.max(1)).zip(x) {
        if xi == 0 {
            continue;
        }
        let xi = xi as i32;
        let Ok(ws) = <[u8; N]>::try_from(&row[r0..r0 + N]) else { continue };
        for k in 0..N {
            acc[k] += (ws[k] as i8 as i32) * xi;
        }
    }
    for (k, a) in acc.iter().enumerate() {
        out(r0 + k, a + b.at(r0 + k));
    }
}

/// Outputs and inputs of one tile of a [`crate::nn::Layout::Blocked`] int8 layer.
pub const TILE: usize = 4;

/// Bytes of a [`crate::nn::Layout::Blocked`] int8 layer: whole tiles of 4 outputs x 4 inputs
/// (`None` past `usize`).
pub fn tiled_len(inputs: usize, outputs: usize) -> Option<usize> {
    outputs.div_ceil(TILE).checked_mul(inputs.div_ceil(TILE))?.checked_mul(TILE * TILE)
}

/// Where the weight from input `i` to output `o` sits in a [`crate::nn::Layout::Blocked`] int8
/// layer of `inputs` inputs: tile `(o / 4, i / 4)` (tiles of one group of 4 outputs
/// contiguous, in input order), in it row `o % 4`'s 4 bytes, in them input `i % 4`. One word
/// holds 4 consecutive inputs' weights of one output: what a dual 16-bit multiply-accumulate
/// (Arm's SMLAD, after SXTB16) consumes.
#[inline]
pub fn tiled_index(inputs: usize, i: usize, o: usize) -> usize {
    ((o / TILE) * inputs.div_ceil(TILE) + i / TILE) * TILE * TILE + (o % TILE) * TILE + i % TILE
}

/// Whether this build has a kernel that reads the inputs of a [`crate::nn::Layout::Blocked`]
/// layer as pairs ([`expand_pairs`]): the Armv7E-M one (feature `arm-dsp`). Callers that keep
/// one quantised input for several networks expand it once.
pub const PAIR_KERNEL: bool = cfg!(feature = "arm-dsp");

/// `x`'s whole groups of 4 inputs as the pair kernel reads them: per group `x0, x2, x1, x3` as
/// i16, i.e. the words `(x0, x2)` and `(x1, x3)` of signed halves that SMLAD multiplies with a
/// weight word's SXTB16 halves. `pairs` needs `4 * (x.len() / 4)` entries (the rest of `x`, and
/// of `pairs`, is left alone).
pub fn expand_pairs(x: &[i8], pairs: &mut [i16]) {
    for (g, p) in x.chunks_exact(TILE).zip(pairs.chunks_exact_mut(TILE)) {
        p[0] = g[0] as i16;
        p[1] = g[2] as i16;
        p[2] = g[1] as i16;
        p[3] = g[3] as i16;
    }
}

/// [`expand_pairs`] of `x` followed by `tail`, as one input of `n = x.len() + tail.len()`
/// entries: its groups of 4, the last one completed with zeros (`pairs` needs `4 * ceil(n /
/// 4)` entries for all of them; it gets as many whole groups as it holds). The zeros meet the
/// zero weights that pad a layer's last tile column, so the kernel can take the last group
/// whole.
pub fn expand_pairs_chain(x: &[i8], tail: &[i8], pairs: &mut [i16]) {
    // The whole groups of `x` as `expand_pairs` does them; the groups from there on input by
    // input.
    expand_pairs(x, pairs);
    let at = |i: usize| if i < x.len() { x[i] } else { tail.get(i - x.len()).copied().unwrap_or(0) } as i16;
    let groups = (x.len() + tail.len()).div_ceil(TILE);
    let from = x.len() / TILE;
    for (g, p) in pairs.chunks_exact_mut(TILE).enumerate().take(groups).skip(from) {
        let i = g * TILE;
        p[0] = at(i);
        p[1] = at(i + 2);
        p[2] = at(i + 1);
        p[3] = at(i + 3);
    }
}

/// [`qdense_tail`] with `w` in [`crate::nn::Layout::Blocked`] order. Integer sums do not depend
/// on their order: the same accumulators as the input-major layer. Callers guarantee
/// `w.len() == tiled_len(x.len() + tail.len(), rows)` and `b.len() == rows`. `pairs` is `x`
/// expanded by [`expand_pairs`] (or `x` and `tail` by [`expand_pairs_chain`]) for the pair
/// kernel, or empty (a build with the kernel then expands `x` itself when it has at most 64
/// entries, a hidden layer's). `out(o0, acc)` takes
/// each block of 4 outputs `o0..o0 + 4`, bias added (entries past `rows` are padding).
#[inline(always)]
pub fn qdense_tiled<F: FnMut(usize, [i32; TILE])>(
    w: I8s,
    b: LeI32s,
    x: &[i8],
    pairs: &[i16],
    tail: &[i8],
    rows: usize,
    mut out: F,
) {
    let n = x.len() + tail.len();
    let per_block = n.div_ceil(TILE) * TILE * TILE;
    let blocks = rows.div_ceil(TILE);
    #[cfg(not(feature = "arm-dsp"))]
    let _ = pairs; // read by the kernel's build only
    #[allow(unused_mut, reason = "only the kernel's build advances it")]
    let mut r = 0;
    #[cfg(feature = "arm-dsp")]
    {
        // `pairs` holds `x` and the tail, the last group completed with zeros
        // ([`expand_pairs_chain`]), or `x` alone.
        let (all, full) = (n.div_ceil(TILE), x.len() / TILE);
        if all > 0 && pairs.len() >= all * TILE {
            r = kernel_blocks(w, b, x, pairs, all, tail, rows, &mut out);
        } else if full > 0 && pairs.len() >= full * TILE {
            r = kernel_blocks(w, b, x, pairs, full, tail, rows, &mut out);
        } else if full > 0 && x.len() <= 64 {
            // A hidden layer's inputs, expanded here (the first layer's are, once a tick, by
            // the caller).
            let mut local = [0i16; 64];
            expand_pairs(x, &mut local[..full * TILE]);
            r = kernel_blocks(w, b, x, &local, full, tail, rows, &mut out);
        }
    }
    // Every other core (and an unaligned blob): whole groups of `x` a tile at a time, then the
    // rest input by input.
    let full = x.len() / TILE;
    while r < blocks {
        let tiles = &w.0[r * per_block..(r + 1) * per_block];
        let mut a = [0i32; TILE];
        for (t, xs) in tiles.chunks_exact(TILE * TILE).zip(x.chunks_exact(TILE)) {
            let (Ok(t), Ok(xs)) = (<&[u8; TILE * TILE]>::try_from(t), <&[i8; TILE]>::try_from(xs)) else { continue };
            let xs = xs.map(i32::from);
            for (k, acc) in a.iter_mut().enumerate() {
                *acc += (t[4 * k] as i8 as i32) * xs[0]
                    + (t[4 * k + 1] as i8 as i32) * xs[1]
                    + (t[4 * k + 2] as i8 as i32) * xs[2]
                    + (t[4 * k + 3] as i8 as i32) * xs[3];
            }
        }
        add_rest(tiles, x, tail, full * TILE, &mut a);
        out(r * TILE, add_bias(a, b, r * TILE, rows));
        r += 1;
    }
}

/// The blocks of 4 outputs of [`qdense_tiled`] through the Armv7E-M kernel over the first
/// `full` groups of the inputs (`x` then `tail`, as `pairs` holds them), as many blocks as it
/// takes (all of them, or none when the lengths or the alignment do not fit); returns how many.
#[cfg(feature = "arm-dsp")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kernel_blocks<F: FnMut(usize, [i32; TILE])>(
    w: I8s,
    b: LeI32s,
    x: &[i8],
    pairs: &[i16],
    full: usize,
    tail: &[i8],
    rows: usize,
    out: &mut F,
) -> usize {
    use crate::kernels::arm::{QLAYER_BLOCKS, qlayer_s8};
    let n = x.len() + tail.len();
    let per_block = n.div_ceil(TILE) * TILE * TILE;
    let (blocks, groups) = (rows.div_ceil(TILE), n.div_ceil(TILE));
    let mut acc = [0i32; 4 * QLAYER_BLOCKS];
    let mut r = 0;
    while r < blocks {
        let nb = (blocks - r).min(QLAYER_BLOCKS);
        if !qlayer_s8(&w.0[r * per_block..(r + nb) * per_block], groups, pairs, full, nb, &mut acc) {
            break;
        }
        for k in 0..nb {
            let mut a = [acc[4 * k], acc[4 * k + 1], acc[4 * k + 2], acc[4 * k + 3]];
            if full * TILE < n {
                add_rest(&w.0[(r + k) * per_block..(r + k + 1) * per_block], x, tail, full * TILE, &mut a);
            }
            out((r + k) * TILE, add_bias(a, b, (r + k) * TILE, rows));
        }
        r += nb;
    }
    r
}

/// `acc` plus the biases of outputs `o0..o0 + 4` (those below `rows`).
#[inline(always)]
fn add_bias(mut acc: [i32; TILE], b: LeI32s, o0: usize, rows: usize) -> [i32; TILE] {
    if let Some(w) = b.bytes().get(4 * o0..4 * o0 + 16) {
        for (k, a) in acc.iter_mut().enumerate() {
            *a += i32::from_le_bytes([w[4 * k], w[4 * k + 1], w[4 * k + 2], w[4 * k + 3]]);
        }
    } else {
        for (k, a) in acc.iter_mut().enumerate().take(rows.saturating_sub(o0)) {
            *a += b.at(o0 + k);
        }
    }
    acc
}

/// A hidden layer's accumulators `accs` (one per output) requantised into `cur`.
#[inline(always)]
fn requantize_layer(l: &QLayerRef<'_>, accs: &[i32], cur: &mut [i8]) {
    let n = accs.len();
    if let (Some(m), Some(s), Some(c)) = (l.multiplier.bytes().get(..4 * n), l.shift.bytes().get(..n), cur.get_mut(..n))
    {
        for (((c, &a), m), &s) in c.iter_mut().zip(accs).zip(m.chunks_exact(4)).zip(s) {
            *c = requantize_relu(a, i32::from_le_bytes([m[0], m[1], m[2], m[3]]), s);
        }
    }
}

/// A hidden layer's block of 4 outputs `o0..` requantised into `cur` (those below its length).
#[inline(always)]
fn requantize_block(l: &QLayerRef<'_>, o0: usize, acc: [i32; TILE], cur: &mut [i8]) {
    let m = l.multiplier.bytes().get(4 * o0..4 * o0 + 16);
    let s = l.shift.bytes().get(o0..o0 + TILE);
    if let (Some(m), Some(s), Some(c)) = (m, s, cur.get_mut(o0..o0 + TILE)) {
        for k in 0..TILE {
            let mk = i32::from_le_bytes([m[4 * k], m[4 * k + 1], m[4 * k + 2], m[4 * k + 3]]);
            c[k] = requantize_relu(acc[k], mk, s[k]);
        }
        return;
    }
    for (k, &a) in acc.iter().enumerate() {
        let o = o0 + k;
        if o < l.outputs && o < cur.len() {
            cur[o] = requantize_relu(a, l.multiplier.at(o), l.shift.at(o) as u8);
        }
    }
}

/// One layer of an int8 network in its layout: a hidden layer's outputs requantised into `cur`,
/// the last layer's in real units into `out`.
#[inline(always)]
fn run_layer(l: &QLayerRef<'_>, x: &[i8], pairs: &[i16], tail: &[i8], last: bool, cur: &mut [i8], out: &mut [f32]) {
    match l.layout {
        crate::nn::Layout::InputMajor => run_input_major(l, x, tail, last, cur, out),
        crate::nn::Layout::Blocked => run_blocked(l, x, pairs, tail, last, cur, out),
    }
}

/// [`run_layer`] of an input-major layer (formats 2 and 3). Each layout has a function of its
/// own, never inlined into the other's: one function holding both loops allocated the
/// registers of the input-major blocks worse on the Cortex-M4F (the Humanoid int8 demo policy
/// took 691k instructions a tick instead of 537k).
#[inline(never)]
fn run_input_major(l: &QLayerRef<'_>, x: &[i8], tail: &[i8], last: bool, cur: &mut [i8], out: &mut [f32]) {
    use crate::nn::F32Source;
    if last {
        qdense_tail(l.weight, l.bias, x, tail, l.outputs, |o, acc| out[o] = acc as f32 * l.out_scale.at(o))
    } else {
        qdense_tail(l.weight, l.bias, x, tail, l.outputs, |o, acc| {
            cur[o] = requantize_relu(acc, l.multiplier.at(o), l.shift.at(o) as u8)
        })
    }
}

/// [`run_layer`] of a [`crate::nn::Layout::Blocked`] layer (format 4).
#[inline(never)]
fn run_blocked(l: &QLayerRef<'_>, x: &[i8], pairs: &[i16], tail: &[i8], last: bool, cur: &mut [i8], out: &mut [f32]) {
    use crate::nn::F32Source;
    if last && l.outputs == 1 && tail.is_empty() {
        // A critic's value: one output, whose weights are the first row of each tile. A dot
        // product over them (the same integers as the tile loops, which would compute three
        // rows of padding besides, and on the Cortex-M4F expand the inputs first).
        let mut acc = 0i32;
        for (t, xs) in l.weight.0.chunks_exact(TILE * TILE).zip(x.chunks(TILE)) {
            for (&wv, &xv) in t.iter().zip(xs) {
                acc += (wv as i8 as i32) * (xv as i32);
            }
        }
        out[0] = (acc + l.bias.at(0)) as f32 * l.out_scale.at(0);
    } else if last {
        qdense_tiled(l.weight, l.bias, x, pairs, tail, l.outputs, |o0, acc| {
            for (k, &a) in acc.iter().enumerate() {
                if o0 + k < l.outputs {
                    out[o0 + k] = a as f32 * l.out_scale.at(o0 + k);
                }
            }
        })
    } else if l.outputs <= 64 {
        // The accumulators of a layer of up to 64 outputs first, then one tight loop over
        // them (the multipliers, shifts and outputs checked once for the whole layer).
        let mut accs = [0i32; 64];
        qdense_tiled(l.weight, l.bias, x, pairs, tail, l.outputs, |o0, acc| {
            if let Some(d) = accs.get_mut(o0..o0 + TILE) {
                d.copy_from_slice(&acc);
            } else {
                for (k, &a) in acc.iter().enumerate() {
                    if let Some(d) = accs.get_mut(o0 + k) {
                        *d = a;
                    }
                }
            }
        });
        requantize_layer(l, &accs[..l.outputs.min(64)], cur);
    } else {
        qdense_tiled(l.weight, l.bias, x, pairs, tail, l.outputs, |o0, acc| requantize_block(l, o0, acc, cur))
    }
}

/// One block's accumulators `acc` plus the products of inputs `from..` of `x` then `tail`
/// (`tiles`: the block's tiles).
#[inline]
fn add_rest(tiles: &[u8], x: &[i8], tail: &[i8], from: usize, acc: &mut [i32; TILE]) {
    for i in from..x.len() + tail.len() {
        let xi = if i < x.len() { x[i] } else { tail[i - x.len()] };
        if xi == 0 {
            continue;
        }
        let at = (i / TILE) * TILE * TILE + i % TILE;
        for (k, a) in acc.iter_mut().enumerate() {
            *a += (tiles[at + k * TILE] as i8 as i32) * xi as i32;
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct QLayerRef<'w> {
    pub inputs: usize,
    pub outputs: usize,
    pub weight: I8s<'w>,
    pub bias: LeI32s<'w>,
    pub multiplier: LeI32s<'w>,
    pub shift: I8s<'w>,
    pub out_scale: crate::nn::LeF32s<'w>,
    pub layout: crate::nn::Layout,
}

/// Runs an int8 MLP (hidden layers ReLU) on the normalised observation `x`: quantises it into
/// `qx` with `input_scale`, ping-pongs the hidden activations through `a` and `b` (each at least
/// as wide as the widest hidden layer) and writes the output layer's real values into `out`
/// (its width). Callers guarantee the shapes chain (the blob loader checks them once).
pub fn qmlp_forward(
    layers: &[QLayerRef<'_>],
    input_scale: f32,
    x: &[f32],
    qx: &mut [i8],
    a: &mut [i8],
    b: &mut [i8],
    out: &mut [f32],
) {
    quantize_inputs(x, input_scale, qx);
    qmlp_forward_quantized(layers, qx, &[], a, b, out)
}

/// `qx[i] = quantize_input(x[i], scale)`: the first step of [`qmlp_forward`], apart so that
/// networks of one policy that share an input scale quantise the observation once.
pub fn quantize_inputs(x: &[f32], scale: f32, qx: &mut [i8]) {
    for (q, &v) in qx.iter_mut().zip(x) {
        *q = quantize_input(v, scale);
    }
}

/// [`qmlp_forward`] on an input already quantised ([`quantize_inputs`]) into `qx`; `pairs`
/// is `qx` expanded for the pair kernel ([`expand_pairs`], [`PAIR_KERNEL`]) or empty.
pub fn qmlp_forward_quantized(
    layers: &[QLayerRef<'_>],
    qx: &[i8],
    pairs: &[i16],
    a: &mut [i8],
    b: &mut [i8],
    out: &mut [f32],
) {
    let last = layers.len() - 1;
    let (mut cur, mut next): (&mut [i8], &mut [i8]) = (a, b);
    for (li, l) in layers.iter().enumerate() {
        let (input, p): (&[i8], &[i16]) = if li == 0 { (&qx[..l.inputs], pairs) } else { (&next[..l.inputs], &[]) };
        run_layer(l, input, p, &[], li == last, cur, out);
        if li != last {
            core::mem::swap(&mut cur, &mut next);
        }
    }
}

/// [`qmlp_forward_quantized`] on `qx` followed by `qtail` (a conditioned network: the
/// preference quantised with the same scale), with the first layer through [`qdense_tail`].
/// Apart from the plain form, and never inlined, so that the controller's hot path stays as
/// it was.
#[inline(never)]
pub fn qmlp_forward_quantized_tail(
    layers: &[QLayerRef<'_>],
    qx: &[i8],
    pairs: &[i16],
    qtail: &[i8],
    a: &mut [i8],
    b: &mut [i8],
    out: &mut [f32],
) {
    let last = layers.len() - 1;
    let (mut cur, mut next): (&mut [i8], &mut [i8]) = (a, b);
    for (li, l) in layers.iter().enumerate() {
        let (input, p, tail): (&[i8], &[i16], &[i8]) =
            if li == 0 { (qx, pairs, qtail) } else { (&next[..l.inputs], &[], &[]) };
        run_layer(l, input, p, tail, li == last, cur, out);
        if li != last {
            core::mem::swap(&mut cur, &mut next);
        }
    }
}

/// The `(multiplier, shift)` with `multiplier / 2^shift` closest to `m` (`m >= 0`, finite):
/// `multiplier` in `[2^30, 2^31)` when `m` allows it, `shift` in `1..=62`. Used by the exporter.
pub fn multiplier_of(m: f64) -> (i32, u8) {
    if !(m.is_finite() && m > 0.0) {
        return (0, 1);
    }
    // m = f * 2^e with f in [0.5, 1): multiplier = f * 2^31, shift = 31 - e.
    let mut e = libm::floor(libm::log2(m)) as i32 + 1;
    let mut f = m / libm::exp2(e as f64);
    if f >= 1.0 {
        f /= 2.0;
        e += 1;
    }
    if f < 0.5 {
        f *= 2.0;
        e -= 1;
    }
    let mut mult = libm::round(f * (1u64 << 31) as f64) as i64;
    if mult == 1i64 << 31 {
        mult /= 2;
        e += 1;
    }
    let shift = 31 - e;
    if shift < 1 {
        // m >= 2^30: saturate (never needed by real layers).
        return (i32::MAX, 1);
    }
    if shift > MAX_SHIFT as i32 {
        // m below 2^-31: keep the largest shift and a smaller multiplier.
        let extra = shift - MAX_SHIFT as i32;
        let m2 = if extra >= 63 { 0 } else { mult >> extra };
        return (m2 as i32, MAX_SHIFT);
    }
    (mult as i32, shift as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The in-place readers: bytes as i8s (two's complement) and as little-endian i32s.
    #[test]
    fn byte_readers_read_their_values_in_place() {
        let bytes = [0x7f, 0x80, 0xff, 0x01];
        let q = I8s(&bytes);
        assert_eq!((q.len(), q.is_empty(), q.at(0), q.at(1), q.at(2), q.at(3)), (4, false, 127, -128, -1, 1));
        assert!(q.iter().eq([127i8, -128, -1, 1]));
        assert_eq!(q.bytes(), &bytes);
        assert!(I8s(&[]).is_empty());
        let le = [0x01, 0x00, 0x00, 0x00, 0xfe, 0xff, 0xff, 0xff, 0x00, 0x00, 0x00, 0x40];
        let v = LeI32s::new(&le).unwrap();
        assert_eq!((v.len(), v.is_empty(), v.at(0), v.at(1), v.at(2)), (3, false, 1, -2, 1 << 30));
        assert!(v.iter().eq([1, -2, 1 << 30]));
        assert_eq!(v.bytes(), &le);
        assert!(LeI32s::EMPTY.is_empty());
        assert_eq!(LeI32s::EMPTY.len(), 0);
        assert_eq!(LeI32s::new(&le[..5]), None);
    }

    #[test]
    fn input_quantisation_rounds_half_away_and_saturates() {
        assert_eq!(quantize_input(0.0, 0.1), 0);
        assert_eq!(quantize_input(0.25, 0.1), 3); // 2.5 -> 3
        assert_eq!(quantize_input(-0.25, 0.1), -3);
        assert_eq!(quantize_input(0.04, 0.1), 0);
        assert_eq!(quantize_input(100.0, 0.1), 127);
        assert_eq!(quantize_input(-100.0, 0.1), -127);
        assert_eq!(quantize_input(f32::NAN, 0.1), 0);
    }

    #[test]
    fn requantisation_matches_real_arithmetic() {
        // M = 0.3: 1000 * 0.3 = 300 -> 127 (saturated); 100 * 0.3 = 30; -5 -> 0 (ReLU).
        let (m, n) = multiplier_of(0.3);
        assert!((m as f64 / 2f64.powi(n as i32) - 0.3).abs() < 1e-9);
        assert!((1 << 30..i32::MAX).contains(&m));
        assert_eq!(requantize_relu(1000, m, n), 127);
        assert_eq!(requantize_relu(100, m, n), 30);
        assert_eq!(requantize_relu(-5, m, n), 0);
        assert_eq!(requantize_relu(4, m, n), 1); // 1.2
        // Half up, with exactly representable factors: 4 * 0.375 = 1.5 -> 2; 6 * 0.25 = 1.5 -> 2.
        let (m, n) = multiplier_of(0.375);
        assert_eq!(m as i64 * 8, 3i64 << n);
        assert_eq!(requantize_relu(4, m, n), 2);
        assert_eq!(requantize_relu(3, m, n), 1); // 1.125
        let (m, n) = multiplier_of(0.25);
        assert_eq!(requantize_relu(6, m, n), 2);
        assert_eq!(requantize_relu(5, m, n), 1); // 1.25
        // Extreme accumulators do not overflow.
        assert_eq!(requantize_relu(i32::MAX, i32::MAX, 1), 127);
        assert_eq!(requantize_relu(i32::MIN, i32::MAX, 1), 0);
        for &x in &[1e-12, 1e-6, 0.001, 0.5, 0.999, 1.0, 7.5, 1e3] {
            let (m, n) = multiplier_of(x);
            let back = m as f64 / 2f64.powi(n as i32);
            assert!((back - x).abs() <= x * 1e-6 + 2f64.powi(-62), "{x}: {m} >> {n} = {back}");
        }
    }

    #[test]
    fn dense_accumulates_bias_plus_products() {
        // 3 inputs, 2 outputs, input-major: w(i, o) = w[i * 2 + o].
        let w = [1i8, -2, 3, 4, -5, 6].map(|v| v as u8);
        let b = [10i32, -20].iter().flat_map(|v| v.to_le_bytes()).collect::<heapless::Vec<u8, 8>>();
        let x = [2i8, 0, -1];
        let mut got = [0i32; 2];
        qdense(I8s(&w), LeI32s::new(&b).unwrap(), &x, 2, |o, a| got[o] = a);
        // o0: 10 + 1*2 + 3*0 + (-5)*(-1) = 17; o1: -20 + (-2)*2 + 4*0 + 6*(-1) = -30.
        assert_eq!(got, [17, -30]);
    }

    /// Every block choice gives every output the naive sum, zero inputs included.
    #[test]
    fn dense_blocks_agree_with_the_naive_sum() {
        for (rows, cols) in [(1, 5), (8, 3), (16, 9), (17, 4), (33, 7), (40, 2), (64, 11)] {
            let w: heapless::Vec<u8, 704> =
                (0..rows * cols).map(|i| ((i * 53 % 255) as i32 - 127) as i8 as u8).collect();
            let b: heapless::Vec<u8, 256> = (0..rows as i32).flat_map(|o| (o * 1000 - 7000).to_le_bytes()).collect();
            let x: heapless::Vec<i8, 11> =
                (0..cols).map(|i| if i % 3 == 1 { 0 } else { (i as i32 * 41 % 255 - 127) as i8 }).collect();
            for (wide, mid) in [(true, 16), (false, 16), (false, 10)] {
                let mut got = [0i32; 64];
                qdense_blocks(I8s(&w), LeI32s::new(&b).unwrap(), &x, rows, |o, a| got[o] = a, wide, mid);
                // Split in two anywhere (observation, then preference): the same integers.
                let (c, mut split) = (cols / 2, [0i32; 64]);
                qdense_tail(I8s(&w), LeI32s::new(&b).unwrap(), &x[..c], &x[c..], rows, |o, a| split[o] = a);
                assert_eq!(got[..rows], split[..rows], "{rows}x{cols} split at {c}");
                for (o, g) in got.iter().enumerate().take(rows) {
                    let want = (o as i32 * 1000 - 7000)
                        + (0..cols).map(|i| w[i * rows + o] as i8 as i32 * x[i] as i32).sum::<i32>();
                    assert_eq!(*g, want, "{rows}x{cols} output {o} wide {wide}");
                }
            }
        }
    }

    /// The thresholds give `quantize_input`'s integer at and around every step, at random
    /// bit patterns of both signs, and at the special values, for scales from tiny to huge.
    /// (`examples/quantizer_exhaustive` checks every non-negative f32 for a few scales.)
    #[test]
    fn the_threshold_quantizer_equals_the_division() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state as u32
        };
        for scale in [10.0 / 127.0, 0.05, 1e-3, 1.0, 3.0, 1e-38, 1e-44, 2.5e36, f32::MAX, 0.078_740_16] {
            let q = InputQuantizer::new(scale);
            assert!(q.is_for(scale) && !q.is_for(scale * 2.0));
            for w in q.steps.windows(2) {
                assert!(w[0] <= w[1]);
            }
            let check = |x: f32| {
                assert_eq!(q.quantize(x), quantize_input(x, scale), "x {x:e} ({:#x}) scale {scale:e}", x.to_bits())
            };
            for &t in &q.steps {
                for d in 0..5u32 {
                    for b in [t.saturating_sub(d), t.saturating_add(d).min(INF_BITS)] {
                        check(f32::from_bits(b));
                        check(-f32::from_bits(b));
                    }
                }
            }
            for _ in 0..200_000 {
                check(f32::from_bits(next()));
            }
            for x in [
                0.0,
                -0.0,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::NAN,
                -f32::NAN,
                f32::MIN_POSITIVE,
                f32::MAX,
                f32::MIN,
            ] {
                check(x);
            }
        }
        assert!(!InputQuantizer::new(0.0).is_for(0.0));
        assert_eq!(InputQuantizer::new(f32::NAN), InputQuantizer::NONE);
    }

    /// The word-wise requantisation equals the 64-bit one: every shift, the accumulators and
    /// multipliers at their extremes, and a million pseudo-random triples.
    #[test]
    fn requantisation_on_words_equals_the_64_bit_formula() {
        let edges = [0, 1, -1, 2, -2, 127, -127, 1 << 30, -(1 << 30), i32::MAX, i32::MIN, 12345, -98765];
        for n in 0..=70u8 {
            for &a in &edges {
                for &m in &edges {
                    assert_eq!(requantize_relu(a, m, n), requantize_relu_reference(a, m, n), "{a} {m} {n}");
                }
            }
        }
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        for _ in 0..1_000_000 {
            let r = next();
            let (a, m, n) = (r as i32 >> (r >> 59), (r >> 32) as i32 >> ((r >> 27) & 31), ((r >> 20) % 64) as u8);
            assert_eq!(requantize_relu(a, m, n), requantize_relu_reference(a, m, n), "{a} {m} {n}");
        }
    }

    /// `round_clamp` equals `roundf` and the clamp around every integer and half-integer in
    /// range and beyond, at the neighbouring floats, for both signs, infinities and NaN (the
    /// example `quantizer_exhaustive` checks every f32).
    #[test]
    fn rounding_without_roundf_equals_roundf() {
        let mut xs =
            [f32::INFINITY, f32::NEG_INFINITY, f32::NAN, f32::MAX, f32::MIN_POSITIVE, 1e-45, 0.0, 3e38].to_vec();
        for k in -300..=300 {
            let c = k as f32 * 0.5;
            let mut lo = c;
            let mut hi = c;
            for _ in 0..4 {
                lo = f32::from_bits(lo.to_bits().wrapping_sub(1));
                hi = f32::from_bits(hi.to_bits().wrapping_add(1));
                xs.extend([lo, hi]);
            }
            xs.push(c);
        }
        for x in xs {
            for v in [x, -x] {
                assert_eq!(round_clamp(v), round_clamp_reference(v), "{v:e}");
            }
        }
    }

    fn le_i32<const N: usize>(v: &[i32]) -> heapless::Vec<u8, N> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    fn le_f32<const N: usize>(v: &[f32]) -> heapless::Vec<u8, N> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    /// A 3 -> 2 (ReLU) -> 2 int8 network worked out by hand, through `qmlp_forward`, and the
    /// same network with its input split into an observation and a tail (a conditioned
    /// network's preference) through `qmlp_forward_quantized_tail`.
    #[test]
    fn an_int8_mlp_by_hand_and_with_its_input_split_into_a_tail() {
        // Input-major weights: w(i, o) = w[i * outputs + o].
        let w0 = [1i8, -1, 2, 0, -1, 3].map(|v| v as u8);
        let w1 = [1i8, 2, -3, 1].map(|v| v as u8);
        let (b0, b1) = (le_i32::<8>(&[10, 4]), le_i32::<8>(&[5, -3]));
        let (m, n) = multiplier_of(0.5);
        let (mult, shift) = (le_i32::<8>(&[m, m]), [n, n]);
        let scale = le_f32::<8>(&[0.1, 0.2]);
        let none = le_f32::<8>(&[]);
        let layers = [
            QLayerRef {
                inputs: 3,
                outputs: 2,
                weight: I8s(&w0),
                bias: LeI32s::new(&b0).unwrap(),
                multiplier: LeI32s::new(&mult).unwrap(),
                shift: I8s(&shift),
                out_scale: crate::nn::LeF32s::new(&none).unwrap(),
                layout: crate::nn::Layout::InputMajor,
            },
            QLayerRef {
                inputs: 2,
                outputs: 2,
                weight: I8s(&w1),
                bias: LeI32s::new(&b1).unwrap(),
                multiplier: LeI32s::EMPTY,
                shift: I8s(&[]),
                out_scale: crate::nn::LeF32s::new(&scale).unwrap(),
                layout: crate::nn::Layout::InputMajor,
            },
        ];
        // x / 0.1 = [3, -2, 1]. Hidden: 10 + 3 - 4 - 1 = 8 and 4 - 3 + 0 + 3 = 4, times 0.5:
        // [4, 2]. Output: 5 + 4 - 6 = 3 and -3 + 8 + 2 = 7, times [0.1, 0.2].
        let want = [3.0f32 * 0.1, 7.0f32 * 0.2];
        let (mut qx, mut a, mut b, mut out) = ([0i8; 3], [0i8; 2], [0i8; 2], [0f32; 2]);
        qmlp_forward(&layers, 0.1, &[0.3, -0.2, 0.1], &mut qx, &mut a, &mut b, &mut out);
        assert_eq!(qx, [3, -2, 1]);
        assert_eq!(out, want);
        let mut out2 = [0f32; 2];
        qmlp_forward_quantized(&layers, &qx, &[], &mut a, &mut b, &mut out2);
        assert_eq!(out2, want);
        for split in [1, 2, 3] {
            let (mut a, mut b, mut out3) = ([9i8; 2], [9i8; 2], [0f32; 2]);
            qmlp_forward_quantized_tail(&layers, &qx[..split], &[], &qx[split..], &mut a, &mut b, &mut out3);
            assert_eq!(out3, want, "observation of {split} inputs");
        }
    }

    /// `multiplier_of` at its edges: not a positive finite number; the saturation at 2^30 and
    /// above; the largest shift below 2^-31; a mantissa that rounds up to 2^31; values just
    /// below a power of two, where `log2` may round up. Every result is in range.
    #[test]
    fn the_multiplier_at_its_edges() {
        for x in [0.0, -0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(multiplier_of(x), (0, 1), "{x}");
        }
        assert_eq!(multiplier_of(2f64.powi(30)), (i32::MAX, 1));
        assert_eq!(multiplier_of(2f64.powi(31)), (i32::MAX, 1));
        // Shift 1, the smallest kept: 1.5 * 2^29 = 0.75 * 2^31 / 2^1.
        assert_eq!(multiplier_of(1.5 * 2f64.powi(29)), (3 << 29, 1));
        // A mantissa of 1 - 2^-40 rounds to 2^31: halved, one shift less.
        assert_eq!(multiplier_of(1.0 - 2f64.powi(-40)), (1 << 30, 30));
        // Below 2^-31 the shift stays 62 and the multiplier shrinks; 0 far below.
        assert_eq!(multiplier_of(2f64.powi(-33)), (1 << 29, MAX_SHIFT));
        assert_eq!(multiplier_of(2f64.powi(-32)), (1 << 30, MAX_SHIFT));
        assert_eq!(multiplier_of(1e-300).0, 0);
        let below = |x: f64| f64::from_bits(x.to_bits() - 1);
        let mut xs = [0f64; 24];
        for (k, x) in xs.iter_mut().enumerate() {
            *x = below(2f64.powi(k as i32 - 12));
        }
        for &x in xs.iter().chain(&[0.3, 1.0, 0.999, 1e-9, 12345.678]) {
            let (m, n) = multiplier_of(x);
            assert!((1..=MAX_SHIFT).contains(&n), "{x}: shift {n}");
            assert!((1 << 30..=i32::MAX).contains(&m), "{x}: multiplier {m}");
            let back = m as f64 / 2f64.powi(n as i32);
            assert!((back - x).abs() <= x * 1e-9, "{x}: {m} >> {n} = {back}");
        }
    }
}
