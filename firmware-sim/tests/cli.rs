//! `firmware-sim run` as a user calls it: the report's JSON keys, and clean refusals.

use std::process::{Command, Output};

fn run(args: &[&str], blob: &std::path::Path) -> (i32, String, String) {
    let Output { status, stdout, stderr } = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
        .arg("run")
        .arg("--blob")
        .arg(blob)
        .args(args)
        .output()
        .unwrap();
    (status.code().unwrap_or(-1), String::from_utf8(stdout).unwrap(), String::from_utf8(stderr).unwrap())
}

fn mow_train() -> std::path::PathBuf {
    // The sibling binary of this package's binary, built by the same cargo invocation.
    let me = std::path::PathBuf::from(env!("CARGO_BIN_EXE_firmware-sim"));
    me.with_file_name("mow-train")
}

#[test]
fn report_has_the_documented_shape_and_bad_blobs_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let blob = dir.path().join("p.blob");
    let mt = mow_train();
    if !mt.exists() {
        // `cargo test -p firmware-sim` alone does not build mow-train's binary.
        let st = Command::new(std::env::var("CARGO").unwrap_or("cargo".into()))
            .args(["build", "--release", "-p", "mow-train", "--bin", "mow-train"])
            .status()
            .unwrap();
        assert!(st.success());
    }
    let st = Command::new(&mt).args(["export-random", "--seed", "4", "--out"]).arg(&blob).output().unwrap();
    assert!(st.status.success());
    let (code, out, err) = run(&["--episodes", "2", "--json"], &blob);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["env"], "humanoid");
    assert_eq!(v["episodes"], 2);
    for name in ["mel", "mer", "lvel", "qctrl", "qim"] {
        assert!(v["objectives"][name]["mean"].is_number(), "{name}");
        assert!(v["monitor"][name]["mean"].is_number(), "{name}");
    }
    for k in ["p50_ns", "p99_ns", "max_ns", "budget_ns", "deadline_misses"] {
        assert!(v["timing"][k].is_u64(), "{k}");
    }
    assert_eq!(v["saturation_counts"].as_array().unwrap().len(), 17);
    assert!(v["rejected_inputs"].is_u64());

    let good = std::fs::read(&blob).unwrap();
    for (name, bytes) in [
        ("corrupt", {
            let mut b = good.clone();
            b[5000] ^= 1;
            b
        }),
        ("truncated", good[..1000].to_vec()),
        ("version", {
            let mut b = good.clone();
            b[4] = 7;
            b
        }),
    ] {
        let p = dir.path().join(format!("{name}.blob"));
        std::fs::write(&p, bytes).unwrap();
        let (code, _, err) = run(&["--episodes", "1"], &p);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains("refused at boot"), "{name}: {err}");
    }
    // A blob of another env's objectives than the plant's.
    let mo = dir.path().join("mo.blob");
    assert!(
        Command::new(&mt).args(["export-random", "--env", "mo-humanoid", "--out"]).arg(&mo).status().unwrap().success()
    );
    let (code, _, err) = run(&["--env", "humanoid"], &mo);
    assert_eq!(code, 2);
    assert!(err.contains("objectives"), "{err}");
    let (code, _, _) = run(&["--dropout", "1.5"], &blob);
    assert_eq!(code, 2);
}
