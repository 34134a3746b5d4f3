//! The shipped policies (f32 PPO_MW and int8 PPO) and two preference-conditioned ones (the
//! small format-3 seeds of `mow-train/examples/fuzz_seeds.rs`, f32 and int8, which
//! `scripts/fuzz.sh` writes to fuzz/seeds before it builds) on arbitrary observation and
//! preference streams: `act`, the monitor and `set_preference` on every bit pattern, as a
//! control loop's ticks. The first byte picks the blob.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

static F32: &[u8] = include_bytes!("../../demo/humanoid_ppo_mw_f32.blob");
static INT8: &[u8] = include_bytes!("../../demo/humanoid_ppo_mer_int8.blob");
static PREF_F32: &[u8] = include_bytes!("../seeds/tiny_v3_f32.blob");
static PREF_INT8: &[u8] = include_bytes!("../seeds/tiny_v3_int8.blob");

fuzz_target!(|data: &[u8]| {
    let blob = match data.first().map_or(0, |b| b % 4) {
        0 => F32,
        1 => INT8,
        2 => PREF_F32,
        _ => PREF_INT8,
    };
    let mut p = common::P::from_blob(blob).expect("the shipped and seed blobs decode");
    common::exercise(&mut p, data.get(1..).unwrap_or_default());
});
