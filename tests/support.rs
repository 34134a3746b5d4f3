//! Helpers shared by the workspace-level tests.

use std::path::PathBuf;

/// `tests/fixtures/NAME`: Gymnasium-recorded data copied into the project (see its README).
pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(name)
}

use firmware_sim::host::MujocoPlant;
use mow_train::env::{Env, Robot};

/// `n` observations (as f32, as a controller gets them) of real episodes of `kind`, the first
/// reset with `seed`, driven by fixed pseudo-random actions.
pub fn observations(kind: Robot, n: usize, seed: u64) -> Vec<Vec<f32>> {
    let mut env = Env::new(kind).unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    env.reset(Some(seed), &mut obs).unwrap();
    let mut out = Vec::new();
    let mut t = 0u64;
    while out.len() < n {
        out.push(obs.iter().map(|&x| x as f32).collect());
        t += 1;
        let a: Vec<f64> = (0..17).map(|j| (((t * 31 + j * 17) % 97) as f64 / 97.0 - 0.5) * 0.8).collect();
        if env.step(&a, &mut obs).unwrap().done() {
            env.reset(None, &mut obs).unwrap();
        }
    }
    out
}

/// The MuJoCo plant of `kind`, recording every command and sensor frame (firmware-sim's own
/// [`firmware_sim::host::Recorded`]).
pub type Recording = firmware_sim::host::Recorded<MujocoPlant>;

/// A [`Recording`] of the shipped robot `kind`.
pub fn recording(kind: Robot) -> Recording {
    firmware_sim::host::Recorded::new(MujocoPlant::new(kind).unwrap())
}
