#!/usr/bin/env python3
"""Recomputes docs/results/summary.json from the committed eval files, independently of mow-train.

Run by hand (no packages beyond Python's standard library):

    python3 scripts/check_summary.py [docs/results/matrix] [docs/results/summary.json]

For every env and method it reads each seed's `eval_seedS.json` (what `mow-train eval --json`
printed) and checks, against summary.json: the per-seed vectors (in the env's objective order),
their mean and sample standard deviation, each method's hypervolume (inclusion-exclusion over
all subsets of its seeds' points, a different method from mow's slicing recursion), the linear
front (the `ppo-linear` means no other `ppo-linear` mean dominates) and its hypervolume,
`dominated_by`, and each ppo-pref method's one-run fronts (`front_seedS.json`: the HV of their
mean points and of each seed's). Then it prints item 6's target as read from the file: whether PPO_MW's mean is
dominated by any method and whether HV(ppo-mw) >= HV(ppo-ccs). Exits 1 on any mismatch.
"""
import glob
import itertools
import json
import math
import os
import re
import sys

ORDER = {
    "humanoid": ["mel", "mer", "lvel", "qctrl", "qim"],
    "humanoid-standup": ["standup", "qctrl", "qim"],
}


def dominates(p, q):
    return all(a >= b for a, b in zip(p, q)) and any(a > b for a, b in zip(p, q))


def hv_inclusion_exclusion(points, ref):
    """Measure of the union of boxes [ref, p]: sum over non-empty subsets of (-1)^(|S|+1) times
    the box of their coordinate-wise minimum. Points not strictly beyond ref add nothing."""
    pts = [p for p in points if all(a > r for a, r in zip(p, ref))]
    total = 0.0
    for k in range(1, len(pts) + 1):
        for subset in itertools.combinations(pts, k):
            corner = [min(c) for c in zip(*subset)]
            total += (-1) ** (k + 1) * math.prod(c - r for c, r in zip(corner, ref))
    return total


def close(a, b, rel=1e-9):
    return abs(a - b) <= rel * max(1.0, abs(a), abs(b))


def main():
    results = sys.argv[1] if len(sys.argv) > 1 else "docs/results/matrix"
    summary = json.load(open(sys.argv[2] if len(sys.argv) > 2 else "docs/results/summary.json"))
    refs = json.load(open(os.path.join(results, "reference.json")))
    bad = []
    for env, objectives in ORDER.items():
        s = summary[env]
        if s["objectives"] != objectives:
            bad.append(f"{env}: objectives {s['objectives']}")
        ref = s["reference"]
        if refs[env]["objectives"] != objectives:
            bad.append(f"{env}: reference.json objectives {refs[env]['objectives']}")
        want_ref = refs[env]["reference"]
        if [float(x) for x in want_ref] != ref:
            bad.append(f"{env}: reference {ref} against reference.json {want_ref}")
        labels = sorted(os.path.basename(d) for d in glob.glob(os.path.join(results, env, "*"))
                        if glob.glob(os.path.join(d, "eval_seed*.json")))
        # One training budget per comparison, as mow's summary keeps: the most common
        # total_steps over the methods (the smaller on a tie); the 3M-step runs sit apart.
        steps = {l: json.load(open(sorted(glob.glob(os.path.join(results, env, l, "config_seed*.json")))[0]))["total_steps"]
                 for l in labels}
        counts = {}
        for v in steps.values():
            counts[v] = counts.get(v, 0) + 1
        budget = max(sorted(counts), key=lambda v: (counts[v], -v))
        all_steps = steps
        labels = [l for l in labels if steps[l] == budget]
        if sorted(s["methods"]) != labels:
            bad.append(f"{env}: methods {sorted(s['methods'])} against the folders {labels}")
        means = {}
        for label in labels:
            files = glob.glob(os.path.join(results, env, label, "eval_seed*.json"))
            seeds = sorted(int(re.search(r"seed(\d+)", f).group(1)) for f in files)
            rows = []
            for seed in seeds:
                e = json.load(open(os.path.join(results, env, label, f"eval_seed{seed}.json")))
                rows.append([e["objectives"][o]["mean"] for o in objectives])
            m = s["methods"].get(label, {})
            mean = [sum(c) / len(c) for c in zip(*rows)]
            std = [math.sqrt(sum((x - mu) ** 2 for x in c) / (len(c) - 1)) if len(c) > 1 else 0.0
                   for c, mu in zip(zip(*rows), mean)]
            means[label] = mean
            if m.get("seeds") != seeds or m.get("per_seed") != rows:
                bad.append(f"{env}/{label}: seeds or per_seed differ from the eval files")
            if not all(map(close, mean, m.get("mean", []))) or len(m.get("mean", [])) != len(mean):
                bad.append(f"{env}/{label}: mean")
            if not all(close(a, b, 1e-6) or abs(a - b) < 1e-12 for a, b in zip(std, m.get("std", []))):
                bad.append(f"{env}/{label}: std")
            hv = hv_inclusion_exclusion(rows, ref)
            if not close(hv, s["hypervolume"].get(label, float("nan")), 1e-9):
                bad.append(f"{env}/{label}: HV {hv} against {s['hypervolume'].get(label)}")
        for label in labels:
            by = sorted(o for o in labels if o != label and dominates(means[o], means[label]))
            if sorted(s["dominated_by"].get(label, [])) != by:
                bad.append(f"{env}/{label}: dominated_by {s['dominated_by'].get(label)} against {by}")
        linear = [l for l in labels if s["methods"][l]["algo"] == "ppo-linear"]
        front = sorted(l for l in linear if not any(dominates(means[o], means[l]) for o in linear if o != l))
        if sorted(s["front"]["members"]) != front:
            bad.append(f"{env}: front {s['front']['members']} against {front}")
        fhv = hv_inclusion_exclusion([means[l] for l in front], ref)
        if not close(fhv, s["front"]["hypervolume"], 1e-9):
            bad.append(f"{env}: front HV {fhv} against {s['front']['hypervolume']}")
        print(f"{env}: {len(labels)} methods, {sum(len(s['methods'][l]['seeds']) for l in labels)} cells, "
              f"front {len(front)} of {len(linear)} linear weight vectors, front HV {fhv:.6g}")
        # A ppo-pref method whose every seed has a front_seedS.json: one run per seed evaluated at
        # the linear front's weights, its HV recomputed from those files.
        def check_pref(label, seeds, pf, where):
            fronts = [os.path.join(results, env, label, f"front_seed{x}.json") for x in seeds]
            if not all(os.path.exists(f) for f in fronts):
                if pf is not None:
                    bad.append(f"{env}/{label}: {where} without a front file for every seed")
                return
            per_seed = [[[pt["objectives"][o]["mean"] for o in objectives] for pt in json.load(open(f))["points"]]
                        for f in fronts]
            mean = [[sum(c) / len(c) for c in zip(*pts)] for pts in zip(*per_seed)]
            hv = hv_inclusion_exclusion(mean, ref)
            seed_hv = [hv_inclusion_exclusion(pts, ref) for pts in per_seed]
            if pf is None or not close(hv, pf["hypervolume"], 1e-9) \
                    or not all(close(a, b, 1e-9) for a, b in zip(seed_hv, pf["per_seed_hv"])):
                bad.append(f"{env}/{label}: {where} HV {hv} / {seed_hv} against "
                           f"{pf and pf['hypervolume']} / {pf and pf['per_seed_hv']}")
            print(f"  {label}: one run per seed at {len(mean)} weights, seeds {seeds}: front HV {hv:.6g} "
                  f"({hv / fhv:.3f} of the linear front's), per seed {', '.join(f'{x:.6g}' for x in seed_hv)}"
                  + (f" [{steps[label]} steps]" if steps[label] != budget else ""))
        for label in labels:
            check_pref(label, s["methods"][label]["seeds"], s["methods"][label].get("pref_front"), "pref_front")
        # The ppo-pref methods of another budget: only their fronts, under pref_fronts_other_budget.
        other = s.get("pref_fronts_other_budget", {})
        for label in sorted(all_steps):
            if all_steps[label] == budget:
                continue
            cfg = json.load(open(sorted(glob.glob(os.path.join(results, env, label, "config_seed*.json")))[0]))
            files = glob.glob(os.path.join(results, env, label, "eval_seed*.json"))
            seeds = sorted(int(re.search(r"seed(\d+)", f).group(1)) for f in files)
            has_fronts = all(os.path.exists(os.path.join(results, env, label, f"front_seed{x}.json")) for x in seeds)
            if cfg.get("algo") != "ppo-pref" or not has_fronts:
                if label in other:
                    bad.append(f"{env}/{label}: in pref_fronts_other_budget without being a ppo-pref with fronts")
                continue
            if other.get(label, {}).get("seeds") != seeds:
                bad.append(f"{env}/{label}: pref_fronts_other_budget seeds {other.get(label, {}).get('seeds')} against {seeds}")
            check_pref(label, seeds, other.get(label, {}).get("pref_front"), "pref_fronts_other_budget")
        if "ppo-mw" in means and "ppo-ccs" in means:
            by = s["dominated_by"]["ppo-mw"]
            hv_mw, hv_ccs = s["hypervolume"]["ppo-mw"], s["hypervolume"]["ppo-ccs"]
            print(f"  item 6: ppo-mw ({len(s['methods']['ppo-mw']['seeds'])} seeds) dominated by "
                  f"{', '.join(by) if by else 'no method'}; HV(ppo-mw) {hv_mw:.6g} "
                  f"{'>=' if hv_mw >= hv_ccs else '<'} HV(ppo-ccs) {hv_ccs:.6g}: "
                  f"{'met' if not by and hv_mw >= hv_ccs else 'NOT met'}")
    for b in bad:
        print("MISMATCH", b)
    print("summary.json agrees with the eval files" if not bad else f"{len(bad)} mismatches")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
