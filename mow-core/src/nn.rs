//! The MLP forward pass shared by the trainer's evaluation and the controller runtime.
//!
//! One generic function does the arithmetic, whatever holds the weights: `&[f32]` in the
//! trainer, little-endian bytes read in place from a blob in `mow-policy`. The order of every
//! addition is fixed (eight lanes per row, a fixed reduction tree, then the tail, then the
//! bias), so both sides produce the same bits. No FMA is used: `a * b + c` rounds twice on every
//! IEEE-754 target, which keeps results identical across targets with and without FMA units.

/// Activation of the hidden layers (the output layer is linear).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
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
    /// Elements `i..i + 8`. Callers guarantee `i + 8 <= len()`.
    fn at8(&self, i: usize) -> [f32; 8];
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
    fn at8(&self, i: usize) -> [f32; 8] {
        let mut out = [0.0; 8];
        out.copy_from_slice(&self[i..i + 8]);
        out
    }
}

/// `f32`s stored as little-endian bytes (4 per value), read in place: no copy, no alignment
/// requirement, so weights can stay in flash.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LeF32s<'a>(&'a [u8]);

impl<'a> LeF32s<'a> {
    /// `None` unless `bytes.len()` is a multiple of 4.
    pub fn new(bytes: &'a [u8]) -> Option<Self> {
        if bytes.len() % 4 == 0 {
            Some(LeF32s(bytes))
        } else {
            None
        }
    }
    pub fn bytes(&self) -> &'a [u8] {
        self.0
    }
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        self.0
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
    }
}

impl F32Source for LeF32s<'_> {
    #[inline]
    fn len(&self) -> usize {
        self.0.len() / 4
    }
    #[inline]
    fn at(&self, i: usize) -> f32 {
        let b = &self.0[4 * i..4 * i + 4];
        f32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
    #[inline]
    fn at8(&self, i: usize) -> [f32; 8] {
        let b = &self.0[4 * i..4 * i + 32];
        let mut out = [0.0; 8];
        for (k, o) in out.iter_mut().enumerate() {
            *o = f32::from_le_bytes([b[4 * k], b[4 * k + 1], b[4 * k + 2], b[4 * k + 3]]);
        }
        out
    }
}

/// `y = W x + b` for a row-major `W` of `y.len()` rows and `x.len()` columns, then `act` on
/// every output when `act` is `Some`. Callers guarantee `w.len() == y.len() * x.len()` and
/// `b.len() == y.len()` (the blob loader checks it once).
///
/// Each output is `bias + (((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7)) + tail)` where
/// lane `k` accumulates the products of columns `k, k + 8, ...` in order and `tail` the products
/// of the last `x.len() % 8` columns in order. Four rows are computed together for speed; that
/// does not change any row's arithmetic.
pub fn dense<W: F32Source + ?Sized, B: F32Source + ?Sized>(
    w: &W,
    b: &B,
    x: &[f32],
    y: &mut [f32],
    act: Option<Activation>,
) {
    let n = x.len();
    let full = n - n % 8;
    let rows = y.len();
    let mut r = 0;
    while r + 4 <= rows {
        let mut acc = [[0.0f32; 8]; 4];
        let mut i = 0;
        while i < full {
            let xs = &x[i..i + 8];
            for (q, a) in acc.iter_mut().enumerate() {
                let ws = w.at8((r + q) * n + i);
                for k in 0..8 {
                    a[k] += ws[k] * xs[k];
                }
            }
            i += 8;
        }
        for (q, a) in acc.iter().enumerate() {
            let mut tail = 0.0f32;
            for (j, &xj) in x.iter().enumerate().skip(full) {
                tail += w.at((r + q) * n + j) * xj;
            }
            y[r + q] = finish(a, tail, b.at(r + q), act);
        }
        r += 4;
    }
    while r < rows {
        let mut a = [0.0f32; 8];
        let mut i = 0;
        while i < full {
            let ws = w.at8(r * n + i);
            for k in 0..8 {
                a[k] += ws[k] * x[i + k];
            }
            i += 8;
        }
        let mut tail = 0.0f32;
        for (j, &xj) in x.iter().enumerate().skip(full) {
            tail += w.at(r * n + j) * xj;
        }
        y[r] = finish(&a, tail, b.at(r), act);
        r += 1;
    }
}

#[inline]
fn finish(a: &[f32; 8], tail: f32, bias: f32, act: Option<Activation>) -> f32 {
    let s = ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]));
    let v = bias + (s + tail);
    match act {
        Some(f) => f.apply(v),
        None => v,
    }
}

/// One layer of an MLP as the forward pass sees it.
#[derive(Clone, Copy, Debug)]
pub struct LayerRef<'w, W: ?Sized> {
    pub inputs: usize,
    pub outputs: usize,
    pub weight: &'w W,
    pub bias: &'w W,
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
            dense(l.weight, l.bias, x, &mut cur[..l.outputs], f);
        } else {
            let (input, output) = (&*next, &mut *cur);
            dense(
                l.weight,
                l.bias,
                &input[..l.inputs],
                &mut output[..l.outputs],
                f,
            );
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
    if z > clip {
        clip
    } else if z < -clip {
        -clip
    } else {
        z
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

    fn naive(w: &[f32], b: &[f32], x: &[f32], rows: usize) -> [f32; 16] {
        let n = x.len();
        let mut out = [0.0; 16];
        for r in 0..rows {
            let mut lanes = [0.0f32; 8];
            let full = n - n % 8;
            for i in 0..full {
                lanes[i % 8] += w[r * n + i] * x[i];
            }
            let mut tail = 0.0f32;
            for i in full..n {
                tail += w[r * n + i] * x[i];
            }
            let s = ((lanes[0] + lanes[1]) + (lanes[2] + lanes[3]))
                + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7]));
            out[r] = b[r] + (s + tail);
        }
        out
    }

    #[test]
    fn dense_follows_its_documented_order_and_sources_agree() {
        for (rows, cols) in [(1, 1), (3, 7), (4, 8), (5, 17), (9, 12), (16, 33)] {
            let mut w = [0.0f32; 16 * 33];
            let mut bytes = [0u8; 4 * 16 * 33];
            for (i, v) in w.iter_mut().enumerate().take(rows * cols) {
                *v = ((i * 37 % 101) as f32 - 50.0) * 0.0137;
                bytes[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
            }
            let b: [f32; 16] = core::array::from_fn(|i| i as f32 * 0.25 - 1.0);
            let mut bb = [0u8; 64];
            for (i, v) in b.iter().enumerate() {
                bb[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
            }
            let x: [f32; 33] = core::array::from_fn(|i| (i as f32 * 0.7).sin());
            let want = naive(&w[..rows * cols], &b, &x[..cols], rows);
            let mut y1 = [0.0f32; 16];
            dense(
                &w[..rows * cols],
                &b[..rows],
                &x[..cols],
                &mut y1[..rows],
                None,
            );
            let mut y2 = [0.0f32; 16];
            let lw = LeF32s::new(&bytes[..4 * rows * cols]).unwrap();
            let lb = LeF32s::new(&bb[..4 * rows]).unwrap();
            dense(&lw, &lb, &x[..cols], &mut y2[..rows], None);
            for r in 0..rows {
                assert_eq!(y1[r].to_bits(), want[r].to_bits(), "{rows}x{cols} row {r}");
                assert_eq!(y2[r].to_bits(), want[r].to_bits(), "{rows}x{cols} row {r}");
            }
        }
    }

    #[test]
    fn activations_and_normaliser() {
        assert_eq!(Activation::Relu.apply(-2.0), 0.0);
        assert_eq!(Activation::Relu.apply(2.5), 2.5);
        assert!((Activation::Tanh.apply(0.5) - 0.46211716).abs() < 1e-7);
        assert_eq!(normalise(100.0, 0.0, 1.0, 10.0), 10.0);
        assert_eq!(normalise(-100.0, 0.0, 1.0, 10.0), -10.0);
        assert_eq!(normalise(3.0, 1.0, 0.5, 10.0), 1.0);
        assert_eq!(inv_std(3.0, 1.0), 0.5);
    }

    #[test]
    fn mlp_chains_layers() {
        // 2 -> 2 (relu) -> 1: W1 = I, b1 = [0, -5]; W2 = [1, 1], b2 = 0.5.
        let w1 = [1.0f32, 0.0, 0.0, 1.0];
        let b1 = [0.0f32, -5.0];
        let w2 = [1.0f32, 1.0];
        let b2 = [0.5f32];
        let layers = [
            LayerRef {
                inputs: 2,
                outputs: 2,
                weight: &w1[..],
                bias: &b1[..],
            },
            LayerRef {
                inputs: 2,
                outputs: 1,
                weight: &w2[..],
                bias: &b2[..],
            },
        ];
        let (mut a, mut b) = ([0.0f32; 4], [0.0f32; 4]);
        let y = mlp_forward(&layers, Activation::Relu, &[3.0, 4.0], &mut a, &mut b);
        assert_eq!(y, &[3.5]);
    }
}
