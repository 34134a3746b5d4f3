//! Signing keys for blobs (`mow-train keygen`, `export --sign`, `inspect --public-key`,
//! `firmware-sim run --public-key`).
//!
//! A key pair is two text files: `mow.key`, the 32-byte Ed25519 secret seed as 64 hex digits
//! (mode 0600), and `mow.pub`, the 32-byte public key as 64 hex digits. A controller build
//! bakes the public key in as a `const [u8; 32]`. The signature itself is
//! [`mow_core::signature`]'s trailer.

use std::path::{Path, PathBuf};

/// The secret key's file name inside `keygen --out DIR`.
pub const SECRET_FILE: &str = "mow.key";
/// The public key's file name inside `keygen --out DIR`.
pub const PUBLIC_FILE: &str = "mow.pub";

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A key's fingerprint as printed (its first 8 bytes in hex).
pub fn fingerprint(public_key: &[u8; 32]) -> String {
    hex(&mow_core::signature::fingerprint(public_key))
}

fn read_hex32(path: &Path, what: &str) -> Result<[u8; 32], String> {
    let text = crate::text::read_text(path, crate::text::MAX_NOTE_BYTES)
        .map_err(|e| format!("cannot read {what} {}: {e}", path.display()))?;
    mow_core::signature::parse_hex_key(&text)
        .ok_or_else(|| format!("{} is not a mow {what} (64 hex digits, as `mow-train keygen` writes)", path.display()))
}

/// Reads a secret key file (`mow.key`). Refused: an all-zero key (no key at all; the Ed25519
/// library cannot sign with it), a file named `*.pub`, and the public key of the pair beside it
/// (`mow.pub` in the same folder), each given where the secret belongs.
pub fn read_secret(path: &Path) -> Result<[u8; 32], String> {
    let seed = read_hex32(path, "secret key")?;
    if seed == [0u8; 32] {
        return Err(format!("{} is all zeros, not a secret key; make one with `mow-train keygen`", path.display()));
    }
    let sibling = path.with_file_name(PUBLIC_FILE);
    let is_public = path.extension().is_some_and(|e| e == "pub")
        || (sibling != path && read_hex32(&sibling, "public key").is_ok_and(|pk| pk == seed));
    if is_public {
        return Err(format!("{} is a public key; sign with the secret key beside it ({SECRET_FILE})", path.display()));
    }
    Ok(seed)
}

/// Reads a public key file (`mow.pub`).
pub fn read_public(path: &Path) -> Result<[u8; 32], String> {
    read_hex32(path, "public key")
}

/// Writes a fresh key pair into `dir` (created if missing); refuses to overwrite a key.
/// Returns the two paths.
pub fn keygen(dir: &Path, force: bool) -> Result<(PathBuf, PathBuf), KeygenError> {
    use rand::TryRngCore;
    let (sk, pk) = (dir.join(SECRET_FILE), dir.join(PUBLIC_FILE));
    if dir.exists() && !dir.is_dir() {
        return Err(KeygenError::Refused(format!(
            "{} is a file; --out names the folder of the key pair",
            dir.display()
        )));
    }
    if (sk.exists() || pk.exists()) && !force {
        return Err(KeygenError::Refused(format!(
            "{} already holds a key; pass --force to replace it (blobs it signed then verify only against the old mow.pub)",
            dir.display()
        )));
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| KeygenError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut seed = [0u8; 32];
    rand::rngs::OsRng
        .try_fill_bytes(&mut seed)
        .map_err(|e| KeygenError::Io { path: dir.to_path_buf(), source: std::io::Error::other(e) })?;
    let public = mow_core::signature::public_key(&seed);
    // The new pair is written beside the old one and renamed over it: a failure on the way
    // (a full disk) leaves the old pair as it was.
    let (sk_tmp, pk_tmp) = (dir.join(format!("{SECRET_FILE}.tmp")), dir.join(format!("{PUBLIC_FILE}.tmp")));
    let put = |path: &Path, text: String, mode: u32| -> Result<(), KeygenError> {
        use std::io::Write;
        let _ = std::fs::remove_file(path); // a temporary left by a killed keygen
        let mut opts = std::fs::OpenOptions::new();
        opts.write(true).create_new(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            opts.mode(mode);
        }
        let mut f = opts.open(path).map_err(io(path))?;
        f.write_all(text.as_bytes()).and_then(|()| f.sync_all()).map_err(io(path))
    };
    put(&sk_tmp, format!("{}\n", hex(&seed)), 0o600)?;
    put(&pk_tmp, format!("{}\n", hex(&public)), 0o644)?;
    for (tmp, path) in [(&sk_tmp, &sk), (&pk_tmp, &pk)] {
        std::fs::rename(tmp, path).map_err(io(path))?;
    }
    Ok((sk, pk))
}

/// Why `keygen` wrote no key pair.
#[derive(Debug, thiserror::Error)]
pub enum KeygenError {
    /// `--out` is a file, or already holds a key without `--force` (exit 2).
    #[error("{0}")]
    Refused(String),
    /// The folder could not be written (a read-only file system, a full disk; exit 1).
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
}

/// `blob` followed by its signature trailer under the secret `seed` (refused: a seed that is
/// no key, which [`read_secret`] already refuses by name).
pub fn sign(blob: &[u8], seed: &[u8; 32]) -> Result<Vec<u8>, String> {
    let t = mow_core::signature::trailer(blob, seed).map_err(|e| e.to_string())?;
    let mut out = blob.to_vec();
    out.extend_from_slice(&t);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_secret_key_that_is_no_secret_key_is_refused_before_signing() {
        let dir = tempfile::tempdir().unwrap();
        let (sk, pk) = keygen(dir.path(), false).unwrap();
        let seed = read_secret(&sk).unwrap();
        assert_eq!(read_public(&pk).unwrap(), mow_core::signature::public_key(&seed));
        // The public key where the secret belongs: by its name, and as a copy under another name.
        assert!(read_secret(&pk).unwrap_err().contains("is a public key"));
        let copy = dir.path().join("copy.key");
        std::fs::copy(&pk, &copy).unwrap();
        assert!(read_secret(&copy).unwrap_err().contains("is a public key"));
        // All zeros (the Ed25519 library panics signing with it).
        let zero = dir.path().join("zero.key");
        std::fs::write(&zero, "0".repeat(64)).unwrap();
        assert!(read_secret(&zero).unwrap_err().contains("all zeros"));
        // And a real key still signs.
        assert!(sign(b"blob", &seed).unwrap().len() > 4);
        assert!(sign(b"blob", &[0u8; 32]).is_err());
    }
}
