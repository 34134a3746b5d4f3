//! Host-side firmware simulation: a policy blob run the way a controller runs it, through
//! `mow-policy`, out of one statically sized value, at the env's fixed control period, against
//! the real MuJoCo plant; with timing, deadline, objective-monitor and fault reports.
//!
//! - [`core`]: the control-loop core (`no_std`, no heap; builds with `--no-default-features`, as
//!   a controller build would compile it).
//! - [`pil`]: the processor-in-the-loop link's byte protocol and the firmware's side of it
//!   (`no_std`), which the controller builds in `controller-firmware/` run on a real core.
//! - `host` (feature `host`, default): the plant, the clock, the I/O with injected faults, the
//!   report and the `firmware-sim` binary.
#![cfg_attr(not(feature = "host"), no_std)]
#![forbid(unsafe_code)]

pub mod core;
#[cfg(feature = "host")]
pub mod cycles;
#[cfg(feature = "host")]
pub mod host;
pub mod pil;
#[cfg(feature = "host")]
pub mod target;

/// The control period of both humanoid envs: `opt.timestep * frame_skip` = 0.003 s x 5.
pub const CONTROL_PERIOD_S: f64 = 0.015;
