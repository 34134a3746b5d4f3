#!/usr/bin/env bash
# The whole test suite, from a fresh clone: fetches MuJoCo and the assets (once), then builds
# and runs every test of the workspace in release mode (the physics is too slow unoptimised).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
cargo test --workspace --release --locked "$@"
