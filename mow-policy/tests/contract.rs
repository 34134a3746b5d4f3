//! The runtime's arithmetic and its accessors against values computed by hand: a set of two
//! policies with two-layer networks (a hidden layer of 2, ReLU), a W that is not the identity
//! and value scales that are not 1. Every expected number below is worked out in the comments
//! from the weights, not read from the code under test.

use mow_core::blob::v2::{self, Nested, PolicyEntry, PolicySet};
use mow_core::blob::{Dense, Floats, Mlp, Net, Normaliser, ObjectiveMeta, Provenance};
use mow_core::nn::Activation;
use mow_core::objectives::{Direction, EpisodeMetric};
use mow_policy::{EvalError, Policy};

type Small<'a> = Policy<'a, 4, 2, 4, 2>;

fn f(xs: &[f32]) -> Floats<'static> {
    let bytes: &'static [u8] = xs.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>().leak();
    Floats::from_le_bytes(bytes).unwrap()
}

/// A network over 2 inputs: a hidden layer of 2 (weights `h` input-major, biases `hb`), ReLU,
/// then `outputs` linear outputs (weights `o` input-major, biases `ob`).
fn net(h: [f32; 4], hb: [f32; 2], o: &[f32], ob: &[f32]) -> Net<'static> {
    let outputs = ob.len() as u16;
    let l1 = Dense { inputs: 2, outputs: 2, weight: f(&h), bias: f(&hb) };
    let l2 = Dense { inputs: 2, outputs, weight: f(o), bias: f(ob) };
    Net::F32(Mlp { layers: heapless::Vec::from_slice(&[l1, l2]).unwrap() })
}

/// Policy `k` (0 or 1). Normaliser: mean (1, -1), inv_std (2, 0.5), clip 10, so
/// x = (2 (o0 - 1), 0.5 (o1 + 1)).
///
/// Hidden layer of every network (weights input-major: row i is input i's weights to the two
/// units): h = relu(x0 * (1, -1) + x1 * (0, 1) + (0, 0.5)) = relu(x0, x1 - x0 + 0.5).
/// Actor: a = (h0 + 2 h1 + k, -h0 + 0.25), clipped to [-3, 3] x [-1, 1].
/// Critic 0: V0 = 3 h0 + 1; critic 1: V1 = -h1 + 2 k.
/// W = [[0.75, 0.25], [0.5, 0.5]]; value scales (10, 100); evaluated vectors (1, 5) and (4, 2).
fn entry(k: f32) -> PolicyEntry<'static> {
    let hidden = ([1.0, -1.0, 0.0, 1.0], [0.0, 0.5]);
    PolicyEntry {
        provenance: Provenance {
            env_id: "Test-v0",
            algorithm: "ppo-mw",
            seed: 7,
            env_steps: 123,
            project_version: "test",
        },
        activation: Activation::Relu,
        obs_norm: Normaliser { mean: f(&[1.0, -1.0]), inv_std: f(&[2.0, 0.5]), clip: 10.0 },
        actor: net(hidden.0, hidden.1, &[1.0, -1.0, 2.0, 0.0], &[k, 0.25]),
        log_std: f(&[-0.5, -0.5]),
        critics: heapless::Vec::from_slice(&[
            net(hidden.0, hidden.1, &[3.0, 0.0], &[1.0]),
            net(hidden.0, hidden.1, &[0.0, -1.0], &[2.0 * k]),
        ])
        .unwrap(),
        w: f(&[0.75, 0.25, 0.5, 0.5]),
        value_scale: f(&[10.0, 100.0]),
        evaluated: f(if k == 0.0 { &[1.0, 5.0] } else { &[4.0, 2.0] }),
    }
}

fn blob() -> Vec<u8> {
    let meta = |name, label| ObjectiveMeta { name, label, direction: Direction::Maximize, metric: EpisodeMetric::Sum };
    let mut e = [[0u8; 1024]; 2];
    let n0 = v2::encode_entry(&entry(0.0), &mut e[0]).unwrap();
    let n1 = v2::encode_entry(&entry(1.0), &mut e[1]).unwrap();
    let set = PolicySet {
        obs_dim: 2,
        act_dim: 2,
        preference_dim: 0,
        objectives: heapless::Vec::from_slice(&[meta("speed", "Speed"), meta("energy", "Energy")]).unwrap(),
        action_low: f(&[-3.0, -1.0]),
        action_high: f(&[3.0, 1.0]),
        policies: heapless::Vec::from_slice(&[Nested(&e[0][..n0]), Nested(&e[1][..n1])]).unwrap(),
        layout: mow_core::nn::Layout::InputMajor,
    };
    let mut out = vec![0u8; 4096];
    let n = v2::encode_set(&set, &mut out).unwrap();
    out.truncate(n);
    out
}

/// The hidden layer by hand (see `entry`).
fn hidden(obs: [f32; 2]) -> [f32; 2] {
    let x = [2.0 * (obs[0] - 1.0), 0.5 * (obs[1] + 1.0)];
    [x[0].max(0.0), (x[1] - x[0] + 0.5).max(0.0)]
}

#[test]
fn act_values_and_the_monitor_are_the_hand_computed_numbers() {
    let bytes = blob();
    let mut p = Small::from_blob(&bytes).unwrap();
    assert_eq!((p.policy_count(), p.selected(), p.obs_dim(), p.act_dim(), p.num_objectives()), (2, 0, 2, 2, 2));
    // obs (1.5, 1): x = (1, 1), h = (1, 0.5).
    let obs = [1.5f32, 1.0];
    assert_eq!(hidden(obs), [1.0, 0.5]);
    // Before any observation the last-observation forms have none.
    assert_eq!(p.value_last_obs(0), Err(EvalError::NoObservation));
    let (mut v, mut y) = ([0.0f32; 2], [0.0f32; 2]);
    assert_eq!(p.monitor_last_obs(&mut v, &mut y), Err(EvalError::NoObservation));
    let mut a = [0.0f32; 2];
    p.act(&obs, &mut a).unwrap();
    // a = (1 + 1 + 0, -1 + 0.25) = (2, -0.75), inside the bounds.
    assert_eq!(a, [2.0, -0.75]);
    // V = (3 + 1, -0.5 + 0) = (4, -0.5); Y = W V = (3 - 0.125, 2 - 0.25).
    assert_eq!(p.value_last_obs(0), Ok(4.0));
    assert_eq!(p.value_last_obs(1), Ok(-0.5));
    p.monitor_last_obs(&mut v, &mut y).unwrap();
    assert_eq!((v, y), ([4.0, -0.5], [2.875, 1.75]));
    // The same through the forms that take the observation.
    let (mut v2, mut y2) = ([9.0f32; 2], [9.0f32; 2]);
    p.values(&obs, &mut v2).unwrap();
    assert_eq!(v2, [4.0, -0.5]);
    assert_eq!(p.value(1, &obs), Ok(-0.5));
    p.monitor(&obs, &mut v2, &mut y2).unwrap();
    assert_eq!((v2, y2), ([4.0, -0.5], [2.875, 1.75]));
    let mut y3 = [0.0f32; 2];
    p.mix(&[4.0, 8.0], &mut y3).unwrap();
    assert_eq!(y3, [5.0, 6.0]);

    // Another observation: obs (4, -1): x = (6, 0), h = (6, 0) (the second unit is cut by
    // the ReLU: 0 - 6 + 0.5 < 0); a = (6, -5.75) clipped to (3, -1); V = (19, 0).
    let obs = [4.0f32, -1.0];
    p.act(&obs, &mut a).unwrap();
    assert_eq!(a, [3.0, -1.0]);
    p.monitor_last_obs(&mut v, &mut y).unwrap();
    assert_eq!((v, y), ([19.0, 0.0], [14.25, 9.5]));
    // The normaliser's clip: o0 = 100 gives x0 = 198, clipped to 10.
    p.values(&[100.0, -1.0], &mut v).unwrap();
    assert_eq!(v, [31.0, 0.0]);
}

#[test]
fn accessors_give_the_blob_s_fields_and_none_out_of_range() {
    let bytes = blob();
    let p = Small::from_blob(&bytes).unwrap();
    assert_eq!(p.w(0, 0), Some(0.75));
    assert_eq!(p.w(0, 1), Some(0.25));
    assert_eq!(p.w(1, 0), Some(0.5));
    assert_eq!(p.w(2, 0), None);
    assert_eq!(p.w(0, 2), None);
    assert_eq!(p.value_scale(0), Some(10.0));
    assert_eq!(p.value_scale(1), Some(100.0));
    assert_eq!(p.value_scale(2), None);
    assert_eq!(p.evaluated(0), Some(&[1.0, 5.0][..]));
    assert_eq!(p.evaluated(1), Some(&[4.0, 2.0][..]));
    assert_eq!(p.evaluated(2), None);
    assert_eq!(p.objectives()[1].name, "energy");
    assert_eq!((p.provenance().seed, p.provenance().env_steps), (7, 123));
    assert_eq!(p.format_version(), 2);
    assert!(!p.is_conditioned());
    assert_eq!(p.preference(), None);
}

#[test]
fn selecting_a_policy_runs_its_networks() {
    let bytes = blob();
    let mut p = Small::from_blob(&bytes).unwrap();
    let obs = [1.5f32, 1.0];
    let (mut a, mut v) = ([0.0f32; 2], [0.0f32; 2]);
    // Preference (1, 0): 1 vs 4, policy 1; (0, 1): 5 vs 2, policy 0; a tie goes to the lower.
    assert_eq!(p.select(&[1.0, 0.0]), Ok(1));
    assert_eq!(p.selected(), 1);
    // Policy 1: the actor's first bias and critic 1's bias are 1 and 2 higher.
    p.act(&obs, &mut a).unwrap();
    assert_eq!(a, [3.0, -0.75]);
    p.values(&obs, &mut v).unwrap();
    assert_eq!(v, [4.0, 1.5]);
    // A switch forgets the observation (another normaliser may apply).
    assert_eq!(p.select(&[0.0, 1.0]), Ok(0));
    assert_eq!(p.value_last_obs(0), Err(EvalError::NoObservation));
    assert_eq!(p.select(&[1.0, 1.0]), Ok(0), "5 + 1 = 6 vs 4 + 2 = 6: the lower index");
    p.act(&obs, &mut a).unwrap();
    assert_eq!(a, [2.0, -0.75]);
    assert_eq!(p.select_index(1), Ok(()));
    assert_eq!(p.selected(), 1);
    assert_eq!(p.select_index(2), Err(EvalError::NoSuchPolicy { index: 2, count: 2 }));
    assert_eq!(p.selected(), 1);
    assert_eq!(p.select(&[1.0]), Err(EvalError::PreferenceLength { expected: 2, got: 1 }));
    assert_eq!(p.select(&[1.0, f32::NAN]), Err(EvalError::NonFinitePreference { index: 1 }));
}

#[test]
fn bad_calls_are_refused_with_their_error() {
    let bytes = blob();
    let mut p = Small::from_blob(&bytes).unwrap();
    let (mut a, mut v, mut y) = ([0.0f32; 2], [0.0f32; 2], [0.0f32; 2]);
    assert_eq!(p.act(&[1.0, f32::INFINITY], &mut a), Err(EvalError::NonFiniteObservation { index: 1 }));
    assert!(matches!(p.act(&[1.0], &mut a), Err(EvalError::ObsLength { .. })), "{:?}", p.act(&[1.0], &mut a));
    assert!(matches!(p.act(&[1.0, 1.0], &mut [0.0; 3]), Err(EvalError::OutLength { what: "action", .. })));
    assert!(matches!(p.values(&[1.0, 1.0], &mut [0.0; 1]), Err(EvalError::OutLength { what: "values", .. })));
    assert!(matches!(p.monitor(&[1.0, 1.0], &mut v, &mut [0.0; 3]), Err(EvalError::OutLength { what: "monitor", .. })));
    assert_eq!(p.value(2, &[1.0, 1.0]), Err(EvalError::NoSuchObjective { index: 2, count: 2 }));
    assert_eq!(p.mix(&[1.0, f32::NAN], &mut y), Err(EvalError::NonFiniteOutput));
    // A refused observation leaves none loaded.
    p.act(&[1.5, 1.0], &mut a).unwrap();
    assert!(p.act(&[f32::NAN, 1.0], &mut a).is_err());
    assert_eq!(p.value_last_obs(0), Err(EvalError::NoObservation));
    assert_eq!(p.monitor_last_obs(&mut v, &mut y), Err(EvalError::NoObservation));
}

fn i8s(xs: &[i8]) -> mow_core::quant::I8s<'static> {
    mow_core::quant::I8s(xs.iter().map(|&x| x as u8).collect::<Vec<u8>>().leak())
}

fn i32s(xs: &[i32]) -> mow_core::quant::LeI32s<'static> {
    mow_core::quant::LeI32s::new(xs.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>().leak()).unwrap()
}

/// An int8 network over 2 inputs (input scale 0.5, so q = round(2 x)): a hidden layer of 2
/// with weights (1, -1; 0, 1) input-major, biases (0, 2) and requantisation m = 1, n = 1
/// (h = clamp((acc + 1) >> 1, 0, 127)), then the output layer (`o`, `ob`, `scale`).
fn qnet(o: &[i8], ob: &[i32], scale: &[f32]) -> Net<'static> {
    use mow_core::blob::{QDense, QMlp};
    let l1 = QDense {
        inputs: 2,
        outputs: 2,
        weight: i8s(&[1, -1, 0, 1]),
        bias: i32s(&[0, 2]),
        multiplier: i32s(&[1, 1]),
        shift: i8s(&[1, 1]),
        out_scale: f(&[]),
    };
    let l2 = QDense {
        inputs: 2,
        outputs: ob.len() as u16,
        weight: i8s(o),
        bias: i32s(ob),
        multiplier: i32s(&[]),
        shift: i8s(&[]),
        out_scale: f(scale),
    };
    Net::Int8(QMlp { input_scale: 0.5, layers: heapless::Vec::from_slice(&[l1, l2]).unwrap() })
}

/// One int8 policy (a set of one), with or without an evaluated vector. Normaliser identity.
/// Actor: a = ((h0 + 2 h1) / 4, (4 - h1) / 2); critics V0 = 3 h0 + 1, V1 = -2 h1.
fn int8_blob(evaluated: &[f32]) -> Vec<u8> {
    let mut e = entry(0.0);
    e.obs_norm = Normaliser { mean: f(&[0.0, 0.0]), inv_std: f(&[1.0, 1.0]), clip: 10.0 };
    e.actor = qnet(&[1, 0, 2, -1], &[0, 4], &[0.25, 0.5]);
    e.critics = heapless::Vec::from_slice(&[qnet(&[3, 0], &[1], &[1.0]), qnet(&[0, -1], &[0], &[2.0])]).unwrap();
    e.evaluated = f(evaluated);
    let meta = |name, label| ObjectiveMeta { name, label, direction: Direction::Maximize, metric: EpisodeMetric::Sum };
    let mut buf = [0u8; 1024];
    let n = v2::encode_entry(&e, &mut buf).unwrap();
    let set = PolicySet {
        obs_dim: 2,
        act_dim: 2,
        preference_dim: 0,
        objectives: heapless::Vec::from_slice(&[meta("speed", "Speed"), meta("energy", "Energy")]).unwrap(),
        action_low: f(&[-3.0, -1.0]),
        action_high: f(&[3.0, 1.0]),
        policies: heapless::Vec::from_slice(&[Nested(&buf[..n])]).unwrap(),
        layout: mow_core::nn::Layout::InputMajor,
    };
    let mut out = vec![0u8; 4096];
    let n = v2::encode_set(&set, &mut out).unwrap();
    out.truncate(n);
    out
}

#[test]
fn int8_networks_are_the_hand_computed_integers() {
    let bytes = int8_blob(&[]);
    let mut p = Small::from_blob(&bytes).unwrap();
    let (mut a, mut v, mut y) = ([0.0f32; 2], [0.0f32; 2], [0.0f32; 2]);
    // obs (1.5, 1): q = (3, 2); hidden acc (3, -3 + 2 + 2 = 1), h = ((3+1)>>1, (1+1)>>1) = (2, 1).
    // a = ((2 + 2) / 4, (4 - 1) / 2) = (1, 1.5) -> clipped to (1, 1); V = (7, -2);
    // Y = W V = (5.25 - 0.5, 3.5 - 1).
    p.act(&[1.5, 1.0], &mut a).unwrap();
    assert_eq!(a, [1.0, 1.0]);
    p.monitor_last_obs(&mut v, &mut y).unwrap();
    assert_eq!((v, y), ([7.0, -2.0], [4.75, 2.5]));
    // A new observation is quantised again: obs (-2, 0.5): q = (-4, 1); acc (-4, 4 + 1 + 2 = 7),
    // h = (clamp((-4+1)>>1) = 0, (7+1)>>1 = 4); a = (8 / 4, 0) = (2, 0); V = (1, -8).
    p.act(&[-2.0, 0.5], &mut a).unwrap();
    assert_eq!(a, [2.0, 0.0]);
    p.values(&[-2.0, 0.5], &mut v).unwrap();
    assert_eq!(v, [1.0, -8.0]);
    assert_eq!(p.value(0, &[1.5, 1.0]), Ok(7.0));
    // One policy without an evaluated vector has none; with one, it is there.
    assert_eq!((p.policy_count(), p.evaluated(0)), (1, None));
    let with = int8_blob(&[3.0, 4.0]);
    let q = Small::from_blob(&with).unwrap();
    assert_eq!(q.evaluated(0), Some(&[3.0, 4.0][..]));
    assert_eq!(q.evaluated(1), None);
}

/// A loader kept in place (a controller's `static`): empty, it refuses every evaluation; a
/// load fills it; a refused load leaves it empty, never half a policy; a good load runs again.
#[test]
fn a_loader_in_place_is_empty_until_a_load_and_empty_again_after_a_refused_one() {
    let bytes = blob();
    // The same bytes with a payload byte flipped: refused (CRC) below.
    let mut bad = bytes.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 1;
    let mut p = Small::empty();
    let (mut a, mut v) = ([0.0f32; 2], [0.0f32; 2]);
    assert_eq!(p.act(&[1.5, 1.0], &mut []), Err(EvalError::NoPolicy));
    assert_eq!(p.values(&[], &mut []), Err(EvalError::NoPolicy));
    assert_eq!(p.value_last_obs(0), Err(EvalError::NoSuchObjective { index: 0, count: 0 }));
    p.load(&bytes).unwrap();
    p.act(&[1.5, 1.0], &mut a).unwrap();
    assert_eq!(a, [2.0, -0.75]);
    // Nothing of a refused blob runs.
    assert!(p.load(&bad).is_err());
    assert_eq!((p.obs_dim(), p.policy_count(), p.num_objectives()), (0, 1, 0));
    assert_eq!(p.act(&[], &mut []), Err(EvalError::NoPolicy));
    // A blob wider than `load_exact`'s sizes (4 sensors here, the blob has 2): refused too.
    assert!(matches!(p.load_exact(&bytes), Err(mow_policy::BlobError::Shape { .. })));
    assert_eq!(p.act(&[], &mut []), Err(EvalError::NoPolicy));
    p.load(&bytes).unwrap();
    p.values(&[1.5, 1.0], &mut v).unwrap();
    assert_eq!(v, [4.0, -0.5]);
}
