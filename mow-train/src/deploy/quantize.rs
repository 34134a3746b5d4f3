//! Post-training int8 quantisation of a frozen policy (`export --quantize int8`), calibrated on
//! real observations of the policy's own closed loop.
//!
//! Per network (the actor and each critic), following the full-integer scheme of
//! `mow_core::quant` (TFLite's, symmetric):
//!
//! - input scale `s_x = max |x| / 127` over the calibration set's normalised observations;
//! - per output channel `o` of every layer, weight scale `s_w,o = max_i |w_io| / 127`, weights
//!   `round(w / s_w,o)`, bias `round(b_o / (s_in s_w,o))` in int32;
//! - per hidden layer, activation scale `s_out = max activation / 127`, the largest ReLU output
//!   the f32 network produces on the calibration set ("min-max" calibration); the requantisation
//!   factor `s_in s_w,o / s_out` becomes an int32 multiplier and a shift;
//! - the output layer's `s_in s_w,o` is kept as an f32 per output.
//!
//! Calibration observations come from running the f32 policy deterministically (reset seeds
//! from [`CALIBRATION_SEED`]); they are disjoint from `eval`'s seeds (1000..) and from the
//! held-out seeds of [`compare_actions`] ([`CHECK_SEED`]). A preference-conditioned policy's
//! networks take the preference after the observation: its closed loop runs episode `e` at
//! preference `e mod P` of [`calibration_preferences`] (the simplex's corners, its centre and
//! the midpoints of its edges, so every weight spans [0, 1]), and each calibration input is the
//! normalised observation followed by its episode's preference; the held-out comparison
//! cycles through the same preferences. `mow-policy` quantises the preference with the
//! observation's input scale.

use mow_core::nn::Activation;
use mow_core::quant::{self, BIAS_LIMIT, I8s, LeI32s, Q_MAX, QLayerRef};

use super::eval::HostPolicy;
use super::policy::{MlpParams, PolicySnapshot};
use crate::env::{Env, EnvError};

/// First reset seed of the calibration episodes.
pub const CALIBRATION_SEED: u64 = 2000;
/// First reset seed of the held-out episodes the int8 actions are compared on.
pub const CHECK_SEED: u64 = 3000;

/// One int8 layer, owned (see `mow_core::blob::QDense` for the meaning of each field).
#[derive(Clone, Debug, PartialEq)]
pub struct QuantLayer {
    pub inputs: usize,
    pub outputs: usize,
    pub weight: Vec<i8>,
    pub bias: Vec<i32>,
    /// Hidden layers: per output; empty for the output layer.
    pub multiplier: Vec<i32>,
    pub shift: Vec<u8>,
    /// Output layer: per output; empty for hidden layers.
    pub out_scale: Vec<f32>,
}

/// An int8 network, owned.
#[derive(Clone, Debug, PartialEq)]
pub struct QuantMlp {
    pub input_scale: f32,
    pub layers: Vec<QuantLayer>,
}

/// The int8 actor and critics of one policy.
#[derive(Clone, Debug, PartialEq)]
pub struct QuantPolicy {
    pub actor: QuantMlp,
    pub critics: Vec<QuantMlp>,
}

fn max_abs(xs: impl Iterator<Item = f32>) -> f32 {
    xs.fold(0.0f32, |m, x| m.max(x.abs()))
}

/// A positive scale for a tensor whose largest magnitude is `m` (an all-zero tensor gets 1/127,
/// any scale represents it).
fn scale_of(m: f32) -> f32 {
    if m > 0.0 && m.is_finite() { m / Q_MAX as f32 } else { 1.0 / Q_MAX as f32 }
}

fn q8(x: f32) -> i8 {
    x.round().clamp(-(Q_MAX as f32), Q_MAX as f32) as i8
}

/// Quantises `m` (hidden layers ReLU) on the normalised calibration inputs `calib`.
pub fn quantize_mlp(m: &MlpParams, calib: &[Vec<f32>]) -> QuantMlp {
    let input_scale = scale_of(max_abs(calib.iter().flatten().copied()));
    // The f32 activations of every layer over the calibration set, layer by layer.
    let mut acts: Vec<Vec<f32>> = calib.to_vec();
    let mut s_in = input_scale;
    let last = m.layers.len() - 1;
    let mut layers = Vec::with_capacity(m.layers.len());
    for (k, l) in m.layers.iter().enumerate() {
        let (ni, no) = (l.inputs, l.outputs);
        let s_w: Vec<f32> = (0..no).map(|o| scale_of(max_abs((0..ni).map(|i| l.weight[i * no + o])))).collect();
        let weight: Vec<i8> = (0..ni * no).map(|j| q8(l.weight[j] / s_w[j % no])).collect();
        let bias: Vec<i32> = (0..no)
            .map(|o| {
                let b = (l.bias[o] as f64 / (s_in as f64 * s_w[o] as f64)).round();
                b.clamp(-(BIAS_LIMIT as f64), BIAS_LIMIT as f64) as i32
            })
            .collect();
        let one = MlpParams { layers: vec![l.clone()] };
        let next: Vec<Vec<f32>> = acts
            .iter()
            .map(|x| {
                let y = one.forward(Activation::Relu, x);
                if k == last { y } else { y.into_iter().map(|v| Activation::Relu.apply(v)).collect() }
            })
            .collect();
        let (multiplier, shift, out_scale) = if k == last {
            (Vec::new(), Vec::new(), (0..no).map(|o| s_in * s_w[o]).collect())
        } else {
            let s_out = scale_of(max_abs(next.iter().flatten().copied()));
            let (mult, sh): (Vec<i32>, Vec<u8>) =
                (0..no).map(|o| quant::multiplier_of(s_in as f64 * s_w[o] as f64 / s_out as f64)).unzip();
            s_in = s_out;
            (mult, sh, Vec::new())
        };
        layers.push(QuantLayer { inputs: ni, outputs: no, weight, bias, multiplier, shift, out_scale });
        acts = next;
    }
    QuantMlp { input_scale, layers }
}

/// Little-endian bytes of each array of a layer, in the order of `QLayerRef`'s fields.
pub(crate) struct LayerBytes {
    pub weight: Vec<u8>,
    pub bias: Vec<u8>,
    pub multiplier: Vec<u8>,
    pub shift: Vec<u8>,
    pub out_scale: Vec<u8>,
}

impl QuantLayer {
    pub(crate) fn bytes(&self) -> LayerBytes {
        LayerBytes {
            weight: self.weight.iter().map(|&w| w as u8).collect(),
            bias: self.bias.iter().flat_map(|b| b.to_le_bytes()).collect(),
            multiplier: self.multiplier.iter().flat_map(|b| b.to_le_bytes()).collect(),
            shift: self.shift.clone(),
            out_scale: self.out_scale.iter().flat_map(|b| b.to_le_bytes()).collect(),
        }
    }
}

impl QuantMlp {
    /// The int8 forward pass of `mow_core::quant` on the normalised observation `x`.
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let bytes: Vec<LayerBytes> = self.layers.iter().map(QuantLayer::bytes).collect();
        let refs: Vec<QLayerRef<'_>> = self
            .layers
            .iter()
            .zip(&bytes)
            .map(|(l, b)| QLayerRef {
                inputs: l.inputs,
                outputs: l.outputs,
                weight: I8s(&b.weight),
                bias: LeI32s::new(&b.bias).expect("whole i32s"),
                multiplier: LeI32s::new(&b.multiplier).expect("whole i32s"),
                shift: I8s(&b.shift),
                out_scale: mow_core::nn::LeF32s::new(&b.out_scale).expect("whole f32s"),
                layout: mow_core::nn::Layout::InputMajor,
            })
            .collect();
        let w = self.layers.iter().map(|l| l.outputs).max().unwrap_or(0);
        let out_dim = self.layers.last().map_or(0, |l| l.outputs);
        let (mut qx, mut a, mut b) = (vec![0i8; x.len()], vec![0i8; w], vec![0i8; w]);
        let mut out = vec![0.0f32; out_dim];
        quant::qmlp_forward(&refs, self.input_scale, x, &mut qx, &mut a, &mut b, &mut out);
        out
    }
}

/// Quantises every network of `snap` on `calib` (normalised observations).
pub fn quantize_policy(snap: &PolicySnapshot, calib: &[Vec<f32>]) -> Result<QuantPolicy, String> {
    if snap.activation() != Activation::Relu {
        return Err(format!(
            "--quantize int8 needs ReLU hidden layers; this policy uses {} (train with --activation relu)",
            snap.activation.name()
        ));
    }
    if calib.is_empty() {
        return Err("--quantize int8 needs at least one calibration observation".into());
    }
    Ok(QuantPolicy {
        actor: quantize_mlp(&snap.actor, calib),
        critics: snap.critics.iter().map(|c| quantize_mlp(c, calib)).collect(),
    })
}

/// The preferences a conditioned policy is calibrated and checked at, over `k` objectives:
/// the corners e_i, the centre, then the midpoints (e_i + e_j) / 2.
pub fn calibration_preferences(k: usize) -> Vec<Vec<f32>> {
    let corner = |i: usize| (0..k).map(|j| if i == j { 1.0 } else { 0.0 }).collect::<Vec<f32>>();
    let mut out: Vec<Vec<f32>> = (0..k).map(corner).collect();
    out.push(vec![1.0 / k as f32; k]);
    for i in 0..k {
        for j in i + 1..k {
            out.push((0..k).map(|m| if m == i || m == j { 0.5 } else { 0.0 }).collect());
        }
    }
    out
}

/// One closed-loop step: the raw (f32) observation and the preference the policy acted on
/// (empty for a policy that takes none).
pub type Sample = (Vec<f32>, Vec<f32>);

/// Raw (f32) observations of `steps` steps of `blob`'s deterministic closed loop, episodes reset
/// with seeds `seed, seed + 1, ...` (the last episode is cut at `steps`); for a
/// preference-conditioned blob, episode `e` at preference `e mod P` of
/// [`calibration_preferences`], which each sample carries.
pub fn closed_loop_observations(blob: &[u8], steps: usize, seed: u64) -> Result<Vec<Sample>, String> {
    let mut policy = HostPolicy::from_blob(blob).map_err(|e| e.to_string())?;
    let prefs =
        if policy.is_conditioned() { calibration_preferences(policy.num_objectives()) } else { vec![Vec::new()] };
    let kind = crate::env::Robot::from_blob_id(policy.provenance().env_id)?;
    let mut env = Env::new(kind).map_err(|e: EnvError| e.to_string())?;
    let act = policy.act_dim();
    let mut out = Vec::with_capacity(steps);
    let mut obs = vec![0.0f64; env.obs_dim()];
    let (mut action, mut action64) = (vec![0.0f32; act], vec![0.0f64; act]);
    let mut episode = 0;
    while out.len() < steps {
        env.reset(Some(seed + episode), &mut obs).map_err(|e| e.to_string())?;
        let pref = &prefs[episode as usize % prefs.len()];
        if !pref.is_empty() {
            policy.set_preference(pref).map_err(|e| e.to_string())?;
        }
        episode += 1;
        loop {
            let o32: Vec<f32> = obs.iter().map(|&x| x as f32).collect();
            policy.act(&o32, &mut action).map_err(|e| match e {
                mow_policy::EvalError::NonFiniteOutput => crate::text::NON_FINITE_NETWORK.to_string(),
                e => e.to_string(),
            })?;
            out.push((o32, pref.clone()));
            if out.len() >= steps {
                break;
            }
            for (a, &b) in action64.iter_mut().zip(&action) {
                *a = b as f64;
            }
            if env.step(&action64, &mut obs).map_err(|e| e.to_string())?.done() {
                break;
            }
        }
    }
    Ok(out)
}

/// How far two blobs' actions are apart on the same observations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActionGap {
    pub observations: usize,
    /// Largest `|a - b|` over every observation and actuator.
    pub max_abs: f32,
    /// Mean `|a - b|` over every observation and actuator.
    pub mean_abs: f64,
}

/// The actions of blobs `a` and `b` (through `mow-policy`) on `samples`, each at its own
/// preference when it carries one.
pub fn compare_actions(a: &[u8], b: &[u8], samples: &[Sample]) -> Result<ActionGap, String> {
    let mut pa = HostPolicy::from_blob(a).map_err(|e| e.to_string())?;
    let mut pb = HostPolicy::from_blob(b).map_err(|e| e.to_string())?;
    let m = pa.act_dim();
    let (mut ua, mut ub) = (vec![0.0f32; m], vec![0.0f32; m]);
    let (mut max_abs, mut sum, mut n) = (0.0f32, 0.0f64, 0usize);
    for (o, pref) in samples {
        if !pref.is_empty() {
            pa.set_preference(pref).map_err(|e| e.to_string())?;
            pb.set_preference(pref).map_err(|e| e.to_string())?;
        }
        pa.act(o, &mut ua).map_err(|e| e.to_string())?;
        pb.act(o, &mut ub).map_err(|e| e.to_string())?;
        for (x, y) in ua.iter().zip(&ub) {
            let d = (x - y).abs();
            max_abs = max_abs.max(d);
            sum += d as f64;
            n += 1;
        }
    }
    Ok(ActionGap { observations: samples.len(), max_abs, mean_abs: sum / n.max(1) as f64 })
}
