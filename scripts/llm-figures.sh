#!/usr/bin/env bash
# Figures of the LLM layer against the local model (README "With a local
# model"): `canopy eval` of N seeds (default 10) of the default mission with
# `--policy llm` against llama-server + Gemma 3 270M. The report (decisions
# per mission, latency p50/p95 per exchange, valid without fallback,
# agreement with the rule policy, mission success, wall time per mission;
# docs/eval.md "LLM figures") is printed and kept in target/llm-figures/.
#
#   scripts/llm-figures.sh [SEEDS] [ORDER]      e.g. scripts/llm-figures.sh 10
#
# Needs `scripts/local-llm.sh install` and a built `canopy` (CANOPY_BIN, else
# target/release, target/debug, or canopy on PATH). Episodes run one at a time (they share the server). On a
# shared machine run it as `nice scripts/llm-figures.sh 10`. A loaded CPU
# slows the model many times over (2 cores shared with compilers: minutes
# per exchange instead of seconds), so the waits are raised here: request
# timeout CANOPY_LLM_TIMEOUT_S (default 600 s; canopy's own is 10 s),
# deadline CANOPY_LLM_DEADLINE_S (900 s; canopy's 20 s), the tree's bound
# on a decision LLM_WAIT_S (900 s; the tree's 30 s), the tree's bound on the
# whole mission MISSION_S (14000 s; the tree's 1500 s) and the simulated
# time bound MAX_TIME (14400 s), since simulated time follows wall time
# while a request is in flight. Exit code: that
# of `canopy eval` (0 finished, 1 stopped, 2 bad input), 2 when the server
# does not come up.
set -euo pipefail
cd "$(dirname "$0")/.."
seeds="${1:-10}"
order="${2:-default}"
bin="${CANOPY_BIN:-}"
if [ -z "$bin" ]; then
    for b in target/release/canopy target/debug/canopy "$(command -v canopy || true)"; do
        if [ -n "$b" ] && [ -x "$b" ]; then bin="$b"; break; fi
    done
fi
[ -n "$bin" ] && [ -x "$bin" ] || { echo "no canopy binary: cargo build --release first (or set CANOPY_BIN)" >&2; exit 2; }
bash scripts/local-llm.sh paths >/dev/null
port="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')"
out=target/llm-figures
rm -rf "$out" && mkdir -p "$out"
bash scripts/local-llm.sh serve "$port" >"$out/llama-server.log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true' EXIT
bash scripts/local-llm.sh wait "$port" 300 || { echo "llama-server did not come up; see $out/llama-server.log" >&2; exit 2; }
export CANOPY_LLM_TIMEOUT_S="${CANOPY_LLM_TIMEOUT_S:-600}"
export CANOPY_LLM_DEADLINE_S="${CANOPY_LLM_DEADLINE_S:-900}"
"$bin" eval --seeds "$seeds" --orders "$order" --policy llm --jobs 1 --quiet \
    --set "wait_next_action/timeout.seconds=${LLM_WAIT_S:-900}" \
    --set "mission_bound.seconds=${MISSION_S:-14000}" --max-time "${MAX_TIME:-14400}" \
    --llm-url "http://127.0.0.1:$port/v1" --llm-model gemma-3-270m \
    --out "$out/eval"
