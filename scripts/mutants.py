#!/usr/bin/env python3
"""Hand-made mutants of the trainer, firmware-sim and the blob runtime: each breaks one behaviour that a test
names (so that a test that cannot fail is found) and must make that test fail. Run by hand from the
repository root on a clean tree (each file is restored after its mutant):

    python3 scripts/mutants.py

Prints one line per mutant; exits 1 if a mutant survives. ~2 minutes per mutant (a rebuild).
"""
import subprocess, sys

# (file, exact text, replacement, the test command that must fail)
muts = [
 ("mow-train/src/algo/ppo.rs", "let nonterminal = if done[col] { 0.0 } else { 1.0 };", "let nonterminal = if done[col] && false { 0.0 } else { 1.0 };",
  "cargo test --release -p mow-train --lib -- ppo::tests::gae"),
 ("mow-train/src/algo/ppo.rs", "crate::algo::ols::update_row(&mut w[i * k..(i + 1) * k], &m, beta);", "crate::algo::ols::update_row(&mut w[i * k..(i + 1) * k], &m, beta * 0.5);",
  "cargo test --release -p mow-train --lib -- ppo::tests::the_w_step"),
 ("mow-train/src/run/mod.rs", "let mut state = load_checkpoint(dir)?;", "let ck = load_checkpoint(dir)?; let mut state = TrainState::new(ck.config.clone())?; state.update = ck.update; state.global_step = ck.global_step;",
  "cargo test --release -p mow-train --test run_state -- resume"),
 ("mow-train/src/run/mod.rs", "let json = serde_json::to_vec(state)",
  "let mut st = state.clone(); st.obs_rms = crate::algo::normalize::RunningMeanStd::new(st.obs_rms.mean.len()); let state = &st; let json = serde_json::to_vec(state)",
  "cargo test --release -p mow-train --test run_state -- every_checkpoint"),
 ("mow-train/src/run/mod.rs", "    if result.is_err() {", "    if result.is_err() { let _ = save_checkpoint(dir, state);",
  "cargo test --release -p mow-train --test train_cli -- a_divergence_after"),
 ("firmware-sim/src/host.rs", "                command = fresh;", "                command = fresh; } { command = fresh;",
  "cargo test --release -p mow-tests --test firmware_loop -- a_missed_deadline"),
 ("mow-train/src/algo/nn.rs", "                    *v += bb;", "                    *v -= bb;",
  "cargo test --release -p mow-train --lib -- nn::tests::forward_matches_plain_loops"),
 ("mow-train/src/algo/ppo.rs", "w_step(&mut state.w, aols, cfg.w_beta);", "let _ = aols;",
  "cargo test --release -p mow-train --test train_cli -- ppo_mw_moves_w"),
 # Blob v2: int8 requantisation without its rounding term; select by the worst
 # policy instead of the best; a switch that keeps running the old policy.
 ("mow-core/src/quant.rs", "let p = acc as i64 * multiplier as i64 + (1i64 << (n - 1));", "let p = acc as i64 * multiplier as i64;",
  "cargo test --release -p mow-tests --test blob_v2 -- int8_policy_equals"),
 ("mow-policy/src/lib.rs", "            if u > best_u {", "            if -u > best_u {",
  "cargo test --release -p mow-tests --test blob_v2 -- a_one_hot_preference"),
 ("mow-policy/src/lib.rs", "            self.view = set.policy(index).map_err(|_| EvalError::NoSuchPolicy { index, count })?;",
  "            let _ = set.policy(index).map_err(|_| EvalError::NoSuchPolicy { index, count })?;",
  "cargo test --release -p mow-tests --test blob_v2 -- the_closed_loop_with_a_selected"),
]
survived = False
for f, a, b, cmd in muts:
    src = open(f).read(); assert src.count(a) == 1, (f, a)
    open(f, 'w').write(src.replace(a, b))
    try:
        r = subprocess.run(cmd, shell=True, capture_output=True, text=True)
        out = r.stdout + r.stderr
        status = "FAILS (good)" if r.returncode != 0 and "test result: FAILED" in out else ("compile error" if "error[" in out else "still passes (BAD)")
        print(f"{f}: {b[:60]!r}: {status}", flush=True)
        survived = survived or status != "FAILS (good)"
    finally:
        open(f, 'w').write(src)
sys.exit(1 if survived else 0)
