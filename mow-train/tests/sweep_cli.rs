//! `mow-train sweep` as users and schedulers call it: plan checks, the local scheduler, resume
//! after kill -9, status, collect, the sbatch script, and (when `sbatch` is on PATH) a real
//! Slurm.

use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mow-train"))
}

fn run(cmd: &mut Command) -> (i32, String, String) {
    let Output { status, stdout, stderr } = cmd.output().expect("mow-train runs");
    (status.code().unwrap_or(-1), String::from_utf8(stdout).unwrap(), String::from_utf8(stderr).unwrap())
}

/// A plan of tiny cells (seconds each): `steps` env steps of 2 envs x 64 steps per update.
fn tiny_plan(dir: &Path, steps: u64, seeds: &[u64]) -> std::path::PathBuf {
    let p = dir.join("plan.json");
    let plan = serde_json::json!({
        "env": "humanoid", "steps": steps, "threads": 1,
        "flags": {"num-envs": 2, "num-steps": 64, "num-minibatches": 2, "update-epochs": 1, "checkpoint-every": 1},
        "eval": {"episodes": 2, "seed": 1000},
        "grid": {"seed": seeds, "algo": ["ppo"]}
    });
    std::fs::write(&p, plan.to_string()).unwrap();
    p
}

fn sweep(plan: Option<&Path>, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut c = bin();
    c.arg("sweep");
    if let Some(p) = plan {
        c.arg("--plan").arg(p);
    }
    c.arg("--out").arg(out).args(extra);
    run(&mut c)
}

fn objectives(path: &Path) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["objectives"].clone()
}

#[test]
fn bad_plans_exit_2_naming_the_key_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let base = serde_json::json!({"env": "humanoid", "steps": 256, "threads": 1, "grid": {"seed": [1]}});
    let cases: Vec<(serde_json::Value, &str)> = vec![
        (serde_json::json!({"flags": {"colour": 3}}), "flags.colour"),
        (serde_json::json!({"flags": {"num-steps": "many"}}), "flags.num-steps"),
        (serde_json::json!({"grid": {"algo": ["ppo", "ppo-fast"]}}), "grid.algo[1]"),
        (serde_json::json!({"grid": {}}), "grid is empty"),
        (serde_json::json!({"grid": {"algo": ["ppo-linear"]}}), "cell algo=ppo-linear"),
        (serde_json::json!({"env": "cheetah"}), "plan: env: unknown environment 'cheetah'"),
        // A million cells: refused at once, before any is built.
        (
            serde_json::json!({"grid": {"seed": (1..=1000).collect::<Vec<u64>>(), "lr": (1..=1000).collect::<Vec<u64>>()}}),
            "more than 10000 cells",
        ),
    ];
    for (i, (patch, key)) in cases.into_iter().enumerate() {
        let mut plan = base.clone();
        for (k, v) in patch.as_object().unwrap() {
            plan[k] = v.clone();
        }
        let p = dir.path().join(format!("plan{i}.json"));
        std::fs::write(&p, plan.to_string()).unwrap();
        let out = dir.path().join(format!("out{i}"));
        let (code, stdout, err) = sweep(Some(&p), &out, &[]);
        assert_eq!(code, 2, "{plan}: {stdout}{err}");
        assert!(err.contains(key), "{plan}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!out.exists(), "{plan}: a refused plan created {}", out.display());
    }
}

#[test]
fn the_local_scheduler_runs_every_cell_skips_done_ones_and_matches_a_single_cell_run() {
    let dir = tempfile::tempdir().unwrap();
    let plan = tiny_plan(dir.path(), 256, &[1, 2]);
    let out = dir.path().join("sweep");
    let (code, stdout, err) = sweep(Some(&plan), &out, &["--scheduler", "local", "--jobs", "2"]);
    assert_eq!(code, 0, "{stdout}{err}");
    for name in ["algo=ppo,seed=1", "algo=ppo,seed=2"] {
        assert!(stdout.contains(&format!("start {name}")) && stdout.contains(&format!("end {name}: done")), "{stdout}");
        assert!(out.join("cells").join(name).join("run/checkpoint.json").is_file());
    }
    let (code, stdout, _) = sweep(Some(&plan), &out, &[]);
    assert_eq!(code, 0);
    assert!(stdout.contains("2 cells: 2 done, 0 to run"), "{stdout}");
    assert!(!stdout.contains("start "), "{stdout}");
    let (code, stdout, _) = sweep(None, &out, &["--status", "--json"]);
    assert_eq!(code, 0);
    let st: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!((st["done"].as_u64(), st["not_started"].as_u64()), (Some(2), Some(0)), "{st}");
    let (code, stdout, _) = sweep(None, &out, &["--collect"]);
    assert_eq!(code, 0, "{stdout}");
    let res: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(res["cells"].as_array().unwrap().len(), 2);
    assert_eq!(res["cells"][1]["params"]["seed"], 2);
    assert!(res["cells"][1]["eval"]["objectives"]["mer"]["mean"].is_number());
    // `summary` reads a sweep folder: one method per cell name without its seed.
    std::fs::write(
        out.join("reference.json"),
        r#"{"humanoid": {"objectives": ["mel", "mer", "lvel", "qctrl", "qim"], "reference": [0, 0, -10, -1, -1]}}"#,
    )
    .unwrap();
    let sum = dir.path().join("summary.json");
    let (code, _, err) = run(bin().args(["summary", "--results"]).arg(&out).arg("--out").arg(&sum));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&sum).unwrap()).unwrap();
    let m = &v["humanoid"]["methods"]["algo=ppo"];
    assert_eq!(m["seeds"], serde_json::json!([1, 2]), "{v}");
    let mer2 = objectives(&out.join("cells/algo=ppo,seed=2/eval.json"))["mer"]["mean"].as_f64().unwrap();
    assert_eq!(m["per_seed"][1][1].as_f64(), Some(mer2));
    // One cell alone, in another folder (as a Slurm task runs it): the same objectives.
    let other = dir.path().join("single");
    let (code, _, err) = sweep(Some(&plan), &other, &["--cell", "algo=ppo,seed=2"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        objectives(&other.join("cells/algo=ppo,seed=2/eval.json")),
        objectives(&out.join("cells/algo=ppo,seed=2/eval.json"))
    );
    assert!(!other.join("cells/algo=ppo,seed=1").exists());
    // A torn eval.json is not done, and a running.json naming a live process that is not the
    // one that wrote it (pid 1 here, with another start identity, or of an earlier build's
    // format and not a mow-train) holds nothing: the next sweep evaluates the cell again.
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap().trim().to_string();
    let cell1 = out.join("cells/algo=ppo,seed=1");
    let cell2 = out.join("cells/algo=ppo,seed=2");
    let before = objectives(&cell1.join("eval.json"));
    for (cell, lock) in [
        (&cell1, serde_json::json!({"pid": 1, "host": host, "start": "another-boot:1"})),
        (&cell2, serde_json::json!({"pid": 1, "host": host})),
    ] {
        std::fs::write(cell.join("eval.json"), "{\"objectives\": {\"mel").unwrap();
        std::fs::write(cell.join("running.json"), lock.to_string()).unwrap();
    }
    let (code, stdout, _) = sweep(None, &out, &["--status", "--json"]);
    assert_eq!(code, 0);
    let st: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!((st["done"].as_u64(), st["running"].as_u64()), (Some(0), Some(0)), "{st}");
    let (code, stdout, err) = sweep(Some(&plan), &out, &[]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(stdout.contains("2 cells: 0 done, 2 to run"), "{stdout}");
    assert_eq!(objectives(&cell1.join("eval.json")), before, "the same run, evaluated again");
    // Another plan for the same folder is refused.
    let plan2 = tiny_plan(&dir.path().join("p2").tap_mkdir(), 256, &[7]);
    let (code, _, err) = sweep(Some(&plan2), &out, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("holds another plan"), "{err}");
}

trait TapMkdir {
    fn tap_mkdir(self) -> Self;
}
impl TapMkdir for std::path::PathBuf {
    fn tap_mkdir(self) -> Self {
        std::fs::create_dir_all(&self).unwrap();
        self
    }
}

#[test]
fn a_cell_killed_mid_run_shows_as_failed_and_resumes_from_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let plan = tiny_plan(dir.path(), 8192, &[3]);
    let out = dir.path().join("sweep");
    let name = "algo=ppo,seed=3";
    let mut child = bin()
        .args(["sweep", "--plan"])
        .arg(&plan)
        .arg("--out")
        .arg(&out)
        .args(["--cell", name])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let metrics = out.join("cells").join(name).join("run/metrics.jsonl");
    let t = std::time::Instant::now();
    while std::fs::read_to_string(&metrics).map(|s| s.lines().count()).unwrap_or(0) < 3 {
        assert!(t.elapsed().as_secs() < 120, "the cell never reached update 3");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let ckpt: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("cells").join(name).join("run/checkpoint.json")).unwrap(),
    )
    .unwrap();
    let at_kill = ckpt["update"].as_u64().unwrap();
    assert!((1..64).contains(&at_kill), "killed at update {at_kill}");
    let (_, stdout, _) = sweep(None, &out, &["--status"]);
    assert!(stdout.contains(&format!("{name}  failed: interrupted")), "{stdout}");
    let (code, stdout, err) = sweep(Some(&plan), &out, &[]);
    assert_eq!(code, 0, "{stdout}{err}");
    let log = std::fs::read_to_string(out.join("logs").join(format!("{name}.log"))).unwrap();
    assert!(log.contains("resuming"), "{log}");
    let lines: Vec<serde_json::Value> =
        std::fs::read_to_string(&metrics).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let updates: Vec<u64> = lines.iter().map(|l| l["update"].as_u64().unwrap()).collect();
    assert_eq!(updates, (1..=64).collect::<Vec<u64>>(), "every update once, the lost ones redone");
    assert!(out.join("cells").join(name).join("eval.json").is_file());
}

#[test]
fn the_slurm_scheduler_writes_a_job_array_of_the_unfinished_cells() {
    let dir = tempfile::tempdir().unwrap();
    let plan = tiny_plan(dir.path(), 256, &[1, 2]);
    let out = dir.path().join("sweep");
    // Finish one cell first: the array then holds only the other.
    assert_eq!(sweep(Some(&plan), &out, &["--cell", "algo=ppo,seed=1"]).0, 0);
    let (code, stdout, err) = sweep(
        Some(&plan),
        &out,
        &["--scheduler", "slurm", "--dry-run", "--sbatch-arg", "--partition=debug", "--sbatch-arg", "--time=00:10:00"],
    );
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(stdout.contains("1 tasks"), "{stdout}");
    let s = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    for want in [
        "#SBATCH --array=0-0",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --requeue",
        "#SBATCH --partition=debug",
        "#SBATCH --time=00:10:00",
        "  algo=ppo,seed=2\n",
        "--cell \"$CELL\"",
    ] {
        assert!(s.contains(want), "{want}:\n{s}");
    }
    assert!(!s.contains("seed=1"), "{s}");
    assert!(s.contains("/logs/slurm-%A_%a.log"), "{s}");
    // The script's task runs the cell: run its command by hand with the array index set.
    let st = Command::new("bash").arg(out.join("sweep.sbatch")).env("SLURM_ARRAY_TASK_ID", "0").status().unwrap();
    assert!(st.success());
    assert!(out.join("cells/algo=ppo,seed=2/eval.json").is_file());
    // A finished sweep submits nothing (and never calls sbatch).
    let (code, stdout, _) = sweep(Some(&plan), &out, &["--scheduler", "slurm"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("nothing to submit"), "{stdout}");
}

#[test]
fn a_real_slurm_runs_the_smoke_sweep_when_sbatch_is_on_path() {
    let has_sbatch = Command::new("sh")
        .args(["-c", "command -v sbatch && sinfo -h"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !has_sbatch {
        eprintln!("skipped: no sbatch on PATH or no Slurm node up; scripts/slurm-local.sh brings one up");
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let st = Command::new("bash")
        .arg(root.join("scripts/sweep_smoke.sh"))
        .env("MOW_TRAIN", env!("CARGO_BIN_EXE_mow-train"))
        .status()
        .unwrap();
    assert!(st.success(), "scripts/sweep_smoke.sh failed");
}
