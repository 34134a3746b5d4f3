#!/usr/bin/env bash
# The main job on a small default, from a fresh clone: fetches MuJoCo and the assets (once),
# builds mow-train, replays Gymnasium's recorded Humanoid-v5 trajectory to show the env is
# exact, then rolls out random actions on Humanoid-v5 and prints every objective.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
cargo build --release --locked -p mow-train
mow=target/release/mow-train
"$mow" replay --fixture tests/fixtures/humanoid_v5.json
echo
"$mow" rollout --env humanoid --episodes 16 --envs 8 --seed 0
