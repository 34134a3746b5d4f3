//! The Ed25519 signature trailer of a signed blob (`mow-train export --sign`,
//! `mow_policy::Policy::from_signed_blob`).
//!
//! A signed blob is the blob's bytes (16-byte header and payload, `16 + n` bytes) followed by a
//! 100-byte trailer: ASCII `MOWS`, the signer's 32-byte Ed25519 public key, and the 64-byte
//! Ed25519 signature of the `16 + n` bytes before the trailer (header included, so neither the
//! version nor the declared length can be changed without breaking it). The header's CRC still
//! covers the payload only: an attacker who recomputes it leaves the signature wrong.
//!
//! A signed blob of any format version is that blob followed by the trailer; the version's
//! own rules apply to the body (`docs/BLOB_FORMAT.md`, "Signed blobs").
//!
//! Contract: [`verify`] never panics and never allocates, whatever the bytes; if it returns
//! `Ok(body)`, `body` is exactly the bytes the holder of `public_key`'s secret key signed.

use crate::blob::BlobError;

/// First four bytes of the trailer.
pub const TRAILER_MAGIC: [u8; 4] = *b"MOWS";
/// Bytes of the trailer: magic, public key, signature.
pub const TRAILER_LEN: usize = 4 + 32 + 64;

/// A key's fingerprint as `inspect` prints it: its first 8 bytes.
pub fn fingerprint(public_key: &[u8; 32]) -> [u8; 8] {
    let mut f = [0u8; 8];
    f.copy_from_slice(&public_key[..8]);
    f
}

/// Splits `bytes` into the signed body and the trailer's key and signature, if it ends in a
/// trailer whose body length agrees with the header's declared payload length.
pub fn split(bytes: &[u8]) -> Option<(&[u8], &[u8; 32], &[u8; 64])> {
    let (body, trailer) = bytes.split_last_chunk::<TRAILER_LEN>()?;
    let head = body.first_chunk::<{ crate::blob::HEADER_LEN }>()?;
    let (magic, rest) = trailer.split_first_chunk::<4>()?;
    if *magic != TRAILER_MAGIC {
        return None;
    }
    let declared = u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as usize;
    if declared.checked_add(crate::blob::HEADER_LEN) != Some(body.len()) {
        return None;
    }
    let (key, sig) = rest.split_first_chunk::<32>()?;
    let sig: &[u8; 64] = sig.try_into().ok()?;
    Some((body, key, sig))
}

/// Checks that `bytes` is a body signed by `public_key`; returns the body.
pub fn verify<'a>(bytes: &'a [u8], public_key: &[u8; 32]) -> Result<&'a [u8], BlobError> {
    let (body, key, sig) = split(bytes).ok_or(BlobError::Unsigned)?;
    if key != public_key {
        return Err(BlobError::OtherSigner { fingerprint: fingerprint(key) });
    }
    let pk = ed25519_compact::PublicKey::new(*public_key);
    let sig = ed25519_compact::Signature::new(*sig);
    pk.verify(body, &sig).map_err(|_| BlobError::BadSignature)?;
    Ok(body)
}

/// The trailer that signs `body` with the 32-byte secret seed `seed` (deterministic Ed25519);
/// append it to `body` to get the signed blob. An all-zero seed is no key (the Ed25519 library
/// panics signing with it): refused as [`BlobError::BadValue`].
pub fn trailer(body: &[u8], seed: &[u8; 32]) -> Result<[u8; TRAILER_LEN], BlobError> {
    if *seed == [0u8; 32] {
        return Err(BlobError::BadValue { what: "secret key (all zeros)" });
    }
    let kp = ed25519_compact::KeyPair::from_seed(ed25519_compact::Seed::new(*seed));
    let sig = kp.sk.sign(body, None);
    let mut t = [0u8; TRAILER_LEN];
    t[..4].copy_from_slice(&TRAILER_MAGIC);
    t[4..36].copy_from_slice(kp.pk.as_ref());
    t[36..].copy_from_slice(sig.as_ref());
    Ok(t)
}

/// A key file's text (`mow.pub`, `mow.key`: 64 hex digits, surrounding whitespace ignored) as
/// its 32 bytes; `None` if it is not that.
pub fn parse_hex_key(text: &str) -> Option<[u8; 32]> {
    let t = text.trim().as_bytes();
    if t.len() != 64 {
        return None;
    }
    let digit = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    let mut out = [0u8; 32];
    for (o, pair) in out.iter_mut().zip(t.chunks_exact(2)) {
        let [hi, lo] = *pair else { return None };
        *o = digit(hi)? << 4 | digit(lo)?;
    }
    Some(out)
}

/// The public key of the secret seed `seed`.
pub fn public_key(seed: &[u8; 32]) -> [u8; 32] {
    let kp = ed25519_compact::KeyPair::from_seed(ed25519_compact::Seed::new(*seed));
    *kp.pk
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 16-byte header declaring `n` payload bytes, then the payload (the CRC is not checked
    /// here: signing is independent of the blob's own integrity check).
    fn body(n: usize) -> [u8; 64] {
        let mut b = [0u8; 64];
        b[..4].copy_from_slice(b"MOWB");
        b[4] = 2;
        b[8..12].copy_from_slice(&(n as u32).to_le_bytes());
        for (i, x) in b[16..16 + n].iter_mut().enumerate() {
            *x = (i * 31 % 251) as u8;
        }
        b
    }

    #[test]
    fn rfc8032_test_vector_1() {
        // RFC 8032 section 7.1, TEST 1: the empty message.
        let seed: [u8; 32] = hex("9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60");
        let pk: [u8; 32] = hex("d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a");
        assert_eq!(public_key(&seed), pk);
        let sig = ed25519_compact::KeyPair::from_seed(ed25519_compact::Seed::new(seed)).sk.sign(b"", None);
        let want: [u8; 64] = hex(
            "e5564300c360ac729086e2cc806e828a84877f1eb8e5d974d873e065224901555fb8821590a33bacc61e39701cf9b46bd25bf5f0595bbe24655141438e7a100b",
        );
        assert_eq!(*sig, want);
    }

    /// Key files: the RFC 8032 seed's 64 digits (either case, with surrounding whitespace) read
    /// as its bytes; any other length or a non-hex digit is no key. The fingerprint is the
    /// key's first 8 bytes.
    #[test]
    fn key_files_parse_to_their_bytes_and_fingerprint() {
        let digits = "9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60";
        let seed: [u8; 32] = hex(digits);
        assert_eq!(parse_hex_key(digits), Some(seed));
        let upper = "  9D61B19DEFFD5A60BA844AF492EC2CC44449C5697B326919703BAC031CAE7F60\n";
        assert_eq!(parse_hex_key(upper), Some(seed));
        assert_eq!(seed[..2], [0x9d, 0x61], "high digit first");
        assert_eq!(parse_hex_key(&digits[..62]), None);
        assert_eq!(parse_hex_key("9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f6000"), None);
        assert_eq!(parse_hex_key("9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f6g"), None);
        assert_eq!(parse_hex_key(""), None);
        let pk = public_key(&seed);
        assert_eq!(fingerprint(&pk), [0xd7, 0x5a, 0x98, 0x01, 0x82, 0xb1, 0x0a, 0xb7]);
    }

    fn hex<const N: usize>(s: &str) -> [u8; N] {
        let mut out = [0u8; N];
        for (i, o) in out.iter_mut().enumerate() {
            *o = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap();
        }
        out
    }

    #[test]
    fn signed_unsigned_tampered_and_foreign() {
        let (seed, other) = ([7u8; 32], [9u8; 32]);
        let b = body(40);
        let body = &b[..56];
        let mut signed = [0u8; 56 + TRAILER_LEN];
        signed[..56].copy_from_slice(body);
        signed[56..].copy_from_slice(&trailer(body, &seed).unwrap());
        assert_eq!(trailer(body, &[0u8; 32]), Err(BlobError::BadValue { what: "secret key (all zeros)" }));
        let pk = public_key(&seed);
        assert_eq!(verify(&signed, &pk), Ok(body));
        // Unsigned: the body alone, and a body whose tail merely looks like a trailer's length.
        assert_eq!(verify(body, &pk), Err(BlobError::Unsigned));
        // Any byte of header or payload changed.
        for at in [0, 4, 9, 16, 55] {
            let mut t = signed;
            t[at] ^= 0x01;
            let e = verify(&t, &pk).unwrap_err();
            assert!(matches!(e, BlobError::BadSignature | BlobError::Unsigned), "byte {at}: {e:?}");
        }
        for at in [20, 40, 55] {
            let mut t = signed;
            t[at] ^= 0x80;
            assert_eq!(verify(&t, &pk), Err(BlobError::BadSignature), "payload byte {at}");
        }
        // The signature itself changed.
        let mut t = signed;
        t[56 + 40] ^= 1;
        assert_eq!(verify(&t, &pk), Err(BlobError::BadSignature));
        // Signed by another key: named by its fingerprint.
        let mut f = [0u8; 56 + TRAILER_LEN];
        f[..56].copy_from_slice(body);
        f[56..].copy_from_slice(&trailer(body, &other).unwrap());
        assert_eq!(verify(&f, &pk), Err(BlobError::OtherSigner { fingerprint: fingerprint(&public_key(&other)) }));
        // ... and a foreign trailer carrying the trusted key but another's signature.
        let mut g = f;
        g[60..92].copy_from_slice(&pk);
        assert_eq!(verify(&g, &pk), Err(BlobError::BadSignature));
    }
}
