#!/usr/bin/env python3
"""The mutation-testing table of docs/RESULTS.md, from the lists in docs/results/mutants/.

Each run is a prefix with cargo-mutants' lists (`PREFIX_caught.txt`, `_missed.txt`,
`_timeout.txt`, `_unviable.txt`) and, where missed mutants were run again after new tests,
`_killed_after.txt` (caught then) and `_missed_after.txt` (still alive, each with its reason in
RESULTS). A timeout counts as caught, as cargo-mutants counts it. Prints one row per run and one
per crate or folder, the shares of viable mutants caught before and after the new tests.

    python3 scripts/mutants_table.py [--dir docs/results/mutants]
"""
import argparse
import os

# Rows: (label, prefixes). The `_partial` files are an earlier, stopped run of quant.rs that the
# whole-file run replaces, so no total counts them.
RUNS = [
    ("mow-policy", ["mow-policy"]),
    ("mow-core: signature.rs, objectives.rs", ["mow-core_signature_objectives"]),
    ("mow-core: nn.rs, blob/", ["mow-core_nn_blob"]),
    ("mow-core: quant.rs", ["mow-core_quant"]),
    ("**mow-core, every file**", ["mow-core_signature_objectives", "mow-core_nn_blob", "mow-core_quant"]),
    ("firmware-sim: core.rs (no host)", ["firmware-sim_core"]),
    ("mow-train: algo/normalize.rs", ["mow-train_normalize"]),
    ("mow-train: algo/ppo.rs (GAE, the update, its gradient, the metrics)", ["mow-train_ppo"]),
    # ols.rs runs in three round-robin shards (`--shard k/3 --sharding round-robin`), one a
    # session; a row counts the shards whose lists exist and says which.
    ("mow-train: algo/ols.rs", ["mow-train_ols_s0", "mow-train_ols_s1", "mow-train_ols_s2"]),
    ("**mow-train: algo/, every run**",
     ["mow-train_normalize", "mow-train_ppo", "mow-train_ols_s0", "mow-train_ols_s1", "mow-train_ols_s2"]),
]

SHARDS = {"mow-train_ols_s0": "shard 0/3", "mow-train_ols_s1": "shard 1/3", "mow-train_ols_s2": "shard 2/3"}


def lines(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [x.strip() for x in f if x.strip()]


def counts(d, prefix):
    get = lambda kind: lines(os.path.join(d, f"{prefix}_{kind}.txt"))
    c = {k: get(k) for k in ["caught", "missed", "timeout", "unviable", "killed_after", "missed_after"]}
    if not (c["caught"] or c["missed"] or c["unviable"]):
        return None
    killed, alive = set(c["killed_after"]), set(c["missed_after"])
    missed = set(c["missed"])
    # Every mutant run again is one of the first run's missed ones.
    assert killed <= missed and alive <= missed and not (killed & alive), prefix
    return {
        "total": len(c["caught"]) + len(c["missed"]) + len(c["timeout"]) + len(c["unviable"]),
        "unviable": len(c["unviable"]),
        "caught": len(c["caught"]),
        "timeout": len(c["timeout"]),
        "missed": len(missed),
        # Missed ones not run again stay missed.
        "missed_after": len(missed) - len(killed),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", default=os.path.join(os.path.dirname(__file__), "..", "docs", "results", "mutants"))
    a = ap.parse_args()
    print("| crate: files | mutants | unviable | caught (+ timeouts) | missed | caught of viable "
          "| missed after the new tests | caught of viable after |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for label, prefixes in RUNS:
        found = [(p, counts(a.dir, p)) for p in prefixes]
        parts = [c for p, c in found if c is not None]
        if not parts:
            continue
        shards = [SHARDS[p] for p, c in found if c is not None and p in SHARDS]
        if shards and len(shards) < 3:
            label += " (ols.rs: " + ", ".join(shards) + ")"
        s = {k: sum(p[k] for p in parts) for k in parts[0]}
        viable = s["total"] - s["unviable"]
        before = (s["caught"] + s["timeout"]) / viable
        after = (viable - s["missed_after"]) / viable
        print(f"| {label} | {s['total']} | {s['unviable']} | {s['caught']} + {s['timeout']} | {s['missed']} "
              f"| {100 * before:.1f}% | {s['missed_after']} | {100 * after:.1f}% |")


if __name__ == "__main__":
    main()
