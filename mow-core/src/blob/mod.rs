//! The policy blob: one byte string that carries trained policies from the trainer to a
//! controller. `docs/BLOB_FORMAT.md` specifies it byte by byte.
//!
//! Layout: a fixed 16-byte header, then a postcard-encoded payload: a [`PolicyBlob`] in format
//! version 1 (one f32 policy), a [`v2::PolicySet`] in version 2 (one or more policies, each with
//! f32 or int8 networks and its evaluated objective vector). [`open`] reads either and hands out
//! each policy as a version-independent [`PolicyView`].
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `MOWB` |
//! | 4 | 2 | format version, u16 little-endian (this module: 1) |
//! | 6 | 2 | reserved, 0 |
//! | 8 | 4 | payload length in bytes, u32 little-endian |
//! | 12 | 4 | CRC-32 (ISO-HDLC, the zlib/PNG CRC) of the payload, u32 little-endian |
//! | 16 | n | payload |
//!
//! The header never changes between versions; any change to the payload's schema or meaning
//! takes a new version number, and a loader refuses versions it does not know.
//!
//! Contract: [`open`] and [`decode`] never panic and never allocate, whatever the bytes; if they
//! return `Ok`, every shape in the blob chains, every array has the length its dims say, every
//! float is finite, W is row-stochastic, every int8 layer's bias and requantisation parameters
//! are in range, and the forward passes over it cannot index out of bounds or overflow.

pub mod v2;
pub mod v4;

use core::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::nn::{Activation, F32Source, Layout, LeF32s};
use crate::objectives::{Direction, EpisodeMetric, MAX_OBJECTIVES};
use crate::quant::{BIAS_LIMIT, I8s, LeI32s, MAX_SHIFT};

pub const MAGIC: [u8; 4] = *b"MOWB";
/// Format version 1: one f32 policy ([`PolicyBlob`]).
pub const FORMAT_VERSION: u16 = 1;
/// Format version 2: a set of policies, f32 or int8 ([`v2::PolicySet`]).
pub const FORMAT_VERSION_2: u16 = 2;
/// Format version 3: version 2 whose policies take a preference as input besides the
/// observation ([`v2::PolicySet::preference_dim`]; preference-conditioned policies).
pub const FORMAT_VERSION_3: u16 = 3;
/// Format version 4: version 3's set with every network tensor 4-byte aligned and in the
/// controllers' kernels' order ([`v4`], [`crate::nn::Layout::Blocked`]).
pub const FORMAT_VERSION_4: u16 = 4;
/// The newest version this build reads (it reads every version from 1 up to this one).
pub const LATEST_VERSION: u16 = FORMAT_VERSION_4;
pub const HEADER_LEN: usize = 16;
/// Most layers in one network (hidden layers + output layer).
pub const MAX_LAYERS: usize = 6;
/// Longest objective name or label, in bytes.
pub const MAX_NAME_LEN: usize = 32;
/// Largest tolerated `|sum_j w_ij - 1|` for a row of W.
pub const W_ROW_TOLERANCE: f32 = 1e-4;

/// Everything that can be wrong with a blob. One flat enum, as small as its cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlobError {
    /// Fewer bytes than the 16-byte header.
    TooShort { len: usize },
    /// The first four bytes are not `MOWB`: this is not a mow policy blob.
    BadMagic,
    /// A format version this build does not read (`supported` is the newest it reads; it reads
    /// every version from 1 up to it).
    UnsupportedVersion { found: u16, supported: u16 },
    /// The reserved header bytes are not zero.
    ReservedNotZero,
    /// The header's payload length disagrees with the bytes present (truncated or padded).
    LengthMismatch { declared: usize, actual: usize },
    /// The payload's CRC-32 disagrees with the header: the bytes were corrupted.
    CrcMismatch { stored: u32, computed: u32 },
    /// The payload is not a valid postcard encoding of its version's schema.
    Malformed,
    /// The payload decodes but bytes are left over after it.
    TrailingBytes,
    /// An array does not have the length its dims require.
    Shape { what: &'static str, expected: usize, found: usize },
    /// A dimension, layer count or objective count is zero or above the format's limits.
    BadDims { what: &'static str, value: usize },
    /// A float is NaN or infinite.
    NonFinite { what: &'static str, index: usize },
    /// A value breaks its documented constraint (see the field's docs).
    BadValue { what: &'static str },
    /// The blob needs more room than the caller's compile-time capacity.
    ExceedsCapacity { what: &'static str, needed: usize, capacity: usize },
    /// The output buffer of [`encode`] is too small.
    BufferTooSmall { capacity: usize },
    /// A signature was required but the blob has no signature trailer
    /// ([`crate::signature`]).
    Unsigned,
    /// Signed, but by another key than the trusted one (its first 8 bytes).
    OtherSigner { fingerprint: [u8; 8] },
    /// The signature does not match the bytes: they were changed after signing.
    BadSignature,
}

impl fmt::Display for BlobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            BlobError::TooShort { len } => {
                write!(f, "blob is {len} bytes, shorter than its 16-byte header")
            }
            BlobError::BadMagic => write!(f, "not a mow policy blob (magic is not MOWB)"),
            BlobError::UnsupportedVersion { found, supported } => {
                write!(
                    f,
                    "blob format version {found} is not supported (this build reads versions 1 to {supported}); re-export the policy with a matching mow"
                )
            }
            BlobError::ReservedNotZero => write!(f, "blob header's reserved bytes are not zero (corrupt header)"),
            BlobError::LengthMismatch { declared, actual } => {
                write!(
                    f,
                    "blob header declares a {declared}-byte payload but {actual} bytes follow (truncated or padded)"
                )
            }
            BlobError::CrcMismatch { stored, computed } => {
                write!(f, "blob is corrupt: payload CRC-32 is {computed:08x}, header says {stored:08x}")
            }
            BlobError::Malformed => write!(f, "blob payload is not a valid encoding of its format version"),
            BlobError::TrailingBytes => write!(f, "blob payload has bytes after its end"),
            BlobError::Shape { what, expected, found } => {
                write!(f, "blob field {what} has {found} entries, expected {expected}")
            }
            BlobError::BadDims { what, value } => {
                write!(f, "blob {what} is {value}, outside the format's limits")
            }
            BlobError::NonFinite { what, index } => {
                write!(f, "blob field {what}[{index}] is not finite")
            }
            BlobError::BadValue { what } => write!(f, "blob field {what} is invalid"),
            BlobError::ExceedsCapacity { what, needed, capacity } => {
                write!(
                    f,
                    "blob needs {what} = {needed}, but this build's capacity is {capacity}; rebuild the firmware with a larger capacity or export a smaller policy"
                )
            }
            BlobError::BufferTooSmall { capacity } => {
                write!(f, "output buffer of {capacity} bytes is too small for the blob")
            }
            BlobError::Unsigned => write!(f, "blob is not signed (export it with --sign KEY)"),
            BlobError::OtherSigner { fingerprint } => {
                write!(f, "blob is signed by another key (fingerprint ")?;
                for b in fingerprint {
                    write!(f, "{b:02x}")?;
                }
                write!(f, "), not the trusted one")
            }
            BlobError::BadSignature => {
                write!(f, "blob signature does not match its bytes: the blob was changed after signing")
            }
        }
    }
}

/// The standard error trait (in `core`, so no_std callers and `?` into `Box<dyn Error>` work).
impl core::error::Error for BlobError {}

/// An array of `f32`s in the payload: postcard bytes (varint length in bytes, then the values
/// as little-endian IEEE-754 binary32), borrowed in place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Floats<'a>(pub LeF32s<'a>);

impl<'a> Floats<'a> {
    /// Wraps little-endian bytes; `None` unless their length is a multiple of 4.
    pub fn from_le_bytes(bytes: &'a [u8]) -> Option<Self> {
        LeF32s::new(bytes).map(Floats)
    }
    pub fn len(&self) -> usize {
        self.0.len()
    }
    pub fn is_empty(&self) -> bool {
        self.0.len() == 0
    }
    pub fn get(&self, i: usize) -> Option<f32> {
        (i < self.len()).then(|| self.0.at(i))
    }
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        self.0.iter()
    }
    pub fn source(&self) -> &LeF32s<'a> {
        &self.0
    }
}

impl Serialize for Floats<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(self.0.bytes())
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for Floats<'a> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let bytes: &'de [u8] = <&'de [u8]>::deserialize(d)?;
        LeF32s::new(bytes)
            .map(Floats)
            .ok_or_else(|| serde::de::Error::custom("float array length is not a multiple of 4"))
    }
}

/// One dense layer: `inputs x outputs` weights stored input-major (`weight[i * outputs + o]` is
/// the weight from input `i` to output `o`, i.e. the matrix W of `y = W x + b` in column-major
/// order) and `outputs` biases.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dense<'a> {
    pub inputs: u16,
    pub outputs: u16,
    #[serde(borrow)]
    pub weight: Floats<'a>,
    #[serde(borrow)]
    pub bias: Floats<'a>,
}

/// A multilayer perceptron: hidden layers use the blob's activation, the last is linear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mlp<'a> {
    #[serde(borrow)]
    pub layers: heapless::Vec<Dense<'a>, MAX_LAYERS>,
}

impl Mlp<'_> {
    pub fn input_dim(&self) -> usize {
        self.layers.first().map_or(0, |l| l.inputs as usize)
    }
    pub fn output_dim(&self) -> usize {
        self.layers.last().map_or(0, |l| l.outputs as usize)
    }
    /// The widest layer output (the scratch a forward pass needs).
    pub fn max_width(&self) -> usize {
        self.layers.iter().map(|l| l.outputs as usize).max().unwrap_or(0)
    }
    /// Multiply-adds of one forward pass.
    pub fn macs(&self) -> usize {
        self.layers.iter().fold(0usize, |n, l| n.saturating_add((l.inputs as usize).saturating_mul(l.outputs as usize)))
    }
}

/// One int8 dense layer (format v2; the arithmetic is [`crate::quant`]). `weight` is
/// `inputs x outputs` int8 values input-major, as [`Dense`]; `bias` is `outputs` int32 values
/// in the accumulator's scale, each within `+-2^30`. A hidden layer has `multiplier` (int32,
/// `>= 0`) and `shift` (`1..=62`) per output and an empty `out_scale`; the output layer has
/// empty `multiplier` and `shift` and a finite f32 `out_scale` per output.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QDense<'a> {
    pub inputs: u16,
    pub outputs: u16,
    #[serde(borrow)]
    pub weight: I8s<'a>,
    #[serde(borrow)]
    pub bias: LeI32s<'a>,
    #[serde(borrow)]
    pub multiplier: LeI32s<'a>,
    #[serde(borrow)]
    pub shift: I8s<'a>,
    #[serde(borrow)]
    pub out_scale: Floats<'a>,
}

/// An int8 MLP: the normalised observation is quantised with `input_scale` (finite, > 0),
/// hidden layers are ReLU in int8, the last layer's output is real (f32).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QMlp<'a> {
    pub input_scale: f32,
    #[serde(borrow)]
    pub layers: heapless::Vec<QDense<'a>, MAX_LAYERS>,
}

/// A network of format v2: f32 (variant 0, as in v1) or int8 (variant 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// No heap to box the larger variant into; both are a few hundred bytes of descriptors.
#[allow(clippy::large_enum_variant)]
pub enum Net<'a> {
    #[serde(borrow)]
    F32(Mlp<'a>),
    #[serde(borrow)]
    Int8(QMlp<'a>),
}

impl Net<'_> {
    /// `"f32"` or `"int8"`: the weight type.
    pub fn weight_type(&self) -> &'static str {
        match self {
            Net::F32(_) => "f32",
            Net::Int8(_) => "int8",
        }
    }
    fn widths(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (f, q) = match self {
            Net::F32(m) => (Some(m.layers.iter().map(|l| (l.inputs as usize, l.outputs as usize))), None),
            Net::Int8(m) => (None, Some(m.layers.iter().map(|l| (l.inputs as usize, l.outputs as usize)))),
        };
        f.into_iter().flatten().chain(q.into_iter().flatten())
    }
    pub fn layer_count(&self) -> usize {
        self.widths().count()
    }
    pub fn input_dim(&self) -> usize {
        self.widths().next().map_or(0, |(i, _)| i)
    }
    pub fn output_dim(&self) -> usize {
        self.widths().last().map_or(0, |(_, o)| o)
    }
    /// The widest layer output (the scratch a forward pass needs).
    pub fn max_width(&self) -> usize {
        self.widths().map(|(_, o)| o).max().unwrap_or(0)
    }
    /// Multiply-adds of one forward pass.
    pub fn macs(&self) -> usize {
        self.widths().fold(0usize, |n, (i, o)| n.saturating_add(i.saturating_mul(o)))
    }
    /// `(inputs, outputs)` of every layer, in order.
    pub fn shape(&self) -> heapless::Vec<(usize, usize), MAX_LAYERS> {
        self.widths().collect()
    }
}

/// Name, direction and episode metric of one objective (see [`crate::objectives`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectiveMeta<'a> {
    pub name: &'a str,
    pub label: &'a str,
    pub direction: Direction,
    pub metric: EpisodeMetric,
}

/// The observation normaliser frozen at export: `clamp((x - mean) * inv_std, -clip, clip)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normaliser<'a> {
    #[serde(borrow)]
    pub mean: Floats<'a>,
    /// `1 / sqrt(var + eps)`, computed once by the trainer with [`crate::nn::inv_std`].
    #[serde(borrow)]
    pub inv_std: Floats<'a>,
    /// Positive.
    pub clip: f32,
}

/// Where the policy came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Provenance<'a> {
    /// Gymnasium id of the training env, e.g. `Humanoid-v5`.
    pub env_id: &'a str,
    /// `ppo`, `ppo-mw`, `ppo-ccs`, `ppo-linear`.
    pub algorithm: &'a str,
    pub seed: u64,
    pub env_steps: u64,
    /// The mow version that exported it.
    pub project_version: &'a str,
}

/// The version-1 payload. Field order is wire order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyBlob<'a> {
    #[serde(borrow)]
    pub provenance: Provenance<'a>,
    pub obs_dim: u16,
    pub act_dim: u16,
    /// Activation of every hidden layer of the actor and of the critics.
    pub activation: Activation,
    /// I objectives, 1..=8, in the order of the critics and of W's rows and columns.
    #[serde(borrow)]
    pub objectives: heapless::Vec<ObjectiveMeta<'a>, MAX_OBJECTIVES>,
    #[serde(borrow)]
    pub obs_norm: Normaliser<'a>,
    /// Actuator bounds the deterministic action is clipped to; `low <= high`.
    #[serde(borrow)]
    pub action_low: Floats<'a>,
    #[serde(borrow)]
    pub action_high: Floats<'a>,
    /// The actor's mean network: obs_dim -> ... -> act_dim.
    #[serde(borrow)]
    pub actor: Mlp<'a>,
    /// State-independent log standard deviation of the Gaussian actor (act_dim). The deployed
    /// action is the mean; this is carried for inspection and for resuming training.
    #[serde(borrow)]
    pub log_std: Floats<'a>,
    /// One critic per objective: obs_dim -> ... -> 1, values in normalised reward units.
    #[serde(borrow)]
    pub critics: heapless::Vec<Mlp<'a>, MAX_OBJECTIVES>,
    /// W, I x I row-major, row-stochastic: w_ij >= 0, each row sums to 1 (within 1e-4).
    #[serde(borrow)]
    pub w: Floats<'a>,
    /// Per-objective scale (> 0): critic value x scale = value in the objective's own units.
    #[serde(borrow)]
    pub value_scale: Floats<'a>,
}

impl<'a> PolicyBlob<'a> {
    pub fn num_objectives(&self) -> usize {
        self.objectives.len()
    }

    /// Widest layer of any network (activation scratch needed by a forward pass).
    pub fn max_width(&self) -> usize {
        self.critics.iter().map(Mlp::max_width).fold(self.actor.max_width(), usize::max)
    }

    /// Checks every structural and numeric constraint of the format (see the module contract).
    pub fn validate(&self) -> Result<(), BlobError> {
        check_v1(&PolicyView::from(self.clone()))
    }
}

/// The fields every version shares: dims, objectives, action bounds.
pub(crate) fn check_shared(
    obs: usize,
    act: usize,
    objectives: &[ObjectiveMeta],
    action_low: &Floats,
    action_high: &Floats,
) -> Result<(), BlobError> {
    if obs == 0 {
        return Err(BlobError::BadDims { what: "obs_dim", value: 0 });
    }
    if act == 0 {
        return Err(BlobError::BadDims { what: "act_dim", value: 0 });
    }
    if objectives.is_empty() {
        return Err(BlobError::BadDims { what: "objective count", value: 0 });
    }
    for o in objectives {
        if o.name.is_empty() || o.name.len() > MAX_NAME_LEN || o.label.len() > MAX_NAME_LEN {
            return Err(BlobError::BadValue { what: "objective name" });
        }
    }
    shape("action_low", action_low, act)?;
    shape("action_high", action_high, act)?;
    finite("action_low", action_low)?;
    finite("action_high", action_high)?;
    if action_low.iter().zip(action_high.iter()).any(|(l, h)| l > h) {
        return Err(BlobError::BadValue { what: "action bounds (low > high)" });
    }
    Ok(())
}

pub(crate) fn check_normaliser(norm: &Normaliser, obs: usize) -> Result<(), BlobError> {
    shape("obs_norm.mean", &norm.mean, obs)?;
    shape("obs_norm.inv_std", &norm.inv_std, obs)?;
    finite("obs_norm.mean", &norm.mean)?;
    finite("obs_norm.inv_std", &norm.inv_std)?;
    if !(norm.clip.is_finite() && norm.clip > 0.0) {
        return Err(BlobError::BadValue { what: "obs_norm.clip" });
    }
    Ok(())
}

/// W (I x I, row-stochastic) and the value scales (I, > 0).
pub(crate) fn check_w_and_scales(w: &Floats, value_scale: &Floats, n_obj: usize) -> Result<(), BlobError> {
    let cells = n_obj.checked_mul(n_obj).ok_or(BlobError::BadDims { what: "objective count", value: n_obj })?;
    shape("w", w, cells)?;
    finite("w", w)?;
    for i in 0..n_obj {
        let mut sum = 0.0f32;
        for j in 0..n_obj {
            // In range: i, j < n_obj and w holds n_obj^2 entries (checked above).
            let x = w.0.at(i.saturating_mul(n_obj).saturating_add(j));
            if x < 0.0 {
                return Err(BlobError::BadValue { what: "w (negative entry)" });
            }
            sum += x;
        }
        if (sum - 1.0).abs() > W_ROW_TOLERANCE {
            return Err(BlobError::BadValue { what: "w (a row does not sum to 1)" });
        }
    }
    shape("value_scale", value_scale, n_obj)?;
    finite("value_scale", value_scale)?;
    if value_scale.iter().any(|s| s <= 0.0) {
        return Err(BlobError::BadValue { what: "value_scale (must be > 0)" });
    }
    Ok(())
}

/// One policy as a controller runs it, whatever the format version: v1's single policy, or one
/// entry of a v2 set with the set's shared fields. Produced by [`Opened::policy`], validated.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyView<'a> {
    pub provenance: Provenance<'a>,
    pub obs_dim: u16,
    pub act_dim: u16,
    pub activation: Activation,
    pub objectives: heapless::Vec<ObjectiveMeta<'a>, MAX_OBJECTIVES>,
    pub obs_norm: Normaliser<'a>,
    pub action_low: Floats<'a>,
    pub action_high: Floats<'a>,
    pub actor: Net<'a>,
    pub log_std: Floats<'a>,
    pub critics: heapless::Vec<Net<'a>, MAX_OBJECTIVES>,
    pub w: Floats<'a>,
    pub value_scale: Floats<'a>,
    /// The policy's objective vector measured at export (one mean episode metric per objective,
    /// every objective maximised), or empty when none was recorded (always empty in v1).
    pub evaluated: Floats<'a>,
    /// 0, or the number of objectives: the actor and the critics take the normalised
    /// observation followed by a preference over the objectives (version 3).
    pub preference_dim: u16,
    /// The order of every network's weights (version 4: [`Layout::Blocked`]).
    pub layout: Layout,
}

impl PolicyView<'static> {
    /// No policy: every array empty, no objective and no network layer. What a loader holds
    /// before its first blob, so that a controller can keep the loader in static storage from
    /// reset on and boot into it in place (`mow_policy::Policy::load`).
    pub const EMPTY: PolicyView<'static> = PolicyView {
        provenance: Provenance { env_id: "", algorithm: "", seed: 0, env_steps: 0, project_version: "" },
        obs_dim: 0,
        act_dim: 0,
        activation: Activation::Relu,
        objectives: heapless::Vec::new(),
        obs_norm: Normaliser { mean: Floats(LeF32s::EMPTY), inv_std: Floats(LeF32s::EMPTY), clip: 0.0 },
        action_low: Floats(LeF32s::EMPTY),
        action_high: Floats(LeF32s::EMPTY),
        actor: Net::F32(Mlp { layers: heapless::Vec::new() }),
        log_std: Floats(LeF32s::EMPTY),
        critics: heapless::Vec::new(),
        w: Floats(LeF32s::EMPTY),
        value_scale: Floats(LeF32s::EMPTY),
        evaluated: Floats(LeF32s::EMPTY),
        preference_dim: 0,
        layout: Layout::InputMajor,
    };
}

impl PolicyView<'_> {
    /// Whether the networks take a preference as input besides the observation.
    pub fn is_conditioned(&self) -> bool {
        self.preference_dim > 0
    }
    /// Inputs of the actor and of every critic: the observation, then the preference.
    pub fn net_inputs(&self) -> usize {
        (self.obs_dim as usize).saturating_add(self.preference_dim as usize)
    }
    pub fn num_objectives(&self) -> usize {
        self.objectives.len()
    }
    /// Widest layer of any network.
    pub fn max_width(&self) -> usize {
        self.critics.iter().map(Net::max_width).fold(self.actor.max_width(), usize::max)
    }
}

impl<'a> From<PolicyBlob<'a>> for PolicyView<'a> {
    fn from(b: PolicyBlob<'a>) -> Self {
        PolicyView {
            provenance: b.provenance,
            obs_dim: b.obs_dim,
            act_dim: b.act_dim,
            activation: b.activation,
            objectives: b.objectives,
            obs_norm: b.obs_norm,
            action_low: b.action_low,
            action_high: b.action_high,
            actor: Net::F32(b.actor),
            log_std: b.log_std,
            critics: b.critics.into_iter().map(Net::F32).collect(),
            w: b.w,
            value_scale: b.value_scale,
            evaluated: Floats(LeF32s::EMPTY),
            preference_dim: 0,
            layout: Layout::InputMajor,
        }
    }
}

/// A decoded and validated blob of any supported version.
#[derive(Clone, Debug, PartialEq)]
// No heap to box into; an `Opened` lives on the stack only while a blob is loaded.
#[allow(clippy::large_enum_variant)]
pub enum Opened<'a> {
    V1(PolicyBlob<'a>),
    V2(v2::PolicySet<'a>),
}

impl<'a> Opened<'a> {
    pub fn version(&self) -> u16 {
        match self {
            Opened::V1(_) => FORMAT_VERSION,
            Opened::V2(s) => s.version(),
        }
    }
    /// Number of policies (1 for v1).
    pub fn policy_count(&self) -> usize {
        match self {
            Opened::V1(_) => 1,
            Opened::V2(s) => s.policies.len(),
        }
    }
    pub fn obs_dim(&self) -> usize {
        match self {
            Opened::V1(b) => b.obs_dim as usize,
            Opened::V2(s) => s.obs_dim as usize,
        }
    }
    pub fn act_dim(&self) -> usize {
        match self {
            Opened::V1(b) => b.act_dim as usize,
            Opened::V2(s) => s.act_dim as usize,
        }
    }
    pub fn objectives(&self) -> &[ObjectiveMeta<'a>] {
        match self {
            Opened::V1(b) => &b.objectives,
            Opened::V2(s) => &s.objectives,
        }
    }
    /// Policy `i` (`0..policy_count()`), decoded and validated against the set; for a blob that
    /// [`open`] accepted this fails only for `i` out of range.
    pub fn policy(&self, i: usize) -> Result<PolicyView<'a>, BlobError> {
        match self {
            Opened::V1(b) if i == 0 => Ok(PolicyView::from(b.clone())),
            Opened::V1(_) => Err(BlobError::BadDims { what: "policy index", value: i }),
            Opened::V2(s) => s.policy(i),
        }
    }
}

/// Decodes and validates a blob of any version this build reads (a signed blob's trailer is
/// set aside, not verified), borrowing every array in place from `bytes`.
pub fn open(bytes: &[u8]) -> Result<Opened<'_>, BlobError> {
    let body = crate::signature::split(bytes).map_or(bytes, |(body, _, _)| body);
    let header = read_header(body)?;
    match header.version {
        FORMAT_VERSION => decode(body).map(Opened::V1),
        _ => v2::decode_set(body).map(Opened::V2),
    }
}

/// A cursor over postcard bytes that decodes a policy in place (the loaders' path, for a
/// controller's small stack): the small fields through postcard itself, the networks, their
/// layers and the critics element by element into the [`PolicyView`] that holds them, so no
/// whole entry or view is ever built on the stack and moved.
pub(crate) struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Reader { rest: bytes }
    }

    /// The next value of type `T`, as postcard encodes it.
    pub(crate) fn take<T: Deserialize<'a>>(&mut self) -> Result<T, BlobError> {
        let (v, rest) = postcard::take_from_bytes::<T>(self.rest).map_err(|_| BlobError::Malformed)?;
        self.rest = rest;
        Ok(v)
    }

    /// A sequence's length, read exactly as postcard's sequence decoder reads it (a varint of
    /// the pointer's width), at most `capacity`.
    pub(crate) fn seq_len(&mut self, capacity: usize) -> Result<usize, BlobError> {
        #[cfg(target_pointer_width = "64")]
        let n = self.take::<u64>()? as usize;
        #[cfg(not(target_pointer_width = "64"))]
        let n = self.take::<u32>()? as usize;
        if n > capacity {
            return Err(BlobError::Malformed);
        }
        Ok(n)
    }

    /// Every byte read.
    pub(crate) fn finish(self) -> Result<(), BlobError> {
        if self.rest.is_empty() { Ok(()) } else { Err(BlobError::TrailingBytes) }
    }
}

/// An f32 network's layers (postcard: their count, then each [`Dense`]) into `m`.
pub(crate) fn mlp_into<'a>(r: &mut Reader<'a>, m: &mut Mlp<'a>) -> Result<(), BlobError> {
    let n = r.seq_len(MAX_LAYERS)?;
    m.layers.clear();
    for _ in 0..n {
        m.layers.push(r.take::<Dense>()?).map_err(|_| BlobError::Malformed)?;
    }
    Ok(())
}

/// An empty f32 network, the placeholder a network is decoded into.
pub(crate) const NO_NET: Net<'static> = Net::F32(Mlp { layers: heapless::Vec::new() });

/// Decodes a version-1 blob into `view` in place and validates it as [`decode`] does (a signed
/// blob's trailer set aside, not verified). On an error `view` holds a partial decode.
pub fn decode_into<'a>(bytes: &'a [u8], view: &mut PolicyView<'a>) -> Result<(), BlobError> {
    let bytes = crate::signature::split(bytes).map_or(bytes, |(body, _, _)| body);
    let header = read_header(bytes)?;
    if header.version != FORMAT_VERSION {
        return Err(BlobError::UnsupportedVersion { found: header.version, supported: FORMAT_VERSION });
    }
    // The order of PolicyBlob's fields.
    let mut r = Reader::new(payload(bytes));
    view.provenance = r.take()?;
    view.obs_dim = r.take()?;
    view.act_dim = r.take()?;
    view.activation = r.take()?;
    view.objectives = r.take()?;
    view.obs_norm = r.take()?;
    view.action_low = r.take()?;
    view.action_high = r.take()?;
    view.actor = NO_NET;
    if let Net::F32(m) = &mut view.actor {
        mlp_into(&mut r, m)?;
    }
    view.log_std = r.take()?;
    let n = r.seq_len(MAX_OBJECTIVES)?;
    view.critics.clear();
    for _ in 0..n {
        view.critics.push(NO_NET).map_err(|_| BlobError::Malformed)?;
        if let Some(Net::F32(m)) = view.critics.last_mut() {
            mlp_into(&mut r, m)?;
        }
    }
    view.w = r.take()?;
    view.value_scale = r.take()?;
    r.finish()?;
    view.evaluated = Floats(LeF32s::EMPTY);
    view.preference_dim = 0;
    view.layout = Layout::InputMajor;
    check_v1(view)
}

/// The checks of a version-1 policy (see the module contract), on its view.
fn check_v1(v: &PolicyView) -> Result<(), BlobError> {
    let obs = v.obs_dim as usize;
    let act = v.act_dim as usize;
    let n_obj = v.objectives.len();
    check_shared(obs, act, &v.objectives, &v.action_low, &v.action_high)?;
    check_normaliser(&v.obs_norm, obs)?;
    let mlp = |what, n: &Net, outputs| match n {
        Net::F32(m) => check_mlp(what, m, obs, outputs, Layout::InputMajor),
        Net::Int8(_) => Err(BlobError::BadValue { what: "network type (version 1 holds f32 networks)" }),
    };
    mlp("actor", &v.actor, act)?;
    shape("log_std", &v.log_std, act)?;
    finite("log_std", &v.log_std)?;
    if v.critics.len() != n_obj {
        return Err(BlobError::Shape { what: "critics", expected: n_obj, found: v.critics.len() });
    }
    for c in &v.critics {
        mlp("critic", c, 1)?;
    }
    check_w_and_scales(&v.w, &v.value_scale, n_obj)
}

pub(crate) fn check_net(
    what: &'static str,
    net: &Net,
    activation: Activation,
    inputs: usize,
    outputs: usize,
    layout: Layout,
) -> Result<(), BlobError> {
    check_net_shapes(what, net, activation, inputs, outputs, layout)?;
    if layout == Layout::Blocked {
        v4::check_padding(net)?;
    }
    Ok(())
}

fn check_net_shapes(
    what: &'static str,
    net: &Net,
    activation: Activation,
    inputs: usize,
    outputs: usize,
    layout: Layout,
) -> Result<(), BlobError> {
    match net {
        Net::F32(m) => check_mlp(what, m, inputs, outputs, layout),
        Net::Int8(m) => {
            if activation != Activation::Relu {
                return Err(BlobError::BadValue { what: "activation (int8 networks need relu)" });
            }
            if !(m.input_scale.is_finite() && m.input_scale > 0.0) {
                return Err(BlobError::BadValue { what: "input_scale (must be finite and > 0)" });
            }
            if m.layers.is_empty() {
                return Err(BlobError::BadDims { what: "layer count", value: 0 });
            }
            let last = m.layers.len().saturating_sub(1); // not empty: checked above
            let mut prev = inputs;
            for (k, l) in m.layers.iter().enumerate() {
                let (i, o) = (l.inputs as usize, l.outputs as usize);
                if i != prev {
                    return Err(BlobError::Shape { what, expected: prev, found: i });
                }
                if o == 0 {
                    return Err(BlobError::BadDims { what: "layer width", value: 0 });
                }
                let weights = match layout {
                    Layout::InputMajor => cells(i, o)?,
                    Layout::Blocked => {
                        crate::quant::tiled_len(i, o).ok_or(BlobError::BadDims { what: "layer size", value: o })?
                    }
                };
                len("layer weight", l.weight.len(), weights)?;
                len("layer bias", l.bias.len(), o)?;
                if l.bias.iter().any(|b| !(-BIAS_LIMIT..=BIAS_LIMIT).contains(&b)) {
                    return Err(BlobError::BadValue { what: "int8 bias (beyond +-2^30)" });
                }
                let (mults, shifts, scales) = if k == last { (0, 0, o) } else { (o, o, 0) };
                len("layer multiplier", l.multiplier.len(), mults)?;
                len("layer shift", l.shift.len(), shifts)?;
                len("layer out_scale", l.out_scale.len(), scales)?;
                if l.multiplier.iter().any(|m| m < 0) {
                    return Err(BlobError::BadValue { what: "int8 multiplier (negative)" });
                }
                if l.shift.iter().any(|n| !(1..=MAX_SHIFT as i8).contains(&n)) {
                    return Err(BlobError::BadValue { what: "int8 shift (outside 1..=62)" });
                }
                finite("layer out_scale", &l.out_scale)?;
                prev = o;
            }
            if prev != outputs {
                return Err(BlobError::Shape { what, expected: outputs, found: prev });
            }
            Ok(())
        }
    }
}

/// `inputs x outputs` weights of a layer; a product beyond `usize` (possible on a 32-bit core:
/// two u32 widths) is refused, never wrapped into a length that a short array would match.
fn cells(inputs: usize, outputs: usize) -> Result<usize, BlobError> {
    inputs.checked_mul(outputs).ok_or(BlobError::BadDims { what: "layer size", value: outputs })
}

fn len(what: &'static str, found: usize, expected: usize) -> Result<(), BlobError> {
    if found != expected {
        return Err(BlobError::Shape { what, expected, found });
    }
    Ok(())
}

pub(crate) fn shape(what: &'static str, f: &Floats, expected: usize) -> Result<(), BlobError> {
    if f.len() != expected {
        return Err(BlobError::Shape { what, expected, found: f.len() });
    }
    Ok(())
}

pub(crate) fn finite(what: &'static str, f: &Floats) -> Result<(), BlobError> {
    match f.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(BlobError::NonFinite { what, index }),
        None => Ok(()),
    }
}

fn check_mlp(what: &'static str, m: &Mlp, inputs: usize, outputs: usize, layout: Layout) -> Result<(), BlobError> {
    if m.layers.is_empty() {
        return Err(BlobError::BadDims { what: "layer count", value: 0 });
    }
    let mut prev = inputs;
    for l in &m.layers {
        let (i, o) = (l.inputs as usize, l.outputs as usize);
        if i != prev {
            return Err(BlobError::Shape { what, expected: prev, found: i });
        }
        if o == 0 {
            return Err(BlobError::BadDims { what: "layer width", value: 0 });
        }
        let weights = match layout {
            Layout::InputMajor => cells(i, o)?,
            Layout::Blocked => {
                crate::nn::blocked_len(i, o).ok_or(BlobError::BadDims { what: "layer size", value: o })?
            }
        };
        shape("layer weight", &l.weight, weights)?;
        shape("layer bias", &l.bias, o)?;
        finite("layer weight", &l.weight)?;
        finite("layer bias", &l.bias)?;
        prev = o;
    }
    if prev != outputs {
        return Err(BlobError::Shape { what, expected: outputs, found: prev });
    }
    Ok(())
}

const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// CRC-32 (ISO-HDLC: polynomial 0x04C11DB7 reflected, init and final XOR 0xFFFFFFFF).
pub fn crc32(bytes: &[u8]) -> u32 {
    CRC32.checksum(bytes)
}

/// The header fields of a blob, read without decoding the payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    pub version: u16,
    pub payload_len: usize,
    pub crc32: u32,
}

/// Reads and checks the header: length, magic, version, reserved bytes, payload length and CRC.
/// On `Ok`, `&bytes[HEADER_LEN..]` is the intact payload.
pub fn read_header(bytes: &[u8]) -> Result<Header, BlobError> {
    let Some((head, payload)) = bytes.split_first_chunk::<HEADER_LEN>() else {
        return Err(BlobError::TooShort { len: bytes.len() });
    };
    // Constant indices into the 16-byte array: checked by the compiler.
    if head[0..4] != MAGIC {
        return Err(BlobError::BadMagic);
    }
    let version = u16::from_le_bytes([head[4], head[5]]);
    if !(FORMAT_VERSION..=LATEST_VERSION).contains(&version) {
        return Err(BlobError::UnsupportedVersion { found: version, supported: LATEST_VERSION });
    }
    if head[6] != 0 || head[7] != 0 {
        return Err(BlobError::ReservedNotZero);
    }
    let payload_len = u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as usize;
    let actual = payload.len();
    if payload_len != actual {
        return Err(BlobError::LengthMismatch { declared: payload_len, actual });
    }
    let stored = u32::from_le_bytes([head[12], head[13], head[14], head[15]]);
    let computed = crc32(payload);
    if stored != computed {
        return Err(BlobError::CrcMismatch { stored, computed });
    }
    Ok(Header { version, payload_len, crc32: stored })
}

/// The payload after the header (empty when `bytes` is shorter than a header; callers have
/// read the header first).
pub(crate) fn payload(bytes: &[u8]) -> &[u8] {
    bytes.get(HEADER_LEN..).unwrap_or_default()
}

/// Decodes and validates a version-1 blob, borrowing every array in place from `bytes` (a
/// version-2 blob is [`BlobError::UnsupportedVersion`] here; [`open`] reads every version).
///
/// A signed blob ([`crate::signature`]) decodes too: its trailer is set aside, not verified
/// (`mow_policy::Policy::from_signed_blob` verifies).
pub fn decode(bytes: &[u8]) -> Result<PolicyBlob<'_>, BlobError> {
    let bytes = crate::signature::split(bytes).map_or(bytes, |(body, _, _)| body);
    let mut v = PolicyView::EMPTY;
    decode_into(bytes, &mut v)?;
    let mut critics = heapless::Vec::new();
    for c in v.critics {
        if let Net::F32(m) = c {
            // As many as the view held: the same capacity.
            critics.push(m).map_err(|_| BlobError::Malformed)?;
        }
    }
    let Net::F32(actor) = v.actor else { return Err(BlobError::Malformed) };
    Ok(PolicyBlob {
        provenance: v.provenance,
        obs_dim: v.obs_dim,
        act_dim: v.act_dim,
        activation: v.activation,
        objectives: v.objectives,
        obs_norm: v.obs_norm,
        action_low: v.action_low,
        action_high: v.action_high,
        actor,
        log_std: v.log_std,
        critics,
        w: v.w,
        value_scale: v.value_scale,
    })
}

/// Validates `blob` and writes header + payload into `out`; returns the blob's length.
pub fn encode(blob: &PolicyBlob, out: &mut [u8]) -> Result<usize, BlobError> {
    blob.validate()?;
    write_blob(FORMAT_VERSION, blob, out)
}

/// Header + postcard payload of `value` into `out`.
pub(crate) fn write_blob<T: Serialize>(version: u16, value: &T, out: &mut [u8]) -> Result<usize, BlobError> {
    let capacity = out.len();
    let Some((_, body)) = out.split_first_chunk_mut::<HEADER_LEN>() else {
        return Err(BlobError::BufferTooSmall { capacity });
    };
    let n = postcard::to_slice(value, body).map_err(|_| BlobError::BufferTooSmall { capacity })?.len();
    seal(version, out, n)
}

/// Writes the header of the `n`-byte payload that follows it in `out` (magic, `version`,
/// length, CRC-32); returns the blob's length.
pub(crate) fn seal(version: u16, out: &mut [u8], n: usize) -> Result<usize, BlobError> {
    let capacity = out.len();
    let Some((head, body)) = out.split_first_chunk_mut::<HEADER_LEN>() else {
        return Err(BlobError::BufferTooSmall { capacity });
    };
    let crc = crc32(body.get(..n).ok_or(BlobError::BufferTooSmall { capacity })?);
    let mut h = [0u8; HEADER_LEN];
    for (dst, src) in h.iter_mut().zip(MAGIC.iter().chain(&version.to_le_bytes()).chain(&[0, 0])) {
        *dst = *src;
    }
    for (dst, src) in h.iter_mut().skip(8).zip((n as u32).to_le_bytes().iter().chain(&crc.to_le_bytes())) {
        *dst = *src;
    }
    *head = h;
    // n <= capacity - HEADER_LEN: the payload's n bytes are after the header (checked above).
    Ok(n.saturating_add(HEADER_LEN))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_layer_size_beyond_usize_is_refused_not_wrapped() {
        // On a 32-bit core two u32 widths can multiply past usize; a wrapped product could
        // equal a short array's length. Here the same at the host's width.
        assert_eq!(cells(usize::MAX, 2), Err(BlobError::BadDims { what: "layer size", value: 2 }));
        #[cfg(target_pointer_width = "64")]
        assert_eq!(cells(1 << 16, (1 << 16) + 1), Ok((1usize << 32) + (1 << 16)));
        assert_eq!(payload(&[0; 3]), &[] as &[u8]);
        assert_eq!(payload(&[7; HEADER_LEN + 2]), &[7, 7]);
    }
}
