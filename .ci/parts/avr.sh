#!/usr/bin/env bash
# Optional CI part (issue 8): build the ATmega328P firmware (crates/firmware-avr)
# with the nightly toolchain and test it in simavr.
#
# - Tools missing and not installable (no nightly toolchain, no rust-src, no
#   gcc-avr / simavr / libsimavr-dev): prints "SKIPPED" and why, exits 0.
# - Tools there: a failing build or a failing simavr test exits non-zero.
set -uo pipefail
cd "$(dirname "$0")/../.."
crate=crates/firmware-avr
export DEBIAN_FRONTEND=noninteractive

skip() {
    echo "avr: SKIPPED (the rest of CI does not depend on this part): $*"
    exit 0
}
fail() {
    echo "avr: FAILED: $*"
    exit 1
}

# 1. Debian packages: avr-gcc (the linker rustc uses for avr-none), avr-libc,
#    avr-size, libsimavr (harness) and a host C compiler.
have_debs() {
    command -v avr-gcc >/dev/null && command -v avr-size >/dev/null && command -v cc >/dev/null &&
        [ -e /usr/include/simavr/sim_avr.h ] &&
        { [ -e /usr/lib/x86_64-linux-gnu/libsimavr.so ] || ls /usr/lib/*/libsimavr.so >/dev/null 2>&1; }
}
if ! have_debs; then
    if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
        echo "avr: installing gcc-avr avr-libc binutils-avr simavr libsimavr-dev"
        timeout 600 apt-get update -qq >/dev/null 2>&1 || true
        timeout 600 apt-get install -y -qq gcc-avr avr-libc binutils-avr simavr libsimavr-dev gcc >/dev/null 2>&1 || true
    fi
    have_debs || skip "gcc-avr / binutils-avr / libsimavr-dev not installed and apt-get could not install them"
fi

# 2. Nightly toolchain with rust-src (build-std=core for avr-none).
command -v rustup >/dev/null || skip "no rustup, so no nightly toolchain"
if ! rustup toolchain list | grep -q '^nightly'; then
    timeout 120 rustup toolchain install nightly --profile minimal >/dev/null 2>&1 ||
        skip "no nightly toolchain and it could not be installed"
fi
timeout 120 rustup component add rust-src --toolchain nightly >/dev/null 2>&1 ||
    skip "rust-src could not be added to the nightly toolchain"
rustc +nightly --print target-list | grep -qx avr-none ||
    skip "this nightly ($(rustc +nightly -V)) has no avr-none target"
echo "avr: $(rustc +nightly -V); $(avr-gcc --version | head -1)"

# 3. Format and lints of the AVR crate (when the nightly has rustfmt / clippy).
if cargo +nightly fmt --version >/dev/null 2>&1; then
    (cd "$crate" && cargo +nightly fmt -- --check) || fail "cargo +nightly fmt --check in $crate"
else
    echo "avr: no rustfmt in the nightly toolchain, format check skipped"
fi
if cargo +nightly clippy --version >/dev/null 2>&1; then
    (cd "$crate" && timeout 900 cargo +nightly clippy --release -- -D warnings) || fail "cargo +nightly clippy in $crate"
else
    echo "avr: no clippy in the nightly toolchain, lint skipped"
fi

# 4. Build the ELF (release profile: opt-level s, lto, panic abort).
(cd "$crate" && timeout 900 cargo +nightly build --release) || fail "cargo +nightly build --release"
elf="$crate/target/avr-none/release/firmware-avr.elf"
[ -f "$elf" ] || fail "no ELF at $elf"
avr-size -C --mcu=atmega328p "$elf" || avr-size "$elf"
# Flash must leave the Uno's 512-byte optiboot section free (32 768 - 512).
read -r text data bss < <(avr-size -A "$elf" | awk '$1==".text"{t=$2} $1==".data"{d=$2} $1==".bss"{b=$2} END{print t, d, b}')
flash=$((text + data))
echo "avr: flash $flash bytes (limit 32256), static SRAM $((data + bss)) bytes of 2048"
[ "$flash" -le 32256 ] || fail "flash $flash bytes does not fit beside the bootloader"

# compiler_builtins' signed overflow-checking multiplies (__mulosi4 and
# friends, emitted for i32/i64 checked_mul / saturating_mul / overflowing_mul
# and for `*` with overflow checks on) store the overflow flag as 4 bytes where
# the AVR caller passes a 2-byte C int: the stray bytes overwrite the caller's
# stack (in 10b40dd, the saved frame pointer, and the CPU crashed at the first
# drive poll). Refuse an ELF that links any of them.
bad=$(avr-nm "$elf" | awk '$3 ~ /^__mulo[sdt]i4$/ {print $3}' | tr '\n' ' ')
[ -z "$bad" ] || fail "the ELF links $bad (broken on AVR: writes past its 16-bit overflow flag); avoid signed checked/saturating multiplies in the core"

# 5. Build and run the simavr harness.
mkdir -p "$crate/harness/build"
cc -O2 -Wall -Wextra -I/usr/include/simavr "$crate/harness/harness.c" \
    -o "$crate/harness/build/harness" -lsimavr -lm || fail "building the simavr harness"
bss_end=$(avr-nm "$elf" | awk '/ __bss_end$/ {print $1}')
timeout 300 "$crate/harness/build/harness" "$elf" 2 "$bss_end" || fail "simavr test"
echo "avr: simavr test passed"
