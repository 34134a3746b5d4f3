#!/usr/bin/env bash
# Refactoring guard: trains a set of short runs (every algorithm and the flags that change the
# update) with two builds of mow-train and compares every update's metrics but the wall-clock
# fields, and the final checkpoints but `elapsed_s`. Run by hand before and after a change that
# must keep the numbers (ARCHITECTURE.md, "Invariants"):
#
#   cp target/release/mow-train /tmp/mow-train.before     # before the change
#   cargo build --release -p mow-train                    # after it
#   bash scripts/same_numbers.sh /tmp/mow-train.before target/release/mow-train
#
# Prints one line per run and exits 1 if any differs. ~1 minute on 2 idle cores.
set -euo pipefail
a="${1:?first mow-train binary}"; b="${2:?second mow-train binary}"
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
common=(--num-minibatches 4 --update-epochs 2 --checkpoint-every 1 --threads 2 --seed 3)
small=(--steps 1024 --num-envs 4 --num-steps 64)   # unless a run gives its own sizes
runs=(
  "ppo|--env humanoid --algo ppo --objective mer"
  "ppo-tanh-vclip|--env humanoid --algo ppo --objective mel --activation tanh --clip-vloss --ent-coef 0.01"
  "ppo-mw|--env humanoid --algo ppo-mw"
  "ppo-mw-paper|--env humanoid --algo ppo-mw --preset paper"
  "ppo-mw-rates|--env humanoid --algo ppo-mw --rates-continue-at-termination --whole-batch-rows"
  "ppo-ccs|--env humanoid --algo ppo-ccs"
  "ppo-linear|--env humanoid --algo ppo-linear --weights 0,0.8,0,0.1,0.1"
  "ppo-pref|--env humanoid --algo ppo-pref --pref-alpha 0.5"
  "ppo-pref-raw|--env humanoid --algo ppo-pref --pref-input raw"
  "standup-mw|--env humanoid-standup --algo ppo-mw"
  "mo-humanoid-ppo|--env mo-humanoid --algo ppo --objective velocity"
  # Standup never terminates: 1,536 steps per env cross the 1,000-step time limit (truncation
  # bootstrap, automatic reset mid-rollout).
  # 8 envs, the Humanoid default (matrix products of a step take the large-matrix path).
  "ppo-mw-8envs|--env humanoid --algo ppo-mw --steps 1536 --num-envs 8 --num-steps 64"
  "ppo-8envs-rates|--env humanoid --algo ppo-mw --rates-continue-at-termination --steps 1536 --num-envs 8 --num-steps 64"
  "standup-truncation|--env humanoid-standup --algo ppo-mw --steps 3072 --num-envs 2 --num-steps 512"
  # Env groups: two workers, each its own statistics and generator, on the two threads.
  "ppo-mw-groups|--env humanoid --algo ppo-mw --env-groups 2"
  "ppo-pref-groups|--env humanoid --algo ppo-pref --env-groups 2"
)
strip() {  # metrics without wall-clock fields; the checkpoint without elapsed_s
  python3 - "$1" <<'PY'
import json, sys
d = sys.argv[1]
drop = {"sps", "time_s", "rollout_s", "env_s", "update_s", "aols_s"}
for line in open(f"{d}/metrics.jsonl"):
    m = json.loads(line)
    print(json.dumps({k: v for k, v in m.items() if k not in drop}, sort_keys=True))
c = json.load(open(f"{d}/checkpoint.json"))
c.pop("elapsed_s", None)
print(json.dumps(c, sort_keys=True))
PY
}
# Compares two stripped runs; a checkpoint field only one build writes is reported, not a failure.
same() {
  python3 - "$1" "$2" <<'PY'
import json, sys
a, b = (open(p).read().splitlines() for p in sys.argv[1:3])
# A metric only one build writes (a new key) is reported, not compared; every other must match.
ma, mb = [json.loads(x) for x in a[:-1]], [json.loads(x) for x in b[:-1]]
new_metrics = sorted({k for x, y in zip(ma, mb) for k in set(x) ^ set(y)})
shared = lambda m: {k: v for k, v in m.items() if k not in new_metrics}
if len(ma) != len(mb) or any(shared(x) != shared(y) for x, y in zip(ma, mb)):
    n = next((i for i, (x, y) in enumerate(zip(ma, mb)) if shared(x) != shared(y)), min(len(ma), len(mb)))
    sys.exit(f"metrics differ from update {n + 1}")
ca, cb = json.loads(a[-1]), json.loads(b[-1])
new = [f"metric {k}" for k in new_metrics] + sorted(set(ca) ^ set(cb))
# A field of the config or the AOLS state only one build knows (a new flag at its default) is
# reported, not compared.
for part in ("config", "aols"):
    fa, fb = ca.get(part) or {}, cb.get(part) or {}
    new += sorted(f"{part}.{k}" for k in set(fa) ^ set(fb))
    for k in set(fa) ^ set(fb):
        fa.pop(k, None); fb.pop(k, None)
diff = [k for k in set(ca) & set(cb) if ca[k] != cb[k]]
if diff:
    sys.exit(f"checkpoint differs in {sorted(diff)}")
print(f"same ({len(a) - 1} updates and the checkpoint{'; fields in one build only: ' + ', '.join(new) if new else ''})")
PY
}
bad=0
for r in "${runs[@]}"; do
  name="${r%%|*}"; flags="${r#*|}"
  for which in a b; do
    bin=$a; [ "$which" = b ] && bin=$b
    # shellcheck disable=SC2086
    sizes=("${small[@]}"); case "$flags" in *--num-steps*) sizes=() ;; esac
    "$bin" train $flags "${sizes[@]}" "${common[@]}" --out "$work/$name.$which" >/dev/null 2>"$work/$name.$which.log" \
      || { echo "$name: $which failed: $(tail -1 "$work/$name.$which.log")"; bad=1; continue 2; }
    strip "$work/$name.$which" > "$work/$name.$which.txt"
  done
  if r=$(same "$work/$name.a.txt" "$work/$name.b.txt" 2>&1); then echo "$name: $r"; else echo "$name: DIFFERENT: $r"; bad=1; fi
done
exit $bad
