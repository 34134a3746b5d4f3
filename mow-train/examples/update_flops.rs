//! How much of a PPO update is the first layers' two matrix products, and how fast this core
//! runs them (to tell what bounds `train_over_replay`).
//!
//! `cargo run --release -p mow-train --example update_flops -- [NETS] [OBS] [HIDDEN] [SAMPLES] [EPOCHS] [MINIBATCHES]`
//!
//! Defaults are Humanoid's PPO_MW: 6 networks (the actor and 5 critics) whose first layers
//! (OBS 348 -> HIDDEN 64) are stacked into one 384 x 348 matrix, a batch of 4,096 samples, 10
//! epochs of 32 minibatches, each minibatch split in two halves (`optimise`). Per half the
//! trainer computes `W_all * x` (forward) and `d_all * x^T` (the weights' gradient), both with
//! nalgebra as `algo::nn` does; this times the same two products at the same shapes, on one
//! thread, and prints their GFLOP/s and the seconds an update spends in them at that rate.
use nalgebra::{DMatrix, DMatrixView};
use std::time::Instant;

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("a whole number")).collect();
    let get = |i: usize, d: usize| args.get(i).copied().unwrap_or(d);
    let (nets, obs, hidden) = (get(0, 6), get(1, 348), get(2, 64));
    let (samples, epochs, minibatches) = (get(3, 4096), get(4, 10), get(5, 32));
    let rows = nets * hidden;
    let mb = samples / minibatches;
    let half = mb.div_ceil(2);
    let fill =
        |r: usize, c: usize, s: f32| DMatrix::<f32>::from_fn(r, c, |i, j| ((i * 31 + j * 17) % 97) as f32 * s - 0.5);
    let w_all = fill(rows, obs, 0.01);
    let x = fill(obs, half, 0.02);
    let d_all = fill(rows, half, 0.001);
    let calls = epochs * minibatches * 2;
    let flops_per_call = 2.0 * (rows * obs * half) as f64;
    let mut sink = 0.0f32;
    // Warm up, then time `calls` of each product: one update's worth.
    for _ in 0..20 {
        sink += (&w_all * &x)[(0, 0)];
    }
    let t = Instant::now();
    for _ in 0..calls {
        let z = &w_all * &x;
        sink += z[(0, 0)];
    }
    let fwd = t.elapsed().as_secs_f64();
    let xt = DMatrixView::from_slice_with_strides(x.as_slice(), half, obs, obs, 1);
    let mut gw = DMatrix::<f32>::zeros(rows, obs);
    let t = Instant::now();
    for _ in 0..calls {
        gw.gemm(1.0, &d_all, &xt, 0.0);
        sink += gw[(0, 0)];
    }
    let bwd = t.elapsed().as_secs_f64();
    let gf = |s: f64| calls as f64 * flops_per_call / s / 1e9;
    println!(
        "{nets} nets, {obs} -> {hidden}, {samples} samples, {epochs} epochs x {minibatches} minibatches, halves of {half}: \
         {calls} calls of each product, {:.2} GFLOP per update",
        2.0 * calls as f64 * flops_per_call / 1e9
    );
    println!("forward  W_all * x   : {fwd:.3} s per update, {:.1} GFLOP/s", gf(fwd));
    println!("gradient d_all * x^T : {bwd:.3} s per update, {:.1} GFLOP/s", gf(bwd));
    println!("both: {:.3} s per update (checksum {sink:.3})", fwd + bwd);
}
