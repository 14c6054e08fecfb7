#!/usr/bin/env bash
# The whole test suite, as the README's second command and CI (.ci/run) run it.
# Installs what the tests need, then checks formatting and lints and runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."

# Each phase's line carries the seconds since the start, so a slow CI run says where it went.
start_s=$(date +%s)
phase() { echo "== [$(($(date +%s) - start_s)) s] $*"; }
phase "toolchain: $(cargo --version)"

# The Cortex-M cross-builds and QEMU (tests/cross.sh): Debian's ARM linker and QEMU, and Debian's
# rustc-web with the core sources where no rustup target for Cortex-M is installed.
need=()
command -v arm-none-eabi-ld >/dev/null || need+=(gcc-arm-none-eabi binutils-arm-none-eabi)
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
command -v python3 >/dev/null || need+=(python3)
# The cluster engine of the Monte Carlo campaigns (tests/slurm.sh): a single-node Slurm.
command -v slurmctld >/dev/null || need+=(slurm-wlm)
command -v chromium >/dev/null || need+=(chromium)
# Debian's Rust must be as new as the firmware's crates ask (nalgebra 0.35: rustc 1.89); a stale
# package index offers an older one (bookworm's 1.85), so the index is refreshed before installing.
debian_rust_min=1.89
# (No Debian rustc at all on a fresh machine: under pipefail the pipeline's 127 would stop the run.)
debian_rust=$(/usr/bin/rustc --version 2>/dev/null | awk '{print $2}' || true)
debian_rust_ok() {
  [ -n "$debian_rust" ] && [ -d /usr/lib/rustlib/src/rust/library ] &&
    [ "$(printf '%s\n' "$debian_rust_min" "$debian_rust" | sort -V | head -1)" = "$debian_rust_min" ]
}
if ! rustup target list --installed 2>/dev/null | grep -q thumbv7em-none-eabihf && ! debian_rust_ok; then
  need+=(rustc-web cargo-web rust-web-src)
fi
if [ ${#need[@]} -gt 0 ]; then
  phase "apt-get install ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

# Formatting and lints are part of the test: a machine without rustfmt or clippy gets them
# (rustup), or the run fails.
for tool in rustfmt clippy; do
  sub=${tool/rustfmt/fmt}
  if ! cargo "$sub" --version >/dev/null 2>&1; then
    phase "rustup component add $tool"
    rustup component add "$tool" || { echo "run.sh: cargo $sub is needed and cannot be installed" >&2; exit 1; }
  fi
done
phase "cargo fmt --check"
cargo fmt --all --check
(cd fc-core/firmware && cargo fmt --check)
phase "cargo clippy (warnings are errors; every feature, so the fault drill is linted too)"
cargo clippy --workspace --all-targets --all-features --quiet -- -D warnings

phase "cargo build --release --bins (the closed-loop tests drive the release programs)"
cargo build --release --bins --quiet

# The tests in the release profile: they reuse the dependencies the programs were just built
# with (a debug build would compile every dependency a second time) and their numerics run
# optimized; no test relies on debug assertions.
phase "cargo test --release"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
status=0
cargo test --workspace --release 2>&1 | tee "$log" || status=$?
# One closing line over every test binary (cargo prints one result line per binary).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } }
     END { printf "summary: %d passed, %d failed\n", p, f }' "$log"

phase "flight processors (tests/cross.sh)"
bash tests/cross.sh || status=$?

phase "Monte Carlo on a single-node Slurm (tests/slurm.sh)"
bash tests/slurm.sh || status=$?

phase "fuzzing (tests/fuzz.sh)"
bash tests/fuzz.sh || status=$?
exit "$status"
