//! The `mow-train` binary as users and scripts call it: exit codes, messages, JSON keys.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mow-train"))
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures").join(name)
}

fn run(cmd: &mut Command) -> (i32, String, String) {
    let Output { status, stdout, stderr } = cmd.output().expect("mow-train runs");
    (status.code().unwrap_or(-1), String::from_utf8(stdout).unwrap(), String::from_utf8(stderr).unwrap())
}

/// A short real training of `algo` on mo-hopper (`steps` env steps, one thread) into `out`.
fn train_mo_hopper(algo: &str, steps: u64, out: &Path) {
    let (code, _, err) = run(bin()
        .args(["train", "--env", "mo-hopper", "--algo", algo, "--steps", &steps.to_string(), "--threads", "1", "--out"])
        .arg(out));
    assert_eq!(code, 0, "{err}");
}

#[test]
fn replay_passes_on_gymnasium_fixtures_and_prints_json() {
    for name in ["humanoid_v5.json", "humanoidstandup_v5.json"] {
        let (code, out, err) = run(bin().args(["replay", "--json", "--fixture"]).arg(fixture(name)));
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["passed"], true);
        assert!(v["max_rel_deviation"].as_f64().unwrap() <= 1e-9);
        assert!(v["fields"]["obs"]["compared"].as_u64().unwrap() > 0);
    }
    let (code, out, _) = run(bin().args(["replay", "--fixture"]).arg(fixture("humanoid_v5.json")));
    assert_eq!(code, 0);
    assert!(out.contains("PASS"), "{out}");
}

#[test]
fn replay_exits_1_above_tolerance() {
    let text = std::fs::read_to_string(fixture("humanoidstandup_v5.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let r = v["steps"][10]["reward"].as_f64().unwrap();
    v["steps"][10]["reward"] = serde_json::Value::from(r + 1e-3);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.json");
    std::fs::write(&path, v.to_string()).unwrap();
    let (code, out, err) = run(bin().args(["replay", "--fixture"]).arg(&path));
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("FAIL"), "{out}");
    assert!(err.contains("above the tolerance"), "{err}");
}

#[test]
fn unreadable_fixtures_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.json");
    std::fs::write(&garbage, "{not json").unwrap();
    for (path, says) in [(dir.path().join("missing.json"), "cannot read fixture"), (garbage, "not valid JSON")] {
        let (code, _, err) = run(bin().args(["replay", "--fixture"]).arg(&path));
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(says), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

#[test]
fn bench_env_json_has_the_documented_keys() {
    let (code, out, err) =
        run(bin().args(["bench-env", "--json", "--steps", "300", "--reps", "1", "--threads", "1,2"]));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for (row, threads) in rows.iter().zip([1, 2]) {
        assert_eq!(row["threads"], threads);
        assert!(row["env_steps_per_s"].as_f64().unwrap() > 0.0);
        assert!(row["raw_physics_steps_per_s"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn bench_train_replays_the_training_trajectories_through_raw_physics() {
    // 2 envs x 256 steps x 3 updates: long enough that episodes end (and reset) inside the
    // replay, which must then end exactly as many episodes as training did, or the command fails.
    let (code, out, err) = run(bin().args([
        "bench-train",
        "--json",
        "--algo",
        "ppo-mw",
        "--updates",
        "2",
        "--num-envs",
        "2",
        "--num-steps",
        "256",
        "--num-minibatches",
        "4",
        "--threads",
        "2",
    ]));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["env_steps"], 3 * 2 * 256);
    for k in ["train_steps_per_s", "raw_physics_steps_per_s", "train_total_steps_per_s", "raw_replay_steps_per_s"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}");
    }
    // A ratio of timings: only its presence is checked here (timings are for the benchmark).
    assert!(v["train_over_replay"].as_f64().unwrap().is_finite());
}

#[test]
fn bad_cli_values_exit_2() {
    for args in [
        &["bench-env", "--threads", "0"][..],
        &["bench-env", "--env", "no-such-robot"],
        &["rollout", "--episodes", "-3"],
        &["rollout", "--envs", "0"],
        &["frobnicate"],
    ] {
        let (code, _, err) = run(bin().args(args));
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(!err.is_empty());
    }
}

#[test]
fn rollout_json_has_every_objective() {
    let (code, out, err) = run(bin().args(["rollout", "--json", "--episodes", "3", "--envs", "3", "--seed", "4"]));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["env"], "humanoid");
    assert_eq!(v["episodes"], 3);
    for name in ["mel", "mer", "lvel", "qctrl", "qim"] {
        assert!(v["objectives"][name]["mean"].is_number(), "{name}");
        assert!(v["objectives"][name]["std"].is_number(), "{name}");
    }
    // Same seed, same numbers, whatever the thread count.
    let (_, again, _) =
        run(bin().args(["rollout", "--json", "--episodes", "3", "--envs", "3", "--seed", "4", "--threads", "1"]));
    let w: serde_json::Value = serde_json::from_str(&again).unwrap();
    assert_eq!(v["objectives"], w["objectives"]);
}

#[test]
fn inspect_shows_a_blob_and_refuses_damaged_ones_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.blob");
    let (code, _, err) =
        run(bin().args(["export-random", "--env", "humanoid-standup", "--seed", "3", "--out"]).arg(&path));
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = run(bin().arg("inspect").arg(&path).arg("--json"));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["valid"], true);
    assert_eq!(v["header"]["magic"], "MOWB");
    assert_eq!(v["header"]["version"], 1);
    assert_eq!(v["dims"]["obs"], 348);
    assert_eq!(v["dims"]["actor_hidden"], serde_json::json!([64, 64]));
    assert_eq!(v["objectives"][0]["name"], "standup");
    assert_eq!(v["w"].as_array().unwrap().len(), 3);
    assert_eq!(v["provenance"]["env_id"], "HumanoidStandup-v5");
    let (code, table, _) = run(bin().arg("inspect").arg(&path));
    assert_eq!(code, 0);
    assert!(table.contains("Standup") && table.contains("CRC-32 ok"), "{table}");

    // Damaged copies: each refused with exit 2 and one line, and the JSON says why.
    let good = std::fs::read(&path).unwrap();
    let mut seed = 12345u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    for k in 0..40 {
        let mut b = good.clone();
        match k % 4 {
            0 => b.truncate((next() as usize) % b.len()),
            1 => {
                let i = (next() as usize) % b.len();
                b[i] ^= 1 << (next() % 8);
            }
            2 => b = (0..(next() % 300)).map(|_| next() as u8).collect(),
            _ => b[4] = 9,
        }
        let bad = dir.path().join(format!("bad{k}.blob"));
        std::fs::write(&bad, &b).unwrap();
        let (code, _, err) = run(bin().arg("inspect").arg(&bad));
        assert_eq!(code, 2, "case {k}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        let (code, out, _) = run(bin().arg("inspect").arg(&bad).arg("--json"));
        assert_eq!(code, 2);
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["valid"], false);
        assert!(v["error"].as_str().unwrap().len() > 10);
    }
    let (code, _, err) = run(bin().arg("inspect").arg(dir.path().join("none.blob")));
    assert_eq!(code, 2);
    assert!(err.contains("cannot read blob"), "{err}");
}

#[test]
fn ccs_reports_undominated_vectors_and_corners() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.json");
    std::fs::write(
        &input,
        r#"{"values": [[1, 0], [0, 1], [0.6, 0.6], [0.2, 0.2]], "visited": [{"w": [1, 0], "u": 1}], "eps": 0.0}"#,
    )
    .unwrap();
    let (code, out, err) = run(bin().args(["ccs", "--input"]).arg(&input));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["undominated"], serde_json::json!([0, 1, 2]));
    let corners = v["corners"].as_array().unwrap();
    assert_eq!(corners.len(), 4);
    for c in corners {
        let w: Vec<f64> = c["w"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let value = c["value"].as_f64().unwrap();
        assert!((value - (w[0].max(w[1])).max(0.6)).abs() < 1e-9, "V*_S = max(w1, w2, 0.6)");
        // Only e1 was visited: the bound is finite exactly at e1 (V_US = 1).
        if (w[0] - 1.0).abs() < 1e-12 {
            assert!((c["optimistic"].as_f64().unwrap() - 1.0).abs() < 1e-6);
            assert!(c["delta"].as_f64().unwrap().abs() < 1e-6);
        } else {
            assert!(c["optimistic"].is_null() && c["unbounded"] == true, "{c}");
        }
    }
    std::fs::write(&input, r#"{"values": [[1, 0], [0, 1, 2]]}"#).unwrap();
    let (code, _, err) = run(bin().args(["ccs", "--input"]).arg(&input));
    assert_eq!(code, 2);
    assert!(err.contains("entries"), "{err}");
}

#[test]
fn pareto_prints_the_documented_json_and_refuses_malformed_input_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("in.json");
    // By hand: [2,1] and [1,2] are undominated, [1,1] is dominated, the equal [1,2] is kept,
    // [3,-1] lies behind the reference. HV = 2*1 + 1*2 - 1*1 = 3. EUM over (1,0) and (0,1):
    // (3 + 2) / 2.
    std::fs::write(
        &path,
        r#"{"points": [[2, 1], [1, 2], [1, 1], [1, 2], [3, -1]], "reference": [0, 0], "utility_weights": [[1, 0], [0, 1]]}"#,
    )
    .unwrap();
    let (code, out, err) = run(bin().args(["pareto", "--json", "--input"]).arg(&path));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["undominated"], serde_json::json!([0, 1, 3, 4]));
    assert_eq!(v["hypervolume"].as_f64(), Some(3.0));
    assert_eq!(v["eum"].as_f64(), Some(2.5));
    std::fs::write(&path, r#"{"points": [[2, 1]], "reference": [0, 0]}"#).unwrap();
    let (code, out, _) = run(bin().args(["pareto", "--json", "--input"]).arg(&path));
    assert_eq!(code, 0);
    assert_eq!(serde_json::from_str::<serde_json::Value>(&out).unwrap()["eum"], serde_json::Value::Null);
    for bad in [
        "not json",
        r#"{"points": [[1, 2], [1]], "reference": [0, 0]}"#,
        r#"{"points": [[1, 2, 3]], "reference": [0, 0]}"#,
        r#"{"points": [[1, 2]], "reference": [0, 0], "utility_weights": [[1]]}"#,
        r#"{"points": [[1, 1e999]], "reference": [0, 0]}"#,
        r#"{"points": [[1, "x"]], "reference": [0, 0]}"#,
    ] {
        std::fs::write(&path, bad).unwrap();
        let (code, out, err) = run(bin().args(["pareto", "--input"]).arg(&path));
        assert_eq!(code, 2, "{bad}: {out}{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(out.is_empty(), "{out}");
    }
}

/// One seed of a method in a matrix folder, as scripts/matrix_run.sh writes it.
fn matrix_cell(dir: &std::path::Path, label: &str, seed: u64, algo: &str, weights: Option<&[f64]>, means: [f64; 5]) {
    let d = dir.join("humanoid").join(label);
    std::fs::create_dir_all(&d).unwrap();
    // A whole config, as `train` writes it.
    let mut c = mow_train::algo::ppo::PpoConfig::defaults(mow_train::env::Robot::shipped("humanoid").unwrap());
    (c.algo, c.seed, c.threads, c.weights) = (
        <mow_train::algo::config::Algo as clap::ValueEnum>::from_str(algo, false).unwrap(),
        seed,
        seed as usize,
        weights.map(|w| w.to_vec()),
    );
    let cfg = serde_json::to_value(&c).unwrap();
    std::fs::write(d.join(format!("config_seed{seed}.json")), cfg.to_string()).unwrap();
    let names = ["mel", "mer", "lvel", "qctrl", "qim"];
    let objectives: serde_json::Map<String, serde_json::Value> =
        names.iter().zip(means).map(|(n, m)| (n.to_string(), serde_json::json!({"mean": m, "std": 1.0}))).collect();
    std::fs::write(
        d.join(format!("eval_seed{seed}.json")),
        serde_json::json!({"env": "humanoid", "objectives": objectives}).to_string(),
    )
    .unwrap();
    if algo == "ppo-mw" {
        let w = serde_json::json!([
            [0.8, 0.2, 0, 0, 0],
            [0, 1, 0, 0, 0],
            [0, 0, 1, 0, 0],
            [0, 0, 0.1, 0.9, 0],
            [0, 0, 0, 0, 1]
        ]);
        std::fs::write(
            d.join(format!("metrics_seed{seed}.jsonl")),
            format!("{{\"update\":1}}\n{}\n", serde_json::json!({"w": w})),
        )
        .unwrap();
    }
}

#[test]
fn summary_writes_the_documented_shape_with_hand_computed_fronts_and_dominance() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("matrix");
    std::fs::create_dir_all(&m).unwrap();
    std::fs::write(
        m.join("reference.json"),
        r#"{"humanoid": {"objectives": ["mel", "mer", "lvel", "qctrl", "qim"], "reference": [0, 0, 0, -1, -1]}}"#,
    )
    .unwrap();
    matrix_cell(&m, "ppo-mer", 1, "ppo", None, [100.0, 800.0, 0.5, -0.2, -0.2]);
    matrix_cell(&m, "ppo-mer", 2, "ppo", None, [120.0, 820.0, 0.5, -0.2, -0.2]);
    matrix_cell(&m, "ppo-mw", 1, "ppo-mw", None, [100.0, 500.0, 0.6, -0.1, -0.1]);
    matrix_cell(&m, "ppo-mw", 2, "ppo-mw", None, [100.0, 500.0, 0.6, -0.1, -0.1]);
    let w = [0.2, 0.2, 0.2, 0.2, 0.2];
    matrix_cell(&m, "linear-a", 1, "ppo-linear", Some(&w), [110.0, 700.0, 0.55, -0.15, -0.15]);
    matrix_cell(&m, "linear-b", 1, "ppo-linear", Some(&w), [90.0, 600.0, 0.7, -0.1, -0.1]);
    matrix_cell(&m, "linear-c", 1, "ppo-linear", Some(&w), [80.0, 500.0, 0.5, -0.2, -0.2]);
    // A run of another budget (3M steps beside the 1M-step cells), better everywhere: left out
    // of the comparison, not on its front.
    matrix_cell(&m, "ppo-mw-3m", 1, "ppo-mw", None, [400.0, 2000.0, 1.5, -0.05, -0.05]);
    let long = m.join("humanoid/ppo-mw-3m/config_seed1.json");
    let mut cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&long).unwrap()).unwrap();
    cfg["total_steps"] = 3_000_000.into();
    std::fs::write(&long, cfg.to_string()).unwrap();
    let out = dir.path().join("summary.json");
    let md = dir.path().join("summary.md");
    let figs = dir.path().join("figs");
    let (code, _, err) = run(bin()
        .args(["summary", "--results"])
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .arg("--markdown")
        .arg(&md)
        .arg("--figures")
        .arg(&figs));
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let h = &s["humanoid"];
    assert_eq!(h["objectives"], serde_json::json!(["mel", "mer", "lvel", "qctrl", "qim"]));
    let mer = &h["methods"]["ppo-mer"];
    assert_eq!(
        (mer["algo"].as_str(), mer["objective"].as_str(), mer["steps"].as_u64()),
        (Some("ppo"), Some("mer"), Some(1000000))
    );
    assert_eq!(mer["seeds"], serde_json::json!([1, 2]));
    assert_eq!(mer["mean"][0].as_f64(), Some(110.0));
    assert!((mer["std"][0].as_f64().unwrap() - 200f64.sqrt()).abs() < 1e-12);
    assert_eq!(h["methods"]["ppo-mw"]["objective"], serde_json::Value::Null);
    assert_eq!(h["methods"]["ppo-mw"]["weights"], serde_json::Value::Null);
    assert_eq!(h["methods"]["linear-a"]["weights"], serde_json::json!(w));
    assert!(h["methods"].get("ppo-mw-3m").is_none(), "another budget is left out: {}", h["methods"]);
    // By hand: the seed-2 box of ppo-mer contains seed 1's: 120 * 820 * 0.5 * 0.8 * 0.8.
    let close = |v: &serde_json::Value, want: f64| (v.as_f64().unwrap() - want).abs() <= 1e-9 * want;
    assert!(close(&h["hypervolume"]["ppo-mer"], 31488.0), "{}", h["hypervolume"]);
    assert!(close(&h["hypervolume"]["ppo-mw"], 24300.0));
    // The front: linear-c is dominated by linear-a; HV(a, b) = vol a + vol b - vol min(a, b).
    assert_eq!(h["front"]["members"], serde_json::json!(["linear-a", "linear-b"]));
    assert!(close(&h["front"]["hypervolume"], 30597.875 + 30618.0 - 21458.25), "{}", h["front"]);
    assert_eq!(h["dominated_by"]["linear-c"], serde_json::json!(["linear-a", "linear-b", "ppo-mer", "ppo-mw"]));
    for l in ["ppo-mer", "ppo-mw", "linear-a", "linear-b"] {
        assert_eq!(h["dominated_by"][l], serde_json::json!([]), "{l}");
    }
    let text = std::fs::read_to_string(&md).unwrap();
    assert!(text.contains("| linear-c | 1 |") && text.contains("W_ij + W_ji"), "{text}");
    assert!(text.contains("| MEL-MER |") && text.contains(" 0.20, 0.20 |"), "{text}");
    assert!(figs.join("front_humanoid_mer_qctrl.png").is_file());
    assert!(
        figs.join("intervals_humanoid_mer_qctrl.png").is_file() && figs.join("hv_intervals_humanoid.png").is_file()
    );
    // The interval keys: two equal seeds of PPO_MW have intervals of no width.
    assert_eq!(h["methods"]["ppo-mw"]["ci95"]["mer"], serde_json::json!([500.0, 500.0]));
    assert_eq!(h["probability_of_improvement"]["ppo-mw vs ppo-mer"]["qim"], 1.0);
    // A seed whose config was written before a field existed (here env_groups, whose default
    // for such configs is 1) is the same configuration.
    let c2 = m.join("humanoid/ppo-mer/config_seed2.json");
    let mut cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&c2).unwrap()).unwrap();
    if let Some(o) = cfg.as_object_mut() {
        o.remove("env_groups");
    }
    std::fs::write(&c2, cfg.to_string()).unwrap();
    let (code, _, err) = run(bin().args(["summary", "--force", "--results"]).arg(&m).arg("--out").arg(&out));
    assert_eq!(code, 0, "{err}");
    // A field only PPO_MW and PPO_CCS read (the row schedule, whose default moved) does not
    // split two seeds of single-objective PPO, but does split two seeds of PPO_MW.
    cfg["row_schedule"] = serde_json::json!("interleaved");
    std::fs::write(&c2, cfg.to_string()).unwrap();
    let (code, _, err) = run(bin().args(["summary", "--force", "--results"]).arg(&m).arg("--out").arg(&out));
    assert_eq!(code, 0, "{err}");
    let mw2 = m.join("humanoid/ppo-mw/config_seed2.json");
    let mw2_text = std::fs::read_to_string(&mw2).unwrap();
    let mut mw: serde_json::Value = serde_json::from_str(&mw2_text).unwrap();
    mw["row_schedule"] = serde_json::json!("interleaved");
    std::fs::write(&mw2, mw.to_string()).unwrap();
    let (code, _, err) = run(bin().args(["summary", "--force", "--results"]).arg(&m).arg("--out").arg(&out));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("ppo-mw") && err.contains("another configuration"), "{err}");
    std::fs::write(&mw2, mw2_text).unwrap();
    // A method whose seeds were trained with different configurations is refused.
    cfg["total_steps"] = serde_json::json!(300000);
    std::fs::write(&c2, cfg.to_string()).unwrap();
    let (code, _, err) = run(bin().args(["summary", "--force", "--results"]).arg(&m).arg("--out").arg(&out));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another configuration"), "{err}");
}

#[test]
fn bench_blob_reports_each_blob_and_refuses_bad_ones() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, s) = (dir.path().join("a.blob"), dir.path().join("b.blob"), dir.path().join("s.blob"));
    assert_eq!(run(bin().args(["export-random", "--seed", "1", "--out"]).arg(&a)).0, 0);
    assert_eq!(run(bin().args(["export-random", "--seed", "2", "--out"]).arg(&b)).0, 0);
    assert_eq!(run(bin().args(["export-random", "--env", "humanoid-standup", "--out"]).arg(&s)).0, 0);
    let (code, out, err) = run(bin()
        .args(["bench-blob", "--observations", "20", "--rounds", "1", "--json", "--blob"])
        .arg(&a)
        .arg("--blob")
        .arg(&b));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = v["blobs"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        assert_eq!(r["weights"], "f32");
        assert!(r["act_ns"].as_f64().unwrap() > 0.0 && r["monitor_ns"].as_f64().unwrap() > 0.0);
        assert!(r["bytes"].as_u64().unwrap() > 500_000);
    }
    // Another env's blob beside the first, a missing file: exit 2 with one line.
    for other in [&s, &dir.path().join("missing.blob")] {
        let (code, _, err) =
            run(bin().args(["bench-blob", "--observations", "5", "--blob"]).arg(&a).arg("--blob").arg(other));
        assert_eq!(code, 2, "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

/// No command replaces an existing file without `--force`, writes into a folder of its own
/// kind, or into a folder that is not there; each refusal is exit 2, one line, before any work,
/// and leaves the file as it was.
#[test]
fn outputs_are_never_replaced_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let blob = d.join("a.blob");
    assert_eq!(run(bin().args(["export-random", "--seed", "1", "--out"]).arg(&blob)).0, 0);
    let first = std::fs::read(&blob).unwrap();
    // Another blob over it: refused, the file unchanged; with --force, replaced.
    let (code, _, err) = run(bin().args(["export-random", "--seed", "2", "--out"]).arg(&blob));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("exists; pass --force"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert_eq!(std::fs::read(&blob).unwrap(), first);
    let (code, _, err) = run(bin().args(["export-random", "--seed", "2", "--force", "--out"]).arg(&blob));
    assert_eq!(code, 0, "{err}");
    assert_ne!(std::fs::read(&blob).unwrap(), first);
    // A folder, or a file in a folder that does not exist: exit 2, not an OS error's exit 1.
    for (out, says) in [(d.to_path_buf(), "is a folder"), (d.join("no/such/x.blob"), "does not exist")] {
        let (code, _, err) = run(bin().args(["export-random", "--out"]).arg(&out));
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(says), "{err}");
    }
    // A device is written through, not replaced: no --force needed.
    assert_eq!(run(bin().args(["export-random", "--out", "/dev/null"])).0, 0);
    // export checks its --out before it reads a run (an int8 export calibrates for minutes).
    let (code, _, err) = run(bin().args(["export", "--run"]).arg(d.join("no-run")).arg("--out").arg(&blob));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("exists; pass --force"), "{err}");

    // keygen: an existing pair is kept unless --force, which makes a new one.
    let keys = d.join("keys");
    assert_eq!(run(bin().args(["keygen", "--out"]).arg(&keys)).0, 0);
    let public = std::fs::read(keys.join("mow.pub")).unwrap();
    let (code, _, err) = run(bin().args(["keygen", "--out"]).arg(&keys));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("already holds a key; pass --force"), "{err}");
    assert_eq!(std::fs::read(keys.join("mow.pub")).unwrap(), public);
    let (code, _, err) = run(bin().args(["keygen", "--force", "--out"]).arg(&keys));
    assert_eq!(code, 0, "{err}");
    assert_ne!(std::fs::read(keys.join("mow.pub")).unwrap(), public);
    let (code, _, err) = run(bin().args(["keygen", "--out"]).arg(&blob));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a file"), "{err}");

    // report: a folder holding an earlier report's files is refused before any run is read
    // (here the run does not even exist); other files in it never count.
    let rep = d.join("report");
    std::fs::create_dir(&rep).unwrap();
    std::fs::write(rep.join("notes.txt"), "mine").unwrap();
    let (code, _, err) = run(bin().args(["report", "--out"]).arg(&rep).arg(d.join("no-run")));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot") || err.contains("no-run"), "the run is read when nothing is in the way: {err}");
    std::fs::write(rep.join("table.md"), "an earlier report").unwrap();
    let (code, _, err) = run(bin().args(["report", "--out"]).arg(&rep).arg(d.join("no-run")));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("already holds table.md") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(rep.join("table.md")).unwrap(), "an earlier report");

    // summary: an existing --out or --markdown is refused before the matrix is read.
    let sum = d.join("summary.json");
    std::fs::write(&sum, "{}").unwrap();
    let (code, _, err) = run(bin().args(["summary", "--results"]).arg(d.join("no-matrix")).arg("--out").arg(&sum));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("exists; pass --force"), "{err}");
    assert_eq!(std::fs::read_to_string(&sum).unwrap(), "{}");
}

/// `train --out` that is a file, or a folder holding a run, is refused before the "training
/// ..." line, with exit 2, and the folder is left as it was.
#[test]
fn train_refuses_a_file_or_a_run_as_out_before_it_starts() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let (code, _, err) = run(bin().args(["train", "--steps", "1024", "--out"]).arg(&file));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a file") && !err.contains("training"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let runf = dir.path().join("run");
    std::fs::create_dir(&runf).unwrap();
    std::fs::write(runf.join("metrics.jsonl"), "{\"update\":1}\n").unwrap();
    let (code, _, err) = run(bin().args(["train", "--steps", "1024", "--out"]).arg(&runf));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("already holds a run") && !err.contains("training"), "{err}");
    assert_eq!(std::fs::read_to_string(runf.join("metrics.jsonl")).unwrap(), "{\"update\":1}\n");
    assert!(!runf.join("config.json").exists());
}

/// `train --print-config`: the configuration a command would train with, nothing written.
fn printed_config(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = run(bin().args(["train", "--print-config"]).args(args));
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn a_preset_sets_every_field_not_given_and_a_given_flag_wins() {
    // The paper's PPO_MW: Algorithm 2's values, on every field the preset changes.
    let paper = printed_config(&["--preset", "paper", "--algo", "ppo-mw"]);
    assert_eq!(
        (&paper["w_beta"], &paper["row_schedule"], &paper["value_units"], &paper["num_steps"]),
        (
            &serde_json::json!(1.0),
            &serde_json::json!("sequential"),
            &serde_json::json!("normalised"),
            &serde_json::json!(2048)
        )
    );
    assert_eq!((&paper["aols_window"], &paper["aols_solver"]), (&serde_json::json!(0), &serde_json::json!("clarabel")));
    // A flag wins over the preset, and only its own field moves.
    let mut flagged =
        printed_config(&["--preset", "paper", "--algo", "ppo-mw", "--w-beta", "0.3", "--num-steps", "64"]);
    assert_eq!((&flagged["w_beta"], &flagged["num_steps"]), (&serde_json::json!(0.3), &serde_json::json!(64)));
    flagged["w_beta"] = paper["w_beta"].clone();
    flagged["num_steps"] = paper["num_steps"].clone();
    assert_eq!(flagged, paper);
    // The default preset: the env's own defaults (Humanoid's shorter updates), the bound for PPO_MW
    // only, and a flag the user gives equal to a default stays given.
    let h = printed_config(&["--algo", "ppo-mw"]);
    let s = printed_config(&["--algo", "ppo-mw", "--env", "humanoid-standup"]);
    assert_eq!((&h["num_steps"], &h["init_log_std"]), (&serde_json::json!(512), &serde_json::json!(-0.5)));
    assert_eq!((&s["num_steps"], &s["num_envs"]), (&serde_json::json!(2048), &serde_json::json!(2)));
    assert_eq!((&h["aols_window"], &h["row_schedule"]), (&serde_json::json!(20), &serde_json::json!("mean")));
    let ppo = printed_config(&["--algo", "ppo"]);
    assert_eq!((&ppo["aols_window"], &ppo["aols_pin_extremes"]), (&serde_json::json!(0), &serde_json::json!(false)));
    assert_eq!(printed_config(&["--objective", "MER", "--no-anneal-lr"])["anneal_lr"], serde_json::json!(false));
    // A bad value is refused by name before anything else (the closed sets are enums).
    for (flag, bad) in [("--row-schedule", "meen"), ("--algo", "ppo-mvw"), ("--activation", "gelu")] {
        let (code, _, err) = run(bin().args(["train", "--print-config", flag, bad]));
        assert_eq!(code, 2, "{flag}: {err}");
        assert!(err.contains(bad), "{flag}: {err}");
    }
    // --out is needed only to train.
    let (code, _, err) = run(bin().args(["train", "--algo", "ppo"]));
    assert_eq!(code, 2);
    assert!(err.contains("--out"), "{err}");
}

#[test]
fn help_shows_each_default_as_the_presets_hold_it() {
    for sub in ["train", "bench-train"] {
        let (code, out, err) = run(bin().args([sub, "--help"]));
        assert_eq!(code, 0, "{err}");
        let flat = out.split_whitespace().collect::<Vec<_>>().join(" ");
        for want in [
            "Steps per env per update [default: 512 on humanoid; 2048 on humanoid-standup, mo-humanoid; --preset paper: 2048]",
            "[default: 20; --preset paper: 0]",
            "[default: 0.2; --preset paper: 1]",
            "[default: 0.99]",
            // An f32 shown as written, not widened (0.0003000000142492354).
            "[default: 0.0003]",
            // ppo-pref's own default, not PPO_MW's.
            "controllers pass the raw weights) [default: standardised]",
        ] {
            assert!(flat.contains(want), "{sub}: {want}\n{out}");
        }
    }
}

#[test]
fn bench_train_continues_from_a_runs_checkpoint_and_leaves_it_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("run");
    let (code, _, err) = run(bin()
        .args([
            "train",
            "--algo",
            "ppo-mw",
            "--steps",
            "512",
            "--num-envs",
            "2",
            "--num-steps",
            "128",
            "--num-minibatches",
            "4",
            "--update-epochs",
            "1",
            "--threads",
            "2",
            "--out",
        ])
        .arg(&run_dir));
    assert_eq!(code, 0, "{err}");
    let before = std::fs::read(run_dir.join("checkpoint.json")).unwrap();
    let (code, out, err) =
        run(bin().args(["bench-train", "--json", "--updates", "2", "--threads", "1", "--from-run"]).arg(&run_dir));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // 2 updates were trained; the warm-up and 2 measured ones follow, of the run's own
    // configuration (PPO_MW, 2 envs x 128 steps), and the replay of their actions, reset as the
    // resumed envs were, ended as many episodes (or the command would have failed).
    assert_eq!((v["from_update"].as_u64(), v["updates"].as_u64()), (Some(2), Some(2)), "{v}");
    assert_eq!((v["algo"].as_str(), v["num_envs"].as_u64(), v["threads"].as_u64()), (Some("ppo-mw"), Some(2), Some(1)));
    assert_eq!(v["env_steps"], 3 * 2 * 128);
    assert!(v["from_run"].as_str().unwrap().ends_with("run"));
    assert!(v["train_over_replay"].as_f64().unwrap().is_finite());
    assert_eq!(std::fs::read(run_dir.join("checkpoint.json")).unwrap(), before, "the checkpoint is only read");
    // bench-train's own length: --steps and --checkpoint-every are refused.
    for flag in [["--steps", "1000"], ["--checkpoint-every", "2"]] {
        let (code, _, err) = run(bin().arg("bench-train").args(flag));
        assert_eq!(code, 2, "{flag:?}: {err}");
        assert!(err.contains("--updates"), "{err}");
    }
    // A flag it would ignore is refused; so is a folder that holds no run.
    let (code, _, err) = run(bin().args(["bench-train", "--num-steps", "64", "--from-run"]).arg(&run_dir));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("only --threads"), "{err}");
    let (code, _, err) = run(bin().args(["bench-train", "--from-run"]).arg(dir.path()));
    assert_eq!(code, 2, "{err}");
}

/// `train --print-config --same-as FILE`: exit 1 naming each field in which FILE's
/// configuration differs, read as the trainer reads config.json; `--same-method-as` leaves the
/// seed out. The matrix runner's resume and label checks.
#[test]
fn same_as_names_each_differing_field_as_the_trainer_reads_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["--algo", "ppo-mw", "--seed", "3", "--threads", "1"];
    let mine = printed_config(&args);
    let check = |flag: &str, file: &serde_json::Value| {
        let path = dir.path().join("config.json");
        std::fs::write(&path, serde_json::to_string_pretty(file).unwrap()).unwrap();
        let (code, out, err) = run(bin().args(["train", "--print-config"]).args(args).arg(flag).arg(&path));
        (code, out, err)
    };
    // The same configuration, another thread count: the same.
    let mut file = mine.clone();
    file["threads"] = serde_json::json!(2);
    let (code, out, err) = check("--same-as", &file);
    assert_eq!(code, 0, "{err}");
    assert_eq!(serde_json::from_str::<serde_json::Value>(&out).unwrap(), mine);
    // A file from before `pref_mix` and `pref_anchors` existed reads them as their documented
    // values, which are today's defaults: the same configuration.
    let mut legacy = mine.clone();
    legacy.as_object_mut().unwrap().remove("pref_mix");
    legacy.as_object_mut().unwrap().remove("pref_anchors");
    assert_eq!(check("--same-as", &legacy).0, 0);
    // Another seed and another beta: both named by --same-as, only beta by --same-method-as;
    // nothing is printed.
    file["seed"] = serde_json::json!(4);
    file["w_beta"] = serde_json::json!(0.5);
    let (code, out, err) = check("--same-as", &file);
    assert_eq!(code, 1, "{err}");
    assert!(out.is_empty(), "{out}");
    assert!(err.contains("seed: 3 vs 4") && err.contains("w_beta: 0.2 vs 0.5"), "{err}");
    let (code, _, err) = check("--same-method-as", &file);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("w_beta") && !err.contains("seed"), "{err}");
    // A file whose solver field predates the solver (read as clarabel) differs from today's
    // default (simplex): the mistake two cells of the matrix once made.
    let mut old = mine.clone();
    for k in ["aols_solver", "aols_pin_extremes"] {
        old.as_object_mut().unwrap().remove(k);
    }
    let (code, _, err) = check("--same-method-as", &old);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("aols_solver: \"simplex\" vs \"clarabel\""), "{err}");
    // A field single-objective PPO never reads does not split two PPO runs.
    let ppo = ["--algo", "ppo", "--seed", "3"];
    let mut p = printed_config(&ppo);
    p["w_beta"] = serde_json::json!(0.9);
    let path = dir.path().join("ppo.json");
    std::fs::write(&path, p.to_string()).unwrap();
    let (code, _, err) = run(bin().args(["train", "--print-config"]).args(ppo).arg("--same-as").arg(&path));
    assert_eq!(code, 0, "{err}");
    // Bad input: a missing file, a file that is not JSON (exit 2), the flag without --print-config.
    let (code, _, err) = run(bin().args(["train", "--print-config", "--same-as", "/nonexistent/config.json"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/nonexistent/config.json"), "{err}");
    std::fs::write(&path, "{not json").unwrap();
    let (code, _, err) = run(bin().args(["train", "--print-config", "--same-as"]).arg(&path));
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = run(bin().args(["train", "--out", "x", "--same-as"]).arg(&path));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--print-config"), "{err}");
}

/// docs/results/matrix/jobs.txt is the record of how each committed cell was trained: every
/// line, run today, trains exactly the configuration committed for its seed and the one of
/// every other seed of its label. A default that moves fails here until the lines that relied
/// on the old value spell it out.
#[test]
fn every_matrix_job_line_trains_its_committed_configuration() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let jobs = std::fs::read_to_string(root.join("docs/results/matrix/jobs.txt")).unwrap();
    let mut checked = 0;
    for line in jobs.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')) {
        let words: Vec<&str> = line.split_whitespace().collect();
        let (env, label, seed) = (words[0], words[1], words[2]);
        let dir = root.join("docs/results/matrix").join(env).join(label);
        let mut cmd = bin();
        cmd.args(["train", "--env", env, "--seed", seed]).args(&words[3..]).args(["--threads", "1", "--print-config"]);
        let mut any = false;
        for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let name = entry.file_name().into_string().unwrap();
            let Some(s) = name.strip_prefix("config_seed").and_then(|n| n.strip_suffix(".json")) else { continue };
            cmd.arg(if s == seed { "--same-as" } else { "--same-method-as" }).arg(entry.path());
            any = true;
        }
        if !any {
            continue; // a line not trained yet, with no other seed committed
        }
        let (code, _, err) = run(&mut cmd);
        assert_eq!(code, 0, "jobs.txt line `{line}`: {err}");
        checked += 1;
    }
    assert!(checked > 100, "only {checked} job lines have committed cells");
}

#[test]
fn pick_names_the_best_member_of_each_kind_of_front_and_eval_writes_a_front() {
    let dir = tempfile::tempdir().unwrap();
    // A pareto input with member names: w = (0.2, 0.8) prefers (1, 4) (3.4) over (4, 1) (1.6).
    let p = dir.path().join("front.json");
    std::fs::write(
        &p,
        r#"{"points": [[4, 1], [1, 4], [2, 2]], "reference": [0, 0], "members": ["fast", "frugal", "mid"]}"#,
    )
    .unwrap();
    let (code, out, err) = run(bin().args(["pick", "--json", "--weights", "0.2,0.8", "--front"]).arg(&p));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!((v["index"].as_u64(), v["member"].as_str()), (Some(1), Some("frugal")));
    assert!(
        (v["utility"].as_f64().unwrap() - 3.4).abs() < 1e-12 && (v["margin"].as_f64().unwrap() - 1.4).abs() < 1e-12
    );
    // A random preference-conditioned blob evaluated at three preferences: pick returns one of
    // them as the preference to set, and its utility is the best of the three.
    let blob = dir.path().join("pref.blob");
    let (code, _, err) = run(bin()
        .args(["export-random", "--env", "mo-hopper", "--seed", "3", "--preference-conditioned", "--out"])
        .arg(&blob));
    assert_eq!(code, 0, "{err}");
    let prefs = dir.path().join("prefs.json");
    std::fs::write(&prefs, r#"{"weights": [[1, 0, 0], [0, 1, 0], [0.2, 0.3, 0.5]]}"#).unwrap();
    let (code, out, err) =
        run(bin().args(["eval", "--episodes", "2", "--json", "--preferences"]).arg(&prefs).arg("--blob").arg(&blob));
    assert_eq!(code, 0, "{err}");
    let front: serde_json::Value = serde_json::from_str(&out).unwrap();
    let entries = front["front"].as_array().unwrap();
    assert_eq!(entries.len(), 3);
    assert_eq!(entries[2]["preference"], serde_json::json!([0.2, 0.3, 0.5]));
    assert!(entries.iter().all(|e| e["discounted"]["gamma"] == 0.99 && e["objectives"]["height"]["mean"].is_number()));
    let ff = dir.path().join("eval_front.json");
    std::fs::write(&ff, &out).unwrap();
    let (code, out, err) = run(bin().args(["pick", "--json", "--weights", "0,0,1", "--front"]).arg(&ff));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let i = v["index"].as_u64().unwrap() as usize;
    let energy = |k: usize| entries[k]["objectives"]["energy"]["mean"].as_f64().unwrap();
    assert!((0..3).all(|k| energy(i) >= energy(k)), "{v}");
    assert_eq!(v["preference"], entries[i]["preference"]);
    // Wrong lengths and bad files: exit 2, one line naming the file.
    let (code, _, err) = run(bin().args(["pick", "--weights", "1,0", "--front"]).arg(&ff));
    assert_eq!(code, 2);
    assert!(err.contains("eval_front.json") && err.contains("2 entries"), "{err}");
    let (code, _, err) = run(bin().args(["pick", "--weights", "1,0,0", "--front"]).arg(&blob));
    assert_eq!(code, 2);
    assert!(err.contains("no evaluated vectors"), "{err}");
    std::fs::write(&prefs, "[[1, -1, 0]]").unwrap();
    let (code, _, err) = run(bin().args(["eval", "--preferences"]).arg(&prefs).arg("--blob").arg(&blob));
    assert_eq!(code, 2);
    assert!(err.contains("negative"), "{err}");
}

#[test]
fn a_bad_tolerance_and_a_format_version_for_a_conditioned_run_exit_2() {
    for t in ["nan", "-1", "inf"] {
        let (code, _, err) =
            run(bin().args(["replay", "--tolerance", t, "--fixture"]).arg(fixture("humanoid_v5.json")));
        assert_eq!(code, 2, "--tolerance {t}: {err}");
        assert!(err.contains("--tolerance"), "{err}");
    }
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("pref");
    train_mo_hopper("ppo-pref", 2048, &run_dir);
    // Seventeen runs: more than a set holds (16), refused before any is read.
    let out = dir.path().join("set.blob");
    let mut export = bin();
    export.arg("export");
    for _ in 0..17 {
        export.arg("--run").arg(&run_dir);
    }
    let (code, _, err) = run(export.arg("--out").arg(&out));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("at most 16") && !out.exists(), "{err}");
    for v in ["1", "2"] {
        let out = dir.path().join(format!("v{v}.blob"));
        let (code, _, err) =
            run(bin().args(["export", "--format-version", v, "--run"]).arg(&run_dir).arg("--out").arg(&out));
        assert_eq!(code, 2, "--format-version {v}: {err}");
        assert!(err.contains("format version 3") && !out.exists(), "{err}");
    }
}

#[test]
fn summary_refuses_one_file_for_two_outputs_and_an_output_onto_its_input() {
    let dir = tempfile::tempdir().unwrap();
    let same = dir.path().join("s.json");
    let (code, _, err) = run(bin().args(["summary", "--out"]).arg(&same).arg("--markdown").arg(&same));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("give two files") && !same.exists(), "{err}");
    let results = dir.path().join("m");
    std::fs::create_dir_all(&results).unwrap();
    std::fs::write(results.join("reference.json"), "{}").unwrap();
    let (code, _, err) = run(bin()
        .args(["summary", "--force", "--results"])
        .arg(&results)
        .arg("--out")
        .arg(results.join("reference.json")));
    assert_eq!(code, 2, "{err}");
    assert_eq!(std::fs::read_to_string(results.join("reference.json")).unwrap(), "{}");
}

/// summary counts what is there: one committed method copied in, then a stray eval file, a
/// second spelling of a seed, an evaluation too large for a hypervolume, and an empty folder,
/// each refused with exit 2 naming the file, and no output written.
#[test]
fn summary_refuses_stray_duplicate_and_overflowing_evaluations_and_an_empty_folder() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("docs/results/matrix");
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("m");
    let method = results.join("humanoid/ppo-mw");
    std::fs::create_dir_all(&method).unwrap();
    std::fs::copy(root.join("reference.json"), results.join("reference.json")).unwrap();
    for s in 1..=3 {
        for f in [format!("config_seed{s}.json"), format!("eval_seed{s}.json"), format!("metrics_seed{s}.jsonl")] {
            std::fs::copy(root.join("humanoid/ppo-mw").join(&f), method.join(&f)).unwrap();
        }
    }
    let out = dir.path().join("summary.json");
    let summary = || run(bin().args(["summary", "--force", "--results"]).arg(&results).arg("--out").arg(&out));
    let (code, _, err) = summary();
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["humanoid"]["methods"]["ppo-mw"]["seeds"], serde_json::json!([1, 2, 3]), "{v}");
    std::fs::remove_file(&out).unwrap();
    let eval1 = std::fs::read_to_string(method.join("eval_seed1.json")).unwrap();
    for (name, body, says) in [
        ("eval_seed1.json.bak", eval1.clone(), "not a seed's evaluation"),
        ("eval_seed01.json", eval1.clone(), "not a seed's evaluation"),
        ("eval_seed3.json", eval1.replacen("\"mean\":", "\"mean\":1e308,\"was\":", 1), "above the 1e15"),
    ] {
        let path = method.join(name);
        let old = std::fs::read_to_string(&path).ok();
        std::fs::write(&path, &body).unwrap();
        let (code, _, err) = summary();
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(name) && err.contains(says) && !out.exists(), "{name}: {err}");
        match old {
            Some(o) => std::fs::write(&path, o).unwrap(),
            None => std::fs::remove_file(&path).unwrap(),
        }
    }
    std::fs::remove_dir_all(results.join("humanoid")).unwrap();
    let (code, _, err) = summary();
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no evaluated method") && !out.exists(), "{err}");
}

#[test]
fn a_checkpoint_whose_shapes_disagree_with_its_configuration_is_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good");
    train_mo_hopper("ppo-mw", 4096, &good);
    let text = std::fs::read_to_string(good.join("checkpoint.json")).unwrap();
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let edits: Vec<(&str, Edit)> = vec![
        ("actor.params", Box::new(|v| drop(v["actor"]["params"].as_array_mut().unwrap().pop()))),
        ("critics", Box::new(|v| drop(v["critics"].as_array_mut().unwrap().pop()))),
        ("obs_rms.mean", Box::new(|v| v["obs_rms"]["mean"].as_array_mut().unwrap().push(0.0.into()))),
        ("ret_rms", Box::new(|v| drop(v["ret_rms"].as_array_mut().unwrap().pop()))),
        ("actor_opt.m", Box::new(|v| drop(v["actor_opt"]["m"].as_array_mut().unwrap().pop()))),
        ("action_low", Box::new(|v| v["action_low"][0] = 5.0.into())),
        ("w", Box::new(|v| v["w"][0] = 7.0.into())),
        ("update", Box::new(|v| v["update"] = 999.into())),
        ("actor.shape", Box::new(|v| v["actor"]["shape"][1] = 32.into())),
        ("aols", Box::new(|v| v["aols"]["values"].as_array_mut().unwrap().push(serde_json::json!([1.0])))),
    ];
    for (field, edit) in edits {
        let bad = dir.path().join(format!("bad-{field}"));
        std::fs::create_dir_all(&bad).unwrap();
        for f in ["config.json", "metrics.jsonl"] {
            std::fs::copy(good.join(f), bad.join(f)).unwrap();
        }
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        edit(&mut v);
        std::fs::write(bad.join("checkpoint.json"), v.to_string()).unwrap();
        let before = std::fs::read(bad.join("checkpoint.json")).unwrap();
        let blob = dir.path().join(format!("{field}.blob"));
        for args in [vec!["resume", "--run"], vec!["export", "--out", blob.to_str().unwrap(), "--run"]] {
            let (code, _, err) = run(bin().args(&args).arg(&bad));
            assert_eq!(code, 2, "{field} {args:?}: {err}");
            let name = field.split('.').next().unwrap();
            assert!(err.contains(name) && !err.contains("panicked"), "{field} {args:?}: {err}");
        }
        assert_eq!(std::fs::read(bad.join("checkpoint.json")).unwrap(), before, "{field}: the checkpoint was changed");
        assert!(!blob.exists());
    }
}

#[test]
fn no_planted_link_redirects_a_write() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    for r in ["a", "b"] {
        let (code, _, err) =
            run(bin().args(["train", "--env", "hopper", "--steps", "2048", "--threads", "1", "--out"]).arg(d(r)));
        assert_eq!(code, 0, "{err}");
    }
    let checkpoint = std::fs::read(d("b/checkpoint.json")).unwrap();
    let config = std::fs::read(d("b/config.json")).unwrap();
    // The temporary file's old fixed name, planted as a link onto another run's checkpoint.
    std::os::unix::fs::symlink(d("b/checkpoint.json"), d("o.blob.tmp")).unwrap();
    let (code, _, err) = run(bin().args(["export", "--run"]).arg(d("a")).arg("--out").arg(d("o.blob")));
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(d("b/checkpoint.json")).unwrap(), checkpoint);
    // --force onto a link: the link is replaced by the blob, its target left alone.
    std::os::unix::fs::symlink(d("b/checkpoint.json"), d("p.blob")).unwrap();
    std::fs::write(d("q.txt"), "keep").unwrap();
    std::os::unix::fs::symlink(d("q.txt"), d("q.blob")).unwrap();
    for out in ["p.blob", "q.blob"] {
        let _ = run(bin().args(["export", "--force", "--run"]).arg(d("a")).arg("--out").arg(d(out)));
    }
    assert_eq!(std::fs::read(d("b/checkpoint.json")).unwrap(), checkpoint);
    assert_eq!(std::fs::read(d("b/config.json")).unwrap(), config);
    assert_eq!(std::fs::read_to_string(d("q.txt")).unwrap(), "keep");
    assert!(!std::fs::symlink_metadata(d("q.blob")).unwrap().file_type().is_symlink());
    // report --force: its table and figures replace links planted at their names.
    let rep = d("report");
    std::fs::create_dir_all(&rep).unwrap();
    std::os::unix::fs::symlink(d("b/config.json"), rep.join("table.md")).unwrap();
    std::os::unix::fs::symlink(d("b/checkpoint.json"), rep.join("radar.png")).unwrap();
    let (code, _, err) = run(bin().args(["report", "--force", "--episodes", "1", "--out"]).arg(&rep).arg(d("a")));
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(d("b/config.json")).unwrap(), config);
    assert_eq!(std::fs::read(d("b/checkpoint.json")).unwrap(), checkpoint);
    assert!(std::fs::read_to_string(rep.join("table.md")).unwrap().contains("evaluated objectives"));
    // A lock planted as a link onto another run's checkpoint: refused, the checkpoint intact.
    std::fs::remove_file(d("a/.lock")).ok();
    std::os::unix::fs::symlink(d("b/checkpoint.json"), d("a/.lock")).unwrap();
    let (code, _, err) = run(bin().args(["resume", "--run"]).arg(d("a")));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("symbolic link"), "{err}");
    assert_eq!(std::fs::read(d("b/checkpoint.json")).unwrap(), checkpoint);
}

/// A device, a FIFO or a folder given as any input file is refused before a byte is read (a
/// `/dev/zero` would never end), exit 2 naming it.
#[test]
fn devices_given_as_input_files_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let cases: Vec<Vec<&str>> = vec![
        vec!["pareto", "--input", "/dev/zero"],
        vec!["ccs", "--input", "/dev/zero"],
        vec!["replay", "--fixture", "/dev/zero"],
        vec!["sweep", "--plan", "/dev/zero", "--out", out.to_str().unwrap()],
        vec!["train", "--print-config", "--same-as", "/dev/zero"],
        vec!["pick", "--weights", "1,0", "--front", "/dev/zero"],
        vec!["eval", "--blob", "/dev/zero"],
        vec!["inspect", "/"],
    ];
    for args in cases {
        let (code, _, err) = run(bin().args(&args));
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("not a regular file"), "{args:?}: {err}");
    }
    assert!(!out.exists());
}

/// keygen into a folder that cannot be written is a failed run (exit 1), not bad input; a key
/// already there without --force is bad input (exit 2).
#[test]
fn keygen_exits_1_on_an_unwritable_folder_and_2_on_an_existing_key() {
    let (code, _, err) = run(bin().args(["keygen", "--out", "/sys/mow-keys"]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("/sys/mow-keys"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = run(bin().args(["keygen", "--out"]).arg(dir.path()));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(bin().args(["keygen", "--out"]).arg(dir.path()));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("already holds a key"), "{err}");
}

/// A fixture whose action, observation or step list does not fit its env is malformed (exit 2
/// naming the step), not a deviation (exit 1) nor a pass.
#[test]
fn a_fixture_with_a_short_action_a_short_observation_or_no_steps_exits_2() {
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("hopper_v5.json")).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "short action",
            Box::new(|v| v["steps"][3]["action"].as_array_mut().unwrap().truncate(1)),
            "the action has 1 values",
        ),
        (
            "long action",
            Box::new(|v| v["steps"][3]["action"].as_array_mut().unwrap().push(0.1.into())),
            "the action has 4 values",
        ),
        (
            "short obs",
            Box::new(|v| v["steps"][3]["obs"].as_array_mut().unwrap().truncate(2)),
            "obs has 2 values where the env gives 11",
        ),
        ("no steps", Box::new(|v| v["steps"] = serde_json::json!([])), "no steps"),
    ];
    for (what, edit, says) in cases {
        let mut v = good.clone();
        edit(&mut v);
        let p = dir.path().join("f.json");
        std::fs::write(&p, v.to_string()).unwrap();
        let (code, out, err) = run(bin().args(["replay", "--fixture"]).arg(&p));
        assert_eq!(code, 2, "{what}: {out}{err}");
        assert!(err.contains(says) && !out.contains("PASS"), "{what}: {err}");
    }
}

/// An output name of 255 bytes is written (its temporary's name is cut to fit); one of 256 is
/// refused as bad input before any work.
#[test]
fn output_names_up_to_255_bytes_are_written_and_longer_ones_refused() {
    let dir = tempfile::tempdir().unwrap();
    let ok = dir.path().join(format!("{}.blob", "\u{e9}".repeat(125)));
    let (code, _, err) = run(bin().args(["export-random", "--env", "hopper", "--out"]).arg(&ok));
    assert_eq!(code, 0, "{err}");
    assert!(ok.is_file());
    let long = dir.path().join(format!("{}.blob", "a".repeat(251)));
    let (code, _, err) = run(bin().args(["export-random", "--env", "hopper", "--out"]).arg(&long));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("256 bytes, more than the 255"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "only the first blob, no temporary");
}

/// SIGINT stops a training after the update in flight, with its checkpoint written, exit 130
/// and the resume command; resume then finishes the run. A write past `ulimit -f` (SIGXFSZ) is
/// an error of the write, exit 1, and a train that fails before its first checkpoint leaves no
/// folder behind.
#[test]
fn sigint_saves_and_says_how_to_resume_and_a_file_size_limit_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("r");
    let child = bin()
        .args(["train", "--env", "hopper", "--steps", "409600", "--num-envs", "2", "--num-steps", "512"])
        .args(["--threads", "1", "--checkpoint-every", "1000", "--out"])
        .arg(&run_dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let lines = |p: &std::path::Path| std::fs::read_to_string(p).map(|t| t.lines().count()).unwrap_or(0);
    let t0 = std::time::Instant::now();
    while lines(&run_dir.join("metrics.jsonl")) < 2 {
        assert!(t0.elapsed().as_secs() < 120, "no update in two minutes");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // SAFETY: a signal to our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("stopped by SIGINT after update") && err.contains("mow-train resume --run"), "{err}");
    let ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("checkpoint.json")).unwrap()).unwrap();
    let at = ck["update"].as_u64().unwrap() as usize;
    assert!((2..400).contains(&at), "{at}");
    assert_eq!(lines(&run_dir.join("metrics.jsonl")), at, "the metrics end where the checkpoint is");
    assert!(err.contains(&format!("after update {at} of 400")), "{err}");
    // A file size limit below the first checkpoint: exit 1 naming the file, no folder left.
    let small = dir.path().join("small");
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "ulimit -f 40; exec {} train --env hopper --steps 4096 --num-envs 2 --num-steps 512 --threads 1 --out {}",
            env!("CARGO_BIN_EXE_mow-train"),
            small.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("File too large"), "{err}");
    assert!(!small.exists(), "a failed train left {}", small.display());
}

/// eval of a preference-conditioned run reports the preference it acted on, and a run of 2,048
/// steps says it does not yet follow its preference (docs/TRAINING.md measures it).
#[test]
fn eval_reports_the_preference_and_whether_a_short_run_follows_it() {
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("pref");
    train_mo_hopper("ppo-pref", 2048, &run_dir);
    let (code, out, err) =
        run(bin().args(["eval", "--episodes", "2", "--threads", "1", "--json", "--run"]).arg(&run_dir));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let third = 1.0f32 / 3.0;
    assert_eq!(v["preference"], serde_json::json!([third, third, third]), "{v}");
    let r = &v["pref_response"];
    assert_eq!(r["follows"], false, "{r}");
    for name in ["velocity", "height", "energy"] {
        let o = &r["objectives"][name];
        assert!(o["own_corner"].is_number() && o["best_other_corner"].is_number(), "{r}");
    }
    let (code, out, _) = run(bin()
        .args(["eval", "--episodes", "2", "--threads", "1", "--preference", "0.2,0.3,0.5", "--run"])
        .arg(&run_dir));
    assert_eq!(code, 0);
    assert!(out.contains("preference: [0.2, 0.3, 0.5] (velocity, height, energy)"), "{out}");
    assert!(out.contains("it does not yet follow its preference (train longer)"), "{out}");
}
