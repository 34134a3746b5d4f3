#!/usr/bin/env bash
# The main job on a small default, from a fresh clone: fetches MuJoCo and the assets (once),
# builds mow-train and firmware-sim, shows the env is Gymnasium-exact (replay of a recorded
# trajectory), trains PPO_MW briefly on Humanoid-v5 (12 updates of 8 envs x 512 steps), exports
# the policy blob, inspects it (W and the objectives), and replays it in firmware-sim: the
# firmware's fixed-timestep closed loop against MuJoCo, with the objective table, timing and the
# on-board objective monitor; then renders the report figures; last, replays a policy trained for
# 1M steps and shipped int8 (demo/README.md) so that a humanoid that walks is seen too. About
# half a minute after the build.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
cargo build --release --locked -p mow-train -p firmware-sim
mow=target/release/mow-train
fw=target/release/firmware-sim
run=runs/demo
rm -rf "$run"
echo "== 1. the environment against Gymnasium"
"$mow" replay --fixture tests/fixtures/humanoid_v5.json | tail -1
echo "== 2. train PPO_MW on Humanoid-v5 (12 updates, 49,152 steps)"
"$mow" train --env humanoid --algo ppo-mw --steps 49152 --seed 1 --out "$run"
echo "== 3. export the policy blob and inspect it (W: row i = objective i's marginal weight)"
"$mow" export --run "$run" --out "$run/policy.blob"
"$mow" inspect "$run/policy.blob"
echo "== 4. replay the blob in firmware-sim (fixed 15 ms ticks, seeds 1000..1009)"
"$fw" run --blob "$run/policy.blob" --env humanoid --episodes 10 --seed 1000
echo "== 5. figures and the objective table"
"$mow" report --out "$run/report" --episodes 10 "$run" | sed 's/^/  /'
echo "== 6. a policy trained for 1M steps (PPO on MER, int8; demo/README.md) in the same loop"
"$mow" inspect demo/humanoid_ppo_mer_int8.blob | head -4
"$fw" run --blob demo/humanoid_ppo_mer_int8.blob --env humanoid --episodes 10 --seed 1000
echo "run folder: $run (config.json, metrics.jsonl with W per update, checkpoint.json, policy.blob)"
echo "figures: $run/report/*.png (W heatmap, W over training, Delta_r, learning curves, radar); table: $run/report/table.md"
