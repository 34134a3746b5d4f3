//! The trainer's frozen policy ([`PolicySnapshot`]): the weights and normaliser as exported,
//! evaluated on the trainer side with the same `mow_core::nn` functions the controller runs,
//! and encoded into a version-1 blob ([`PolicySnapshot::export`]) or, with int8 networks or
//! several policies, a version-2 set ([`export_set`]).
//!
//! Because both sides call one forward pass over the same f32 values, the actions, critic
//! values and `Y = W V` computed here equal those of `mow-policy` on the exported blob bit for bit
//! (`tests/blob_roundtrip.rs` checks it).

use mow_core::blob::v2::{self, Nested, PolicyEntry, PolicySet};
use mow_core::blob::{
    self, BlobError, Dense, Floats, Mlp, Net, Normaliser, ObjectiveMeta, PolicyBlob, Provenance, QDense, QMlp,
};
use mow_core::nn::{self, Activation, LayerRef};
use mow_core::quant::{I8s, LeI32s};
use rand::{Rng, SeedableRng};

use super::quantize::{LayerBytes, QuantMlp, QuantPolicy};
use crate::env::Robot;

/// One dense layer: `weight[i * outputs + o]` is the weight from input `i` to output `o`
/// (input-major, the layout of the blob and of `mow_core::nn::dense`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Linear {
    pub inputs: usize,
    pub outputs: usize,
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// A multilayer perceptron's parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MlpParams {
    pub layers: Vec<Linear>,
}

impl MlpParams {
    /// `sizes = [in, h1, ..., out]`, weights uniform in +-1/sqrt(fan_in) from `rng` (a plain
    /// initialisation for tests and benchmarks; training initialises its own networks).
    pub fn random(sizes: &[usize], rng: &mut impl Rng) -> MlpParams {
        let layers = sizes
            .windows(2)
            .map(|w| {
                let (i, o) = (w[0], w[1]);
                let k = 1.0 / (i as f32).sqrt();
                Linear {
                    inputs: i,
                    outputs: o,
                    weight: (0..i * o).map(|_| rng.random_range(-k..k)).collect(),
                    bias: (0..o).map(|_| rng.random_range(-k..k)).collect(),
                }
            })
            .collect();
        MlpParams { layers }
    }

    pub fn max_width(&self) -> usize {
        self.layers.iter().map(|l| l.outputs).max().unwrap_or(0)
    }

    /// The forward pass of `mow_core::nn` over these weights.
    pub fn forward(&self, act: Activation, x: &[f32]) -> Vec<f32> {
        let refs: Vec<LayerRef<'_, [f32]>> = self
            .layers
            .iter()
            .map(|l| LayerRef {
                inputs: l.inputs,
                outputs: l.outputs,
                weight: &l.weight[..],
                bias: &l.bias[..],
                layout: mow_core::nn::Layout::InputMajor,
            })
            .collect();
        let w = self.max_width();
        let (mut a, mut b) = (vec![0.0f32; w], vec![0.0f32; w]);
        nn::mlp_forward(&refs, act, x, &mut a, &mut b).to_vec()
    }
}

/// Provenance of a snapshot, owned.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SnapshotProvenance {
    pub env_id: String,
    pub algorithm: String,
    pub seed: u64,
    pub env_steps: u64,
}

impl SnapshotProvenance {
    /// The blob's provenance fields, borrowing these strings.
    fn wire<'s>(&'s self, project_version: &'s str) -> Provenance<'s> {
        Provenance {
            env_id: &self.env_id,
            algorithm: &self.algorithm,
            seed: self.seed,
            env_steps: self.env_steps,
            project_version,
        }
    }
}

/// Everything a blob carries, owned by the trainer.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PolicySnapshot {
    pub env: String,
    pub activation: Activation,
    pub obs_mean: Vec<f32>,
    pub obs_inv_std: Vec<f32>,
    pub obs_clip: f32,
    pub action_low: Vec<f32>,
    pub action_high: Vec<f32>,
    pub actor: MlpParams,
    pub log_std: Vec<f32>,
    pub critics: Vec<MlpParams>,
    /// I x I row-major, row-stochastic.
    pub w: Vec<f32>,
    pub value_scale: Vec<f32>,
    pub provenance: SnapshotProvenance,
    /// 0, or the objective count: the actor and the critics take the normalised observation,
    /// then a preference (`ppo-pref`; exported as format 3).
    #[serde(default)]
    pub preference_dim: usize,
}

fn le_bytes(xs: &[f32]) -> Vec<u8> {
    xs.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl PolicySnapshot {
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// The robot (`env` holds [`Robot::blob_id`]'s forms, or an old snapshot's name).
    pub fn kind(&self) -> Option<Robot> {
        Robot::from_blob_id(&self.env).ok()
    }

    pub fn num_objectives(&self) -> usize {
        self.critics.len()
    }

    /// A snapshot with random weights, the paper's network sizes (actor obs-64-64-act, critics
    /// obs-64-1), identity W and unit normaliser: for tests and benchmarks of the blob path.
    pub fn random(kind: Robot, seed: u64) -> PolicySnapshot {
        Self::random_with(kind, seed, false)
    }

    /// [`PolicySnapshot::random`], preference-conditioned when `conditioned` (the networks take
    /// obs + one weight per objective, as `--algo ppo-pref` trains them).
    pub fn random_with(kind: Robot, seed: u64, conditioned: bool) -> PolicySnapshot {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let (obs, act) = (kind.obs_dim, kind.nu);
        let n = kind.objectives().len();
        let pref = if conditioned { n } else { 0 };
        let mut w = vec![0.0f32; n * n];
        for i in 0..n {
            w[i * n + i] = 1.0;
        }
        let mut snap = PolicySnapshot {
            env: kind.blob_id(),
            activation: Activation::Relu,
            obs_mean: (0..obs).map(|_| rng.random_range(-1.0..1.0)).collect(),
            obs_inv_std: (0..obs).map(|_| rng.random_range(0.1..2.0)).collect(),
            obs_clip: 10.0,
            action_low: kind.ctrl_range.iter().map(|r| r.0 as f32).collect(),
            action_high: kind.ctrl_range.iter().map(|r| r.1 as f32).collect(),
            actor: MlpParams::random(&[obs, 64, 64, act], &mut rng),
            log_std: vec![-0.5; act],
            critics: (0..n).map(|_| MlpParams::random(&[obs, 64, 1], &mut rng)).collect(),
            w,
            value_scale: (0..n).map(|_| rng.random_range(0.5..5.0)).collect(),
            provenance: SnapshotProvenance {
                env_id: kind.blob_id(),
                algorithm: "random-init".into(),
                seed,
                env_steps: 0,
            },
            preference_dim: 0,
        };
        if conditioned {
            // The same networks as the plain snapshot of this seed, each first layer with the
            // preference's input rows appended (input-major: rows after the observation's), so
            // that the two blobs differ only by the preference (a fair comparison of their cost).
            let mut prng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x7072_6566);
            for net in std::iter::once(&mut snap.actor).chain(snap.critics.iter_mut()) {
                let first = &mut net.layers[0];
                let k = 1.0 / (first.inputs as f32).sqrt();
                first.weight.extend((0..pref * first.outputs).map(|_| prng.random_range(-k..k)));
                first.inputs += pref;
            }
            snap.preference_dim = pref;
        }
        snap
    }

    /// The observation as the networks see it: `clamp((x - mean) * inv_std, -clip, clip)`;
    /// for a preference-conditioned policy followed by the uniform preference (what
    /// `mow-policy` runs after boot).
    pub fn normalised(&self, obs: &[f32]) -> Vec<f32> {
        let k = self.preference_dim;
        obs.iter()
            .enumerate()
            .map(|(i, &o)| nn::normalise(o, self.obs_mean[i], self.obs_inv_std[i], self.obs_clip))
            .chain(std::iter::repeat_n(1.0 / k.max(1) as f32, k))
            .collect()
    }

    /// The deterministic action (mean, clipped to the bounds), as the controller computes it.
    pub fn act(&self, obs: &[f32]) -> Vec<f32> {
        let mean = self.actor.forward(self.activation(), &self.normalised(obs));
        mean.iter().enumerate().map(|(i, &u)| nn::clip_action(u, self.action_low[i], self.action_high[i])).collect()
    }

    /// Critic values V_j (the blob's critic units; x value_scale = original units).
    pub fn values(&self, obs: &[f32]) -> Vec<f32> {
        let x = self.normalised(obs);
        self.critics.iter().map(|c| c.forward(self.activation(), &x)[0]).collect()
    }

    /// `Y = W V`.
    pub fn monitor(&self, obs: &[f32]) -> Vec<f32> {
        let v = self.values(obs);
        let mut y = vec![0.0; v.len()];
        nn::mat_vec(&self.w[..], &v, &mut y);
        y
    }

    /// Encodes the snapshot as a version-1 blob. Objective metadata comes from the env's table.
    pub fn export(&self, project_version: &str) -> Result<Vec<u8>, BlobError> {
        if self.preference_dim > 0 {
            // Format 1 has no preference inputs: a conditioned policy is a one-policy format-3 set.
            return export_set(&[ExportEntry { snapshot: self, quant: None, evaluated: None }], project_version);
        }
        let kind = self.kind().ok_or(BlobError::BadValue { what: "env (unknown to this mow)" })?;
        let objectives = kind.objectives();
        if objectives.len() != self.critics.len() {
            return Err(BlobError::Shape { what: "critics", expected: objectives.len(), found: self.critics.len() });
        }
        // Byte buffers first; the blob borrows them.
        let mean = le_bytes(&self.obs_mean);
        let inv_std = le_bytes(&self.obs_inv_std);
        let low = le_bytes(&self.action_low);
        let high = le_bytes(&self.action_high);
        let log_std = le_bytes(&self.log_std);
        let w = le_bytes(&self.w);
        let scale = le_bytes(&self.value_scale);
        let mlp_bytes = |m: &MlpParams| -> Vec<(Vec<u8>, Vec<u8>)> {
            m.layers.iter().map(|l| (le_bytes(&l.weight), le_bytes(&l.bias))).collect()
        };
        let actor_bytes = mlp_bytes(&self.actor);
        let critic_bytes: Vec<_> = self.critics.iter().map(mlp_bytes).collect();
        let metas = object_metas(kind)?;
        let mut critics = heapless::Vec::new();
        for (c, b) in self.critics.iter().zip(&critic_bytes) {
            critics
                .push(mlp(c, b)?)
                .map_err(|_| BlobError::BadDims { what: "objective count", value: self.critics.len() })?;
        }
        let blob = PolicyBlob {
            provenance: self.provenance.wire(project_version),
            obs_dim: dim16("obs_dim", self.obs_mean.len())?,
            act_dim: dim16("act_dim", self.action_low.len())?,
            activation: self.activation(),
            objectives: metas,
            obs_norm: Normaliser { mean: floats(&mean), inv_std: floats(&inv_std), clip: self.obs_clip },
            action_low: floats(&low),
            action_high: floats(&high),
            actor: mlp(&self.actor, &actor_bytes)?,
            log_std: floats(&log_std),
            critics,
            w: floats(&w),
            value_scale: floats(&scale),
        };
        let raw: usize = [&mean, &inv_std, &low, &high, &log_std, &w, &scale].iter().map(|b| b.len()).sum::<usize>()
            + actor_bytes.iter().chain(critic_bytes.iter().flatten()).map(|(a, b)| a.len() + b.len()).sum::<usize>();
        let mut out = vec![0u8; blob::HEADER_LEN + raw + 4096];
        let n = blob::encode(&blob, &mut out)?;
        out.truncate(n);
        Ok(out)
    }
}

fn floats(b: &[u8]) -> Floats<'_> {
    Floats::from_le_bytes(b).expect("a Vec<f32> as bytes is whole f32s")
}

fn mlp<'b>(m: &MlpParams, bytes: &'b [(Vec<u8>, Vec<u8>)]) -> Result<Mlp<'b>, BlobError> {
    let mut layers = heapless::Vec::new();
    for (l, (wb, bb)) in m.layers.iter().zip(bytes) {
        let dense = Dense {
            inputs: dim16("layer inputs", l.inputs)?,
            outputs: dim16("layer outputs", l.outputs)?,
            weight: floats(wb),
            bias: floats(bb),
        };
        layers.push(dense).map_err(|_| BlobError::BadDims { what: "layer count", value: m.layers.len() })?;
    }
    Ok(Mlp { layers })
}

fn dim16(what: &'static str, x: usize) -> Result<u16, BlobError> {
    u16::try_from(x).map_err(|_| BlobError::BadDims { what, value: x })
}

fn object_metas(kind: Robot) -> Result<heapless::Vec<ObjectiveMeta<'static>, 8>, BlobError> {
    let objectives = kind.objectives();
    let mut metas = heapless::Vec::new();
    for o in objectives {
        metas
            .push(ObjectiveMeta { name: o.name, label: o.label, direction: o.direction, metric: o.metric })
            .map_err(|_| BlobError::BadDims { what: "objective count", value: objectives.len() })?;
    }
    Ok(metas)
}

/// One policy of a version-2 set: its snapshot, its int8 networks if quantised, and its
/// evaluated objective vector (one mean episode metric per objective) if measured.
pub struct ExportEntry<'s> {
    pub snapshot: &'s PolicySnapshot,
    pub quant: Option<&'s QuantPolicy>,
    pub evaluated: Option<Vec<f32>>,
}

fn qmlp<'b>(m: &QuantMlp, bytes: &'b [LayerBytes]) -> Result<QMlp<'b>, BlobError> {
    let mut layers = heapless::Vec::new();
    for (l, b) in m.layers.iter().zip(bytes) {
        let q = QDense {
            inputs: dim16("layer inputs", l.inputs)?,
            outputs: dim16("layer outputs", l.outputs)?,
            weight: I8s(&b.weight),
            bias: LeI32s::new(&b.bias).expect("whole i32s"),
            multiplier: LeI32s::new(&b.multiplier).expect("whole i32s"),
            shift: I8s(&b.shift),
            out_scale: floats(&b.out_scale),
        };
        layers.push(q).map_err(|_| BlobError::BadDims { what: "layer count", value: m.layers.len() })?;
    }
    Ok(QMlp { input_scale: m.input_scale, layers })
}

/// The postcard bytes of one set entry.
fn entry_bytes(e: &ExportEntry, project_version: &str) -> Result<Vec<u8>, BlobError> {
    let s = e.snapshot;
    let mean = le_bytes(&s.obs_mean);
    let inv_std = le_bytes(&s.obs_inv_std);
    let log_std = le_bytes(&s.log_std);
    let w = le_bytes(&s.w);
    let scale = le_bytes(&s.value_scale);
    let evaluated = le_bytes(e.evaluated.as_deref().unwrap_or(&[]));
    let f32_bytes = |m: &MlpParams| -> Vec<(Vec<u8>, Vec<u8>)> {
        m.layers.iter().map(|l| (le_bytes(&l.weight), le_bytes(&l.bias))).collect()
    };
    let q_bytes = |m: &QuantMlp| -> Vec<LayerBytes> { m.layers.iter().map(|l| l.bytes()).collect() };
    // Byte buffers of every network first (f32 or int8); the entry borrows them.
    let nets: Vec<&MlpParams> = std::iter::once(&s.actor).chain(&s.critics).collect();
    let qnets: Option<Vec<&QuantMlp>> = e.quant.map(|q| std::iter::once(&q.actor).chain(&q.critics).collect());
    let fb: Vec<Vec<(Vec<u8>, Vec<u8>)>> = match &qnets {
        None => nets.iter().map(|m| f32_bytes(m)).collect(),
        Some(_) => Vec::new(),
    };
    let qb: Vec<Vec<LayerBytes>> = qnets.as_ref().map(|q| q.iter().map(|m| q_bytes(m)).collect()).unwrap_or_default();
    let mut built: Vec<Net> = Vec::with_capacity(nets.len());
    match &qnets {
        None => {
            for (m, b) in nets.iter().zip(&fb) {
                built.push(Net::F32(mlp(m, b)?));
            }
        }
        Some(q) => {
            if q.len() != nets.len() {
                return Err(BlobError::Shape { what: "int8 networks", expected: nets.len(), found: q.len() });
            }
            for (m, b) in q.iter().zip(&qb) {
                built.push(Net::Int8(qmlp(m, b)?));
            }
        }
    }
    let mut it = built.into_iter();
    let actor = it.next().ok_or(BlobError::BadDims { what: "layer count", value: 0 })?;
    let mut critics = heapless::Vec::new();
    for c in it {
        critics.push(c).map_err(|_| BlobError::BadDims { what: "objective count", value: s.critics.len() })?;
    }
    let entry = PolicyEntry {
        provenance: s.provenance.wire(project_version),
        activation: s.activation(),
        obs_norm: Normaliser { mean: floats(&mean), inv_std: floats(&inv_std), clip: s.obs_clip },
        actor,
        log_std: floats(&log_std),
        critics,
        w: floats(&w),
        value_scale: floats(&scale),
        evaluated: floats(&evaluated),
    };
    let raw = 4 * (s.obs_mean.len() * 2 + s.log_std.len() + s.w.len() + s.value_scale.len() + 8)
        + fb.iter().flatten().map(|(a, b)| a.len() + b.len()).sum::<usize>()
        + qb.iter()
            .flatten()
            .map(|b| b.weight.len() + b.bias.len() + b.multiplier.len() + b.shift.len() + b.out_scale.len())
            .sum::<usize>();
    let mut out = vec![0u8; raw + 4096];
    let n = v2::encode_entry(&entry, &mut out)?;
    out.truncate(n);
    Ok(out)
}

/// A version-2 or -3 blob (`bytes`, unsigned) re-encoded as version 4: the same policies,
/// every network tensor 4-byte aligned and in the controllers' kernels' order (the same
/// numbers; `mow_core::blob::v4`). A version-1 blob is first made a one-policy set.
pub fn to_v4(bytes: &[u8]) -> Result<Vec<u8>, BlobError> {
    use mow_core::blob::Opened;
    let opened = blob::open(bytes)?;
    let set = match opened {
        Opened::V2(set) if set.layout == mow_core::nn::Layout::Blocked => return Ok(bytes.to_vec()),
        Opened::V2(set) => set,
        Opened::V1(_) => {
            let v2 = v1_as_set(bytes)?;
            return to_v4(&v2);
        }
    };
    let mut out = vec![0u8; bytes.len() * 2 + 4096];
    let n = mow_core::blob::v4::encode_set(&set, &mut out)?;
    out.truncate(n);
    Ok(out)
}

/// A version-1 blob as the one-policy version-2 set of the same networks.
fn v1_as_set(bytes: &[u8]) -> Result<Vec<u8>, BlobError> {
    let b = blob::decode(bytes)?;
    let entry = v2::PolicyEntry {
        provenance: b.provenance,
        activation: b.activation,
        obs_norm: b.obs_norm,
        actor: blob::Net::F32(b.actor.clone()),
        log_std: b.log_std,
        critics: b.critics.iter().cloned().map(blob::Net::F32).collect(),
        w: b.w,
        value_scale: b.value_scale,
        evaluated: Floats(mow_core::nn::LeF32s::EMPTY),
    };
    let mut body = vec![0u8; bytes.len() + 4096];
    let n = v2::encode_entry(&entry, &mut body)?;
    body.truncate(n);
    let mut policies = heapless::Vec::new();
    policies.push(Nested(&body)).map_err(|_| BlobError::BadDims { what: "policy count", value: 1 })?;
    let set = PolicySet {
        obs_dim: b.obs_dim,
        act_dim: b.act_dim,
        preference_dim: 0,
        objectives: b.objectives.clone(),
        action_low: b.action_low,
        action_high: b.action_high,
        policies,
        layout: mow_core::nn::Layout::InputMajor,
    };
    let mut out = vec![0u8; bytes.len() + 8192];
    let n = v2::encode_set(&set, &mut out)?;
    out.truncate(n);
    Ok(out)
}

/// Encodes `entries` as one version-2 blob. They must share the env (dims, objectives and action
/// bounds); with more than one, each needs its evaluated vector.
pub fn export_set(entries: &[ExportEntry], project_version: &str) -> Result<Vec<u8>, BlobError> {
    let first = entries.first().ok_or(BlobError::BadDims { what: "policy count", value: 0 })?.snapshot;
    let kind = first.kind().ok_or(BlobError::BadValue { what: "env (unknown to this mow)" })?;
    for e in entries {
        let s = e.snapshot;
        if s.env != first.env || s.action_low != first.action_low || s.action_high != first.action_high {
            return Err(BlobError::BadValue { what: "policies of a set (another env or other action bounds)" });
        }
        if s.preference_dim != first.preference_dim {
            return Err(BlobError::BadValue {
                what: "policies of a set (preference-conditioned and plain ones cannot share a set)",
            });
        }
    }
    let bodies = entries.iter().map(|e| entry_bytes(e, project_version)).collect::<Result<Vec<_>, _>>()?;
    let low = le_bytes(&first.action_low);
    let high = le_bytes(&first.action_high);
    let mut policies = heapless::Vec::new();
    for b in &bodies {
        policies.push(Nested(b)).map_err(|_| BlobError::BadDims { what: "policy count", value: bodies.len() })?;
    }
    let set = PolicySet {
        obs_dim: dim16("obs_dim", first.obs_mean.len())?,
        act_dim: dim16("act_dim", first.action_low.len())?,
        preference_dim: dim16("preference_dim", first.preference_dim)?,
        objectives: object_metas(kind)?,
        action_low: floats(&low),
        action_high: floats(&high),
        policies,
        layout: mow_core::nn::Layout::InputMajor,
    };
    let mut out = vec![0u8; blob::HEADER_LEN + bodies.iter().map(|b| b.len() + 8).sum::<usize>() + 4096];
    let n = v2::encode_set(&set, &mut out)?;
    out.truncate(n);
    Ok(out)
}
