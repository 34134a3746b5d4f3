//! A preference-conditioned policy (format v3): the preference reaches the actor and the
//! critics as inputs after the normalised observation, is validated at the interface, and
//! switching it decodes nothing.

use mow_core::blob::v2::{self, Nested, PolicyEntry, PolicySet};
use mow_core::blob::{Dense, Floats, Mlp, Net, Normaliser, ObjectiveMeta, Provenance};
use mow_core::nn::Activation;
use mow_core::objectives::{Direction, EpisodeMetric};
use mow_policy::{EvalError, Policy};

type Small<'a> = Policy<'a, 8, 3, 8, 3>;

fn le(xs: &[f32]) -> Vec<u8> {
    xs.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn f(b: &[u8]) -> Floats<'_> {
    Floats::from_le_bytes(b).unwrap()
}

/// The arrays of a policy with 2 observations, 1 action and 2 objectives: each network one
/// linear layer over [x0, x1, w0, w1] (the normalised observation, then the preference).
struct Arrays {
    mean: Vec<u8>,
    inv_std: Vec<u8>,
    bound: [Vec<u8>; 2],
    actor_w: Vec<u8>,
    actor_b: Vec<u8>,
    critic_w: [Vec<u8>; 2],
    zero: Vec<u8>,
    w: Vec<u8>,
    scale: Vec<u8>,
    log_std: Vec<u8>,
}

fn arrays() -> Arrays {
    Arrays {
        mean: le(&[1.0, 0.0]),
        inv_std: le(&[0.5, 2.0]),
        bound: [le(&[-100.0]), le(&[100.0])],
        // action = 1 x0 - 2 x1 + 8 w0 - 4 w1 + 0.5
        actor_w: le(&[1.0, -2.0, 8.0, -4.0]),
        actor_b: le(&[0.5]),
        // V_0 = x0 + 10 w0, V_1 = x1 + 10 w1
        critic_w: [le(&[1.0, 0.0, 10.0, 0.0]), le(&[0.0, 1.0, 0.0, 10.0])],
        zero: le(&[0.0]),
        w: le(&[1.0, 0.0, 0.0, 1.0]),
        scale: le(&[1.0, 1.0]),
        log_std: le(&[-0.5]),
    }
}

fn one(w: &[u8], b: &[u8], inputs: u16) -> Net<'static> {
    let (w, b): (&'static [u8], &'static [u8]) = (w.to_vec().leak(), b.to_vec().leak());
    let l = Dense { inputs, outputs: 1, weight: f(w), bias: f(b) };
    Net::F32(Mlp { layers: heapless::Vec::from_slice(&[l]).unwrap() })
}

/// The blob: format 3 when `preference_dim` is 2, format 2 (networks over the observation
/// alone) when it is 0.
fn blob(preference_dim: u16) -> Vec<u8> {
    let a = arrays();
    let inputs = 2 + preference_dim;
    let cut = |w: &Vec<u8>| w[..4 * inputs as usize].to_vec();
    let meta = |name, label| ObjectiveMeta { name, label, direction: Direction::Maximize, metric: EpisodeMetric::Sum };
    let entry = PolicyEntry {
        provenance: Provenance {
            env_id: "Test-v0",
            algorithm: "ppo-pref",
            seed: 1,
            env_steps: 0,
            project_version: "test",
        },
        activation: Activation::Relu,
        obs_norm: Normaliser { mean: f(&a.mean), inv_std: f(&a.inv_std), clip: 10.0 },
        actor: one(&cut(&a.actor_w), &a.actor_b, inputs),
        log_std: f(&a.log_std),
        critics: heapless::Vec::from_slice(&[
            one(&cut(&a.critic_w[0]), &a.zero, inputs),
            one(&cut(&a.critic_w[1]), &a.zero, inputs),
        ])
        .unwrap(),
        w: f(&a.w),
        value_scale: f(&a.scale),
        evaluated: f(&[]),
    };
    let mut e = [0u8; 512];
    let n = v2::encode_entry(&entry, &mut e).unwrap();
    let set = PolicySet {
        obs_dim: 2,
        act_dim: 1,
        preference_dim,
        objectives: heapless::Vec::from_slice(&[meta("speed", "Speed"), meta("energy", "Energy")]).unwrap(),
        action_low: f(&a.bound[0]),
        action_high: f(&a.bound[1]),
        policies: heapless::Vec::from_slice(&[Nested(&e[..n])]).unwrap(),
        layout: mow_core::nn::Layout::InputMajor,
    };
    let mut out = vec![0u8; 2048];
    let n = v2::encode_set(&set, &mut out).unwrap();
    out.truncate(n);
    out
}

/// The actor by hand: observation normalised with mean (1, 0) and inv_std (0.5, 2).
fn action_by_hand(obs: [f32; 2], pref: [f32; 2]) -> f32 {
    let x = [(obs[0] - 1.0) * 0.5, (obs[1] - 0.0) * 2.0];
    x[0] - 2.0 * x[1] + 8.0 * pref[0] - 4.0 * pref[1] + 0.5
}

#[test]
fn the_preference_reaches_the_actor_and_the_critics() {
    let bytes = blob(2);
    let mut p = Small::from_blob(&bytes).unwrap();
    assert!(p.is_conditioned());
    assert_eq!(p.format_version(), 3);
    assert_eq!(p.preference(), Some(&[0.5, 0.5][..]), "uniform after boot");
    let obs = [3.0f32, 0.25];
    let mut a = [0.0f32];
    p.act(&obs, &mut a).unwrap();
    assert_eq!(a[0], action_by_hand(obs, [0.5, 0.5]));
    let mut seen = Vec::new();
    for pref in [[1.0f32, 0.0], [0.0, 1.0], [0.25, 0.75], [1.0, 0.0]] {
        p.set_preference(&pref).unwrap();
        assert_eq!(p.preference(), Some(&pref[..]));
        p.act(&obs, &mut a).unwrap();
        assert_eq!(a[0], action_by_hand(obs, pref), "{pref:?}");
        let mut v = [0.0f32; 2];
        p.values(&obs, &mut v).unwrap();
        assert_eq!(v, [(obs[0] - 1.0) * 0.5 + 10.0 * pref[0], obs[1] * 2.0 + 10.0 * pref[1]]);
        seen.push(a[0]);
    }
    // Different preferences, different actions; the same preference, the same bits.
    assert_ne!(seen[0], seen[1]);
    assert_eq!(seen[0].to_bits(), seen[3].to_bits());
    // A new preference invalidates the loaded input: the monitor must see a fresh observation.
    p.set_preference(&[0.5, 0.5]).unwrap();
    assert_eq!(p.value_last_obs(0), Err(EvalError::NoObservation));
}

#[test]
fn a_malformed_preference_is_refused_and_changes_nothing() {
    let bytes = blob(2);
    let mut p = Small::from_blob(&bytes).unwrap();
    p.set_preference(&[0.75, 0.25]).unwrap();
    for (bad, want) in [
        (&[1.0f32][..], EvalError::PreferenceLength { expected: 2, got: 1 }),
        (&[0.5, 0.25, 0.25], EvalError::PreferenceLength { expected: 2, got: 3 }),
        (&[f32::NAN, 1.0], EvalError::NonFinitePreference { index: 0 }),
        (&[0.5, f32::INFINITY], EvalError::NonFinitePreference { index: 1 }),
        (&[1.5, -0.5], EvalError::NegativePreference { index: 1 }),
        (&[0.5, 0.6], EvalError::PreferenceSum { sum_millis: 1100 }),
        (&[0.0, 0.0], EvalError::PreferenceSum { sum_millis: 0 }),
    ] {
        assert_eq!(p.set_preference(bad), Err(want), "{bad:?}");
        assert!(!want.to_string().is_empty());
        assert_eq!(p.preference(), Some(&[0.75, 0.25][..]), "unchanged after {bad:?}");
    }
    // Within the tolerance.
    p.set_preference(&[0.7005, 0.3]).unwrap();
    // A policy over the observation alone takes no preference.
    let plain = blob(0);
    let mut q = Small::from_blob(&plain).unwrap();
    assert!(!q.is_conditioned());
    assert_eq!(q.preference(), None);
    assert_eq!(q.set_preference(&[0.5, 0.5]), Err(EvalError::NotConditioned));
}

#[test]
fn the_preference_needs_no_room_in_the_observation_buffer() {
    let bytes = blob(2);
    // The build's capacity counts the sensors (2) and the objectives (2); the preference is
    // held apart, so a build sized for the plain policy runs the conditioned one.
    let mut p = Policy::<'_, 2, 1, 1, 2>::from_blob(&bytes).unwrap();
    p.set_preference(&[0.0, 1.0]).unwrap();
    let mut a = [0.0f32];
    p.act(&[3.0, 0.25], &mut a).unwrap();
    assert_eq!(a[0], action_by_hand([3.0, 0.25], [0.0, 1.0]));
    assert!(matches!(
        Policy::<'_, 2, 1, 1, 1>::from_blob(&bytes),
        Err(mow_core::blob::BlobError::ExceedsCapacity { what: "objective count", needed: 2, capacity: 1 })
    ));
}

#[test]
fn the_errors_are_standard_errors() {
    let errors: Vec<Box<dyn std::error::Error>> = vec![
        Box::new(EvalError::NotConditioned),
        Box::new(EvalError::PreferenceSum { sum_millis: 1100 }),
        Box::new(mow_core::blob::BlobError::TooShort { len: 3 }),
    ];
    for e in &errors {
        assert!(!e.to_string().is_empty());
        assert!(e.source().is_none());
    }
    assert!(errors[1].to_string().contains("1.100"), "{}", errors[1]);
}
