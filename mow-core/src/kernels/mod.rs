//! Hand-written inner loops for one family of controller cores, behind a cargo feature each.
//!
//! - `arm-dsp` ([`arm`]): Armv7E-M cores with the DSP extension and a single-precision FPU
//!   (Cortex-M4F, Cortex-M7): the int8 tiles through SXTB16 and SMLAD, the f32 blocks
//!   through VLDM and VMLA. Format version 4's layout (`crate::nn::Layout::Blocked`) is
//!   theirs.
//! - `rv32-asm` ([`riscv`]): RV32IMAC cores: the int8 input-major layer (formats 2 and 3) 16
//!   outputs at a time in registers.
//!
//! The contract every kernel keeps: the same bits as the portable code beside it
//! (`crate::quant::qdense_tiled`, `crate::nn::dense_blocked`) on every input, because it does
//! the same arithmetic in the same order (integer sums in any order; each f32 output's sum in
//! input order, multiply and add each rounded). A kernel reads only memory inside the slices
//! it is given, checks their lengths and alignment before it runs, and where they do not fit
//! it returns without running, so the portable code does the work. This is the only module of
//! the crate with `unsafe` code: the calls into the assembly.

#[cfg(feature = "arm-dsp")]
pub mod arm;
#[cfg(feature = "rv32-asm")]
pub mod riscv;
