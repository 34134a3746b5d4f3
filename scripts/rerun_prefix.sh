#!/usr/bin/env bash
# Reruns the first N updates of a committed matrix cell with this build and compares every
# update's metrics, bit for bit, with the committed metrics_seedS.jsonl (all fields but the
# wall-clock ones). The cell's flags come from docs/results/matrix/jobs.txt; it trains on one
# thread, as the matrix does. Run by hand (minutes: N updates of a real training):
#
#   bash scripts/rerun_prefix.sh ENV LABEL SEED N     e.g.  humanoid ppo-mw-3m-pinned 1 40
#
# Prints "same: N updates" or where they differ, and exits 1 on a difference.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source scripts/bins.sh
env="${1:?env}"; label="${2:?label}"; seed="${3:?seed}"; n="${4:?updates}"
committed="docs/results/matrix/$env/$label/metrics_seed$seed.jsonl"
[ -f "$committed" ] || { echo "no committed metrics at $committed" >&2; exit 2; }
line=$(awk -v e="$env" -v l="$label" -v s="$seed" '$1 == e && $2 == l && $3 == s' docs/results/matrix/jobs.txt | head -1)
[ -n "$line" ] || { echo "no line '$env $label $seed' in docs/results/matrix/jobs.txt" >&2; exit 2; }
bash scripts/setup.sh >/dev/null
cargo build --release --locked -p mow-train >/dev/null
work=$(mktemp -d); trap 'kill "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
# shellcheck disable=SC2086
set -- $line; shift 3
"$mow" train --env "$env" --seed "$seed" "$@" --threads 1 --out "$work/run" > "$work/log" 2>&1 &
pid=$!
while kill -0 "$pid" 2>/dev/null; do
  [ -f "$work/run/metrics.jsonl" ] && [ "$(wc -l < "$work/run/metrics.jsonl")" -ge "$n" ] && break
  sleep 2
done
kill "$pid" 2>/dev/null || true
python3 - "$committed" "$work/run/metrics.jsonl" "$n" <<'PY'
import json, sys
drop = {"sps", "time_s", "rollout_s", "env_s", "update_s", "aols_s"}
def load(p):
    out = []
    for line in open(p):
        try:
            m = json.loads(line)
        except json.JSONDecodeError:
            break  # a torn last line of the killed run
        out.append({k: v for k, v in m.items() if k not in drop})
    return out
a, b, n = load(sys.argv[1]), load(sys.argv[2]), int(sys.argv[3])
if len(b) < n:
    sys.exit(f"the rerun wrote {len(b)} updates, fewer than {n}")
for i in range(n):
    if a[i] != b[i]:
        keys = sorted(k for k in set(a[i]) | set(b[i]) if a[i].get(k) != b[i].get(k))
        sys.exit(f"update {i + 1} differs in {keys}")
print(f"same: {n} updates")
PY
