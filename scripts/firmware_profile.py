#!/usr/bin/env python3
"""Instructions by function from a QEMU trace of the controller firmware.

    MOW_QEMU_TRACE=/tmp/trace.log target/release/firmware-sim run --blob B --env humanoid \\
        --episodes 1 --ticks 3 --target cortex-m4f --json > /dev/null
    python3 scripts/firmware_profile.py /tmp/trace.log --ticks 3

QEMU's `-d in_asm,exec,nochain` log holds each translated block's instructions once (`IN:
symbol`, then one line per instruction) and a `Trace` line for every execution of a block.
Executions times block length, summed per symbol, is the number of instructions each function
executed over the run: boot (decoding the blob, painting the stack) and the serve loop's
framing included, so the per-tick rows are the functions a tick runs. With `--ticks N` the
table also gives each function's share per tick. Standard library only (names demangled by
`llvm-cxxfilt` when it is installed).
"""
import collections
import re
import shutil
import subprocess
import sys


def demangle(names):
    """Rust symbol names readable, through LLVM's demangler when one is installed."""
    tool = next((t for t in ("llvm-cxxfilt", "llvm-cxxfilt-22", "rustfilt") if shutil.which(t)), None)
    if not tool:
        return names
    out = subprocess.run([tool], input="\n".join(names), capture_output=True, text=True)
    lines = out.stdout.splitlines()
    return lines if out.returncode == 0 and len(lines) == len(names) else names


def main():
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        sys.exit(__doc__)
    path, ticks, top = args[0], None, 25
    if "--ticks" in args:
        ticks = int(args[args.index("--ticks") + 1])
    if "--top" in args:
        top = int(args[args.index("--top") + 1])
    length, symbol, runs = {}, {}, collections.Counter()
    start, sym = None, "?"
    insn = re.compile(r"0x([0-9a-f]+):")
    with open(path, errors="replace") as f:
        for line in f:
            if line.startswith("IN:"):
                start, sym = None, line[3:].strip() or "?"
            elif line.startswith("Trace"):
                runs[int(line.split("[", 1)[1].split("/")[1], 16)] += 1
            else:
                m = insn.match(line)
                if m:
                    if start is None:
                        start = int(m.group(1), 16)
                        symbol[start], length[start] = sym, 0
                    length[start] += 1
    by = collections.Counter()
    for pc, n in runs.items():
        by[symbol.get(pc, "?")] += n * length.get(pc, 0)
    total = sum(by.values())
    print(f"{total} instructions in {sum(runs.values())} block executions")
    head = "instructions" + ("  per tick" if ticks else "")
    print(f"{head:>24}  function")
    rows = by.most_common(top)
    for (s, n), name in zip(rows, demangle([s for s, _ in rows])):
        per = f"  {n / ticks:>10.0f}" if ticks else ""
        print(f"{n:>12}{per}  {name[:100]}")


if __name__ == "__main__":
    main()
