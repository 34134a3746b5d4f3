#!/usr/bin/env bash
# cargo-fuzz over the controller runtime (its blob decoder on any bytes), run by hand:
#
#   cargo install --locked cargo-fuzz      # once; needs the nightly toolchain
#   bash scripts/fuzz.sh [SECONDS]         # each target for SECONDS (default 60)
#
# Targets (fuzz/fuzz_targets/): blob_decode (bytes as a blob, then every entry point),
# set_select (preferences and indices, then a blob), tick (the two shipped blobs and two small
# preference-conditioned ones on arbitrary observation and preference streams). Built with -O
# and debug assertions (-a), so integer overflow panics count as crashes. Corpora start from small valid blobs of every format and
# weight type (`mow-train/examples/fuzz_seeds.rs`: a few hundred bytes each, so mutations reach
# headers, dims and layer tables, inputs up to 8 KiB) and grow in fuzz/corpus/TARGET
# (git-ignored); a crash lands in fuzz/artifacts/TARGET and fails the script. Prints each
# target's last libFuzzer status line (runs, coverage, corpus size).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
secs="${1:-60}"
seeds=fuzz/seeds
cargo run --release --locked -q -p mow-train --example fuzz_seeds -- "$seeds" > /dev/null
for t in blob_decode set_select tick; do
  mkdir -p "fuzz/corpus/$t"
  case "$t" in
    blob_decode) cp "$seeds"/*.blob "fuzz/corpus/$t/" ;;
    set_select) for b in "$seeds"/*.blob; do { head -c 64 /dev/zero | tr '\0' '\077'; cat "$b"; } > "fuzz/corpus/$t/$(basename "$b")"; done ;;
    tick) printf '\000' > "fuzz/corpus/$t/f32"; printf '\001' > "fuzz/corpus/$t/int8"
          printf '\002' > "fuzz/corpus/$t/pref_f32"; printf '\003' > "fuzz/corpus/$t/pref_int8" ;;
  esac
  log="$(mktemp)"
  if ! cargo +nightly fuzz run -O -a "$t" "fuzz/corpus/$t" -- -max_total_time="$secs" -max_len=8192 > "$log" 2>&1; then
    tail -30 "$log"; echo "$t: CRASH (fuzz/artifacts/$t)"; exit 1
  fi
  echo "$t: $(grep -E '^#[0-9]+' "$log" | tail -1)"
  rm -f "$log"
done
