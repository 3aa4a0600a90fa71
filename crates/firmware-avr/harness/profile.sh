#!/usr/bin/env bash
# Profile one received packet in simavr: busy cycles per function.
# Usage: harness/profile.sh [1|2|move]   (after `cargo +nightly build --release`;
# 1 or 2: one 58-byte packet for that robot, 20 ms; move: 100 ms of driving)
set -euo pipefail
cd "$(dirname "$0")/.."
elf=target/avr-none/release/firmware-avr.elf
mkdir -p harness/build
cc -O2 -I/usr/include/simavr harness/profile.c -o harness/build/profile -lsimavr -lm
harness/build/profile "$elf" "${1:-2}" | grep -v '^Loaded' >harness/build/hist.txt
avr-nm -n "$elf" | grep -i ' t ' >harness/build/syms.txt
python3 - <<'PY'
import bisect
syms = sorted((int(a, 16), n) for a, _, n in (l.split(None, 2) for l in open("harness/build/syms.txt")))
addrs = [a for a, _ in syms]
tot = {}
for line in open("harness/build/hist.txt"):
    c, a = line.split()
    i = bisect.bisect_right(addrs, int(a, 16)) - 1
    name = syms[i][1].strip() if i >= 0 else "?"
    tot[name] = tot.get(name, 0) + int(c)
total = sum(tot.values())
print(f"{total} busy cycles")
for name, c in sorted(tot.items(), key=lambda x: -x[1])[:15]:
    print(f"{c:8d} {100 * c / total:5.1f} %  {name[:110]}")
PY
