#!/usr/bin/env bash
# `export --format onnx` against tract, an ONNX runtime independent of mow (tests/onnx_export.rs).
# Run by hand: tract adds minutes of build, so the default suite (scripts/test.sh) leaves it out.
#
#   bash scripts/onnx_check.sh [RUN_DIR]     RUN_DIR: also check that trained policy
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh >/dev/null
if [ -n "${1:-}" ]; then export MOW_ONNX_RUN="$(cd "$1" && pwd)"; fi
cargo test --release --locked -p mow-tests --features onnx-check --test onnx_export -- --nocapture
