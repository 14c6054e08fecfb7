#!/usr/bin/env bash
# Fuzzes fc-core with cargo-fuzz (libFuzzer, nightly toolchain): the frame decoder, the table
# loader and the tick with arbitrary frames (the example's tables when tests/cross.sh has made
# them). A panic, a failed assertion, a hang (-timeout) or a leak fails the run and leaves the
# input under fc-core/fuzz/artifacts/.
# By default the run is reproducible: a fixed seed (FUZZ_SEED, default 1), a fixed number of
# inputs per target (about 20 s each here) and a fresh corpus from the seeds, so the test
# command explores the same inputs every time and a failure recurs. FUZZ_SECONDS=3600 bash
# tests/fuzz.sh instead runs each target for that long with a random seed and keeps its corpus
# under target/fuzz/corpus between runs (docs/PERFORMANCE.md, docs/firmware.md).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
seconds=${FUZZ_SECONDS:-}
seed=${FUZZ_SEED:-1}
work=$root/target/fuzz
mkdir -p "$work"

if ! rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
  echo "fuzz.sh: the nightly toolchain is needed (rustup toolchain install nightly)" >&2
  exit 1
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "== cargo install cargo-fuzz"
  cargo install --quiet --locked cargo-fuzz
fi

tables=$root/target/cross/design/tables.bin
if [ -f "$tables" ]; then export FC_FUZZ_TABLES=$tables; fi

# Seeds: a stretch of a recorded flight's frame stream, and the example's tables.
mkdir -p "$work/seeds/frame_decoder" "$work/seeds/table_loader" "$work/seeds/tick"
if [ -f "$root/target/cross/frames.bin" ]; then
  head -c 4096 "$root/target/cross/frames.bin" >"$work/seeds/frame_decoder/flight"
fi
if [ -f "$tables" ]; then cp "$tables" "$work/seeds/table_loader/example"; fi

status=0
# Inputs per target for the reproducible run (each about 20 s on the reference machine).
declare -A runs=([frame_decoder]=100000 [table_loader]=1000000 [tick]=25000)
for target in frame_decoder table_loader tick; do
  if [ -n "$seconds" ]; then
    echo "== fuzz $target for $seconds s (random seed, corpus kept)"
    budget=(-max_total_time="$seconds")
  else
    echo "== fuzz $target: ${runs[$target]} inputs from seed $seed, fresh corpus"
    rm -rf "$work/corpus/$target"
    budget=(-runs="${runs[$target]}" -seed="$seed")
  fi
  mkdir -p "$work/corpus/$target"
  log=$work/$target.log
  if (cd fc-core && cargo +nightly fuzz run --release "$target" "$work/corpus/$target" "$work/seeds/$target" -- \
    "${budget[@]}" -timeout=5 -rss_limit_mb=2048 -max_len=131072 -print_final_stats=1) >"$log" 2>&1; then
    grep -E "^(Done |stat::peak_rss_mb)" "$log" || true
  else
    tail -40 "$log"
    echo "FAIL: fuzz $target (the failing input is under fc-core/fuzz/artifacts/$target/)"
    status=1
  fi
done
exit "$status"
