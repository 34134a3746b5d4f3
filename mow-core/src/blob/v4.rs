//! Format version 4: version 3's set of policies with every network tensor laid out for a
//! controller's kernels. `docs/BLOB_FORMAT.md` specifies it field by field.
//!
//! What changes from versions 2 and 3 (every other field, its encoding and its meaning are
//! theirs):
//! - `preference_dim` is always on the wire, after `act_dim` (0 for plain policies).
//! - **Alignment.** Every network weight, bias, multiplier and `out_scale` array, and every
//!   policy entry, starts at an offset from the blob's first byte that is a multiple of 4. A
//!   *pad* (a byte string of 0 to 3 zero bytes) before each of them makes it so. A controller
//!   that keeps the blob at a 4-byte aligned address can then load weights a word (or several)
//!   at a time.
//! - **Order** ([`Layout::Blocked`]): f32 weights in blocks of 8 outputs
//!   ([`crate::nn::blocked_index`]), int8 weights in tiles of 4 outputs x 4 inputs
//!   ([`crate::quant::tiled_index`]); the padding of the last block, tile row or tile column is
//!   zero (checked).
//!
//! The numbers do not change: the forward passes give every output the same arithmetic in
//! either layout, so a version-4 blob and the version-2 or -3 blob of the same policy act bit
//! for bit alike. [`encode_set`] writes version 4 from a set of version-2 entries.

#![allow(
    clippy::indexing_slicing,
    clippy::arithmetic_side_effects,
    reason = "positions are below the output's length (every write goes through `get_mut`), so sums of two fit; the header slices are of a 16-byte prefix"
)]

use serde::{Deserialize, Deserializer, Serialize};

use super::v2::{Nested, PolicyEntry, PolicySet};
use super::{BlobError, FORMAT_VERSION_4, Floats, HEADER_LEN, Net, ObjectiveMeta, QDense, Reader};
use crate::nn::{F32_BLOCK, Layout, blocked_index};
use crate::objectives::MAX_OBJECTIVES;
use crate::quant::{I8s, LeI32s, TILE, tiled_index};

/// A pad: 0 to 3 zero bytes, as a postcard byte string.
struct Pad;

impl<'de> Deserialize<'de> for Pad {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let b: &'de [u8] = <&'de [u8]>::deserialize(d)?;
        if b.len() > 3 || b.iter().any(|&x| x != 0) {
            return Err(serde::de::Error::custom("a pad is 0 to 3 zero bytes"));
        }
        Ok(Pad)
    }
}

/// A pad, then a byte string whose first byte is 4-byte aligned in the blob (checked after
/// decoding, [`aligned`]).
struct Tensor<'a>(&'a [u8]);

impl<'de: 'a, 'a> Deserialize<'de> for Tensor<'a> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (Pad, b) = <(Pad, &'de [u8])>::deserialize(d)?;
        Ok(Tensor(b))
    }
}

#[derive(Deserialize)]
struct SetWire<'a> {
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
    policies: heapless::Vec<Tensor<'a>, { super::v2::MAX_POLICIES }>,
}

/// `t`'s bytes, which must start a multiple of 4 bytes after `base` (a pointer difference,
/// never dereferenced).
fn aligned<'a>(t: &Tensor<'a>, base: *const u8) -> Result<&'a [u8], BlobError> {
    let off = (t.0.as_ptr() as usize).wrapping_sub(base as usize);
    if !off.is_multiple_of(4) {
        return Err(BlobError::BadValue { what: "tensor alignment (an array of version 4 starts 4-byte aligned)" });
    }
    Ok(t.0)
}

fn f32s<'a>(t: &Tensor<'a>, base: *const u8) -> Result<Floats<'a>, BlobError> {
    Floats::from_le_bytes(aligned(t, base)?).ok_or(BlobError::Malformed)
}

fn i32s<'a>(t: &Tensor<'a>, base: *const u8) -> Result<LeI32s<'a>, BlobError> {
    LeI32s::new(aligned(t, base)?).ok_or(BlobError::Malformed)
}

/// One f32 layer of a version-4 network: its sizes, then its padded weight and bias.
pub(crate) fn dense<'a>(r: &mut Reader<'a>, base: *const u8) -> Result<super::Dense<'a>, BlobError> {
    Ok(super::Dense {
        inputs: r.take()?,
        outputs: r.take()?,
        weight: f32s(&r.take()?, base)?,
        bias: f32s(&r.take()?, base)?,
    })
}

/// One int8 layer of a version-4 network: its sizes, then its padded weight, bias and
/// multiplier, its shift, its padded out_scale.
pub(crate) fn qdense<'a>(r: &mut Reader<'a>, base: *const u8) -> Result<QDense<'a>, BlobError> {
    Ok(QDense {
        inputs: r.take()?,
        outputs: r.take()?,
        weight: I8s(aligned(&r.take()?, base)?),
        bias: i32s(&r.take()?, base)?,
        multiplier: i32s(&r.take()?, base)?,
        shift: r.take()?,
        out_scale: f32s(&r.take()?, base)?,
    })
}

/// Reads a version-4 payload's shared fields (each entry's offset checked); its entries are
/// read by [`entry`].
pub(crate) fn read_set(bytes: &[u8]) -> Result<PolicySet<'_>, BlobError> {
    let payload = bytes.get(HEADER_LEN..).ok_or(BlobError::Malformed)?;
    let (s, rest) = postcard::take_from_bytes::<SetWire>(payload).map_err(|_| BlobError::Malformed)?;
    if !rest.is_empty() {
        return Err(BlobError::TrailingBytes);
    }
    let mut policies = heapless::Vec::new();
    for t in &s.policies {
        let e = aligned(t, bytes.as_ptr())?;
        // As many as the wire's vector held: the same capacity.
        policies.push(Nested(e)).map_err(|_| BlobError::Malformed)?;
    }
    Ok(PolicySet {
        obs_dim: s.obs_dim,
        act_dim: s.act_dim,
        preference_dim: s.preference_dim,
        objectives: s.objectives,
        action_low: s.action_low,
        action_high: s.action_high,
        policies,
        layout: Layout::Blocked,
    })
}

/// Writes postcard pieces into `out` from `pos` on, tracking the position, so that pads can
/// align what follows them.
struct Writer<'o> {
    out: &'o mut [u8],
    pos: usize,
}

impl Writer<'_> {
    fn full(&self) -> BlobError {
        BlobError::BufferTooSmall { capacity: self.out.len() }
    }

    fn put<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), BlobError> {
        let err = self.full();
        let rest = self.out.get_mut(self.pos..).ok_or(err)?;
        let n = postcard::to_slice(v, rest).map_err(|_| err)?.len();
        self.pos = self.pos.saturating_add(n);
        Ok(())
    }

    fn varint(&mut self, n: usize) -> Result<(), BlobError> {
        self.put(&u32::try_from(n).map_err(|_| BlobError::BadDims { what: "array length", value: n })?)
    }

    /// A pad, then a byte string of `len` bytes starting 4-byte aligned, its bytes from
    /// `fill`.
    fn tensor(&mut self, len: usize, fill: impl FnOnce(&mut [u8])) -> Result<(), BlobError> {
        let v = varint_len(len);
        let k = (4 - (self.pos.saturating_add(1).saturating_add(v)) % 4) % 4;
        self.put(&ZEROS[..k])?;
        self.varint(len)?;
        let end = self.pos.checked_add(len).ok_or(self.full())?;
        let err = self.full();
        let dst = self.out.get_mut(self.pos..end).ok_or(err)?;
        dst.fill(0);
        fill(dst);
        self.pos = end;
        Ok(())
    }

    fn net(&mut self, net: &Net) -> Result<(), BlobError> {
        match net {
            Net::F32(m) => {
                self.varint(0)?;
                self.varint(m.layers.len())?;
                for l in &m.layers {
                    let (i, o) = (l.inputs as usize, l.outputs as usize);
                    self.put(&l.inputs)?;
                    self.put(&l.outputs)?;
                    let len = crate::nn::blocked_len(i, o).and_then(|n| n.checked_mul(4)).ok_or(self.full())?;
                    self.tensor(len, |dst| {
                        for (ii, row) in l.weight.0.bytes().chunks_exact(4 * o.max(1)).enumerate() {
                            for (oo, v) in row.chunks_exact(4).enumerate() {
                                let at = 4 * blocked_index(i, ii, oo);
                                if let Some(d) = dst.get_mut(at..at + 4) {
                                    d.copy_from_slice(v);
                                }
                            }
                        }
                    })?;
                    self.tensor(l.bias.0.bytes().len(), |d| d.copy_from_slice(l.bias.0.bytes()))?;
                }
            }
            Net::Int8(m) => {
                self.varint(1)?;
                self.put(&m.input_scale)?;
                self.varint(m.layers.len())?;
                for l in &m.layers {
                    let (i, o) = (l.inputs as usize, l.outputs as usize);
                    self.put(&l.inputs)?;
                    self.put(&l.outputs)?;
                    let len = crate::quant::tiled_len(i, o).ok_or(self.full())?;
                    self.tensor(len, |dst| {
                        for (ii, row) in l.weight.bytes().chunks_exact(o.max(1)).enumerate() {
                            for (oo, &v) in row.iter().enumerate() {
                                if let Some(d) = dst.get_mut(tiled_index(i, ii, oo)) {
                                    *d = v;
                                }
                            }
                        }
                    })?;
                    for b in [l.bias.bytes(), l.multiplier.bytes()] {
                        self.tensor(b.len(), |d| d.copy_from_slice(b))?;
                    }
                    self.put(&l.shift)?;
                    let s = l.out_scale.0.bytes();
                    self.tensor(s.len(), |d| d.copy_from_slice(s))?;
                }
            }
        }
        Ok(())
    }

    fn entry(&mut self, e: &PolicyEntry) -> Result<(), BlobError> {
        self.put(&e.provenance)?;
        self.put(&e.activation)?;
        self.put(&e.obs_norm)?;
        self.net(&e.actor)?;
        self.put(&e.log_std)?;
        self.varint(e.critics.len())?;
        for c in &e.critics {
            self.net(c)?;
        }
        self.put(&e.w)?;
        self.put(&e.value_scale)?;
        self.put(&e.evaluated)
    }
}

const ZEROS: [u8; 3] = [0; 3];

/// Bytes of postcard's varint of `n`.
fn varint_len(mut n: usize) -> usize {
    let mut k = 1;
    while n >= 0x80 {
        n >>= 7;
        k += 1;
    }
    k
}

/// Validates `set` (version-2 entries, [`Layout::InputMajor`]) and writes it as a version-4
/// blob into `out`; returns the blob's length. The blob is read back and validated before
/// this returns.
pub fn encode_set(set: &PolicySet, out: &mut [u8]) -> Result<usize, BlobError> {
    if set.layout != Layout::InputMajor {
        return Err(BlobError::BadValue { what: "set layout (version 4 is written from version-2 entries)" });
    }
    set.validate()?;
    let capacity = out.len();
    let mut w = Writer { out, pos: HEADER_LEN };
    if w.out.len() < HEADER_LEN {
        return Err(BlobError::BufferTooSmall { capacity });
    }
    w.put(&set.obs_dim)?;
    w.put(&set.act_dim)?;
    w.put(&set.preference_dim)?;
    w.put(&set.objectives)?;
    w.put(&set.action_low)?;
    w.put(&set.action_high)?;
    w.varint(set.policies.len())?;
    for nested in &set.policies {
        let (e, _) = postcard::take_from_bytes::<PolicyEntry>(nested.0).map_err(|_| BlobError::Malformed)?;
        // The entry is written 4-byte aligned past room for its pad and length, then moved
        // down to its place (another 4-byte aligned offset, so its own pads stay right).
        let at = w.pos;
        let start = (at + 1 + 3 + 5).next_multiple_of(4);
        let mut body = Writer { out: &mut *w.out, pos: start };
        body.entry(&e)?;
        let len = body.pos - start;
        let v = varint_len(len);
        let k = (4 - (at + 1 + v) % 4) % 4;
        w.put(&ZEROS[..k])?;
        w.varint(len)?;
        let dest = w.pos;
        w.out.copy_within(start..start + len, dest);
        w.pos = dest + len;
    }
    let n = w.pos - HEADER_LEN;
    let total = super::seal(FORMAT_VERSION_4, w.out, n)?;
    let out = w.out;
    let written = out.get(..total).ok_or(BlobError::BufferTooSmall { capacity })?;
    super::v2::decode_set(written)?;
    Ok(total)
}

/// The padding of a [`Layout::Blocked`] layer is zero: f32 weights of the outputs past the
/// last in its block, int8 weights of the outputs and inputs past the last in their tiles.
pub(crate) fn check_padding(net: &Net) -> Result<(), BlobError> {
    let bad = BlobError::BadValue { what: "layer weight padding (not zero)" };
    match net {
        Net::F32(m) => {
            for l in &m.layers {
                let (i, o) = (l.inputs as usize, l.outputs as usize);
                if o % F32_BLOCK == 0 {
                    continue;
                }
                let last = o / F32_BLOCK;
                for ii in 0..i {
                    for k in o % F32_BLOCK..F32_BLOCK {
                        let at = blocked_index(i, ii, last * F32_BLOCK + k);
                        if l.weight.get(at).is_none_or(|v| v.to_bits() != 0) {
                            return Err(bad);
                        }
                    }
                }
            }
        }
        Net::Int8(m) => {
            for l in &m.layers {
                let (i, o) = (l.inputs as usize, l.outputs as usize);
                let (ip, op) = (i.div_ceil(TILE) * TILE, o.div_ceil(TILE) * TILE);
                for oo in 0..op {
                    for ii in 0..ip {
                        if (oo >= o || ii >= i) && l.weight.bytes().get(tiled_index(i, ii, oo)).is_none_or(|&v| v != 0)
                        {
                            return Err(bad);
                        }
                    }
                }
            }
        }
    }
    Ok(())
}
