//! The deployment side of the trainer: what leaves it is a blob, and everything here reads or
//! writes blobs through the same `mow_core` and `mow-policy` code a controller runs.
//! [`policy`] freezes a training state and exports it; [`eval`] runs a blob's deterministic
//! policy on fixed seeds; [`inspect`] shows what a blob holds and whether it is intact;
//! [`keys`] makes and reads the Ed25519 keys that sign blobs; [`quantize`] turns a policy's
//! networks into int8 calibrated on its own closed loop.

pub mod eval;
pub mod export;
pub mod inspect;
pub mod keys;
pub mod onnx;
pub mod policy;
pub mod quantize;
