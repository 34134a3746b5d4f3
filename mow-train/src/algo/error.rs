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
    /// Another process writes this run folder (its lock is held), the folder's files disagree
    /// with each other, or an output path would destroy something: refused, nothing written.
    #[error(transparent)]
    Refused(#[from] Refusal),
}

/// Why a run folder, a checkpoint or an output path was refused (exit 2; nothing was written).
/// Each variant names the file and, where one caused it, carries the underlying error.
#[derive(Debug, thiserror::Error)]
pub enum Refusal {
    /// Another process holds the run folder's lock (`holder`: what it wrote into the lock).
    #[error("{} is being written by {holder}; wait for it to finish or stop it", dir.display())]
    Busy { dir: PathBuf, holder: String },
    /// The lock file is a symbolic link (it could point anywhere).
    #[error("{} is a symbolic link; a run folder's lock must be its own file", path.display())]
    LockIsALink { path: PathBuf },
    /// `--out` names a file where a run folder belongs.
    #[error("{} is a file; --out names the run folder", dir.display())]
    NotAFolder { dir: PathBuf },
    /// An output path is one of a run's own files.
    #[error(
        "{} is a file of the run in {}: writing there would destroy the run; choose another --out",
        path.display(),
        dir.display()
    )]
    RunFile { path: PathBuf, dir: PathBuf },
    /// An output path or folder that cannot or must not be written (`rule`: why, and the flag
    /// that would change it).
    #[error("{}: {rule}", path.display())]
    Output { path: PathBuf, rule: String },
    /// A file of the run could not be read (`hint`: what the file should be).
    #[error("{}: {source}{hint}", path.display())]
    Unreadable { path: PathBuf, source: std::io::Error, hint: &'static str },
    /// A file of the run is not the JSON it should be (`what`: `not a valid checkpoint: `, ...).
    #[error("{}: {what}{source}", path.display())]
    NotJson { path: PathBuf, what: &'static str, source: serde_json::Error },
    /// A checkpoint field that does not fit its configuration.
    #[error("checkpoint field {field}: {problem}")]
    CheckpointField { field: String, problem: String },
    /// `cause`, found in the file `path`.
    #[error("{}: {cause}", path.display())]
    InFile { path: PathBuf, cause: Box<TrainError> },
    /// The checkpoint and config.json are of different runs (`key` differs).
    #[error(
        "{}: the checkpoint is of another run ({key} is {there} there, {here} in config.json); refused",
        path.display()
    )]
    OtherRun { path: PathBuf, key: String, there: String, here: String },
    /// The metrics file cannot give the history up to the checkpoint.
    #[error(
        "{} {problem}; the checkpoint is at update {updates}, so a resume would leave a gap in the run's history. \
         Restore the file, or move it away and write an empty {file} to resume without the history",
        path.display()
    )]
    MetricsGap { path: PathBuf, problem: String, updates: usize, file: &'static str },
    /// A metrics line that disagrees with the checkpoint.
    #[error(
        "{} line {line}: {problem}; the file disagrees with the checkpoint (update {updates}) and is left as it is",
        path.display()
    )]
    MetricsLine { path: PathBuf, line: usize, problem: String, updates: usize },
}
