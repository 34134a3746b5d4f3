# Sourced by the scripts: where the binaries they run are. MOW_BIN_DIR names a folder holding
# mow-train and firmware-sim (e.g. ~/.cargo/bin after `cargo install --path`); otherwise they are
# Cargo's release builds, in CARGO_TARGET_DIR when it is set (as cargo itself puts them there),
# else target/. Each script has cd'ed to the workspace root before sourcing this.
bin_dir="${MOW_BIN_DIR:-${CARGO_TARGET_DIR:-target}/release}"
mow="$bin_dir/mow-train"
fw="$bin_dir/firmware-sim"
