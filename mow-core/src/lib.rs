//! Types and maths that mow's trainer (`mow-train`) and its controller runtime (`mow-policy`)
//! share. `no_std`, no allocation, no MuJoCo: everything here can run on a microcontroller.
//!
//! Today it holds the objective metadata (names, order, directions, episode metrics) of every
//! environment; the blob format, the MLP forward pass, the normalisers and the W evaluation join
//! it with the policy-blob work.
#![no_std]
#![forbid(unsafe_code)]

pub mod objectives;
