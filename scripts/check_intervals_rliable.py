#!/usr/bin/env python3
"""Cross-checks summary.json's interval estimates with the rliable package (PyPI), run by hand:

    pip install rliable 'pandas<3'      # arch, which rliable uses, does not import under pandas 3
    python3 scripts/check_intervals_rliable.py [docs/results/summary.json]   # ~20 minutes

For every method with at least 2 seeds: each objective's IQM (rliable's `aggregate_iqm` on the
seeds as runs of one task) and its 95% interval (`get_interval_estimates`, percentile method,
stratified bootstrap, 10,000 resamples), the per-seed HV's IQM and interval; for every pair of
`probability_of_improvement`, rliable's probability of improvement and its interval (its
independent stratified bootstrap). Point estimates must agree to 1e-9; the intervals are Monte
Carlo estimates from two different generators, so their endpoints are compared relative to the
interval's width. Prints the largest differences; exit 1 if a point estimate differs.
"""
import json
import sys

import numpy as np
from rliable import library as rly
from rliable import metrics


def iqm_ci(scores, seed):
    """rliable's IQM and 95% interval for one method's seeds (runs) on one task."""
    x = np.asarray(scores, dtype=float).reshape(-1, 1)
    point, ci = rly.get_interval_estimates(
        {"m": x}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=10000,
        random_state=np.random.RandomState(seed))
    return float(point["m"][0]), (float(ci["m"][0][0]), float(ci["m"][1][0]))


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "docs/results/summary.json"
    summary = json.load(open(path))
    worst_point, worst_ci, checked = 0.0, 0.0, 0
    worst_ci_at = ""
    for env, e in summary.items():
        names = e["objectives"]
        for label, m in e["methods"].items():
            seeds = m["per_seed"]
            if len(seeds) < 2:
                continue
            series = [(n, [p[k] for p in seeds], m["iqm"][k], m["ci95"][n]) for k, n in enumerate(names)]
            series.append(("hv", m["per_seed_hv"], m["hv_iqm"], m["hv_ci95"]))
            for name, xs, our_iqm, our_ci in series:
                point, ci = iqm_ci(xs, 0)
                worst_point = max(worst_point, abs(point - our_iqm) / max(1.0, abs(point)))
                width = max(ci[1] - ci[0], 1e-12)
                d = max(abs(ci[0] - our_ci[0]), abs(ci[1] - our_ci[1])) / width
                if d > worst_ci:
                    worst_ci, worst_ci_at = d, f"{env} {label} {name}: rliable {ci}, mow {tuple(our_ci)}"
                checked += 1
        for pair, probs in e.get("probability_of_improvement", {}).items():
            a, b = pair.split(" vs ")
            ma, mb = e["methods"][a], e["methods"][b]
            cols = [(k, n) for k, n in enumerate(names)] + [(None, "hv")]
            for k, n in cols:
                xa = ma["per_seed_hv"] if k is None else [p[k] for p in ma["per_seed"]]
                xb = mb["per_seed_hv"] if k is None else [p[k] for p in mb["per_seed"]]
                sx, sy = np.asarray(xa).reshape(-1, 1), np.asarray(xb).reshape(-1, 1)
                theirs = float(metrics.probability_of_improvement(sx, sy))
                worst_point = max(worst_point, abs(theirs - probs[n]))
                point, ci = rly.get_interval_estimates(
                    {"p": (sx, sy)}, metrics.probability_of_improvement, reps=5000,
                    random_state=np.random.RandomState(0))
                ours = e["probability_of_improvement_ci95"][pair][n]
                lo, hi = (float(x) for x in np.asarray(ci["p"]).ravel())
                d = max(abs(lo - ours[0]), abs(hi - ours[1]))
                if d > worst_ci and hi - lo > 0:
                    worst_ci, worst_ci_at = d, f"{env} {pair} {n}: rliable ({lo}, {hi}), mow {tuple(ours)}"
                checked += 1
    print(f"{checked} estimates checked against rliable")
    print(f"largest point-estimate difference (IQM relative, probability absolute): {worst_point:.3g}")
    print(f"largest interval-endpoint difference (relative to the interval's width; absolute for probabilities): {worst_ci:.3g}")
    print(f"  at {worst_ci_at}")
    sys.exit(1 if worst_point > 1e-9 else 0)


if __name__ == "__main__":
    main()
