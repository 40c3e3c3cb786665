#!/usr/bin/env bash
# The figures of issue 15, for a release build, whole process each:
#   - `canopy snapshot` of the default run (end tick, 1600x1000): wall time
#     (goal <= 1 s) and peak memory (maximum resident set size);
#   - `canopy tree render trees/shopping_mission.yaml`: wall time (goal <= 0.5 s).
# Run it on a quiet machine: bash scripts/figures/pictures.sh [RUNS]
# Uses hyperfine for the wall times when it is installed (Debian `hyperfine`),
# else RUNS timed runs each; /usr/bin/time (Debian `time`) for the memory.
set -euo pipefail
cd "$(dirname "$0")/../.."
runs="${1:-10}"

if [ ! -x /usr/bin/time ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq time >/dev/null
    else
        echo "error: /usr/bin/time is missing (Debian package \`time\`)" >&2
        exit 2
    fi
fi

# CANOPY_BIN=path measures another build (only to try the script out: the
# figures are of the release build).
if [ -n "${CANOPY_BIN:-}" ]; then
    bin="$CANOPY_BIN"
    build="$bin (not the release build)"
else
    cargo build --release --locked --bin canopy >&2
    bin="$PWD/target/release/canopy"
    build="release build"
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# The default run: the built-in mall, the default order, the rule policy.
"$bin" run --out "$tmp/run" >/dev/null
snap=("$bin" snapshot "$tmp/run" -o "$tmp/snap.png")
tree=("$bin" tree render trees/shopping_mission.yaml -o "$tmp/tree.png")
"${snap[@]}" && "${tree[@]}"   # once, to fail early and warm the page cache

# Wall time of `"$@"` over $runs runs: median, min and max, seconds.
wall() {
    local t=() i s e
    for ((i = 0; i < runs; i++)); do
        s=$(date +%s%N)
        "$@" >/dev/null
        e=$(date +%s%N)
        t+=("$(((e - s) / 1000))")
    done
    printf '%s\n' "${t[@]}" | sort -n | awk '{a[NR]=$1/1e6} END {printf "median %.3f s  (min %.3f, max %.3f, %d runs)", a[int((NR+1)/2)], a[1], a[NR], NR}'
}

# Peak memory of one run, kilobytes (the largest over $runs runs).
peak() {
    local m=0 i k
    for ((i = 0; i < runs; i++)); do
        k=$(/usr/bin/time -f '%M' "$@" 2>&1 >/dev/null | tail -1)
        [ "$k" -gt "$m" ] && m=$k
    done
    echo "$m"
}

echo "canopy snapshot of the default run (end, 1600x1000), $build, whole process:"
if command -v hyperfine >/dev/null; then
    hyperfine --warmup 1 --runs "$runs" --style basic -N "${snap[*]}"
else
    echo "  wall: $(wall "${snap[@]}")   goal <= 1 s"
fi
echo "  peak memory (max RSS): $(($(peak "${snap[@]}") / 1024)) MiB"
echo
echo "canopy tree render trees/shopping_mission.yaml (PNG), $build, whole process:"
if command -v hyperfine >/dev/null; then
    hyperfine --warmup 1 --runs "$runs" --style basic -N "${tree[*]}"
else
    echo "  wall: $(wall "${tree[@]}")   goal <= 0.5 s"
fi
echo "  peak memory (max RSS): $(($(peak "${tree[@]}") / 1024)) MiB"
