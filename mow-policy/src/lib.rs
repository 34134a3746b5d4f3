//! The controller-side runtime of mow: loads a policy blob (format v1, or v2 with one or more
//! f32 or int8 policies) and evaluates the trained actor and the W-weighted objective monitor
//! `Y = W V`, with no heap and no panics.
//!
//! # Contract
//!
//! - [`Policy::from_signed_blob`] first checks the blob's Ed25519 signature against a trusted
//!   public key, then loads it as `from_blob` does.
//! - [`Policy::from_blob`] validates everything once: magic, format version, CRC-32, the
//!   postcard payload, every shape, every float, W's row-stochasticity, and the blob's dims
//!   against the caller's compile-time capacity. Any failure is a [`BlobError`].
//! - If `from_blob` returned `Ok`, [`Policy::act`], [`Policy::values`], [`Policy::monitor`],
//!   their `*_last_obs` forms, [`Policy::select`] and [`Policy::select_index`] never panic and
//!   never allocate. Their only failure modes are a wrong buffer length, a non-finite
//!   observation (or, for `*_last_obs`, none loaded), all an [`EvalError`]; they never return
//!   NaN or infinite outputs.
//! - Weights are read in place from the blob bytes (which may sit in flash). RAM is the
//!   `Policy` value itself: the decoded layer descriptors plus activation scratch sized by the
//!   const generics (`OBS` observation entries, `WIDTH` hidden units, `OBJ` objectives).
//! - The arithmetic is `mow_core::nn` (f32) and `mow_core::quant` (int8, integer-only between
//!   the input and the output layer), the same functions the trainer evaluates with, so a
//!   blob's actions equal the trainer's bit for bit.
//! - A v2 blob with several policies runs one at a time: the first after loading, another after
//!   [`Policy::select`] (the policy whose evaluated objective vector maximises a preference's dot
//!   product) or [`Policy::select_index`]. Switching decodes the chosen policy from the blob again
//!   (microseconds to a few milliseconds, no allocation); RAM does not grow with the set.
//!
//! - A preference-conditioned policy (format v3) takes the preference over the objectives as
//!   input after the normalised observation: [`Policy::set_preference`] validates and holds
//!   it (uniform after boot and after a switch), nothing is decoded, and every later call
//!   acts on it.
//!
//! A non-finite observation entry is refused with [`EvalError::NonFiniteObservation`] (it names
//! the first bad index); the caller chooses the fallback (firmware-sim holds the last action).
#![no_std]
#![forbid(unsafe_code)]
// No panic paths in the library (a controller must not reset on bad input): no indexing or slicing that can fail, no unwrap,
// expect or panic, no integer arithmetic that can overflow. Tests may use them.
#![cfg_attr(
    not(test),
    deny(
        clippy::indexing_slicing,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::arithmetic_side_effects
    )
)]

use core::fmt;

use mow_core::blob::v2::{self, MAX_POLICIES, PolicySet};
pub use mow_core::blob::{BlobError, Net, ObjectiveMeta, PolicyView, Provenance};
use mow_core::blob::{FORMAT_VERSION, MAX_LAYERS, Mlp, QMlp, read_header};
use mow_core::nn::{self, Activation, F32Source, LayerRef, Layout, LeF32s};
pub use mow_core::objectives;
use mow_core::quant::{self, I8s, InputQuantizer, LeI32s, QLayerRef};

/// Errors of an evaluation or a policy switch after a successful load.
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
    /// A preference has the wrong number of entries (one per objective).
    PreferenceLength { expected: usize, got: usize },
    /// Preference entry `index` is NaN or infinite.
    NonFinitePreference { index: usize },
    /// There is no policy `index` in this blob (it holds `count`).
    NoSuchPolicy { index: usize, count: usize },
    /// There is no objective (critic) `index` in this blob (it has `count`).
    NoSuchObjective { index: usize, count: usize },
    /// A `*_last_obs` call with no observation loaded (none since boot or the last policy
    /// switch, or the last one was refused).
    NoObservation,
    /// [`Policy::set_preference`] on a policy that takes no preference (not
    /// preference-conditioned: a set chooses by [`Policy::select`] instead).
    NotConditioned,
    /// No blob has been loaded into this [`Policy::empty`] loader yet.
    NoPolicy,
    /// Preference weight `index` is negative.
    NegativePreference { index: usize },
    /// The preference's weights do not sum to 1 (within 1e-3); `sum_millis` is the sum x 1000,
    /// truncated.
    PreferenceSum { sum_millis: i64 },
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
            EvalError::PreferenceLength { expected, got } => {
                write!(f, "preference has {got} weights, the blob has {expected} objectives")
            }
            EvalError::NonFinitePreference { index } => {
                write!(f, "preference weight {index} is not finite")
            }
            EvalError::NoSuchObjective { index, count } => {
                write!(f, "no objective {index} in this blob (it has {count}: 0 to {})", count.saturating_sub(1))
            }
            EvalError::NoSuchPolicy { index, count } => {
                write!(f, "no policy {index} in this blob (it holds {count}: 0 to {})", count.saturating_sub(1))
            }
            EvalError::NoObservation => {
                write!(f, "no observation loaded since boot or the last policy switch")
            }
            EvalError::NotConditioned => {
                write!(f, "this policy takes no preference (it is not preference-conditioned)")
            }
            EvalError::NoPolicy => write!(f, "no policy loaded (load a blob first)"),
            EvalError::NegativePreference { index } => write!(f, "preference weight {index} is negative"),
            EvalError::PreferenceSum { sum_millis } => {
                write!(f, "preference weights sum to {}.{:03}, not 1", sum_millis / 1000, (sum_millis % 1000).abs())
            }
        }
    }
}

/// The standard error trait (in `core`, so no_std callers and `?` into `Box<dyn Error>` work).
impl core::error::Error for EvalError {}

/// A loaded policy with its scratch. `OBS`, `ACT`, `WIDTH` and `OBJ` are the capacity a
/// controller build reserves; a blob that needs more is refused at load.
///
/// For Humanoid: `Policy<'static, 348, 17, 64, 5>`.
pub struct Policy<'a, const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize> {
    /// A v2 blob's set (the other policies are decoded from it on a switch); `None` for v1,
    /// whose one policy is `view`.
    set: Option<PolicySet<'a>>,
    view: PolicyView<'a>,
    selected: usize,
    /// Each policy's evaluated objective vector (zeros when the blob has none).
    vectors: [[f32; OBJ]; MAX_POLICIES],
    x: [f32; OBS],
    h0: [f32; WIDTH],
    h1: [f32; WIDTH],
    qx: [i8; OBS],
    q0: [i8; WIDTH],
    q1: [i8; WIDTH],
    v: [f32; OBJ],
    /// A blob has been loaded ([`Policy::empty`] has none).
    booted: bool,
    /// `x` holds the normalised observation of the last accepted call (the `*_last_obs`
    /// methods reuse it).
    loaded: bool,
    /// The bits of the input scale `qx` holds `x` quantised with (None: not quantised since
    /// `x` was loaded): the int8 networks of a policy share one scale, so the observation is
    /// quantised once a tick, not once per network.
    q_scale: Option<u32>,
    /// The selected policy's input quantiser as thresholds (its actor's scale; the critics
    /// share it): exact, and no soft-float division on a core without an FPU.
    quantizer: InputQuantizer,
    /// A preference-conditioned policy's current preference (its first `preference_dim`
    /// entries; uniform after boot and after a switch): the networks' inputs after the
    /// observation.
    preference: [f32; OBJ],
    qp: [i8; OBJ],
    /// `qx` expanded for the pair kernel of a build that has one (`quant::PAIR_KERNEL`), for
    /// format-4 networks: once a tick, read by every network's first layer.
    qpairs: Pairs<OBS>,
}

/// Twice `N` i16s at a 4-byte aligned address (the pair kernel loads them two words at a
/// time): room for the observation and a preference after it.
#[derive(Clone, Copy)]
#[repr(C, align(4))]
struct Pairs<const N: usize>([[i16; 2]; N]);

/// The preference a conditioned policy starts with: every objective weighted alike.
fn uniform<const OBJ: usize>(k: usize) -> [f32; OBJ] {
    let mut p = [0.0f32; OBJ];
    for x in p.iter_mut().take(k) {
        *x = 1.0 / k as f32;
    }
    p
}

fn capacity(what: &'static str, needed: usize, capacity: usize) -> Result<(), BlobError> {
    if needed > capacity {
        return Err(BlobError::ExceedsCapacity { what, needed, capacity });
    }
    Ok(())
}

/// A policy's dims against the build's capacity; its evaluated vector into `row`.
fn check_capacity<const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize>(
    view: &PolicyView,
    row: &mut [f32; OBJ],
) -> Result<(), BlobError> {
    capacity("obs_dim", view.obs_dim as usize, OBS)?;
    capacity("act_dim", view.act_dim as usize, ACT)?;
    capacity("objective count", view.num_objectives(), OBJ)?;
    // The last layer of a network writes into scratch too: the actor's act_dim outputs and each
    // critic's single value.
    capacity("layer width", view.max_width(), WIDTH)?;
    for (r, e) in row.iter_mut().zip(view.evaluated.iter()) {
        *r = e;
    }
    Ok(())
}

fn layers<'m, 'a>(m: &'m Mlp<'a>, layout: Layout) -> ([LayerRef<'m, LeF32s<'a>>; MAX_LAYERS], usize) {
    const NONE: LeF32s<'static> = LeF32s::EMPTY;
    let empty: &LeF32s<'a> = &NONE;
    let mut out = [LayerRef { inputs: 0, outputs: 0, weight: empty, bias: empty, layout }; MAX_LAYERS];
    for (o, l) in out.iter_mut().zip(m.layers.iter()) {
        *o = LayerRef {
            inputs: l.inputs as usize,
            outputs: l.outputs as usize,
            weight: l.weight.source(),
            bias: l.bias.source(),
            layout,
        };
    }
    (out, m.layers.len())
}

fn qlayers<'a>(m: &QMlp<'a>, layout: Layout) -> ([QLayerRef<'a>; MAX_LAYERS], usize) {
    let empty = QLayerRef {
        inputs: 0,
        outputs: 0,
        weight: I8s(&[]),
        bias: LeI32s::EMPTY,
        multiplier: LeI32s::EMPTY,
        shift: I8s(&[]),
        out_scale: LeF32s::EMPTY,
        layout,
    };
    let mut out = [empty; MAX_LAYERS];
    for (o, l) in out.iter_mut().zip(m.layers.iter()) {
        *o = QLayerRef {
            inputs: l.inputs as usize,
            outputs: l.outputs as usize,
            weight: l.weight,
            bias: l.bias,
            multiplier: l.multiplier,
            shift: l.shift,
            out_scale: *l.out_scale.source(),
            layout,
        };
    }
    (out, m.layers.len())
}

/// Scratch of one forward pass.
struct Scratch<'s> {
    h0: &'s mut [f32],
    h1: &'s mut [f32],
    qx: &'s mut [i8],
    q0: &'s mut [i8],
    q1: &'s mut [i8],
    q_scale: &'s mut Option<u32>,
    quantizer: &'s InputQuantizer,
    /// The preference quantised with the same scale as the observation.
    qp: &'s mut [i8],
    qpairs: &'s mut [i16],
}

/// Whether int8 inputs are quantised by [`InputQuantizer`]'s thresholds: on cores without an
/// FPU, where they replace a soft-float division (RV32IMAC: 81k fewer instructions a tick
/// for the Humanoid int8 policy). With an FPU the division is cheaper than the search (the
/// Cortex-M4F's took 3k-7k more instructions with the table). The same integers either way.
const THRESHOLD_QUANTIZER: bool = cfg!(all(target_arch = "riscv32", not(target_feature = "f")));

/// The thresholds of `view`'s int8 actor's input scale ([`InputQuantizer::NONE`] for f32, or
/// where the division is used).
fn quantizer_of(view: &PolicyView<'_>) -> InputQuantizer {
    match &view.actor {
        Net::Int8(m) if THRESHOLD_QUANTIZER => InputQuantizer::new(m.input_scale),
        _ => InputQuantizer::NONE,
    }
}

/// [`forward`] of `net` on policy `$p`'s normalised observation and preference, in its
/// scratch (a macro, so that the scratch borrows `$p`'s buffers field by field beside `net`,
/// which borrows its view).
macro_rules! forward_on {
    ($p:ident, $net:expr) => {
        forward(
            $net,
            $p.view.layout,
            $p.view.activation,
            &$p.x[..$p.view.obs_dim as usize],
            &$p.preference[..$p.view.preference_dim as usize],
            Scratch {
                h0: &mut $p.h0,
                h1: &mut $p.h1,
                qx: &mut $p.qx,
                q0: &mut $p.q0,
                q1: &mut $p.q1,
                q_scale: &mut $p.q_scale,
                quantizer: &$p.quantizer,
                qp: &mut $p.qp,
                qpairs: $p.qpairs.0.as_flattened_mut(),
            },
        )
    };
}

/// Runs `net` on the normalised observation `x`; returns its output (inside the scratch).
/// `tail` (a conditioned policy's preference; else empty) follows `x` as the networks' input.
fn forward<'s>(net: &Net<'_>, layout: Layout, act: Activation, x: &[f32], tail: &[f32], s: Scratch<'s>) -> &'s [f32] {
    match net {
        // The decoder bounds a network's layer count by MAX_LAYERS and every width by the
        // scratch's; `get` (never failing then) keeps the function free of panic paths.
        Net::F32(m) => {
            let (ls, count) = layers(m, layout);
            let ls = ls.get(..count).unwrap_or_default();
            if tail.is_empty() {
                nn::mlp_forward(ls, act, x, s.h0, s.h1)
            } else {
                nn::mlp_forward_tail(ls, act, x, tail, s.h0, s.h1)
            }
        }
        Net::Int8(m) => {
            let (ls, count) = qlayers(m, layout);
            let ls = ls.get(..count).unwrap_or_default();
            let out = ls.last().map_or(0, |l| l.outputs);
            let use_pairs = quant::PAIR_KERNEL && layout == Layout::Blocked;
            if *s.q_scale != Some(m.input_scale.to_bits()) {
                if THRESHOLD_QUANTIZER && s.quantizer.is_for(m.input_scale) {
                    for (q, &v) in s.qx.iter_mut().zip(x) {
                        *q = s.quantizer.quantize(v);
                    }
                } else {
                    quant::quantize_inputs(x, m.input_scale, s.qx);
                }
                quant::quantize_inputs(tail, m.input_scale, s.qp);
                if use_pairs {
                    let (qx, qp) =
                        (s.qx.get(..x.len()).unwrap_or_default(), s.qp.get(..tail.len()).unwrap_or_default());
                    quant::expand_pairs_chain(qx, qp, s.qpairs);
                }
                *s.q_scale = Some(m.input_scale.to_bits());
            }
            let pairs: &[i16] = if use_pairs { s.qpairs } else { &[] };
            let qx = s.qx.get(..x.len()).unwrap_or_default();
            let h = s.h0.get_mut(..out).unwrap_or_default();
            if tail.is_empty() {
                quant::qmlp_forward_quantized(ls, qx, pairs, s.q0, s.q1, h);
            } else {
                let qp = s.qp.get(..tail.len()).unwrap_or_default();
                quant::qmlp_forward_quantized_tail(ls, qx, pairs, qp, s.q0, s.q1, h);
            }
            s.h0.get(..out).unwrap_or_default()
        }
    }
}

impl<'a, const OBS: usize, const ACT: usize, const WIDTH: usize, const OBJ: usize> Policy<'a, OBS, ACT, WIDTH, OBJ> {
    /// A loader with no policy yet: every evaluation refuses with [`EvalError::NoPolicy`]
    /// until [`Policy::load`] succeeds. A `const fn`, so that a controller keeps the loader in
    /// a `static` from reset on and loads its blob into it in place: the policy's scratch
    /// (several KiB for Humanoid's sizes) is never built on the stack and moved.
    pub const fn empty() -> Self {
        Policy {
            set: None,
            view: PolicyView::EMPTY,
            selected: 0,
            vectors: [[0.0; OBJ]; MAX_POLICIES],
            x: [0.0; OBS],
            h0: [0.0; WIDTH],
            h1: [0.0; WIDTH],
            qx: [0; OBS],
            q0: [0; WIDTH],
            q1: [0; WIDTH],
            v: [0.0; OBJ],
            booted: false,
            loaded: false,
            q_scale: None,
            quantizer: InputQuantizer::NONE,
            preference: [0.0; OBJ],
            qp: [0; OBJ],
            qpairs: Pairs([[0; 2]; OBS]),
        }
    }

    /// Decodes and validates `bytes` (see the crate contract), every policy of a set included;
    /// the first policy is selected. The weights stay in `bytes`. A signed blob loads too,
    /// without its signature being checked: a controller that must run only its own trainer's
    /// policies uses [`Policy::from_signed_blob`].
    pub fn from_blob(bytes: &'a [u8]) -> Result<Self, BlobError> {
        let mut p = Self::empty();
        p.load(bytes)?;
        Ok(p)
    }

    /// [`Policy::from_blob`] in place: decodes and validates `bytes` into this loader and
    /// selects its first policy. Nothing of the policy's size is built on the stack: each
    /// network is decoded where the loader keeps it. On an error the loader is left empty
    /// (every evaluation refuses with [`EvalError::NoPolicy`] until a load succeeds).
    pub fn load(&mut self, bytes: &'a [u8]) -> Result<(), BlobError> {
        self.load_checked(bytes, false)
    }

    /// [`Policy::load`] of a blob that must have exactly `OBS` observation entries and `ACT`
    /// actions (a controller build sized from its blob): another size is refused with
    /// [`BlobError::Shape`].
    pub fn load_exact(&mut self, bytes: &'a [u8]) -> Result<(), BlobError> {
        self.load_checked(bytes, true)
    }

    // Never inlined: the decoder's locals (the set's descriptors) leave the stack with it, so
    // a firmware that loads and then serves from one function keeps none of them under its
    // ticks.
    #[inline(never)]
    fn load_checked(&mut self, bytes: &'a [u8], exact: bool) -> Result<(), BlobError> {
        let r = self.decode_in_place(bytes, exact);
        if r.is_err() {
            // A partial decode is never run.
            self.set = None;
            self.view = PolicyView::EMPTY;
            self.selected = 0;
            self.booted = false;
        }
        r
    }

    /// Every policy decoded into `self.view` in turn (validated, its capacity checked, its
    /// evaluated vector kept), then the first one again: no policy is built on the stack.
    fn decode_in_place(&mut self, bytes: &'a [u8], exact: bool) -> Result<(), BlobError> {
        self.booted = false;
        self.loaded = false;
        self.q_scale = None;
        for row in self.vectors.iter_mut() {
            *row = [0.0; OBJ];
        }
        let body = mow_core::signature::split(bytes).map_or(bytes, |(body, _, _)| body);
        if read_header(body)?.version == FORMAT_VERSION {
            self.set = None;
            mow_core::blob::decode_into(body, &mut self.view)?;
            let row = self.vectors.first_mut().ok_or(BlobError::BadDims { what: "policy count", value: 0 })?;
            check_capacity::<OBS, ACT, WIDTH, OBJ>(&self.view, row)?;
        } else {
            let set = v2::read_set(body)?;
            let count = set.policies.len();
            for (i, row) in self.vectors.iter_mut().enumerate().take(count) {
                set.policy_into(i, &mut self.view)?;
                if count > 1 && self.view.evaluated.is_empty() {
                    return Err(BlobError::BadValue {
                        what: "evaluated (every policy of a set needs its objective vector)",
                    });
                }
                check_capacity::<OBS, ACT, WIDTH, OBJ>(&self.view, row)?;
            }
            if count > 1 {
                set.policy_into(0, &mut self.view)?;
            }
            self.set = Some(set);
        }
        if exact && self.view.obs_dim as usize != OBS {
            let found = self.view.obs_dim as usize;
            return Err(BlobError::Shape { what: "obs_dim (firmware sensors)", expected: OBS, found });
        }
        if exact && self.view.act_dim as usize != ACT {
            let found = self.view.act_dim as usize;
            return Err(BlobError::Shape { what: "act_dim (firmware actuators)", expected: ACT, found });
        }
        self.quantizer = quantizer_of(&self.view);
        self.preference = uniform(self.view.num_objectives());
        self.selected = 0;
        self.booted = true;
        Ok(())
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

    /// The blob's format version (1, 2, or 3 for preference-conditioned policies).
    pub fn format_version(&self) -> u16 {
        match &self.set {
            Some(set) => set.version(),
            None => FORMAT_VERSION,
        }
    }
    /// Number of policies in the blob (1 for v1).
    pub fn policy_count(&self) -> usize {
        self.set.as_ref().map_or(1, |s| s.policies.len())
    }
    /// Index of the policy that `act`, `values` and `monitor` run.
    pub fn selected(&self) -> usize {
        self.selected
    }
    /// Policy `i`'s evaluated objective vector (`None` out of range or when it has none).
    pub fn evaluated(&self, i: usize) -> Option<&[f32]> {
        if i >= self.policy_count() || (self.policy_count() == 1 && self.view.evaluated.is_empty()) {
            return None;
        }
        self.vectors.get(i)?.get(..self.num_objectives())
    }

    /// Runs policy `index` from now on (its normaliser, actor, critics and W).
    pub fn select_index(&mut self, index: usize) -> Result<(), EvalError> {
        let count = self.policy_count();
        if index >= count {
            return Err(EvalError::NoSuchPolicy { index, count });
        }
        // Validated at load; decoding it again cannot fail (if it did, nothing would run).
        if let Some(set) = &self.set
            && set.policy_into(index, &mut self.view).is_err()
        {
            self.booted = false;
            return Err(EvalError::NoSuchPolicy { index, count });
        }
        self.selected = index;
        // Another policy may normalise and quantise differently.
        self.loaded = false;
        self.q_scale = None;
        self.preference = uniform(self.num_objectives());
        if THRESHOLD_QUANTIZER && !matches!(&self.view.actor, Net::Int8(m) if self.quantizer.is_for(m.input_scale)) {
            self.quantizer = quantizer_of(&self.view);
        }
        Ok(())
    }

    /// Runs the policy whose evaluated objective vector `e` maximises `preference . e` (the
    /// lowest index among equals) and returns its index. `preference` has one finite weight per
    /// objective, in the blob's objective order; the vectors are in each objective's own units
    /// (every objective maximised), so weights trade those units. A single-policy blob always
    /// selects policy 0.
    pub fn select(&mut self, preference: &[f32]) -> Result<usize, EvalError> {
        let k = self.num_objectives();
        if preference.len() != k {
            return Err(EvalError::PreferenceLength { expected: k, got: preference.len() });
        }
        if let Some(index) = preference.iter().position(|x| !x.is_finite()) {
            return Err(EvalError::NonFinitePreference { index });
        }
        let mut best = 0;
        let mut best_u = f32::NEG_INFINITY;
        for (i, e) in self.vectors.iter().enumerate().take(self.policy_count()) {
            let u: f32 = e.iter().zip(preference).map(|(a, b)| a * b).sum();
            if u > best_u {
                best = i;
                best_u = u;
            }
        }
        if best != self.selected {
            self.select_index(best)?;
        }
        Ok(best)
    }

    pub fn obs_dim(&self) -> usize {
        self.view.obs_dim as usize
    }

    /// Whether the networks take a preference over the objectives as input besides the
    /// observation (a format-3 blob, `--algo ppo-pref`).
    pub fn is_conditioned(&self) -> bool {
        self.view.is_conditioned()
    }

    /// A conditioned policy's current preference (one weight per objective); `None` for a
    /// policy that takes none.
    pub fn preference(&self) -> Option<&[f32]> {
        self.is_conditioned().then(|| &self.preference[..self.num_objectives()])
    }

    /// Sets the preference a conditioned policy acts on from the next call on: one finite,
    /// non-negative weight per objective (the blob's order), summing to 1 within 1e-3. Nothing
    /// is decoded: the trade-off turns like a dial between two ticks. On an error nothing
    /// changes; a policy that is not conditioned refuses with [`EvalError::NotConditioned`].
    pub fn set_preference(&mut self, preference: &[f32]) -> Result<(), EvalError> {
        if !self.is_conditioned() {
            return Err(EvalError::NotConditioned);
        }
        let k = self.num_objectives();
        if preference.len() != k {
            return Err(EvalError::PreferenceLength { expected: k, got: preference.len() });
        }
        if let Some(index) = preference.iter().position(|x| !x.is_finite()) {
            return Err(EvalError::NonFinitePreference { index });
        }
        if let Some(index) = preference.iter().position(|&x| x < 0.0) {
            return Err(EvalError::NegativePreference { index });
        }
        let sum: f32 = preference.iter().sum();
        if (sum - 1.0).abs() > 1e-3 {
            return Err(EvalError::PreferenceSum { sum_millis: (sum * 1000.0) as i64 });
        }
        self.preference[..k].copy_from_slice(preference);
        // The loaded input holds the old preference.
        self.loaded = false;
        self.q_scale = None;
        Ok(())
    }
    pub fn act_dim(&self) -> usize {
        self.view.act_dim as usize
    }
    pub fn num_objectives(&self) -> usize {
        self.view.num_objectives()
    }
    /// Objective names, directions and metrics, in the order of V, Y and W.
    pub fn objectives(&self) -> &[ObjectiveMeta<'a>] {
        &self.view.objectives
    }
    /// W's entry in row `i`, column `j` of the selected policy (`None` out of range).
    pub fn w(&self, i: usize, j: usize) -> Option<f32> {
        let n = self.num_objectives();
        if i >= n || j >= n {
            return None;
        }
        self.view.w.get(i.checked_mul(n)?.checked_add(j)?)
    }
    /// Scale that turns critic `j`'s value into the objective's own units.
    pub fn value_scale(&self, j: usize) -> Option<f32> {
        self.view.value_scale.get(j)
    }
    pub fn provenance(&self) -> &Provenance<'a> {
        &self.view.provenance
    }
    /// The selected policy as decoded (shapes already validated).
    pub fn view(&self) -> &PolicyView<'a> {
        &self.view
    }

    /// Normalises `obs` into the scratch, refusing non-finite entries.
    fn load_obs(&mut self, obs: &[f32]) -> Result<(), EvalError> {
        self.loaded = false;
        self.q_scale = None;
        if !self.booted {
            return Err(EvalError::NoPolicy);
        }
        let n = self.obs_dim();
        if obs.len() != n {
            return Err(EvalError::ObsLength { expected: n, got: obs.len() });
        }
        if let Some(index) = obs.iter().position(|x| !x.is_finite()) {
            return Err(EvalError::NonFiniteObservation { index });
        }
        let norm = &self.view.obs_norm;
        let stats = norm.mean.iter().zip(norm.inv_std.iter());
        for ((xi, &o), (mean, inv_std)) in self.x.iter_mut().zip(obs).zip(stats) {
            *xi = nn::normalise(o, mean, inv_std, norm.clip);
        }
        self.loaded = true;
        Ok(())
    }

    /// The deterministic action for `obs`: the actor's mean, clipped to the action bounds.
    pub fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), EvalError> {
        let m = self.act_dim();
        if action.len() != m {
            return Err(EvalError::OutLength { what: "action", expected: m, got: action.len() });
        }
        self.load_obs(obs)?;
        let (lo, hi) = (*self.view.action_low.source(), *self.view.action_high.source());
        let mean = forward_on!(self, &self.view.actor);
        if mean.iter().any(|x| !x.is_finite()) {
            return Err(EvalError::NonFiniteOutput);
        }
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
        for j in 0..self.num_objectives() {
            let value = self.critic_value(j)?;
            if let Some(slot) = self.v.get_mut(j) {
                *slot = value; // always: the decoder bounds the objective count by OBJ
            }
        }
        Ok(())
    }

    /// Critic `j` on the normalised observation in the scratch (`j` checked by the caller).
    fn critic_value(&mut self, j: usize) -> Result<f32, EvalError> {
        let count = self.num_objectives();
        let c = self.view.critics.get(j).ok_or(EvalError::NoSuchObjective { index: j, count })?;
        // A network with no output (the decoder refuses one) would read as NaN: refused below.
        let value = forward_on!(self, c).first().copied().unwrap_or(f32::NAN);
        if !value.is_finite() {
            return Err(EvalError::NonFiniteOutput);
        }
        Ok(value)
    }

    /// Critic `j`'s value `V_j(obs)` alone, in the blob's critic units: a monitor that refreshes
    /// one critic per tick pays for one critic per tick.
    pub fn value(&mut self, j: usize, obs: &[f32]) -> Result<f32, EvalError> {
        let count = self.num_objectives();
        if j >= count {
            return Err(EvalError::NoSuchObjective { index: j, count });
        }
        self.load_obs(obs)?;
        self.critic_value(j)
    }

    /// [`Policy::value`] on the observation of the last accepted `act`, `value`, `values` or
    /// `monitor` call, without normalising (or quantising) it again: what a control loop calls
    /// after `act` in the same tick. [`EvalError::NoObservation`] if there is none (since boot,
    /// a refused observation or a policy switch).
    pub fn value_last_obs(&mut self, j: usize) -> Result<f32, EvalError> {
        let count = self.num_objectives();
        if j >= count {
            return Err(EvalError::NoSuchObjective { index: j, count });
        }
        if !self.loaded {
            return Err(EvalError::NoObservation);
        }
        self.critic_value(j)
    }

    /// The monitor's mixing step alone: `Y = W V` for values `v` the caller holds (one per
    /// objective, e.g. the latest of each critic).
    pub fn mix(&self, v: &[f32], y: &mut [f32]) -> Result<(), EvalError> {
        let k = self.num_objectives();
        if v.len() != k {
            return Err(EvalError::OutLength { what: "values", expected: k, got: v.len() });
        }
        if y.len() != k {
            return Err(EvalError::OutLength { what: "monitor", expected: k, got: y.len() });
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(EvalError::NonFiniteOutput);
        }
        let mut out = [0.0f32; OBJ];
        let out = out.get_mut(..k).ok_or(EvalError::OutLength { what: "monitor", expected: OBJ, got: k })?;
        nn::mat_vec(self.view.w.source(), v, out);
        if out.iter().any(|x| !x.is_finite()) {
            return Err(EvalError::NonFiniteOutput);
        }
        y.copy_from_slice(out);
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
        self.monitor_last_obs(v, y)
    }

    /// [`Policy::monitor`] on the observation of the last accepted call, as
    /// [`Policy::value_last_obs`].
    pub fn monitor_last_obs(&mut self, v: &mut [f32], y: &mut [f32]) -> Result<(), EvalError> {
        let k = self.num_objectives();
        if v.len() != k {
            return Err(EvalError::OutLength { what: "values", expected: k, got: v.len() });
        }
        if y.len() != k {
            return Err(EvalError::OutLength { what: "monitor", expected: k, got: y.len() });
        }
        if !self.loaded {
            return Err(EvalError::NoObservation);
        }
        self.critic_values()?;
        nn::mat_vec(self.view.w.source(), &self.v[..k], y);
        if y.iter().any(|x| !x.is_finite()) {
            return Err(EvalError::NonFiniteOutput);
        }
        v.copy_from_slice(&self.v[..k]);
        Ok(())
    }
}
