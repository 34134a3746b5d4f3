//! A training run on disk: the folder `train --out DIR` writes and `resume`, `eval` and
//! `export` read.
//!
//! | file | what |
//! |---|---|
//! | `config.json` | the resolved configuration (every hyperparameter) |
//! | `metrics.jsonl` | one JSON object per update (names in docs/TRAINING.md) |
//! | `checkpoint.json` | the whole training state after the last checkpointed update |
//!
//! | `.lock` | held (an OS file lock) by the one process writing the folder; names it |
//!
//! Every file is written to a temporary name and renamed into place, so a run killed at any
//! moment leaves the previous checkpoint intact. `metrics.jsonl` is cut back to the
//! checkpoint's update on resume, by update number, so it never holds updates the state does
//! not. One process writes a folder at a time ([`RunLock`]): a second `train` or `resume` is
//! refused naming the first.

//!
//! [`sweep`] runs many such folders from one plan, on local cores or on Slurm.

pub mod progress;
pub mod scheduler;
pub mod signals;
pub mod sweep;

use std::io::Write;
use std::path::Path;

use crate::algo::ppo::{PpoConfig, Refusal, TrainError, TrainState, UpdateMetrics, train};

pub const CONFIG: &str = "config.json";
pub const METRICS: &str = "metrics.jsonl";
pub const CHECKPOINT: &str = "checkpoint.json";
pub const LOCK: &str = ".lock";

/// The run folder's one writer: an exclusive lock on `DIR/.lock` (`File::try_lock`, an OS file
/// lock the kernel drops when the process dies, so a lock is never stale), held while this
/// value lives. The file names the holder (pid, host, command) for the refusal message; a name
/// left in it by a process that died holding the lock is reported in `took_over`.
#[derive(Debug)]
pub struct RunLock {
    file: std::fs::File,
    /// The holder a previous writer recorded, when it died without releasing the folder.
    pub took_over: Option<String>,
}

impl RunLock {
    /// Takes the lock of `dir` (created if missing) for `command`, or refuses with the holder.
    pub fn take(dir: &Path, command: &str) -> Result<RunLock, TrainError> {
        use std::io::{Read, Seek};
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let path = dir.join(LOCK);
        let mut file = open_lock(&path, true).map_err(|e| {
            if e.raw_os_error() == Some(libc::ELOOP) {
                TrainError::Refused(Refusal::LockIsALink { path: path.clone() })
            } else {
                io(&path, e)
            }
        })?;
        let mut holder = String::new();
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => return Err(busy(dir, &mut file)),
            Err(std::fs::TryLockError::Error(e)) => return Err(io(&path, e)),
        }
        let _ = (&mut file).take(crate::text::MAX_NOTE_BYTES).read_to_string(&mut holder);
        let took_over = Some(holder.trim().to_string()).filter(|h| !h.is_empty());
        let me = format!("pid {} on {} ({command})", std::process::id(), crate::run::sweep::hostname());
        file.set_len(0).map_err(|e| io(&path, e))?;
        file.rewind().map_err(|e| io(&path, e))?;
        file.write_all(me.as_bytes()).map_err(|e| io(&path, e))?;
        file.sync_all().map_err(|e| io(&path, e))?;
        Ok(RunLock { file, took_over })
    }
}

impl Drop for RunLock {
    /// A clean exit leaves the lock file empty (no holder to report); the OS drops the lock.
    fn drop(&mut self) {
        let _ = self.file.set_len(0);
    }
}

fn io(path: &Path, source: std::io::Error) -> TrainError {
    TrainError::Io { path: path.to_path_buf(), source, hint: String::new() }
}

/// Refuses an output path that names one of a run folder's own files (config.json,
/// metrics.jsonl, checkpoint.json, .lock in a folder holding a config.json or checkpoint.json):
/// `export --run R --out R/checkpoint.json` would destroy the training (`TrainError::Refused`,
/// exit 2; nothing is written).
pub fn refuse_run_file(path: &Path) -> Result<(), TrainError> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let dir = match path.parent() {
        Some(d) if d.as_os_str().is_empty() => Path::new("."),
        Some(d) => d,
        None => return Ok(()),
    };
    let is_run = dir.join(CONFIG).is_file() || dir.join(CHECKPOINT).is_file();
    if is_run && [CONFIG, METRICS, CHECKPOINT, LOCK].contains(&name) {
        return Err(TrainError::Refused(Refusal::RunFile { path: path.to_path_buf(), dir: dir.to_path_buf() }));
    }
    Ok(())
}

/// The checks of an output file a command is about to write, made before any work or any
/// write: not one of a run folder's own files ([`refuse_run_file`]), not a folder, in a folder
/// that exists, and not an existing file unless `force` (`--force`). A device or FIFO
/// (`/dev/null`, `/dev/stdout`) is written through, not replaced, so it needs no `--force`.
/// Every refusal is `TrainError::Refused` (exit 2) and names the flag that would change it.
pub fn check_output(path: &Path, force: bool) -> Result<(), TrainError> {
    refuse_run_file(path)?;
    let refused =
        |rule: &str| Err(TrainError::Refused(Refusal::Output { path: path.to_path_buf(), rule: rule.into() }));
    // Linux's limit on one name (the path's last part); a longer one could never be created.
    let name_len = path.file_name().map_or(0, |n| n.len());
    if name_len > 255 {
        return refused(&format!("its name is {name_len} bytes, more than the 255 a file name may have"));
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => return refused("is a folder; --out names the file to write"),
        Ok(m) if m.is_file() && !force => {
            return refused("exists; pass --force to replace it, or choose another --out");
        }
        Ok(_) => return Ok(()),
        Err(_) => {}
    }
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => {
            refused(&format!("its folder {} does not exist; create it first", d.display()))
        }
        _ => Ok(()),
    }
}

/// [`check_output`] for a folder of generated files (`report --out DIR`, `summary
/// --figures DIR`): refused when it is a file, or when it already holds files of the kinds the
/// command writes (`extensions`, e.g. `png`, `md`) unless `force`. Other files in it are never
/// touched.
pub fn check_output_dir(dir: &Path, extensions: &[&str], force: bool) -> Result<(), TrainError> {
    let refused = |rule: String| Err(TrainError::Refused(Refusal::Output { path: dir.to_path_buf(), rule }));
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => refused("is a file; --out names a folder here".into()),
        Ok(_) if !force => {
            let entries = std::fs::read_dir(dir).map_err(|e| io(dir, e))?;
            let held = entries.filter_map(|e| e.ok()).map(|e| e.path()).find(|p| {
                p.extension().and_then(|x| x.to_str()).is_some_and(|x| extensions.contains(&x)) && p.is_file()
            });
            match held {
                Some(p) => refused(format!(
                    "already holds {} (a file this command writes); pass --force to replace them, or choose another folder",
                    p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
                )),
                None => Ok(()),
            }
        }
        _ => Ok(()),
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename, so that a reader never
/// sees half a file and a killed writer leaves the old one.
///
/// A path that names something other than a regular file (`/dev/null`, `/dev/stdout`, a FIFO)
/// is written in place: a rename would replace the device node or pipe with a regular file (as
/// root, renaming onto `/dev/null` turns it into a file that every later `< /dev/null` reads).
/// A symbolic link is followed, so the file it points to is replaced, not the link.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    // A device (or a link to one: /dev/stdout) is written through; a link to anything else is
    // replaced by the rename below, never written through.
    if let Ok(meta) = std::fs::metadata(path)
        && !meta.is_file()
        && !meta.is_dir()
    {
        let mut f = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| io(path, e))?;
        return f.write_all(bytes).and_then(|()| f.flush()).map_err(|e| io(path, e));
    }
    // A temporary file of a name no one can have planted: created, never opened if it exists
    // (O_EXCL, which does not follow a link either), beside the output so the rename is atomic.
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    // Short enough for a 255-byte name: the output's name is cut to at most 200 bytes (at a
    // character boundary), leaving room for the pid, the counter and the dots.
    let mut cut = name.len().min(200);
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    let stem = &name[..cut];
    let tmp = path.with_file_name(format!(".{stem}.{}.{n}.tmp", std::process::id()));
    let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp).map_err(|e| io(&tmp, e))?;
    let written = f.write_all(bytes).and_then(|()| f.sync_all()).and_then(|()| std::fs::rename(&tmp, path));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(path, e));
    }
    // The rename is durable once the folder's entry is (best effort: not every filesystem
    // lets a directory be opened and synced).
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && let Ok(d) = std::fs::File::open(dir)
    {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Opens `DIR/.lock` without following a link: a link planted there (onto another run's
/// checkpoint) is refused, not truncated.
fn open_lock(path: &Path, create: bool) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(create)
        .truncate(false)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
}

/// The run's state from `checkpoint.json`, which must be of the folder's configuration
/// ([`check_identity`]). A missing, damaged or foreign checkpoint is bad input
/// (`TrainError::Refused`, exit 2), for every command that reads one (resume, eval, export,
/// report).
pub fn load_checkpoint(dir: &Path) -> Result<TrainState, TrainError> {
    let path = dir.join(CHECKPOINT);
    let text = crate::text::read_text(&path, crate::text::MAX_STATE_BYTES).map_err(|source| Refusal::Unreadable {
        path: path.clone(),
        source,
        hint: "; is this a run folder written by `mow-train train`?",
    })?;
    let state: TrainState = serde_json::from_str(&text).map_err(|source| Refusal::NotJson {
        path: path.clone(),
        what: "not a valid checkpoint: ",
        source,
    })?;
    check_identity(dir, &state)?;
    state.check_shapes().map_err(|e| Refusal::InFile { path: path.clone(), cause: Box::new(e) })?;
    Ok(state)
}

fn save_checkpoint(dir: &Path, state: &TrainState) -> Result<(), TrainError> {
    let json = serde_json::to_vec(state).map_err(|source| TrainError::Serialise { what: "checkpoint", source })?;
    write_atomically(&dir.join(CHECKPOINT), &json)
}

/// A checkpoint belongs to its folder: its configuration must be the folder's `config.json`
/// (read as [`PpoConfig`], so fields a later build added read as their defaults). A checkpoint
/// copied in from another run (another env, algorithm or seed) is refused, naming the first
/// differing field. A folder without `config.json` (written by hand) is not checked.
fn check_identity(dir: &Path, state: &TrainState) -> Result<(), TrainError> {
    let path = dir.join(CONFIG);
    let text = match crate::text::read_text(&path, crate::text::MAX_INPUT_BYTES) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(source) => return Err(Refusal::Unreadable { path, source, hint: "" }.into()),
    };
    let folder: PpoConfig = serde_json::from_str(&text).map_err(|source| Refusal::NotJson {
        path: path.clone(),
        what: "not a run configuration: ",
        source,
    })?;
    let (a, b) =
        (serde_json::to_value(&folder).unwrap_or_default(), serde_json::to_value(&state.config).unwrap_or_default());
    // total_steps is not the run's identity: `resume --steps` extends a run.
    if let (Some(a), Some(b)) = (a.as_object(), b.as_object())
        && let Some((k, v)) = a.iter().find(|(k, v)| *k != "total_steps" && b.get(*k) != Some(*v))
    {
        return Err(TrainError::Refused(Refusal::OtherRun {
            path: dir.join(CHECKPOINT),
            key: k.clone(),
            there: b.get(k).map_or("missing".to_string(), |x| x.to_string()),
            here: v.to_string(),
        }));
    }
    Ok(())
}

/// Says on stderr that the folder's last writer died holding it (its lock is ours now).
fn note_takeover(dir: &Path, lock: &RunLock) {
    if let Some(h) = &lock.took_over {
        eprintln!("note: {} was last written by {h}, which is no longer running; taken over", dir.display());
    }
}

/// Cuts `metrics.jsonl` back to the updates the checkpoint covers, by update number: keeps the
/// lines of updates `1..=updates`, which must appear once each and in order. A torn last line
/// (a kill while it was written) is dropped; a line that is not JSON elsewhere, an update that
/// appears twice or out of order are refused with the line's number, and the file is left as
/// it was. A file with fewer updates than the checkpoint, a missing file and one that is not
/// UTF-8 are refused too: the missing lines cannot be recreated, and a resume would leave a gap
/// in the history (the message says how to resume without it).
fn cut_metrics(dir: &Path, updates: usize) -> Result<(), TrainError> {
    let path = dir.join(METRICS);
    let unreadable = |problem: String| {
        TrainError::Refused(Refusal::MetricsGap { path: path.clone(), problem, updates, file: METRICS })
    };
    let text = match crate::text::read_bounded(&path, crate::text::MAX_STATE_BYTES) {
        Ok(bytes) => String::from_utf8(bytes).map_err(|_| unreadable("is not UTF-8 text".into()))?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(unreadable("is missing".into())),
        Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => return Err(unreadable(e.to_string())),
        Err(e) => return Err(io(&path, e)),
    };
    // An empty file is the documented way to resume without the history.
    if text.trim().is_empty() {
        return Ok(());
    }
    let lines: Vec<&str> = text.lines().collect();
    let refuse = |line: usize, problem: String| {
        Err(TrainError::Refused(Refusal::MetricsLine { path: path.clone(), line, problem, updates }))
    };
    let mut kept = String::new();
    let mut next = 1usize;
    for (i, line) in lines.iter().enumerate() {
        let update = match serde_json::from_str::<serde_json::Value>(line) {
            Ok(v) => v["update"].as_u64(),
            Err(_) if i + 1 == lines.len() => break, // torn by a kill: the checkpoint covers less
            Err(e) => return refuse(i + 1, format!("not a metrics line ({e})")),
        };
        let Some(u) = update.map(|u| u as usize) else {
            return refuse(i + 1, "no update number".into());
        };
        if u > updates {
            continue;
        }
        if u != next {
            return refuse(i + 1, format!("update {u} where update {next} was expected"));
        }
        kept.push_str(line);
        kept.push('\n');
        next += 1;
    }
    if next <= updates {
        return Err(unreadable(format!("ends at update {}", next - 1)));
    }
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
        let line = serde_json::to_string(m).map_err(|source| TrainError::Serialise { what: "metrics", source })?;
        writeln!(f, "{line}").map_err(|e| io(&metrics_path, e))?;
        let stop = signals::stop_requested();
        if s.update % every == 0 || s.update == total || stop.is_some() {
            save_checkpoint(dir, s)?;
        }
        progress(s, m);
        match stop {
            Some(signal) if s.update < total => Err(TrainError::Interrupted {
                signal: signals::name(signal),
                update: s.update,
                total,
                resume: resume_hint(dir),
            }),
            _ => Ok(()),
        }
    });
    match result {
        Err(e @ TrainError::Interrupted { .. }) => Err(e),
        Err(e) => {
            // Metrics past the last good checkpoint would describe updates the state lost.
            match load_checkpoint(dir) {
                Ok(last) => {
                    cut_metrics(dir, last.update)?;
                    Err(with_resume_hint(e, dir, last.update))
                }
                Err(_) => Err(e),
            }
        }
        ok => ok,
    }
}

/// The command that continues the run in `dir`.
fn resume_hint(dir: &Path) -> String {
    format!("mow-train resume --run {}", dir.display())
}

/// An I/O failure while training (a full disk, a file past `ulimit -f`) says where the run
/// stands and how to continue it once the cause is fixed.
fn with_resume_hint(e: TrainError, dir: &Path, update: usize) -> TrainError {
    match e {
        TrainError::Io { path, source, .. } => TrainError::Io {
            path,
            source,
            hint: format!(
                "; the run is saved at update {update}: once that is fixed, `{}` continues it",
                resume_hint(dir)
            ),
        },
        other => other,
    }
}

/// The refusal naming the process that holds `dir`'s lock file `file` (as it named itself).
fn busy(dir: &Path, file: &mut std::fs::File) -> TrainError {
    use std::io::Read;
    let mut holder = String::new();
    let _ = file.take(crate::text::MAX_NOTE_BYTES).read_to_string(&mut holder);
    let holder = crate::text::shown(&crate::text::clipped(&holder, 200));
    let holder = if holder.trim().is_empty() { "a process that has not named itself yet" } else { holder.trim() };
    TrainError::Refused(Refusal::Busy { dir: dir.to_path_buf(), holder: holder.to_string() })
}

/// [`busy`] when a process holds `dir`'s lock now, without creating anything. Testing the lock
/// takes it for an instant (dropped with the file): a writer starting in that instant is
/// refused as if this process held the folder.
fn refuse_if_busy(dir: &Path) -> Result<(), TrainError> {
    let Ok(mut file) = open_lock(&dir.join(LOCK), false) else {
        return Ok(());
    };
    match file.try_lock() {
        Err(std::fs::TryLockError::WouldBlock) => Err(busy(dir, &mut file)),
        _ => Ok(()),
    }
}

/// Refuses `train --out DIR` where DIR is a file or already holds a run (exit 2, nothing
/// written): checked before `train` prints its first line, and again under the lock.
pub fn refuse_existing_run(dir: &Path) -> Result<(), TrainError> {
    if dir.exists() && !dir.is_dir() {
        return Err(TrainError::Refused(Refusal::NotAFolder { dir: dir.to_path_buf() }));
    }
    refuse_if_busy(dir)?;
    refuse_run_in(dir)
}

fn refuse_run_in(dir: &Path) -> Result<(), TrainError> {
    if dir.join(CHECKPOINT).exists() || dir.join(METRICS).exists() {
        return Err(TrainError::Config(format!(
            "{} already holds a run; use `mow-train resume --run {}` or another --out",
            dir.display(),
            dir.display()
        )));
    }
    Ok(())
}

/// `mow-train train`: a new run in `dir` (which must not hold a run already).
pub fn start(dir: &Path, config: PpoConfig, progress: Progress) -> Result<TrainState, TrainError> {
    config.validate()?;
    refuse_existing_run(dir)?;
    let created = !dir.exists();
    let lock = RunLock::take(dir, "mow-train train")?;
    note_takeover(dir, &lock);
    refuse_run_in(dir)?; // again under the lock: another train may have started it
    // Until the first checkpoint is on disk, a failure (a model that does not load, a full
    // disk) takes back what this call wrote: the folder is left as `train` found it, so the
    // same `train` can be run again (there is nothing `resume` could continue).
    let first = (|| {
        let json = serde_json::to_vec_pretty(&config)
            .map_err(|source| TrainError::Serialise { what: "configuration", source })?;
        write_atomically(&dir.join(CONFIG), &json)?;
        write_atomically(&dir.join(METRICS), b"")?;
        let state = TrainState::new(config)?;
        save_checkpoint(dir, &state)?;
        Ok(state)
    })();
    let mut state = match first {
        Ok(state) => state,
        Err(e) => {
            for f in [CONFIG, METRICS, CHECKPOINT] {
                let _ = std::fs::remove_file(dir.join(f));
            }
            drop(lock);
            if created {
                let _ = std::fs::remove_file(dir.join(LOCK));
                let _ = std::fs::remove_dir(dir);
            }
            return Err(e);
        }
    };
    run_loop(dir, &mut state, progress)?;
    Ok(state)
}

/// `mow-train resume`: continues the run in `dir` from its last checkpoint; with `steps`
/// (`--steps`), to that many env steps in all, which may extend a finished run. Extending
/// rewrites the run's `total_steps` in its checkpoint and `config.json` (the learning rate's
/// linear annealing then runs to the new end, so it rises at the resume point); fewer steps
/// than the run has already trained are refused.
pub fn resume(dir: &Path, steps: Option<u64>, progress: Progress) -> Result<TrainState, TrainError> {
    if !dir.join(CHECKPOINT).exists() {
        load_checkpoint(dir)?; // its message: no run here
    }
    let lock = RunLock::take(dir, "mow-train resume")?;
    note_takeover(dir, &lock);
    let mut state = load_checkpoint(dir)?;
    cut_metrics(dir, state.update)?;
    if let Some(n) = steps.filter(|&n| n != state.config.total_steps) {
        if n < state.global_step {
            return Err(TrainError::Config(format!(
                "--steps {n}: the run in {} has already trained {} env steps; give more to extend it",
                dir.display(),
                state.global_step
            )));
        }
        state.config.total_steps = n;
        state.config.validate()?;
        // The checkpoint first: a kill between the two leaves a config.json whose total_steps
        // the next resume rewrites from the checkpoint (check_identity does not compare it).
        save_checkpoint(dir, &state)?;
    }
    sync_config(dir, &state)?;
    run_loop(dir, &mut state, progress)?;
    Ok(state)
}

/// config.json's `total_steps` made the checkpoint's (a run extended by `resume --steps`).
fn sync_config(dir: &Path, state: &TrainState) -> Result<(), TrainError> {
    let path = dir.join(CONFIG);
    let Ok(text) = crate::text::read_text(&path, crate::text::MAX_INPUT_BYTES) else {
        return Ok(());
    };
    let held: PpoConfig =
        serde_json::from_str(&text).map_err(|source| Refusal::NotJson { path: path.clone(), what: "", source })?;
    if held.total_steps != state.config.total_steps {
        let json = serde_json::to_vec_pretty(&state.config)
            .map_err(|source| TrainError::Serialise { what: "configuration", source })?;
        write_atomically(&path, &json)?;
    }
    Ok(())
}

pub use crate::env::cores;

/// The blob of the run in `dir`, exported from its last checkpoint (what `export --run` writes).
pub fn export_blob(dir: &Path) -> Result<Vec<u8>, TrainError> {
    let state = load_checkpoint(dir)?;
    Ok(state.snapshot().export(env!("CARGO_PKG_VERSION"))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_atomic_write_to_a_fifo_writes_through_it_and_leaves_the_fifo() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(made.success());
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).unwrap())
        };
        write_atomically(&fifo, b"blob bytes").unwrap();
        assert_eq!(reader.join().unwrap(), b"blob bytes");
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO was replaced");
        assert!(!dir.path().join("pipe.tmp").exists());
    }

    #[test]
    fn outputs_with_names_of_up_to_255_bytes_are_written_and_leave_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        // 255 ASCII bytes, 254 bytes of two-byte characters, 255 of mixed widths.
        let names = ["a".repeat(255), "\u{e9}".repeat(127), format!("{}{}", "\u{20ac}".repeat(84), "bcd")];
        for name in names {
            assert!(name.len() >= 252 && name.len() <= 255, "{}", name.len());
            let path = dir.path().join(&name);
            write_atomically(&path, b"x").unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), b"x");
            std::fs::remove_file(&path).unwrap();
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "a temporary was left");
    }

    #[test]
    fn an_atomic_write_onto_a_symlink_replaces_the_link_and_leaves_its_target() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("real.blob");
        std::fs::write(&target, b"old").unwrap();
        let link = dir.path().join("link.blob");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        write_atomically(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_file());
        assert_eq!(std::fs::read(&link).unwrap(), b"new");
        assert_eq!(std::fs::read(&target).unwrap(), b"old");
        // No temporary file is left beside it.
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().map(|e| e.file_name()).collect();
        assert_eq!(left.len(), 2, "{left:?}");
    }

    fn metrics_of(updates: &[usize]) -> String {
        updates.iter().map(|u| format!("{{\"update\":{u},\"global_step\":{}}}\n", u * 10)).collect()
    }

    fn kept(dir: &Path) -> Vec<u64> {
        std::fs::read_to_string(dir.join(METRICS))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["update"].as_u64().unwrap())
            .collect()
    }

    #[test]
    fn resume_cuts_the_metrics_by_update_number_and_refuses_a_file_that_disagrees() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        // Updates 1..=20, a checkpoint at 12: exactly 1..=12 stay.
        std::fs::write(d.join(METRICS), metrics_of(&(1..=20).collect::<Vec<_>>())).unwrap();
        cut_metrics(d, 12).unwrap();
        assert_eq!(kept(d), (1..=12).collect::<Vec<u64>>());
        // A line torn by a kill at the end is dropped.
        let mut text = metrics_of(&(1..=5).collect::<Vec<_>>());
        text.push_str("{\"update\":6,\"glo");
        std::fs::write(d.join(METRICS), &text).unwrap();
        cut_metrics(d, 5).unwrap();
        assert_eq!(kept(d), vec![1, 2, 3, 4, 5]);
        // Two writers' lines (updates 4..=20 twice, as two concurrent resumes once left them):
        // cut by line count this kept the first 20 lines, updates 1-20 and then 4 of the
        // second copy; by update number it is refused, and nothing is lost.
        let twice: Vec<usize> = (1..=20).chain(4..=20).collect();
        std::fs::write(d.join(METRICS), metrics_of(&twice)).unwrap();
        let e = cut_metrics(d, 20).unwrap_err().to_string();
        assert!(e.contains("line 21: update 4 where update 21 was expected"), "{e}");
        assert_eq!(kept(d).len(), twice.len(), "left as it was");
        // Fewer lines than the checkpoint covers: refused (a resume would leave a gap), the
        // file left as it is; so are a missing file and bytes that are not UTF-8. An empty file
        // resumes without the history.
        std::fs::write(d.join(METRICS), metrics_of(&[1, 2, 3])).unwrap();
        let e = cut_metrics(d, 8).unwrap_err().to_string();
        assert!(e.contains("ends at update 3") && e.contains("update 8"), "{e}");
        assert_eq!(kept(d), vec![1, 2, 3]);
        std::fs::write(d.join(METRICS), [0xffu8, 0xfe, b'\n']).unwrap();
        assert!(cut_metrics(d, 8).unwrap_err().to_string().contains("not UTF-8"));
        std::fs::remove_file(d.join(METRICS)).unwrap();
        assert!(cut_metrics(d, 8).unwrap_err().to_string().contains("is missing"));
        std::fs::write(d.join(METRICS), "").unwrap();
        cut_metrics(d, 8).unwrap();
        // A garbage line in the middle is refused.
        std::fs::write(d.join(METRICS), "{\"update\":1}\nnot json\n{\"update\":2}\n").unwrap();
        assert!(cut_metrics(d, 2).unwrap_err().to_string().contains("line 2: not a metrics line"));
    }

    #[test]
    fn a_checkpoint_of_another_run_is_refused_and_its_own_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let cfg = PpoConfig::defaults(crate::env::Robot::shipped("humanoid").unwrap());
        std::fs::write(d.join(CONFIG), serde_json::to_vec(&cfg).unwrap()).unwrap();
        let mine = TrainState::new(cfg.clone()).unwrap();
        check_identity(d, &mine).unwrap();
        // A HumanoidStandup checkpoint copied into a Humanoid run.
        let other =
            TrainState::new(PpoConfig::defaults(crate::env::Robot::shipped("humanoid-standup").unwrap())).unwrap();
        let e = check_identity(d, &other).unwrap_err();
        assert!(matches!(&e, TrainError::Refused(Refusal::OtherRun { key, .. }) if key == "env"), "{e:?}");
        assert!(e.to_string().contains("the checkpoint is of another run"), "{e}");
        // Another seed of the same configuration is another run too.
        let seed2 = TrainState::new(PpoConfig { seed: 2, ..cfg }).unwrap();
        assert!(check_identity(d, &seed2).unwrap_err().to_string().contains("seed"));
    }

    #[test]
    fn a_run_folder_has_one_writer_and_a_dead_writer_s_folder_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("run");
        let first = RunLock::take(&d, "first").unwrap();
        assert_eq!(first.took_over, None);
        // A second writer (another open file description, as another process has) is refused,
        // naming the first.
        let e = RunLock::take(&d, "second").unwrap_err();
        assert!(matches!(&e, TrainError::Refused(Refusal::Busy { dir, .. }) if dir == &d), "{e:?}");
        let msg = e.to_string();
        assert!(msg.contains(&format!("pid {}", std::process::id())) && msg.contains("(first)"), "{msg}");
        // A clean exit leaves no holder behind.
        drop(first);
        let again = RunLock::take(&d, "third").unwrap();
        assert_eq!(again.took_over, None);
        drop(again);
        // A writer killed while holding it leaves its name (the OS released the lock itself).
        std::fs::write(d.join(LOCK), "pid 4242 on elsewhere (mow-train resume)").unwrap();
        let next = RunLock::take(&d, "fourth").unwrap();
        assert_eq!(next.took_over.as_deref(), Some("pid 4242 on elsewhere (mow-train resume)"));
    }
}
