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

    python3 scripts/firmware_profile.py /tmp/trace.log --cycles --flash-bytes 141056

`--cycles` (Cortex-M4F traces) adds an estimate of the cycles the tick's networks take per
instruction (the functions of the kernels, mow-core's forward passes and mow-policy's; about 90%
of a tick's instructions, the rest inlined into the serve loop beside its framing; `--tick
REGEX` chooses others), by instruction class, from the Cortex-M4 Technical Reference Manual's counts:
data processing, multiplies and multiply-accumulates (SMLAD, SMULL) 1; a load or store 2, or
1 right after another (the M4 pipelines neighbouring loads and stores); LDRD/STRD 3; LDM, STM,
PUSH, POP, VLDM, VSTM, VPUSH, VPOP 1 + N (a POP into pc 3 more); a block-ending branch 3 (taken,
the pipeline refilled; one not taken costs 1, so this errs high); SDIV/UDIV 12 (their worst);
VMLA/VMLS/VFMA 3, VDIV/VSQRT 14, VLDR/VSTR 2, other FPU instructions 1. With `--flash-bytes N`
(the bytes of weights a tick reads from flash once, e.g. the blob's network tensors) it adds
the STM32F405's flash: 5 wait states at 168 MHz for every 16-byte line of them (its ART
accelerator's 8-line data cache cannot hold a stream read once a tick; instruction fetches of
the hot loops are taken as hits in its 64-line instruction cache). What the model leaves out:
bus contention, the write buffer, interrupt latency, and exact branch costs.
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


def cycles_of(line_mnemonic, operands, prev_mem):
    """The model's cycles for one instruction, and whether it is a load or store."""
    m = line_mnemonic.split(".")[0]
    base = m
    for cond in ("eq", "ne", "hs", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "cs", "cc"):
        if len(m) > 3 and m.endswith(cond) and not m.startswith(("vmls",)):
            base = m[: -len(cond)]
            break
    regs = operands.count(",") + 1 if "{" in operands else 0
    if "{" in operands:
        inner = operands[operands.index("{") + 1 : operands.index("}")]
        regs = 0
        for part in inner.split(","):
            part = part.strip()
            if "-" in part:
                a, b = part.split("-")
                regs += int(b.strip().lstrip("rsd")) - int(a.strip().lstrip("rsd")) + 1
            elif part:
                regs += 1
    if base in ("ldm", "ldmia", "stm", "stmia", "stmdb", "push", "vldm", "vldmia", "vstm", "vstmia", "vpush", "vpop"):
        return 1 + regs, False
    if base == "pop":
        return 1 + regs + (3 if "pc" in operands else 0), False
    if base in ("ldrd", "strd"):
        return 3, True
    if base.startswith(("ldr", "str")):
        return (1 if prev_mem else 2), True
    if base in ("vldr", "vstr"):
        return 2, True
    if base in ("sdiv", "udiv"):
        return 12, False
    if base in ("vdiv", "vsqrt"):
        return 14, False
    if base in ("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"):
        return 3, False
    if base in ("b", "bl", "bx", "blx", "cbz", "cbnz", "tbb", "tbh") or (base.startswith("b") and len(base) <= 3 and base not in ("bic", "bfi", "bfc")):
        return 3, False
    return 1, False


def main():
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        sys.exit(__doc__)
    path, ticks, top = args[0], None, 25
    if "--ticks" in args:
        ticks = int(args[args.index("--ticks") + 1])
    if "--top" in args:
        top = int(args[args.index("--top") + 1])
    cycles_on = "--cycles" in args
    flash_bytes = int(args[args.index("--flash-bytes") + 1]) if "--flash-bytes" in args else 0
    tick_re = re.compile(args[args.index("--tick") + 1] if "--tick" in args else
                         r"^(mow_qlayer_s8|mow_block8_f32|mow_core::quant|mow_core::nn|mow_policy::forward|<mow_policy::Policy)")
    length, symbol, runs, cyc = {}, {}, collections.Counter(), {}
    start, sym, prev_mem = None, "?", False
    insn = re.compile(r"0x([0-9a-f]+):\s+(?:[0-9a-f]{4,8}\s)+\s*(\S+)\s*(.*)")
    with open(path, errors="replace") as f:
        for line in f:
            if line.startswith("IN:"):
                start, sym, prev_mem = None, line[3:].strip() or "?", False
            elif line.startswith("Trace"):
                runs[int(line.split("[", 1)[1].split("/")[1], 16)] += 1
            else:
                m = insn.match(line)
                if m:
                    if start is None:
                        start = int(m.group(1), 16)
                        symbol[start], length[start], cyc[start] = sym, 0, 0
                    length[start] += 1
                    if cycles_on:
                        c, prev_mem = cycles_of(m.group(2), m.group(3), prev_mem)
                        cyc[start] += c
    by = collections.Counter()
    for pc, n in runs.items():
        by[symbol.get(pc, "?")] += n * length.get(pc, 0)
    total = sum(by.values())
    print(f"{total} instructions in {sum(runs.values())} block executions")
    head = "instructions" + ("  per tick" if ticks else "")
    print(f"{head:>24}  function")
    if cycles_on:
        names = dict(zip(by, demangle(list(by))))
        n_tick = c_tick = 0
        for pc, n in runs.items():
            if tick_re.search(names.get(symbol.get(pc, ""), symbol.get(pc, ""))):
                n_tick += n * length.get(pc, 0)
                c_tick += n * cyc.get(pc, 0)
        cpi = c_tick / max(n_tick, 1)
        print(f"cycle model: {n_tick} instructions of the tick's functions, {c_tick} cycles: {cpi:.3f} cycles an instruction")
        if flash_bytes:
            lines = -(-flash_bytes // 16)
            print(f"flash: {flash_bytes} bytes of weights a tick = {lines} lines x 5 wait states = {5 * lines} cycles a tick")
    rows = by.most_common(top)
    for (s, n), name in zip(rows, demangle([s for s, _ in rows])):
        per = f"  {n / ticks:>10.0f}" if ticks else ""
        print(f"{n:>12}{per}  {name[:100]}")


if __name__ == "__main__":
    main()
