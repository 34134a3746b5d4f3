//! Types and maths that mow's trainer (`mow-train`) and its controller runtime (`mow-policy`)
//! share. `no_std`, no allocation, no MuJoCo: everything here can run on a microcontroller.
//!
//! - [`objectives`]: names, order, directions and episode metrics of every env's objectives.
//! - [`nn`]: the MLP forward pass (one function for trainer and controller, bit-identical),
//!   the observation normaliser and `Y = W V`.
//! - [`blob`]: the versioned policy blob (header, CRC-32, postcard payload; v1 one f32 policy,
//!   v2 a set of f32 or int8 policies) and its validation.
//! - [`quant`]: the integer-only int8 forward pass of v2's int8 networks.
//! - [`kernels`]: hand-written inner loops for one family of controller cores (feature
//!   `arm-dsp`: Cortex-M4F/M7), the same bits as the portable code.
//! - [`signature`]: the Ed25519 signature trailer of a signed blob and its verification.
#![no_std]
// `unsafe` only in `kernels::arm` and `kernels::riscv`, the calls into their assembly, and only with the `arm-dsp` or `rv32-asm`
// feature; without it the crate forbids it.
#![cfg_attr(not(any(feature = "arm-dsp", feature = "rv32-asm")), forbid(unsafe_code))]
#![cfg_attr(any(feature = "arm-dsp", feature = "rv32-asm"), deny(unsafe_code))]
// No panic paths outside tests (a controller must not reset on bad input): no indexing or slicing that can fail, no unwrap,
// expect or panic, no integer arithmetic that can overflow. The kernels (`nn`, `quant`) allow
// the indexing and arithmetic lints for their module, each with the argument at its top.
#![cfg_attr(
    not(test),
    deny(
        clippy::indexing_slicing,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::arithmetic_side_effects
    )
)]

pub mod blob;
pub mod kernels;
pub mod nn;
pub mod objectives;
pub mod quant;
pub mod signature;
