#!/usr/bin/env bash
# The training-speed benchmark of docs/RESULTS.md, run by hand on an otherwise idle machine:
# R rounds of `bench-train` for PPO and then PPO_MW (2 measured updates each, 8 envs on the
# default threads), for each `--env-groups` value given (alternating within a round), every
# line kept as data, and the medians over rounds printed per groups value:
#   - PPO's training env steps/s over raw physics (uniform random actions) and over the raw
#     replay of its own trajectories, both measured in the same process right after training;
#   - PPO_MW's env steps/s over PPO's of the same round and groups value;
#   - AOLS's share of PPO_MW's time;
#   - with several groups values: PPO's env steps/s over lockstep PPO's (the first value) of
#     the same round.
# This machine's speed drifts by up to ~20% over minutes, so single runs mean little; the ratios
# are taken within a round, and medians over rounds.
#
#   bash scripts/bench_speed.sh [ROUNDS] [ENV] [GROUPS] [RUN...]   (default 5 rounds, humanoid, "1";
#                                                          e.g. "1 2" for both)
#
# `bench-train` measures the env's training defaults (Humanoid: 8 envs x 512 steps). Each RUN
# given (a run folder with a checkpoint, e.g. a 1M-step run's) is also measured every round
# with `bench-train --from-run RUN --updates 2`: its next updates, with the trained policy's
# long episodes, beside the raw replay of their own actions (lines in
# docs/results/speed/bench_train_from_run.jsonl), the regime a long run spends its time in.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source scripts/bins.sh
rounds="${1:-5}"; env="${2:-humanoid}"; groups="${3:-1}"; shift $(( $# < 3 ? $# : 3 )); from_runs=("$@")
bash scripts/setup.sh >/dev/null
cargo build --release --locked -p mow-train >/dev/null
out="docs/results/speed/bench_train_${env}.jsonl"
from_out="docs/results/speed/bench_train_from_run.jsonl"
mkdir -p "$(dirname "$out")"
: > "$out"
[ "${#from_runs[@]}" -gt 0 ] && : > "$from_out"
for r in $(seq "$rounds"); do
  for g in $groups; do
    for a in ppo ppo-mw; do
      "$mow" bench-train --env "$env" --algo "$a" --updates 2 --env-groups "$g" --json | tee -a "$out"
    done
  done
  for run in "${from_runs[@]}"; do
    "$mow" bench-train --from-run "$run" --updates 2 --json | tee -a "$from_out"
  done
done
if [ "${#from_runs[@]}" -gt 0 ]; then
  python3 - "$from_out" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
for run in dict.fromkeys(r["from_run"] for r in rows):
    rs = [r for r in rows if r["from_run"] == run]
    rep = [r["train_over_replay"] for r in rs]
    print("--from-run %s (%s, update %d): %d rounds, training %.0f env steps/s (median), training / raw replay %.3f (per round: %s), AOLS %.2f%%"
          % (run, rs[0]["algo"], rs[0]["from_update"], len(rs), statistics.median(r["train_steps_per_s"] for r in rs),
             statistics.median(rep), ", ".join("%.3f" % x for x in rep), 100 * statistics.median(r["aols_share"] for r in rs)))
PY
fi
python3 - "$out" $groups <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
groups = [int(g) for g in sys.argv[2:]]
med = statistics.median
each = lambda xs: ", ".join("%.2f" % x for x in xs)
by = lambda algo, g: [r for r in rows if r["algo"] == algo and r.get("env_groups", 1) == g]
for g in groups:
    ppo, mw = by("ppo", g), by("ppo-mw", g)
    sps = [r["train_steps_per_s"] for r in ppo]
    raw = [r["train_over_raw"] for r in ppo]
    rep = [r["train_over_replay"] for r in ppo]
    ratios = [m["train_steps_per_s"] / p["train_steps_per_s"] for p, m in zip(ppo, mw)]
    print("--env-groups %d: %d rounds, %s, %d envs on %d threads" % (g, len(ppo), ppo[0]["env"], ppo[0]["num_envs"], ppo[0]["threads"]))
    print("PPO: %.0f env steps/s (median; range %.0f-%.0f)" % (med(sps), min(sps), max(sps)))
    print("PPO / raw physics (uniform random actions): %.3f (per round: %s)" % (med(raw), each(raw)))
    print("PPO / raw replay of its own trajectories: %.3f (per round: %s)" % (med(rep), each(rep)))
    print("PPO share inside env.step: %.3f" % med([r["env_share"] for r in ppo]))
    print("PPO_MW: %.0f env steps/s (median)" % med([r["train_steps_per_s"] for r in mw]))
    print("PPO_MW / PPO, same round: %.3f (per round: %s)" % (med(ratios), each(ratios)))
    print("AOLS share of PPO_MW's time: %.2f%%" % (100 * med([r["aols_share"] for r in mw])))
    if g != groups[0]:
        base = by("ppo", groups[0])
        up = [p["train_steps_per_s"] / b["train_steps_per_s"] for p, b in zip(ppo, base)]
        print("PPO / PPO with --env-groups %d, same round: %.3f (per round: %s)" % (groups[0], med(up), each(up)))
PY
