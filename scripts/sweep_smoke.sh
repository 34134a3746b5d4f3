#!/usr/bin/env bash
# A 2-cell tiny plan through a running Slurm (scripts/slurm-local.sh brings one up): submits the
# sweep as a job array, waits for it, checks that both cells were evaluated, that submitting the
# finished sweep queues nothing, and that the local scheduler gives the same objectives.
#
#   bash scripts/sweep_smoke.sh            (MOW_TRAIN=path/to/mow-train to use another binary)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
if [ -n "${MOW_TRAIN:-}" ]; then
  mow="$MOW_TRAIN"
else
  bash scripts/setup.sh >/dev/null
  cargo build --release --locked -p mow-train >/dev/null
  source scripts/bins.sh
  mow=$(realpath "$mow")
fi
command -v sbatch >/dev/null || { echo "sweep_smoke.sh: no sbatch on PATH (bash scripts/slurm-local.sh)" >&2; exit 3; }
work=$(mktemp -d /tmp/mow-sweep-smoke.XXXXXX)
cat > "$work/plan.json" <<'PLAN'
{"env": "humanoid", "steps": 1024, "threads": 1,
 "flags": {"num-envs": 2, "num-steps": 64, "num-minibatches": 2, "update-epochs": 1},
 "eval": {"episodes": 2, "seed": 1000},
 "grid": {"algo": ["ppo", "ppo-mw"], "seed": [1]}}
PLAN
echo "== submit"
"$mow" sweep --plan "$work/plan.json" --out "$work/slurm" --scheduler slurm | tee "$work/submit.txt"
id=$(tail -1 "$work/submit.txt")
for _ in $(seq 600); do
  [ -z "$(squeue -h -j "$id" 2>/dev/null)" ] && break
  sleep 1
done
echo "== status after the array left the queue"
"$mow" sweep --out "$work/slurm" --status
for c in "algo=ppo,seed=1" "algo=ppo-mw,seed=1"; do
  [ -f "$work/slurm/cells/$c/eval.json" ] || { echo "FAIL: $c has no eval.json" >&2; exit 1; }
done
echo "== resubmit the finished sweep"
"$mow" sweep --plan "$work/plan.json" --out "$work/slurm" --scheduler slurm | tee "$work/resubmit.txt"
grep -q "nothing to submit" "$work/resubmit.txt" || { echo "FAIL: the finished sweep submitted again" >&2; exit 1; }
echo "== the same plan with the local scheduler"
"$mow" sweep --plan "$work/plan.json" --out "$work/local" --scheduler local --jobs 2
python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
for c in ["algo=ppo,seed=1", "algo=ppo-mw,seed=1"]:
    a = json.load(open(f"{w}/slurm/cells/{c}/eval.json"))["objectives"]
    b = json.load(open(f"{w}/local/cells/{c}/eval.json"))["objectives"]
    assert a == b, (c, a, b)
    print(c, "slurm == local:", {k: round(v["mean"], 6) for k, v in a.items()})
PY
echo "PASS: 2 cells through Slurm job $id, resubmission queued nothing, local scheduler gave the same objectives ($work)"
