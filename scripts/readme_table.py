#!/usr/bin/env python3
"""Print the README's results table (the paper's methods) from docs/results/summary.json.

    python3 scripts/readme_table.py [docs/results/summary.json]

One row per env and paper method: its seed count, the main objective's interquartile mean with
its 95% bootstrap interval, the per-seed hypervolume's IQM and interval, and the probability that
a seed of the default PPO_MW (`ppo-mw-pinned`) beats a seed of the row's method on per-seed HV.
Every number is read from summary.json as `mow-train summary` wrote it; nothing is recomputed.
"""
import json
import sys

ROWS = {
    "humanoid": ("Humanoid", "mer", "MER", [("ppo-mer", "PPO on MER"), ("ppo-ccs", "PPO_CCS"),
                                             ("ppo-mw", "PPO_MW (unbounded)"), ("ppo-mw-pinned", "PPO_MW (default)")]),
    "humanoid-standup": ("Standup", "standup", "", [("ppo-standup", "PPO on Standup"), ("ppo-ccs", "PPO_CCS"),
                                                    ("ppo-mw", "PPO_MW (unbounded)"),
                                                    ("ppo-mw-pinned", "PPO_MW (default)")]),
}
DEFAULT = "ppo-mw-pinned"


def num(x):
    """Whole numbers from 1,000 up, thousands separated; one decimal below, as the README writes them."""
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:.1f}"


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "docs/results/summary.json"
    summary = json.load(open(path))
    print("| env | method | seeds | main objective | per-seed HV | P(PPO_MW default's seed beats it on HV) |")
    print("|---|---|---|---|---|---|")
    for env, (name, obj, prefix, rows) in ROWS.items():
        e = summary[env]
        for label, title in rows:
            m = e["methods"].get(label)
            if m is None:
                continue
            lo, hi = m["ci95"][obj]
            hlo, hhi = m["hv_ci95"]
            pre = f"{prefix} " if prefix else ""
            p = e["probability_of_improvement"].get(f"{DEFAULT} vs {label}", {}).get("hv")
            ptxt = f" {p:.2f} " if p is not None else " "
            print(f"| {name} | {title} | {len(m['seeds'])} | {pre}{num(m['iqm'][e['objectives'].index(obj)])} [{num(lo)}, {num(hi)}] "
                  f"| {m['hv_iqm']:,.0f} [{hlo:,.0f}, {hhi:,.0f}] |{ptxt}|")


if __name__ == "__main__":
    main()
