#!/usr/bin/env bash
# The learning experiment of docs/RESULTS.md, run by hand (it takes minutes per seed, so it is
# not part of the test suite). For each seed: train, evaluate the deterministic policy on 20
# fixed episodes, and keep the learning curve and the evaluation as data in docs/results/.
#
#   bash scripts/learning.sh ENV OBJECTIVE STEPS "SEEDS" [extra train flags...]
#   bash scripts/learning.sh humanoid mer 1000000 "1 2 3"
#   bash scripts/learning.sh humanoid-standup standup 1000000 "1 2 3"
#   bash scripts/learning.sh humanoid mer 1000000 "1" --algo ppo-mw   (-> docs/results/humanoid_mer_1000000_ppo-mw; the committed early runs are in docs/results/archive/)
#   RESULTS_TAG=name bash scripts/learning.sh ...   (-> docs/results/name, runs/name_seedS)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
env="${1:?env}"; objective="${2:?objective}"; steps="${3:?steps}"; seeds="${4:?seeds}"; shift 4
bash scripts/setup.sh >/dev/null
cargo build --release --locked -p mow-train >/dev/null
source scripts/bins.sh
algo=ppo
prev=""
for a in "$@"; do
  if [ "$prev" = "--algo" ]; then algo="$a"; fi
  prev="$a"
done
tag="${env}_${objective}_${steps}"
if [ "$algo" != ppo ]; then tag="${tag}_${algo}"; fi
tag="${RESULTS_TAG:-$tag}"
out=docs/results/$tag
mkdir -p "$out" runs
for s in $seeds; do
  run=runs/${tag}_seed$s
  rm -rf "$run"
  echo "== $env / $objective / seed $s: $mow train --env $env --objective $objective --steps $steps --seed $s $* --out $run"
  "$mow" train --env "$env" --objective "$objective" --steps "$steps" --seed "$s" "$@" --out "$run" 2>"$run.log"
  tail -1 "$run.log"
  cp "$run/metrics.jsonl" "$out/metrics_seed$s.jsonl"
  cp "$run/config.json" "$out/config_seed$s.json"
  "$mow" eval --run "$run" --episodes 20 --seed 1000 --json > "$out/eval_seed$s.json"
  cat "$out/eval_seed$s.json"; echo
done
