#!/usr/bin/env bash
# The whole test suite, from a fresh clone: fetches MuJoCo and the assets (once), then builds
# and runs every test of the workspace in release mode (the physics is too slow unoptimised).
# Clippy first, with warnings denied, on every target and on the plant-only build of mow-train
# that firmware-sim links (a lint is a failure like a test's).
# Ends with one line totalling cargo's per-binary results: "tests: N passed, N failed".
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
if cargo clippy --version >/dev/null 2>&1; then
  cargo clippy --workspace --all-targets --locked -- -D warnings
  cargo clippy -p mow-train -p firmware-sim --no-default-features --lib --locked -- -D warnings
else
  echo "clippy is not installed (rustup component add clippy): lints not checked" >&2
fi
status=0
cargo test --workspace --release --locked --no-fail-fast "$@" 2>&1 | tee "$log" || status=$?
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i) ~ /^passed;?$/) p += $(i-1); if ($(i) ~ /^failed;?$/) f += $(i-1) } }
     END { printf "tests: %d passed, %d failed\n", p, f }' "$log"
exit "$status"
