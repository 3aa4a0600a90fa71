#!/bin/bash
# Load-independent cost of one detection of FRAME by the `windows` example
# binary BIN (default target/release/examples/windows; build it with
# `cargo build --release -p vision --example windows`): callgrind over 7
# and 2 detections, the difference over 5. Prints instructions, first-level
# and last-level cache misses, mispredicted branches, and "simulated
# cycles" = instructions + 10 per first-level miss + 60 per last-level
# miss + 15 per mispredict.
# usage: crates/vision/tools/cost.sh FRAME [BIN]
set -euo pipefail
f=$1
b=${2:-target/release/examples/windows}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
run() {
  N=$1 valgrind --tool=callgrind --cache-sim=yes --branch-sim=yes \
    --callgrind-out-file="$tmp/cg.$1" --toggle-collect='*Detector::detect*' "$b" "$f" >/dev/null 2>&1
  callgrind_annotate "$tmp/cg.$1" 2>/dev/null | grep "PROGRAM TOTALS"
}
python3 - "$(run 7)" "$(run 2)" <<'P'
import re, sys
def parse(s):
    return [int(x.replace(',', '')) for x in re.findall(r'([\d,]+) \(', s)]
a, c = parse(sys.argv[1]), parse(sys.argv[2])
e = dict(zip("Ir Dr Dw I1mr D1mr D1mw ILmr DLmr DLmw Bc Bcm Bi Bim".split(),
             [(x - y) / 5 for x, y in zip(a, c)]))
l1 = e['I1mr'] + e['D1mr'] + e['D1mw']
ll = e['ILmr'] + e['DLmr'] + e['DLmw']
mp = e['Bcm'] + e['Bim']
print("instructions %.3fM, L1 misses %.1fk, LL misses %.2fk, mispredicts %.1fk, simulated cycles %.3fM"
      % (e['Ir'] / 1e6, l1 / 1e3, ll / 1e3, mp / 1e3, (e['Ir'] + 10 * l1 + 60 * ll + 15 * mp) / 1e6))
P
