include!("../build-support/mujoco_link.rs");

fn main() {
    // Only the host side links MuJoCo; the no_std core needs nothing.
    if std::env::var_os("CARGO_FEATURE_HOST").is_some() {
        link_mujoco();
    }
    // The blob the `embed_blob` example embeds: $MOW_BLOB if set, else an empty file (the
    // example then shows the refusal path).
    println!("cargo::rerun-if-env-changed=MOW_BLOB");
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("example.blob");
    match std::env::var("MOW_BLOB") {
        Ok(src) => {
            println!("cargo::rerun-if-changed={src}");
            std::fs::copy(&src, &out).unwrap_or_else(|e| panic!("MOW_BLOB={src}: {e}"));
        }
        Err(_) => std::fs::write(&out, b"").unwrap(),
    }
}
