//! Why a training run stopped or was refused: [`TrainError`], the one error type of the
//! trainer (configuration, env, divergence, I/O, a signal, a refusal). Its own module so that
//! the configuration and the loop both stand on it (`config` below `ppo`).

use std::path::PathBuf;

use crate::env::EnvError;

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("invalid configuration: {0}")]
    Config(String),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("training diverged at update {update}: {what} is not finite; the last good checkpoint is kept")]
    NonFinite { update: usize, what: &'static str },
    /// A file of the run could not be read or written (`hint`: where the run stands and how to
    /// continue it, when a checkpoint was kept).
    #[error("{}: {source}{hint}", path.display())]
    Io { path: PathBuf, source: std::io::Error, hint: String },
    /// AOLS could not take the update's value vector (its linear programme failed).
    #[error("AOLS: {0}")]
    Aols(#[from] crate::algo::ols::OlsError),
    /// The run's state would not serialise (a value JSON cannot hold).
    #[error("cannot write the run's {what}: {source}")]
    Serialise { what: &'static str, source: serde_json::Error },
    /// The policy would not export as a blob.
    #[error("export failed: {0}")]
    Export(#[from] mow_policy::BlobError),
    /// A SIGINT or SIGTERM stopped the run after an update, whose checkpoint was written.
    #[error("stopped by {signal} after update {update} of {total}; the run is saved: `{resume}` continues it")]
    Interrupted { signal: &'static str, update: usize, total: usize, resume: String },
    /// Another process writes this run folder (its lock is held), or the folder's files
    /// disagree with each other: refused, nothing written.
    #[error("{0}")]
    Refused(String),
}
