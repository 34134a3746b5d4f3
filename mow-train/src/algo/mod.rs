//! The algorithms: one training loop for PPO, PPO_MW, PPO_CCS and PPO-linear ([`ppo`]), the
//! networks it trains ([`nn`]), its running normalisers ([`normalize`]) and the linear support
//! that finds PPO_MW's marginal weights ([`ols`], its bounds solved by [`simplex`]).
//!
//! Contract: for a given configuration (seed included) and env count, training is
//! deterministic on any thread count; every failure is a [`ppo::TrainError`], never a panic.

pub mod config;
pub mod error;
pub mod nn;
pub mod normalize;
pub mod ols;
pub mod ppo;
pub mod simplex;
