#!/usr/bin/env bash
# mow's side of the benchmark beside MORL-Baselines (docs/BENCHMARK.md), run by hand,
# one core, in seed order: per seed and robot the OLS linear front (scripts/ols_front.sh, 6 runs of
# 65,536 steps), then that seed's lines of docs/results/benchmark/jobs.txt (scripts/matrix_run.sh),
# then each ppo-pref run evaluated at MORL-Baselines' 100 front weights
# (docs/results/benchmark/weights.json) as ENV/ppo-pref/front_seedS.json. Everything done is
# skipped and a killed cell resumes, so re-running the same command after a stop continues.
#
#   MOW_NICE=1 bash scripts/benchmark_run.sh [SEEDS (default "1 2 3")]
#
# MOW_BENCH_ENVS names the robots (default: all three, mo-halfcheetah mo-hopper mo-walker2d).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source scripts/bins.sh
if [ "${MOW_NICE:-0}" = 1 ]; then renice -n 19 $$ >/dev/null; fi
export MOW_MATRIX_OUT=docs/results/benchmark
out=$MOW_MATRIX_OUT
mkdir -p runs/benchmark
envs="${MOW_BENCH_ENVS:-mo-halfcheetah mo-hopper mo-walker2d}"
for seed in ${1:-1 2 3}; do
  for env in $envs; do
    bash scripts/ols_front.sh "$env" "$seed" 6 65536
  done
  grep -E "^[a-z0-9-]+ [a-z0-9.-]+ $seed " "$out/jobs.txt" > "runs/benchmark/jobs_seed$seed.txt" || true
  bash scripts/matrix_run.sh "runs/benchmark/jobs_seed$seed.txt" 1
  for env in $envs; do
    front="$out/$env/ppo-pref/front_seed$seed.json"
    [ -f "$front" ] && continue
    dim=$("$mow" inspect --env "$env" --json 2>/dev/null | python3 -c "import json,sys; print(len(json.load(sys.stdin)['objectives']))")
    python3 -c "import json; print(json.dumps(json.load(open('$out/weights.json'))['$dim']['front']))" > "runs/benchmark/front_weights_$dim.json"
    "$mow" eval --run "runs/matrix/$env/ppo-pref_seed$seed" --preferences "runs/benchmark/front_weights_$dim.json" \
      --episodes 20 --seed 1000 --threads 1 --json > "$front.tmp" && mv "$front.tmp" "$front"
    echo "front $env ppo-pref seed $seed: $front"
  done
done
