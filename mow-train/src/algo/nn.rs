//! Training-side networks: an MLP over a flat parameter vector, batched forward and backward
//! passes with nalgebra (matrixmultiply underneath), orthogonal initialisation, and Adam.
//!
//! Parameters live in one `Vec<f32>` per network so that the optimiser, gradient clipping,
//! checkpoints and export treat a network as one vector. Layer `l` is `W_l` (out x in,
//! column-major, so its storage is input-major exactly as the blob and `mow_core::nn::dense` read
//! it) followed by `b_l` (out). Batches are column-major too: a batch of B inputs is an
//! `in x B` matrix, one sample per column.

use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::deploy::policy::{Linear, MlpParams};
use mow_core::nn::Activation;

/// Sizes of an MLP: `[in, h1, ..., out]`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shape(pub Vec<usize>);

impl Shape {
    pub fn num_params(&self) -> usize {
        self.0.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }
    /// (offset of W, offset of b, in, out) per layer.
    fn layers(&self) -> Vec<(usize, usize, usize, usize)> {
        let mut off = 0;
        self.0
            .windows(2)
            .map(|w| {
                let (i, o) = (w[0], w[1]);
                let r = (off, off + i * o, i, o);
                off += i * o + o;
                r
            })
            .collect()
    }
    pub fn input(&self) -> usize {
        self.0[0]
    }
    pub fn output(&self) -> usize {
        *self.0.last().unwrap()
    }
}

/// What a forward pass keeps for the backward pass: the post-activation output of every hidden
/// layer (the inputs of layers 1..; layer 0's input is the batch itself, passed again to
/// [`Mlp::backward`] rather than copied) and the final output.
pub struct Cache {
    pub hidden: Vec<DMatrix<f32>>,
    pub output: DMatrix<f32>,
}

/// A multilayer perceptron: hidden layers use `act`, the last is linear.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mlp {
    pub shape: Shape,
    pub activation: Activation,
    pub params: Vec<f32>,
}

impl Mlp {
    /// Orthogonal initialisation (as CleanRL's `layer_init`): each hidden W scaled by
    /// `hidden_gain`, the last by `out_gain`, biases zero.
    pub fn orthogonal(
        shape: Shape,
        activation: Activation,
        hidden_gain: f32,
        out_gain: f32,
        rng: &mut impl Rng,
    ) -> Mlp {
        let mut params = vec![0.0f32; shape.num_params()];
        let layers = shape.layers();
        let last = layers.len() - 1;
        for (l, &(wo, _, i, o)) in layers.iter().enumerate() {
            let gain = if l == last { out_gain } else { hidden_gain };
            let q = orthogonal(o, i, rng);
            for (p, v) in params[wo..wo + i * o].iter_mut().zip(q.iter()) {
                *p = gain * *v as f32;
            }
        }
        Mlp { shape, activation, params }
    }

    pub fn activation(&self) -> Activation {
        self.activation
    }

    fn w(&self, off: usize, i: usize, o: usize) -> DMatrixView<'_, f32> {
        DMatrixView::from_slice(&self.params[off..off + i * o], o, i)
    }

    /// Batched forward pass: `x` is `in x B`.
    pub fn forward(&self, x: &DMatrix<f32>) -> Cache {
        self.forward_with_first(x, None)
    }

    /// `forward`, with layer 0's product `W_0 x` (before its bias) given when already computed.
    fn forward_with_first(&self, x: &DMatrix<f32>, mut first: Option<DMatrix<f32>>) -> Cache {
        let act = self.activation();
        let layers = self.shape.layers();
        let last = layers.len().saturating_sub(1);
        let mut hidden: Vec<DMatrix<f32>> = Vec::with_capacity(last);
        for (l, &(wo, bo, i, o)) in layers.iter().enumerate() {
            let cur = if l == 0 { x } else { &hidden[l - 1] };
            let mut y = match first.take() {
                Some(z) if l == 0 => z,
                _ if o == 1 => row_times(&self.params[wo..wo + i], cur),
                _ => self.w(wo, i, o) * cur,
            };
            // Bias and activation in one pass over the columns (each element: + b, then the
            // activation, as two passes would give).
            let b = &self.params[bo..bo + o];
            let cols = y.as_mut_slice().chunks_exact_mut(o);
            match (l != last, act) {
                (false, _) => cols.for_each(|c| c.iter_mut().zip(b).for_each(|(v, bb)| *v += bb)),
                (true, Activation::Relu) => {
                    cols.for_each(|c| c.iter_mut().zip(b).for_each(|(v, bb)| *v = Activation::Relu.apply(*v + bb)))
                }
                (true, Activation::Tanh) => {
                    cols.for_each(|c| c.iter_mut().zip(b).for_each(|(v, bb)| *v = Activation::Tanh.apply(*v + bb)))
                }
            }
            if l != last {
                hidden.push(y);
            } else {
                return Cache { hidden, output: y };
            }
        }
        // No layers (a degenerate shape): the identity, as the layer loop would give.
        Cache { hidden, output: x.clone() }
    }

    /// Backward pass: given the forward pass's input `x` and `cache`, and `d_out` (out x B) =
    /// dLoss/dOutput, accumulates dLoss/dParams into `grad` (same layout as `params`).
    pub fn backward(&self, x: &DMatrix<f32>, cache: &Cache, d_out: &DMatrix<f32>, grad: &mut [f32]) {
        self.backward_down_to(x, cache, d_out, grad, 0);
    }

    /// The backward pass through layers `last` down to `stop`, accumulating their gradients.
    /// Returns the gradient the next layer down would start from: with `stop == 1`, the
    /// gradient of layer 0's output before its activation (o_0 x B), leaving layer 0 to the
    /// caller.
    fn backward_down_to(
        &self,
        x: &DMatrix<f32>,
        cache: &Cache,
        d_out: &DMatrix<f32>,
        grad: &mut [f32],
        stop: usize,
    ) -> DMatrix<f32> {
        let act = self.activation();
        let layers = self.shape.layers();
        let mut d = d_out.clone();
        for l in (stop..layers.len()).rev() {
            let (wo, bo, i, o) = layers[l];
            let x = if l == 0 { x } else { &cache.hidden[l - 1] };
            // dW (o x i) += d (o x B) * x^T (B x i); x^T is a strided view of x, not a copy.
            if o == 1 {
                // A single output (a critic's value): the sums written out, in the order
                // nalgebra's small-matrix path adds them, so the numbers are unchanged.
                // Each gradient element takes its products in sample order; the loop runs
                // over samples outside, so the inner loop over inputs is contiguous.
                let g = &mut grad[wo..wo + i];
                for (xc, dq) in x.as_slice().chunks_exact(i).zip(d.iter()) {
                    for (gk, xv) in g.iter_mut().zip(xc) {
                        *gk += xv * dq;
                    }
                }
            } else {
                let mut gw = DMatrixViewMut::from_slice(&mut grad[wo..wo + i * o], o, i);
                let b = x.ncols();
                let xt = DMatrixView::from_slice_with_strides(x.as_slice(), b, i, i, 1);
                gw.gemm(1.0, &d, &xt, 1.0);
            }
            // Bias: row sums of d, read column by column (d is column-major).
            add_row_sums(&d, &mut grad[bo..bo + o]);
            if l > 0 {
                let mut dx = if o == 1 {
                    let w = &self.params[wo..wo + i];
                    let mut dx = DMatrix::<f32>::zeros(i, d.ncols());
                    for (col, &dq) in dx.as_mut_slice().chunks_exact_mut(i).zip(d.as_slice()) {
                        col.iter_mut().zip(w).for_each(|(v, wk)| *v = dq * wk);
                    }
                    dx
                } else {
                    self.w(wo, i, o).transpose() * &d
                };
                // x is the previous layer's post-activation output.
                let pairs = dx.as_mut_slice().iter_mut().zip(x.as_slice());
                match act {
                    // A select, not a branch, so that the loop vectorises.
                    Activation::Relu => pairs.for_each(|(g, &xv)| *g = if xv <= 0.0 { 0.0 } else { *g }),
                    Activation::Tanh => pairs.for_each(|(g, &xv)| *g *= 1.0 - xv * xv),
                }
                d = dx;
            }
        }
        d
    }

    /// The weights as the blob and `mow_core::nn` read them.
    pub fn to_params(&self) -> MlpParams {
        MlpParams {
            layers: self
                .shape
                .layers()
                .into_iter()
                .map(|(wo, bo, i, o)| Linear {
                    inputs: i,
                    outputs: o,
                    weight: self.params[wo..wo + i * o].to_vec(),
                    bias: self.params[bo..bo + o].to_vec(),
                })
                .collect(),
        }
    }
}

/// Whether `nets` can share one product for their first layers: two or more, each with at least
/// two layers and the same first-layer shape.
fn stackable(nets: &[&Mlp]) -> Option<(usize, usize, usize)> {
    let first = nets.first()?.shape.layers().first().copied()?;
    let ok = nets.len() > 1
        && nets
            .iter()
            .all(|n| n.shape.0.len() > 2 && n.shape.layers().first().map(|l| (l.2, l.3)) == Some((first.2, first.3)));
    ok.then_some((first.0, first.2, first.3))
}

/// The first-layer weights of several networks stacked into one matrix, for
/// [`forward_many`]. Built once for as long as the weights stay the same (a rollout, a
/// minibatch). `None` unless there are two or more networks whose first layers have one shape.
pub struct Stacked {
    w_all: DMatrix<f32>,
    o: usize,
}

pub fn stack(nets: &[&Mlp]) -> Option<Stacked> {
    let (wo, i, o) = stackable(nets)?;
    let k = nets.len();
    let mut w_all = DMatrix::<f32>::zeros(k * o, i);
    for (j, net) in nets.iter().enumerate() {
        for c in 0..i {
            w_all.as_mut_slice()[c * k * o + j * o..][..o].copy_from_slice(&net.params[wo + c * o..][..o]);
        }
    }
    Some(Stacked { w_all, o })
}

/// [`Mlp::forward`] of several networks on the same batch. With `stacked` (from [`stack`] of
/// the same networks) their first layers run as one product (the batch is packed once, not
/// once per network); each element is the same sum in the same order, so the numbers equal
/// `forward`'s.
pub fn forward_many(nets: &[&Mlp], stacked: Option<&Stacked>, x: &DMatrix<f32>) -> Vec<Cache> {
    let Some(st) = stacked else {
        return nets.iter().map(|n| n.forward(x)).collect();
    };
    let z = &st.w_all * x;
    let (o, rows) = (st.o, st.w_all.nrows());
    nets.iter()
        .enumerate()
        .map(|(j, net)| {
            // Network j's rows of the stacked product, copied column by column.
            let mut first = Vec::with_capacity(o * x.ncols());
            z.as_slice().chunks_exact(rows).for_each(|col| first.extend_from_slice(&col[j * o..(j + 1) * o]));
            net.forward_with_first(x, Some(DMatrix::from_vec(o, x.ncols(), first)))
        })
        .collect()
}

/// [`Mlp::backward`] of several networks on the same batch (the caches of [`forward_many`]),
/// with the first layers' weight gradients as one stacked product; the numbers equal
/// `backward`'s. `grads[j]` is network j's gradient, accumulated into.
pub fn backward_many(
    nets: &[&Mlp],
    x: &DMatrix<f32>,
    caches: &[Cache],
    d_outs: &[&DMatrix<f32>],
    grads: &mut [&mut [f32]],
) {
    let Some((wo, i, o)) = stackable(nets) else {
        for (((net, c), d), g) in nets.iter().zip(caches).zip(d_outs).zip(grads.iter_mut()) {
            net.backward(x, c, d, g);
        }
        return;
    };
    let k = nets.len();
    let b = x.ncols();
    let mut d_all = DMatrix::<f32>::zeros(k * o, b);
    for (j, ((net, c), d)) in nets.iter().zip(caches).zip(d_outs).enumerate() {
        let d0 = net.backward_down_to(x, c, d, grads[j], 1);
        for (dst, src) in d_all.as_mut_slice().chunks_exact_mut(k * o).zip(d0.as_slice().chunks_exact(o)) {
            dst[j * o..(j + 1) * o].copy_from_slice(src);
        }
        // Layer 0's bias: row sums of d0, column by column, as in `backward`.
        let bo = wo + i * o;
        add_row_sums(&d0, &mut grads[j][bo..bo + o]);
    }
    let xt = DMatrixView::from_slice_with_strides(x.as_slice(), b, i, i, 1);
    let mut gw = DMatrix::<f32>::zeros(k * o, i);
    gw.gemm(1.0, &d_all, &xt, 0.0);
    for (j, g) in grads.iter_mut().enumerate() {
        for c in 0..i {
            let src = &gw.as_slice()[c * k * o + j * o..][..o];
            for (dst, v) in g[wo + c * o..][..o].iter_mut().zip(src) {
                *dst += v;
            }
        }
    }
}

/// `g += ` the row sums of `d` (o x B), each sum from 0 over the columns in order.
fn add_row_sums(d: &DMatrix<f32>, g: &mut [f32]) {
    let o = d.nrows();
    let mut sums = vec![0.0f32; o];
    for col in d.as_slice().chunks_exact(o) {
        sums.iter_mut().zip(col).for_each(|(s, v)| *s += v);
    }
    g.iter_mut().zip(&sums).for_each(|(g, s)| *g += s);
}

/// `w (1 x in) * x (in x B)` for a single-output layer: each column's dot product summed in
/// input order from its first product, as nalgebra's small-matrix path does, without its
/// per-element call overhead.
fn row_times(w: &[f32], x: &DMatrix<f32>) -> DMatrix<f32> {
    const LANES: usize = 8;
    let i = x.nrows();
    let mut out = DMatrix::<f32>::zeros(1, x.ncols());
    // Eight columns at a time: eight independent sums (each still in input order), so the
    // additions of one column do not wait for each other's latency.
    let cols = x.as_slice().chunks_exact(i * LANES);
    let tail = cols.remainder();
    let (body, rest) = out.as_mut_slice().split_at_mut(x.ncols() / LANES * LANES);
    for (block, o) in cols.zip(body.chunks_exact_mut(LANES)) {
        let mut acc = [0.0f32; LANES];
        for (j, a) in acc.iter_mut().enumerate() {
            *a = block[j * i] * w[0];
        }
        for (k, &wk) in w.iter().enumerate().skip(1) {
            for (j, a) in acc.iter_mut().enumerate() {
                *a += block[j * i + k] * wk;
            }
        }
        o.copy_from_slice(&acc);
    }
    for (col, o) in tail.chunks_exact(i).zip(rest) {
        let mut it = col.iter().zip(w);
        let (c0, w0) = it.next().expect("a layer has inputs");
        *o = it.fold(c0 * w0, |acc, (c, wk)| acc + c * wk);
    }
    out
}

/// A `rows x cols` matrix with orthonormal rows or columns (whichever are fewer), from the QR
/// decomposition of a Gaussian matrix with the signs fixed as torch's `orthogonal_` does.
fn orthogonal(rows: usize, cols: usize, rng: &mut impl Rng) -> DMatrix<f64> {
    let (r, c) = if rows < cols { (cols, rows) } else { (rows, cols) };
    let g = DMatrix::<f64>::from_fn(r, c, |_, _| StandardNormal.sample(rng));
    let qr = g.qr();
    let mut q = qr.q();
    let rr = qr.r();
    for j in 0..c {
        if rr[(j, j)] < 0.0 {
            q.column_mut(j).neg_mut();
        }
    }
    if rows < cols { q.transpose() } else { q }
}

/// Adam (Kingma and Ba) with bias correction, as torch.optim.Adam.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Adam {
    pub lr: f32,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    pub t: u64,
    pub m: Vec<f32>,
    pub v: Vec<f32>,
}

impl Adam {
    pub fn new(n: usize, lr: f32, eps: f32) -> Adam {
        Adam { lr, beta1: 0.9, beta2: 0.999, eps, t: 0, m: vec![0.0; n], v: vec![0.0; n] }
    }

    pub fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        self.step_parts(&mut [params], grad);
    }

    /// One step over parameters kept in several slices (in order) that share this state.
    pub fn step_parts(&mut self, parts: &mut [&mut [f32]], grad: &[f32]) {
        self.t += 1;
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        let step = self.lr / bc1;
        let bc2_sqrt = bc2.sqrt();
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        let mut off = 0;
        for part in parts.iter_mut() {
            // Plain slices of equal length, so that the loop vectorises.
            let len = part.len().min(grad.len().min(self.m.len()).min(self.v.len()).saturating_sub(off));
            let (g, m, v) = (&grad[off..off + len], &mut self.m[off..off + len], &mut self.v[off..off + len]);
            for (((p, &g), m), v) in part[..len].iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
                *m = b1 * *m + (1.0 - b1) * g;
                *v = b2 * *v + (1.0 - b2) * g * g;
                *p -= step * *m / ((*v).sqrt() / bc2_sqrt + eps);
            }
            off += len;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The stacked passes must give the very numbers of separate passes (the trainer's results
    /// may not depend on this speed-up), at the trainer's sizes and at a small batch (<= 5
    /// columns: nalgebra's small-matrix path), and fall back when the first layers differ.
    #[test]
    fn stacked_passes_equal_separate_passes_bit_for_bit() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        for (shapes, batch) in [
            (vec![vec![348, 64, 64, 17], vec![348, 64, 1], vec![348, 64, 1]], 256),
            (vec![vec![348, 64, 64, 17], vec![348, 64, 1]], 3),
            (vec![vec![20, 8, 1], vec![20, 6, 1]], 40),
        ] {
            let nets: Vec<Mlp> = shapes
                .iter()
                .map(|s| {
                    let mut n = Mlp::orthogonal(Shape(s.clone()), Activation::Relu, 1.4, 1.0, &mut rng);
                    n.params.iter_mut().for_each(|p| *p += rng.random_range(-0.05..0.05));
                    n
                })
                .collect();
            let refs: Vec<&Mlp> = nets.iter().collect();
            let x = DMatrix::<f32>::from_fn(shapes[0][0], batch, |_, _| rng.random_range(-2.0..2.0));
            let stacked = forward_many(&refs, stack(&refs).as_ref(), &x);
            let d_outs: Vec<DMatrix<f32>> = nets
                .iter()
                .map(|n| DMatrix::from_fn(n.shape.output(), batch, |_, _| rng.random_range(-1.0f32..1.0)))
                .collect();
            let mut g_stacked: Vec<Vec<f32>> = nets.iter().map(|n| vec![0.0; n.params.len()]).collect();
            {
                let d: Vec<&DMatrix<f32>> = d_outs.iter().collect();
                let mut g: Vec<&mut [f32]> = g_stacked.iter_mut().map(|g| g.as_mut_slice()).collect();
                backward_many(&refs, &x, &stacked, &d, &mut g);
            }
            for (j, net) in nets.iter().enumerate() {
                let alone = net.forward(&x);
                assert_eq!(alone.output, stacked[j].output, "forward, net {j}, batch {batch}");
                let mut g = vec![0.0f32; net.params.len()];
                net.backward(&x, &alone, &d_outs[j], &mut g);
                let same =
                    g.iter().zip(&g_stacked[j]).all(|(a, b)| a.to_bits() == b.to_bits() || (*a == 0.0 && *b == 0.0));
                assert!(same, "backward, net {j}, batch {batch}");
            }
        }
    }

    #[test]
    fn backward_matches_finite_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        for act in [Activation::Relu, Activation::Tanh] {
            let mut net = Mlp::orthogonal(Shape(vec![5, 7, 6, 3]), act, 1.0, 1.0, &mut rng);
            for p in net.params.iter_mut() {
                *p += rng.random_range(-0.1..0.1);
            }
            let x = DMatrix::<f32>::from_fn(5, 4, |_, _| rng.random_range(-1.0..1.0));
            // Loss = sum of c .* output, so dLoss/dOutput = c.
            let c = DMatrix::<f32>::from_fn(3, 4, |_, _| rng.random_range(-1.0..1.0));
            let loss = |n: &Mlp| n.forward(&x).output.component_mul(&c).sum() as f64;
            let mut grad = vec![0.0f32; net.params.len()];
            net.backward(&x, &net.forward(&x), &c, &mut grad);
            let h = 1e-3f32;
            let mut worst = 0.0f64;
            for k in (0..net.params.len()).step_by(3) {
                let p0 = net.params[k];
                net.params[k] = p0 + h;
                let lp = loss(&net);
                net.params[k] = p0 - h;
                let lm = loss(&net);
                net.params[k] = p0;
                let fd = (lp - lm) / (2.0 * h as f64);
                worst = worst.max((fd - grad[k] as f64).abs() / (1.0 + fd.abs()));
            }
            assert!(worst < 2e-3, "{act:?}: worst relative gradient error {worst}");
        }
    }

    #[test]
    fn orthogonal_init_is_orthogonal_and_scaled() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        let q = orthogonal(64, 348, &mut rng);
        let qqt = &q * q.transpose();
        assert!((qqt - DMatrix::<f64>::identity(64, 64)).abs().max() < 1e-10);
        let net = Mlp::orthogonal(Shape(vec![4, 3]), Activation::Relu, 1.0, 0.01, &mut rng);
        assert!(net.params[..12].iter().all(|p| p.abs() <= 0.01 + 1e-7));
        assert!(net.params[12..].iter().all(|&p| p == 0.0));
    }

    #[test]
    fn forward_agrees_with_the_shared_forward_pass() {
        // Training-side batched forward and the blob's mow_core::nn forward compute the same
        // function (to rounding; the blob path is the bit-exact one).
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let net = Mlp::orthogonal(Shape(vec![10, 8, 8, 2]), Activation::Relu, 2f32.sqrt(), 1.0, &mut rng);
        let x = DMatrix::<f32>::from_fn(10, 3, |_, _| rng.random_range(-1.0..1.0));
        let out = net.forward(&x).output;
        let p = net.to_params();
        for s in 0..3 {
            let xs: Vec<f32> = x.column(s).iter().copied().collect();
            let y = p.forward(Activation::Relu, &xs);
            for o in 0..2 {
                assert!((y[o] - out[(o, s)]).abs() < 1e-5);
            }
        }
    }

    /// The forward pass written as plain loops in f64 over the documented layout (layer l:
    /// `W_l` out x in column-major, element (r, c) at `c * out + r`, then `b_l`), independent of
    /// nalgebra and of `mow_core::nn`.
    fn forward_by_loops(net: &Mlp, x: &[f32]) -> Vec<f64> {
        let s = &net.shape.0;
        let mut cur: Vec<f64> = x.iter().map(|&v| v as f64).collect();
        let mut off = 0;
        for l in 0..s.len() - 1 {
            let (i, o) = (s[l], s[l + 1]);
            let mut y = vec![0.0f64; o];
            for (r, yr) in y.iter_mut().enumerate() {
                let mut acc = net.params[off + i * o + r] as f64;
                for (c, xc) in cur.iter().enumerate() {
                    acc += net.params[off + c * o + r] as f64 * xc;
                }
                *yr = acc;
            }
            off += i * o + o;
            if l + 2 < s.len() {
                for v in y.iter_mut() {
                    *v = match net.activation {
                        Activation::Tanh => v.tanh(),
                        Activation::Relu => v.max(0.0),
                    };
                }
            }
            cur = y;
        }
        cur
    }

    #[test]
    fn forward_matches_plain_loops_at_the_trainers_sizes() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        for (shape, act) in [
            (vec![348, 64, 64, 17], Activation::Relu),
            (vec![348, 64, 64, 17], Activation::Tanh),
            (vec![348, 64, 1], Activation::Relu),
        ] {
            let mut net = Mlp::orthogonal(Shape(shape.clone()), act, 2f32.sqrt(), 1.0, &mut rng);
            // Non-zero biases, so that a bias read from the wrong place shows.
            net.params.iter_mut().for_each(|p| *p += rng.random_range(-0.05..0.05));
            for batch in [3, 300] {
                let x = DMatrix::<f32>::from_fn(348, batch, |_, _| rng.random_range(-3.0..3.0));
                let out = net.forward(&x).output;
                assert_eq!(out.shape(), (*shape.last().unwrap(), batch));
                for b in [0, batch / 2, batch - 1] {
                    let col: Vec<f32> = x.column(b).iter().copied().collect();
                    let want = forward_by_loops(&net, &col);
                    for (o, w) in want.iter().enumerate() {
                        let got = out[(o, b)] as f64;
                        assert!(
                            (got - w).abs() <= 1e-4 * (1.0 + w.abs()),
                            "{shape:?} {act:?} batch {batch} col {b} out {o}: {got} vs {w}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn adam_minimises_a_quadratic() {
        let mut p = vec![3.0f32, -2.0];
        let mut opt = Adam::new(2, 0.1, 1e-8);
        for _ in 0..500 {
            let g: Vec<f32> = p.iter().map(|x| 2.0 * x).collect();
            opt.step(&mut p, &g);
        }
        assert!(p.iter().all(|x| x.abs() < 1e-2), "{p:?}");
    }
}
