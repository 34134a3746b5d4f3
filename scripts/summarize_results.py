#!/usr/bin/env python3
"""Markdown tables of the learning experiments kept in docs/results/ (written by
scripts/learning.sh): per seed, the training episodic return at fixed step marks (mean of the
updates within +-5% of the mark), the training speed, and the deterministic evaluation of every
objective. Usage: python3 scripts/summarize_results.py docs/results/archive/humanoid_mer_1000000
       python3 scripts/summarize_results.py --compare FOLDER...   (one row per folder)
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


def compare(folders):
    """One row per folder: seeds, training return at 250k and 1M, the deterministic evaluation
    (mean over seeds, +- std over seeds when there are several) and, for runs with W, its
    movement over the last quarter (mean over updates of the largest change of an entry)."""
    names = None
    lines = []
    for folder in folders:
        seeds = sorted(int(os.path.basename(p)[len("metrics_seed"):-len(".jsonl")]) for p in glob.glob(os.path.join(folder, "metrics_seed*.jsonl")))
        evals = [json.load(open(os.path.join(folder, f"eval_seed{s}.json"))) for s in seeds if os.path.exists(os.path.join(folder, f"eval_seed{s}.json"))]
        if not evals:
            continue
        names = names or list(evals[0]["objectives"].keys())
        curves = [[json.loads(l) for l in open(os.path.join(folder, f"metrics_seed{s}.jsonl"))] for s in seeds]
        at = lambda step: [c for c in (curve_at(rows, step) for rows in curves) if c is not None]
        moves = []
        for rows in curves:
            ws = [r["w"] for r in rows if r.get("w")]
            if len(ws) >= 8:
                tail = ws[len(ws) - len(ws) // 4:]
                k = len(tail[0])
                moves.append(statistics.mean(max(abs(a[i][j] - b[i][j]) for i in range(k) for j in range(k)) for a, b in zip(tail, tail[1:])))
        def ms(xs, d=1):
            if not xs:
                return "-"
            return f"{statistics.mean(xs):.{d}f}" + (f" +- {statistics.pstdev(xs):.{d}f}" if len(xs) > 1 else "")
        cells = [ms([e["objectives"][k]["mean"] for e in evals], 3 if k not in ("mel", "mer", "standup", "velocity", "energy") else 1) for k in names]
        lines.append(f"| {os.path.basename(folder)} | {len(evals)} | {ms(at(250_000))} | {ms(at(1_000_000))} | " + " | ".join(cells) + f" | {ms(moves, 3)} |")
    print("| results folder | seeds | return at 250k | return at 1M | " + " | ".join(f"eval {k}" for k in names) + " | W movement |")
    print("|---" * (len(names) + 5) + "|")
    print("\n".join(lines))


if __name__ == "__main__":
    if sys.argv[1] == "--compare":
        compare(sys.argv[2:])
    else:
        main(sys.argv[1])
