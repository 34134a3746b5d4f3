//! The controller-side runtime of mow: loads one policy blob and evaluates the trained actor
//! and the W-weighted objective monitor `Y = W V`, with no heap and no panics.
//!
//! # Contract
//!
//! - [`Policy::from_signed_blob`] first checks the blob's Ed25519 signature against a trusted
//!   public key, then loads it as `from_blob` does.
//! - [`Policy::from_blob`] validates everything once: magic, format version, CRC-32, the
//!   postcard payload, every shape, every float, W's row-stochasticity, and the blob's dims
//!   against the caller's compile-time capacity. Any failure is a [`BlobError`].
//! - If `from_blob` returned `Ok`, [`Policy::act`], [`Policy::values`] and [`Policy::monitor`]
//!   never panic and never allocate. Their only failure modes are a wrong buffer length and a
//!   non-finite observation, both an [`EvalError`]; they never return NaN or infinite outputs.
//! - Weights are read in place from the blob bytes (which may sit in flash). RAM is the
//!   `Policy` value itself: the decoded layer descriptors plus activation scratch sized by the
//!   const generics (`OBS` observation entries, `WIDTH` hidden units, `OBJ` objectives).
//! - The arithmetic is `mow_core::nn`, the same function the trainer evaluates with, so a
//!   blob's actions equal the trainer's bit for bit.
//!
//! A non-finite observation entry is refused with [`EvalError::NonFiniteObservation`] (it names
//! the first bad index); the caller chooses the fallback (firmware-sim holds the last action).
#![no_std]
#![forbid(unsafe_code)]

use core::fmt;

pub use mow_core::blob::{BlobError, ObjectiveMeta, PolicyBlob, Provenance};
use mow_core::blob::{MAX_LAYERS, Mlp, decode};
use mow_core::nn::{self, F32Source, LayerRef, LeF32s};
pub use mow_core::objectives;

/// Errors of an evaluation after a successful load.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalError {
    /// The observation has the wrong number of entries.
    ObsLength { expected: usize, got: usize },
    /// An output buffer has the wrong number of entries.
    OutLength { what: &'static str, expected: usize, got: usize },
    /// Observation entry `index` is NaN or infinite; nothing was computed.
    NonFiniteObservation { index: usize },
    /// The network produced a non-finite value (possible only with extreme weights); the output
    /// buffer was left untouched.
    NonFiniteOutput,
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            EvalError::ObsLength { expected, got } => {
                write!(f, "observation has {got} entries, the policy expects {expected}")
            }
            EvalError::OutLength { what, expected, got } => {
                write!(f, "{what} buffer has {got} entries, expected {expected}")
            }
            EvalError::NonFiniteObservation { index } => {
                write!(f, "observation[{index}] is not finite; refused")
            }
            EvalError::NonFiniteOutput => {
                write!(f, "the network produced a non-finite output; refused")
            }
        }
    }
}

/// A loaded policy with its scratch. `OBS`, `ACT`, `WIDTH` and `OBJ` are the capacity a
/// controller build reserves; a blob that needs more is refused at load.
///
/// For Humanoid: `Policy<'static, 348, 17, 64, 5>`.
pub struct Policy<'a, const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize> {
    blob: PolicyBlob<'a>,
    x: [f32; OBS],
    h0: [f32; WIDTH],
    h1: [f32; WIDTH],
    v: [f32; OBJ],
}

fn capacity(what: &'static str, needed: usize, capacity: usize) -> Result<(), BlobError> {
    if needed > capacity {
        return Err(BlobError::ExceedsCapacity { what, needed, capacity });
    }
    Ok(())
}

fn layers<'m, 'a>(m: &'m Mlp<'a>) -> ([LayerRef<'m, LeF32s<'a>>; MAX_LAYERS], usize) {
    let empty = m.layers[0].weight.source();
    let mut out = [LayerRef { inputs: 0, outputs: 0, weight: empty, bias: empty }; MAX_LAYERS];
    for (o, l) in out.iter_mut().zip(m.layers.iter()) {
        *o = LayerRef {
            inputs: l.inputs as usize,
            outputs: l.outputs as usize,
            weight: l.weight.source(),
            bias: l.bias.source(),
        };
    }
    (out, m.layers.len())
}

impl<'a, const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize> Policy<'a, OBS, ACT, WIDTH, OBJ> {
    /// Decodes and validates `bytes` (see the crate contract). The weights stay in `bytes`.
    /// A signed blob loads too, without its signature being checked: a controller that must
    /// run only its own trainer's policies uses [`Policy::from_signed_blob`].
    pub fn from_blob(bytes: &'a [u8]) -> Result<Self, BlobError> {
        let blob = decode(bytes)?;
        capacity("obs_dim", blob.obs_dim as usize, OBS)?;
        capacity("act_dim", blob.act_dim as usize, ACT)?;
        capacity("objective count", blob.num_objectives(), OBJ)?;
        // The last layer of a network writes into scratch too: the actor's act_dim outputs and
        // each critic's single value.
        capacity("layer width", blob.max_width(), WIDTH)?;
        Ok(Policy { blob, x: [0.0; OBS], h0: [0.0; WIDTH], h1: [0.0; WIDTH], v: [0.0; OBJ] })
    }

    /// [`Policy::from_blob`] of a blob signed with the secret key of `public_key` (typically a
    /// `const` baked into the controller build): refuses an unsigned blob
    /// ([`BlobError::Unsigned`]), a blob signed by another key ([`BlobError::OtherSigner`]) and
    /// a blob with any byte of header or payload changed after signing
    /// ([`BlobError::BadSignature`]), before decoding anything.
    pub fn from_signed_blob(bytes: &'a [u8], public_key: &[u8; 32]) -> Result<Self, BlobError> {
        let body = mow_core::signature::verify(bytes, public_key)?;
        Self::from_blob(body)
    }

    pub fn obs_dim(&self) -> usize {
        self.blob.obs_dim as usize
    }
    pub fn act_dim(&self) -> usize {
        self.blob.act_dim as usize
    }
    pub fn num_objectives(&self) -> usize {
        self.blob.num_objectives()
    }
    /// Objective names, directions and metrics, in the order of V, Y and W.
    pub fn objectives(&self) -> &[ObjectiveMeta<'a>] {
        &self.blob.objectives
    }
    /// W's entry in row `i`, column `j` (`None` out of range).
    pub fn w(&self, i: usize, j: usize) -> Option<f32> {
        let n = self.num_objectives();
        if i >= n || j >= n {
            return None;
        }
        self.blob.w.get(i * n + j)
    }
    /// Scale that turns critic `j`'s value into the objective's own units.
    pub fn value_scale(&self, j: usize) -> Option<f32> {
        self.blob.value_scale.get(j)
    }
    pub fn provenance(&self) -> &Provenance<'a> {
        &self.blob.provenance
    }
    /// The decoded blob (shapes already validated).
    pub fn blob(&self) -> &PolicyBlob<'a> {
        &self.blob
    }

    /// Normalises `obs` into the scratch, refusing non-finite entries.
    fn load_obs(&mut self, obs: &[f32]) -> Result<(), EvalError> {
        let n = self.obs_dim();
        if obs.len() != n {
            return Err(EvalError::ObsLength { expected: n, got: obs.len() });
        }
        if let Some(index) = obs.iter().position(|x| !x.is_finite()) {
            return Err(EvalError::NonFiniteObservation { index });
        }
        let norm = &self.blob.obs_norm;
        let stats = norm.mean.iter().zip(norm.inv_std.iter());
        for ((xi, &o), (mean, inv_std)) in self.x.iter_mut().zip(obs).zip(stats) {
            *xi = nn::normalise(o, mean, inv_std, norm.clip);
        }
        Ok(())
    }

    /// The deterministic action for `obs`: the actor's mean, clipped to the action bounds.
    pub fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), EvalError> {
        let m = self.act_dim();
        if action.len() != m {
            return Err(EvalError::OutLength { what: "action", expected: m, got: action.len() });
        }
        self.load_obs(obs)?;
        let n = self.obs_dim();
        let (ls, count) = layers(&self.blob.actor);
        let mean = nn::mlp_forward(&ls[..count], self.blob.activation, &self.x[..n], &mut self.h0, &mut self.h1);
        if mean.iter().any(|x| !x.is_finite()) {
            return Err(EvalError::NonFiniteOutput);
        }
        let (lo, hi) = (self.blob.action_low.source(), self.blob.action_high.source());
        for (i, (a, &u)) in action.iter_mut().zip(mean).enumerate() {
            *a = nn::clip_action(u, lo.at(i), hi.at(i));
        }
        Ok(())
    }

    /// The critics' values `V_j(obs)` in the blob's critic units (multiply by
    /// [`Policy::value_scale`] for the objective's own units; PPO_MW blobs whose W works in
    /// original units have the scale folded into the critics and a scale of 1).
    pub fn values(&mut self, obs: &[f32], v: &mut [f32]) -> Result<(), EvalError> {
        let k = self.num_objectives();
        if v.len() != k {
            return Err(EvalError::OutLength { what: "values", expected: k, got: v.len() });
        }
        self.load_obs(obs)?;
        self.critic_values()?;
        v.copy_from_slice(&self.v[..k]);
        Ok(())
    }

    fn critic_values(&mut self) -> Result<(), EvalError> {
        let n = self.obs_dim();
        for (j, c) in self.blob.critics.iter().enumerate() {
            let (ls, count) = layers(c);
            let out = nn::mlp_forward(&ls[..count], self.blob.activation, &self.x[..n], &mut self.h0, &mut self.h1);
            let value = out[0];
            if !value.is_finite() {
                return Err(EvalError::NonFiniteOutput);
            }
            self.v[j] = value;
        }
        Ok(())
    }

    /// The on-board objective monitor: `V` and `Y = W V` (both in the critic units).
    pub fn monitor(&mut self, obs: &[f32], v: &mut [f32], y: &mut [f32]) -> Result<(), EvalError> {
        let k = self.num_objectives();
        if v.len() != k {
            return Err(EvalError::OutLength { what: "values", expected: k, got: v.len() });
        }
        if y.len() != k {
            return Err(EvalError::OutLength { what: "monitor", expected: k, got: y.len() });
        }
        self.load_obs(obs)?;
        self.critic_values()?;
        nn::mat_vec(self.blob.w.source(), &self.v[..k], y);
        if y.iter().any(|x| !x.is_finite()) {
            return Err(EvalError::NonFiniteOutput);
        }
        v.copy_from_slice(&self.v[..k]);
        Ok(())
    }
}
