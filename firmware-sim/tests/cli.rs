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
    assert!(err.contains("trained on 'mo-humanoid-v5'") && err.contains("another robot"), "{err}");
    // A blob for another robot with this robot's sizes: its env id, or one objective's name,
    // changed in place (CRC resealed), is refused naming the mismatch; without --env the blob's
    // own env is the plant.
    let good = std::fs::read(&blob).unwrap();
    let patched = |from: &[u8], to: &[u8]| {
        let mut b = good.clone();
        let at = b.windows(from.len()).position(|w| w == from).expect("the text is in the blob");
        b[at..at + to.len()].copy_from_slice(to);
        let crc = mow_core::blob::crc32(&b[16..]);
        b[12..16].copy_from_slice(&crc.to_le_bytes());
        let p = dir.path().join(format!("{}.blob", String::from_utf8_lossy(to)));
        std::fs::write(&p, b).unwrap();
        p
    };
    let walker = patched(b"Humanoid-v5", b"Pendulum-v5");
    let (code, _, err) = run(&["--env", "humanoid", "--episodes", "1"], &walker);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("trained on 'Pendulum-v5'"), "{err}");
    let (code, _, err) = run(&["--episodes", "1"], &walker);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pass --env"), "{err}");
    let renamed = patched(b"qctrl", b"qcost");
    let (code, _, err) = run(&["--env", "humanoid", "--episodes", "1"], &renamed);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("objectives are [mel, mer, lvel, qcost, qim] where Humanoid-v5 has [mel, mer, lvel, qctrl, qim]"),
        "{err}"
    );
    // An objective named twice (mer renamed mel) is refused too.
    let doubled = patched(b"mer", b"mel");
    let (code, _, err) = run(&["--env", "humanoid", "--episodes", "1"], &doubled);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("[mel, mel, lvel, qctrl, qim]") && err.contains("another robot"), "{err}");
    let (code, out, err) = run(&["--episodes", "1", "--json"], &blob);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\"env\":\"humanoid\""), "the env inferred from the blob: {out}");
    let (code, _, _) = run(&["--dropout", "1.5"], &blob);
    assert_eq!(code, 2);
    // Fault magnitudes are bounded where they are parsed (these once panicked or hung).
    for bad in [
        &["--sensor-noise", "inf"][..],
        &["--sensor-noise", "1e300"],
        &["--actuator-gain", "inf"],
        &["--actuator-saturation", "nan"],
        &["--compute-delay-us", "18446744073709551615"],
    ] {
        let (code, _, err) = run(bad, &blob);
        assert_eq!(code, 2, "{bad:?}: {err}");
        assert!(err.starts_with("error: invalid value") && !err.contains("panicked"), "{bad:?}: {err}");
    }
}

#[test]
fn signed_blobs_boot_and_unsigned_altered_or_foreign_ones_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mt = mow_train();
    assert!(mt.exists(), "mow-train is built beside firmware-sim by the workspace test");
    let mt_run = |args: &[&str]| {
        let o = Command::new(&mt).args(args).output().unwrap();
        (o.status.code().unwrap_or(-1), String::from_utf8(o.stdout).unwrap(), String::from_utf8(o.stderr).unwrap())
    };
    let d = |name: &str| dir.path().join(name).display().to_string();
    let (code, out, err) = mt_run(&["keygen", "--out", &d("k")]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("fingerprint"), "{out}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(dir.path().join("k/mow.key")).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600, "the secret key is private");
    }
    let (code, _, err) = mt_run(&["keygen", "--out", &d("k")]);
    assert_eq!(code, 2, "keygen never overwrites a key: {err}");
    assert_eq!(mt_run(&["keygen", "--out", &d("other")]).0, 0);

    let (signed, unsigned, foreign) = (d("signed.blob"), d("unsigned.blob"), d("foreign.blob"));
    assert_eq!(mt_run(&["export-random", "--seed", "3", "--sign", &d("k/mow.key"), "--out", &signed]).0, 0);
    assert_eq!(mt_run(&["export-random", "--seed", "3", "--out", &unsigned]).0, 0);
    assert_eq!(mt_run(&["export-random", "--seed", "3", "--sign", &d("other/mow.key"), "--out", &foreign]).0, 0);
    let pubkey = d("k/mow.pub");

    // inspect shows the signer and verifies with --public-key.
    let (code, out, err) = mt_run(&["inspect", &signed]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("signer key fingerprint") && out.contains("not verified"), "{out}");
    let (code, out, _) = mt_run(&["inspect", &signed, "--public-key", &pubkey]);
    assert_eq!(code, 0);
    assert!(out.contains("verified"), "{out}");
    let (code, js, _) = mt_run(&["inspect", &signed, "--json", "--public-key", &pubkey]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&js).unwrap();
    assert_eq!((v["signature"]["signed"].clone(), v["signature"]["verified"].clone()), (true.into(), true.into()));

    // Booted with the key: the signed blob runs, and as its unsigned twin does.
    let (code, a, err) = run(&["--episodes", "1", "--json", "--public-key", &pubkey], std::path::Path::new(&signed));
    assert_eq!(code, 0, "{err}");
    let (_, b, _) = run(&["--episodes", "1", "--json"], std::path::Path::new(&unsigned));
    let (a, b): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&a).unwrap(), serde_json::from_str(&b).unwrap());
    assert_eq!(a["objectives"], b["objectives"]);

    // Altered after signing, with the CRC recomputed so that only the signature can tell.
    let mut t = std::fs::read(&signed).unwrap();
    let n = u32::from_le_bytes(t[8..12].try_into().unwrap()) as usize;
    t[16 + n / 2] ^= 0x04;
    let crc = mow_core::blob::crc32(&t[16..16 + n]);
    t[12..16].copy_from_slice(&crc.to_le_bytes());
    let tampered = d("tampered.blob");
    std::fs::write(&tampered, &t).unwrap();
    assert_eq!(
        run(&["--episodes", "1"], std::path::Path::new(&tampered)).0,
        0,
        "without a key the CRC-valid blob boots"
    );

    for (blob, why) in [(&unsigned, "not signed"), (&tampered, "changed after signing"), (&foreign, "another key")] {
        let (code, _, err) = run(&["--episodes", "1", "--public-key", &pubkey], std::path::Path::new(blob));
        assert_eq!(code, 2, "{blob}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(err.contains(why), "{blob}: {err}");
        let (code, _, err) = mt_run(&["inspect", blob, "--public-key", &pubkey]);
        assert_eq!(code, 2, "inspect {blob}: {err}");
        assert!(err.contains(why), "inspect {blob}: {err}");
    }
}

#[test]
fn preferences_select_and_switch_policies_of_a_set() {
    let dir = tempfile::tempdir().unwrap();
    let mt = mow_train();
    assert!(mt.exists(), "mow-train is built beside firmware-sim by the workspace test");
    let d = |name: &str| dir.path().join(name).display().to_string();
    // Two tiny real trainings, exported as one set (each policy evaluated on 1 episode).
    for (name, seed) in [("a", "1"), ("b", "2")] {
        let o = Command::new(&mt)
            .args(["train", "--env", "humanoid", "--steps", "256", "--num-envs", "2", "--num-steps", "128"])
            .args(["--num-minibatches", "2", "--update-epochs", "1", "--threads", "2", "--seed", seed, "--out"])
            .arg(d(name))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let set = d("set.blob");
    let o = Command::new(&mt)
        .args(["export", "--eval-episodes", "1", "--run", &d("a"), "--run", &d("b"), "--out", &set])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let blob = std::path::Path::new(&set);
    let (code, out, err) = run(&["--episodes", "1", "--ticks", "30", "--json", "--preference-at", "5:0,1,0,0,0"], blob);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!((v["policy_count"].as_u64(), v["policy"].as_u64()), (Some(2), Some(0)));
    let sw = &v["policy_switches"][0];
    assert_eq!(sw["tick"], 5);
    assert!(sw["policy"].as_u64().unwrap() < 2);
    assert!(sw["ns"].as_u64().unwrap() > 0);
    assert_eq!(sw["preference"].as_array().unwrap().len(), 5);
    // Bad preferences: exit 2, one line.
    for args in [
        &["--preference", "1,0"][..],
        &["--preference", "1,x,0,0,0"][..],
        &["--preference-at", "5"][..],
        &["--preference-at", "t:1,0,0,0,0"][..],
        &["--preference-at", "3:1,0,0"][..],
    ] {
        let (code, _, err) = run(&[&["--episodes", "1"][..], args].concat(), blob);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.starts_with("error: ") && err.contains("preference"), "{err}");
    }
    // A set whose second member is of another robot (its env id changed in place, CRC resealed)
    // is refused before it boots, though the first member is this robot's: `--preference` could
    // select the other.
    let mut bytes = std::fs::read(blob).unwrap();
    let id = b"Humanoid-v5";
    let at: Vec<usize> = (0..bytes.len() - id.len()).filter(|&i| &bytes[i..i + id.len()] == id).collect();
    assert!(at.len() >= 2, "each member names its robot");
    bytes[at[at.len() - 1]..at[at.len() - 1] + id.len()].copy_from_slice(b"Pendulum-v5");
    let crc = mow_core::blob::crc32(&bytes[16..]);
    bytes[12..16].copy_from_slice(&crc.to_le_bytes());
    let mixed = dir.path().join("mixed.blob");
    std::fs::write(&mixed, &bytes).unwrap();
    let (code, _, err) = run(&["--env", "humanoid", "--episodes", "1", "--preference", "0,1,0,0,0"], &mixed);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("policy 1 of the set is for 'Pendulum-v5'"), "{err}");
    // One plain policy has no preference: refused as `mow-train eval` refuses it.
    let one = std::path::Path::new(&d("a")).join("one.blob");
    let o = Command::new(&mt).args(["export", "--run", &d("a"), "--out"]).arg(&one).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for args in [&["--preference", "1,0,0,0,0"][..], &["--preference-at", "3:1,0,0,0,0"][..]] {
        let (code, _, err) = run(&[&["--episodes", "1", "--ticks", "5"][..], args].concat(), &one);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("one plain policy"), "{err}");
    }
}

/// A preference-conditioned blob (format 3): `--preference` and `--preference-at` set the
/// preference the one policy acts on (no switch of policy, no decode), the episode changes with
/// it, and a malformed preference is refused with exit 2 and one line.
#[test]
fn a_conditioned_blob_takes_its_preference_at_boot_and_between_ticks() {
    let dir = tempfile::tempdir().unwrap();
    let mt = mow_train();
    assert!(mt.exists(), "mow-train is built beside firmware-sim by the workspace test");
    let blob = dir.path().join("pref.blob");
    let o = Command::new(&mt)
        .args(["export-random", "--env", "humanoid", "--seed", "4", "--preference-conditioned", "--out"])
        .arg(&blob)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sums = |args: &[&str]| {
        let (code, out, err) = run(&[&["--episodes", "1", "--ticks", "20", "--json"][..], args].concat(), &blob);
        assert_eq!(code, 0, "{args:?}: {err}");
        serde_json::from_str::<serde_json::Value>(&out).unwrap()
    };
    let (a, b) = (sums(&["--preference", "1,0,0,0,0"]), sums(&["--preference", "0,0,0,0,1"]));
    assert_eq!(a["policy_count"], 1);
    assert_ne!(a["objectives"], b["objectives"], "the preference reaches the actor");
    assert_eq!(a["objectives"], sums(&["--preference", "1,0,0,0,0"])["objectives"]);
    let v = sums(&["--preference-at", "5:0,0,0,0,1"]);
    let sw = &v["policy_switches"][0];
    assert_eq!((sw["tick"].as_u64(), sw["policy"].as_u64()), (Some(5), Some(0)));
    assert!(sw["error"].is_null(), "{sw}");
    for bad in ["0.5,0.6,0,0,0", "-1,2,0,0,0", "1,0,0"] {
        let (code, _, err) = run(&["--episodes", "1", &format!("--preference={bad}")], &blob);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.starts_with("error: ") && err.contains("preference") && err.trim().lines().count() == 1, "{err}");
    }
    // The preference the run started on is in the report (a conditioned blob's own without
    // --preference: uniform).
    assert_eq!(a["preference"], serde_json::json!([1.0, 0.0, 0.0, 0.0, 0.0]));
    assert_eq!(sums(&[])["preference"], serde_json::json!([0.2f32, 0.2f32, 0.2f32, 0.2f32, 0.2f32]));
    let (code, out, _) = run(&["--episodes", "1", "--ticks", "5", "--preference", "1,0,0,0,0"], &blob);
    assert_eq!(code, 0);
    assert!(out.contains("preference at the start: [1.0, 0.0, 0.0, 0.0, 0.0]"), "{out}");
    // A switch the policy would refuse is refused before the run: exit 2, one line, no report.
    let (code, out, err) =
        run(&["--episodes", "1", "--json", "--preference", "1,0,0,0,0", "--preference-at", "5:0.5,0.6,0,0,0"], &blob);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--preference-at 5:") && err.contains("sum") && out.is_empty(), "{err}");
    // Whole episodes at a preference: the controller loop and `mow-train eval` play the same
    // episodes (reset seeds 1000, 1001) and report the same objective means to the bit.
    for pref in ["1,0,0,0,0", "0.1,0.2,0.3,0.2,0.2"] {
        let (code, out, err) = run(&["--episodes", "2", "--json", "--preference", pref], &blob);
        assert_eq!(code, 0, "{err}");
        let fw: serde_json::Value = serde_json::from_str(&out).unwrap();
        let o = Command::new(&mt)
            .args(["eval", "--episodes", "2", "--seed", "1000", "--threads", "1", "--json"])
            .args(["--preference", pref, "--blob"])
            .arg(&blob)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let ev: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(fw["objectives"], ev["objectives"], "{pref}");
    }
}

#[test]
fn target_without_the_cross_toolchain_or_qemu_exits_3_naming_what_to_install() {
    let blob = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../demo/humanoid_ppo_mer_int8.blob");
    let out = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
        .args(["run", "--episodes", "1", "--target", "cortex-m4f", "--blob"])
        .arg(&blob)
        .env("MOW_CROSS_CARGO", "/nonexistent/cargo")
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("cargo-web") && err.contains("setup-cross.sh"), "{err}");
    // The toolchain present but no QEMU on PATH (only the host rustc's folder, for rust-lld).
    if firmware_sim::target::toolchain().is_ok() {
        let rustc = Command::new("rustc").args(["--print", "sysroot"]).output().unwrap();
        let bin = std::path::PathBuf::from(String::from_utf8(rustc.stdout).unwrap().trim()).join("bin");
        let out = Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
            .args(["run", "--episodes", "1", "--target", "rv32imac", "--blob"])
            .arg(&blob)
            .env("PATH", &bin)
            .output()
            .unwrap();
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(3), "{err}");
        assert!(err.contains("qemu-system-riscv32") && err.contains("qemu-system-misc"), "{err}");
    }
}

/// A blob whose network overflows (weights near f32's limit: every check of the format passes,
/// but the actor's output is infinite) is one rule everywhere: exit 2, "non-finite", for
/// `mow-train eval`, `mow-train bench-blob` and firmware-sim.
#[test]
fn a_network_that_gives_non_finite_outputs_exits_2_in_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let mt = mow_train();
    let good = dir.path().join("good.blob");
    let st = Command::new(&mt)
        .args(["export-random", "--env", "hopper", "--seed", "4", "--out"])
        .arg(&good)
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let bytes = std::fs::read(&good).unwrap();
    let huge: Vec<u8> = (0..1 << 16).flat_map(|_| 3e38f32.to_le_bytes()).collect();
    let mut blob = mow_core::blob::decode(&bytes).unwrap();
    for l in blob.actor.layers.iter_mut() {
        let (w, b) = (l.weight.len() * 4, l.bias.len() * 4);
        l.weight = mow_core::blob::Floats::from_le_bytes(&huge[..w]).unwrap();
        l.bias = mow_core::blob::Floats::from_le_bytes(&huge[..b]).unwrap();
    }
    let mut out = vec![0u8; bytes.len() + 256];
    let n = mow_core::blob::encode(&blob, &mut out).unwrap();
    let bad = dir.path().join("overflow.blob");
    std::fs::write(&bad, &out[..n]).unwrap();
    let cases: Vec<(&str, Command)> = vec![
        ("eval", {
            let mut c = Command::new(&mt);
            c.args(["eval", "--episodes", "1", "--blob"]).arg(&bad);
            c
        }),
        ("bench-blob", {
            let mut c = Command::new(&mt);
            c.args(["bench-blob", "--blob"]).arg(&bad);
            c
        }),
        ("firmware-sim", {
            let mut c = Command::new(env!("CARGO_BIN_EXE_firmware-sim"));
            c.args(["run", "--episodes", "1", "--ticks", "20", "--blob"]).arg(&bad);
            c
        }),
    ];
    for (what, mut c) in cases {
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains("its network gives a non-finite output"), "{what}: {err}");
    }
}

/// The shipped single-objective PPO blob's monitor: the four objectives whose critics were never
/// trained are named apart, with the reason, not shown as rows of zeros.
#[test]
fn the_monitor_names_the_objectives_whose_critics_give_zero() {
    let blob = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../demo/humanoid_ppo_mer_int8.blob");
    let (code, out, err) = run(&["--episodes", "1", "--ticks", "30"], &blob);
    assert_eq!(code, 0, "{err}");
    let line = out.lines().find(|l| l.starts_with("objective monitor")).expect("the monitor line");
    assert!(line.contains("mer mean") && !line.contains("mel mean"), "{line}");
    assert!(line.contains("mel, lvel, qctrl, qim read 0 on every tick"), "{line}");
    let (code, out, err) = run(&["--episodes", "1", "--ticks", "30", "--json"], &blob);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["monitor_zero"], serde_json::json!(["mel", "lvel", "qctrl", "qim"]));
}
