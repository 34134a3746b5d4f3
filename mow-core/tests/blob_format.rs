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

fn spec_blob(a: &Arrays) -> Vec<u8> {
    let payload = spec_payload(a);
    let mut out = b"MOWB".to_vec();
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&crc32_reference(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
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
