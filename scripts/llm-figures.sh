#!/usr/bin/env bash
# Figures of the LLM layer against the local model (README "With a local
# model"): N missions (default 10 seeds) with `--policy llm` against
# llama-server + Gemma 3 270M, then per-run and overall numbers from each
# run's summary.json and llm_log.jsonl.
#
#   scripts/llm-figures.sh [SEEDS] [ORDER]      e.g. scripts/llm-figures.sh 10
#
# Needs `scripts/local-llm.sh install` and a built `canopy` (target/debug or
# CANOPY_BIN). Runs go to target/llm-figures/seed-N/.
set -euo pipefail
cd "$(dirname "$0")/.."
seeds="${1:-10}"
order="${2:-3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine}"
bin="${CANOPY_BIN:-target/debug/canopy}"
[ -x "$bin" ] || { echo "no $bin: cargo build first (or set CANOPY_BIN)" >&2; exit 2; }
port="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')"
out=target/llm-figures
rm -rf "$out" && mkdir -p "$out"
bash scripts/local-llm.sh serve "$port" >"$out/llama-server.log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true' EXIT
for _ in $(seq 600); do
    curl -fs "http://127.0.0.1:$port/health" >/dev/null 2>&1 && break
    sleep 0.2
done
for s in $(seq 1 "$seeds"); do
    "$bin" run --policy llm --no-trace --seed "$s" --order "$order" \
        --llm-url "http://127.0.0.1:$port/v1" --llm-model gemma-3-270m \
        --out "$out/seed-$s" >"$out/seed-$s.stdout" 2>"$out/seed-$s.stderr" || true
done
python3 - "$out" "$seeds" <<'PY'
import json, sys, statistics
out, n = sys.argv[1], int(sys.argv[2])
lat, dec, valid, agree, compared, wins, walls, per = [], 0, 0, 0, 0, 0, [], []
for s in range(1, n + 1):
    d = f"{out}/seed-{s}"
    try:
        summ = json.load(open(f"{d}/summary.json"))
        recs = [json.loads(l) for l in open(f"{d}/llm_log.jsonl")]
    except (OSError, ValueError) as e:
        print(f"seed {s}: no result ({e})"); continue
    ds = [r for r in recs if r["purpose"] == "decision" and r["attempts"] > 0]
    v = sum(1 for r in ds if r["valid"] and not r["fallback_used"])
    a = sum(1 for r in ds if r["valid"] and r["agrees"])
    lat += [r["latency_ms"] for r in recs if r["attempts"] > 0 and r["latency_ms"] is not None]
    dec += len(ds); valid += v; agree += a; compared += v
    wins += bool(summ["success"]); walls.append(summ["wall_time_s"])
    print(f"seed {s}: success={summ['success']} decisions={summ['decisions']} "
          f"valid={v}/{len(ds)} agree={a}/{v} order_source={summ.get('order_source')} "
          f"wall={summ['wall_time_s']:.1f}s sim={summ['sim_time_s']:.1f}s reason={summ['reason']!r}")
    per.append(summ["decisions"])
def pct(v, p):
    v = sorted(v); return v[max(0, min(len(v) - 1, -(-len(v) * p // 100) - 1))] if v else None
print("---")
print(f"missions: {n}, succeeded {wins}/{n}")
if per: print(f"decisions per mission: mean {statistics.mean(per):.1f} (min {min(per)}, max {max(per)})")
if lat: print(f"latency per exchange: p50 {pct(lat,50):.0f} ms, p95 {pct(lat,95):.0f} ms ({len(lat)} exchanges)")
if dec: print(f"valid without fallback: {valid}/{dec} = {100*valid/dec:.1f}%")
if compared: print(f"agreement with the rule policy: {agree}/{compared} = {100*agree/compared:.1f}%")
if walls: print(f"wall time per mission: mean {statistics.mean(walls):.1f} s (min {min(walls):.1f}, max {max(walls):.1f})")
PY
