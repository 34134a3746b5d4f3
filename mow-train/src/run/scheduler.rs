//! Running a sweep: checking a plan's every cell against `train`'s own parser, training and
//! evaluating one cell, and scheduling the unfinished cells on local cores or as a Slurm array
//! (docs/SWEEP.md). The plan, the folder layout, the locks and the sbatch script are
//! [`super::sweep`]'s.

use std::path::{Path, PathBuf};

use super::progress::Progress;
use super::sweep::{Cell, Plan, SweepDir, SweepError};
use crate::algo::ppo::{PpoConfig, TrainError};

/// `train`'s own command-line parser, given the flags after `train`: the configuration, or
/// the first line of its complaint. The binary passes clap's; the sweep never re-implements it.
pub type TrainParser<'a> = &'a dyn Fn(&[String]) -> Result<PpoConfig, String>;

impl From<TrainError> for SweepError {
    fn from(e: TrainError) -> Self {
        match e {
            TrainError::Config(m) => SweepError::Plan(m),
            other => SweepError::Failed(other.to_string()),
        }
    }
}

/// Where a sweep's cells run (`--scheduler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Scheduler {
    /// Child processes on this machine, `--jobs` at a time.
    Local,
    /// A Slurm job array submitted with sbatch, one task per unfinished cell.
    Slurm,
}

/// What `mow-train sweep` was asked (its flags, docs/SWEEP.md).
pub struct SweepArgs {
    pub plan: Option<PathBuf>,
    pub out: PathBuf,
    pub scheduler: Scheduler,
    pub jobs: Option<u64>,
    pub cell: Option<String>,
    pub dry_run: bool,
    pub sbatch_arg: Vec<String>,
    pub status: bool,
    pub collect: bool,
    pub json: bool,
}

/// Every cell of the plan with its configuration, or the first problem naming its key.
fn check_plan(plan: &Plan, out: &Path, parse: TrainParser) -> Result<Vec<(Cell, PpoConfig)>, SweepError> {
    let probe = |key: &str, v: &serde_json::Value, at: String| -> Result<(), SweepError> {
        let mut args = super::sweep::flag_args(key, v, &at)?;
        args.extend(["--out".to_string(), "probe".into()]);
        parse(&args).map(|_| ()).map_err(|e| SweepError::Plan(format!("plan: {at}: {e}")))
    };
    probe("env", &serde_json::Value::String(plan.env.clone()), "env".into())?;
    for (k, v) in &plan.flags {
        probe(k, v, format!("flags.{k}"))?;
    }
    for (k, vals) in &plan.grid {
        for (i, v) in vals.iter().enumerate() {
            probe(k, v, format!("grid.{k}[{i}]"))?;
        }
    }
    let dir = SweepDir(out.to_path_buf());
    let mut cells = Vec::new();
    for c in plan.cells() {
        let mut args = plan.train_args(&c)?;
        args.extend(["--out".to_string(), dir.run(&c.name).display().to_string()]);
        let cfg = parse(&args).map_err(|e| SweepError::Plan(format!("plan: cell {}: {e}", c.name)))?;
        cfg.validate().map_err(|e| SweepError::Plan(format!("plan: cell {}: {e}", c.name)))?;
        cells.push((c, cfg));
    }
    Ok(cells)
}

/// Train or resume one cell, then evaluate it into eval.json.
fn run_cell(dir: &SweepDir, plan: &Plan, cell: &Cell, cfg: PpoConfig) -> Result<(), SweepError> {
    let name = &cell.name;
    if dir.finished(name) {
        println!("{name}: done (eval.json exists)");
        return Ok(());
    }
    let cdir = dir.cell(name);
    if let Some(l) = super::sweep::Lock::read(&cdir)
        && l.alive_here()
        && l.pid != std::process::id()
    {
        return Err(SweepError::Failed(format!("cell {name} is being trained by process {} on this host", l.pid)));
    }
    super::sweep::Lock::take(&cdir)?;
    super::signals::catch_stop();
    let _ = std::fs::remove_file(cdir.join("failed.txt"));
    let result = (|| -> Result<(), SweepError> {
        let run = dir.run(name);
        let mut progress = Progress::new();
        if run.join(super::CHECKPOINT).is_file() {
            eprintln!("{name}: resuming {}", run.display());
            super::resume(&run, None, &mut |s, m| progress.update(s, m))?;
        } else {
            if run.exists() {
                // Killed before its first checkpoint: nothing to keep.
                std::fs::remove_dir_all(&run).map_err(|e| SweepError::Failed(format!("{}: {e}", run.display())))?;
            }
            eprintln!("{name}: training {} -> {}", cfg.algo, run.display());
            super::start(&run, cfg.clone(), &mut |s, m| progress.update(s, m))?;
        }
        let blob = super::export_blob(&run)?;
        let summary =
            crate::deploy::eval::eval_blob(&blob, plan.eval.episodes as usize, plan.eval.seed, plan.threads as usize)
                .map_err(|e| SweepError::Failed(e.to_string()))?;
        super::write_atomically(&dir.eval(name), format!("{}\n", summary.to_json()).as_bytes())?;
        Ok(())
    })();
    if let Err(e) = &result {
        let msg = e.to_string();
        let _ = std::fs::write(cdir.join("failed.txt"), format!("{msg}\n"));
    }
    super::sweep::Lock::release(&cdir);
    result?;
    println!("{name}: done");
    Ok(())
}

/// `mow-train sweep`: adopts the plan (after checking every cell), then reports `--status`,
/// writes `--collect`'s results.json, trains one `--cell`, or schedules every unfinished cell
/// (local child processes of `exe`, or a Slurm array). Prints what it does on stdout.
pub fn sweep(a: SweepArgs, parse: TrainParser, exe: &Path) -> Result<(), SweepError> {
    let dir = SweepDir(a.out.clone());
    // Every cell is checked before the plan is adopted, so a refused plan creates nothing.
    let (plan, cells) = match &a.plan {
        Some(p) => {
            let text = crate::text::read_text(p, crate::text::MAX_INPUT_BYTES)
                .map_err(|e| SweepError::Plan(format!("cannot read plan {}: {e}; check the path", p.display())))?;
            let plan = Plan::parse(&text)?;
            let cells = check_plan(&plan, &a.out, parse)?;
            dir.adopt(&plan)?;
            (plan, cells)
        }
        None if a.status || a.collect => {
            let plan = dir.held_plan()?;
            let cells = check_plan(&plan, &a.out, parse)?;
            (plan, cells)
        }
        None => {
            return Err(SweepError::Plan("sweep needs --plan (or --status / --collect with an existing --out)".into()));
        }
    };
    if a.status {
        let rows: Vec<(String, super::sweep::CellState, Option<String>)> = cells
            .iter()
            .map(|(c, _)| {
                let (s, d) = dir.state(&c.name);
                (c.name.clone(), s, d)
            })
            .collect();
        let count = |st: super::sweep::CellState| rows.iter().filter(|r| r.1 == st).count();
        use super::sweep::CellState as S;
        if a.json {
            let list: Vec<serde_json::Value> =
                rows.iter().map(|(n, s, d)| serde_json::json!({"name": n, "state": s.name(), "detail": d})).collect();
            println!(
                "{}",
                serde_json::json!({"cells": list, "done": count(S::Done), "running": count(S::Running),
                    "failed": count(S::Failed), "not_started": count(S::NotStarted)})
            );
        } else {
            let w = rows.iter().map(|r| r.0.len()).max().unwrap_or(4);
            for (n, s, d) in &rows {
                println!("{n:w$}  {}{}", s.name(), d.as_ref().map(|d| format!(": {d}")).unwrap_or_default());
            }
            println!(
                "{} cells: {} done, {} running, {} failed, {} not started",
                rows.len(),
                count(S::Done),
                count(S::Running),
                count(S::Failed),
                count(S::NotStarted)
            );
        }
        return Ok(());
    }
    if a.collect {
        let mut list = Vec::new();
        for (c, _) in &cells {
            if !dir.finished(&c.name) {
                continue;
            }
            if let Ok(text) = crate::text::read_text(&dir.eval(&c.name), crate::text::MAX_INPUT_BYTES) {
                let ev: serde_json::Value = serde_json::from_str(&text)
                    .map_err(|e| SweepError::Failed(format!("{}: {e}", dir.eval(&c.name).display())))?;
                list.push(serde_json::json!({"name": c.name, "params": c.params, "eval": ev}));
            }
        }
        let path = a.out.join("results.json");
        let body = serde_json::json!({"plan": plan, "cells": list});
        super::write_atomically(&path, format!("{}\n", serde_json::to_string_pretty(&body).expect("json")).as_bytes())?;
        println!("wrote {} ({} of {} cells evaluated)", path.display(), list.len(), cells.len());
        return Ok(());
    }
    if let Some(name) = &a.cell {
        let (c, cfg) = cells.iter().find(|(c, _)| &c.name == name).ok_or_else(|| {
            SweepError::Plan(format!(
                "no cell {name} in the plan; `mow-train sweep --out {} --status` lists them",
                a.out.display()
            ))
        })?;
        return run_cell(&dir, &plan, c, cfg.clone());
    }
    let pending: Vec<&Cell> = cells.iter().map(|(c, _)| c).filter(|c| !dir.finished(&c.name)).collect();
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    std::fs::create_dir_all(a.out.join("logs")).map_err(|e| SweepError::Failed(format!("{}: {e}", a.out.display())))?;
    if a.scheduler == Scheduler::Slurm {
        let todo: Vec<String> = pending
            .iter()
            .filter(|c| dir.state(&c.name).0 != super::sweep::CellState::Running)
            .map(|c| c.name.clone())
            .collect();
        if todo.is_empty() {
            let done = cells.len() - pending.len();
            if pending.is_empty() {
                println!("nothing to submit: all {done} cells are done");
            } else {
                println!("nothing to submit: {done} of {} cells are done, {} running", cells.len(), pending.len());
            }
            return Ok(());
        }
        let out_abs = abs(&a.out);
        let script = super::sweep::sbatch_script(
            &abs(exe),
            &out_abs.join("plan.json"),
            &out_abs,
            plan.threads,
            &todo,
            &a.sbatch_arg,
        );
        let path = a.out.join("sweep.sbatch");
        super::write_atomically(&path, script.as_bytes())?;
        if a.dry_run {
            println!("wrote {} ({} tasks); not submitted (--dry-run)", path.display(), todo.len());
            return Ok(());
        }
        let o = std::process::Command::new("sbatch").arg("--parsable").arg(&path).output().map_err(|e| {
            SweepError::Failed(format!(
                "cannot run sbatch ({e}): install Slurm (scripts/slurm-local.sh brings up a single-node one) or use --scheduler local"
            ))
        })?;
        if !o.status.success() {
            return Err(SweepError::Failed(format!(
                "sbatch refused {}: {}",
                path.display(),
                String::from_utf8_lossy(&o.stderr).trim()
            )));
        }
        let id = String::from_utf8_lossy(&o.stdout).trim().split(';').next().unwrap_or("").to_string();
        println!(
            "submitted job {id}: {} tasks, one per unfinished cell; logs under {}",
            todo.len(),
            a.out.join("logs").display()
        );
        println!("{id}");
        return Ok(());
    }
    // Cells a live process on this host still trains (e.g. children of a sweep killed with -9)
    // are left to it.
    let pending: Vec<&Cell> = pending
        .into_iter()
        .filter(|c| match super::sweep::Lock::read(&dir.cell(&c.name)) {
            Some(l) if l.alive_here() => {
                println!("skip {}: running (process {} on this host)", c.name, l.pid);
                false
            }
            _ => true,
        })
        .collect();
    let jobs = a.jobs.map(|j| j as usize).unwrap_or_else(|| (super::cores() / plan.threads as usize).max(1));
    let done = cells.iter().filter(|(c, _)| dir.finished(&c.name)).count();
    println!("{} cells: {done} done, {} to run, {jobs} at a time", cells.len(), pending.len());
    let plan_abs = abs(&dir.plan());
    let mut queue = pending.into_iter();
    let mut running: Vec<(String, std::process::Child)> = Vec::new();
    let mut failed = 0usize;
    loop {
        while running.len() < jobs {
            let Some(c) = queue.next() else { break };
            let log_path = dir.log(&c.name);
            let log = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&log_path)
                .map_err(|e| SweepError::Failed(format!("{}: {e}", log_path.display())))?;
            let child = std::process::Command::new(exe)
                .args(["sweep", "--plan"])
                .arg(&plan_abs)
                .arg("--out")
                .arg(&a.out)
                .arg("--cell")
                .arg(&c.name)
                .stdout(std::process::Stdio::null())
                .stderr(log)
                .spawn()
                .map_err(|e| SweepError::Failed(format!("cannot start {}: {e}", exe.display())))?;
            println!("start {} (log {})", c.name, log_path.display());
            running.push((c.name.clone(), child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
        let mut i = 0;
        while i < running.len() {
            match running[i].1.try_wait() {
                Ok(Some(st)) => {
                    let (name, _) = running.remove(i);
                    if st.success() {
                        println!("end {name}: done");
                    } else {
                        failed += 1;
                        let (_, detail) = dir.state(&name);
                        println!("end {name}: failed ({st}): {}", detail.unwrap_or_default());
                    }
                }
                Ok(None) => i += 1,
                Err(e) => return Err(SweepError::Failed(format!("waiting for cell {}: {e}", running[i].0))),
            }
        }
    }
    if failed > 0 {
        return Err(SweepError::Failed(format!(
            "{failed} cells failed; `mow-train sweep --out {} --status` shows why",
            a.out.display()
        )));
    }
    println!("all {} cells done", cells.len());
    Ok(())
}
