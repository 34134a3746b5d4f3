#!/usr/bin/env python3
"""The front of one preference-conditioned run (`--algo ppo-pref`): evaluates the
run's last checkpoint at each weight vector of the env's linear front (the `ppo-linear` lines
of docs/results/matrix/jobs.txt, 11 on Humanoid, 8 on HumanoidStandup) through
`mow-train eval --run RUN --preference W`, and sets each result beside the separately trained
linear policy of that weight (docs/results/matrix/ENV/LABEL/eval_seed*.json, the mean over its
seeds, as `summary` takes it): both objective vectors and the scalarised value w . v of each
(raw objective means, as the issue states it), then the hypervolume of both fronts above
docs/results/matrix/reference.json (the linear one of its undominated policies).

    python3 scripts/pref_front.py RUN_DIR [--episodes 20] [--out DIR] [--matrix LABEL] [--bin target/release/mow-train]
    python3 scripts/pref_front.py --table LABEL

--table LABEL evaluates nothing: it reads the committed front_seedS.json files of LABEL on each
env and prints, per seed and for the front of the seeds' mean points, the HV and its ratio to
the linear front's, and how many weights have w . v more than 10% below the linear policy's
(relative gap (one - linear) / |linear| under -0.1, as summary's `relative_gap`).

With --out, writes DIR/eval_<label>.json per weight (the eval JSON plus "preference") and
DIR/front.json (every row of the table). With --matrix LABEL, writes the run's front as
docs/results/matrix/ENV/LABEL/front_seedS.json (S the run's seed), which `mow-train summary`
reads as that seed's front: {"run", "env", "episodes", "points": [{"label", "preference",
"objectives": {NAME: {"mean", "std"}}}]}. Stdlib only; run by hand.
"""
import argparse
import itertools
import json
import math
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def dominates(p, q):
    return all(a >= b for a, b in zip(p, q)) and any(a > b for a, b in zip(p, q))


def hypervolume(points, ref):
    """Inclusion-exclusion over the boxes [ref, p] of the points beyond ref (a dozen points)."""
    pts = [p for p in points if all(a > r for a, r in zip(p, ref))]
    total = 0.0
    for k in range(1, len(pts) + 1):
        for subset in itertools.combinations(pts, k):
            total += (-1) ** (k + 1) * math.prod(min(c) - r for c, r in zip(zip(*subset), ref))
    return total


def linear_front(env):
    """(label, weights) of the env's ppo-linear cells, in jobs.txt order."""
    seen = {}
    for line in (ROOT / "docs/results/matrix/jobs.txt").read_text().splitlines():
        f = line.split()
        if len(f) < 4 or f[0].startswith("#") or f[0] != env or "ppo-linear" not in f:
            continue
        w = f[f.index("--weights") + 1]
        seen.setdefault(f[1], [float(x) for x in w.split(",")])
    return list(seen.items())


def linear_means(env, label, order):
    """The mean over seeds of a linear cell's eval means, in `order` (None if not trained)."""
    files = sorted((ROOT / "docs/results/matrix" / env / label).glob("eval_seed*.json"))
    if not files:
        return None
    les = [json.loads(f.read_text())["objectives"] for f in files]
    return [sum(le[o]["mean"] for le in les) / len(les) for o in order]


def table(label):
    """The committed fronts of LABEL, per env: per seed and for the mean points."""
    refs = json.loads((ROOT / "docs/results/matrix/reference.json").read_text())
    for env, ref in refs.items():
        files = sorted((ROOT / "docs/results/matrix" / env / label).glob("front_seed*.json"),
                       key=lambda f: int(f.stem.removeprefix("front_seed")))
        if not files:
            continue
        order = ref["objectives"]
        lin = {l: linear_means(env, l, order) for l, _ in linear_front(env)}
        lin_points = [p for p in lin.values() if p is not None]
        lin_front = [p for p in lin_points if not any(dominates(q, p) for q in lin_points)]
        hv_lin = hypervolume(lin_front, ref["reference"])
        print(f"{env} {label}: the {len(lin_points)} linear policies' front HV {hv_lin:.6g}")
        print(f"{'seed':<6} {'HV':>10} {'of linear':>10} {'weights >10% below':>20}")
        per_seed = []
        for f in files:
            doc = json.loads(f.read_text())
            pts = {p["label"]: [p["objectives"][o]["mean"] for o in order] for p in doc["points"]}
            per_seed.append(pts)
            hv = hypervolume(list(pts.values()), ref["reference"])
            below = gaps_below(pts, lin, dict(linear_front(env)))
            print(f"{f.stem.removeprefix('front_'):<6} {hv:>10.6g} {hv / hv_lin:>10.3f} "
                  f"{len(below):>3} of {len(pts)}: {' '.join(below)}")
        mean = {l: [sum(s[l][k] for s in per_seed) / len(per_seed) for k in range(len(order))] for l in per_seed[0]}
        hv = hypervolume(list(mean.values()), ref["reference"])
        below = gaps_below(mean, lin, dict(linear_front(env)))
        print(f"{'mean':<6} {hv:>10.6g} {hv / hv_lin:>10.3f} {len(below):>3} of {len(mean)}: {' '.join(below)}")


def gaps_below(points, lin, weights):
    """The labels whose w . v is more than 10% below the linear policy's."""
    out = []
    for l, v in points.items():
        if lin.get(l) is None:
            continue
        one, other = (sum(a * b for a, b in zip(weights[l], x)) for x in (v, lin[l]))
        if (one - other) / abs(other) < -0.1:
            out.append(l)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run", nargs="?")
    ap.add_argument("--table", metavar="LABEL")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--out")
    ap.add_argument("--matrix", metavar="LABEL")
    # As scripts/bins.sh: MOW_BIN_DIR, else Cargo's release folder (CARGO_TARGET_DIR or target/).
    bin_dir = os.environ.get("MOW_BIN_DIR") or str(ROOT / os.environ.get("CARGO_TARGET_DIR", "target") / "release")
    ap.add_argument("--bin", default=os.path.join(bin_dir, "mow-train"))
    a = ap.parse_args()
    if a.table:
        return table(a.table)
    if not a.run:
        ap.error("give a run folder, or --table LABEL")
    cfg = json.loads((pathlib.Path(a.run) / "config.json").read_text())
    if cfg.get("algo") != "ppo-pref":
        sys.exit(f"error: {a.run} is a {cfg.get('algo')} run, not ppo-pref")
    env = cfg["env"]
    front = linear_front(env)
    if not front:
        sys.exit(f"error: no ppo-linear cells for {env} in docs/results/matrix/jobs.txt")
    out = pathlib.Path(a.out) if a.out else None
    if out:
        out.mkdir(parents=True, exist_ok=True)
    rows, points = [], []
    for label, w in front:
        pref = ",".join(f"{x:g}" for x in w)
        r = subprocess.run(
            [a.bin, "eval", "--run", a.run, "--episodes", str(a.episodes), "--json", "--preference", pref],
            capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"error: eval at {pref}: {r.stderr.strip()}")
        ev = json.loads(r.stdout)
        names = list(ev["objectives"])
        # The env's objective order (reference.json's, as summary's).
        order = json.loads((ROOT / "docs/results/matrix/reference.json").read_text())[env]["objectives"]
        if sorted(order) != sorted(names):
            sys.exit(f"error: eval's objectives {names} are not reference.json's {order}")
        v = [ev["objectives"][o]["mean"] for o in order]
        # The linear policy of this weight: its cell's mean over seeds, as `summary` takes it.
        lin = linear_means(env, label, order)
        s_pref = sum(x * y for x, y in zip(w, v))
        s_lin = sum(x * y for x, y in zip(w, lin)) if lin else None
        rows.append({"label": label, "preference": w, "objectives": order, "pref": v, "linear": lin,
                     "wv_pref": s_pref, "wv_linear": s_lin})
        points.append({"label": label, "preference": w, "objectives": ev["objectives"]})
        if out:
            ev["preference"] = w
            (out / f"eval_{label}.json").write_text(json.dumps(ev) + "\n")
    print(f"{a.run} (its last checkpoint; {cfg.get('total_steps')} steps planned), {env}, {a.episodes} episodes per weight")
    print(f"{'weight':<18} {'w.v one actor':>14} {'w.v linear':>12} {'ratio':>7}  one actor's objectives")
    for r in rows:
        ratio = f"{r['wv_pref'] / r['wv_linear']:.3f}" if r["wv_linear"] else "-"
        lin = f"{r['wv_linear']:.2f}" if r["wv_linear"] is not None else "-"
        objs = " ".join(f"{o}={x:.3f}" for o, x in zip(r["objectives"], r["pref"]))
        print(f"{r['label']:<18} {r['wv_pref']:>14.2f} {lin:>12} {ratio:>7}  {objs}")
    ref = json.loads((ROOT / "docs/results/matrix/reference.json").read_text())[env]
    if ref["objectives"] == rows[0]["objectives"]:
        lin_points = [r["linear"] for r in rows if r["linear"] is not None]
        lin_front = [p for p in lin_points if not any(dominates(q, p) for q in lin_points)]
        hv_one, hv_lin = hypervolume([r["pref"] for r in rows], ref["reference"]), hypervolume(lin_front, ref["reference"])
        print(f"HV above docs/results/matrix/reference.json: this run's front {hv_one:.6g}; the {len(lin_points)} "
              f"linear policies' front {hv_lin:.6g}; ratio {hv_one / hv_lin:.3f}")
    if out:
        (out / "front.json").write_text(json.dumps(rows, indent=1) + "\n")
    if a.matrix:
        dest = ROOT / "docs/results/matrix" / env / a.matrix / f"front_seed{cfg['seed']}.json"
        dest.parent.mkdir(parents=True, exist_ok=True)
        doc = {"run": str(a.run), "env": env, "episodes": a.episodes, "points": points}
        dest.write_text(json.dumps(doc) + "\n")
        print(f"wrote {dest.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
