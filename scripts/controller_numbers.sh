#!/usr/bin/env bash
# The controller numbers of docs/FIRMWARE.md, measured again: every blob kind on every target
# build, 20 episodes from reset seed 1000, the monitor every tick (and round robin where the
# page has it), each run's report in docs/results/controller/<target>_<blob>.json, then one
# table row per run (instructions and the cycle estimate a tick, per MAC, share of the 15 ms
# period, flash, static RAM, stack peak, parity). Instruction counts do not depend on the
# machine's load (QEMU counts them), so this may run beside other work. Not part of the test
# suite: about 10 minutes here (16:16-16:26 on 2026-12-22, beside two peer cells). Needs the release
# binaries and the cross toolchain
# (`bash scripts/setup-cross.sh`).
#
#   bash scripts/controller_numbers.sh            all runs
#   bash scripts/controller_numbers.sh --table    only the table, from the committed reports
set -euo pipefail
cd "$(dirname "$0")/.."
out=docs/results/controller
sim=target/release/firmware-sim
train=target/release/mow-train
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# name | blob | target | extra flags
runs=(
  "cortex-m4f_demo_int8|demo/humanoid_ppo_mer_int8.blob|cortex-m4f|"
  "cortex-m4f_demo_int8_v4|$tmp/int8_v4.blob|cortex-m4f|"
  "cortex-m4f_matrix_ppo_mw_f32|demo/humanoid_ppo_mw_f32.blob|cortex-m4f|"
  "cortex-m4f_matrix_ppo_mw_f32_round_robin|demo/humanoid_ppo_mw_f32.blob|cortex-m4f|--monitor round-robin"
  "cortex-m4f_matrix_ppo_mw_f32_v4|$tmp/mw_v4.blob|cortex-m4f|"
  "rv32imac_demo_int8|demo/humanoid_ppo_mer_int8.blob|rv32imac|"
  "rv32imac_demo_int8_round_robin|demo/humanoid_ppo_mer_int8.blob|rv32imac|--monitor round-robin"
  "rv32imac_demo_int8_v4|$tmp/int8_v4.blob|rv32imac|"
  "fe310_demo_int8|demo/humanoid_ppo_mer_int8.blob|fe310|"
  "fe310_demo_int8_round_robin|demo/humanoid_ppo_mer_int8.blob|fe310|--monitor round-robin"
  "cortex-m4f_random_pref_f32|$tmp/pref.blob|cortex-m4f|"
  "rv32imac_matrix_ppo_mw_f32|demo/humanoid_ppo_mw_f32.blob|rv32imac|"
  "fe310_matrix_ppo_mw_f32|demo/humanoid_ppo_mw_f32.blob|fe310|"
)

if [ "${1:-}" != "--table" ]; then
  "$train" convert --blob demo/humanoid_ppo_mer_int8.blob --out "$tmp/int8_v4.blob" --format-version 4 > /dev/null
  "$train" convert --blob demo/humanoid_ppo_mw_f32.blob --out "$tmp/mw_v4.blob" --format-version 4 > /dev/null
  # A preference-conditioned blob (format 3) of PPO_MW's shape, random weights.
  "$train" export-random --env humanoid --seed 4 --preference-conditioned --force --out "$tmp/pref.blob" > /dev/null
  for r in "${runs[@]}"; do
    IFS='|' read -r name blob tgt extra <<< "$r"
    echo "== $name" >&2
    # shellcheck disable=SC2086
    "$sim" run --blob "$blob" --env humanoid --episodes 20 --seed 1000 --target "$tgt" $extra --json > "$out/$name.json"
  done
fi

python3 - "$out" "${runs[@]}" <<'PY'
import json, sys
out, runs = sys.argv[1], sys.argv[2:]
MACS = 139136  # Humanoid's actor 348-64-64-17 and five critics 348-64-1
print("| run | instructions a tick (min / median / max) | per MAC | est. cycles a tick (median) | cycles an instruction | share of 15 ms | flash (blob) | static RAM | stack peak | bit for bit |")
print("|---|---|---|---|---|---|---|---|---|---|")
for r in runs:
    name = r.split("|")[0]
    rep = json.load(open(f"{out}/{name}.json"))
    t, p = rep["target"], rep["parity"]
    i = t["instructions_per_tick"]
    cpi = t["cycle_model"].get("cycles_per_instruction")
    # A conditioned blob's networks take the 5 preference weights too (1,920 more MACs).
    macs = MACS + (5 * 64 * 6 if "pref" in name else 0)
    rate = f"{cpi:.3f}" if cpi else "1 (not profiled)"
    print(f"| {name} | {i['min']:,} / {i['median']:,} / {i['max']:,} | {i['median'] / macs:.3f} | "
          f"{t['est_cycles_per_tick']['median']:,} | {rate} | {100 * t['est_share_of_period']:.1f}% | "
          f"{t['flash_bytes']:,} ({t['blob_bytes']:,}) | {t['ram_static_bytes']:,} | {t['stack_peak_bytes']:,} | "
          f"{p['bit_identical']} ({p['ticks_compared']:,} ticks) |")
PY
