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
source scripts/bins.sh
run=runs/demo
rm -rf "$run"
echo "Objectives of Humanoid-v5, all maximised: MEL = episode length (steps before the robot falls),"
echo "  MER = Gymnasium's reward, LVel = forward velocity of the centre of mass (m/s),"
echo "  QCtrl = minus the control (energy) cost, QIm = minus the impact (contact) cost."
echo "== 1. the environment against Gymnasium"
"$mow" replay --fixture tests/fixtures/humanoid_v5.json | tail -1
echo "== 2. train PPO_MW on Humanoid-v5 (12 updates, 49,152 steps)"
echo "   each line: return = mean episode MER of the exploring (stochastic) policy, then every objective's"
echo "   mean over the episodes that ended in the update; kl = how far the"
echo "   update moved the policy; clip = share of samples PPO's clip held back; ev = how much of the"
echo "   returns the first critic explains (1 best, 0 no better than their mean)"
"$mow" train --env humanoid --algo ppo-mw --steps 49152 --seed 1 --out "$run"
echo "== 3. export the policy blob and inspect it (W: row i = objective i's marginal weight)"
"$mow" export --run "$run" --out "$run/policy.blob"
"$mow" inspect "$run/policy.blob"
echo "== 4. replay the blob in firmware-sim (fixed 15 ms ticks, seeds 1000..1009)"
echo "   the monitor line is the firmware's own estimate Y = W V from its critics; saturated"
echo "   actuator-ticks counts (actuator, tick) pairs whose command sat at its bound"
"$fw" run --blob "$run/policy.blob" --env humanoid --episodes 10 --seed 1000 | tee "$run/firmware.txt"
echo "== 5. figures and the objective table"
"$mow" report --out "$run/report" --episodes 10 "$run" | sed 's/^/  /'
echo "== 6. a policy trained for 1M steps (PPO on MER, int8; demo/README.md) in the same loop"
"$mow" inspect demo/humanoid_ppo_mer_int8.blob | head -4
"$fw" run --blob demo/humanoid_ppo_mer_int8.blob --env humanoid --episodes 10 --seed 1000 | tee "$run/firmware_shipped.txt"
echo "run folder: $run (config.json, metrics.jsonl with W per update, checkpoint.json, policy.blob)"
echo "figures: $run/report/*.png (W heatmap, W over training, Delta_r, learning curves, radar); table: $run/report/table.md"
# What it showed, from the two replays' tables (the first column after the name is the mean).
mean() { awk -v k="$1" '$1 == k { print $2; exit }' "$2"; }
printf '\nWhat this showed: the policy trained for 12 updates stood %.0f steps on average before it fell\n' "$(mean MEL "$run/firmware.txt")"
printf '(MER %.0f); the shipped policy, trained for 1M steps, walked %.0f steps (MER %.0f) in the same\n' \
    "$(mean MER "$run/firmware.txt")" "$(mean MEL "$run/firmware_shipped.txt")" "$(mean MER "$run/firmware_shipped.txt")"
printf 'firmware loop, its int8 arithmetic running as a controller would run it. A short run shows the\n'
printf 'pipeline, not a good policy: train for 1M steps (docs/TRAINING.md) for one that walks.\n'
