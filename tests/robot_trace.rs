//! The robot's per-tick state in the trace (`robot` on every tick line):
//! poses, the command and its leaf, collisions, detections, the basket;
//! and `canopy trace show` printing it.

mod common;
use common::canopy;
use std::path::Path;

fn ticks(p: &Path) -> (serde_json::Value, Vec<serde_json::Value>) {
    let t = std::fs::read_to_string(p).unwrap();
    let mut lines = t.lines().map(|l| serde_json::from_str(l).unwrap());
    let header: serde_json::Value = lines.next().unwrap();
    let ticks = lines
        .filter(|v: &serde_json::Value| v["type"] == "tick")
        .collect();
    (header, ticks)
}

fn tri(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().expect("a 3-array");
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

#[test]
fn every_tick_records_poses_command_and_commander_and_the_basket_fills() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = canopy(&[
        "run",
        "--max-time",
        "60",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (header, ticks) = ticks(&out.join("trace.jsonl"));
    let nodes = header["nodes"].as_array().unwrap();
    assert!(ticks.len() > 1000);
    // The world as run is in the run directory and starts where tick 0 is.
    let world = canopy_sim::world::load_file(out.join("world.yaml")).expect("world.yaml loads");
    let t0 = tri(&ticks[0]["robot"]["truth"]);
    assert!((t0[0] - world.start.x).abs() < 1e-3 && (t0[1] - world.start.y).abs() < 1e-3);
    let mut prev = t0;
    let mut moved_by = std::collections::BTreeSet::new();
    let mut carried_before = 0;
    for tk in &ticks {
        let r = &tk["robot"];
        let truth = tri(&r["truth"]);
        let odom = tri(&r["odom"]);
        // 20 Hz ticks and a base slower than 1 m/s: no jumps.
        let step = ((truth[0] - prev[0]).powi(2) + (truth[1] - prev[1]).powi(2)).sqrt();
        assert!(step < 0.06, "tick {}: jumped {step} m", tk["tick"]);
        prev = truth;
        assert!(((odom[0] - truth[0]).powi(2) + (odom[1] - truth[1]).powi(2)).sqrt() < 0.5);
        let cmd = tri(&r["cmd"]);
        if cmd != [0.0; 3] {
            let id = r["cmd_by"].as_u64().expect("a moving base names its leaf") as usize;
            let leaf = &nodes[id]["leaf_type"];
            assert!(leaf.is_string(), "cmd_by {id} is not a leaf: {}", nodes[id]);
            moved_by.insert(leaf.as_str().unwrap().to_string());
        }
        for k in ["tags", "signs", "objects"] {
            assert!(r["det"][k].is_u64(), "{r}");
        }
        let carried: u64 = r["carried"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_u64().unwrap())
            .sum();
        assert!(carried >= carried_before);
        let taken = r["taken"].as_array().map_or(0, |a| a.len()) as u64;
        assert_eq!(
            taken, carried,
            "objects off the shelves are the ones carried"
        );
        carried_before = carried;
    }
    assert!(carried_before >= 1, "the first minute grasps an item");
    assert!(
        moved_by.contains("wall_avoid") && moved_by.contains("tag_approach"),
        "{moved_by:?}"
    );
}

#[test]
fn a_collision_is_on_the_tick_it_happens_and_trace_show_prints_the_robot() {
    let dir = tempfile::tempdir().unwrap();
    let tree = dir.path().join("bump.yaml");
    // Backing 3 m from the start (0.75 m above the south wall) hits it.
    std::fs::write(
        &tree,
        "main_tree: bump\ntrees:\n  bump:\n    backup: { distance: 3.0, speed: 0.3 }\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    let o = canopy(&[
        "run",
        "--tree",
        tree.to_str().unwrap(),
        "--max-time",
        "15",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let trace = out.join("trace.jsonl");
    let (_, ticks) = ticks(&trace);
    let first = ticks
        .iter()
        .position(|t| t["robot"]["collisions"].as_u64() == Some(1))
        .expect("the bump is recorded");
    assert!(first > 0);
    assert_eq!(ticks[first - 1]["robot"]["collisions"], 0);
    assert_eq!(ticks[first]["robot"]["contact"], true);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        ticks.last().unwrap()["robot"]["collisions"],
        summary["collisions"]
    );

    let tick = first.to_string();
    let o = canopy(&["trace", "show", trace.to_str().unwrap(), "--tick", &tick]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("robot:"), "{text}");
    assert!(
        text.contains("collisions  1 so far, IN CONTACT now"),
        "{text}"
    );
    assert!(
        text.contains("vx -0.300 m/s") && text.contains("by backup (node 0"),
        "{text}"
    );
    let o = canopy(&[
        "trace",
        "show",
        trace.to_str().unwrap(),
        "--tick",
        &tick,
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["robot"]["collisions"], 1);
}
