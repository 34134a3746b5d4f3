//! `mow-train sweep`: an experiment matrix as a plan file, one cell per `train` run, run
//! locally N at a time or as a Slurm job array (docs/SWEEP.md).
//!
//! Contract:
//! - A plan is `{"env", "steps", "threads", "flags": {FLAG: value}, "eval": {"episodes",
//!   "seed"}, "grid": {FLAG: [values]}}`; FLAG is any `train` flag without its dashes; a value is
//!   a number, a string, `true` (a switch), a list of numbers (joined with commas, as
//!   `--weights` takes them), or a list of strings (the flag repeated, as `--env-arg` takes
//!   them). The cells are the product of the grid's lists.
//! - A cell's name is `key=value` per grid key, keys in alphabetical order, joined by commas
//!   (`algo=ppo-mw,seed=2`; list values joined by `_`); its folder is `OUT/cells/NAME/`, holding
//!   the run folder `run/` and, once evaluated, `eval.json` (what `eval --json` prints).
//! - A cell is done when its `eval.json` exists; it is running while `running.json` names a live
//!   process; it failed when `failed.txt` exists or `running.json` names a process that is gone.
//! - The plan is copied to `OUT/plan.json` on first use; another plan for the same OUT is
//!   refused, so `--status` and `--collect` need only OUT.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A bad plan or a bad request (exit 2); the message names the key.
    #[error("{0}")]
    Plan(String),
    /// A cell or the scheduler failed (exit 1).
    #[error("{0}")]
    Failed(String),
    /// Reading or writing the sweep's folder failed.
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
}

fn io(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Io { path: path.to_path_buf(), message: e.to_string() }
}

fn default_episodes() -> u64 {
    crate::env::rollout::EVAL_EPISODES
}
fn default_eval_seed() -> u64 {
    crate::env::rollout::EVAL_SEED
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSpec {
    #[serde(default = "default_episodes")]
    pub episodes: u64,
    #[serde(default = "default_eval_seed")]
    pub seed: u64,
}

impl Default for EvalSpec {
    fn default() -> Self {
        EvalSpec { episodes: default_episodes(), seed: default_eval_seed() }
    }
}

/// A parsed plan (module doc).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    pub env: String,
    pub steps: u64,
    pub threads: u64,
    #[serde(default)]
    pub flags: BTreeMap<String, serde_json::Value>,
    #[serde(default)]
    pub eval: EvalSpec,
    pub grid: BTreeMap<String, Vec<serde_json::Value>>,
}

/// One cell: its name and its grid values.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub name: String,
    pub params: BTreeMap<String, serde_json::Value>,
}

/// Keys the plan sets at its top level or that the sweep sets itself.
const RESERVED: [&str; 4] = ["env", "steps", "threads", "out"];

/// The value of a flag as the command line takes it (`None`: a switch that is off).
pub fn flag_value(key: &str, v: &serde_json::Value) -> Result<Option<String>, SweepError> {
    match v {
        serde_json::Value::Number(n) => Ok(Some(n.to_string())),
        serde_json::Value::String(s) => Ok(Some(s.clone())),
        serde_json::Value::Bool(true) => Ok(Some(String::new())),
        serde_json::Value::Bool(false) => Ok(None),
        serde_json::Value::Array(a) if !a.is_empty() && a.iter().all(|x| x.is_number()) => {
            Ok(Some(a.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",")))
        }
        other => Err(SweepError::Plan(format!(
            "plan: {key}: {other} is not a flag value (a number, a string, true/false, a list of numbers or of strings)"
        ))),
    }
}

/// The `train` arguments of one flag: `--key value`, `--key` for a switch, nothing when off;
/// a list of strings repeats the flag (`"env-arg": ["a=1", "b=2"]` is `--env-arg a=1 --env-arg
/// b=2`).
pub fn flag_args(key: &str, v: &serde_json::Value, at: &str) -> Result<Vec<String>, SweepError> {
    if let serde_json::Value::Array(a) = v
        && !a.is_empty()
        && a.iter().all(|x| x.is_string())
    {
        {
            return Ok(a
                .iter()
                .flat_map(|x| [format!("--{key}"), x.as_str().unwrap_or_default().to_string()])
                .collect());
        }
    }
    Ok(match flag_value(at, v)? {
        None => vec![],
        Some(s) if s.is_empty() && v.is_boolean() => vec![format!("--{key}")],
        Some(s) => vec![format!("--{key}"), s],
    })
}

/// The most cells a plan may have: 10,000 (the committed matrix has under 200; each cell is a
/// training run with a folder of its own).
pub const MAX_CELLS: usize = 10_000;

impl Plan {
    /// Parses the plan's JSON and checks its shape (the flags themselves are checked against
    /// `train`'s parser by the caller).
    pub fn parse(text: &str) -> Result<Plan, SweepError> {
        let plan: Plan = serde_json::from_str(text).map_err(|e| SweepError::Plan(format!("plan: {e}")))?;
        if plan.grid.is_empty() {
            return Err(SweepError::Plan("plan: grid is empty: give at least one flag with a list of values".into()));
        }
        for (k, vals) in &plan.grid {
            if vals.is_empty() {
                return Err(SweepError::Plan(format!("plan: grid.{k} is an empty list")));
            }
            // Two values of one name would be two cells in one folder, trained at once.
            let mut names = std::collections::BTreeSet::new();
            if let Some(v) = vals.iter().find(|v| !names.insert(name_value(v))) {
                return Err(SweepError::Plan(format!(
                    "plan: grid.{k} lists {v} twice (or two values that name one cell, {k}={})",
                    name_value(v)
                )));
            }
        }
        for k in plan.flags.keys().chain(plan.grid.keys()) {
            if RESERVED.contains(&k.as_str()) {
                return Err(SweepError::Plan(format!(
                    "plan: {k}: set by the plan's top level or by the sweep, not as a flag"
                )));
            }
            if k.starts_with('-') {
                return Err(SweepError::Plan(format!("plan: {k}: name flags without their dashes")));
            }
        }
        if plan.threads == 0 {
            return Err(SweepError::Plan("plan: threads must be at least 1".into()));
        }
        if plan.eval.episodes == 0 {
            return Err(SweepError::Plan("plan: eval.episodes must be at least 1".into()));
        }
        // The grid's product, counted before it is built (a million cells would take minutes
        // to check and a folder each).
        let n = plan.grid.values().try_fold(1usize, |n, v| n.checked_mul(v.len()).filter(|&n| n <= MAX_CELLS));
        if n.is_none() {
            return Err(SweepError::Plan(format!(
                "plan: the grid has more than {MAX_CELLS} cells; split it into several plans"
            )));
        }
        Ok(plan)
    }

    /// Every cell, in a fixed order (the grid's product, keys in alphabetical order).
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells = vec![Cell { name: String::new(), params: BTreeMap::new() }];
        for (k, vals) in &self.grid {
            let mut next = Vec::new();
            for c in &cells {
                for v in vals {
                    let mut params = c.params.clone();
                    params.insert(k.clone(), v.clone());
                    next.push(Cell { name: String::new(), params });
                }
            }
            cells = next;
        }
        for c in &mut cells {
            c.name = c.params.iter().map(|(k, v)| format!("{k}={}", name_value(v))).collect::<Vec<_>>().join(",");
        }
        cells
    }

    /// The `train` arguments of a cell (before `--out`): the top level, the flags, the cell's
    /// grid values (which win over a flag of the same name).
    pub fn train_args(&self, cell: &Cell) -> Result<Vec<String>, SweepError> {
        let mut args = vec![
            "--env".to_string(),
            self.env.clone(),
            "--steps".into(),
            self.steps.to_string(),
            "--threads".into(),
            self.threads.to_string(),
        ];
        for (k, v) in &self.flags {
            if !cell.params.contains_key(k) {
                args.extend(flag_args(k, v, &format!("flags.{k}"))?);
            }
        }
        for (k, v) in &cell.params {
            args.extend(flag_args(k, v, &format!("grid.{k}"))?);
        }
        Ok(args)
    }
}

fn name_value(v: &serde_json::Value) -> String {
    let s = match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(a) => {
            a.iter().map(|x| x.as_str().map_or_else(|| x.to_string(), str::to_string)).collect::<Vec<_>>().join("_")
        }
        other => other.to_string(),
    };
    s.replace(['/', ' '], "_")
}

/// The folder layout of a sweep.
#[derive(Debug, Clone)]
pub struct SweepDir(pub PathBuf);

impl SweepDir {
    pub fn cell(&self, name: &str) -> PathBuf {
        self.0.join("cells").join(name)
    }
    pub fn run(&self, name: &str) -> PathBuf {
        self.cell(name).join("run")
    }
    pub fn eval(&self, name: &str) -> PathBuf {
        self.cell(name).join("eval.json")
    }
    pub fn log(&self, name: &str) -> PathBuf {
        self.0.join("logs").join(format!("{name}.log"))
    }
    pub fn plan(&self) -> PathBuf {
        self.0.join("plan.json")
    }

    /// Records the plan in OUT (first use) or checks that OUT holds the same one.
    pub fn adopt(&self, plan: &Plan) -> Result<(), SweepError> {
        let path = self.plan();
        let text = serde_json::to_string_pretty(plan).expect("a plan serialises");
        match crate::text::read_text(&path, crate::text::MAX_INPUT_BYTES) {
            Ok(old) => {
                let held = Plan::parse(&old)?;
                if held != *plan {
                    return Err(SweepError::Plan(format!(
                        "{} holds another plan ({}); use another --out",
                        self.0.display(),
                        path.display()
                    )));
                }
                Ok(())
            }
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(&path, e)),
            Err(_) => {
                std::fs::create_dir_all(&self.0).map_err(|e| io(&self.0, e))?;
                crate::run::write_atomically(&path, text.as_bytes()).map_err(|e| io(&path, e))
            }
        }
    }

    /// Whether the cell's `eval.json` is an evaluation report (a JSON object with objectives).
    pub fn finished(&self, name: &str) -> bool {
        crate::text::read_text(&self.eval(name), crate::text::MAX_INPUT_BYTES)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .is_some_and(|v| v.get("objectives").is_some_and(|o| o.is_object()))
    }

    /// The plan OUT holds.
    pub fn held_plan(&self) -> Result<Plan, SweepError> {
        let path = self.plan();
        let text = crate::text::read_text(&path, crate::text::MAX_INPUT_BYTES).map_err(|e| {
            SweepError::Plan(format!("{}: {e}; is {} a sweep folder?", path.display(), self.0.display()))
        })?;
        Plan::parse(&text)
    }

    /// A cell's state and, for a failed one, the last line of its log.
    pub fn state(&self, name: &str) -> (CellState, Option<String>) {
        // Done only with an evaluation report that reads as one: a truncated or planted
        // `eval.json` leaves the cell to be trained again.
        if self.eval(name).exists() {
            if self.finished(name) {
                return (CellState::Done, None);
            }
            return (
                CellState::Failed,
                Some(format!("{} is not an evaluation report; the cell is trained again", self.eval(name).display())),
            );
        }
        let last_line = || {
            let log = crate::text::read_text(&self.log(name), crate::text::MAX_STATE_BYTES).unwrap_or_default();
            let from_file =
                crate::text::read_text(&self.cell(name).join("failed.txt"), crate::text::MAX_NOTE_BYTES).ok();
            from_file
                .or_else(|| log.lines().rev().find(|l| !l.trim().is_empty()).map(str::to_string))
                .map(|s| s.trim().to_string())
        };
        if self.cell(name).join("failed.txt").is_file() {
            return (CellState::Failed, last_line());
        }
        match Lock::read(&self.cell(name)) {
            Some(l) if l.alive() => (CellState::Running, None),
            Some(_) => (
                CellState::Failed,
                Some(format!("interrupted (its process is gone); last log line: {}", last_line().unwrap_or_default())),
            ),
            None => (CellState::NotStarted, None),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellState {
    Done,
    Running,
    Failed,
    NotStarted,
}

impl CellState {
    pub fn name(self) -> &'static str {
        match self {
            CellState::Done => "done",
            CellState::Running => "running",
            CellState::Failed => "failed",
            CellState::NotStarted => "not started",
        }
    }
}

/// `running.json` in a cell's folder: which process trains it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Lock {
    pub pid: u32,
    pub host: String,
    /// The process's identity beside its pid ([`process_identity`]): a pid the kernel has since
    /// given to another process does not hold the cell. Absent in locks of earlier builds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<String>,
}

/// A process's identity on this host: the boot's id and the process's start time in clock ticks
/// since boot (`/proc/PID/stat`, field 22). Two processes with the same pid differ in it.
pub fn process_identity(pid: u32) -> Option<String> {
    let stat = crate::text::read_text(Path::new(&format!("/proc/{pid}/stat")), crate::text::MAX_NOTE_BYTES).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces; fields after it split.
    let start = stat.rsplit_once(')')?.1.split_whitespace().nth(19)?.to_string();
    let boot = std::fs::read_to_string("/proc/sys/kernel/random/boot_id").unwrap_or_default();
    Some(format!("{}:{start}", boot.trim()))
}

pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname").map(|s| s.trim().to_string()).unwrap_or_default()
}

impl Lock {
    pub fn read(cell: &Path) -> Option<Lock> {
        serde_json::from_str(&crate::text::read_text(&cell.join("running.json"), crate::text::MAX_NOTE_BYTES).ok()?)
            .ok()
    }

    /// Whether the process still runs. A lock from another host is taken as alive only by
    /// `--status`' reading; a task starting there (a Slurm requeue) takes it over.
    pub fn alive(&self) -> bool {
        if self.host != hostname() {
            return true;
        }
        self.alive_here()
    }

    /// Whether the process runs on this host: its pid exists and is the same process (its start
    /// identity; for a lock of an earlier build, a process whose command is mow-train's).
    pub fn alive_here(&self) -> bool {
        if self.host != hostname() {
            return false;
        }
        match &self.start {
            Some(start) => process_identity(self.pid).as_ref() == Some(start),
            None => std::fs::read(format!("/proc/{}/cmdline", self.pid))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains("mow-train")),
        }
    }

    pub fn take(cell: &Path) -> Result<(), SweepError> {
        std::fs::create_dir_all(cell).map_err(|e| io(cell, e))?;
        let pid = std::process::id();
        let me = Lock { pid, host: hostname(), start: process_identity(pid) };
        let path = cell.join("running.json");
        crate::run::write_atomically(&path, serde_json::to_string(&me).expect("serialises").as_bytes())
            .map_err(|e| io(&path, e))
    }

    pub fn release(cell: &Path) {
        let _ = std::fs::remove_file(cell.join("running.json"));
    }
}

/// A shell word, single-quoted where needed.
fn sh_quote(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=,:+@%".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The job array script: one task per cell in `cells`, each running
/// `mow-train sweep --plan P --out OUT --cell NAME`.
pub fn sbatch_script(exe: &Path, plan: &Path, out: &Path, threads: u64, cells: &[String], extra: &[String]) -> String {
    let mut s = String::from(
        "#!/bin/bash\n# Written by `mow-train sweep --scheduler slurm`: one array task per unfinished cell.\n",
    );
    s += "#SBATCH --job-name=mow-sweep\n";
    s += &format!("#SBATCH --array=0-{}\n", cells.len().saturating_sub(1));
    s += &format!("#SBATCH --cpus-per-task={threads}\n");
    s += "#SBATCH --ntasks=1\n#SBATCH --requeue\n";
    s += &format!("#SBATCH --output={}/logs/slurm-%A_%a.log\n", out.display());
    for a in extra {
        s += &format!("#SBATCH {a}\n");
    }
    s += "set -euo pipefail\nCELLS=(\n";
    for c in cells {
        s += &format!("  {}\n", sh_quote(c));
    }
    s += ")\nCELL=\"${CELLS[$SLURM_ARRAY_TASK_ID]}\"\n";
    s += &format!(
        "exec {} sweep --plan {} --out {} --cell \"$CELL\" 2>>{}/logs/\"$CELL\".log\n",
        sh_quote(&exe.display().to_string()),
        sh_quote(&plan.display().to_string()),
        sh_quote(&out.display().to_string()),
        sh_quote(&out.display().to_string())
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        Plan::parse(
            r#"{"env": "humanoid", "steps": 1000000, "threads": 2, "flags": {"num-steps": 512, "whole-batch-rows": false},
                "eval": {"episodes": 20, "seed": 1000}, "grid": {"seed": [1, 2, 3], "algo": ["ppo", "ppo-mw"]}}"#,
        )
        .unwrap()
    }

    #[test]
    fn cells_are_the_product_with_readable_deterministic_names() {
        let names: Vec<String> = plan().cells().into_iter().map(|c| c.name).collect();
        assert_eq!(
            names,
            [
                "algo=ppo,seed=1",
                "algo=ppo,seed=2",
                "algo=ppo,seed=3",
                "algo=ppo-mw,seed=1",
                "algo=ppo-mw,seed=2",
                "algo=ppo-mw,seed=3"
            ]
        );
    }

    #[test]
    fn a_list_of_strings_repeats_the_flag_and_names_the_cell() {
        let p = Plan::parse(
            r#"{"env": "hopper", "steps": 4096, "threads": 1, "flags": {"env-arg": ["ctrl_cost_weight=0.002", "healthy_reward=2"]},
                "grid": {"seed": [1], "algo": ["ppo"]}}"#,
        )
        .unwrap();
        let c = &p.cells()[0];
        let args = p.train_args(c).unwrap();
        let tail: Vec<&str> = args[6..10].iter().map(String::as_str).collect();
        assert_eq!(tail, ["--env-arg", "ctrl_cost_weight=0.002", "--env-arg", "healthy_reward=2"]);
        let g = Plan::parse(
            r#"{"env": "hopper", "steps": 4096, "threads": 1,
                "grid": {"env-arg": [["ctrl_cost_weight=0.002", "healthy_reward=2"], "healthy_reward=1"]}}"#,
        )
        .unwrap();
        let names: Vec<String> = g.cells().into_iter().map(|c| c.name).collect();
        assert_eq!(names, ["env-arg=ctrl_cost_weight=0.002_healthy_reward=2", "env-arg=healthy_reward=1"]);
        let args = g.train_args(&g.cells()[0]).unwrap();
        assert_eq!(args[6..].iter().filter(|a| *a == "--env-arg").count(), 2, "{args:?}");
    }

    #[test]
    fn a_cell_has_the_train_arguments_of_its_plan() {
        let p = plan();
        let c = &p.cells()[4];
        assert_eq!(
            p.train_args(c).unwrap(),
            [
                "--env",
                "humanoid",
                "--steps",
                "1000000",
                "--threads",
                "2",
                "--num-steps",
                "512",
                "--algo",
                "ppo-mw",
                "--seed",
                "2"
            ]
        );
        let w = Plan::parse(
            r#"{"env": "humanoid", "steps": 10, "threads": 1, "flags": {"whole-batch-rows": true, "num-steps": 64},
            "grid": {"weights": [[0.5, 0.5, 0, 0, 0]], "num-steps": [32]}}"#,
        )
        .unwrap();
        let c = &w.cells()[0];
        assert_eq!(c.name, "num-steps=32,weights=0.5_0.5_0_0_0");
        let args = w.train_args(c).unwrap();
        assert!(args.windows(2).any(|a| a == ["--weights", "0.5,0.5,0,0,0"]), "{args:?}");
        assert!(args.contains(&"--whole-batch-rows".to_string()));
        assert!(args.windows(2).any(|a| a == ["--num-steps", "32"]) && !args.contains(&"64".to_string()), "{args:?}");
    }

    #[test]
    fn bad_plans_are_refused_naming_the_key() {
        let cases = [
            (r#"{"env": "humanoid", "steps": 10, "threads": 1, "grid": {}}"#, "grid is empty"),
            (r#"{"env": "humanoid", "steps": 10, "threads": 1, "grid": {"seed": []}}"#, "grid.seed"),
            (r#"{"env": "humanoid", "steps": 10, "threads": 1, "grid": {"seed": [1]}, "colour": 3}"#, "colour"),
            (r#"{"env": "humanoid", "steps": 10, "threads": 1, "flags": {"out": "x"}, "grid": {"seed": [1]}}"#, "out"),
            (
                r#"{"env": "humanoid", "steps": 10, "threads": 1, "flags": {"--seed": 1}, "grid": {"algo": ["ppo"]}}"#,
                "--seed",
            ),
            (r#"{"env": "humanoid", "steps": 10, "grid": {"seed": [1]}}"#, "threads"),
            (
                r#"{"env": "humanoid", "steps": 10, "threads": 1, "grid": {"seed": [1, 2, 1]}}"#,
                "grid.seed lists 1 twice",
            ),
            (r#"{"env": "humanoid", "steps": 10, "threads": 1, "grid": {"tag": ["a/b", "a_b"]}}"#, "tag=a_b"),
            (
                r#"{"env": "humanoid", "steps": 10, "threads": 1, "eval": {"episodes": 0}, "grid": {"seed": [1]}}"#,
                "eval.episodes",
            ),
        ];
        for (text, key) in cases {
            let e = Plan::parse(text).unwrap_err().to_string();
            assert!(e.contains(key), "{text}: {e}");
        }
        let p = Plan::parse(
            r#"{"env": "humanoid", "steps": 10, "threads": 1, "flags": {"seed": {"a": 1}}, "grid": {"algo": ["ppo"]}}"#,
        )
        .unwrap();
        let e = p.train_args(&p.cells()[0]).unwrap_err().to_string();
        assert!(e.contains("flags.seed"), "{e}");
    }

    #[test]
    fn the_sbatch_script_is_an_array_over_the_given_cells() {
        let s = sbatch_script(
            Path::new("/opt/mow/mow-train"),
            Path::new("/data/plan.json"),
            Path::new("/data/out"),
            2,
            &["algo=ppo,seed=1".into(), "algo=ppo,seed=2".into()],
            &["--partition=short".into(), "--time=02:00:00".into()],
        );
        for want in [
            "#SBATCH --array=0-1\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --requeue\n",
            "#SBATCH --output=/data/out/logs/slurm-%A_%a.log\n",
            "#SBATCH --partition=short\n",
            "#SBATCH --time=02:00:00\n",
            "  algo=ppo,seed=1\n  algo=ppo,seed=2\n",
            "exec /opt/mow/mow-train sweep --plan /data/plan.json --out /data/out --cell \"$CELL\"",
        ] {
            assert!(s.contains(want), "{want} not in\n{s}");
        }
        assert!(s.starts_with("#!/bin/bash\n"));
    }
}
