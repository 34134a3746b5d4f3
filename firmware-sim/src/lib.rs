//! Host-side firmware simulation: runs a policy blob through `mow-policy` at a fixed control
//! period against the MuJoCo plant.
//!
//! Status: not built yet. The control loop, the fault injection and the reports land with
//! the firmware-sim issue, once the blob format and the trainer exist; this crate only
//! reserves its place in the workspace and states the control period it will run at.

/// The control period of both humanoid envs: `opt.timestep * frame_skip` = 0.003 s x 5.
pub const CONTROL_PERIOD_S: f64 = 0.015;
