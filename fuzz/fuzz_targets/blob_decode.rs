//! Arbitrary bytes as a blob: `from_blob` (and the signed loader) return an error or a policy,
//! and on a policy every entry point returns without panicking.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let _ = common::P::from_signed_blob(data, &[7u8; 32]);
    let _ = mow_core::blob::open(data);
    if let Ok(mut p) = common::P::from_blob(data) {
        common::exercise(&mut p, data);
    }
});
