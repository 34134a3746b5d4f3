// Shared by the build scripts of every package whose binaries, tests or examples link MuJoCo
// (`include!`d, so each package keeps a one-line build.rs).
//
// mujoco-rs links `libmujoco.so` from MUJOCO_DYNAMIC_LINK_DIR (set project-relative in
// .cargo/config.toml) but emits no rpath, and a dependency's link args never reach our
// binaries. So every such package adds the rpath itself, watches the library, and fails with a
// message that names the fix when `scripts/setup.sh` has not been run.
fn link_mujoco() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rerun-if-env-changed=MOW_DEPS_DIR");
    let dir = match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(d) => std::path::PathBuf::from(d),
        Err(_) => {
            eprintln!("error: MUJOCO_DYNAMIC_LINK_DIR is not set; build from inside the mow workspace (its .cargo/config.toml sets it)");
            std::process::exit(1);
        }
    };
    let lib = dir.join("libmujoco.so.3.17.0");
    println!("cargo::rerun-if-changed={}", lib.display());
    if !lib.is_file() {
        eprintln!(
            "error: MuJoCo 3.17.0 is missing ({} not found): run `bash scripts/setup.sh` at the workspace root",
            lib.display()
        );
        std::process::exit(1);
    }
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", dir.display());
    // Where the Gymnasium assets were put; the binaries use it unless MOW_ASSETS_DIR is set.
    if let Ok(deps) = std::env::var("MOW_DEPS_DIR") {
        let assets = std::path::PathBuf::from(deps).join("assets");
        println!("cargo::rustc-env=MOW_DEFAULT_ASSETS_DIR={}", assets.display());
    }
}
