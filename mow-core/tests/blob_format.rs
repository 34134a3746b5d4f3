//! The wire format of blob v1, pinned: a blob assembled byte by byte from the specification in
//! docs/BLOB_FORMAT.md (with no serde or postcard involved) must equal what `encode` writes,
//! decode back to the same value, and equal the golden bytes below. Changing any of this means
//! a new format version.

use mow_core::blob::{
    self, BlobError, Dense, Floats, Mlp, Normaliser, ObjectiveMeta, PolicyBlob, Provenance, decode, encode,
};
use mow_core::nn::Activation;
use mow_core::objectives::{Direction, EpisodeMetric};

fn le(xs: &[f32]) -> Vec<u8> {
    xs.iter().flat_map(|x| x.to_le_bytes()).collect()
}

struct Arrays {
    mean: Vec<u8>,
    inv_std: Vec<u8>,
    low: Vec<u8>,
    high: Vec<u8>,
    a1w: Vec<u8>,
    a1b: Vec<u8>,
    a2w: Vec<u8>,
    a2b: Vec<u8>,
    c1w: Vec<u8>,
    c1b: Vec<u8>,
    c2w: Vec<u8>,
    c2b: Vec<u8>,
    log_std: Vec<u8>,
    w: Vec<u8>,
    scale: Vec<u8>,
}

fn arrays() -> Arrays {
    Arrays {
        mean: le(&[0.5, -1.0]),
        inv_std: le(&[2.0, 0.25]),
        low: le(&[-0.4]),
        high: le(&[0.4]),
        a1w: le(&[1.0, 0.0, -0.5, 2.0]),
        a1b: le(&[0.0, 0.125]),
        a2w: le(&[0.75, -0.25]),
        a2b: le(&[0.0625]),
        c1w: le(&[3.0, -3.0]),
        c1b: le(&[1.0]),
        c2w: le(&[-1.5, 0.5]),
        c2b: le(&[0.0]),
        log_std: le(&[-0.5]),
        w: le(&[0.75, 0.25, 0.0, 1.0]),
        scale: le(&[10.0, 0.5]),
    }
}

fn f(b: &[u8]) -> Floats<'_> {
    Floats::from_le_bytes(b).unwrap()
}

fn tiny(a: &Arrays) -> PolicyBlob<'_> {
    let mut objectives = heapless::Vec::new();
    objectives
        .push(ObjectiveMeta { name: "mer", label: "MER", direction: Direction::Maximize, metric: EpisodeMetric::Sum })
        .unwrap();
    objectives
        .push(ObjectiveMeta {
            name: "qctrl",
            label: "QCtrl",
            direction: Direction::Maximize,
            metric: EpisodeMetric::MeanPerStep,
        })
        .unwrap();
    let mut actor = heapless::Vec::new();
    actor.push(Dense { inputs: 2, outputs: 2, weight: f(&a.a1w), bias: f(&a.a1b) }).unwrap();
    actor.push(Dense { inputs: 2, outputs: 1, weight: f(&a.a2w), bias: f(&a.a2b) }).unwrap();
    let mut critics = heapless::Vec::new();
    for (w, b) in [(&a.c1w, &a.c1b), (&a.c2w, &a.c2b)] {
        let mut layers = heapless::Vec::new();
        layers.push(Dense { inputs: 2, outputs: 1, weight: f(w), bias: f(b) }).unwrap();
        critics.push(Mlp { layers }).unwrap();
    }
    PolicyBlob {
        provenance: Provenance {
            env_id: "Humanoid-v5",
            algorithm: "ppo-mw",
            seed: 300,
            env_steps: 1_000_000,
            project_version: "0.1.0",
        },
        obs_dim: 2,
        act_dim: 1,
        activation: Activation::Relu,
        objectives,
        obs_norm: Normaliser { mean: f(&a.mean), inv_std: f(&a.inv_std), clip: 10.0 },
        action_low: f(&a.low),
        action_high: f(&a.high),
        actor: Mlp { layers: actor },
        log_std: f(&a.log_std),
        critics,
        w: f(&a.w),
        value_scale: f(&a.scale),
    }
}

/// The specification, executed: unsigned varints (LEB128), strings and float arrays as a varint
/// byte length then the bytes, f32 as 4 little-endian bytes, enums as the varint of the variant
/// index, sequences as a varint count then the items, structs as their fields in order.
struct Spec(Vec<u8>);

impl Spec {
    fn varint(&mut self, mut x: u64) -> &mut Self {
        loop {
            let b = (x & 0x7f) as u8;
            x >>= 7;
            if x == 0 {
                self.0.push(b);
                return self;
            }
            self.0.push(b | 0x80);
        }
    }
    fn str(&mut self, s: &str) -> &mut Self {
        self.varint(s.len() as u64);
        self.0.extend_from_slice(s.as_bytes());
        self
    }
    fn floats(&mut self, b: &[u8]) -> &mut Self {
        self.varint(b.len() as u64);
        self.0.extend_from_slice(b);
        self
    }
    fn f32(&mut self, x: f32) -> &mut Self {
        self.0.extend_from_slice(&x.to_le_bytes());
        self
    }
    fn dense(&mut self, i: u64, o: u64, w: &[u8], b: &[u8]) -> &mut Self {
        self.varint(i).varint(o).floats(w).floats(b)
    }
}

fn spec_payload(a: &Arrays) -> Vec<u8> {
    let mut s = Spec(Vec::new());
    s.str("Humanoid-v5").str("ppo-mw").varint(300).varint(1_000_000).str("0.1.0"); // provenance
    s.varint(2).varint(1); // obs_dim, act_dim
    s.varint(0); // activation: Relu = 0, Tanh = 1
    s.varint(2); // two objectives: name, label, direction (Maximize = 0), metric (Length 0, Sum 1, MeanPerStep 2)
    s.str("mer").str("MER").varint(0).varint(1);
    s.str("qctrl").str("QCtrl").varint(0).varint(2);
    s.floats(&a.mean).floats(&a.inv_std).f32(10.0); // normaliser
    s.floats(&a.low).floats(&a.high);
    s.varint(2).dense(2, 2, &a.a1w, &a.a1b).dense(2, 1, &a.a2w, &a.a2b); // actor
    s.floats(&a.log_std);
    s.varint(2); // critics
    s.varint(1).dense(2, 1, &a.c1w, &a.c1b);
    s.varint(1).dense(2, 1, &a.c2w, &a.c2b);
    s.floats(&a.w).floats(&a.scale);
    s.0
}

/// CRC-32/ISO-HDLC bit by bit, independent of the `crc` crate.
fn crc32_reference(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { (c >> 1) ^ 0xedb8_8320 } else { c >> 1 };
        }
    }
    !c
}

/// The 16-byte header of the spec (magic, version, reserved, length, CRC-32), then `payload`.
fn envelope(version: u16, payload: &[u8]) -> Vec<u8> {
    let mut out = b"MOWB".to_vec();
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&crc32_reference(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

fn spec_blob(a: &Arrays) -> Vec<u8> {
    envelope(1, &spec_payload(a))
}

/// The 217 bytes of the tiny blob above, as `encode` wrote them when format v1 was fixed.
const GOLDEN_HEX: &str = concat!(
    "4d4f574201000000c900000044defb640b48756d616e6f69642d76350670706f2d6d77ac02c0843d05302e312e300201",
    "0002036d6572034d4552000105716374726c05514374726c0002080000003f000080bf08000000400000803e00002041",
    "04cdccccbe04cdcccc3e020202100000803f00000000000000bf0000004008000000000000003e0201080000403f0000",
    "80be040000803d04000000bf020102010800004040000040c0040000803f010201080000c0bf0000003f040000000010",
    "0000403f0000803e000000000000803f08000020410000003f",
);

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[test]
fn crc_matches_the_standard_check_value() {
    assert_eq!(blob::crc32(b"123456789"), 0xcbf4_3926);
    assert_eq!(crc32_reference(b"123456789"), 0xcbf4_3926);
}

#[test]
fn encode_writes_exactly_the_specified_bytes() {
    let a = arrays();
    let want = spec_blob(&a);
    let mut buf = [0u8; 1024];
    let n = encode(&tiny(&a), &mut buf).unwrap();
    assert_eq!(hex(&buf[..n]), hex(&want));
    assert_eq!(hex(&want), GOLDEN_HEX, "the golden bytes of format v1 changed");
}

#[test]
fn decode_reads_the_specified_bytes_back() {
    let a = arrays();
    let bytes = spec_blob(&a);
    assert_eq!(decode(&bytes).unwrap(), tiny(&a));
}

#[test]
fn every_header_defect_has_its_own_error() {
    let a = arrays();
    let good = spec_blob(&a);
    assert_eq!(decode(&good[..10]), Err(BlobError::TooShort { len: 10 }));
    let mut b = good.clone();
    b[0] = b'X';
    assert_eq!(decode(&b), Err(BlobError::BadMagic));
    let mut b = good.clone();
    b[4] = 2;
    assert_eq!(decode(&b), Err(BlobError::UnsupportedVersion { found: 2, supported: 1 }));
    let mut b = good.clone();
    b[7] = 1;
    assert_eq!(decode(&b), Err(BlobError::ReservedNotZero));
    assert!(matches!(decode(&good[..good.len() - 3]), Err(BlobError::LengthMismatch { .. })));
    let mut b = good.clone();
    let last = b.len() - 1;
    b[last] ^= 0x10;
    assert!(matches!(decode(&b), Err(BlobError::CrcMismatch { .. })));
}

fn reseal(mut b: Vec<u8>) -> Vec<u8> {
    let crc = crc32_reference(&b[16..]);
    b[12..16].copy_from_slice(&crc.to_le_bytes());
    let len = (b.len() - 16) as u32;
    b[8..12].copy_from_slice(&len.to_le_bytes());
    b
}

#[test]
fn payload_defects_are_refused_even_with_a_valid_crc() {
    let a = arrays();
    // W row 0 no longer sums to 1.
    let mut bad = arrays();
    bad.w = le(&[0.75, 0.5, 0.0, 1.0]);
    let mut s = spec_blob(&bad);
    s = reseal(s);
    assert_eq!(decode(&s), Err(BlobError::BadValue { what: "w (a row does not sum to 1)" }));
    // A NaN weight.
    let mut bad = arrays();
    bad.a2w = le(&[f32::NAN, 1.0]);
    assert!(matches!(decode(&spec_blob(&bad)), Err(BlobError::NonFinite { .. })));
    // A layer whose weight array is too short for its dims.
    let mut bad = arrays();
    bad.a1w = le(&[1.0, 0.0, -0.5]);
    assert!(matches!(decode(&spec_blob(&bad)), Err(BlobError::Shape { .. })));
    // Trailing bytes after a valid payload.
    let mut t = spec_blob(&a);
    t.push(0);
    assert_eq!(decode(&reseal(t)), Err(BlobError::TrailingBytes));
    // A truncated payload, resealed so the CRC matches.
    let t = spec_blob(&a);
    let cut = t[..t.len() - 5].to_vec();
    assert_eq!(decode(&reseal(cut)), Err(BlobError::Malformed));
    // encode refuses what decode would refuse.
    let mut bad = arrays();
    bad.scale = le(&[0.0, 1.0]);
    let mut buf = [0u8; 1024];
    assert!(matches!(encode(&tiny(&bad), &mut buf), Err(BlobError::BadValue { .. })));
    assert!(matches!(encode(&tiny(&a), &mut buf[..40]), Err(BlobError::BufferTooSmall { .. })));
}

// ---------------------------------------------------------------------------------------------
// Format version 2: a set of two policies, one f32 and one int8, assembled from the spec.

use mow_core::blob::v2::{self, Nested, PolicyEntry, PolicySet};
use mow_core::blob::{Net, QDense, QMlp, open};
use mow_core::quant::{I8s, LeI32s};

fn i32s(xs: &[i32]) -> Vec<u8> {
    xs.iter().flat_map(|x| x.to_le_bytes()).collect()
}
fn i8s(xs: &[i8]) -> Vec<u8> {
    xs.iter().map(|&x| x as u8).collect()
}

/// The int8 entry's arrays: actor 2 -> 2 (ReLU) -> 1, critics 2 -> 1.
struct QArrays {
    w1: Vec<u8>,
    b1: Vec<u8>,
    m1: Vec<u8>,
    n1: Vec<u8>,
    w2: Vec<u8>,
    b2: Vec<u8>,
    s2: Vec<u8>,
    cw: Vec<u8>,
    cb: Vec<u8>,
    cs: Vec<u8>,
    empty: Vec<u8>,
    eval_a: Vec<u8>,
    eval_b: Vec<u8>,
}

fn qarrays() -> QArrays {
    QArrays {
        w1: i8s(&[1, -2, 3, 4]),
        b1: i32s(&[10, -20]),
        m1: i32s(&[1 << 30, (1 << 30) + 1]),
        n1: i8s(&[31, 32]),
        w2: i8s(&[5, -6]),
        b2: i32s(&[7]),
        s2: le(&[0.5]),
        cw: i8s(&[1, 1]),
        cb: i32s(&[0]),
        cs: le(&[1.0]),
        empty: Vec::new(),
        eval_a: le(&[500.0, -0.25]),
        eval_b: le(&[300.0, -0.125]),
    }
}

fn f32_entry<'a>(a: &'a Arrays, q: &'a QArrays) -> PolicyEntry<'a> {
    let b = tiny(a);
    PolicyEntry {
        provenance: b.provenance,
        activation: Activation::Relu,
        obs_norm: b.obs_norm,
        actor: Net::F32(b.actor),
        log_std: b.log_std,
        critics: b.critics.into_iter().map(Net::F32).collect(),
        w: b.w,
        value_scale: b.value_scale,
        evaluated: f(&q.eval_a),
    }
}

fn int8_entry<'a>(a: &'a Arrays, q: &'a QArrays) -> PolicyEntry<'a> {
    let qd = |i, o, w: &'a [u8], b: &'a [u8], m: &'a [u8], n: &'a [u8], s: &'a [u8]| QDense {
        inputs: i,
        outputs: o,
        weight: I8s(w),
        bias: LeI32s::new(b).unwrap(),
        multiplier: LeI32s::new(m).unwrap(),
        shift: I8s(n),
        out_scale: f(s),
    };
    let mut actor = heapless::Vec::new();
    actor.push(qd(2, 2, &q.w1, &q.b1, &q.m1, &q.n1, &q.empty)).unwrap();
    actor.push(qd(2, 1, &q.w2, &q.b2, &q.empty, &q.empty, &q.s2)).unwrap();
    let mut critics = heapless::Vec::new();
    for _ in 0..2 {
        let mut layers = heapless::Vec::new();
        layers.push(qd(2, 1, &q.cw, &q.cb, &q.empty, &q.empty, &q.cs)).unwrap();
        critics.push(Net::Int8(QMlp { input_scale: 0.25, layers })).unwrap();
    }
    let b = tiny(a);
    PolicyEntry {
        provenance: Provenance { algorithm: "ppo-linear", seed: 7, ..b.provenance },
        activation: Activation::Relu,
        obs_norm: b.obs_norm,
        actor: Net::Int8(QMlp { input_scale: 0.25, layers: actor }),
        log_std: b.log_std,
        critics,
        w: f(&a.w),
        value_scale: f(&a.scale),
        evaluated: f(&q.eval_b),
    }
}

impl Spec {
    fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.floats(b)
    }
    fn provenance(&mut self, algorithm: &str, seed: u64) -> &mut Self {
        self.str("Humanoid-v5").str(algorithm).varint(seed).varint(1_000_000).str("0.1.0")
    }
}

/// Entry of the f32 policy: provenance, activation, normaliser, actor (Net variant 0 = F32,
/// then an MLP as in v1), log_std, critics (count, each variant 0 + MLP), W, value scales,
/// evaluated vector.
fn spec_f32_entry(a: &Arrays, q: &QArrays) -> Vec<u8> {
    let mut s = Spec(Vec::new());
    s.provenance("ppo-mw", 300).varint(0);
    s.floats(&a.mean).floats(&a.inv_std).f32(10.0);
    s.varint(0).varint(2).dense(2, 2, &a.a1w, &a.a1b).dense(2, 1, &a.a2w, &a.a2b);
    s.floats(&a.log_std);
    s.varint(2);
    s.varint(0).varint(1).dense(2, 1, &a.c1w, &a.c1b);
    s.varint(0).varint(1).dense(2, 1, &a.c2w, &a.c2b);
    s.floats(&a.w).floats(&a.scale).floats(&q.eval_a);
    s.0
}

/// Entry of the int8 policy: Net variant 1 = Int8: input scale (f32), layer count, each layer
/// inputs, outputs, then five byte strings: weight (i8), bias (i32 LE), multiplier (i32 LE),
/// shift (u8), out_scale (f32 LE).
fn spec_int8_entry(a: &Arrays, q: &QArrays) -> Vec<u8> {
    let mut s = Spec(Vec::new());
    s.provenance("ppo-linear", 7).varint(0);
    s.floats(&a.mean).floats(&a.inv_std).f32(10.0);
    s.varint(1).f32(0.25).varint(2);
    s.varint(2).varint(2).bytes(&q.w1).bytes(&q.b1).bytes(&q.m1).bytes(&q.n1).bytes(&[]);
    s.varint(2).varint(1).bytes(&q.w2).bytes(&q.b2).bytes(&[]).bytes(&[]).bytes(&q.s2);
    s.floats(&a.log_std);
    s.varint(2);
    for _ in 0..2 {
        s.varint(1).f32(0.25).varint(1);
        s.varint(2).varint(1).bytes(&q.cw).bytes(&q.cb).bytes(&[]).bytes(&[]).bytes(&q.cs);
    }
    s.floats(&a.w).floats(&a.scale).floats(&q.eval_b);
    s.0
}

/// The set: obs_dim, act_dim, objectives (as v1), action bounds, policy count, each policy as
/// a byte string (varint length, then its entry).
fn spec_set_blob(a: &Arrays, q: &QArrays) -> Vec<u8> {
    let mut s = Spec(Vec::new());
    s.varint(2).varint(1);
    s.varint(2).str("mer").str("MER").varint(0).varint(1).str("qctrl").str("QCtrl").varint(0).varint(2);
    s.floats(&a.low).floats(&a.high);
    s.varint(2).bytes(&spec_f32_entry(a, q)).bytes(&spec_int8_entry(a, q));
    envelope(2, &s.0)
}

/// The set of the f32 entry and the int8 entry (changed by `edit`), validated and encoded.
fn build_set(edit: impl Fn(&mut PolicyEntry)) -> Result<Vec<u8>, BlobError> {
    let (a, q) = (arrays(), qarrays());
    let (mut e1, mut e2) = ([0u8; 1024], [0u8; 1024]);
    let n1 = v2::encode_entry(&f32_entry(&a, &q), &mut e1).unwrap();
    let mut e = int8_entry(&a, &q);
    edit(&mut e);
    let n2 = v2::encode_entry(&e, &mut e2).unwrap();
    let b = tiny(&a);
    let mut policies = heapless::Vec::new();
    policies.push(Nested(&e1[..n1])).unwrap();
    policies.push(Nested(&e2[..n2])).unwrap();
    let set = PolicySet {
        obs_dim: 2,
        act_dim: 1,
        preference_dim: 0,
        objectives: b.objectives,
        action_low: b.action_low,
        action_high: b.action_high,
        policies,
        layout: mow_core::nn::Layout::InputMajor,
    };
    let mut buf = [0u8; 2048];
    let n = v2::encode_set(&set, &mut buf)?;
    Ok(buf[..n].to_vec())
}

/// The 429 bytes of the two-policy set above, as `encode_set` wrote them when format v2 was fixed.
const GOLDEN_V2_HEX: &str = concat!(
    "4d4f5742020000009d01000084eaf6c0020102036d6572034d4552000105716374726c05514374726c000204cdccccbe",
    "04cdcccc3e02b0010b48756d616e6f69642d76350670706f2d6d77ac02c0843d05302e312e3000080000003f000080bf",
    "08000000400000803e0000204100020202100000803f00000000000000bf0000004008000000000000003e0201080000",
    "403f000080be040000803d04000000bf02000102010800004040000040c0040000803f00010201080000c0bf0000003f",
    "0400000000100000403f0000803e000000000000803f08000020410000003f080000fa43000080bec3010b48756d616e",
    "6f69642d76350a70706f2d6c696e65617207c0843d05302e312e3000080000003f000080bf08000000400000803e0000",
    "2041010000803e0202020401fe0304080a000000ecffffff080000004001000040021f200002010205fa040700000000",
    "00040000003f04000000bf02010000803e01020102010104000000000000040000803f010000803e0102010201010400",
    "0000000000040000803f100000403f0000803e000000000000803f08000020410000003f0800009643000000be",
);

#[test]
fn v2_encode_writes_exactly_the_specified_bytes() {
    let (a, q) = (arrays(), qarrays());
    let want = spec_set_blob(&a, &q);
    assert_eq!(hex(&build_set(|_| {}).unwrap()), hex(&want));
    assert_eq!(hex(&want), GOLDEN_V2_HEX, "the golden bytes of format v2 changed");
}

#[test]
fn v2_opens_to_the_specified_policies() {
    let (a, q) = (arrays(), qarrays());
    let bytes = spec_set_blob(&a, &q);
    let opened = open(&bytes).unwrap();
    assert_eq!(opened.version(), 2);
    assert_eq!(opened.policy_count(), 2);
    let p0 = opened.policy(0).unwrap();
    let e0 = f32_entry(&a, &q);
    assert_eq!(p0.actor, e0.actor);
    assert_eq!(p0.evaluated.iter().collect::<Vec<_>>(), [500.0, -0.25]);
    let p1 = opened.policy(1).unwrap();
    assert_eq!(p1.actor, int8_entry(&a, &q).actor);
    assert_eq!(p1.provenance.algorithm, "ppo-linear");
    assert_eq!(p1.action_high.iter().collect::<Vec<_>>(), [0.4]);
    assert!(opened.policy(2).is_err());
    // v1's decode refuses v2 by version; open reads v1 as one f32 policy.
    assert_eq!(decode(&bytes), Err(BlobError::UnsupportedVersion { found: 2, supported: 1 }));
    let v1_bytes = spec_blob(&a);
    let v1 = open(&v1_bytes).unwrap();
    assert_eq!((v1.version(), v1.policy_count()), (1, 1));
    assert_eq!(v1.policy(0).unwrap().actor, Net::F32(tiny(&a).actor));
    let mut b = bytes.clone();
    b[4] = 5;
    assert_eq!(open(&b).map(|_| ()), Err(BlobError::UnsupportedVersion { found: 5, supported: 4 }));
    // The header's version is outside the CRC: a v2 payload read as v3 or v4 is refused, not
    // misread.
    for v in [3, 4] {
        b[4] = v;
        assert!(open(&b).is_err(), "read as version {v}");
    }
}

fn set_with(edit: impl Fn(&mut PolicyEntry)) -> Result<(), BlobError> {
    build_set(edit).map(|_| ())
}

#[test]
fn v2_defects_are_refused() {
    assert_eq!(set_with(|_| {}), Ok(()));
    let empty: &'static [u8] = &[];
    assert_eq!(
        set_with(|e| e.evaluated = Floats::from_le_bytes(empty).unwrap()),
        Err(BlobError::BadValue { what: "evaluated (every policy of a set needs its objective vector)" })
    );
    assert_eq!(
        set_with(|e| e.activation = Activation::Tanh),
        Err(BlobError::BadValue { what: "activation (int8 networks need relu)" })
    );
    let with_layer = |edit: fn(&mut QDense)| {
        set_with(move |e| {
            if let Net::Int8(m) = &mut e.actor {
                edit(&mut m.layers[0]);
            }
        })
    };
    const SHIFT0: &[u8] = &[0, 32];
    assert_eq!(with_layer(|l| l.shift = I8s(SHIFT0)), Err(BlobError::BadValue { what: "int8 shift (outside 1..=62)" }));
    const NEG: &[u8] = &[0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0x40];
    assert_eq!(
        with_layer(|l| l.multiplier = LeI32s::new(NEG).unwrap()),
        Err(BlobError::BadValue { what: "int8 multiplier (negative)" })
    );
    // A zero multiplier is allowed (the layer's output is then 0 plus nothing): only negative
    // ones are refused.
    const ZERO: &[u8] = &[0, 0, 0, 0, 0, 0, 0, 0x40];
    assert_eq!(with_layer(|l| l.multiplier = LeI32s::new(ZERO).unwrap()), Ok(()));
    const BIG: &[u8] = &[1, 0, 0, 0x40, 0, 0, 0, 0];
    assert_eq!(
        with_layer(|l| l.bias = LeI32s::new(BIG).unwrap()),
        Err(BlobError::BadValue { what: "int8 bias (beyond +-2^30)" })
    );
    const SCALE: &[u8] = &[0, 0, 0x80, 0x3f, 0, 0, 0x80, 0x3f];
    assert!(matches!(
        with_layer(|l| l.out_scale = Floats::from_le_bytes(SCALE).unwrap()),
        Err(BlobError::Shape { what: "layer out_scale", .. })
    ));
    assert!(matches!(
        set_with(|e| if let Net::Int8(m) = &mut e.actor {
            m.input_scale = 0.0
        }),
        Err(BlobError::BadValue { .. })
    ));
}

/// A preference-conditioned policy (format v3): 2 observations and 2 objectives, so the actor
/// and the critics take 4 inputs (the normalised observation, then the preference).
struct PrefArrays {
    aw: Vec<u8>,
    ab: Vec<u8>,
    cw: Vec<u8>,
    cb: Vec<u8>,
}

fn pref_arrays() -> PrefArrays {
    PrefArrays { aw: le(&[1.0, -0.5, 0.25, 2.0]), ab: le(&[0.125]), cw: le(&[0.5, 0.5, -1.0, 4.0]), cb: le(&[-0.25]) }
}

/// The conditioned set with the actor's and critics' input count `inputs` and the set's
/// `preference_dim`, validated and encoded.
fn build_pref_set(inputs: u16, preference_dim: u16) -> Result<Vec<u8>, BlobError> {
    let (a, p) = (arrays(), pref_arrays());
    let b = tiny(&a);
    fn one<'a>(w: &'a [u8], bias: &'a [u8], inputs: u16) -> Net<'a> {
        let l = Dense {
            inputs,
            outputs: 1,
            weight: Floats::from_le_bytes(&w[..4 * inputs as usize]).unwrap(),
            bias: f(bias),
        };
        Net::F32(Mlp { layers: heapless::Vec::from_slice(&[l]).unwrap() })
    }
    let (a_w, c_w) = (p.aw.clone(), p.cw.clone());
    let entry = PolicyEntry {
        provenance: Provenance { algorithm: "ppo-pref", seed: 5, ..b.provenance },
        activation: Activation::Relu,
        obs_norm: b.obs_norm,
        actor: one(&a_w, &p.ab, inputs),
        log_std: b.log_std,
        critics: heapless::Vec::from_slice(&[one(&c_w, &p.cb, inputs), one(&c_w, &p.cb, inputs)]).unwrap(),
        w: f(&a.w),
        value_scale: f(&a.scale),
        evaluated: f(&[]),
    };
    let mut e = [0u8; 1024];
    let n = v2::encode_entry(&entry, &mut e).unwrap();
    let set = PolicySet {
        obs_dim: 2,
        act_dim: 1,
        preference_dim,
        objectives: b.objectives,
        action_low: b.action_low,
        action_high: b.action_high,
        policies: heapless::Vec::from_slice(&[Nested(&e[..n])]).unwrap(),
        layout: mow_core::nn::Layout::InputMajor,
    };
    let mut buf = [0u8; 2048];
    let n = v2::encode_set(&set, &mut buf)?;
    Ok(buf[..n].to_vec())
}

/// v3 as docs/BLOB_FORMAT.md specifies it: v2's set with `preference_dim` after `act_dim`.
fn spec_pref_blob() -> Vec<u8> {
    let (a, p) = (arrays(), pref_arrays());
    let mut e = Spec(Vec::new());
    e.provenance("ppo-pref", 5).varint(0);
    e.floats(&a.mean).floats(&a.inv_std).f32(10.0);
    e.varint(0).varint(1).dense(4, 1, &p.aw, &p.ab);
    e.floats(&a.log_std);
    e.varint(2);
    for _ in 0..2 {
        e.varint(0).varint(1).dense(4, 1, &p.cw, &p.cb);
    }
    e.floats(&a.w).floats(&a.scale).floats(&[]);
    let mut s = Spec(Vec::new());
    s.varint(2).varint(1).varint(2);
    s.varint(2).str("mer").str("MER").varint(0).varint(1).str("qctrl").str("QCtrl").varint(0).varint(2);
    s.floats(&a.low).floats(&a.high);
    s.varint(1).bytes(&e.0);
    envelope(3, &s.0)
}

/// The 222 bytes of the v3 blob above, as `encode_set` wrote them when format v3 was fixed.
const GOLDEN_V3_HEX: &str = concat!(
    "4d4f574203000000ce0000009cb67c8c02010202036d6572034d4552000105716374726c05514374726c000204cdcccc",
    "be04cdcccc3e01a5010b48756d616e6f69642d76350870706f2d7072656605c0843d05302e312e3000080000003f0000",
    "80bf08000000400000803e0000204100010401100000803f000000bf0000803e00000040040000003e04000000bf0200",
    "010401100000003f0000003f000080bf0000804004000080be00010401100000003f0000003f000080bf000080400400",
    "0080be100000403f0000803e000000000000803f08000020410000003f00",
);

#[test]
fn v3_encode_writes_exactly_the_specified_bytes_and_opens_conditioned() {
    let want = spec_pref_blob();
    let got = build_pref_set(4, 2).unwrap();
    assert_eq!(hex(&got), hex(&want));
    assert_eq!(hex(&want), GOLDEN_V3_HEX, "the golden bytes of format v3 changed");
    let opened = open(&got).unwrap();
    assert_eq!((opened.version(), opened.policy_count()), (3, 1));
    let p = opened.policy(0).unwrap();
    assert!(p.is_conditioned());
    assert_eq!((p.preference_dim, p.net_inputs(), p.obs_norm.mean.len()), (2, 4, 2));
    // Not conditioned: version 2, preference_dim 0.
    let v2_bytes = spec_set_blob(&arrays(), &qarrays());
    let p2 = open(&v2_bytes).unwrap().policy(0).unwrap();
    assert!(!p2.is_conditioned());
    assert_eq!(p2.net_inputs(), 2);
}

#[test]
fn v3_defects_are_refused() {
    // The networks must take the observation and the preference.
    assert!(matches!(build_pref_set(2, 2), Err(BlobError::Shape { expected: 4, found: 2, .. })));
    // One preference weight per objective, not fewer.
    assert!(matches!(build_pref_set(3, 1), Err(BlobError::Shape { expected: 2, found: 1, .. })));
    // A v3 payload that says it is not conditioned is refused (that is version 2).
    let mut b = build_pref_set(4, 2).unwrap();
    assert_eq!(b[16 + 2], 2, "preference_dim follows obs_dim and act_dim");
    b[16 + 2] = 0;
    let crc = crc32_reference(&b[16..]);
    b[12..16].copy_from_slice(&crc.to_le_bytes());
    assert!(matches!(open(&b), Err(BlobError::BadValue { .. })), "{:?}", open(&b).map(|_| ()));
    // Truncated anywhere: an error, never a panic.
    let good = build_pref_set(4, 2).unwrap();
    for cut in 0..good.len() {
        assert!(open(&good[..cut]).is_err());
    }
}

/// The shape accessors read off the layer descriptors: an f32 MLP 3 -> 4 -> 2 and an int8 one
/// 3 -> 5 -> 2 (inputs, outputs, the widest layer, multiply-adds, layer count, shape).
#[test]
fn network_shapes_are_read_off_their_layers() {
    let none = f(&[]);
    let dense = |i, o| Dense { inputs: i, outputs: o, weight: none, bias: none };
    let mut layers = heapless::Vec::new();
    layers.push(dense(3, 4)).unwrap();
    layers.push(dense(4, 2)).unwrap();
    let mlp = Mlp { layers };
    assert_eq!((mlp.input_dim(), mlp.output_dim(), mlp.max_width(), mlp.macs()), (3, 2, 4, 3 * 4 + 4 * 2));
    let net = Net::F32(mlp);
    assert_eq!((net.input_dim(), net.output_dim(), net.max_width(), net.macs(), net.layer_count()), (3, 2, 4, 20, 2));
    assert_eq!(net.shape().as_slice(), [(3, 4), (4, 2)]);
    let q = |i, o| QDense {
        inputs: i,
        outputs: o,
        weight: I8s(&[]),
        bias: LeI32s::new(&[]).unwrap(),
        multiplier: LeI32s::new(&[]).unwrap(),
        shift: I8s(&[]),
        out_scale: none,
    };
    let mut layers = heapless::Vec::new();
    layers.push(q(3, 5)).unwrap();
    layers.push(q(5, 2)).unwrap();
    let net = Net::Int8(QMlp { input_scale: 1.0, layers });
    assert_eq!((net.input_dim(), net.output_dim(), net.max_width(), net.macs(), net.layer_count()), (3, 2, 5, 25, 2));
    assert_eq!(net.weight_type(), "int8");
    let empty = Mlp { layers: heapless::Vec::new() };
    assert_eq!((empty.input_dim(), empty.output_dim(), empty.max_width(), empty.macs()), (0, 0, 0, 0));
}

/// `validate` refuses each defect of the shared fields, the normaliser and W with its own
/// error, and accepts the values at each bound (a name of exactly the longest length, equal
/// action bounds, the smallest positive clip).
#[test]
fn validate_refuses_each_defect_and_accepts_each_bound() {
    let leaked = |xs: &[f32]| -> &'static [u8] { le(xs).leak() };
    let a = arrays();
    assert_eq!(tiny(&a).validate(), Ok(()));
    let check = |edit: &dyn Fn(&mut PolicyBlob)| {
        let mut b = tiny(&a);
        edit(&mut b);
        b.validate()
    };
    let longest: &'static str = "n".repeat(blob::MAX_NAME_LEN).leak();
    let too_long: &'static str = "n".repeat(blob::MAX_NAME_LEN + 1).leak();
    assert_eq!(check(&|b| b.objectives[0].name = longest), Ok(()));
    assert_eq!(check(&|b| b.objectives[0].label = longest), Ok(()));
    let bad_name = Err(BlobError::BadValue { what: "objective name" });
    assert_eq!(check(&|b| b.objectives[1].name = too_long), bad_name);
    assert_eq!(check(&|b| b.objectives[1].label = too_long), bad_name);
    assert_eq!(check(&|b| b.objectives[0].name = ""), bad_name);
    assert_eq!(check(&|b| b.obs_dim = 0), Err(BlobError::BadDims { what: "obs_dim", value: 0 }));
    assert_eq!(check(&|b| b.act_dim = 0), Err(BlobError::BadDims { what: "act_dim", value: 0 }));
    // Equal bounds are a fixed action; low above high is refused.
    let (lo, hi, up) = (leaked(&[0.25]), leaked(&[0.25]), leaked(&[0.5]));
    assert_eq!(check(&|b| (b.action_low, b.action_high) = (f(lo), f(hi))), Ok(()));
    assert_eq!(
        check(&|b| (b.action_low, b.action_high) = (f(up), f(hi))),
        Err(BlobError::BadValue { what: "action bounds (low > high)" })
    );
    let nan = leaked(&[f32::NAN]);
    assert!(check(&|b| b.action_high = f(nan)).is_err());
    let bad_clip = Err(BlobError::BadValue { what: "obs_norm.clip" });
    assert_eq!(check(&|b| b.obs_norm.clip = f32::MIN_POSITIVE), Ok(()));
    for clip in [0.0, -1.0, f32::INFINITY, f32::NAN] {
        assert_eq!(check(&|b| b.obs_norm.clip = clip), bad_clip, "clip {clip}");
    }
    let short = leaked(&[1.0]);
    assert!(check(&|b| b.obs_norm.inv_std = f(short)).is_err());
    let inf = leaked(&[0.5, f32::INFINITY]);
    assert!(check(&|b| b.obs_norm.mean = f(inf)).is_err());
    // W: a negative entry, a row off 1 by more than the tolerance; scales must be positive.
    let w_neg = leaked(&[1.25, -0.25, 0.0, 1.0]);
    assert_eq!(check(&|b| b.w = f(w_neg)), Err(BlobError::BadValue { what: "w (negative entry)" }));
    let w_off = leaked(&[0.75, 0.2495, 0.0, 1.0]);
    assert_eq!(check(&|b| b.w = f(w_off)), Err(BlobError::BadValue { what: "w (a row does not sum to 1)" }));
    let w_near = leaked(&[0.75, 0.24995, 0.0, 1.0]);
    assert_eq!(check(&|b| b.w = f(w_near)), Ok(()), "within the tolerance");
    let zero_scale = leaked(&[10.0, 0.0]);
    assert!(check(&|b| b.value_scale = f(zero_scale)).is_err());
}

/// What `open` reports of a v1 blob: dims, objective count, the widest layer, and policy 0 only.
#[test]
fn an_opened_v1_blob_reports_its_dims() {
    let a = arrays();
    let b = tiny(&a);
    assert_eq!((b.num_objectives(), b.max_width()), (2, 2));
    let bytes = spec_blob(&a);
    let opened = blob::open(&bytes).unwrap();
    assert_eq!((opened.obs_dim(), opened.act_dim(), opened.objectives().len()), (2, 1, 2));
    assert!(opened.policy(0).is_ok());
    assert_eq!(opened.policy(1).map(|_| ()), Err(BlobError::BadDims { what: "policy index", value: 1 }));
    // Two actions: the actor 2 -> 2 -> 2, two bounds and two log-stds.
    let two = |xs: &[f32]| -> &'static [u8] { le(xs).leak() };
    let mut wide = tiny(&a);
    wide.act_dim = 2;
    wide.actor.layers[1] =
        Dense { inputs: 2, outputs: 2, weight: f(two(&[1.0, 0.0, 0.0, 1.0])), bias: f(two(&[0.0, 0.0])) };
    (wide.action_low, wide.action_high) = (f(two(&[-1.0, -1.0])), f(two(&[1.0, 1.0])));
    wide.log_std = f(two(&[-0.5, -0.5]));
    let mut buf = [0u8; 1024];
    let n = encode(&wide, &mut buf).unwrap();
    let opened = blob::open(&buf[..n]).unwrap();
    assert_eq!((opened.obs_dim(), opened.act_dim()), (2, 2));
}

// Format version 4: the same two-policy set, every network tensor after a pad that puts its
// first byte at a multiple of 4 from the blob's first byte, f32 weights in blocks of 8 outputs
// and int8 weights in tiles of 4 outputs x 4 inputs (docs/BLOB_FORMAT.md, "Format version 4").

fn varint_len(mut x: usize) -> usize {
    let mut k = 1;
    while x >= 0x80 {
        x >>= 7;
        k += 1;
    }
    k
}

impl Spec {
    /// A pad (a byte string of 0-3 zero bytes), then `data` as a byte string whose first byte
    /// is at a multiple of 4 from the start of this buffer.
    fn tensor(&mut self, data: &[u8]) -> &mut Self {
        let k = (4 - (self.0.len() + 1 + varint_len(data.len())) % 4) % 4;
        self.bytes(&vec![0; k]).bytes(data)
    }
    fn dense4(&mut self, i: usize, o: usize, w: &[u8], b: &[u8]) -> &mut Self {
        // Input-major w(i, o) at 4 * (i * o_n + o) -> blocks of 8 outputs, zero padded.
        let blocks = o.div_ceil(8);
        let mut out = vec![0u8; blocks * 8 * i * 4];
        for ii in 0..i {
            for oo in 0..o {
                let at = 4 * (((oo / 8) * i + ii) * 8 + oo % 8);
                out[at..at + 4].copy_from_slice(&w[4 * (ii * o + oo)..4 * (ii * o + oo) + 4]);
            }
        }
        self.varint(i as u64).varint(o as u64).tensor(&out).tensor(b)
    }
    #[allow(clippy::too_many_arguments)]
    fn qdense4(&mut self, i: usize, o: usize, w: &[u8], b: &[u8], m: &[u8], n: &[u8], s: &[u8]) -> &mut Self {
        // Input-major w(i, o) at i * o_n + o -> tiles: tile (o / 4, i / 4), row o % 4, input i % 4.
        let groups = i.div_ceil(4);
        let mut out = vec![0u8; o.div_ceil(4) * groups * 16];
        for ii in 0..i {
            for oo in 0..o {
                out[((oo / 4) * groups + ii / 4) * 16 + (oo % 4) * 4 + ii % 4] = w[ii * o + oo];
            }
        }
        self.varint(i as u64).varint(o as u64).tensor(&out).tensor(b).tensor(m).bytes(n).tensor(s)
    }
}

fn spec4_f32_entry(a: &Arrays, q: &QArrays) -> Vec<u8> {
    let mut s = Spec(Vec::new());
    s.provenance("ppo-mw", 300).varint(0);
    s.floats(&a.mean).floats(&a.inv_std).f32(10.0);
    s.varint(0).varint(2).dense4(2, 2, &a.a1w, &a.a1b).dense4(2, 1, &a.a2w, &a.a2b);
    s.floats(&a.log_std);
    s.varint(2);
    s.varint(0).varint(1).dense4(2, 1, &a.c1w, &a.c1b);
    s.varint(0).varint(1).dense4(2, 1, &a.c2w, &a.c2b);
    s.floats(&a.w).floats(&a.scale).floats(&q.eval_a);
    s.0
}

fn spec4_int8_entry(a: &Arrays, q: &QArrays) -> Vec<u8> {
    let mut s = Spec(Vec::new());
    s.provenance("ppo-linear", 7).varint(0);
    s.floats(&a.mean).floats(&a.inv_std).f32(10.0);
    s.varint(1).f32(0.25).varint(2);
    s.qdense4(2, 2, &q.w1, &q.b1, &q.m1, &q.n1, &[]);
    s.qdense4(2, 1, &q.w2, &q.b2, &[], &[], &q.s2);
    s.floats(&a.log_std);
    s.varint(2);
    for _ in 0..2 {
        s.varint(1).f32(0.25).varint(1).qdense4(2, 1, &q.cw, &q.cb, &[], &[], &q.cs);
    }
    s.floats(&a.w).floats(&a.scale).floats(&q.eval_b);
    s.0
}

/// The set: obs_dim, act_dim, preference_dim (always present), objectives, action bounds,
/// policy count, each policy as a pad and a byte string (its entry, 4-byte aligned).
fn spec4_set_blob(a: &Arrays, q: &QArrays) -> Vec<u8> {
    let mut s = Spec(vec![0; 16]); // the header's 16 bytes first, so positions are the blob's
    s.varint(2).varint(1).varint(0);
    s.varint(2).str("mer").str("MER").varint(0).varint(1).str("qctrl").str("QCtrl").varint(0).varint(2);
    s.floats(&a.low).floats(&a.high);
    s.varint(2).tensor(&spec4_f32_entry(a, q)).tensor(&spec4_int8_entry(a, q));
    envelope(4, &s.0[16..])
}

/// The 767 bytes of the two-policy set in format version 4, as the spec above assembled them
/// when version 4 was fixed.
const GOLDEN_V4_HEX: &str = concat!(
    "4d4f574204000000ef020000b4660dff02010002036d6572034d4552000105716374726c05514374726c000204cdcccc",
    "be04cdcccc3e020200009b030b48756d616e6f69642d76350670706f2d6d77ac02c0843d05302e312e3000080000003f",
    "000080bf08000000400000803e00002041000202020100400000803f0000000000000000000000000000000000000000",
    "0000000000000000000000bf000000400000000000000000000000000000000000000000000000000200000800000000",
    "0000003e020100400000403f00000000000000000000000000000000000000000000000000000000000080be00000000",
    "000000000000000000000000000000000000000000000000020000040000803d04000000bf0200010201004000004040",
    "00000000000000000000000000000000000000000000000000000000000040c000000000000000000000000000000000",
    "000000000000000000000000020000040000803f00010201020000400000c0bf00000000000000000000000000000000",
    "0000000000000000000000000000003f0000000000000000000000000000000000000000000000000000000002000004",
    "00000000100000403f0000803e000000000000803f08000020410000003f080000fa43000080be020000a3020b48756d",
    "616e6f69642d76350a70706f2d6c696e65617207c0843d05302e312e3000080000003f000080bf08000000400000803e",
    "00002041010000803e0202020200001001030000fe0400000000000000000000020000080a000000ecffffff02000008",
    "0000004001000040021f2003000000000201001005fa0000000000000000000000000000020000040700000002000000",
    "000100040000003f04000000bf02010000803e0102010010010100000000000000000000000000000200000400000000",
    "02000000000100040000803f010000803e01020102000010010100000000000000000000000000000200000400000000",
    "02000000000100040000803f100000403f0000803e000000000000803f08000020410000003f0800009643000000be",
);

#[test]
fn v4_encode_writes_exactly_the_specified_bytes_and_opens_to_the_same_policies() {
    let (a, q) = (arrays(), qarrays());
    let want = spec4_set_blob(&a, &q);
    let v2_bytes = build_set(|_| {}).unwrap();
    let set = v2::read_set(&v2_bytes).unwrap();
    let mut buf = [0u8; 4096];
    let n = mow_core::blob::v4::encode_set(&set, &mut buf).unwrap();
    assert_eq!(hex(&buf[..n]), hex(&want));
    assert_eq!(hex(&want), GOLDEN_V4_HEX, "the golden bytes of format v4 changed");
    let opened = open(&want).unwrap();
    assert_eq!((opened.version(), opened.policy_count()), (4, 2));
    let p1 = opened.policy(1).unwrap();
    assert_eq!(p1.layout, mow_core::nn::Layout::Blocked);
    assert_eq!(p1.provenance.algorithm, "ppo-linear");
    let Net::Int8(m) = &p1.actor else { panic!("int8 actor") };
    // 2 inputs x 2 outputs in one tile of 4 x 4: row 0 holds w(0, 0) = 1, w(1, 0) = 3.
    assert_eq!(m.layers[0].weight.bytes().len(), 16);
    assert_eq!(&m.layers[0].weight.bytes()[..8], &[1, 3, 0, 0, (-2i8) as u8, 4, 0, 0]);
    for t in [m.layers[0].weight.bytes(), m.layers[0].bias.bytes(), m.layers[1].out_scale.0.bytes()] {
        assert_eq!((t.as_ptr() as usize - want.as_ptr() as usize) % 4, 0, "a tensor 4-byte aligned");
    }
}

/// Damage only version 4 can have: a pad that is not zero, a tensor moved off its alignment (a
/// pad one byte longer), padding weights that are not zero.
#[test]
fn v4_refuses_a_bad_pad_a_misaligned_tensor_and_nonzero_padding() {
    let (a, q) = (arrays(), qarrays());
    let good = spec4_set_blob(&a, &q);
    assert!(open(&good).is_ok());
    // The first entry's f32 actor layer: its weight tensor's pad, found by the spec's bytes.
    let body = spec4_f32_entry(&a, &q);
    let mut s = Spec(vec![0; 16]);
    s.varint(2).varint(1).varint(0);
    s.varint(2).str("mer").str("MER").varint(0).varint(1).str("qctrl").str("QCtrl").varint(0).varint(2);
    s.floats(&a.low).floats(&a.high).varint(2);
    let entry_pad_at = s.0.len();
    // A pad byte that is not zero (entry pads are 0-3 bytes; make the pad's content 1).
    let mut bad = good.clone();
    let k = bad[entry_pad_at] as usize;
    if k > 0 {
        bad[entry_pad_at + 1] = 1;
        assert_eq!(open(&reseal(bad.clone())).err(), Some(BlobError::Malformed));
    }
    // A pad of 4 bytes is not a pad.
    let mut four = good[..entry_pad_at].to_vec();
    four.extend_from_slice(&[4, 0, 0, 0, 0]);
    four.extend_from_slice(&good[entry_pad_at + 1 + k..]);
    assert_eq!(open(&reseal_len(four)).err(), Some(BlobError::Malformed));
    // The entry one byte off its alignment: a pad one byte longer (or shorter).
    let mut off = good[..entry_pad_at].to_vec();
    let k2 = if k < 3 { k + 1 } else { k - 1 };
    off.push(k2 as u8);
    off.extend(std::iter::repeat_n(0, k2));
    off.extend_from_slice(&good[entry_pad_at + 1 + k..]);
    assert!(matches!(open(&reseal_len(off)).err(), Some(BlobError::BadValue { .. })));
    // A padding weight that is not zero: the f32 actor's first layer has 2 outputs in a block
    // of 8, so output 2 of input 0 is padding.
    let w_at = find(&good, &body) + tensor_start(&body, &a);
    let mut pad = good.clone();
    pad[w_at + 4 * 2] = 1;
    assert!(matches!(open(&reseal(pad)).err(), Some(BlobError::BadValue { .. })));
}

/// Where `needle` starts in `hay`.
fn find(hay: &[u8], needle: &[u8]) -> usize {
    hay.windows(needle.len()).position(|w| w == needle).expect("the entry is in the blob")
}

/// Offset, inside the f32 entry, of its actor's first weight tensor's data.
fn tensor_start(_entry: &[u8], a: &Arrays) -> usize {
    let mut s = Spec(Vec::new());
    s.provenance("ppo-mw", 300).varint(0);
    s.floats(&a.mean).floats(&a.inv_std).f32(10.0);
    s.varint(0).varint(2).varint(2).varint(2);
    let before = s.0.len();
    s.tensor(&[0u8; 64]);
    before + (s.0.len() - before) - 64
}

/// The header's payload length and CRC made to match the payload again.
fn reseal_len(mut b: Vec<u8>) -> Vec<u8> {
    let n = (b.len() - 16) as u32;
    b[8..12].copy_from_slice(&n.to_le_bytes());
    reseal(b)
}

/// The loaders decode in place (`PolicySet::policy_into`, `blob::decode_into`: field by field
/// into the view, for a controller's small stack). Postcard's own decoding of the wire structs
/// (`PolicyEntry`, `PolicyBlob`, serde-derived) is the reference: on every single-byte change of
/// a policy both must accept or refuse alike, with the same error, and read the same policy.
#[test]
fn the_in_place_decoders_read_what_postcard_reads_on_every_changed_byte() {
    let (a, q) = (arrays(), qarrays());
    let bytes = spec_set_blob(&a, &q);
    let set = v2::read_set(&bytes).unwrap();
    let mut compared = 0;
    for i in 0..set.policies.len() {
        let entry = set.policies[i].0;
        for at in 0..entry.len() {
            for v in [0u8, 1, 2, 0x7f, 0x80, 0xff, entry[at].wrapping_add(1), entry[at].wrapping_sub(1)] {
                let mut e = entry.to_vec();
                e[at] = v;
                let mut s = set.clone();
                s.policies[i] = Nested(&e);
                let reference = match postcard::take_from_bytes::<PolicyEntry>(&e) {
                    Ok((pe, [])) => pe.validate(&s).map(|()| pe),
                    Ok(_) => Err(BlobError::TrailingBytes),
                    Err(_) => Err(BlobError::Malformed),
                };
                let mut view = blob::PolicyView::EMPTY;
                let got = s.policy_into(i, &mut view);
                match reference {
                    Ok(pe) => {
                        assert_eq!(got, Ok(()), "entry {i} byte {at} = {v:#x}");
                        assert_eq!((&view.actor, &view.critics[..], view.w), (&pe.actor, &pe.critics[..], pe.w));
                        assert_eq!(
                            (view.provenance, view.obs_norm, view.evaluated),
                            (pe.provenance, pe.obs_norm, pe.evaluated)
                        );
                        compared += 1;
                    }
                    Err(err) => assert_eq!(got, Err(err), "entry {i} byte {at} = {v:#x}"),
                }
            }
        }
    }
    assert!(compared > 50, "only {compared} changed entries were valid");

    let v1 = spec_blob(&a);
    for at in blob::HEADER_LEN..v1.len() {
        for v in [0u8, 1, 0x7f, 0x80, 0xff, v1[at].wrapping_add(1)] {
            let mut b = v1.clone();
            b[at] = v;
            let b = reseal(b);
            let reference = match postcard::take_from_bytes::<PolicyBlob>(&b[blob::HEADER_LEN..]) {
                Ok((pb, [])) => pb.validate().map(|()| pb),
                Ok(_) => Err(BlobError::TrailingBytes),
                Err(_) => Err(BlobError::Malformed),
            };
            assert_eq!(decode(&b), reference, "v1 byte {at} = {v:#x}");
        }
    }
}
