//! The adversarial battery (`scripts/adversarial.py`) in its short form: one
//! variant of every class (bad blobs and flags, outputs over a run's files, planted links, devices
//! and sizes, hand-edited state files, identity, control characters, summary inputs, exit codes,
//! a signal), against the binaries this test run built. Its long form runs by hand
//! (`python3 scripts/adversarial.py --variants 6`). Needs python3 (the README's prerequisite).

use std::process::Command;

#[test]
fn the_short_adversarial_battery_finds_no_panic_hang_wrong_exit_lost_data_or_accepted_bad_input() {
    let fw = std::path::PathBuf::from(env!("CARGO_BIN_EXE_firmware-sim"));
    let bin_dir = fw.parent().unwrap();
    if !bin_dir.join("mow-train").exists() {
        // `cargo test -p firmware-sim` alone does not build mow-train's binary.
        let st = Command::new(std::env::var("CARGO").unwrap_or("cargo".into()))
            .args(["build", "--release", "-p", "mow-train", "--bin", "mow-train"])
            .status()
            .unwrap();
        assert!(st.success());
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let o = Command::new("python3")
        .arg(root.join("scripts/adversarial.py"))
        .arg("--short")
        .env("MOW_BIN_DIR", bin_dir)
        .output()
        .expect("python3 runs (the README's prerequisite)");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    // Every class ran at least one case.
    for class in [
        "redirected writes",
        "sizes and devices",
        "hand-edited state",
        "identity",
        "control characters",
        "summary inputs",
        "exit codes",
        "signals",
    ] {
        let row =
            out.lines().find(|l| l.starts_with(&format!("| {class} |"))).unwrap_or_else(|| panic!("{class}: {out}"));
        let expected: u64 = row.split('|').nth(2).unwrap().trim().parse().unwrap();
        assert!(expected > 0, "{row}");
    }
}
