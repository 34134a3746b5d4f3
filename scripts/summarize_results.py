#!/usr/bin/env python3
"""Markdown tables of the learning experiments kept in docs/results/ (written by
scripts/learning.sh): per seed, the training episodic return at fixed step marks (mean of the
updates within +-5% of the mark), the training speed, and the deterministic evaluation of every
objective. Usage: python3 scripts/summarize_results.py docs/results/humanoid_mer_1000000
"""
import glob
import json
import os
import statistics
import sys


def curve_at(rows, step):
    near = [r["episodic_return"] for r in rows if r.get("episodic_return") is not None and abs(r["global_step"] - step) <= 0.05 * step]
    return statistics.mean(near) if near else None


def fmt(x, digits=1):
    return "-" if x is None else f"{x:.{digits}f}"


def w_table(folder, seeds):
    """For runs that keep W: the final W, and how much it still moves over the last quarter of
    the updates (mean over updates of the largest absolute change of an entry, and the largest
    standard deviation of an entry)."""
    for s in seeds:
        rows = [json.loads(l) for l in open(os.path.join(folder, f"metrics_seed{s}.jsonl"))]
        ws = [r["w"] for r in rows if r.get("w")]
        if len(ws) < 8:
            return
        tail = ws[len(ws) - len(ws) // 4:]
        k = len(tail[0])
        steps = [max(abs(a[i][j] - b[i][j]) for i in range(k) for j in range(k)) for a, b in zip(tail, tail[1:])]
        sd = max(statistics.pstdev([w[i][j] for w in tail]) for i in range(k) for j in range(k))
        dr = [r["delta_r"] for r in rows[len(rows) - len(rows) // 4:] if r.get("delta_r") is not None]
        if s == seeds[0]:
            print("\nW over the last quarter of the updates (max |change of an entry| per update, mean; largest std of an entry), "
                  "median Delta_r there, and the final W (rows: objectives):\n")
            print("| seed | mean max change | max std | Delta_r (median) | final W |")
            print("|---|---|---|---|---|")
        final = "; ".join(" ".join(f"{x:.2f}" for x in row) for row in ws[-1])
        print(f"| {s} | {statistics.mean(steps):.3f} | {sd:.3f} | {fmt(statistics.median(dr) if dr else None, 3)} | {final} |")


def main(folder):
    seeds = sorted(int(os.path.basename(p)[len("metrics_seed"):-len(".jsonl")]) for p in glob.glob(os.path.join(folder, "metrics_seed*.jsonl")))
    if not seeds:
        sys.exit(f"no metrics_seed*.jsonl in {folder}")
    marks = [100_000, 250_000, 500_000, 750_000, 1_000_000]
    print(f"Training episodic return (stochastic policy) of `{os.path.basename(folder)}`:\n")
    print("| seed | " + " | ".join(f"{m // 1000}k" for m in marks) + " | env steps/s (median) |")
    print("|---" * (len(marks) + 2) + "|")
    for s in seeds:
        rows = [json.loads(l) for l in open(os.path.join(folder, f"metrics_seed{s}.jsonl"))]
        sps = statistics.median(r["sps"] for r in rows)
        print(f"| {s} | " + " | ".join(fmt(curve_at(rows, m)) for m in marks) + f" | {sps:.0f} |")
    w_table(folder, seeds)
    evals = {}
    for s in seeds:
        p = os.path.join(folder, f"eval_seed{s}.json")
        if os.path.exists(p):
            evals[s] = json.load(open(p))
    if not evals:
        return
    names = list(next(iter(evals.values()))["objectives"].keys())
    n = next(iter(evals.values()))["episodes"]
    print(f"\nDeterministic evaluation, {n} episodes per seed (seeds 1000..{1000 + n - 1}), mean +- std:\n")
    print("| seed | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for s, e in evals.items():
        print(f"| {s} | " + " | ".join(f"{e['objectives'][k]['mean']:.3f} +- {e['objectives'][k]['std']:.3f}" for k in names) + " |")
    means = {k: [e["objectives"][k]["mean"] for e in evals.values()] for k in names}
    if len(evals) > 1:
        print("| all | " + " | ".join(f"{statistics.mean(v):.3f} +- {statistics.pstdev(v):.3f} (over seeds)" for v in means.values()) + " |")


if __name__ == "__main__":
    main(sys.argv[1])
