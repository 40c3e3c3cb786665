#!/usr/bin/env python3
"""Compare junction policies on generated malls and the default mall,
against the oracle bound (`canopy world route`).

Usage: scripts/policy_compare.py [--bin target/release/canopy] [--seeds N]
       [--sizes 2,3,4,5,6] [--policies rule,graph] [--fault NAME=VALUE ...]

For every size S and seed 1..N: `canopy world gen --rows S --cols S --seed`,
then one `canopy run` per policy (same world, order, seed), and the oracle
route. Prints per size: success count, mean sim time, mean distance and the
mean distance ratio to the oracle (successful runs), per policy.
"""
import argparse, json, os, subprocess, sys, tempfile, statistics as st

ap = argparse.ArgumentParser()
ap.add_argument("--bin", default="target/release/canopy")
ap.add_argument("--seeds", type=int, default=10)
ap.add_argument("--first-seed", type=int, default=1)
ap.add_argument("--sizes", default="2,3,4,5,6")
ap.add_argument("--policies", default="rule,graph")
ap.add_argument("--fault", action="append", default=[])
ap.add_argument("--default-mall", action="store_true", help="only the built-in mall, seeds as run seeds")
ap.add_argument("--max-time", default="1800")
a = ap.parse_args()
pols = a.policies.split(",")
tmp = tempfile.mkdtemp(prefix="policy_compare_")

def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    return p

def oracle(world):
    cmd = [a.bin, "world", "route", "--json"] + (["--world", world] if world else [])
    p = run(cmd)
    if p.returncode != 0:
        return None
    return json.loads(p.stdout)["distance_m"]

def mission(world, seed, pol):
    out = os.path.join(tmp, "run")
    cmd = [a.bin, "run", "--policy", pol, "--seed", str(seed), "--json", "-q", "--no-trace",
           "--out", out, "--max-time", a.max_time]
    if world:
        cmd += ["--world", world]
    for f in a.fault:
        cmd += ["--fault", f]
    p = run(cmd)
    if p.returncode not in (0, 1):
        sys.exit(f"canopy run failed with {p.returncode}: {p.stderr}")
    return json.loads(p.stdout)

def report(label, rows):
    print(f"{label}: {len(rows)} episode(s)")
    for pol in pols:
        rs = [r[pol] for r in rows]
        ok = [r for r in rows if r[pol]["success"]]
        times = [r[pol]["sim_time_s"] for r in rows]
        dist = [r[pol]["distance_m"] for r in rows]
        ratios = [r[pol]["distance_m"] / r["oracle"] for r in ok if r["oracle"]]
        print(f"  {pol:6s} success {len(ok)}/{len(rows)}  mean sim time {st.mean(times):7.1f} s"
              f"  mean distance {st.mean(dist):6.1f} m"
              + (f"  distance/oracle mean {st.mean(ratios):.2f} (min {min(ratios):.2f}, max {max(ratios):.2f})" if ratios else ""))
    sys.stdout.flush()

if a.default_mall:
    o = oracle(None)
    rows = []
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        rows.append({"oracle": o, **{pol: mission(None, seed, pol) for pol in pols}})
    print(f"oracle distance {o:.2f} m")
    report("default mall, default order", rows)
    sys.exit(0)

for size in [int(s) for s in a.sizes.split(",")]:
    rows = []
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        world = os.path.join(tmp, f"g{size}_{seed}.yaml")
        g = run([a.bin, "world", "gen", "--rows", str(size), "--cols", str(size), "--seed", str(seed), "--out", world])
        if g.returncode != 0:
            sys.exit(g.stderr)
        rows.append({"oracle": oracle(world), **{pol: mission(world, seed, pol) for pol in pols}})
    report(f"{size}x{size}", rows)
