#!/usr/bin/env python3
"""Reads a run's TensorBoard event files back with the `tensorboard` package (PyPI; an
independent reader of the format) and compares every scalar with the run's metrics.jsonl.
Run by hand:

    pip install tensorboard
    python3 scripts/tensorboard_check.py RUN TBDIR

TBDIR is what `train --tensorboard TBDIR` or `tensorboard --run RUN --out TBDIR` wrote. Every
number of every metrics line (key path joined by "/") must be there at the line's
global_step, equal as float32; prints the counts and exits 1 on any difference.
"""
import json
import struct
import sys

from tensorboard.backend.event_processing import event_accumulator


def flat(prefix, v, out):
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return
    if isinstance(v, (int, float)):
        out[prefix] = float(v)
    elif isinstance(v, dict):
        for k, x in v.items():
            flat(f"{prefix}/{k}" if prefix else k, x, out)
    elif isinstance(v, list):
        for i, x in enumerate(v):
            flat(f"{prefix}/{i}" if prefix else str(i), x, out)


def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]


def main():
    run, tb = sys.argv[1], sys.argv[2]
    want = {}
    for line in open(f"{run}/metrics.jsonl"):
        if line.strip():
            m = json.loads(line)
            flat("", m, want.setdefault(m["global_step"], {}))
    acc = event_accumulator.EventAccumulator(tb, size_guidance={event_accumulator.SCALARS: 0})
    acc.Reload()
    tags = acc.Tags()["scalars"]
    got = {}
    for t in tags:
        for e in acc.Scalars(t):
            got.setdefault(e.step, {})[t] = e.value
    bad, compared = [], 0
    for step, metrics in want.items():
        for tag, x in metrics.items():
            y = got.get(step, {}).get(tag)
            compared += 1
            if y is None or y != f32(x):
                bad.append((step, tag, x, y))
    extra = sum(len(v) for v in got.values()) - compared
    print(f"{len(want)} updates, {compared} scalars compared under {len(tags)} tags, "
          f"{len(bad)} differ, {extra} in the event files beyond metrics.jsonl")
    for b in bad[:10]:
        print("  differs:", b)
    sys.exit(1 if bad or extra else 0)


if __name__ == "__main__":
    main()
