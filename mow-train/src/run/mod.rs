//! A training run on disk: the folder `train --out DIR` writes and `resume`, `eval` and
//! `export` read.
//!
//! | file | what |
//! |---|---|
//! | `config.json` | the resolved configuration (every hyperparameter) |
//! | `metrics.jsonl` | one JSON object per update (names in docs/TRAINING.md) |
//! | `checkpoint.json` | the whole training state after the last checkpointed update |
//!
//! Every file is written to a temporary name and renamed into place, so a run killed at any
//! moment leaves the previous checkpoint intact. `metrics.jsonl` is cut back to the
//! checkpoint's update on resume, so it never holds updates the state does not.

//!
//! [`sweep`] runs many such folders from one plan, on local cores or on Slurm.

pub mod progress;
pub mod scheduler;
pub mod sweep;

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::algo::ppo::{PpoConfig, TrainError, TrainState, UpdateMetrics, train};

pub const CONFIG: &str = "config.json";
pub const METRICS: &str = "metrics.jsonl";
pub const CHECKPOINT: &str = "checkpoint.json";

fn io(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Io(format!("{}: {e}", path.display()))
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f = std::fs::File::create(&tmp).map_err(|e| io(&tmp, e))?;
    f.write_all(bytes).map_err(|e| io(&tmp, e))?;
    f.sync_all().map_err(|e| io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io(path, e))
}

pub fn load_checkpoint(dir: &Path) -> Result<TrainState, TrainError> {
    let path = dir.join(CHECKPOINT);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| io(&path, format!("{e}; is this a run folder written by `mow-train train`?")))?;
    serde_json::from_str(&text).map_err(|e| io(&path, format!("not a valid checkpoint: {e}")))
}

fn save_checkpoint(dir: &Path, state: &TrainState) -> Result<(), TrainError> {
    let json = serde_json::to_vec(state).map_err(|e| TrainError::Io(e.to_string()))?;
    write_atomically(&dir.join(CHECKPOINT), &json)
}

/// Keeps the first `updates` lines of `metrics.jsonl` (those the checkpoint covers).
fn cut_metrics(dir: &Path, updates: usize) -> Result<(), TrainError> {
    let path = dir.join(METRICS);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let kept: String = text.lines().take(updates).map(|l| format!("{l}\n")).collect();
    write_atomically(&path, kept.as_bytes())
}

/// What the trainer reports after each update (the CLI prints a progress line from it).
pub type Progress<'a> = &'a mut (dyn FnMut(&TrainState, &UpdateMetrics) + Send);

fn run_loop(dir: &Path, state: &mut TrainState, progress: Progress) -> Result<(), TrainError> {
    let every = state.config.checkpoint_every.max(1);
    let metrics_path = dir.join(METRICS);
    let total = state.config.num_updates();
    let result = train(state, |s, m| {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&metrics_path)
            .map_err(|e| io(&metrics_path, e))?;
        let line = serde_json::to_string(m).map_err(|e| TrainError::Io(e.to_string()))?;
        writeln!(f, "{line}").map_err(|e| io(&metrics_path, e))?;
        if s.update % every == 0 || s.update == total {
            save_checkpoint(dir, s)?;
        }
        progress(s, m);
        Ok(())
    });
    if result.is_err() {
        // Metrics past the last good checkpoint would describe updates the state lost.
        if let Ok(last) = load_checkpoint(dir) {
            cut_metrics(dir, last.update)?;
        }
    }
    result
}

/// `mow-train train`: a new run in `dir` (which must not hold a run already).
pub fn start(dir: &Path, config: PpoConfig, progress: Progress) -> Result<TrainState, TrainError> {
    config.validate()?;
    if dir.join(CHECKPOINT).exists() || dir.join(METRICS).exists() {
        return Err(TrainError::Config(format!(
            "{} already holds a run; use `mow-train resume --run {}` or another --out",
            dir.display(),
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let json = serde_json::to_vec_pretty(&config).map_err(|e| TrainError::Io(e.to_string()))?;
    write_atomically(&dir.join(CONFIG), &json)?;
    write_atomically(&dir.join(METRICS), b"")?;
    let mut state = TrainState::new(config)?;
    save_checkpoint(dir, &state)?;
    run_loop(dir, &mut state, progress)?;
    Ok(state)
}

/// `mow-train resume`: continues the run in `dir` from its last checkpoint.
pub fn resume(dir: &Path, progress: Progress) -> Result<TrainState, TrainError> {
    let mut state = load_checkpoint(dir)?;
    cut_metrics(dir, state.update)?;
    run_loop(dir, &mut state, progress)?;
    Ok(state)
}

/// Cores this process may use (the default thread count of `train`, `eval` and the sweep).
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// The blob of the run in `dir`, exported from its last checkpoint (what `export --run` writes).
pub fn export_blob(dir: &Path) -> Result<Vec<u8>, TrainError> {
    let state = load_checkpoint(dir)?;
    state.snapshot().export(env!("CARGO_PKG_VERSION")).map_err(|e| TrainError::Io(format!("export failed: {e}")))
}
