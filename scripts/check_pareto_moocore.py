#!/usr/bin/env python3
"""Checks `mow-train pareto` against moocore (an independent exact hypervolume and
nondominated-set implementation, C inside) on generated cases: 2 to 8 objectives, ties and
equal points, points behind the reference, up to 200 points. Run by hand; the test suite does
not need moocore.

    python3 -m venv /tmp/mooenv && /tmp/mooenv/bin/pip install moocore
    /tmp/mooenv/bin/python scripts/check_pareto_moocore.py [target/release/mow-train]
"""
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time

import numpy as np
import moocore

# As scripts/bins.sh: MOW_BIN_DIR, else Cargo's release folder (CARGO_TARGET_DIR or target/).
_bin_dir = os.environ.get("MOW_BIN_DIR") or os.path.join(os.environ.get("CARGO_TARGET_DIR", "target"), "release")
mow = sys.argv[1] if len(sys.argv) > 1 else os.path.join(_bin_dir, "mow-train")
rng = random.Random(2026)
cases = 0
worst = 0.0
slowest = 0.0
for m in range(2, 9):
    for n in [1, 3, 10, 40, 200]:
        for kind in ["grid", "uniform", "sphere"]:
            pts = []
            for _ in range(n):
                if kind == "grid":  # ties, equal points, points on and behind the reference
                    v = [rng.randint(-2, 5) * 0.5 for _ in range(m)]
                elif kind == "uniform":
                    v = [rng.uniform(-0.3, 1.0) for _ in range(m)]
                else:  # mutually undominated
                    v = [rng.uniform(0.01, 1.0) for _ in range(m)]
                    s = math.sqrt(sum(x * x for x in v))
                    v = [x / s for x in v]
                pts.append(v)
            ref = [0.0] * m
            w = [[rng.random() for _ in range(m)] for _ in range(5)]
            with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
                json.dump({"points": pts, "reference": ref, "utility_weights": w}, f)
            t = time.perf_counter()
            out = json.loads(subprocess.run([mow, "pareto", "--input", f.name, "--json"], check=True, capture_output=True, text=True).stdout)
            took = time.perf_counter() - t
            slowest = max(slowest, took)
            x = np.array(pts)
            # moocore minimises: negate. Its hv() counts only points strictly better than the
            # reference, as the contract does.
            hv = moocore.hypervolume(-x, ref=-np.array(ref))
            nd = sorted(np.nonzero(moocore.is_nondominated(-x, keep_weakly=True))[0].tolist())
            eum = float(np.mean([max(float(np.dot(wi, p)) for p in pts) for wi in w]))
            rel = abs(out["hypervolume"] - hv) / max(1.0, abs(hv))
            worst = max(worst, rel)
            assert rel < 1e-9, (m, n, kind, out["hypervolume"], hv)
            assert out["undominated"] == nd, (m, n, kind, out["undominated"], nd)
            assert abs(out["eum"] - eum) < 1e-9, (out["eum"], eum)
            cases += 1
print(f"{cases} cases, 2-8 objectives, up to 200 points: hypervolume within {worst:.1e} (relative) of moocore "
      f"{moocore.__version__}, undominated sets and EUM equal; slowest call {slowest:.2f} s")
