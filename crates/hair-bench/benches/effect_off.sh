#!/bin/sh
# Switching an effect off removes its cost: the springs-only step from a
# build with the volumetric code (paper sections 5.1, 5.2) compiled in
# (default features) and from one without it (--no-default-features, which
# hair-bench forwards to hair-sim), run back to back in alternation, ROUNDS
# times each; prints the ratio of the medians.
#
#   crates/hair-bench/benches/effect_off.sh [frames] [rounds] [threads]
#
# Builds into $CARGO_TARGET_DIR (default: target). Timings are wall clock:
# quote the load (printed) with the ratio.
set -eu
FRAMES=${1:-10}
ROUNDS=${2:-3}
THREADS=${3:-2}
cd "$(dirname "$0")/../../.."
TARGET=${CARGO_TARGET_DIR:-target}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
cargo build -q -p hair-bench --release --bin effect_off
cp "$TARGET/release/effect_off" "$OUT/with"
cargo build -q -p hair-bench --release --bin effect_off --no-default-features
cp "$TARGET/release/effect_off" "$OUT/without"
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
: > "$OUT/with.txt"
: > "$OUT/without.txt"
i=0
while [ "$i" -lt "$ROUNDS" ]; do
    "$OUT/with" "$FRAMES" "$THREADS" | tee -a "$OUT/with.txt"
    "$OUT/without" "$FRAMES" "$THREADS" | tee -a "$OUT/without.txt"
    i=$((i + 1))
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
median() { sed -n 's/.*median \([0-9.]*\) ms.*/\1/p' "$1" | sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
W=$(median "$OUT/with.txt")
N=$(median "$OUT/without.txt")
awk -v w="$W" -v n="$N" 'BEGIN { printf "springs-only step: %.3f ms with the volumetric code compiled in, %.3f ms without: ratio %.3f\n", w, n, w / n }'
