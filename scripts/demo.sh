#!/usr/bin/env bash
# The main job on a small default, from a fresh clone: fetches MuJoCo and the assets (once),
# builds mow-train, shows the env is Gymnasium-exact (replay of a recorded trajectory), trains
# PPO briefly on Humanoid-v5, exports the policy blob, inspects it, and evaluates the blob
# through the no_std controller runtime on fixed seeds. Takes about a minute after the build.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
cargo build --release --locked -p mow-train
mow=target/release/mow-train
run=runs/demo
rm -rf "$run"
echo "== 1. the environment against Gymnasium"
"$mow" replay --fixture tests/fixtures/humanoid_v5.json | tail -1
echo "== 2. train PPO on Humanoid-v5 (3 updates of 8 envs x 2048 steps)"
"$mow" train --env humanoid --objective mer --steps 49152 --seed 1 --out "$run"
echo "== 3. export and inspect the policy blob"
"$mow" export --run "$run" --out "$run/policy.blob"
"$mow" inspect "$run/policy.blob"
echo "== 4. evaluate the blob through mow-policy (deterministic, seeds 1000..1009)"
"$mow" eval --blob "$run/policy.blob" --episodes 10 --seed 1000
echo "run folder: $run (config.json, metrics.jsonl, checkpoint.json, policy.blob)"
