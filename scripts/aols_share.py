#!/usr/bin/env python3
"""AOLS's share of a run's update time, from its metrics.jsonl (to tell whether the bound on AOLS keeps its cost flat):
median `aols_s` over updates 50-100 and over the last 50, against the median update time
(the difference of consecutive `time_s`).

    python3 scripts/aols_share.py docs/results/matrix/humanoid/ppo-mw-3m/metrics_seed1.jsonl [--table]

With --table, also the medians of the update's parts in both windows, as docs/RESULTS.md's
tables of the 3M-step runs show them (`rollout_s`, `env_s`, `update_s`, `aols_s`,
`undominated`, `queue`, `episodic_length`).
"""
import json
import statistics as st
import sys

rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
windows = (("50-100", 50, 100), (f"last 50 ({len(rows) - 49}-{len(rows)})", len(rows) - 50, len(rows)))
dt = [None] + [rows[i]["time_s"] - rows[i - 1]["time_s"] for i in range(1, len(rows))]
print(f"{len(rows)} updates")
for name, a, b in (("50-100", 50, 100), ("last 50", len(rows) - 50, len(rows))):
    aols = st.median(r["aols_s"] for r in rows[a:b])
    upd = st.median(x for x in dt[a:b] if x is not None)
    print(f"updates {name}: median AOLS {aols:.3f} s, median update {upd:.2f} s, AOLS share {100 * aols / upd:.1f}%")
if "--table" in sys.argv[2:]:
    print("| updates | update s | rollout s (physics) | PPO update s | AOLS s | AOLS share | update / PPO update | S | Q | episode length |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, a, b in windows:
        def md(k):
            return st.median(r[k] for r in rows[a:b] if r.get(k) is not None)
        upd = st.median(x for x in dt[a:b] if x is not None)
        print(f"| {name} | {upd:.2f} | {md('rollout_s'):.2f} ({md('env_s'):.2f}) | {md('update_s'):.2f} | {md('aols_s'):.3f} "
              f"| {100 * md('aols_s') / upd:.1f}% | {upd / md('update_s'):.2f} | {md('undominated'):.0f} | {md('queue'):.0f} "
              f"| {md('episodic_length'):.0f} |")
