#!/usr/bin/env bash
# fc-core on the flight processors: cross-builds fc-core for the Cortex-M33 target (the firmware
# builds it for the M4F/M7 and M3 targets below),
# builds the firmware (fc-core/firmware/) for QEMU's mps2-an386 (M4F) and mps2-an385 (M3) with the example's
# tables embedded, runs its semihosting self-test on the frames of a recorded closed-loop flight, and
# checks that the emulated processors command bit for bit what the host commanded (the digests).
# Prints flash and RAM of the firmware, the instructions and stack of a tick; writes them to
# target/cross/report.txt. The README's test command (tests/run.sh) runs this.
#
# Toolchain: a rustup target when it is installed (the normal path with internet); otherwise
# Debian's rustc-web with -Zbuild-std=core (packages rustc-web, cargo-web, rust-web-src). Linking
# with arm-none-eabi-ld (gcc-arm-none-eabi) where it exists. QEMU from qemu-system-arm.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
out=$root/target/cross
mkdir -p "$out"

vehicle=examples/launcher/kestrel2.toml
wind=examples/wind/design-wind.toml
# The firmware boards: target, QEMU machine, CPU, flash budget (B). The M4F, the flight processor,
# has issue 6's 128 KiB; the soft-float M3 the same plus 8 KiB for its floating-point library (its
# image measured 4.1 KB larger than the M4F's with the same tables, docs/firmware.md).
boards=("thumbv7em-none-eabihf mps2-an386 cortex-m4 131072" "thumbv7m-none-eabi mps2-an385 cortex-m3 139264")
# fc-core alone for the targets no firmware is built for (the firmware builds it for its own).
library_targets=(thumbv8m.main-none-eabihf)

# Cargo for a Cortex-M target: prints the command prefix (rustup's cargo when the target is
# installed, Debian's otherwise).
cross_cargo() {
  local target=$1
  if rustup target list --installed 2>/dev/null | grep -qx "$target"; then
    echo "cargo build --target $target"
  elif [ -x /usr/bin/cargo ] && [ -d /usr/lib/rustlib/src/rust/library ]; then
    echo "env RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 /usr/bin/cargo build -Zbuild-std=core --target $target"
  else
    echo "cross.sh: no toolchain for $target: install it with 'rustup target add $target', or Debian's rustc-web cargo-web rust-web-src" >&2
    return 1
  fi
}

linker_env() {
  local target=$1
  if command -v arm-none-eabi-ld >/dev/null; then
    local var="CARGO_TARGET_$(echo "$target" | tr 'a-z.-' 'A-Z__')_LINKER"
    echo "$var=arm-none-eabi-ld"
  fi
}

# The command digest in the JSON summary file $1 (parsed as JSON, not scraped).
digest_of() { python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["command_digest"])' "$1"; }
# `plant-sim run` with the arguments after $1, its JSON summary into $out/$1.json and its stderr
# into $out/$1.err; prints the command digest, or reports the exit status and the error line and
# prints nothing.
fly() {
  local name=$1
  shift
  if ./target/release/plant-sim run "$@" --json >"$out/$name.json" 2>"$out/$name.err"; then
    digest_of "$out/$name.json"
  else
    echo "plant-sim run ($name) exited $?: $(tail -1 "$out/$name.err")" | tee -a "$report" >&2
  fi
}
# Waits up to 30 s (a loaded 2-core machine starts QEMU slowly) for the test $@ to hold.
await() {
  for _ in $(seq 300); do "$@" && return 0; sleep 0.1; done
  echo "FAIL: waited 30 s for: $*" | tee -a "$report"
  return 1
}

status=0
report=$out/report.txt
: >"$report"
echo "== cross: the example's tables and a recorded closed-loop flight (host)"
cargo build --release --quiet -p gen -p plant-sim
# Only the tables are needed here: without the dispersed Monte Carlo and the design-wind flight
# (verification only, the tables do not depend on them) the design takes half the time.
./target/release/gen design "$vehicle" -o "$out/design" --allow-violations --draws 0 >"$out/design.log"
host_digest=$(fly host "$vehicle" --tables "$out/design/tables.bin" --wind "$wind" --record-frames "$out/frames.bin")
[ -n "$host_digest" ] || exit 1
echo "host: command digest $host_digest" | tee -a "$report"
# The fault drill on the same frames on the host (fc_core::drill): digest and ticks per path, which
# every emulated processor must reproduce.
host_drill=$(cargo run --release --quiet -p fc-core --features drills --example drill -- \
  "$out/design/tables.bin" "$out/frames.bin")
echo "host: $host_drill" | tee -a "$report"

echo "== cross: fc-core for ${library_targets[*]}"
for t in "${library_targets[@]}"; do
  cmd=$(cross_cargo "$t")
  $cmd --release --quiet -p fc-core
  echo "fc-core builds for $t"
done

for board in "${boards[@]}"; do
  read -r target machine cpu flash_budget <<<"$board"
  echo "== cross: firmware for $target ($machine)"
  cmd=$(cross_cargo "$target")
  # The panic handler calls a function that does not exist: this link fails if any panic path
  # is left in the image. LLVM records every function's frame (-Z emit-stack-sizes, a section
  # that is not loaded) for the stack bound below; RUSTFLAGS replaces the config's, so the linker
  # script is named again.
  (cd fc-core/firmware && env FC_TABLES="$out/design/tables.bin" $(linker_env "$target") RUSTC_BOOTSTRAP=1 \
    RUSTFLAGS="-C link-arg=-Tlink.x -Z emit-stack-sizes" $cmd --release --quiet)
  elf_dir=fc-core/firmware/target/$target/release
  size=$(arm-none-eabi-size "$elf_dir/serve" | awk 'NR==2 { print "flash " $1 + $2 " B, RAM " $2 + $3 " B (static)" }')
  lines=$(cd "$out" && timeout 600 qemu-system-arm -machine "$machine" -cpu "$cpu" -nographic -monitor none \
    -serial none -semihosting-config enable=on,target=native -icount shift=0 -kernel "$root/$elf_dir/self_test")
  line=$(echo "$lines" | grep '^self-test ')
  drill=$(echo "$lines" | grep '^drill ')
  digest=$(echo "$line" | sed -n 's/.* digest \([0-9a-f]*\) .*/\1/p')
  {
    echo "$target on $machine: serve firmware $size"
    echo "$lines" | sed "s/^/$target on $machine: /"
  } | tee -a "$report"
  if [ "$digest" != "$host_digest" ]; then
    echo "FAIL: $machine commanded digest $digest, the host $host_digest" | tee -a "$report"
    status=1
  elif ! echo "$line" | grep -q " bad-frames 0 "; then
    echo "FAIL: $machine refused frames of the recorded stream" | tee -a "$report"
    status=1
  else
    echo "ok: $machine commands bit-identical to the host" | tee -a "$report"
  fi
  # The budgets, deterministic under -icount: the board's flash, a tick's stack 8 KiB on every
  # board, 20,000 instructions per tick on the M4F, SysTick's 40 instructions per count, and the
  # IEEE floating-point mode set and read back at boot.
  field() { echo "$line" | sed -n "s/.* $1 \([0-9]*\).*/\1/p"; }
  flash=$(arm-none-eabi-size "$elf_dir/serve" | awk 'NR==2 { print $1 + $2 }')
  over=()
  [ "$flash" -le "$flash_budget" ] || over+=("flash $flash B > $flash_budget")
  [ "$(field stack-max)" -le 8192 ] || over+=("stack $(field stack-max) B > 8192")
  [ "$(field calibration)" = 100 ] || over+=("calibration $(field calibration), not 100")
  echo "$line" | grep -q " fp-mode ieee " || over+=("the floating-point mode is not IEEE")
  if [ "$machine" = mps2-an386 ] && [ "$(field instructions-max)" -gt 20000 ]; then
    over+=("instructions-max $(field instructions-max) > 20000")
  fi
  # The fault drill: the host's digest and ticks per path (the differential test of the degraded,
  # safe and diverged paths, subnormal inputs included), every path taken, and on the M4F each
  # path's worst tick within the budget.
  drill_field() { echo "$drill" | awk -v p="$1" -v k="$2" '{ for (i = 6; i < NF - 1; i += 3) if ($i == p) print $(i + k) }'; }
  counts_only=$(echo "$drill" | awk '{ s = $1 " " $2 " " $3 " " $4 " " $5; for (i = 6; i < NF - 1; i += 3) s = s " " $i " " $(i + 1); print s }')
  if [ "$counts_only" = "$host_drill" ]; then
    echo "ok: $machine flies the fault drill bit for bit as the host ($host_drill)" | tee -a "$report"
  else
    echo "FAIL: $machine fault drill: $counts_only; the host: $host_drill" | tee -a "$report"
    status=1
  fi
  for path in nominal search predict safe diverge; do
    [ "$(drill_field "$path" 1)" -ge 1 ] || over+=("the drill never took the $path path")
    if [ "$machine" = mps2-an386 ] && [ "$(drill_field "$path" 2)" -gt 20000 ]; then
      over+=("$path tick $(drill_field "$path" 2) instructions > 20000")
    fi
  done
  [ "$(echo "$drill" | sed -n 's/.* stack-max \([0-9]*\)$/\1/p')" -le 8192 ] || over+=("drill stack over 8192 B")
  # The stack from analysis (tests/stack_bound.py): the tick's deepest call chain, and the whole
  # serve program's (boot, table check, loop, tick), each with the fault and watchdog handlers
  # nested on top; both within 8 KiB.
  handlers=(+NonMaskableInt +fc_firmware::fault::__cortex_m_rt_HardFault)
  for entry in "self_test self_test::tick" "serve serve::__cortex_m_rt_main"; do
    read -r program function <<<"$entry"
    bound=$(python3 tests/stack_bound.py "$elf_dir/$program" "$function" "${handlers[@]}") ||
      { over+=("no stack bound for $function: $bound"); continue; }
    total=$(echo "$bound" | sed -n 's/^stack-bound total \([0-9]*\)$/\1/p')
    echo "$target on $machine: $(echo "$bound" | sed 's/ via .*//' | tr '\n' ';' | sed 's/;$//')" | tee -a "$report"
    [ "${total:-99999}" -le 8192 ] || over+=("the stack bound of $function ${total:-unknown} B > 8192")
  done
  echo "$lines" | grep -q '^watchdog fired-after-instructions' || over+=("the watchdog did not fire")
  echo "$lines" | grep -q '^hard-fault pc ' || over+=("the HardFault handler did not report")
  if [ ${#over[@]} -eq 0 ]; then
    echo "ok: $machine within its budgets; watchdog and HardFault reported" | tee -a "$report"
  else
    echo "FAIL: $machine over budget: ${over[*]}" | tee -a "$report"
    status=1
  fi
done
# Processor in the loop: the plant flies the first PIL_SECONDS of the ascent with the controller on
# the emulated M4F, frames and commands over its UART (a Unix socket), against the same flight
# with fc-core in process.
pil_seconds=${PIL_SECONDS:-20}
echo "== cross: processor in the loop, ${pil_seconds} s of flight over mps2-an386's UART"
socket=$out/uart.sock
rm -f "$socket"
# -icount: the emulated clock counts instructions. Without it it follows the host's clock, and a
# host that stalls QEMU for 50 ms (two busy cores) looks to the firmware's watchdog like a
# stopped loop: it reports a watchdog timeout and resets.
qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none -icount shift=0 \
  -chardev "socket,id=s0,path=$socket,server=on,wait=off" -serial chardev:s0 \
  -kernel fc-core/firmware/target/thumbv7em-none-eabihf/release/serve >"$out/qemu-serve.log" 2>&1 &
qemu=$!
trap 'kill $qemu 2>/dev/null || true' EXIT
await test -S "$socket" || status=1
sil=$(fly sil "$vehicle" --tables "$out/design/tables.bin" --wind "$wind" --duration "$pil_seconds")
start_ns=$(date +%s%N)
pil=$(fly pil "$vehicle" --pil "$socket" --wind "$wind" --duration "$pil_seconds")
elapsed_ms=$(( ($(date +%s%N) - start_ns) / 1000000 ))
kill $qemu 2>/dev/null || true
echo "processor in the loop: $pil_seconds s of flight in $elapsed_ms ms, digest ${pil:-none} (in process: $sil)" | tee -a "$report"
if [ -n "$pil" ] && [ "$pil" = "$sil" ]; then
  echo "ok: the flight with the controller on the emulated processor is bit-identical to the flight in process" | tee -a "$report"
else
  echo "FAIL: processor-in-the-loop digest ${pil:-none}, in process $sil" | tee -a "$report"
  status=1
fi
# The same flight with the flight processor behind the iceoryx2 bridge (`--controller pil`: the
# plant starts `hil-bridge target`, which starts QEMU and checks the firmware's tables by their
# CRC), then with QEMU killed mid-flight: the bridge reports the lost UART and exits, the plant
# notices, flies the safe command, restarts the bridge and its emulator, and resynchronises; no
# emulator may be left running.
serve_elf=$root/fc-core/firmware/target/thumbv7em-none-eabihf/release/serve
cargo build --release --quiet -p hil-bridge
echo "== cross: processor in the loop behind the bridge (--controller pil), ${pil_seconds} s"
start_ns=$(date +%s%N)
bridged=$(fly bridged "$vehicle" --tables "$out/design/tables.bin" --wind "$wind" --duration "$pil_seconds" \
  --controller pil --firmware "$serve_elf")
elapsed_ms=$(( ($(date +%s%N) - start_ns) / 1000000 ))
echo "processor in the loop over the bridge: $pil_seconds s of flight in $elapsed_ms ms, digest ${bridged:-none} (in process: $sil)" | tee -a "$report"
if [ -n "$bridged" ] && [ "$bridged" = "$sil" ]; then
  echo "ok: the flight processor behind the bridge commands bit for bit what fc-core in process does" | tee -a "$report"
else
  echo "FAIL: the flight processor behind the bridge: digest ${bridged:-none}, in process $sil" | tee -a "$report"
  status=1
fi
# Loss of input: the plant falls silent after 20 s of frames; the processor's own deadline makes it
# tick without frames, on the prediction and then the safe command, rate-limited.
echo "== cross: loss of input on the emulated M4F (hil-bridge drill)"
if silence=$(./target/release/hil-bridge drill --firmware "$serve_elf" --tables "$out/design/tables.bin" \
  --frames "$out/frames.bin" --frames-before-silence 2000 --ticks 60 2>&1); then
  echo "ok: $silence" | tee -a "$report"
else
  echo "FAIL: $silence" | tee -a "$report"
  status=1
fi
# A firmware whose tables its loader refuses says so over the link, and the bridge says it in
# one line, exit 1 (tables cut short: Truncated, code 1).
echo "== cross: a firmware with refused tables"
head -c 100 "$out/design/tables.bin" >"$out/cut-tables.bin"
(cd fc-core/firmware && env FC_TABLES="$out/cut-tables.bin" CARGO_TARGET_DIR="$root/target/cross/refused" \
  $(linker_env thumbv7em-none-eabihf) $(cross_cargo thumbv7em-none-eabihf) --release --quiet --bin serve)
refused=$(./target/release/hil-bridge target --firmware "$root/target/cross/refused/thumbv7em-none-eabihf/release/serve" \
  --run-id "refused-$$" 2>&1 >/dev/null) && refused_status=0 || refused_status=$?
if [ "$refused_status" -eq 1 ] && [ "$(echo "$refused" | wc -l)" -eq 1 ] &&
  echo "$refused" | grep -q "refuses its tables: Truncated (code 1)"; then
  echo "ok: a firmware with refused tables says so: $refused" | tee -a "$report"
else
  echo "FAIL: a firmware with refused tables: exit $refused_status, said: $refused" | tee -a "$report"
  status=1
fi
echo "== cross: the flight processor on a serial port (QEMU's UART as a pseudo-terminal), 5 s"
qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none -icount shift=0 \
  -serial pty -kernel "$serve_elf" >"$out/qemu-pty.log" 2>&1 &
qemu=$!
await grep -q '/dev/pts/' "$out/qemu-pty.log" || status=1
pty=$(grep -o '/dev/pts/[0-9]*' "$out/qemu-pty.log" | head -1)
serial_sil=$(fly serial-sil "$vehicle" --tables "$out/design/tables.bin" --wind "$wind" --duration 5)
serial=$(fly serial "$vehicle" --tables "$out/design/tables.bin" --wind "$wind" --duration 5 \
  --controller pil --serial "$pty")
kill $qemu 2>/dev/null || true
if [ -n "$serial" ] && [ "$serial" = "$serial_sil" ]; then
  echo "ok: the flight processor on serial port $pty commands bit for bit what fc-core in process does" | tee -a "$report"
else
  echo "FAIL: the flight processor on serial port ${pty:-none}: digest ${serial:-none}, in process $serial_sil" | tee -a "$report"
  status=1
fi
# Flies 8 s in real time with the processor behind the bridge, sends QEMU signal $1 after 4 s, and
# writes the run's JSON summary to $out/qemu-$2.json.
disrupt_qemu() {
  ./target/release/plant-sim run "$vehicle" --tables "$out/design/tables.bin" --duration 8 --realtime \
    --controller pil --firmware "$serve_elf" --json >"$out/qemu-$2.json" 2>"$out/qemu-$2.err" &
  local plant=$!
  sleep 4
  pkill "-$1" -f "qemu-system-arm.*$serve_elf" || true
  wait "$plant" || true
  sleep 0.5
}
# What the disrupted run reported: the link's events and slips, and any emulator left running.
lost_of() { grep -c 'the controller process \(died\|is gone\)' "$out/qemu-$1.json" || true; }
resynced_of() { grep -c 'resynchronised' "$out/qemu-$1.json" || true; }
late_of() { python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["late_ticks"])' "$out/qemu-$1.json" 2>/dev/null || true; }
emulators_left() { pgrep -f "qemu-system-arm.*$serve_elf" || true; }
# Reports a disrupted run: $1 the check's status, $2 the run's name, $3 the line if it passed, $4
# if it failed (then the run's stderr follows).
verdict() {
  if [ "$1" -eq 0 ]; then
    echo "ok: $3" | tee -a "$report"
  else
    echo "FAIL: $4" | tee -a "$report"
    cat "$out/qemu-$2.err" >&2
    status=1
  fi
}

echo "== cross: QEMU killed mid-flight (real time, 8 s)"
disrupt_qemu KILL killed
lost=$(lost_of killed) resynced=$(resynced_of killed) left=$(emulators_left)
passed=0
{ [ "$lost" -ge 1 ] && [ "$resynced" -ge 1 ] && [ -z "$left" ]; } || passed=1
verdict $passed killed "QEMU killed mid-flight: detected, safe command, bridge restarted and resynchronised, no emulator left" \
  "QEMU killed mid-flight: $lost losses and $resynced resyncs reported, emulators left: ${left:-none}"
echo "== cross: QEMU hung mid-flight (SIGSTOP; real time, 8 s)"
disrupt_qemu STOP hung
late=$(late_of hung) resynced=$(resynced_of hung) left=$(emulators_left)
passed=0
{ [ "${late:-0}" -ge 1 ] && [ "$resynced" -ge 1 ] && [ -z "$left" ]; } || passed=1
verdict $passed hung "QEMU hung mid-flight: $late slips while the bridge waited for the UART, bridge and emulator restarted, no emulator left" \
  "QEMU hung mid-flight: ${late:-no} slips, $resynced resyncs, emulators left: ${left:-none}"

echo "== cross: the README's flight-processor block is this run's report"
# Each line of README.md's block that starts "host: command digest" must be a line of the report
# ("..." standing for any text), except the wall-clock figures (" ms") and the pseudo-terminal's
# number.
if python3 - "$root/README.md" "$report" <<'EOF'; then
import re, sys
readme, report = open(sys.argv[1]).read(), open(sys.argv[2]).read().splitlines()
block = next(b for b in readme.split("```")[1::2] if b.lstrip("\n").startswith("host: command digest"))
missing = []
for line in block.strip("\n").splitlines():
    if " ms" in line:
        continue
    pattern = ".*".join(re.escape(part.strip(" ")) for part in line.split("..."))
    pattern = pattern.replace(re.escape("/dev/pts/0"), "/dev/pts/[0-9]+")
    if not any(re.fullmatch(pattern, r.rstrip()) for r in report):
        missing.append(line)
for line in missing:
    print("README.md quotes a line this run did not report: " + line)
sys.exit(1 if missing else 0)
EOF
  echo "ok: README.md quotes this run's flight-processor figures" | tee -a "$report"
else
  echo "FAIL: README.md's flight-processor block is not this run's (update it from $report)" | tee -a "$report"
  status=1
fi
exit "$status"
