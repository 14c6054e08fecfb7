#!/usr/bin/env bash
# Fuzzes fc-core with cargo-fuzz (libFuzzer, nightly toolchain): the frame decoder, the table
# loader and the tick with arbitrary frames (the example's tables when tests/cross.sh has made
# them). Each target runs FUZZ_SECONDS (default 20); a panic, a failed assertion, a hang
# (-timeout) or a leak fails the run and leaves the input under fc-core/fuzz/artifacts/.
# Longer runs: FUZZ_SECONDS=3600 bash tests/fuzz.sh (docs/PERFORMANCE.md, docs/cli.md).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
seconds=${FUZZ_SECONDS:-20}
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
for target in frame_decoder table_loader tick; do
  echo "== fuzz $target for $seconds s"
  mkdir -p "$work/corpus/$target"
  log=$work/$target.log
  if (cd fc-core && cargo +nightly fuzz run --release "$target" "$work/corpus/$target" "$work/seeds/$target" -- \
    -max_total_time="$seconds" -timeout=5 -rss_limit_mb=2048 -max_len=131072 -print_final_stats=1) >"$log" 2>&1; then
    grep -E "^(Done |stat::peak_rss_mb)" "$log" || true
  else
    tail -40 "$log"
    echo "FAIL: fuzz $target (the failing input is under fc-core/fuzz/artifacts/$target/)"
    status=1
  fi
done
exit "$status"
