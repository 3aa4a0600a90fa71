#!/bin/bash
# Wall time of `windows` example binaries on FRAME, alternated so that the
# machine's swings hit each alike: R rounds (default 21) of N detections
# (default 300) per binary; prints min / first quartile / median of the
# rounds' microseconds per detection.
# usage: R=21 N=300 crates/vision/tools/alternate.sh FRAME BIN [BIN ...]
set -euo pipefail
f=$1
shift
declare -A T
for _ in $(seq 1 "${R:-21}"); do
  k=0
  for b in "$@"; do
    v=$(N=${N:-300} "$b" "$f" | tail -1 | awk '{print $1}')
    T[$k]="${T[$k]:-} $v"
    k=$((k + 1))
  done
done
k=0
for b in "$@"; do
  s=$(echo ${T[$k]} | tr ' ' '\n' | sort -n)
  n=$(echo "$s" | wc -l)
  echo "$b: min $(echo "$s" | head -1) q1 $(echo "$s" | sed -n "$(((n + 3) / 4))p") median $(echo "$s" | sed -n "$(((n + 1) / 2))p") us"
  k=$((k + 1))
done
