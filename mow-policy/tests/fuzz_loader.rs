//! Hammers the blob loader with arbitrary, truncated and bit-flipped blobs. None may panic;
//! each is either refused with a `BlobError` or, if accepted, evaluates to finite outputs
//! (or a typed `EvalError`) on any observation, NaN included.
//!
//! The default suite runs 30,000 inputs. The long run (documented in docs/BLOB_FORMAT.md):
//! `MOW_FUZZ_ITERS=1000000 cargo test --release -p mow-policy --test fuzz_loader -- --nocapture`

use std::collections::BTreeMap;

use mow_core::blob::{self, BlobError, Dense, Floats, Mlp, Normaliser, ObjectiveMeta, PolicyBlob, Provenance};
use mow_core::nn::Activation;
use mow_core::objectives::{Direction, EpisodeMetric};
use mow_policy::{EvalError, Policy};
use rand::{Rng, SeedableRng, rngs::StdRng};

type Small<'a> = Policy<'a, 8, 3, 8, 3>;

fn le(xs: &[f32]) -> Vec<u8> {
    xs.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A valid blob: obs 6 -> 5 -> 4 -> act 3 (tanh), three critics 6 -> 4 -> 1.
fn valid_blob(rng: &mut StdRng) -> Vec<u8> {
    let mut r = |n: usize| le(&(0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<_>>());
    let arrays: Vec<Vec<u8>> = vec![
        r(6),
        le(&[1.0; 6]),
        le(&[-0.4; 3]),
        le(&[0.4; 3]),
        r(30),
        r(5),
        r(20),
        r(4),
        r(12),
        r(3),
        r(3),
        r(24),
        r(4),
        r(4),
        r(1),
        r(24),
        r(4),
        r(4),
        r(1),
        r(24),
        r(4),
        r(4),
        r(1),
        le(&[0.5, 0.25, 0.25, 0.0, 1.0, 0.0, 0.2, 0.2, 0.6]),
        le(&[1.0, 2.0, 3.0]),
    ];
    let f = |i: usize| Floats::from_le_bytes(&arrays[i]).unwrap();
    let mut objectives = heapless::Vec::new();
    for (n, l) in [("mel", "MEL"), ("lvel", "LVel"), ("qim", "QIm")] {
        objectives
            .push(ObjectiveMeta { name: n, label: l, direction: Direction::Maximize, metric: EpisodeMetric::Sum })
            .unwrap();
    }
    let mut actor = heapless::Vec::new();
    actor.push(Dense { inputs: 6, outputs: 5, weight: f(4), bias: f(5) }).unwrap();
    actor.push(Dense { inputs: 5, outputs: 4, weight: f(6), bias: f(7) }).unwrap();
    actor.push(Dense { inputs: 4, outputs: 3, weight: f(8), bias: f(9) }).unwrap();
    let mut critics = heapless::Vec::new();
    for k in 0..3 {
        let b = 11 + 4 * k;
        let mut layers = heapless::Vec::new();
        layers.push(Dense { inputs: 6, outputs: 4, weight: f(b), bias: f(b + 1) }).unwrap();
        layers.push(Dense { inputs: 4, outputs: 1, weight: f(b + 2), bias: f(b + 3) }).unwrap();
        critics.push(Mlp { layers }).unwrap();
    }
    let p = PolicyBlob {
        provenance: Provenance {
            env_id: "Humanoid-v5",
            algorithm: "ppo-mw",
            seed: 1,
            env_steps: 2,
            project_version: "0.1.0",
        },
        obs_dim: 6,
        act_dim: 3,
        activation: Activation::Tanh,
        objectives,
        obs_norm: Normaliser { mean: f(0), inv_std: f(1), clip: 5.0 },
        action_low: f(2),
        action_high: f(3),
        actor: Mlp { layers: actor },
        log_std: f(10),
        critics,
        w: f(23),
        value_scale: f(24),
    };
    let mut out = vec![0u8; 4096];
    let n = blob::encode(&p, &mut out).unwrap();
    out.truncate(n);
    out
}

fn reseal(b: &mut [u8]) {
    if b.len() < blob::HEADER_LEN {
        return;
    }
    let len = (b.len() - blob::HEADER_LEN) as u32;
    b[8..12].copy_from_slice(&len.to_le_bytes());
    let crc = blob::crc32(&b[blob::HEADER_LEN..]);
    b[12..16].copy_from_slice(&crc.to_le_bytes());
}

fn mutate(good: &[u8], rng: &mut StdRng) -> (Vec<u8>, &'static str) {
    let mut b = good.to_vec();
    let kind = rng.random_range(0..8);
    let name = match kind {
        0 => {
            for _ in 0..rng.random_range(1..=4) {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
            "bit flips"
        }
        1 => {
            for _ in 0..rng.random_range(1..=3) {
                let i = rng.random_range(blob::HEADER_LEN..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
            reseal(&mut b);
            "payload bit flips, resealed"
        }
        2 => {
            b.truncate(rng.random_range(0..b.len()));
            "truncated"
        }
        3 => {
            b.truncate(rng.random_range(blob::HEADER_LEN..b.len()));
            reseal(&mut b);
            "truncated, resealed"
        }
        4 => {
            let n = rng.random_range(0..400);
            b = (0..n).map(|_| rng.random()).collect();
            "random bytes"
        }
        5 => {
            let n = rng.random_range(0..400);
            b.truncate(blob::HEADER_LEN);
            b.extend((0..n).map(|_| rng.random::<u8>()));
            reseal(&mut b);
            "valid header, random payload"
        }
        6 => {
            let i = rng.random_range(blob::HEADER_LEN..b.len());
            if rng.random_bool(0.5) {
                b.insert(i, rng.random());
            } else {
                b.remove(i);
            }
            reseal(&mut b);
            "byte inserted or deleted, resealed"
        }
        _ => {
            let i = rng.random_range(blob::HEADER_LEN..b.len());
            let n = rng.random_range(1..6).min(b.len() - i);
            let v = if rng.random_bool(0.5) { 0xff } else { 0x00 };
            b[i..i + n].fill(v);
            reseal(&mut b);
            "run of 0xff or 0x00, resealed"
        }
    };
    (b, name)
}

/// Counts a refusal under its variant's name (`CrcMismatch`, `Shape`, ...).
fn count(outcomes: &mut BTreeMap<String, usize>, e: &BlobError) {
    let name = format!("{e:?}");
    *outcomes.entry(name.split([' ', '{', '(']).next().unwrap().to_string()).or_default() += 1;
    assert!(!e.to_string().is_empty());
}

fn exercise(p: &mut Small<'_>, rng: &mut StdRng) {
    let n = p.obs_dim();
    for _ in 0..3 {
        let mut obs = [0.0f32; 8];
        for o in obs.iter_mut().take(n) {
            *o = match rng.random_range(0..10) {
                0 => f32::NAN,
                1 => f32::INFINITY,
                2 => rng.random_range(-1e30..1e30),
                _ => rng.random_range(-5.0..5.0),
            };
        }
        let (mut a, mut v, mut y) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
        let (na, nk) = (p.act_dim(), p.num_objectives());
        let refused = match p.act(&obs[..n], &mut a[..na]) {
            Ok(()) => {
                assert!(a[..na].iter().all(|x| x.is_finite()));
                false
            }
            Err(EvalError::NonFiniteObservation { index }) => {
                assert!(!obs[index].is_finite());
                true
            }
            Err(e) => {
                assert_eq!(e, EvalError::NonFiniteOutput);
                false
            }
        };
        // The monitor on the observation `act` loaded: no observation after a refused one,
        // else the same result, bit for bit, as the monitor that loads it again.
        let (mut v2, mut y2) = ([0.0f32; 3], [0.0f32; 3]);
        let last = p.monitor_last_obs(&mut v2[..nk], &mut y2[..nk]);
        let last_j = p.value_last_obs(nk - 1);
        let full = p.monitor(&obs[..n], &mut v[..nk], &mut y[..nk]);
        if refused {
            assert_eq!(last, Err(EvalError::NoObservation));
            assert_eq!(last_j, Err(EvalError::NoObservation));
            assert!(full.is_err());
        } else {
            assert_eq!(last, full);
            if full.is_ok() {
                assert!(y[..nk].iter().chain(&v[..nk]).all(|x| x.is_finite()));
                assert_eq!(v2.map(f32::to_bits), v.map(f32::to_bits));
                assert_eq!(y2.map(f32::to_bits), y.map(f32::to_bits));
                assert_eq!(last_j.map(f32::to_bits), Ok(v[nk - 1].to_bits()));
            }
        }
        // Wrong lengths are errors, not panics.
        assert!(p.act(&obs[..n.saturating_sub(1)], &mut a[..na]).is_err());
    }
}

#[test]
fn the_loader_never_panics_on_mutated_blobs() {
    let iters: usize = std::env::var("MOW_FUZZ_ITERS").ok().and_then(|s| s.parse().ok()).unwrap_or(30_000);
    let mut rng = StdRng::seed_from_u64(0xf022);
    let good = valid_blob(&mut rng);
    let mut p = Small::from_blob(&good).expect("the unmutated blob loads");
    exercise(&mut p, &mut rng);

    let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
    let mut accepted = 0;
    for _ in 0..iters {
        let (bytes, _) = mutate(&good, &mut rng);
        match Small::from_blob(&bytes) {
            Ok(mut p) => {
                accepted += 1;
                exercise(&mut p, &mut rng);
            }
            Err(e) => count(&mut outcomes, &e),
        }
    }
    println!("{iters} mutated blobs: {accepted} accepted (finite outputs), refused by kind: {outcomes:?}");
    // The mutations reach deep into the loader, not just the header checks.
    for kind in ["CrcMismatch", "LengthMismatch", "Malformed", "BadMagic", "TooShort"] {
        assert!(outcomes.get(kind).copied().unwrap_or(0) > 0, "no {kind} among {outcomes:?}");
    }
    assert!(outcomes.len() >= 8, "{outcomes:?}");
    assert!(accepted > 0, "some payload bit flips leave a valid blob (a changed weight)");
}

#[test]
fn capacity_and_lengths_are_checked() {
    let mut rng = StdRng::seed_from_u64(3);
    let good = valid_blob(&mut rng);
    assert!(matches!(
        Policy::<'_, 5, 3, 8, 3>::from_blob(&good),
        Err(BlobError::ExceedsCapacity { what: "obs_dim", needed: 6, capacity: 5 })
    ));
    assert!(matches!(
        Policy::<'_, 8, 3, 4, 3>::from_blob(&good),
        Err(BlobError::ExceedsCapacity { what: "layer width", .. })
    ));
    assert!(matches!(Policy::<'_, 8, 3, 8, 2>::from_blob(&good), Err(BlobError::ExceedsCapacity { .. })));
    let mut p = Small::from_blob(&good).unwrap();
    let mut a = [0.0f32; 3];
    // Nothing to reuse before the first observation.
    assert_eq!(p.value_last_obs(0), Err(EvalError::NoObservation));
    assert_eq!(p.value_last_obs(3), Err(EvalError::NoSuchObjective { index: 3, count: 3 }));
    assert_eq!(p.act(&[0.0; 5], &mut a), Err(EvalError::ObsLength { expected: 6, got: 5 }));
    assert_eq!(p.act(&[0.0; 6], &mut a[..2]), Err(EvalError::OutLength { what: "action", expected: 3, got: 2 }));
    let mut obs = [0.1f32; 6];
    obs[4] = f32::NAN;
    assert_eq!(p.act(&obs, &mut a), Err(EvalError::NonFiniteObservation { index: 4 }));
    assert_eq!(p.objectives()[1].name, "lvel");
    assert_eq!(p.w(0, 1), Some(0.25));
    assert_eq!(p.w(3, 0), None);
}

#[test]
fn the_signed_loader_never_panics_and_accepts_only_the_signed_bytes() {
    let iters: usize = std::env::var("MOW_FUZZ_ITERS").ok().and_then(|s| s.parse().ok()).unwrap_or(30_000) / 3;
    let mut rng = StdRng::seed_from_u64(0x51a9);
    let good = valid_blob(&mut rng);
    let seed = [5u8; 32];
    let pk = mow_core::signature::public_key(&seed);
    let mut signed = good.clone();
    signed.extend_from_slice(&mow_core::signature::trailer(&good, &seed).unwrap());
    assert!(Small::from_signed_blob(&signed, &pk).is_ok());
    assert_eq!(Small::from_signed_blob(&good, &pk).err(), Some(BlobError::Unsigned));
    let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
    for _ in 0..iters {
        // Mutate the whole signed blob, trailer included (the resealing mutations recompute
        // the CRC, as an attacker would).
        let (bytes, how) = mutate(&signed, &mut rng);
        match Small::from_signed_blob(&bytes, &pk) {
            Ok(mut p) => {
                assert_eq!(bytes, signed, "{how}: only the signed bytes load");
                exercise(&mut p, &mut rng);
            }
            Err(e) => count(&mut outcomes, &e),
        }
    }
    println!("{iters} mutated signed blobs refused by kind: {outcomes:?}");
    for kind in ["BadSignature", "Unsigned"] {
        assert!(outcomes.get(kind).copied().unwrap_or(0) > 0, "no {kind} among {outcomes:?}");
    }
}

/// A valid version-2 set: policy 0 f32 (6 -> 5 -> 3, critics 6 -> 4 -> 1), policy 1 int8 (the
/// same shapes), each with its evaluated vector.
fn valid_set(rng: &mut StdRng) -> Vec<u8> {
    use mow_core::blob::v2::{self, Nested, PolicyEntry, PolicySet};
    use mow_core::blob::{Net, QDense, QMlp};
    use mow_core::quant::{I8s, LeI32s};
    let shapes: [&[(usize, usize)]; 4] = [&[(6, 5), (5, 3)], &[(6, 4), (4, 1)], &[(6, 4), (4, 1)], &[(6, 4), (4, 1)]];
    // f32 arrays: (weight, bias) per layer per network.
    let fl: Vec<Vec<(Vec<u8>, Vec<u8>)>> = shapes
        .iter()
        .map(|s| {
            s.iter()
                .map(|&(i, o)| {
                    let mut r = |n| le(&(0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<_>>());
                    (r(i * o), r(o))
                })
                .collect()
        })
        .collect();
    // int8 arrays: (weight, bias, multiplier, shift, out_scale) per layer per network.
    type Q = (Vec<u8>, Vec<u8>, Vec<u8>, Vec<u8>, Vec<u8>);
    let ql: Vec<Vec<Q>> = shapes
        .iter()
        .map(|s| {
            let last = s.len() - 1;
            s.iter()
                .enumerate()
                .map(|(k, &(i, o))| {
                    let w: Vec<u8> = (0..i * o).map(|_| rng.random::<u8>()).collect();
                    let b: Vec<u8> = (0..o).flat_map(|_| rng.random_range(-5000i32..5000).to_le_bytes()).collect();
                    if k == last {
                        let s = le(&(0..o).map(|_| rng.random_range(1e-5f32..1e-2)).collect::<Vec<_>>());
                        (w, b, vec![], vec![], s)
                    } else {
                        let m: Vec<u8> =
                            (0..o).flat_map(|_| rng.random_range(1i32 << 30..i32::MAX).to_le_bytes()).collect();
                        let n: Vec<u8> = (0..o).map(|_| rng.random_range(31u8..=40)).collect();
                        (w, b, m, n, vec![])
                    }
                })
                .collect()
        })
        .collect();
    let norm = (le(&[0.1, -0.2, 0.3, 0.0, 0.5, -1.0]), le(&[1.0, 2.0, 0.5, 1.0, 1.0, 3.0]));
    let (low, high, log_std) = (le(&[-0.4; 3]), le(&[0.4; 3]), le(&[-0.5; 3]));
    let (w, scale) = (le(&[0.5, 0.25, 0.25, 0.0, 1.0, 0.0, 0.2, 0.2, 0.6]), le(&[1.0, 2.0, 3.0]));
    let (e0, e1) = (le(&[100.0, 0.5, -0.2]), le(&[80.0, 0.7, -0.1]));
    fn f(b: &[u8]) -> Floats<'_> {
        Floats::from_le_bytes(b).unwrap()
    }
    let net_f32 = |n: usize| {
        let mut layers = heapless::Vec::new();
        for (l, (wb, bb)) in shapes[n].iter().zip(&fl[n]) {
            layers.push(Dense { inputs: l.0 as u16, outputs: l.1 as u16, weight: f(wb), bias: f(bb) }).unwrap();
        }
        Net::F32(Mlp { layers })
    };
    let net_i8 = |n: usize| {
        let mut layers = heapless::Vec::new();
        for (l, (wb, bb, mb, nb, sb)) in shapes[n].iter().zip(&ql[n]) {
            layers
                .push(QDense {
                    inputs: l.0 as u16,
                    outputs: l.1 as u16,
                    weight: I8s(wb),
                    bias: LeI32s::new(bb).unwrap(),
                    multiplier: LeI32s::new(mb).unwrap(),
                    shift: I8s(nb),
                    out_scale: f(sb),
                })
                .unwrap();
        }
        Net::Int8(QMlp { input_scale: 0.05, layers })
    };
    let entry = |int8: bool, eval: &'static str| {
        let net = |n| if int8 { net_i8(n) } else { net_f32(n) };
        PolicyEntry {
            provenance: Provenance {
                env_id: "Humanoid-v5",
                algorithm: eval,
                seed: 1,
                env_steps: 2,
                project_version: "0.1.0",
            },
            activation: Activation::Relu,
            obs_norm: Normaliser { mean: f(&norm.0), inv_std: f(&norm.1), clip: 5.0 },
            actor: net(0),
            log_std: f(&log_std),
            critics: (1..4).map(net).collect(),
            w: f(&w),
            value_scale: f(&scale),
            evaluated: f(if int8 { &e1 } else { &e0 }),
        }
    };
    let (mut b0, mut b1) = (vec![0u8; 4096], vec![0u8; 4096]);
    let n0 = v2::encode_entry(&entry(false, "ppo-mw"), &mut b0).unwrap();
    let n1 = v2::encode_entry(&entry(true, "ppo-linear"), &mut b1).unwrap();
    let mut objectives = heapless::Vec::new();
    for (n, l) in [("mel", "MEL"), ("lvel", "LVel"), ("qim", "QIm")] {
        objectives
            .push(ObjectiveMeta { name: n, label: l, direction: Direction::Maximize, metric: EpisodeMetric::Sum })
            .unwrap();
    }
    let mut policies = heapless::Vec::new();
    policies.push(Nested(&b0[..n0])).unwrap();
    policies.push(Nested(&b1[..n1])).unwrap();
    let set = PolicySet {
        obs_dim: 6,
        act_dim: 3,
        preference_dim: 0,
        objectives,
        action_low: f(&low),
        action_high: f(&high),
        policies,
        layout: mow_core::nn::Layout::InputMajor,
    };
    let mut out = vec![0u8; 8192];
    let n = v2::encode_set(&set, &mut out).unwrap();
    out.truncate(n);
    out
}

#[test]
fn the_v2_loader_never_panics_on_mutated_sets() {
    let iters: usize = std::env::var("MOW_FUZZ_ITERS").ok().and_then(|s| s.parse().ok()).unwrap_or(30_000) / 2;
    let mut rng = StdRng::seed_from_u64(0x5e72);
    let good = valid_set(&mut rng);
    let mut p = Small::from_blob(&good).expect("the unmutated set loads");
    assert_eq!((p.format_version(), p.policy_count()), (2, 2));
    exercise(&mut p, &mut rng);
    assert_eq!(p.select(&[0.0, 1.0, 0.0]), Ok(1));
    assert_eq!(p.view().actor.weight_type(), "int8");
    exercise(&mut p, &mut rng);
    let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
    let mut accepted = 0;
    for _ in 0..iters {
        let (bytes, how) = mutate(&good, &mut rng);
        match Small::from_blob(&bytes) {
            Ok(mut p) => {
                accepted += 1;
                exercise(&mut p, &mut rng);
                for i in 0..p.policy_count() + 1 {
                    let r = p.select_index(i);
                    assert_eq!(r.is_ok(), i < p.policy_count(), "{how}");
                    exercise(&mut p, &mut rng);
                }
                let w = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
                let i = p.select(&w).unwrap();
                assert!(i < p.policy_count());
                exercise(&mut p, &mut rng);
            }
            Err(e) => count(&mut outcomes, &e),
        }
    }
    println!("{iters} mutated v2 sets: {accepted} accepted (finite outputs), refused by kind: {outcomes:?}");
    for kind in ["CrcMismatch", "LengthMismatch", "Malformed", "BadValue", "Shape"] {
        assert!(outcomes.get(kind).copied().unwrap_or(0) > 0, "no {kind} among {outcomes:?}");
    }
    assert!(accepted > 0, "some payload bit flips leave a valid set (a changed weight)");
}

/// The version-4 form of `valid_set` (its tensors aligned and in the kernels' order).
fn valid_set_v4(rng: &mut StdRng) -> (Vec<u8>, Vec<u8>) {
    let v2 = valid_set(rng);
    let mut out = vec![0u8; 16384];
    let n = mow_core::blob::v4::encode_set(&mow_core::blob::v2::read_set(&v2).unwrap(), &mut out).unwrap();
    out.truncate(n);
    (v2, out)
}

/// A version-4 set acts bit for bit as the version-2 set it was written from, for both its
/// policies (f32 and int8) on observations of every kind; and its loader never panics on
/// mutations of it (a pad, an alignment, a padding weight as well as the fields of version 2).
#[test]
fn v4_sets_act_as_their_v2_sets_and_the_loader_never_panics_on_mutated_ones() {
    let iters: usize = std::env::var("MOW_FUZZ_ITERS").ok().and_then(|s| s.parse().ok()).unwrap_or(30_000) / 2;
    let mut rng = StdRng::seed_from_u64(0x4a11);
    let (v2, v4) = valid_set_v4(&mut rng);
    let (mut p2, mut p4) = (Small::from_blob(&v2).unwrap(), Small::from_blob(&v4).unwrap());
    assert_eq!((p4.format_version(), p4.policy_count()), (4, 2));
    assert_eq!(p4.view().layout, mow_core::nn::Layout::Blocked);
    for policy in 0..2 {
        p2.select_index(policy).unwrap();
        p4.select_index(policy).unwrap();
        for _ in 0..2000 {
            let obs: [f32; 6] = std::array::from_fn(|_| match rng.random_range(0..8) {
                0 => 0.0,
                1 => rng.random_range(-1e6..1e6),
                _ => rng.random_range(-5.0..5.0),
            });
            let (mut a2, mut a4) = ([0.0f32; 3], [0.0f32; 3]);
            assert_eq!(p2.act(&obs, &mut a2), p4.act(&obs, &mut a4));
            assert_eq!(a2.map(f32::to_bits), a4.map(f32::to_bits), "policy {policy}, {obs:?}");
            let (mut v2_, mut y2, mut v4_, mut y4) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
            assert_eq!(p2.monitor(&obs, &mut v2_, &mut y2), p4.monitor(&obs, &mut v4_, &mut y4));
            assert_eq!(v2_.map(f32::to_bits), v4_.map(f32::to_bits));
            assert_eq!(y2.map(f32::to_bits), y4.map(f32::to_bits));
        }
    }
    let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
    let mut accepted = 0;
    for _ in 0..iters {
        let (bytes, _) = mutate(&v4, &mut rng);
        match Small::from_blob(&bytes) {
            Ok(mut p) => {
                accepted += 1;
                for i in 0..p.policy_count() {
                    p.select_index(i).unwrap();
                    exercise(&mut p, &mut rng);
                }
            }
            Err(e) => count(&mut outcomes, &e),
        }
    }
    println!("{iters} mutated v4 sets: {accepted} accepted (finite outputs), refused by kind: {outcomes:?}");
    for kind in ["CrcMismatch", "LengthMismatch", "Malformed", "BadValue", "Shape"] {
        assert!(outcomes.get(kind).copied().unwrap_or(0) > 0, "no {kind} among {outcomes:?}");
    }
    assert!(accepted > 0, "some payload bit flips leave a valid set (a changed weight)");
}
