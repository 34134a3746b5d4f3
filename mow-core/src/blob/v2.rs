//! Format version 2: a set of one or more policies for one plant, each with f32 or int8
//! networks, its own provenance, normaliser, W and value scales, and the objective vector it
//! was measured at when exported (what `mow_policy::Policy::select` chooses by).
//!
//! Format version 3 is the same set with one more shared field after `act_dim`,
//! `preference_dim` (the number of objectives): every policy's actor and critics then take the
//! normalised observation followed by a preference over the objectives, as one input vector of
//! `obs_dim + preference_dim` entries (preference-conditioned policies, `--algo ppo-pref`).
//!
//! The payload is a [`PolicySet`]: the fields every policy shares (dims, objectives, action
//! bounds), then each policy as a nested byte string holding a postcard [`PolicyEntry`]. Nesting
//! lets a controller decode one policy at a time, so the RAM it needs does not grow with the
//! number of policies. `docs/BLOB_FORMAT.md` specifies it field by field.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{
    BlobError, FORMAT_VERSION_2, FORMAT_VERSION_3, Floats, HEADER_LEN, MAX_LAYERS, NO_NET, Net, Normaliser,
    ObjectiveMeta, PolicyView, Provenance, QDense, QMlp, Reader, check_net, check_normaliser, check_shared,
    check_w_and_scales, finite, mlp_into, read_header, shape, write_blob,
};
use crate::nn::{Activation, Layout};
use crate::objectives::MAX_OBJECTIVES;

/// Most policies in one set.
pub const MAX_POLICIES: usize = 16;

/// A byte string inside the payload (a varint length, then the bytes), borrowed in place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Nested<'a>(pub &'a [u8]);

impl Serialize for Nested<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(self.0)
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for Nested<'a> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Nested(<&'de [u8]>::deserialize(d)?))
    }
}

/// The version-2 payload (and, with `preference_dim > 0`, version 3's). Field order is wire
/// order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicySet<'a> {
    pub obs_dim: u16,
    pub act_dim: u16,
    /// 0 (version 2), or the number of objectives (version 3: on the wire after `act_dim`;
    /// the networks' inputs are the observation, then the preference).
    #[serde(skip)]
    pub preference_dim: u16,
    /// I objectives, 1..=8, in the order of every policy's critics, W and evaluated vector.
    #[serde(borrow)]
    pub objectives: heapless::Vec<ObjectiveMeta<'a>, MAX_OBJECTIVES>,
    /// Actuator bounds (shared: the policies drive one plant); `low <= high`.
    #[serde(borrow)]
    pub action_low: Floats<'a>,
    #[serde(borrow)]
    pub action_high: Floats<'a>,
    /// 1..=16 policies, each a postcard [`PolicyEntry`]. With more than one, every entry carries
    /// its evaluated vector.
    #[serde(borrow)]
    pub policies: heapless::Vec<Nested<'a>, MAX_POLICIES>,
    /// The entries' schema and weight order: [`Layout::InputMajor`] for versions 2 and 3,
    /// [`Layout::Blocked`] for a version-4 set ([`super::v4`]). Not on the wire.
    #[serde(skip)]
    pub layout: Layout,
}

/// Version 3's payload as it is on the wire: [`PolicySet`] with `preference_dim` after
/// `act_dim`.
#[derive(Serialize, Deserialize)]
struct SetV3<'a> {
    obs_dim: u16,
    act_dim: u16,
    preference_dim: u16,
    #[serde(borrow)]
    objectives: heapless::Vec<ObjectiveMeta<'a>, MAX_OBJECTIVES>,
    #[serde(borrow)]
    action_low: Floats<'a>,
    #[serde(borrow)]
    action_high: Floats<'a>,
    #[serde(borrow)]
    policies: heapless::Vec<Nested<'a>, MAX_POLICIES>,
}

impl<'a> From<SetV3<'a>> for PolicySet<'a> {
    fn from(s: SetV3<'a>) -> Self {
        PolicySet {
            obs_dim: s.obs_dim,
            act_dim: s.act_dim,
            preference_dim: s.preference_dim,
            objectives: s.objectives,
            action_low: s.action_low,
            action_high: s.action_high,
            policies: s.policies,
            layout: Layout::InputMajor,
        }
    }
}

impl<'a> From<&PolicySet<'a>> for SetV3<'a> {
    fn from(s: &PolicySet<'a>) -> Self {
        SetV3 {
            obs_dim: s.obs_dim,
            act_dim: s.act_dim,
            preference_dim: s.preference_dim,
            objectives: s.objectives.clone(),
            action_low: s.action_low,
            action_high: s.action_high,
            policies: s.policies.clone(),
        }
    }
}

/// One policy of a set. Field order is wire order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyEntry<'a> {
    #[serde(borrow)]
    pub provenance: Provenance<'a>,
    /// Activation of the hidden layers of every network of this policy (`Relu` if any is int8).
    pub activation: Activation,
    #[serde(borrow)]
    pub obs_norm: Normaliser<'a>,
    /// obs_dim -> ... -> act_dim.
    #[serde(borrow)]
    pub actor: Net<'a>,
    /// act_dim entries (carried for inspection; the deployed action is the mean).
    #[serde(borrow)]
    pub log_std: Floats<'a>,
    /// One per objective: obs_dim -> ... -> 1.
    #[serde(borrow)]
    pub critics: heapless::Vec<Net<'a>, MAX_OBJECTIVES>,
    /// I x I row-major, row-stochastic.
    #[serde(borrow)]
    pub w: Floats<'a>,
    /// I entries, > 0.
    #[serde(borrow)]
    pub value_scale: Floats<'a>,
    /// Empty, or I finite entries: the mean episode metric per objective measured at export
    /// (every objective maximised).
    #[serde(borrow)]
    pub evaluated: Floats<'a>,
}

impl<'a> PolicySet<'a> {
    /// The format version this set is read from or written as: 4 for [`Layout::Blocked`],
    /// else 3 with a preference, 2 without.
    pub fn version(&self) -> u16 {
        match (self.layout, self.preference_dim) {
            (Layout::Blocked, _) => super::FORMAT_VERSION_4,
            (_, 0) => FORMAT_VERSION_2,
            _ => FORMAT_VERSION_3,
        }
    }

    /// Checks the shared fields and every entry against them.
    pub fn validate(&self) -> Result<(), BlobError> {
        self.check_shared()?;
        self.views().try_for_each(|v| v.map(drop))
    }

    /// The fields every entry shares, and the policy count.
    fn check_shared(&self) -> Result<(), BlobError> {
        check_shared(
            self.obs_dim as usize,
            self.act_dim as usize,
            &self.objectives,
            &self.action_low,
            &self.action_high,
        )?;
        if self.policies.is_empty() {
            return Err(BlobError::BadDims { what: "policy count", value: 0 });
        }
        let pref = self.preference_dim as usize;
        if pref != 0 && pref != self.objectives.len() {
            return Err(BlobError::Shape {
                what: "preference_dim (0 or one per objective)",
                expected: self.objectives.len(),
                found: pref,
            });
        }
        Ok(())
    }

    /// Every policy in order, each decoded and validated against the set (with more than one
    /// policy, each must carry its evaluated vector): one pass over the entries.
    pub fn views(&self) -> impl Iterator<Item = Result<PolicyView<'a>, BlobError>> + '_ {
        let several = self.policies.len() > 1;
        (0..self.policies.len()).map(move |i| {
            let view = self.policy(i)?;
            if several && view.evaluated.is_empty() {
                return Err(BlobError::BadValue {
                    what: "evaluated (every policy of a set needs its objective vector)",
                });
            }
            Ok(view)
        })
    }

    /// Policy `i`, decoded from its nested bytes and validated against the shared fields.
    pub fn policy(&self, i: usize) -> Result<PolicyView<'a>, BlobError> {
        let mut view = PolicyView::EMPTY;
        self.policy_into(i, &mut view)?;
        Ok(view)
    }

    /// [`PolicySet::policy`] decoded into `view` in place (a controller's switch of policy
    /// needs no stack for a whole view). On an error `view` holds a partial decode.
    pub fn policy_into(&self, i: usize, view: &mut PolicyView<'a>) -> Result<(), BlobError> {
        let bytes = self.policies.get(i).ok_or(BlobError::BadDims { what: "policy index", value: i })?.0;
        view.obs_dim = self.obs_dim;
        view.act_dim = self.act_dim;
        view.objectives.clone_from(&self.objectives);
        view.action_low = self.action_low;
        view.action_high = self.action_high;
        view.preference_dim = self.preference_dim;
        view.layout = self.layout;
        // The order of PolicyEntry's fields (version 4's are the same, its networks' tensors
        // padded, `super::v4`).
        let mut r = Reader::new(bytes);
        view.provenance = r.take()?;
        view.activation = r.take()?;
        view.obs_norm = r.take()?;
        net_into(&mut r, self.layout, bytes.as_ptr(), &mut view.actor)?;
        view.log_std = r.take()?;
        let n = r.seq_len(MAX_OBJECTIVES)?;
        view.critics.clear();
        for _ in 0..n {
            view.critics.push(NO_NET).map_err(|_| BlobError::Malformed)?;
            if let Some(c) = view.critics.last_mut() {
                net_into(&mut r, self.layout, bytes.as_ptr(), c)?;
            }
        }
        view.w = r.take()?;
        view.value_scale = r.take()?;
        view.evaluated = r.take()?;
        r.finish()?;
        check_entry(
            self,
            view.activation,
            &view.obs_norm,
            &view.actor,
            &view.log_std,
            &view.critics,
            &view.w,
            &view.value_scale,
            &view.evaluated,
        )
    }
}

/// One network (postcard: its variant, then an f32 MLP or an int8 MLP) into `net`; `layout`
/// says how its layers are on the wire, `base` is where its entry starts (version 4's
/// alignment is counted from there).
fn net_into<'a>(r: &mut Reader<'a>, layout: Layout, base: *const u8, net: &mut Net<'a>) -> Result<(), BlobError> {
    match r.take::<u32>()? {
        0 => {
            *net = NO_NET;
            let Net::F32(m) = net else { return Err(BlobError::Malformed) };
            if layout == Layout::InputMajor {
                return mlp_into(r, m);
            }
            let n = r.seq_len(MAX_LAYERS)?;
            for _ in 0..n {
                m.layers.push(super::v4::dense(r, base)?).map_err(|_| BlobError::Malformed)?;
            }
        }
        1 => {
            *net = Net::Int8(QMlp { input_scale: r.take()?, layers: heapless::Vec::new() });
            let Net::Int8(m) = net else { return Err(BlobError::Malformed) };
            let n = r.seq_len(MAX_LAYERS)?;
            for _ in 0..n {
                let l = match layout {
                    Layout::InputMajor => r.take::<QDense>()?,
                    Layout::Blocked => super::v4::qdense(r, base)?,
                };
                m.layers.push(l).map_err(|_| BlobError::Malformed)?;
            }
        }
        _ => return Err(BlobError::Malformed),
    }
    Ok(())
}

impl PolicyEntry<'_> {
    /// Checks this entry against its set's shared fields.
    pub fn validate(&self, set: &PolicySet) -> Result<(), BlobError> {
        check_entry(
            set,
            self.activation,
            &self.obs_norm,
            &self.actor,
            &self.log_std,
            &self.critics,
            &self.w,
            &self.value_scale,
            &self.evaluated,
        )
    }
}

/// An entry's fields against its set's shared fields.
#[allow(clippy::too_many_arguments, reason = "the fields of an entry, held by a PolicyEntry or a PolicyView")]
fn check_entry(
    set: &PolicySet,
    activation: Activation,
    obs_norm: &Normaliser,
    actor: &Net,
    log_std: &Floats,
    critics: &[Net],
    w: &Floats,
    value_scale: &Floats,
    evaluated: &Floats,
) -> Result<(), BlobError> {
    let (obs, act, n_obj) = (set.obs_dim as usize, set.act_dim as usize, set.objectives.len());
    // The normaliser covers the observation; the networks see the preference after it.
    let inputs = obs.saturating_add(set.preference_dim as usize);
    check_normaliser(obs_norm, obs)?;
    check_net("actor", actor, activation, inputs, act, set.layout)?;
    shape("log_std", log_std, act)?;
    finite("log_std", log_std)?;
    if critics.len() != n_obj {
        return Err(BlobError::Shape { what: "critics", expected: n_obj, found: critics.len() });
    }
    for c in critics {
        check_net("critic", c, activation, inputs, 1, set.layout)?;
    }
    check_w_and_scales(w, value_scale, n_obj)?;
    if !evaluated.is_empty() {
        shape("evaluated", evaluated, n_obj)?;
        finite("evaluated", evaluated)?;
    }
    Ok(())
}

/// Decodes and validates a version-2 or version-3 blob, every entry included.
pub fn decode_set(bytes: &[u8]) -> Result<PolicySet<'_>, BlobError> {
    let set = read_set(bytes)?;
    set.views().try_for_each(|v| v.map(drop))?;
    Ok(set)
}

/// Decodes a version-2 or version-3 blob and checks its header and shared fields, not yet its
/// entries: for a loader that validates each entry as it visits it ([`PolicySet::views`]),
/// once.
pub fn read_set(bytes: &[u8]) -> Result<PolicySet<'_>, BlobError> {
    let header = read_header(bytes)?;
    let payload = bytes.get(HEADER_LEN..).ok_or(BlobError::Malformed)?;
    let (set, rest) = match header.version {
        FORMAT_VERSION_2 => postcard::take_from_bytes::<PolicySet>(payload).map_err(|_| BlobError::Malformed)?,
        FORMAT_VERSION_3 => {
            let (s, rest) = postcard::take_from_bytes::<SetV3>(payload).map_err(|_| BlobError::Malformed)?;
            if s.preference_dim == 0 {
                return Err(BlobError::BadValue { what: "preference_dim (0 in a version-3 blob; write version 2)" });
            }
            (PolicySet::from(s), rest)
        }
        super::FORMAT_VERSION_4 => return super::v4::read_set(bytes).and_then(|s| s.check_shared().map(|()| s)),
        found => return Err(BlobError::UnsupportedVersion { found, supported: super::LATEST_VERSION }),
    };
    if !rest.is_empty() {
        return Err(BlobError::TrailingBytes);
    }
    set.check_shared()?;
    Ok(set)
}

/// The postcard bytes of one entry (what [`PolicySet::policies`] holds) into `out`; returns
/// their length. Validated when the set is encoded.
pub fn encode_entry(entry: &PolicyEntry, out: &mut [u8]) -> Result<usize, BlobError> {
    let capacity = out.len();
    postcard::to_slice(entry, out).map(|b| b.len()).map_err(|_| BlobError::BufferTooSmall { capacity })
}

/// Validates `set` (every entry included) and writes header + payload into `out`: version 2,
/// or version 3 when the policies are preference-conditioned. Returns the blob's length.
pub fn encode_set(set: &PolicySet, out: &mut [u8]) -> Result<usize, BlobError> {
    if set.layout != Layout::InputMajor {
        return Err(BlobError::BadValue { what: "set layout (versions 2 and 3 hold input-major entries)" });
    }
    set.validate()?;
    if set.preference_dim > 0 {
        write_blob(FORMAT_VERSION_3, &SetV3::from(set), out)
    } else {
        write_blob(FORMAT_VERSION_2, set, out)
    }
}
