//! mow's trainer as a library; the `mow-train` binary is a thin clap layer over it.
//!
//! Start reading at [`env`] (Gymnasium-exact environments with vector rewards), then
//! [`env::vector`] (N envs on K threads), [`fixture`] (replay of Gymnasium-recorded
//! trajectories), [`rollout`] and [`bench`]; [`policy`] holds the trainer's frozen policy and
//! its export to the blob, [`inspect`] reads a blob back. Training: [`nn`] (networks, backprop,
//! Adam), [`normalize`], [`ppo`] (the algorithm, top to bottom), [`run`] (the run folder,
//! checkpoints, resume), [`eval`] (a blob through `mow-policy` on fixed seeds). Judging: [`pareto`] (dominance,
//! hypervolume, expected utility), [`ols`] (linear support for AOLS), [`report`].
//!
//! With the `trainer` feature off (firmware-sim's host side builds it so), only [`env`] and
//! [`rollout`] are compiled: the plant, without the solver, the plots or the CLI's crates.

#[cfg(feature = "trainer")]
pub mod bench;
pub mod env;
#[cfg(feature = "trainer")]
pub mod eval;
#[cfg(feature = "trainer")]
pub mod fixture;
#[cfg(feature = "trainer")]
pub mod inspect;
#[cfg(feature = "trainer")]
pub mod nn;
#[cfg(feature = "trainer")]
pub mod normalize;
#[cfg(feature = "trainer")]
pub mod ols;
#[cfg(feature = "trainer")]
pub mod pareto;
#[cfg(feature = "trainer")]
pub mod policy;
#[cfg(feature = "trainer")]
pub mod ppo;
#[cfg(feature = "trainer")]
pub mod report;
pub mod rollout;
#[cfg(feature = "trainer")]
pub mod run;
#[cfg(feature = "trainer")]
pub mod summary;
#[cfg(feature = "trainer")]
pub mod sweep;
