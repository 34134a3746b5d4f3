#!/usr/bin/env bash
# The experiment matrix of docs/RESULTS.md ("The Pareto yardstick"), run by hand: long (minutes
# per cell), so not part of the test suite. A job file holds one cell per line:
#
#   ENV LABEL SEED [train flags...]        e.g.  humanoid ppo-mw 2 --algo ppo-mw
#
# Each cell trains 1M steps (or --steps from the line) on one thread, evaluates the exported blob
# through mow-policy (20 episodes, reset seeds 1000..1019) and copies its data to
# docs/results/matrix/ENV/LABEL/{config,metrics,eval,run}_seedSEED.*; run_seedS.json records the
# dates and the machine share. Cells whose eval is already there are skipped, cells with a
# checkpoint are resumed, so re-running the same command after a kill continues. Each worker
# takes the first line not done and not taken by another worker, re-reading the file every
# time, so lines may be added or reordered while it runs. One runner at a time.
#
#   bash scripts/matrix_run.sh JOBFILE [PARALLEL (default 2)]
#
# MOW_MATRIX_OUT names another results folder than docs/results/matrix (the suite's runs go to
# docs/results/suite: `MOW_MATRIX_OUT=docs/results/suite bash scripts/matrix_run.sh
# docs/results/suite/jobs.txt`); MOW_NICE=1 runs the cells at the lowest CPU priority.
#
# The binary is copied to runs/matrix/bin first, so rebuilding while the matrix runs is safe.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source scripts/bins.sh
jobs="${1:?job file}"; par="${2:-2}"
bash scripts/setup.sh >/dev/null
cargo build --release --locked -p mow-train >/dev/null
mkdir -p runs/matrix/bin
cp "$mow" runs/matrix/bin/mow-train.new && mv runs/matrix/bin/mow-train.new runs/matrix/bin/mow-train
export MOW=$PWD/runs/matrix/bin/mow-train PAR="$par" OUTROOT="${MOW_MATRIX_OUT:-docs/results/matrix}"
if [ "${MOW_NICE:-0}" = 1 ]; then renice -n 19 $$ >/dev/null; fi

# User + system seconds of this shell's finished children (the second line of `times`, which
# must run in this shell, not in a $(...) subshell: a fork starts its counters at zero).
child_cpu() {
  local f; f=$(mktemp); times > "$f"
  sed -n 2p "$f" | python3 -c "import sys,re; m=[float(a)*60+float(b) for a,b in re.findall(r'(\d+)m([\d.]+)s', sys.stdin.read())]; print(sum(m))"
  rm -f "$f"
}
export -f child_cpu

cell() {
  local env="$1" label="$2" seed="$3"; shift 3
  local out="$OUTROOT/$env/$label" run="runs/matrix/$env/${label}_seed$seed"
  if [ -f "$out/eval_seed$seed.json" ]; then echo "skip $env/$label seed $seed (done)"; return 0; fi
  mkdir -p "$out" "$(dirname "$run")"
  local start; start=$(date -u +%FT%TZ)
  echo "start $env/$label seed $seed: train --env $env --seed $seed $* --threads 1 --out $run"
  # A killed or failed training must not be evaluated and copied as a result: stop the cell.
  # A checkpoint must be of this cell's configuration (a folder left by another experiment at
  # the same path once resumed as a matrix cell), and a new seed of a label must train the
  # configuration of the label's committed seeds (two seeds once took different defaults).
  # The trainer compares, as it reads configurations (`train --print-config --same-as`).
  local same=()
  if [ -f "$run/checkpoint.json" ]; then same=(--same-as "$run/config.json"); fi
  for c in "$out"/config_seed*.json; do [ -f "$c" ] && same+=(--same-method-as "$c"); done
  if [ ${#same[@]} -gt 0 ] && ! "$MOW" train --env "$env" --seed "$seed" "$@" --threads 1 --print-config "${same[@]}" \
      >/dev/null 2>>"$run.log"; then
    echo "FAILED $env/$label seed $seed (another configuration than its checkpoint or the label's seeds; $run.log)"; return 1
  fi
  # The training's CPU time (user + system, bash's `times` of this shell's children) goes to
  # run_seedS.json as cpu_s; after a resume it counts the resumed part only (cpu_s_partial).
  local c0 c1 partial=false; child_cpu > "$run.cpu0"; c0=$(cat "$run.cpu0")
  if [ -f "$run/checkpoint.json" ]; then
    partial=true
    "$MOW" resume --run "$run" 2>>"$run.log" || { echo "FAILED $env/$label seed $seed (resume; $run.log)"; return 1; }
  else
    rm -rf "$run"
    "$MOW" train --env "$env" --seed "$seed" "$@" --threads 1 --out "$run" 2>"$run.log" \
      || { echo "FAILED $env/$label seed $seed (train; $run.log)"; return 1; }
  fi
  child_cpu > "$run.cpu1"; c1=$(cat "$run.cpu1"); rm -f "$run.cpu0" "$run.cpu1"
  local cpu; cpu=$(python3 -c "print(round($c1 - $c0, 2))")
  "$MOW" eval --run "$run" --episodes 20 --seed 1000 --json > "$run.eval.json" \
    || { echo "FAILED $env/$label seed $seed (eval)"; return 1; }
  cp "$run/metrics.jsonl" "$out/metrics_seed$seed.jsonl"
  cp "$run/config.json" "$out/config_seed$seed.json"
  printf '{"start":"%s","end":"%s","threads":1,"cells_in_parallel":%s,"machine":"%s","cpu_s":%s,"cpu_s_partial":%s}\n' \
    "$start" "$(date -u +%FT%TZ)" "$PAR" "$(nproc) cores, $(uname -m)" "$cpu" "$partial" > "$out/run_seed$seed.json"
  mv "$run.eval.json" "$out/eval_seed$seed.json"
  echo "end $env/$label seed $seed: $(cat "$out/eval_seed$seed.json")"
}
export -f cell
# Claims are per job file, so runners of two job files (disjoint cells) do not meet.
export CLAIMS="runs/matrix/claims/$(printf %s "$jobs" | tr '/.' '__')"
rm -rf "$CLAIMS"; mkdir -p "$CLAIMS"
worker() {
  while true; do
    local line="" found=""
    while read -r line; do
      case "$line" in ''|'#'*) continue ;; esac
      set -- $line
      [ -f "$OUTROOT/$1/$2/eval_seed$3.json" ] && continue
      if mkdir "$CLAIMS/$1_$2_$3" 2>/dev/null; then found="$line"; break; fi
    done < "$jobs"
    [ -z "$found" ] && return 0
    cell $found || echo "FAILED $found (log: runs/matrix/${found%% *}/...)"
  done
}
for i in $(seq "$par"); do worker & sleep 1; done
wait
