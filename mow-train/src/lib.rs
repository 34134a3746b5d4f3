//! mow's trainer as a library; the `mow-train` binary is a thin clap layer over it.
//!
//! Start reading at [`env`] (Gymnasium-exact environments with vector rewards), then
//! [`env::vector`] (N envs on K threads), [`fixture`] (replay of Gymnasium-recorded
//! trajectories), [`rollout`] and [`bench`]; [`policy`] holds the trainer's frozen policy and
//! its export to the blob, [`inspect`] reads a blob back.

pub mod bench;
pub mod env;
pub mod fixture;
pub mod inspect;
pub mod policy;
pub mod rollout;
