//! The MLP forward pass shared by the trainer's evaluation and the controller runtime.
//!
//! One generic function does the arithmetic, whatever holds the weights: `&[f32]` in the
//! trainer, little-endian bytes read in place from a blob in `mow-policy`. The order of every
//! addition is fixed (each output sums its products in input order, then adds its bias), so
//! both sides produce the same bits. No FMA is used: `a * b + c` rounds twice on every
//! IEEE-754 target, which keeps results identical across targets with and without FMA units.
//!
//! **Indexing and arithmetic.** The crate denies `indexing_slicing` and
//! `arithmetic_side_effects`; this module allows both. Its kernels index weight rows and
//! scratch slices whose lengths the blob decoder has checked once against the layer shapes
//! (`weight.len() == inputs * outputs`, computed without overflow; every width at most the
//! caller's scratch, which `mow-policy` checks at load), and every index is below those lengths
//! by the loop that produces it. Checked forms would sit in the inner loops of every tick
//! (not measured: left as they are); `mow-policy/tests/fuzz_loader.rs` runs these paths on
//! every blob the decoder accepts.
#![allow(
    clippy::indexing_slicing,
    clippy::arithmetic_side_effects,
    reason = "shapes checked once by the decoder; see the module doc"
)]

/// Activation of the hidden layers (the output layer is linear).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
// The names are config.json's and checkpoint.json's (`"relu"`); postcard, the blob's encoding,
// writes the variant's index and never the name.
#[serde(rename_all = "lowercase")]
pub enum Activation {
    Relu,
    Tanh,
}

impl Activation {
    #[inline]
    pub fn apply(self, x: f32) -> f32 {
        match self {
            Activation::Relu => {
                if x > 0.0 {
                    x
                } else {
                    0.0
                }
            }
            Activation::Tanh => libm::tanhf(x),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Activation::Relu => "relu",
            Activation::Tanh => "tanh",
        }
    }
}

/// Read access to a row-major array of `f32`s, however stored.
pub trait F32Source {
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Element `i`. Callers guarantee `i < len()`.
    fn at(&self, i: usize) -> f32;
    /// Elements `i..i + N`. Callers guarantee `i + N <= len()`.
    fn at_n<const N: usize>(&self, i: usize) -> [f32; N];
    /// Calls `f(x_i, row_i)` for consecutive rows of `width` elements paired with `x`, in
    /// order (as many as the shorter has). One slice per row, so reads inside a row are
    /// checked against a length the compiler knows for the whole loop.
    fn zip_rows(&self, width: usize, x: &[f32], f: impl FnMut(f32, &Self));
    /// The values as little-endian bytes, where they are stored so (a blob's arrays), for a
    /// core's kernel to read in place; `None` otherwise.
    fn le_bytes(&self) -> Option<&[u8]> {
        None
    }
}

impl F32Source for [f32] {
    #[inline]
    fn len(&self) -> usize {
        <[f32]>::len(self)
    }
    #[inline]
    fn at(&self, i: usize) -> f32 {
        self[i]
    }
    #[inline]
    fn at_n<const N: usize>(&self, i: usize) -> [f32; N] {
        let s = &self[i..i + N];
        core::array::from_fn(|k| s[k])
    }
    #[inline]
    fn zip_rows(&self, width: usize, x: &[f32], mut f: impl FnMut(f32, &Self)) {
        for (row, &xi) in self.chunks_exact(width.max(1)).zip(x) {
            f(xi, row);
        }
    }
}

/// `f32`s stored as little-endian bytes (4 per value), read in place: no copy, no alignment
/// requirement, so weights can stay in flash.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LeF32s<'a>(&'a [u8]);

impl<'a> LeF32s<'a> {
    /// No values.
    pub const EMPTY: LeF32s<'static> = LeF32s(&[]);
    /// `None` unless `bytes.len()` is a multiple of 4.
    pub fn new(bytes: &'a [u8]) -> Option<Self> {
        if bytes.len().is_multiple_of(4) { Some(LeF32s(bytes)) } else { None }
    }
    pub fn bytes(&self) -> &'a [u8] {
        self.0
    }
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        self.0.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
    }
}

impl F32Source for LeF32s<'_> {
    #[inline]
    fn len(&self) -> usize {
        self.0.len() / 4
    }
    fn le_bytes(&self) -> Option<&[u8]> {
        Some(self.0)
    }
    #[inline]
    fn at(&self, i: usize) -> f32 {
        let b = &self.0[4 * i..4 * i + 4];
        f32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
    #[inline]
    fn at_n<const N: usize>(&self, i: usize) -> [f32; N] {
        let b = &self.0[4 * i..4 * (i + N)];
        core::array::from_fn(|k| f32::from_le_bytes([b[4 * k], b[4 * k + 1], b[4 * k + 2], b[4 * k + 3]]))
    }
    #[inline]
    fn zip_rows(&self, width: usize, x: &[f32], mut f: impl FnMut(f32, &Self)) {
        for (row, &xi) in self.0.chunks_exact(4 * width.max(1)).zip(x) {
            f(xi, &LeF32s(row));
        }
    }
}

/// `y = act(W x + b)`, with `W` stored **input-major**: `wt[i * y.len() + o]` is the weight
/// from input `i` to output `o` (so the weights of one input are contiguous). Callers guarantee
/// `wt.len() == x.len() * y.len()` and `b.len() == y.len()` (the blob loader checks it once).
///
/// Every output is computed the same way: `acc = 0`, then `acc += w_io * x_i` for `i` in input
/// order, then `acc + b_o`, then the activation. Outputs are independent, so the loop runs over
/// blocks of outputs as SIMD lanes without changing any output's arithmetic: the result is the
/// same bits at every block size and vector width.
pub fn dense<W: F32Source + ?Sized, B: F32Source + ?Sized>(
    wt: &W,
    b: &B,
    x: &[f32],
    y: &mut [f32],
    act: Option<Activation>,
) {
    dense_blocks(wt, b, x, y, act, WIDE_BLOCKS)
}

/// [`dense`] over the inputs `x` followed by `tail` (`wt` has `x.len() + tail.len()` rows),
/// in the same order of additions as one slice, so the same bits: a preference-conditioned
/// network's first layer reads the normalised observation and the preference from two
/// buffers this way. The observation's part runs through [`dense`]'s blocks (bias 0, no
/// activation: `acc + 0` is `acc`, since an accumulator that starts at +0 is never -0), then
/// each output adds the tail's products in order, its bias and the activation.
pub fn dense_tail<W: F32Source + ?Sized, B: F32Source + ?Sized>(
    wt: &W,
    b: &B,
    x: &[f32],
    tail: &[f32],
    y: &mut [f32],
    act: Option<Activation>,
) {
    if tail.is_empty() {
        return dense(wt, b, x, y, act);
    }
    let rows = y.len();
    dense_blocks(wt, &Zeros, x, y, None, WIDE_BLOCKS);
    let n = x.len();
    for (o, yo) in y.iter_mut().enumerate() {
        let mut acc = *yo;
        for (j, &tj) in tail.iter().enumerate() {
            acc += wt.at((n + j) * rows + o) * tj;
        }
        *yo = finish(acc, b.at(o), act);
    }
}

/// A bias of zeros (the first pass of [`dense_tail`]).
struct Zeros;

impl F32Source for Zeros {
    fn len(&self) -> usize {
        usize::MAX
    }
    fn at(&self, _: usize) -> f32 {
        0.0
    }
    fn at_n<const N: usize>(&self, _: usize) -> [f32; N] {
        [0.0; N]
    }
    fn zip_rows(&self, _: usize, _: &[f32], _: impl FnMut(f32, &Self)) {}
}

/// [`dense`] with its block sizes chosen by `wide` (a constant on every target; the tests run
/// both choices, since the result must be the same bits).
#[inline(always)]
fn dense_blocks<W: F32Source + ?Sized, B: F32Source + ?Sized>(
    wt: &W,
    b: &B,
    x: &[f32],
    y: &mut [f32],
    act: Option<Activation>,
    wide: bool,
) {
    let rows = y.len();
    let mut r0 = 0;
    // 32 accumulators need 32 vector lanes' worth of registers: x86-64 and AArch64 have them;
    // a Cortex-M4F's FPU has 32 single registers in all, so there 32 accumulators spill to the
    // stack on every multiply-add and 16-output blocks are the widest that stay in registers
    // (16 accumulators, the input, one weight: the same bits).
    while wide && r0 + 32 <= rows {
        // Four separate 8-lane accumulators stay in vector registers.
        let (mut a0, mut a1, mut a2, mut a3) = ([0.0f32; 8], [0.0f32; 8], [0.0f32; 8], [0.0f32; 8]);
        wt.zip_rows(rows, x, |xi, row| {
            // A zero input (every ReLU-clipped unit) adds nothing: skipping it gives the same
            // bits, since a sum that starts at +0 never becomes -0 by adding +-0 products.
            if xi == 0.0 {
                return;
            }
            // One read of the 32 weights (one bounds check), then the four lane blocks.
            let w: [f32; 32] = row.at_n(r0);
            for k in 0..8 {
                a0[k] += w[k] * xi;
                a1[k] += w[8 + k] * xi;
                a2[k] += w[16 + k] * xi;
                a3[k] += w[24 + k] * xi;
            }
        });
        for (c, a) in [a0, a1, a2, a3].iter().enumerate() {
            for (k, v) in a.iter().enumerate() {
                y[r0 + 8 * c + k] = finish(*v, b.at(r0 + 8 * c + k), act);
            }
        }
        r0 += 32;
    }
    while !wide && r0 + 16 <= rows {
        block::<16, W, B>(wt, b, x, y, act, r0);
        r0 += 16;
    }
    while r0 + 8 <= rows {
        block::<8, W, B>(wt, b, x, y, act, r0);
        r0 += 8;
    }
    while r0 < rows {
        let mut acc = 0.0f32;
        wt.zip_rows(rows, x, |xi, row| acc += row.at(r0) * xi);
        y[r0] = finish(acc, b.at(r0), act);
        r0 += 1;
    }
}

/// Outputs `r0..r0 + N` of [`dense`]: `N` accumulators, one pass over the inputs.
#[inline(always)]
fn block<const N: usize, W: F32Source + ?Sized, B: F32Source + ?Sized>(
    wt: &W,
    b: &B,
    x: &[f32],
    y: &mut [f32],
    act: Option<Activation>,
    r0: usize,
) {
    let mut acc = [0.0f32; N];
    let rows = y.len();
    wt.zip_rows(rows, x, |xi, row| {
        if xi == 0.0 {
            return; // as above: the same bits
        }
        let w: [f32; N] = row.at_n(r0);
        for k in 0..N {
            acc[k] += w[k] * xi;
        }
    });
    for (k, a) in acc.iter().enumerate() {
        y[r0 + k] = finish(*a, b.at(r0 + k), act);
    }
}

/// [`dense_tail`] in either layout: one layer. Never inlined, as the int8 layers' functions,
/// so that a trace of the firmware shows each layer as one call (the per-layer breakdown of
/// `firmware-sim run --target`); a call a layer costs nothing measurable.
#[inline(never)]
fn dense_as<W: F32Source + ?Sized, B: F32Source + ?Sized>(
    layout: Layout,
    wt: &W,
    b: &B,
    x: &[f32],
    tail: &[f32],
    y: &mut [f32],
    act: Option<Activation>,
) {
    match layout {
        Layout::InputMajor if tail.is_empty() => dense(wt, b, x, y, act),
        Layout::InputMajor => dense_tail(wt, b, x, tail, y, act),
        Layout::Blocked => dense_blocked(wt, b, x, tail, y, act),
    }
}

/// [`dense_tail`] with `wt` in [`Layout::Blocked`] order: each output's arithmetic is the
/// same (`acc = 0`, `acc += w_io * x_i` over `x` then `tail` in order, `+ b_o`, activation), so
/// the bits equal the input-major layer's. Callers guarantee `wt.len() ==
/// blocked_len(x.len() + tail.len(), y.len())` and `b.len() == y.len()`.
pub fn dense_blocked<W: F32Source + ?Sized, B: F32Source + ?Sized>(
    wt: &W,
    b: &B,
    x: &[f32],
    tail: &[f32],
    y: &mut [f32],
    act: Option<Activation>,
) {
    let n = x.len() + tail.len();
    for (blk, ys) in y.chunks_mut(F32_BLOCK).enumerate() {
        let base = blk * n * F32_BLOCK;
        // The block's sums over `x` through the core's kernel where it has one (weights read
        // in place, 4-byte aligned), else here; then the tail's, in order.
        #[cfg(feature = "arm-dsp")]
        let kernel = wt.le_bytes().and_then(|w| crate::kernels::arm::block8_f32(w, base, x));
        #[cfg(not(feature = "arm-dsp"))]
        let kernel: Option<[f32; F32_BLOCK]> = None;
        let (mut acc, from) = match kernel {
            Some(acc) => (acc, x.len()),
            None => ([0.0f32; F32_BLOCK], 0),
        };
        for (i, &xi) in x.iter().chain(tail).enumerate().skip(from) {
            if xi == 0.0 {
                continue; // the same bits, as in `dense`
            }
            let w: [f32; F32_BLOCK] = wt.at_n(base + i * F32_BLOCK);
            for k in 0..F32_BLOCK {
                acc[k] += w[k] * xi;
            }
        }
        for (k, yo) in ys.iter_mut().enumerate() {
            *yo = finish(acc[k], b.at(blk * F32_BLOCK + k), act);
        }
    }
}

/// Whether [`dense`] uses its 32-output blocks (everywhere but 32-bit Arm and RISC-V, whose
/// register files hold 16 accumulators but not 32).
pub(crate) const WIDE_BLOCKS: bool = !cfg!(any(target_arch = "arm", target_arch = "riscv32"));

#[inline]
fn finish(acc: f32, bias: f32, act: Option<Activation>) -> f32 {
    let v = acc + bias;
    match act {
        Some(f) => f.apply(v),
        None => v,
    }
}

/// How a layer's weights are ordered (the blob's format version decides: 1-3 input-major, 4
/// blocked; `docs/BLOB_FORMAT.md`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layout {
    /// `w[i * outputs + o]`: the weights of one input contiguous (format versions 1-3).
    #[default]
    InputMajor,
    /// Format version 4, the controllers' kernels' order. f32: blocks of [`F32_BLOCK`] outputs,
    /// `w[((o / 8) * inputs + i) * 8 + o % 8]`, the last block padded with zero weights. int8:
    /// tiles of [`crate::quant::TILE`] outputs x 4 inputs, [`crate::quant::tiled_index`].
    Blocked,
}

/// Outputs per block of a [`Layout::Blocked`] f32 layer.
pub const F32_BLOCK: usize = 8;

/// Weights of a [`Layout::Blocked`] f32 layer: whole blocks of 8 outputs x `inputs` (`None` past
/// `usize`).
pub fn blocked_len(inputs: usize, outputs: usize) -> Option<usize> {
    outputs.div_ceil(F32_BLOCK).checked_mul(F32_BLOCK)?.checked_mul(inputs)
}

/// Where the weight from input `i` to output `o` sits in a [`Layout::Blocked`] f32 layer of
/// `inputs` inputs.
#[inline]
pub fn blocked_index(inputs: usize, i: usize, o: usize) -> usize {
    ((o / F32_BLOCK) * inputs + i) * F32_BLOCK + o % F32_BLOCK
}

/// One layer of an MLP as the forward pass sees it.
#[derive(Clone, Copy, Debug)]
pub struct LayerRef<'w, W: ?Sized> {
    pub inputs: usize,
    pub outputs: usize,
    pub weight: &'w W,
    pub bias: &'w W,
    pub layout: Layout,
}

/// Runs `layers` on `x`, using `a` and `b` as ping-pong scratch (each at least as wide as the
/// widest layer), and returns the output slice (inside `a` or `b`). Hidden layers use `act`; the
/// last layer is linear. Callers guarantee the shapes chain (`layers[0].inputs == x.len()` and
/// `layers[i].outputs == layers[i + 1].inputs`).
pub fn mlp_forward<'s, W: F32Source + ?Sized>(
    layers: &[LayerRef<'_, W>],
    act: Activation,
    x: &[f32],
    a: &'s mut [f32],
    b: &'s mut [f32],
) -> &'s [f32] {
    let last = layers.len() - 1;
    let (mut cur, mut next): (&'s mut [f32], &'s mut [f32]) = (a, b);
    for (i, l) in layers.iter().enumerate() {
        let f = if i == last { None } else { Some(act) };
        if i == 0 {
            dense_as(l.layout, l.weight, l.bias, x, &[], &mut cur[..l.outputs], f);
        } else {
            let (input, output) = (&*next, &mut *cur);
            dense_as(l.layout, l.weight, l.bias, &input[..l.inputs], &[], &mut output[..l.outputs], f);
        }
        core::mem::swap(&mut cur, &mut next);
    }
    let out = layers[last].outputs;
    &next[..out]
}

/// [`mlp_forward`] on the input `x` followed by `tail` ([`dense_tail`]; `layers[0].inputs ==
/// x.len() + tail.len()`). Apart from `mlp_forward` so that the plain networks' code, the
/// controller's hot path, stays as it was (inlining both into one function cost the
/// Cortex-M4F 4% more instructions a tick), and never inlined, for the same reason.
#[inline(never)]
pub fn mlp_forward_tail<'s, W: F32Source + ?Sized>(
    layers: &[LayerRef<'_, W>],
    act: Activation,
    x: &[f32],
    tail: &[f32],
    a: &'s mut [f32],
    b: &'s mut [f32],
) -> &'s [f32] {
    let last = layers.len() - 1;
    let (mut cur, mut next): (&'s mut [f32], &'s mut [f32]) = (a, b);
    for (i, l) in layers.iter().enumerate() {
        let f = if i == last { None } else { Some(act) };
        if i == 0 {
            dense_as(l.layout, l.weight, l.bias, x, tail, &mut cur[..l.outputs], f);
        } else {
            let (input, output) = (&*next, &mut *cur);
            dense_as(l.layout, l.weight, l.bias, &input[..l.inputs], &[], &mut output[..l.outputs], f);
        }
        core::mem::swap(&mut cur, &mut next);
    }
    let out = layers[last].outputs;
    &next[..out]
}

/// Observation normalisation as trained: `clamp((x - mean) * inv_std, -clip, clip)`.
#[inline]
pub fn normalise(x: f32, mean: f32, inv_std: f32, clip: f32) -> f32 {
    let z = (x - mean) * inv_std;
    if SOFT_FLOAT && let Some(c) = clamp_bits(z, clip) {
        return c;
    }
    if z > clip {
        clip
    } else if z < -clip {
        -clip
    } else {
        z
    }
}

/// Whether this core compares floats in software (RV32 without the F extension): there
/// [`normalise`] clamps through [`clamp_bits`], an integer comparison, instead of two
/// soft-float ones an input (13k fewer instructions a Humanoid tick on the RV32IMAC; with an
/// FPU its compare is the cheaper, so elsewhere the float comparisons stay).
const SOFT_FLOAT: bool = cfg!(all(target_arch = "riscv32", not(target_feature = "f")));

/// `z` clamped to `[-clip, clip]` exactly as [`normalise`]'s float comparisons do it, on the
/// bits, for a `clip` that is positive and not NaN (every blob's: the loader refuses another);
/// `None` for another clip. A magnitude's bits order as its values, and a NaN `z` (its
/// magnitude's bits above infinity's) passes through, as the float comparisons let it.
fn clamp_bits(z: f32, clip: f32) -> Option<f32> {
    let (zb, cb) = (z.to_bits(), clip.to_bits());
    if cb >> 31 != 0 || cb > INF_BITS {
        return None;
    }
    let mag = zb & 0x7fff_ffff;
    Some(if mag > cb && mag <= INF_BITS { if zb >> 31 == 0 { clip } else { -clip } } else { z })
}

/// The bits of `f32::INFINITY`: magnitudes above are NaN.
const INF_BITS: u32 = 0x7f80_0000;

/// The deployed action: the actor's mean `u` clipped to `[lo, hi]` (a NaN passes through;
/// callers refuse non-finite means first).
#[inline]
pub fn clip_action(u: f32, lo: f32, hi: f32) -> f32 {
    if u < lo {
        lo
    } else if u > hi {
        hi
    } else {
        u
    }
}

/// `1 / sqrt(var + eps)` in f32, the way the exported normaliser stores it (computed once by
/// the trainer at export, so controller and trainer use the same bits).
pub fn inv_std(var: f32, eps: f32) -> f32 {
    1.0 / libm::sqrtf(var + eps)
}

/// `y = W v` for a row-major I x I matrix `w`, summing each row left to right.
pub fn mat_vec<W: F32Source + ?Sized>(w: &W, v: &[f32], y: &mut [f32]) {
    let n = v.len();
    for (i, yi) in y.iter_mut().enumerate() {
        let mut s = 0.0f32;
        for (j, &vj) in v.iter().enumerate() {
            s += w.at(i * n + j) * vj;
        }
        *yi = s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented order, one output at a time; `w` is input-major.
    fn naive(w: &[f32], b: &[f32], x: &[f32], rows: usize) -> [f32; 40] {
        let mut out = [0.0; 40];
        for r in 0..rows {
            let mut acc = 0.0f32;
            for (i, xi) in x.iter().enumerate() {
                acc += w[i * rows + r] * xi;
            }
            out[r] = acc + b[r];
        }
        out
    }

    /// ReLU gives +0 for every input at or below 0 (never -0), tanh is libm's; names are the
    /// config's; a slice source reports its own length.
    #[test]
    fn activations_names_and_slice_sources() {
        assert_eq!(Activation::Relu.apply(-0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!((Activation::Relu.apply(-2.0), Activation::Relu.apply(1.5)), (0.0, 1.5));
        assert_eq!(Activation::Tanh.apply(0.5), libm::tanhf(0.5));
        assert_eq!((Activation::Relu.name(), Activation::Tanh.name()), ("relu", "tanh"));
        let three = [1.0f32, 2.0, 3.0];
        assert_eq!(F32Source::len(&three[..]), 3);
        assert!(!F32Source::is_empty(&three[..]));
        assert!(F32Source::is_empty(&three[..0]));
        assert_eq!(F32Source::at_n::<2>(&three[..], 1), [2.0, 3.0]);
    }

    #[test]
    fn dense_follows_its_documented_order_and_sources_agree() {
        for (rows, cols) in [(1, 1), (3, 7), (4, 8), (5, 17), (9, 12), (16, 33), (40, 5), (33, 9)] {
            let mut w = [0.0f32; 40 * 33];
            let mut bytes = [0u8; 4 * 40 * 33];
            for (i, v) in w.iter_mut().enumerate().take(rows * cols) {
                *v = ((i * 37 % 101) as f32 - 50.0) * 0.0137;
                bytes[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
            }
            let b: [f32; 40] = core::array::from_fn(|i| i as f32 * 0.25 - 1.0);
            let mut bb = [0u8; 160];
            for (i, v) in b.iter().enumerate() {
                bb[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
            }
            // Zero inputs, +0 and -0 (ReLU-clipped units, normalised constants), are skipped by
            // `dense`: the bits must not change.
            let x: [f32; 33] = core::array::from_fn(|i| match i % 5 {
                1 => 0.0,
                3 if i % 2 == 0 => -0.0,
                _ => (i as f32 * 0.7).sin(),
            });
            let want = naive(&w[..rows * cols], &b, &x[..cols], rows);
            // Both block choices (the host's 32-output blocks, the 32-bit cores' 16).
            for wide in [true, false] {
                let mut y1 = [0.0f32; 40];
                dense_blocks(&w[..rows * cols], &b[..rows], &x[..cols], &mut y1[..rows], None, wide);
                let mut y2 = [0.0f32; 40];
                let lw = LeF32s::new(&bytes[..4 * rows * cols]).unwrap();
                let lb = LeF32s::new(&bb[..4 * rows]).unwrap();
                dense_blocks(&lw, &lb, &x[..cols], &mut y2[..rows], None, wide);
                for r in 0..rows {
                    assert_eq!(y1[r].to_bits(), want[r].to_bits(), "{rows}x{cols} row {r} wide {wide}");
                    assert_eq!(y2[r].to_bits(), want[r].to_bits(), "{rows}x{cols} row {r} wide {wide}");
                }
            }
            // The inputs split in two (observation, then preference): the same bits.
            for split in [0, cols / 2, cols.saturating_sub(1)] {
                let mut y3 = [0.0f32; 40];
                let lw = LeF32s::new(&bytes[..4 * rows * cols]).unwrap();
                let lb = LeF32s::new(&bb[..4 * rows]).unwrap();
                dense_tail(&lw, &lb, &x[..split], &x[split..cols], &mut y3[..rows], Some(Activation::Tanh));
                for r in 0..rows {
                    let want = Activation::Tanh.apply(want[r]);
                    assert_eq!(y3[r].to_bits(), want.to_bits(), "{rows}x{cols} row {r} split at {split}");
                }
            }
        }
    }

    #[test]
    fn activations_and_normaliser() {
        assert_eq!(Activation::Relu.apply(-2.0), 0.0);
        assert_eq!(Activation::Relu.apply(2.5), 2.5);
        assert!((Activation::Tanh.apply(0.5) - 0.46211716).abs() < 1e-7);
        // The comparisons on bits equal the float comparisons on every kind of z and clip.
        let reference = |x: f32, clip: f32| {
            let z = (x - 0.0) * 1.0;
            if z > clip {
                clip
            } else if z < -clip {
                -clip
            } else {
                z
            }
        };
        let specials = [0.0, -0.0, f32::MIN_POSITIVE, 1e-40, 1.0, 10.0, 1e30, f32::MAX, f32::INFINITY];
        let clips = specials.iter().copied().chain([-1.0, f32::NAN, f32::NEG_INFINITY]);
        let mut compared = 0;
        for clip in clips {
            let zs = (0..=u32::MAX / 65_521).map(|k| f32::from_bits(k.wrapping_mul(65_521)));
            for z in zs.chain(specials.iter().flat_map(|&v| [v, -v, f32::NAN, clip, -clip])) {
                // The soft-float cores' clamp (None: a clip the float path handles) against it.
                let bits = clamp_bits(z, clip).unwrap_or_else(|| normalise(z, 0.0, 1.0, clip));
                assert_eq!(bits.to_bits(), reference(z, clip).to_bits(), "{z} {clip}");
                compared += clamp_bits(z, clip).is_some() as usize;
            }
        }
        assert!(compared > 500_000, "{compared}");
        assert_eq!(normalise(100.0, 0.0, 1.0, 10.0), 10.0);
        assert_eq!(normalise(-100.0, 0.0, 1.0, 10.0), -10.0);
        assert_eq!(normalise(3.0, 1.0, 0.5, 10.0), 1.0);
        assert_eq!(inv_std(3.0, 1.0), 0.5);
    }

    #[test]
    fn mlp_chains_layers() {
        // 2 -> 2 (relu) -> 1: W1 = [[1, 2], [0, 1]] (input-major: [1, 0, 2, 1]), b1 = [0, -5];
        // W2 = [1, 1], b2 = 0.5. x = [3, 4]: h = relu([11, -1]) = [11, 0], y = 11.5.
        let w1 = [1.0f32, 0.0, 2.0, 1.0];
        let b1 = [0.0f32, -5.0];
        let w2 = [1.0f32, 1.0];
        let b2 = [0.5f32];
        let layers = [
            LayerRef { inputs: 2, outputs: 2, weight: &w1[..], bias: &b1[..], layout: Layout::InputMajor },
            LayerRef { inputs: 2, outputs: 1, weight: &w2[..], bias: &b2[..], layout: Layout::InputMajor },
        ];
        let (mut a, mut b) = ([0.0f32; 4], [0.0f32; 4]);
        let y = mlp_forward(&layers, Activation::Relu, &[3.0, 4.0], &mut a, &mut b);
        assert_eq!(y, &[11.5]);
    }
}
