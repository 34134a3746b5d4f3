#!/usr/bin/env python3
"""An adversarial battery against the built binaries; the suite runs its short
form (firmware-sim/tests/adversarial.rs), the long one is run by hand:

    cargo build --release --locked -p mow-train -p firmware-sim
    python3 scripts/adversarial.py [--seed N] [--variants N] [--budget-s S] [--short]

It tries classes of bad input and fault a user or an adversary can make, each with generated variants,
and counts, per class, the cases that ended as the exit-code table of the README says (2 for
bad input, 0 where the input is good), panics (exit 101 or "panicked at"), hangs (a timeout),
other wrong exit codes and lost data (a run file changed by a refused command, metrics with
an update twice). Prints one line per class and a total; exits 1 if anything but "as
expected" was seen. Bounded in time: every command has a timeout, the whole battery a budget.
Uses only the standard library; works in a temporary folder it deletes.
"""
import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# As scripts/bins.sh: MOW_BIN_DIR, else Cargo's release folder (CARGO_TARGET_DIR or target/).
BIN = os.environ.get("MOW_BIN_DIR") or os.path.join(ROOT, os.environ.get("CARGO_TARGET_DIR", "target"), "release")
MOW = os.path.join(BIN, "mow-train")
FW = os.path.join(BIN, "firmware-sim")
TINY = ["--env", "humanoid", "--steps", "512", "--num-envs", "2", "--num-steps", "256", "--num-minibatches", "2",
        "--update-epochs", "1", "--threads", "1"]


class Tally:
    def __init__(self):
        self.rows = {}

    def add(self, cls, outcome, detail=""):
        row = self.rows.setdefault(cls, {"as expected": 0, "panic": 0, "hang": 0, "wrong exit": 0, "lost data": 0,
                                         "accepted bad input": 0, "examples": []})
        row[outcome] += 1
        if outcome != "as expected" and len(row["examples"]) < 3:
            row["examples"].append(detail[:300])

    def bad(self):
        return sum(r[k] for r in self.rows.values()
                   for k in ("panic", "hang", "wrong exit", "lost data", "accepted bad input"))


def run(args, timeout=60, cwd=None):
    """(exit code or None on timeout, stderr)."""
    try:
        p = subprocess.run(args, capture_output=True, text=True, timeout=timeout, cwd=cwd, stdin=subprocess.DEVNULL)
        return p.returncode, p.stderr
    except subprocess.TimeoutExpired:
        return None, "timeout"


def judge(tally, cls, args, want, timeout=60):
    code, err = run(args, timeout)
    label = " ".join(os.path.basename(a) if os.path.isabs(a) else a for a in args)
    if code is None:
        tally.add(cls, "hang", label)
    elif code == 101 or "panicked at" in err:
        tally.add(cls, "panic", f"{label}: {err.strip().splitlines()[-1] if err.strip() else ''}")
    elif code not in (want if isinstance(want, tuple) else (want,)):
        tally.add(cls, "wrong exit", f"{label}: exit {code}, wanted {want}: {err.strip()[:200]}")
    else:
        tally.add(cls, "as expected")
    return code


def floats(rng, n):
    """Non-finite, huge, negative and out-of-range values, as a user could type them."""
    fixed = ["nan", "NaN", "inf", "-inf", "1e309", "-1e309", "1e300", "-1e300", "1e10", "-1e10", "-1", "-0.5"]
    gen = [f"{rng.choice([-1, 1]) * 10 ** rng.uniform(3, 308):.3e}" for _ in range(n)]
    return fixed + gen


def resealed(data):
    """A blob whose payload was edited in place, its CRC-32 (zlib's, at bytes 12..16) recomputed."""
    import zlib
    data = bytearray(data)
    data[12:16] = zlib.crc32(bytes(data[16:])).to_bytes(4, "little")
    return bytes(data)


def patched(good, old, new):
    """`good` with the first `old` replaced by `new` (same length), resealed."""
    assert len(old) == len(new) and old in good
    return resealed(good.replace(old, new, 1))


def round_two(tally, rng, a, work, runf, blob, good, over):
    """The second round of classes: redirected writes, sizes and devices, hand-edited state files,
    identity, control characters, summary inputs, exit codes, signals."""
    def same(path, before, cls, label):
        now = open(path, "rb").read() if os.path.exists(path) else None
        if now != before:
            tally.add(cls, "lost data", f"{label}: {os.path.basename(path)} changed")
        else:
            tally.add(cls, "as expected")

    # 9. Writes that cannot be redirected: a link planted at a temporary or at the output.
    cls = "redirected writes"
    ck = os.path.join(runf, "checkpoint.json")
    cfg = os.path.join(runf, "config.json")
    ck_before, cfg_before = open(ck, "rb").read(), open(cfg, "rb").read()
    for i in range(max(1, a.variants)):
        d = os.path.join(work, f"links{i}")
        os.makedirs(d, exist_ok=True)
        out = os.path.join(d, "o.blob")
        for tmp in (out + ".tmp", os.path.join(d, ".o.blob.tmp")):
            if not os.path.lexists(tmp):
                os.symlink(ck, tmp)
        judge(tally, cls, [MOW, "export", "--run", runf, "--out", out], 0)
        judge(tally, cls, [MOW, "summary", "--force", "--results", os.path.join(work, "none"), "--out",
                           os.path.join(d, "s.json")], 2)
        link = os.path.join(d, "l.blob")
        os.symlink(cfg, link)
        judge(tally, cls, [MOW, "export-random", "--force", "--out", link], 0)
        if os.path.islink(link):
            tally.add(cls, "lost data", "export-random --force wrote through a link")
    same(ck, ck_before, cls, "planted .tmp links")
    same(cfg, cfg_before, cls, "--force onto a link")
    # A run whose .lock is a link to another run's checkpoint is refused, the checkpoint kept.
    other = os.path.join(work, "lockrun")
    shutil.copytree(runf, other)
    os.remove(os.path.join(other, ".lock")) if os.path.lexists(os.path.join(other, ".lock")) else None
    os.symlink(ck, os.path.join(other, ".lock"))
    judge(tally, cls, [MOW, "resume", "--run", other], 2)
    same(ck, ck_before, cls, "a linked .lock")

    # 10. Sizes and devices: a device or a FIFO as any input is refused at once.
    cls = "sizes and devices"
    fifo = os.path.join(work, "fifo")
    os.mkfifo(fifo)
    for dev in ("/dev/zero", fifo):
        for args in ([MOW, "inspect", dev], [FW, "run", "--blob", dev, "--episodes", "1"],
                     [MOW, "eval", "--blob", dev], [MOW, "replay", "--fixture", dev],
                     [MOW, "pareto", "--input", dev], [MOW, "ccs", "--input", dev],
                     [MOW, "sweep", "--plan", dev, "--out", os.path.join(work, "swd")],
                     [MOW, "train", "--print-config", "--same-as", dev]):
            judge(tally, cls, args, 2, timeout=20)
    plan = os.path.join(work, "bigplan.json")
    json.dump({"env": "humanoid", "steps": 512, "threads": 1,
               "grid": {"seed": list(range(1, 1001)), "lr": list(range(1, 1001))}}, open(plan, "w"))
    judge(tally, cls, [MOW, "sweep", "--plan", plan, "--out", os.path.join(work, "swbig")], 2, timeout=20)
    pts = [[rng.random() for _ in range(12)] for _ in range(400)]
    path = os.path.join(work, "p12.json")
    json.dump({"points": pts, "reference": [0] * 12}, open(path, "w"))
    judge(tally, cls, [MOW, "pareto", "--input", path], 0, timeout=60)

    # 11. Hand-edited state files: refused naming the field, nothing written.
    cls = "hand-edited state"
    state = json.load(open(ck))
    edits = [
        lambda v: v["actor"]["params"].pop(),
        lambda v: v["critics"].pop(),
        lambda v: v["obs_rms"]["mean"].append(0.0),
        lambda v: v["ret_rms"].pop(),
        lambda v: v["actor_opt"]["m"].pop(),
        lambda v: v["action_low"].__setitem__(0, 5.0),
        lambda v: v["update"] and v.__setitem__("update", 10 ** 6),
    ]
    for i, edit in enumerate(edits[: 3 if a.short else None]):
        d = os.path.join(work, f"edit{i}")
        shutil.copytree(runf, d)
        v = json.loads(json.dumps(state))
        edit(v)
        json.dump(v, open(os.path.join(d, "checkpoint.json"), "w"))
        metrics_before = open(os.path.join(d, "metrics.jsonl"), "rb").read()
        for cmd in (["resume", "--run", d], ["export", "--run", d, "--out", os.path.join(d, "x.blob")],
                    ["bench-train", "--from-run", d, "--updates", "1"]):
            judge(tally, cls, [MOW, *cmd], 2, timeout=120)
        same(os.path.join(d, "metrics.jsonl"), metrics_before, cls, f"edit {i}")
    d = os.path.join(work, "cutmetrics")
    shutil.copytree(runf, d)
    lines = open(os.path.join(d, "metrics.jsonl")).read().splitlines(True)
    open(os.path.join(d, "metrics.jsonl"), "w").write("".join(lines[:1]))
    if len(lines) > 1:
        judge(tally, cls, [MOW, "resume", "--run", d], 2)

    # 12. Identity: a blob whose robot or objectives are not the plant's.
    cls = "identity"
    for old, new in ((b"qctrl", b"qcost"), (b"mer", b"mel"), (b"Humanoid-v5", b"Pendulum-v5")):
        path = os.path.join(work, f"id_{new.decode()}.blob")
        open(path, "wb").write(patched(good, old, new))
        judge(tally, cls, [MOW, "eval", "--episodes", "1", "--blob", path], 2)
        judge(tally, cls, [FW, "run", "--env", "humanoid", "--episodes", "1", "--ticks", "5", "--blob", path], 2)

    # 13. Control characters in a blob's strings never reach the terminal raw.
    cls = "control characters"
    for forged in (b"\n\x1b[", b"\x1b[2", b"\xe2\x80\xae"):
        path = os.path.join(work, "ctl.blob")
        open(path, "wb").write(patched(good, b"random", forged[:3] + b"dom"))
        code, err = run([MOW, "inspect", path])
        out = subprocess.run([MOW, "inspect", path], capture_output=True).stdout
        if b"\x1b" in out or b"\xe2\x80\xae" in out or out.count(b"\nsignature:") + out.startswith(b"signature:") > 1:
            tally.add(cls, "accepted bad input", f"inspect showed {forged!r} raw")
        else:
            tally.add(cls, "as expected")

    # 14. summary counts what is there.
    cls = "summary inputs"
    src = os.path.join(ROOT, "docs", "results", "matrix")
    res = os.path.join(work, "sumres")
    os.makedirs(os.path.join(res, "humanoid", "ppo-mw"))
    shutil.copy(os.path.join(src, "reference.json"), res)
    for f in ("config_seed1.json", "eval_seed1.json", "metrics_seed1.jsonl"):
        shutil.copy(os.path.join(src, "humanoid", "ppo-mw", f), os.path.join(res, "humanoid", "ppo-mw", f))
    out = os.path.join(work, "sum.json")
    judge(tally, cls, [MOW, "summary", "--force", "--results", res, "--out", out], 0)
    ev = open(os.path.join(res, "humanoid", "ppo-mw", "eval_seed1.json")).read()
    for name, body in (("eval_seed01.json", ev), ("eval_seed1.json.bak", ev),
                       ("eval_seed1.json", ev.replace('"mean":', '"mean":1e308,"x":', 1))):
        p = os.path.join(res, "humanoid", "ppo-mw", name)
        keep = open(p).read() if os.path.exists(p) else None
        open(p, "w").write(body)
        judge(tally, cls, [MOW, "summary", "--force", "--results", res, "--out", out], 2)
        if keep is None:
            os.remove(p)
        else:
            open(p, "w").write(keep)
    empty = os.path.join(work, "emptyres")
    os.makedirs(empty)
    shutil.copy(os.path.join(src, "reference.json"), empty)
    judge(tally, cls, [MOW, "summary", "--force", "--results", empty, "--out", out], 2)

    # 15. Exit codes by the table.
    cls = "exit codes"
    judge(tally, cls, [MOW, "keygen", "--out", "/sys/mow-keys"], 1)
    fix = json.load(open(os.path.join(ROOT, "tests", "fixtures", "hopper_v5.json")))
    for edit in (lambda f: f["steps"][2]["action"].pop(), lambda f: f.__setitem__("steps", [])):
        f = json.loads(json.dumps(fix))
        edit(f)
        path = os.path.join(work, "fix.json")
        json.dump(f, open(path, "w"))
        judge(tally, cls, [MOW, "replay", "--fixture", path], 2)
    judge(tally, cls, [MOW, "export-random", "--out", os.path.join(work, "a" * 251 + ".blob")], 2)
    judge(tally, cls, [MOW, "replay", "--tolerance", "nan", "--fixture",
                       os.path.join(ROOT, "tests", "fixtures", "hopper_v5.json")], 2)
    judge(tally, cls, [FW, "run", "--episodes", "1", "--preference", "1,0,0,0,0", "--blob", blob], 2)

    # 16. A signal: SIGINT saves and exits 130, the checkpoint and the metrics agree.
    cls = "signals"
    d = os.path.join(work, "sig")
    p = subprocess.Popen([MOW, "train", "--env", "hopper", "--steps", "409600", "--num-envs", "2", "--num-steps", "512",
                          "--threads", "1", "--checkpoint-every", "1000", "--out", d],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    t0 = time.time()
    while time.time() - t0 < 60:
        m = os.path.join(d, "metrics.jsonl")
        if os.path.exists(m) and open(m).read().count("\n") >= 2:
            break
        time.sleep(0.05)
    p.send_signal(2)
    try:
        code = p.wait(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
        code = None
    err = p.stderr.read()
    if code is None:
        tally.add(cls, "hang", "train after SIGINT")
    elif code != 130 or "mow-train resume --run" not in err:
        tally.add(cls, "wrong exit", f"train after SIGINT: exit {code}: {err.strip()[-200:]}")
    else:
        upd = json.load(open(os.path.join(d, "checkpoint.json")))["update"]
        n = open(os.path.join(d, "metrics.jsonl")).read().count("\n")
        tally.add(cls, "as expected" if n == upd else "lost data", f"checkpoint {upd}, metrics {n}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--variants", type=int, default=6, help="generated variants per class (beside the fixed ones)")
    ap.add_argument("--budget-s", type=float, default=900)
    ap.add_argument("--short", action="store_true",
                    help="the suite's form: one variant, every class but the slow races")
    a = ap.parse_args()
    if a.short:
        a.variants = 1
    for b in (MOW, FW):
        if not os.path.exists(b):
            sys.exit(f"{b} is missing: cargo build --release --locked -p mow-train -p firmware-sim")
    rng = random.Random(a.seed)
    tally = Tally()
    start = time.time()
    work = tempfile.mkdtemp(prefix="mow-adversarial-")
    try:
        over = lambda: time.time() - start > a.budget_s
        blob = os.path.join(work, "good.blob")
        assert run([MOW, "export-random", "--seed", "3", "--out", blob])[0] == 0
        good = open(blob, "rb").read()

        # 1. Blob bytes: truncations, flipped bytes, garbage; loaded by inspect and firmware-sim.
        for i in range(a.variants * 4):
            if over():
                break
            data = bytearray(good)
            kind = i % 3
            if kind == 0:
                data = data[: rng.randrange(len(data))]
            elif kind == 1:
                for _ in range(rng.randint(1, 4)):
                    data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            else:
                data = bytearray(rng.randbytes(rng.randint(0, 2 * len(good))))
            path = os.path.join(work, f"bad{i}.blob")
            open(path, "wb").write(data)
            judge(tally, "blob bytes (inspect)", [MOW, "inspect", path], 2)
            judge(tally, "blob bytes (firmware-sim)", [FW, "run", "--blob", path, "--episodes", "1", "--ticks", "5"], 2)

        # 2. Float flags of train: refused at parse, nothing written.
        # Each flag's accepted range as train documents it (a value inside may train, exit 0, or
        # fail at run time, exit 1, e.g. an entropy bonus of 1e10; outside it must be exit 2).
        positive = lambda x: 0 < x < float("inf")
        train_flags = {"--init-log-std": lambda x: -10 <= x <= 2, "--learning-rate": positive,
                       "--gamma": lambda x: 0 <= x <= 1, "--gae-lambda": lambda x: 0 <= x <= 1,
                       "--clip-coef": positive, "--ent-coef": lambda x: 0 <= x < float("inf"),
                       "--vf-coef": lambda x: 0 <= x < float("inf"), "--max-grad-norm": positive,
                       "--w-beta": lambda x: 0 < x <= 1, "--aols-eps": lambda x: 0 <= x < float("inf"),
                       "--marginal-floor": lambda x: 0 <= x <= 1, "--adam-eps": positive}
        for flag, accepted in (list(train_flags.items())[:2] if a.short else train_flags.items()):
            for v in rng.sample(floats(rng, a.variants), 2 if a.short else min(6, 12 + a.variants)):
                if over():
                    break
                out = os.path.join(work, "t")
                shutil.rmtree(out, ignore_errors=True)
                algo = ["--algo", "ppo-mw"] if flag in ("--w-beta", "--aols-eps", "--marginal-floor") else []
                x = float(v)
                # PPO's own flags are f32: beyond 3.4e38 a value reads as infinite, and is refused.
                f32 = flag not in ("--w-beta", "--aols-eps", "--marginal-floor")
                fits = not f32 or abs(x) <= 3.4028235e38
                want = (0, 1) if x == x and fits and accepted(x) else 2
                code = judge(tally, "train float flags", [MOW, "train", *TINY, *algo, f"{flag}={v}", "--out", out], want)
                if code == 2 and os.path.exists(os.path.join(out, "metrics.jsonl")):
                    tally.add("train float flags", "lost data", f"{flag} {v}: a refused train wrote a run")

        # 3. Flags that do not apply to the chosen algorithm.
        for extra in (["--weights", "0.2,0.2,0.2,0.2,0.2"], ["--aols-window", "5"], ["--aols-solver", "simplex"],
                      ["--aols-pin-extremes", "true"], ["--marginal-floor", "0.5"], ["--row-weights", "1,1,1,1,1"]):
            for algo in ("ppo", "ppo-ccs", "ppo-linear"):
                if extra[0] == "--weights" and algo == "ppo-linear":
                    continue
                if extra[0] == "--row-weights" and algo == "ppo-ccs":
                    continue
                args = [MOW, "train", *TINY, "--algo", algo, *extra, "--out", os.path.join(work, "t2")]
                if algo == "ppo-linear" and extra[0] != "--weights":
                    args[-2:-2] = ["--weights", "0.2,0.2,0.2,0.2,0.2"]
                judge(tally, "flags for another algo", args, 2)

        # 4. firmware-sim fault flags: non-finite and out of range.
        for flag in ("--sensor-noise", "--dropout", "--actuator-gain", "--actuator-saturation", "--compute-delay-us"):
            for v in rng.sample(floats(rng, a.variants), 8) + ["18446744073709551615", "1.5", "2"]:
                if over():
                    break
                if flag == "--dropout" and v in ("1.5", "2"):
                    pass
                elif v in ("1.5", "2"):
                    continue
                judge(tally, "firmware-sim fault flags",
                      [FW, "run", "--blob", blob, "--episodes", "1", "--ticks", "5", f"{flag}={v}"], 2, timeout=60)

        # 5. A run folder's own files as outputs; a damaged or foreign checkpoint.
        runf = os.path.join(work, "run")
        assert run([MOW, "train", *TINY, "--out", runf], timeout=300)[0] == 0
        for name in ("checkpoint.json", "config.json", "metrics.jsonl"):
            path = os.path.join(runf, name)
            before = open(path, "rb").read()
            judge(tally, "outputs over a run's files", [MOW, "export", "--run", runf, "--out", path], 2)
            judge(tally, "outputs over a run's files", [MOW, "export-random", "--out", path], 2)
            # --force replaces an output, never a run's own file.
            judge(tally, "outputs over a run's files", [MOW, "export-random", "--force", "--out", path], 2)
            judge(tally, "outputs over a run's files", [MOW, "summary", "--force", "--out", path], 2)
            if open(path, "rb").read() != before:
                tally.add("outputs over a run's files", "lost data", f"{name} changed")
        for i in range(a.variants):
            dmg = os.path.join(work, f"dmg{i}")
            shutil.copytree(runf, dmg)
            ck = os.path.join(dmg, "checkpoint.json")
            text = open(ck).read()
            cut = text[: rng.randrange(len(text))] if i % 2 == 0 else text.replace('"update"', '"updat"', 1)
            open(ck, "w").write(cut)
            for cmd in (["resume"], ["eval", "--episodes", "1"], ["export", "--out", os.path.join(work, "x.blob")]):
                judge(tally, "damaged checkpoints", [MOW, *cmd, "--run", dmg], 2, timeout=120)

        # 6. Two writers of one run folder at once: one must be refused, no update twice.
        for i in range(0 if a.short else max(1, a.variants // 3)):
            if over():
                break
            race = os.path.join(work, f"race{i}")
            longer = [*TINY[:2], "--steps", "4096", *TINY[4:], "--checkpoint-every", "1"]
            p = subprocess.Popen([MOW, "train", *longer, "--out", race], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
            for _ in range(200):
                if os.path.exists(os.path.join(race, "checkpoint.json")):
                    break
                time.sleep(0.05)
            p.kill()
            p.wait()
            ps = [subprocess.Popen([MOW, "resume", "--run", race], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                   stdin=subprocess.DEVNULL, text=True) for _ in range(2)]
            codes = sorted(q.wait(timeout=600) for q in ps)
            if codes != [0, 2]:
                tally.add("two writers", "wrong exit", f"resume x2 exits {codes}")
            else:
                tally.add("two writers", "as expected")
            updates = [json.loads(l)["update"] for l in open(os.path.join(race, "metrics.jsonl")) if l.strip()]
            if len(updates) != len(set(updates)) or updates != sorted(updates):
                tally.add("two writers", "lost data", f"metrics updates {updates}")

        # 6b. Two trains into one new folder at once: one refused, config and checkpoint agree.
        for i in range(0 if a.short else max(1, a.variants // 3)):
            if over():
                break
            twin = os.path.join(work, f"twin{i}")
            ps = [subprocess.Popen([MOW, "train", *TINY, "--seed", str(s), "--out", twin], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL) for s in (1, 2)]
            codes = sorted(q.wait(timeout=600) for q in ps)
            tally.add("two writers", "as expected" if codes == [0, 2] else "wrong exit", f"train x2 exits {codes}")
            cfg = json.load(open(os.path.join(twin, "config.json")))
            ck = json.load(open(os.path.join(twin, "checkpoint.json")))
            if cfg["seed"] != ck["config"]["seed"]:
                tally.add("two writers", "lost data", f"config seed {cfg['seed']}, checkpoint seed {ck['config']['seed']}")

        # 6c. Existing outputs: refused (exit 2, unchanged) without --force, replaced with it;
        # a folder or a missing folder as --out is exit 2 too.
        def unchanged(cls, path, before, label):
            if open(path, "rb").read() != before:
                tally.add(cls, "lost data", f"{label}: {os.path.basename(path)} changed")
        sumres = os.path.join(work, "no-matrix")
        for i in range(a.variants):
            if over():
                break
            name = "".join(rng.choice("abcxyz_-.") for _ in range(rng.randint(1, 12))).strip(".") or "f"
            path = os.path.join(work, "outs", f"{name}.{rng.choice(['blob', 'json', 'md', 'bin'])}")
            os.makedirs(os.path.dirname(path), exist_ok=True)
            before = rng.randbytes(rng.randint(0, 64))
            open(path, "wb").write(before)
            cls = "existing outputs"
            for cmd in (["export-random", "--seed", str(i), "--out", path],
                        ["export", "--run", runf, "--out", path],
                        ["summary", "--results", sumres, "--out", path],
                        ["summary", "--results", sumres, "--out", os.path.join(work, "s.json"), "--markdown", path]):
                judge(tally, cls, [MOW, *cmd], 2)
                unchanged(cls, path, before, cmd[0])
            judge(tally, cls, [MOW, "export-random", "--seed", str(i), "--force", "--out", path], 0)
            if open(path, "rb").read() == before:
                tally.add(cls, "wrong exit", "export-random --force left the old file")
            before = open(path, "rb").read()
            for out in (os.path.dirname(path), os.path.join(work, "missing", name, "x.blob")):
                judge(tally, cls, [MOW, "export-random", "--out", out], 2)
                judge(tally, cls, [MOW, "export", "--run", runf, "--out", out], 2)
            rep = os.path.join(work, f"rep{i}")
            os.makedirs(rep, exist_ok=True)
            fig = os.path.join(rep, rng.choice(["table.md", "curve_mer.png", "w_heatmap.png", "x.png"]))
            open(fig, "wb").write(before)
            judge(tally, cls, [MOW, "report", "--episodes", "1", "--out", rep, runf], 2)
            unchanged(cls, fig, before, "report")
            judge(tally, cls, [MOW, "train", *TINY, "--out", path], 2)
            unchanged(cls, path, before, "train --out FILE")
        kd = os.path.join(work, "kk")
        assert run([MOW, "keygen", "--out", kd])[0] == 0
        pub = open(os.path.join(kd, "mow.pub"), "rb").read()
        judge(tally, "existing outputs", [MOW, "keygen", "--out", kd], 2)
        unchanged("existing outputs", os.path.join(kd, "mow.pub"), pub, "keygen")

        # 7. Keys: all-zero secret, a public key as the secret, wrong lengths.
        kdir = os.path.join(work, "k")
        assert run([MOW, "keygen", "--out", kdir])[0] == 0
        bad_keys = {"zero.key": "0" * 64, "short.key": "ab" * 16, "long.key": "ab" * 48, "text.key": "not hex at all"}
        for name, text in bad_keys.items():
            open(os.path.join(kdir, name), "w").write(text)
        for name in [*bad_keys, "mow.pub"]:
            judge(tally, "signing keys", [MOW, "export-random", "--sign", os.path.join(kdir, name), "--out",
                                          os.path.join(work, "s.blob")], 2)

        # 8. Sweep grids with duplicates; pareto with non-finite results or negative weights.
        for grid in ({"seed": [1, 1]}, {"seed": [2, 3, 2]}, {"tag": ["a/b", "a_b"]}):
            plan = os.path.join(work, "plan.json")
            json.dump({"env": "humanoid", "steps": 512, "threads": 1, "grid": grid}, open(plan, "w"))
            judge(tally, "sweep plans", [MOW, "sweep", "--plan", plan, "--out", os.path.join(work, "sw")], 2)
        for body in ({"points": [[1e300, 1e300]], "reference": [0, 0]},
                     {"points": [[1, 2]], "reference": [-1.7e308, 0]},
                     {"points": [[1, 2]], "reference": [0, 0], "utility_weights": [[-1, 2]]},
                     {"points": [[1, 2]], "reference": [0, 0], "utility_weights": [[0.5, -0.0001]]}):
            path = os.path.join(work, "p.json")
            json.dump(body, open(path, "w"))
            judge(tally, "pareto inputs", [MOW, "pareto", "--input", path], 2)

        round_two(tally, rng, a, work, runf, blob, good, over)
    finally:
        shutil.rmtree(work, ignore_errors=True)

    cols = ("as expected", "panic", "hang", "wrong exit", "lost data", "accepted bad input")
    print("| class | " + " | ".join(cols) + " |")
    print("|---|" + "---:|" * len(cols))
    for cls, row in tally.rows.items():
        print(f"| {cls} | " + " | ".join(str(row[c]) for c in cols) + " |")
    total = {c: sum(r[c] for r in tally.rows.values()) for c in cols}
    print("| total | " + " | ".join(str(total[c]) for c in cols) + " |")
    for cls, row in tally.rows.items():
        for ex in row["examples"]:
            print(f"  {cls}: {ex}")
    print(f"{time.time() - start:.0f} s, seed {a.seed}, {a.variants} variants")
    sys.exit(1 if tally.bad() else 0)


if __name__ == "__main__":
    main()
