#!/usr/bin/env bash
# MORL-Baselines 1.3.0, run here as the peer of mow's benchmark (docs/BENCHMARK.md). Not part of
# the test suite: each cell takes minutes to two hours.
#
#   bash bench/morl-baselines/run.sh setup                    the pinned venv (once; ~6 GB, ~3 min)
#   bash bench/morl-baselines/run.sh cell ALGO ENV SEED STEPS one cell, from scratch
#   bash bench/morl-baselines/run.sh jobs [PARALLEL]          every cell of jobs.txt not yet done
#                                                             (a second runner may join a first;
#                                                             `touch runs/peer/stop` ends it after
#                                                             the cells at work; a new `jobs` runs)
#
# A cell writes docs/results/morl-baselines/ENV/ALGO/seedSEED/{front.json,front_discounted.json,
# cell.json} (peer.py says what each holds) and its log beside them as cell.log. A cell is only
# ever run whole: a killed cell leaves no cell.json and the next `jobs` runs it again from scratch.
# Cells run at the lowest CPU priority, one core each (torch and BLAS on one thread).
# MOW_PEER_VENV names the venv (default: bench/morl-baselines/.venv).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${MOW_PEER_VENV:-$here/.venv}"
out_root="${MOW_PEER_OUT:-$root/docs/results/morl-baselines}"

setup() {
  if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c "import morl_baselines, mo_gymnasium, mujoco" 2>/dev/null; then
    return 0
  fi
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q "morl-baselines==1.3.0" "mo-gymnasium==1.3.2" "mujoco==3.17.0" "gymnasium==1.2.2"
  "$venv/bin/pip" freeze > "$here/requirements.lock.txt"
}

cell() {
  local algo="$1" env="$2" seed="$3" steps="$4"
  local out="$out_root/$env/$algo/seed$seed"
  mkdir -p "$out"
  rm -f "$out/cell.json" "$out/front.json" "$out/front_discounted.json"
  echo "start $algo $env seed $seed steps $steps $(date -u +%FT%TZ)"
  if WANDB_MODE=disabled nice -n 19 "$venv/bin/python" "$here/peer.py" --algo "$algo" --env "$env" --seed "$seed" \
      --steps "$steps" --out "$out.tmp" > "$out/cell.log" 2>&1; then
    mv "$out.tmp"/* "$out"/ && rmdir "$out.tmp"
    echo "done $algo $env seed $seed $(date -u +%FT%TZ)"
  else
    echo "FAILED $algo $env seed $seed ($out/cell.log)"; return 1
  fi
}

jobs() {
  local par="${1:-2}" claims="$root/runs/peer/claims"
  mkdir -p "$claims"
  rm -f "$root/runs/peer/stop" # a new runner means to run
  # A claim holds its worker's pid: claims of workers that are gone (a stopped session) are
  # dropped, those of a runner still at work are kept, so a second runner may join it.
  for c in "$claims"/*; do
    [ -d "$c" ] || continue
    # An empty or missing pid (a worker stopped between mkdir and echo) is stale too: `kill -0 0`
    # would succeed on the runner's own process group.
    pid="$(cat "$c/pid" 2>/dev/null || true)"
    case "$pid" in ''|*[!0-9]*|0) rm -rf "$c"; continue ;; esac
    kill -0 "$pid" 2>/dev/null || rm -rf "$c"
  done
  worker() {
    while true; do
      # `touch runs/peer/stop`: each worker finishes its cell and claims no other (a session
      # about to end stops the runner so, without killing a cell half-way).
      [ -e "$root/runs/peer/stop" ] && return 0
      local line found=0
      while read -r algo env seed steps _; do
        case "$algo" in ''|'#'*) continue;; esac
        [ -f "$out_root/$env/$algo/seed$seed/cell.json" ] && continue
        mkdir "$claims/${env}_${algo}_$seed" 2>/dev/null || continue
        echo "$BASHPID" > "$claims/${env}_${algo}_$seed/pid"
        found=1; cell "$algo" "$env" "$seed" "$steps" || true; break
      done < "$here/jobs.txt"
      [ "$found" = 1 ] || return 0
    done
  }
  for i in $(seq "$par"); do worker & sleep 1; done
  wait
}

case "${1:-}" in
  setup) setup ;;
  cell) shift; setup; cell "$@" ;;
  jobs) shift; setup; jobs "$@" ;;
  *) sed -n 2,14p "$0"; exit 2 ;;
esac
