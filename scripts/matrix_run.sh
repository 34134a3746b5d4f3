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
# The binary is copied to runs/matrix/bin first, so rebuilding while the matrix runs is safe.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
jobs="${1:?job file}"; par="${2:-2}"
bash scripts/setup.sh >/dev/null
cargo build --release --locked -p mow-train >/dev/null
mkdir -p runs/matrix/bin
cp target/release/mow-train runs/matrix/bin/mow-train.new && mv runs/matrix/bin/mow-train.new runs/matrix/bin/mow-train
export MOW=$PWD/runs/matrix/bin/mow-train PAR="$par"

cell() {
  local env="$1" label="$2" seed="$3"; shift 3
  local out="docs/results/matrix/$env/$label" run="runs/matrix/$env/${label}_seed$seed"
  if [ -f "$out/eval_seed$seed.json" ]; then echo "skip $env/$label seed $seed (done)"; return 0; fi
  mkdir -p "$out" "$(dirname "$run")"
  local start; start=$(date -u +%FT%TZ)
  echo "start $env/$label seed $seed: train --env $env --seed $seed $* --threads 1 --out $run"
  # A killed or failed training must not be evaluated and copied as a result: stop the cell.
  if [ -f "$run/checkpoint.json" ] && ! python3 - "$run/config.json" "$seed" "$@" <<'PY'
# The checkpoint must be of this cell's configuration (a folder left by another experiment at
# the same path once resumed as a matrix cell): seed and every flag of the job line.
import json, sys
cfg = json.load(open(sys.argv[1])); seed = int(sys.argv[2]); args = sys.argv[3:]
keys = {"--steps": "total_steps", "--num-steps": "num_steps", "--init-log-std": "init_log_std",
        "--algo": "algo", "--objective": "objective", "--w-beta": "w_beta", "--weights": "weights",
        "--env-groups": "env_groups", "--row-schedule": "row_schedule", "--row-weights": "row_weights",
        "--marginal-rule": "marginal_rule", "--marginal-floor": "marginal_floor",
        "--aols-window": "aols_window", "--aols-solver": "aols_solver",
        "--aols-pin-extremes": "aols_pin_extremes", "--pref-alpha": "pref_alpha", "--pref-input": "pref_input",
        "--pref-mix": "pref_mix", "--pref-anchors": "pref_anchors"}
# Fields a later build added, as configs written before them read (PpoConfig's serde defaults).
cfg.setdefault("aols_window", 0)
cfg.setdefault("aols_solver", "clarabel")
cfg.setdefault("aols_pin_extremes", False)
cfg.setdefault("pref_alpha", 1.0)
cfg.setdefault("pref_input", "raw")
cfg.setdefault("pref_mix", 0.0)
cfg.setdefault("pref_anchors", None)
bad = [] if cfg.get("seed") == seed else [("seed", seed, cfg.get("seed"))]
for flag, value in zip(args, args[1:]):
    if flag in keys:
        have = cfg.get(keys[flag])
        want = [float(x) for x in value.split(",")] if flag in ("--weights", "--row-weights") else value
        if flag == "--pref-anchors":
            want = [[float(x) for x in w.split(",")] for w in value.split(";") if w.strip()]
        if flag == "--aols-pin-extremes":
            want = value == "true"
        if flag not in ("--algo", "--objective", "--weights", "--row-weights", "--row-schedule", "--marginal-rule",
                        "--aols-solver", "--aols-pin-extremes", "--pref-input", "--pref-anchors"):
            want, have = float(want), float(have)
        if want != have:
            bad.append((flag, want, have))
if bad:
    print("checkpoint of another configuration:", bad, file=sys.stderr)
sys.exit(1 if bad else 0)
PY
  then
    echo "FAILED $env/$label seed $seed (its checkpoint folder $run holds another configuration)"; return 1
  fi
  if [ -f "$run/checkpoint.json" ]; then
    "$MOW" resume --run "$run" 2>>"$run.log" || { echo "FAILED $env/$label seed $seed (resume; $run.log)"; return 1; }
  else
    rm -rf "$run"
    "$MOW" train --env "$env" --seed "$seed" "$@" --threads 1 --out "$run" 2>"$run.log" \
      || { echo "FAILED $env/$label seed $seed (train; $run.log)"; return 1; }
  fi
  "$MOW" eval --run "$run" --episodes 20 --seed 1000 --json > "$run.eval.json" \
    || { echo "FAILED $env/$label seed $seed (eval)"; return 1; }
  cp "$run/metrics.jsonl" "$out/metrics_seed$seed.jsonl"
  cp "$run/config.json" "$out/config_seed$seed.json"
  printf '{"start":"%s","end":"%s","threads":1,"cells_in_parallel":%s,"machine":"%s"}\n' \
    "$start" "$(date -u +%FT%TZ)" "$PAR" "$(nproc) cores, $(uname -m)" > "$out/run_seed$seed.json"
  mv "$run.eval.json" "$out/eval_seed$seed.json"
  echo "end $env/$label seed $seed: $(cat "$out/eval_seed$seed.json")"
}
export -f cell
rm -rf runs/matrix/claims; mkdir -p runs/matrix/claims
worker() {
  while true; do
    local line="" found=""
    while read -r line; do
      case "$line" in ''|'#'*) continue ;; esac
      set -- $line
      [ -f "docs/results/matrix/$1/$2/eval_seed$3.json" ] && continue
      if mkdir "runs/matrix/claims/$1_$2_$3" 2>/dev/null; then found="$line"; break; fi
    done < "$jobs"
    [ -z "$found" ] && return 0
    cell $found || echo "FAILED $found (log: runs/matrix/${found%% *}/...)"
  done
}
for i in $(seq "$par"); do worker & sleep 1; done
wait
