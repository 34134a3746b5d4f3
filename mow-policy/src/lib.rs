//! The controller-side runtime of mow: loads a policy blob and evaluates the actor and the
//! W-weighted objective monitor from static buffers.
//!
//! Status: the blob format and the loader arrive with the policy-blob issue; until then this
//! crate only re-exports the objective metadata that the blob will carry.
#![no_std]
#![forbid(unsafe_code)]

pub use mow_core::objectives;
