//! `train`, `resume`, `eval`, `export` as a user runs them: exit codes, the run folder, the
//! metrics file's names, determinism, SIGKILL and resume, divergence handling.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mow-train"))
}

fn run(cmd: &mut Command) -> (i32, String, String) {
    let Output { status, stdout, stderr } = cmd.output().expect("mow-train runs");
    (status.code().unwrap_or(-1), String::from_utf8(stdout).unwrap(), String::from_utf8(stderr).unwrap())
}

/// A tiny but real configuration: 4 envs x 64 steps per update, 3 updates.
fn tiny(out: &Path, seed: u64) -> Command {
    tiny_steps(out, seed, 768)
}

/// `tiny` for `steps` env steps (256 per update).
fn tiny_steps(out: &Path, seed: u64, steps: u64) -> Command {
    let mut c = bin();
    c.args([
        "train",
        "--env",
        "humanoid",
        "--objective",
        "mer",
        "--steps",
        &steps.to_string(),
        "--num-envs",
        "4",
        "--num-steps",
        "64",
    ])
    .args(["--num-minibatches", "4", "--update-epochs", "2", "--checkpoint-every", "1", "--threads", "2"])
    .args(["--seed", &seed.to_string(), "--out"])
    .arg(out);
    c
}

fn metrics(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The metrics without the wall-clock fields (which no two runs share).
fn untimed(mut v: serde_json::Value) -> serde_json::Value {
    for k in ["sps", "time_s", "rollout_s", "env_s", "update_s", "aols_s"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

#[test]
fn train_writes_a_run_folder_with_the_documented_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (code, stdout, err) = run(&mut tiny(&out, 3));
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("3 updates"), "{stdout}");
    for f in ["config.json", "metrics.jsonl", "checkpoint.json"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(cfg["num_envs"], 4);
    assert_eq!(cfg["gamma"], 0.99);
    let m = metrics(&out);
    assert_eq!(m.len(), 3);
    for (i, row) in m.iter().enumerate() {
        assert_eq!(row["update"], i + 1);
        assert_eq!(row["global_step"], 256 * (i + 1));
        for k in [
            "sps",
            "learning_rate",
            "episodes",
            "episodic_return",
            "episodic_length",
            "objectives",
            "policy_loss",
            "value_loss",
            "entropy",
            "approx_kl",
            "clipfrac",
            "explained_variance",
            "grad_norm",
            "rollout_s",
            "update_s",
        ] {
            assert!(row.get(k).is_some(), "metrics lack {k}");
        }
        assert!(row["sps"].as_f64().unwrap() > 0.0);
    }
    assert!(m[0]["objectives"]["mer"].is_number(), "random early episodes end within 64 steps");

    // export -> inspect -> eval of the blob equals eval of the run.
    let blob = dir.path().join("p.blob");
    let (code, _, err) = run(bin().args(["export", "--run"]).arg(&out).arg("--out").arg(&blob));
    assert_eq!(code, 0, "{err}");
    let (code, js, _) = run(bin().arg("inspect").arg(&blob).arg("--json"));
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&js).unwrap();
    assert_eq!(v["provenance"]["algorithm"], "ppo");
    assert_eq!(v["provenance"]["env_steps"], 768);
    let e1 = run(bin().args(["eval", "--episodes", "3", "--json", "--run"]).arg(&out));
    let e2 = run(bin().args(["eval", "--episodes", "3", "--json", "--threads", "1", "--blob"]).arg(&blob));
    assert_eq!(e1.0, 0, "{}", e1.2);
    let (a, b): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&e1.1).unwrap(), serde_json::from_str(&e2.1).unwrap());
    assert_eq!(a["objectives"], b["objectives"]);
    assert_eq!(a["episodes"], 3);
    for name in ["mel", "mer", "lvel", "qctrl", "qim"] {
        assert!(a["objectives"][name]["mean"].is_number(), "{name}");
    }

    // A second train into the same folder is refused, not merged.
    let (code, _, err) = run(&mut tiny(&out, 3));
    assert_eq!(code, 2);
    assert!(err.contains("already holds a run"), "{err}");
}

#[test]
fn the_same_seed_gives_the_same_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (dir.path().join("a"), dir.path().join("b"), dir.path().join("c"));
    assert_eq!(run(&mut tiny(&a, 7)).0, 0);
    assert_eq!(run(&mut tiny(&b, 7)).0, 0);
    assert_eq!(run(&mut tiny(&c, 8)).0, 0);
    let (ma, mb, mc): (Vec<_>, Vec<_>, Vec<_>) = (
        metrics(&a).into_iter().map(untimed).collect(),
        metrics(&b).into_iter().map(untimed).collect(),
        metrics(&c).into_iter().map(untimed).collect(),
    );
    assert_eq!(ma, mb);
    assert_ne!(ma, mc);
    let ca = std::fs::read(a.join("checkpoint.json")).unwrap();
    let cb = std::fs::read(b.join("checkpoint.json")).unwrap();
    let strip = |v: &[u8]| {
        let mut j: serde_json::Value = serde_json::from_slice(v).unwrap();
        j.as_object_mut().unwrap().remove("elapsed_s");
        j
    };
    assert_eq!(strip(&ca), strip(&cb), "identical parameters, optimiser and normaliser state");
}

#[test]
fn a_killed_run_resumes_from_its_last_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut c = bin();
    c.args(["train", "--env", "humanoid", "--steps", "4096", "--num-envs", "4", "--num-steps", "64"])
        .args(["--num-minibatches", "2", "--update-epochs", "2", "--checkpoint-every", "2", "--threads", "2", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::null());
    let mut child = c.spawn().unwrap();
    // Wait until at least one update has been checkpointed, then SIGKILL.
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(out.join("metrics.jsonl")).map(|s| s.lines().count()).unwrap_or(0);
        if n >= 3 {
            break;
        }
        assert!(t0.elapsed().as_secs() < 120, "training made no progress");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // While it trains, the folder has one writer: a second resume, or a train into the same
    // --out, is refused (exit 2) naming the holder, and writes nothing.
    let lines_then = metrics(&out).len();
    let holder = format!("pid {}", child.id());
    let (code, _, err) = run(bin().args(["resume", "--run"]).arg(&out));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is being written by") && err.contains(&holder) && err.contains("mow-train train"), "{err}");
    let mut twin = tiny(&out, 2);
    let (code, _, err) = run(&mut twin);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(&holder), "{err}");
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(cfg["seed"], 1, "the refused train wrote no config");
    assert!(metrics(&out).len() >= lines_then);
    child.kill().unwrap();
    child.wait().unwrap();
    let before: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("checkpoint.json")).unwrap()).unwrap();
    let at = before["update"].as_u64().unwrap();
    assert!(at >= 2, "a checkpoint was written before the kill");
    let (code, stdout, err) = run(bin().args(["resume", "--run"]).arg(&out));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains(&format!("last written by {holder}")) && err.contains("taken over"), "{err}");
    assert!(stdout.contains("16 updates"), "{stdout}");
    let m = metrics(&out);
    assert_eq!(m.len(), 16, "one line per update, none lost or doubled");
    for (i, row) in m.iter().enumerate() {
        assert_eq!(row["update"], i + 1);
    }
    let after: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(after["config"], before["config"], "the same configuration");
    assert_eq!(after["update"], 16);
}

#[test]
fn divergence_stops_with_a_clear_error_and_keeps_the_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut c = tiny(&out, 1);
    c.args(["--learning-rate", "1e30", "--max-grad-norm", "1e30", "--no-anneal-lr"]);
    let (code, _, err) = run(&mut c);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("not finite") && err.contains("checkpoint"), "{err}");
    let ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("checkpoint.json")).unwrap()).unwrap();
    let kept = ck["update"].as_u64().unwrap();
    assert_eq!(metrics(&out).len() as u64, kept, "metrics end at the last good checkpoint");
    // The kept checkpoint still exports a valid blob.
    let (code, _, err) = run(bin().args(["export", "--run"]).arg(&out).arg("--out").arg(dir.path().join("x.blob")));
    assert_eq!(code, 0, "{err}");
    // An --out naming one of the run's own files is refused, and the file is left as it was.
    for name in ["checkpoint.json", "config.json", "metrics.jsonl"] {
        let path = out.join(name);
        let before = std::fs::read(&path).unwrap();
        let (code, _, err) = run(bin().args(["export", "--run"]).arg(&out).arg("--out").arg(&path));
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains("would destroy the run"), "{name}: {err}");
        assert_eq!(std::fs::read(&path).unwrap(), before, "{name} unchanged");
        let (code, _, _) = run(bin().args(["export-random", "--out"]).arg(&path));
        assert_eq!(code, 2, "export-random over {name}");
        assert_eq!(std::fs::read(&path).unwrap(), before, "{name} unchanged");
    }
}

/// resume, eval and export of the run in `run_dir` each exit 2 with an error `ok` accepts, and
/// the refused export writes nothing (its --out is a fresh path under `scratch`).
fn refused_by_every_reader(run_dir: &Path, scratch: &Path, ok: impl Fn(&str) -> bool) {
    let blob = scratch.join("refused.blob");
    let blob_arg = blob.to_str().unwrap();
    for cmd in [&["resume"][..], &["eval", "--episodes", "1"], &["export", "--out", blob_arg]] {
        let (code, _, err) = run(bin().args(cmd).arg("--run").arg(run_dir));
        assert_eq!(code, 2, "{cmd:?}: {err}");
        assert!(ok(&err), "{cmd:?}: {err}");
    }
    assert!(!blob.exists(), "a refused export wrote nothing");
}

/// A checkpoint that is not of its folder's configuration (copied in from another run) is
/// refused by every command that reads it: resume, export, eval (exit 2, naming the field).
#[test]
fn a_checkpoint_of_another_run_is_refused_by_resume_export_and_eval() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let (code, _, err) = run(&mut tiny_steps(&out, 3, 256));
    assert_eq!(code, 0, "{err}");
    let path = out.join("config.json");
    let mut cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    cfg["env"] = "humanoid-standup".into();
    std::fs::write(&path, cfg.to_string()).unwrap();
    refused_by_every_reader(&out, dir.path(), |err| {
        err.contains("the checkpoint is of another run") && err.contains("env")
    });
}

#[test]
fn a_divergence_after_good_updates_keeps_the_last_good_checkpoint() {
    // Two good updates, then the run is made to diverge at its third: its checkpoint's
    // configuration is edited to an absurd learning rate and it is resumed (the simplest way
    // to turn a healthy run unstable at a chosen update without a test hook in the trainer).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut c = tiny_steps(&out, 5, 512);
    let (code, _, err) = run(&mut c);
    assert_eq!(code, 0, "{err}");
    let good = dir.path().join("good.blob");
    assert_eq!(run(bin().args(["export", "--run"]).arg(&out).arg("--out").arg(&good)).0, 0);
    let path = out.join("checkpoint.json");
    let mut ck: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(ck["update"], 2);
    let cfg = ck["config"].as_object_mut().unwrap();
    cfg.insert("total_steps".into(), 1536.into());
    cfg.insert("learning_rate".into(), 1e30.into());
    cfg.insert("max_grad_norm".into(), 1e30.into());
    cfg.insert("anneal_lr".into(), false.into());
    // The folder's config.json says the same (a checkpoint of another configuration than its
    // folder's is refused: `a_checkpoint_of_another_run_is_refused`).
    std::fs::write(out.join("config.json"), serde_json::to_vec(&ck["config"]).unwrap()).unwrap();
    std::fs::write(&path, serde_json::to_vec(&ck).unwrap()).unwrap();
    let (code, _, err) = run(bin().args(["resume", "--run"]).arg(&out));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("diverged at update 3") && err.contains("last good checkpoint"), "{err}");
    let kept: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(kept["update"], 2, "the checkpoint of update 2 is kept");
    assert_eq!(metrics(&out).len(), 2, "metrics end at the last good checkpoint");
    // Its policy is the one exported before the divergence, byte for byte.
    let after = dir.path().join("after.blob");
    let (code, _, err) = run(bin().args(["export", "--run"]).arg(&out).arg("--out").arg(&after));
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(&good).unwrap(), std::fs::read(&after).unwrap());
}

#[test]
fn ppo_mw_moves_w_off_the_identity_within_a_few_updates() {
    // Update 1 trains on the extreme weights (W = I); once S holds two value vectors, Q has
    // corner weights inside the cells and each row moves by beta towards its marginal weight.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut c = tiny_steps(&out, 4, 1024);
    c.args(["--algo", "ppo-mw"]);
    let (code, _, err) = run(&mut c);
    assert_eq!(code, 0, "{err}");
    let m = metrics(&out);
    let w = |u: usize| -> Vec<Vec<f64>> { serde_json::from_value(m[u]["w"].clone()).unwrap() };
    let identity = |w: &[Vec<f64>]| {
        w.iter().enumerate().all(|(i, r)| r.iter().enumerate().all(|(j, &x)| x == (i == j) as u8 as f64))
    };
    assert!(identity(&w(0)), "update 1 keeps W = I: {:?}", w(0));
    let last = w(3);
    assert!(!identity(&last), "W never left the identity: {last:?}");
    let off: f64 = last
        .iter()
        .enumerate()
        .flat_map(|(i, r)| r.iter().enumerate().filter(move |(j, _)| *j != i).map(|(_, x)| *x))
        .sum();
    assert!(off > 0.01, "off-diagonal mass {off}: {last:?}");
    for r in &last {
        assert!(r.iter().all(|&x| x >= 0.0) && (r.iter().sum::<f64>() - 1.0).abs() < 1e-9, "row-stochastic: {r:?}");
    }
}

/// A window longer than the run keeps every visited weight: the run is the unbounded one, bit
/// for bit (every metric but the clocks, W and the value vectors included).
#[test]
fn an_aols_window_longer_than_the_run_gives_the_unbounded_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let train = |name: &str, window: &str| {
        let out = dir.path().join(name);
        let mut c = tiny_steps(&out, 3, 1024);
        c.args(["--algo", "ppo-mw", "--aols-window", window]);
        let (code, _, err) = run(&mut c);
        assert_eq!(code, 0, "{err}");
        metrics(&out).into_iter().map(untimed).collect::<Vec<_>>()
    };
    let (unbounded, long) = (train("unbounded", "0"), train("long", "1000"));
    assert_eq!(unbounded.len(), 4);
    assert!(unbounded[3]["queue"].as_u64().unwrap() > 0, "AOLS kept corners: {}", unbounded[3]);
    assert_eq!(unbounded, long);
}

#[test]
fn invalid_training_flags_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out: PathBuf = dir.path().join("r");
    for extra in [
        &["--objective", "standup"][..],
        &["--algo", "ppo-xyz"],
        &["--num-minibatches", "7"],
        &["--gamma", "1.5"],
        &["--learning-rate", "-1"],
        &["--activation", "gelu"],
        &["--actor-hidden", "64,0"],
        &["--steps", "0"],
        &["--algo", "ppo-mw", "--marginal-floor", "1.5"],
        &["--algo", "ppo-ccs", "--marginal-floor", "0.5"],
        &["--algo", "ppo-ccs", "--aols-window", "5"],
        &["--algo", "ppo-mw", "--aols-window", "-1"],
        &["--init-log-std", "nan"],
        &["--init-log-std", "1e10"],
        &["--init-log-std", "-1e10"],
        &["--weights", "0.2,0.2,0.2,0.2,0.2"],
        &["--algo", "ppo-ccs", "--weights", "0.2,0.2,0.2,0.2,0.2"],
        &["--algo", "ppo", "--aols-solver", "simplex"],
        &["--algo", "ppo-ccs", "--aols-pin-extremes", "true"],
        &["--algo", "ppo-mw", "--aols-solver", "glpk"],
        &["--algo", "ppo-mw", "--aols-pin-extremes", "maybe"],
        &["--algo", "ppo-pref", "--pref-mix", "0.5"],
        &["--algo", "ppo-pref", "--pref-anchors", "0.2,0.2,0.2,0.2,0.2"],
        &["--algo", "ppo-pref", "--pref-mix", "2", "--pref-anchors", "0.2,0.2,0.2,0.2,0.2"],
        &["--algo", "ppo-pref", "--pref-mix", "0.5", "--pref-anchors", "0.5,0.5"],
        &["--algo", "ppo-pref", "--pref-mix", "0.5", "--pref-anchors", "0.2,0.2,0.2,0.2,0.2;0.5,x,0,0,0.5"],
        &["--algo", "ppo-pref", "--pref-mix", "0.5", "--pref-anchors", "0.2,0.2,0.2,0.2,0.3"],
        &["--algo", "ppo", "--pref-mix", "0.5", "--pref-anchors", "0.2,0.2,0.2,0.2,0.2"],
    ] {
        let mut c = tiny(&out, 1);
        c.args(extra);
        let (code, _, err) = run(&mut c);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(!err.trim().is_empty());
    }
    assert!(!out.join("metrics.jsonl").exists(), "nothing was trained");
    // A negative number is a bad value of its flag, not an unknown flag "-1".
    let (code, _, err) = run(bin().args(["train", "--env", "humanoid", "--steps", "-100", "--out"]).arg(&out));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("invalid value '-100' for '--steps"), "{err}");
    let (code, _, err) = run(bin().args(["resume", "--run"]).arg(dir.path().join("none")));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("checkpoint"), "{err}");
    // A damaged checkpoint is bad input for every command that reads one: exit 2, one line.
    let dmg = dir.path().join("damaged");
    std::fs::create_dir_all(&dmg).unwrap();
    std::fs::write(dmg.join("checkpoint.json"), "{\"update\": 3").unwrap();
    refused_by_every_reader(&dmg, dir.path(), |err| {
        err.contains("not a valid checkpoint") && err.trim().lines().count() == 1
    });
}

/// `--objective` takes the label the tables print (in any case) as well as the name; `--steps`
/// that is not a whole number of updates says what it trains instead.
#[test]
fn objective_labels_are_names_and_partial_updates_are_announced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let mut c = bin();
    c.args(["train", "--env", "humanoid-standup", "--objective", "QCtrl", "--steps", "300"])
        .args(["--num-envs", "2", "--num-steps", "128", "--num-minibatches", "2", "--update-epochs", "1"])
        .args(["--threads", "2", "--out"])
        .arg(&out);
    let (code, _, err) = run(&mut c);
    assert_eq!(code, 0, "{err}");
    // Said once, as trained.
    assert!(
        err.contains("for 512 env steps (2 updates of 2 envs x 128 steps, --steps 300 rounded up to whole updates)"),
        "{err}"
    );
    assert_eq!(err.matches("env steps (").count(), 1, "{err}");
    // Every objective on the progress line, of the stochastic policy.
    let line = err.lines().find(|l| l.starts_with("update 2/2")).expect("a progress line");
    assert!(
        line.contains("stochastic policy") && ["Standup", "QCtrl", "QIm"].iter().all(|l| line.contains(l)),
        "{line}"
    );
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["objective"], "qctrl");
    assert_eq!(metrics(&out).last().unwrap()["global_step"], 512);
}

/// `--algo ppo-pref`: one conditioned actor; its blob is format 3, `inspect` says so, `eval
/// --preference` reaches the actor (two preferences, two results; the same one, the same
/// numbers), and a malformed preference, or one for a plain policy, is refused with exit 2.
#[test]
fn ppo_pref_trains_a_conditioned_actor_evaluated_at_any_preference() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pref");
    // Two updates of 256 steps into `to`.
    let train = |to: &Path| {
        let mut c = bin();
        c.args(["train", "--env", "humanoid", "--algo", "ppo-pref", "--pref-alpha", "0.5", "--steps", "512"])
            .args(["--num-envs", "2", "--num-steps", "128", "--num-minibatches", "2", "--update-epochs", "1"])
            .args(["--threads", "2", "--out"])
            .arg(to);
        let (code, _, err) = run(&mut c);
        assert_eq!(code, 0, "{err}");
    };
    train(&out);
    let blob = out.join("p.blob");
    assert_eq!(run(bin().args(["export", "--run"]).arg(&out).arg("--out").arg(&blob)).0, 0);
    let (code, js, _) = run(bin().arg("inspect").arg(&blob).arg("--json"));
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&js).unwrap();
    assert_eq!(v["format_version"], 3);
    assert_eq!(v["policies"][0]["dims"]["preference"], 5);
    let eval_at = |pref: &str| {
        let (code, js, err) =
            run(bin().args(["eval", "--blob"]).arg(&blob).args(["--episodes", "2", "--json", "--preference", pref]));
        assert_eq!(code, 0, "{pref}: {err}");
        let v: serde_json::Value = serde_json::from_str(&js).unwrap();
        v["objectives"].clone()
    };
    let (a, b, a2) = (eval_at("1,0,0,0,0"), eval_at("0,0,0,0.5,0.5"), eval_at("1,0,0,0,0"));
    assert_ne!(a, b, "the preference reaches the actor");
    assert_eq!(a, a2, "the same preference, the same numbers");
    for bad in ["0.5,0.5", "0.5,0.5,0.5,0,0", "nan,1,0,0,0"] {
        let (code, _, err) =
            run(bin().args(["eval", "--blob"]).arg(&blob).args(["--episodes", "1", "--preference", bad]));
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("preference"), "{err}");
    }
    let (code, _, err) =
        run(bin().args(["eval", "--blob"]).arg(&blob).args(["--episodes", "1", "--preference", "-1,2,0,0,0"]));
    assert_eq!(code, 2, "{err}");
    // int8: calibrated at the simplex's corners, centre and edge midpoints; the preference
    // still reaches the integer actor, and the blob says what it is.
    let q8 = out.join("p8.blob");
    let (code, said, err) = run(bin()
        .args(["export", "--run"])
        .arg(&out)
        .args(["--quantize", "int8", "--calibration-steps", "600", "--check-steps", "300", "--out"])
        .arg(&q8));
    assert_eq!(code, 0, "{err}");
    assert!(said.contains("int8 vs f32 action on 300 held-out observations"), "{said}");
    let (_, js, _) = run(bin().arg("inspect").arg(&q8).arg("--json"));
    let v: serde_json::Value = serde_json::from_str(&js).unwrap();
    assert_eq!(
        (&v["weight_type"], &v["policies"][0]["dims"]["preference"]),
        (&serde_json::json!("int8"), &serde_json::json!(5))
    );
    let eval8 = |pref: &str| {
        let (code, js, err) =
            run(bin().args(["eval", "--blob"]).arg(&q8).args(["--episodes", "2", "--json", "--preference", pref]));
        assert_eq!(code, 0, "{pref}: {err}");
        serde_json::from_str::<serde_json::Value>(&js).unwrap()["objectives"].clone()
    };
    assert_ne!(eval8("1,0,0,0,0"), eval8("0,0,0,0.5,0.5"), "the preference reaches the int8 actor");
    assert_eq!(eval8("1,0,0,0,0"), eval8("1,0,0,0,0"));
    // The same seed, the same numbers; two resumes of one checkpoint draw the same preferences
    // and give the same numbers.
    let twin = dir.path().join("pref2");
    train(&twin);
    let timeless = |d: &Path| metrics(d).into_iter().map(untimed).collect::<Vec<_>>();
    assert_eq!(timeless(&out), timeless(&twin));
    for d in [&out, &twin] {
        // Longer: the checkpoint's config asks for 512 steps; resume goes on to 1,024.
        let cfg_path = d.join("checkpoint.json");
        let mut ck: serde_json::Value = serde_json::from_slice(&std::fs::read(&cfg_path).unwrap()).unwrap();
        ck["config"]["total_steps"] = serde_json::json!(1024);
        std::fs::write(&cfg_path, serde_json::to_vec(&ck).unwrap()).unwrap();
        let mut cfg: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("config.json")).unwrap()).unwrap();
        cfg["total_steps"] = serde_json::json!(1024);
        std::fs::write(d.join("config.json"), serde_json::to_vec(&cfg).unwrap()).unwrap();
        let (code, _, err) = run(bin().args(["resume", "--run"]).arg(d));
        assert_eq!(code, 0, "{err}");
    }
    let (m1, m2) = (timeless(&out), timeless(&twin));
    assert_eq!(m1.len(), 4);
    let response = m1[3]["pref_response"].as_object().expect("ppo-pref logs pref_response");
    assert_eq!(response.len(), 5, "{response:?}");
    // pref_cells: a cell per objective, holding every episode that ended in the update.
    for m in &m1 {
        let cells = m["pref_cells"].as_object().expect("ppo-pref logs pref_cells");
        assert_eq!(cells.len(), 5, "{cells:?}");
        let n: u64 = cells.values().map(|c| c["episodes"].as_u64().unwrap()).sum();
        // Episodes ended in this update exactly when it logs an episodic return.
        assert_eq!(n > 0, m["episodic_return"].is_number(), "{m}");
    }
    assert_eq!(m1, m2);
    let figures = dir.path().join("figures");
    let (code, _, err) = run(bin()
        .args(["report", "--out"])
        .arg(&figures)
        .args(["--episodes", "1"])
        .arg(format!("pref={}", out.display())));
    assert_eq!(code, 0, "{err}");
    assert!(figures.join("pref_cells_pref_mer.png").is_file(), "the learning curve per preference is drawn");
    // --pref-alpha belongs to ppo-pref, and must be positive.
    let mut c = tiny(&dir.path().join("x"), 1);
    assert_eq!(run(c.args(["--pref-alpha", "2"])).0, 2);
    let mut c = tiny(&dir.path().join("y"), 1);
    assert_eq!(run(c.args(["--algo", "ppo-pref", "--pref-alpha", "0"])).0, 2);
    // --pref-input likewise; standardised trains, and its blob takes the raw preference.
    let mut c = tiny(&dir.path().join("z"), 1);
    assert_eq!(run(c.args(["--pref-input", "standardised"])).0, 2);
    let std_run = dir.path().join("std");
    let mut c = tiny(&std_run, 1);
    let (code, _, err) = run(c.args(["--algo", "ppo-pref", "--pref-input", "standardised"]));
    assert_eq!(code, 0, "{err}");
    let cfg: serde_json::Value = serde_json::from_slice(&std::fs::read(std_run.join("config.json")).unwrap()).unwrap();
    assert_eq!(cfg["pref_input"], "standardised");
    let sb = std_run.join("s.blob");
    assert_eq!(run(bin().args(["export", "--run"]).arg(&std_run).arg("--out").arg(&sb)).0, 0);
    let at = |pref: &str| {
        let (code, js, err) =
            run(bin().args(["eval", "--blob"]).arg(&sb).args(["--episodes", "1", "--json", "--preference", pref]));
        assert_eq!(code, 0, "{err}");
        serde_json::from_str::<serde_json::Value>(&js).unwrap()["objectives"].clone()
    };
    assert_ne!(at("1,0,0,0,0"), at("0,0,0,0,1"));
}

#[test]
fn every_algorithm_trains_on_every_env() {
    // One tiny update of each algorithm on each env; its blob carries one critic per objective
    // and, for the multi-objective algorithms, a row-stochastic W of that size. The paper-literal
    // flags and the held rates run too.
    let dir = tempfile::tempdir().unwrap();
    for (env, objective, k) in
        [("humanoid", "mer", 5), ("humanoid-standup", "standup", 3), ("mo-humanoid", "velocity", 2)]
    {
        let uniform = vec![format!("{:.6}", 1.0 / k as f64); k].join(",");
        let last = format!("{:.6}", 1.0 - (k - 1) as f64 * (1.0 / k as f64 * 1e6).round() / 1e6);
        let weights = uniform.rsplit_once(',').map(|(a, _)| format!("{a},{last}")).unwrap();
        let literal = ["--w-beta", "1", "--row-schedule", "sequential", "--value-units", "normalised"];
        for (algo, extra) in [
            ("ppo", vec![]),
            ("ppo-mw", vec![]),
            ("ppo-mw", literal.to_vec()),
            ("ppo-mw", vec!["--rates-continue-at-termination"]),
            ("ppo-ccs", vec![]),
            ("ppo-linear", vec!["--weights", weights.as_str()]),
            ("ppo-pref", vec![]),
        ] {
            let out = dir.path().join(format!("{env}-{algo}-{}", extra.len()));
            let mut c = bin();
            c.args(["train", "--env", env, "--objective", objective, "--algo", algo, "--steps", "256"])
                .args(["--num-envs", "2", "--num-steps", "128", "--num-minibatches", "2", "--update-epochs", "1"])
                .args(["--threads", "2", "--out"])
                .arg(&out)
                .args(&extra);
            let (code, _, err) = run(&mut c);
            assert_eq!(code, 0, "{env} {algo} {extra:?}: {err}");
            let blob = out.join("p.blob");
            assert_eq!(run(bin().args(["export", "--run"]).arg(&out).arg("--out").arg(&blob)).0, 0);
            let (code, js, _) = run(bin().arg("inspect").arg(&blob).arg("--json"));
            assert_eq!(code, 0);
            let v: serde_json::Value = serde_json::from_str(&js).unwrap();
            assert_eq!(v["dims"]["critic_hidden"].as_array().unwrap().len(), k, "{env} {algo}");
            let w: Vec<Vec<f64>> = serde_json::from_value(v["w"].clone()).unwrap();
            assert_eq!(w.len(), k);
            for r in &w {
                assert!(
                    r.iter().all(|&x| x >= 0.0) && (r.iter().sum::<f64>() - 1.0).abs() < 1e-5,
                    "{env} {algo}: {w:?}"
                );
            }
        }
    }
}

#[test]
fn multi_objective_algorithms_keep_a_row_stochastic_w_and_export_it() {
    let dir = tempfile::tempdir().unwrap();
    for (algo, extra) in [
        ("ppo-mw", &[][..]),
        ("ppo-ccs", &[][..]),
        ("ppo-linear", &["--weights", "0.1,0.5,0.2,0.1,0.1"][..]),
        ("ppo-mw", &["--whole-batch-rows", "--w-beta", "0.5"][..]),
    ] {
        let out = dir.path().join(format!("{algo}{}", extra.len()));
        let mut c = tiny(&out, 2);
        c.args(["--algo", algo]).args(extra);
        let (code, _, err) = run(&mut c);
        assert_eq!(code, 0, "{algo}: {err}");
        let m = metrics(&out);
        assert_eq!(m.len(), 3);
        for row in &m {
            let w: Vec<Vec<f64>> = serde_json::from_value(row["w"].clone()).unwrap();
            assert_eq!(w.len(), 5);
            for r in &w {
                assert!(r.iter().all(|&x| x >= 0.0), "{algo}: {w:?}");
                assert!((r.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{algo}: {w:?}");
            }
            if algo == "ppo-linear" {
                assert!(w.iter().all(|r| (r[1] - 0.5).abs() < 1e-12), "fixed weights");
            } else {
                assert!(row["undominated"].as_u64().unwrap() >= 1);
                assert!(row["queue"].is_u64());
                assert_eq!(row["value_vector"].as_array().unwrap().len(), 5);
            }
        }
        // The blob carries the final W and five critics.
        let blob = out.join("p.blob");
        assert_eq!(run(bin().args(["export", "--run"]).arg(&out).arg("--out").arg(&blob)).0, 0);
        let (code, js, _) = run(bin().arg("inspect").arg(&blob).arg("--json"));
        assert_eq!(code, 0);
        let v: serde_json::Value = serde_json::from_str(&js).unwrap();
        assert_eq!(v["provenance"]["algorithm"], algo);
        let last: Vec<Vec<f64>> = serde_json::from_value(m[2]["w"].clone()).unwrap();
        let got: Vec<Vec<f64>> = serde_json::from_value(v["w"].clone()).unwrap();
        for (a, b) in last.iter().flatten().zip(got.iter().flatten()) {
            assert!((a - b).abs() < 1e-6, "{algo}: blob W {got:?} vs trained {last:?}");
        }
        assert_eq!(v["dims"]["critic_hidden"].as_array().unwrap().len(), 5);
    }
    // ppo-linear without weights, or with weights that do not sum to 1, is refused.
    for extra in [&[][..], &["--weights", "0.5,0.5,0.5,0,0"][..]] {
        let mut c = tiny(&dir.path().join("bad"), 1);
        c.args(["--algo", "ppo-linear"]).args(extra);
        assert_eq!(run(&mut c).0, 2);
    }
}

#[test]
fn negative_values_parse_where_they_make_sense() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let mut c = tiny(&out, 1);
    c.args(["--init-log-std", "-1.5"]);
    let (code, _, err) = run(&mut c);
    assert_eq!(code, 0, "{err}");
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(cfg["init_log_std"], -1.5);
}

#[test]
fn report_renders_figures_and_a_table() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("ppo"), dir.path().join("mw"));
    assert_eq!(run(&mut tiny(&a, 1)).0, 0);
    let mut c = tiny(&b, 1);
    c.args(["--algo", "ppo-mw"]);
    assert_eq!(run(&mut c).0, 0);
    let out = dir.path().join("report");
    let (code, stdout, err) = run(bin().args(["report", "--episodes", "2", "--out"]).arg(&out).arg(&a).arg(&b));
    assert_eq!(code, 0, "{err}");
    for f in ["curve_mer.png", "curve_qim.png", "w_mw.png", "w_entries_mw.png", "radar.png", "table.md"] {
        let p = out.join(f);
        assert!(stdout.contains(f), "{stdout}");
        let bytes = std::fs::read(&p).unwrap_or_else(|_| panic!("{f} missing"));
        if f.ends_with(".png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f} is a PNG");
            assert!(bytes.len() > 5000, "{f} has content");
        }
    }
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("| ppo | ppo |") && table.contains("| mw | ppo-mw |"), "{table}");
    assert!(table.contains("MER (Sum)"));
    // Per method, by algorithm: one run and 2 episodes each.
    assert!(table.contains("| ppo | 1 | 2 |") && table.contains("| ppo-mw | 1 | 2 |"), "{table}");
    // METHOD=DIR pools runs under one name: 2 runs, 4 episodes.
    let out2 = dir.path().join("report2");
    let (code, _, err) = run(bin()
        .args(["report", "--episodes", "2", "--out"])
        .arg(&out2)
        .arg(format!("both={}", a.display()))
        .arg(format!("both={}", b.display())));
    assert_eq!(code, 0, "{err}");
    let table = std::fs::read_to_string(out2.join("table.md")).unwrap();
    assert!(table.contains("| both | 2 | 4 |"), "{table}");
    let (code, _, err) = run(bin().args(["report", "--out"]).arg(&out).arg(dir.path().join("none")));
    assert_eq!(code, 2, "{err}");
}

#[test]
fn the_defaults_and_the_paper_preset_write_their_values_and_flags_win_over_both() {
    let dir = tempfile::tempdir().unwrap();
    let cfg_of = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut c = tiny(&out, 1);
        c.args(["--algo", "ppo-mw"]).args(extra);
        let (code, _, err) = run(&mut c);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
        v
    };
    let d = cfg_of("default", &[]);
    assert_eq!((d["init_log_std"].as_f64(), d["w_beta"].as_f64()), (Some(-0.5), Some(0.2)));
    assert_eq!((d["row_schedule"].as_str(), d["value_units"].as_str()), (Some("mean"), Some("original")));
    let p = cfg_of("paper", &["--preset", "paper"]);
    assert_eq!((p["init_log_std"].as_f64(), p["w_beta"].as_f64()), (Some(0.0), Some(1.0)));
    assert_eq!((p["row_schedule"].as_str(), p["value_units"].as_str()), (Some("sequential"), Some("normalised")));
    // tiny() passes --num-steps: a flag on the command line wins over the preset.
    assert_eq!(p["num_steps"], d["num_steps"]);
    let q = cfg_of("paper-beta", &["--preset", "paper", "--w-beta", "0.5", "--init-log-std", "-1"]);
    assert_eq!((q["w_beta"].as_f64(), q["init_log_std"].as_f64()), (Some(0.5), Some(-1.0)));
    // Bounded AOLS by default, the paper's unbounded AOLS in its preset, the flag over both.
    assert_eq!((d["aols_window"].as_u64(), p["aols_window"].as_u64()), (Some(20), Some(0)));
    assert_eq!(cfg_of("paper-window", &["--preset", "paper", "--aols-window", "7"])["aols_window"].as_u64(), Some(7));
    let mut c = tiny(&dir.path().join("bad"), 1);
    c.args(["--preset", "fast"]);
    assert_eq!(run(&mut c).0, 2);
}

#[test]
fn export_writes_int8_blobs_and_sets_of_several_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    assert_eq!(run(&mut tiny(&a, 1)).0, 0);
    let mut c = tiny(&b, 2);
    c.args(["--algo", "ppo-mw"]);
    assert_eq!(run(&mut c).0, 0);

    // int8: a v2 blob of one policy, a quarter of the f32 size, with its action gap printed.
    let (q, f) = (dir.path().join("q.blob"), dir.path().join("f.blob"));
    let (code, out, err) = run(bin()
        .args(["export", "--quantize", "int8", "--calibration-steps", "300", "--check-steps", "200", "--run"])
        .arg(&a)
        .arg("--out")
        .arg(&q));
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("calibrated on 300 observations"), "{out}");
    assert!(out.contains("on 200 held-out observations: max |diff|"), "{out}");
    assert_eq!(run(bin().args(["export", "--run"]).arg(&a).arg("--out").arg(&f)).0, 0);
    let (qb, fb) = (std::fs::read(&q).unwrap(), std::fs::read(&f).unwrap());
    assert!(qb.len() * 10 < fb.len() * 3, "{} vs {}", qb.len(), fb.len());
    let (code, js, _) = run(bin().arg("inspect").arg(&q).arg("--json"));
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&js).unwrap();
    assert_eq!((v["format_version"].as_u64(), v["policy_count"].as_u64()), (Some(2), Some(1)));
    assert_eq!(v["weight_type"], "int8");
    assert_eq!(v["dims"]["weight_type"], "int8");
    assert_eq!(v["provenance"]["algorithm"], "ppo");
    let (code, table, _) = run(bin().arg("inspect").arg(&q));
    assert_eq!(code, 0);
    assert!(table.contains("weights: int8"), "{table}");
    let f_js: serde_json::Value = serde_json::from_str(&run(bin().arg("inspect").arg(&f).arg("--json")).1).unwrap();
    assert_eq!((f_js["format_version"].as_u64(), f_js["weight_type"].as_str()), (Some(1), Some("f32")));

    // A set of two runs: each policy's evaluated vector is its own eval.
    let set = dir.path().join("set.blob");
    let (code, out, err) = run(bin()
        .args(["export", "--eval-episodes", "2", "--run"])
        .arg(&a)
        .arg("--run")
        .arg(&b)
        .arg("--out")
        .arg(&set));
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.matches(": evaluated [").count(), 2, "{out}");
    let v: serde_json::Value = serde_json::from_str(&run(bin().arg("inspect").arg(&set).arg("--json")).1).unwrap();
    assert_eq!(v["policy_count"], 2);
    assert_eq!(v["policies"][1]["provenance"]["algorithm"], "ppo-mw");
    let e = run(bin().args(["eval", "--episodes", "2", "--json", "--run"]).arg(&b));
    let e: serde_json::Value = serde_json::from_str(&e.1).unwrap();
    for (j, name) in ["mel", "mer", "lvel", "qctrl", "qim"].iter().enumerate() {
        let want = e["objectives"][name]["mean"].as_f64().unwrap() as f32;
        assert_eq!(v["policies"][1]["evaluated"][j].as_f64().unwrap() as f32, want, "{name}");
    }

    // Refusals: one line, exit 2, nothing written.
    let bad = dir.path().join("bad.blob");
    for args in [
        vec!["--quantize", "int8", "--format-version", "1"],
        vec!["--quantize", "int4"],
        vec!["--format-version", "3"],
        vec!["--eval-episodes", "0", "--run", b.to_str().unwrap()],
    ] {
        let (code, _, err) = run(bin().arg("export").args(&args).arg("--run").arg(&a).arg("--out").arg(&bad));
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(!bad.exists(), "{args:?}");
    }
    // ONNX: one f32 policy (tract checks its actions: scripts/onnx_check.sh).
    let m = dir.path().join("actor.onnx");
    let (code, _, err) = run(bin().args(["export", "--format", "onnx", "--run"]).arg(&a).arg("--out").arg(&m));
    assert_eq!(code, 0, "{err}");
    let onnx = std::fs::read(&m).unwrap();
    for needle in [&b"mow_policy"[..], b"MatMul", b"Relu", b"action_high", b"obs_inv_std"] {
        assert!(onnx.windows(needle.len()).any(|w| w == needle), "{}", String::from_utf8_lossy(needle));
    }
    for args in [vec!["--quantize", "int8"], vec!["--sign", "k"], vec!["--format", "tflite"]] {
        let (code, _, err) =
            run(bin().args(["export", "--format", "onnx", "--run"]).arg(&a).args(&args).arg("--out").arg(&bad));
        assert_eq!(code, 2, "{args:?}: {err}");
    }
    // --format-version 2 holds one f32 policy too, and loads as the v1 blob does.
    let v2 = dir.path().join("v2.blob");
    assert_eq!(run(bin().args(["export", "--format-version", "2", "--run"]).arg(&a).arg("--out").arg(&v2)).0, 0);
    let e1 = run(bin().args(["eval", "--episodes", "2", "--json", "--blob"]).arg(&f));
    let e2 = run(bin().args(["eval", "--episodes", "2", "--json", "--blob"]).arg(&v2));
    let (x, y): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&e1.1).unwrap(), serde_json::from_str(&e2.1).unwrap());
    assert_eq!(x["objectives"], y["objectives"]);
}

#[test]
fn row_weights_are_a_preference_over_the_actor_s_rows() {
    let dir = tempfile::tempdir().unwrap();
    let go = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut c = tiny(&out, 5);
        c.args(["--algo", "ppo-mw"]).args(extra);
        let (code, _, err) = run(&mut c);
        assert_eq!(code, 0, "{name}: {err}");
        metrics(&out).into_iter().map(untimed).collect::<Vec<_>>()
    };
    let paper = go("paper", &[]);
    // Equal weights are the paper's reading, to the bit; a one-hot preference is not.
    assert_eq!(go("equal", &["--row-weights", "2,2,2,2,2"]), paper);
    assert_ne!(go("mer", &["--row-weights", "0,1,0,0,0"]), paper);
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("mer/config.json")).unwrap()).unwrap();
    assert_eq!(cfg["row_weights"], serde_json::json!([0.0, 1.0, 0.0, 0.0, 0.0]));
    for (algo, w) in [("ppo-mw", "1,1"), ("ppo-mw", "0,0,0,0,0"), ("ppo-mw", "1,-1,0,0,0"), ("ppo", "1,1,1,1,1")] {
        let mut c = tiny(&dir.path().join("bad"), 1);
        c.args(["--algo", algo, "--row-weights", w]);
        assert_eq!(run(&mut c).0, 2, "{algo} {w}");
    }
}

/// `train --tensorboard DIR` writes one event file: TFRecords whose lengths and CRC-32C
/// checksums (masked as TensorFlow masks them) hold, one version event and one event per
/// update, each carrying the line's tags; `tensorboard --run` writes the same events
/// afterwards. (scripts/tensorboard_check.py reads them with the tensorboard package.)
#[test]
fn tensorboard_event_files_frame_every_update() {
    fn events(dir: &Path) -> Vec<Vec<u8>> {
        let files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
        assert_eq!(files.len(), 1, "{files:?}");
        let name = files[0].file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with("events.out.tfevents."), "{name}");
        let bytes = std::fs::read(&files[0]).unwrap();
        // CRC-32C (Castagnoli), bitwise, independent of the crate the writer uses.
        let crc32c = |data: &[u8]| {
            let mut c = !0u32;
            for &b in data {
                c ^= b as u32;
                for _ in 0..8 {
                    c = if c & 1 != 0 { (c >> 1) ^ 0x82F6_3B78 } else { c >> 1 };
                }
            }
            let c = !c;
            c.rotate_right(15).wrapping_add(0xa282_ead8)
        };
        let (mut at, mut out) = (0, Vec::new());
        while at < bytes.len() {
            let len_bytes = &bytes[at..at + 8];
            let len = u64::from_le_bytes(len_bytes.try_into().unwrap()) as usize;
            assert_eq!(u32::from_le_bytes(bytes[at + 8..at + 12].try_into().unwrap()), crc32c(len_bytes));
            let data = &bytes[at + 12..at + 12 + len];
            assert_eq!(u32::from_le_bytes(bytes[at + 12 + len..at + 16 + len].try_into().unwrap()), crc32c(data));
            out.push(data.to_vec());
            at += 16 + len;
        }
        out
    }
    let dir = tempfile::tempdir().unwrap();
    let (out, tb) = (dir.path().join("run"), dir.path().join("tb"));
    let (code, _, err) = run(tiny(&out, 1).arg("--tensorboard").arg(&tb));
    assert_eq!(code, 0, "{err}");
    let live = events(&tb);
    assert_eq!(live.len(), 1 + metrics(&out).len());
    assert!(live[0].windows(13).any(|w| w == b"brain.Event:2"));
    for e in &live[1..] {
        for tag in [&b"global_step"[..], b"objectives/mer", b"policy_loss"] {
            assert!(e.windows(tag.len()).any(|w| w == tag), "{}", String::from_utf8_lossy(tag));
        }
    }
    let after = dir.path().join("tb2");
    let (code, stdout, err) = run(bin().args(["tensorboard", "--run"]).arg(&out).arg("--out").arg(&after));
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains(&format!("({} updates)", metrics(&out).len())), "{stdout}");
    assert_eq!(events(&after).len(), live.len());
    let (code, _, err) =
        run(bin().args(["tensorboard", "--run"]).arg(dir.path().join("none")).arg("--out").arg(&after));
    assert_eq!(code, 2, "{err}");
}

/// resume says where it restarts; `--steps` extends a run, a finished one too (its checkpoint
/// and config.json agree afterwards, so every command still reads the run), and fewer steps
/// than trained are refused.
#[test]
fn resume_says_where_it_restarts_and_steps_extends_a_finished_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let tiny = ["--env", "hopper", "--num-envs", "2", "--num-steps", "256", "--threads", "1"];
    let (code, _, err) = run(bin().args(["train", "--steps", "2048"]).args(tiny).arg("--out").arg(&out));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(bin().args(["resume", "--run"]).arg(&out));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("from update 4 (env step 2048) of 4") && err.contains("the run is complete"), "{err}");
    let (code, _, err) = run(bin().args(["resume", "--steps", "4096", "--run"]).arg(&out));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("to 4096 env steps (the run's own --steps was 2048)"), "{err}");
    assert_eq!(metrics(&out).len(), 8);
    assert_eq!(metrics(&out).last().unwrap()["global_step"], 4096);
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["total_steps"], 4096);
    let (code, _, err) = run(bin().args(["eval", "--episodes", "1", "--threads", "1", "--run"]).arg(&out));
    assert_eq!(code, 0, "the extended run reads as one: {err}");
    let (code, _, err) = run(bin().args(["resume", "--steps", "1000", "--run"]).arg(&out));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("already trained 4096 env steps"), "{err}");
    assert_eq!(metrics(&out).len(), 8, "a refused resume changed nothing");
}

/// docs/TRAINING.md's two tables of defaults (the presets' and the flags') say what `train
/// --print-config` prints on Humanoid, value by value: the first word of each cell against the
/// configuration's field of the flag's name.
#[test]
fn the_training_docs_tables_of_defaults_are_what_print_config_prints() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let doc = std::fs::read_to_string(root.join("docs/TRAINING.md")).unwrap();
    let config = |preset: &str| -> serde_json::Value {
        let (code, out, err) =
            run(bin().args(["train", "--print-config", "--env", "humanoid", "--algo", "ppo-mw", "--preset", preset]));
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&out).unwrap()
    };
    let (default, paper) = (config("default"), config("paper"));
    // One documented value against the configuration's: numbers within 1e-6, lists as a
    // comma-joined string, booleans as true/false/on/off, names as they are.
    let agrees = |doc: &str, v: &serde_json::Value| -> bool {
        let doc = doc.trim();
        match v {
            serde_json::Value::Number(n) => {
                doc.parse::<f64>().is_ok_and(|d| (d - n.as_f64().unwrap()).abs() <= 1e-6 * d.abs().max(1.0))
            }
            serde_json::Value::Bool(b) => matches!((doc, b), ("true" | "on", true) | ("false" | "off", false)),
            serde_json::Value::String(s) => doc == s,
            serde_json::Value::Array(a) => doc == a.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(","),
            _ => false,
        }
    };
    let first =
        |cell: &str| -> String { cell.trim().split([' ', ';', '(']).next().unwrap().trim_end_matches(',').to_string() };
    // Which table a row is in, from the header above it: the presets' (a value for each
    // preset) or the flags' (the default, then prose).
    let mut table = "";
    let mut checked = 0;
    for line in doc.lines() {
        if line.starts_with("| value | `--preset default` | `--preset paper` |") {
            table = "presets";
            continue;
        }
        if line.starts_with("| flag | default | meaning |") {
            table = "flags";
            continue;
        }
        if !line.starts_with('|') {
            table = "";
        }
        if table.is_empty() || !line.starts_with("| `--") {
            continue;
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let flags: Vec<String> = cells[1]
            .split('`')
            .filter(|s| s.starts_with("--"))
            .map(|s| match &s[2..] {
                "steps" => "total_steps".to_string(),
                f => f.replace('-', "_"),
            })
            .collect();
        let mut columns = vec![(cells[2], &default)];
        if table == "presets" {
            columns.push((cells[3], &paper));
        }
        for (cell, cfg) in columns {
            let parts: Vec<&str> = if flags.len() == 1 {
                vec![cell]
            } else if cell.split(" / ").count() == flags.len() {
                cell.split(" / ").collect()
            } else {
                cell.split(", ").collect()
            };
            assert_eq!(parts.len(), flags.len(), "a value for each flag: {line}");
            for (flag, part) in flags.iter().zip(parts) {
                let Some(v) = cfg.get(flag) else { continue };
                let word = first(part);
                assert!(agrees(&word, v), "docs/TRAINING.md says {flag} = {word} ({line}); --print-config says {v}");
                checked += 1;
            }
        }
    }
    assert!(checked >= 25, "only {checked} documented defaults were compared");
}
