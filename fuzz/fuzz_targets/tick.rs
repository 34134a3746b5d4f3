//! The shipped policies (f32 PPO_MW and int8 PPO) on arbitrary observation and preference
//! streams: `act` and the monitor on every bit pattern, as a control loop's ticks.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

static F32: &[u8] = include_bytes!("../../demo/humanoid_ppo_mw_f32.blob");
static INT8: &[u8] = include_bytes!("../../demo/humanoid_ppo_mer_int8.blob");

fuzz_target!(|data: &[u8]| {
    let blob = if data.first().is_some_and(|b| b & 1 == 1) { INT8 } else { F32 };
    let mut p = common::P::from_blob(blob).expect("the shipped blobs decode");
    common::exercise(&mut p, data.get(1..).unwrap_or_default());
});
