#!/usr/bin/env bash
# The linear front of one seed, its weights chosen by optimistic linear support: K
# PPO-linear runs of STEPS each (the budget split evenly, as C-MORL's first stage splits it over
# its initial policies), the first I at the I extreme weights, each later one at the corner
# weight of `mow-train ccs` with the largest optimistic improvement Delta over the values found
# so far (the evaluated mean vectors: 20 episodes, reset seeds 1000..1019) among the corners not
# yet visited (0.02 apart in every weight). PPO's runs are noisy, so a run may be dominated by
# another and leave no corner that promises an improvement; the budget is then still spent, at the
# unvisited corner that loses least (said on stderr); when every corner has been visited (one
# run dominates the others), at the weight of an even simplex lattice (steps of 1/K) farthest from
# every visited weight. It stops early, its budget left unspent and said so, only when that
# lattice is visited too.
#
#   MOW_MATRIX_OUT=docs/results/benchmark bash scripts/ols_front.sh ENV SEED K STEPS
#
# Each run is a matrix cell ENV/ols-sSEED-k/ (k = 1..K) run by scripts/matrix_run.sh (so it
# resumes and is skipped when done), and its line is appended to $MOW_MATRIX_OUT/jobs-ols.txt,
# the record of which weights OLS chose. Re-running the same command after a kill continues.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
env="${1:?ENV}"; seed="${2:?SEED}"; k_max="${3:?K}"; steps="${4:?STEPS}"
out="${MOW_MATRIX_OUT:?MOW_MATRIX_OUT names the results folder}"
mkdir -p "$out/$env" runs/ols
cargo build --release --locked -p mow-train >/dev/null
source scripts/bins.sh
MOW="$mow"
keys=$("$MOW" inspect --env "$env" --json 2>/dev/null | python3 -c "import json,sys; print(','.join(o['key'] for o in json.load(sys.stdin)['objectives']))")
dim=$(python3 -c "print(len('$keys'.split(',')))")
record="$out/jobs-ols.txt"
touch "$record"

for k in $(seq 1 "$k_max"); do
  label="ols-s$seed-$k"
  line=$(grep -E "^$env $label $seed " "$record" || true)
  if [ -z "$line" ]; then
    if [ "$k" -le "$dim" ]; then
      w=$(python3 -c "print(','.join('1' if i == $k - 1 else '0' for i in range($dim)))")
    else
      # The values and the weights visited so far, in the objective order of the env.
      python3 - "$out/$env" "$seed" "$((k - 1))" "$keys" > "runs/ols/$env-$seed.ccs.json" <<'EOF'
import json, sys, pathlib
folder, seed, n, keys = pathlib.Path(sys.argv[1]), sys.argv[2], int(sys.argv[3]), sys.argv[4].split(",")
values, visited = [], []
for k in range(1, n + 1):
    d = folder / f"ols-s{seed}-{k}"
    cfg = json.loads((d / f"config_seed{seed}.json").read_text())
    ev = json.loads((d / f"eval_seed{seed}.json").read_text())
    v = [ev["objectives"][key]["mean"] for key in keys]
    w = cfg["weights"]
    values.append(v)
    visited.append({"w": w, "u": sum(a * b for a, b in zip(w, v))})
print(json.dumps({"values": values, "visited": visited, "eps": 0.0}))
EOF
      w=$("$MOW" ccs --input "runs/ols/$env-$seed.ccs.json" | python3 -c "
import json, sys
c = json.load(sys.stdin)
def weights_text(w):
    # Six decimals that sum to 1 exactly (train checks the sum): the last takes the remainder.
    w = [round(max(0.0, x), 6) for x in w]
    i = max(range(len(w)), key=lambda j: w[j])
    w[i] = round(1.0 - sum(x for j, x in enumerate(w) if j != i), 6)
    return ','.join(repr(x) for x in w)
scale = max(1.0, max(abs(x) for v in json.load(open('runs/ols/$env-$seed.ccs.json'))['values'] for x in v))
seen = [v['w'] for v in json.load(open('runs/ols/$env-$seed.ccs.json'))['visited']]
fresh = [x for x in c['corners'] if not x['unbounded'] and min(max(abs(a - b) for a, b in zip(x['w'], w)) for w in seen) > 0.02]
best = max(fresh, key=lambda x: x['delta'], default=None)
if best is None:
    # Every corner visited (one run dominates the others): the weight of an even simplex lattice
    # (steps of 1/$k_max) farthest from every visited weight.
    import itertools
    dim, h = len(seen[0]), $k_max
    lattice = [[c / h for c in combo] for combo in itertools.product(range(h + 1), repeat=dim) if sum(combo) == h]
    far = max(lattice, key=lambda w: min(max(abs(a - b) for a, b in zip(w, v)) for v in seen))
    if min(max(abs(a - b) for a, b in zip(far, v)) for v in seen) <= 0.02:
        print('')
    else:
        print('every corner visited; the lattice weight farthest from the visited ones', file=sys.stderr)
        print(weights_text(far))
else:
    if best['delta'] <= 1e-9 * scale:
        print('no corner promises an improvement; the one that loses least, not yet visited', file=sys.stderr)
    print(weights_text(best['w']))
")
      if [ -z "$w" ]; then
        echo "OLS done on $env seed $seed after $((k - 1)) runs: every corner and lattice weight visited; $((k_max - k + 1)) x $steps steps left unspent"
        break
      fi
    fi
    line="$env $label $seed --algo ppo-linear --weights $w --steps $steps"
    echo "$line" >> "$record"
  fi
  printf '%s\n' "$line" > "runs/ols/$env-$seed-$k.jobs"
  bash scripts/matrix_run.sh "runs/ols/$env-$seed-$k.jobs" 1
  [ -f "$out/$env/$label/eval_seed$seed.json" ] || { echo "FAILED $line"; exit 1; }
done
