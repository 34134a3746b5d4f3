#!/usr/bin/env python3
"""AOLS's share of a run's update time, from its metrics.jsonl (issue 21 item 2b):
median `aols_s` over updates 50-100 and over the last 50, against the median update time
(the difference of consecutive `time_s`).

    python3 scripts/aols_share.py docs/results/matrix/humanoid/ppo-mw-3m/metrics_seed1.jsonl
"""
import json
import statistics as st
import sys

rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
dt = [None] + [rows[i]["time_s"] - rows[i - 1]["time_s"] for i in range(1, len(rows))]
print(f"{len(rows)} updates")
for name, a, b in (("50-100", 50, 100), ("last 50", len(rows) - 50, len(rows))):
    aols = st.median(r["aols_s"] for r in rows[a:b])
    upd = st.median(x for x in dt[a:b] if x is not None)
    print(f"updates {name}: median AOLS {aols:.3f} s, median update {upd:.2f} s, AOLS share {100 * aols / upd:.1f}%")
