//! `canopy eval` through the binary: the report's schema, shards merged
//! equal one run, a killed sweep resumes, bad input exits 2 with a located
//! message. Episodes are bounded to a short simulated time so the tests
//! stay quick; what is checked is the bookkeeping, not mission quality.

mod common;
use canopy::eval::{Record, Report, REPORT_SCHEMA};
use common::canopy;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A small sweep: two worlds (the default mall and a generated 2x3), two
/// seeds, two fault settings, two policies = 16 episodes of 30 s each.
fn sweep_args(out: &Path) -> Vec<String> {
    [
        "eval",
        "--worlds",
        "default,gen:2x3",
        "--seeds",
        "2",
        "--faults",
        "none",
        "--faults",
        "tag_dropout=0.3",
        "--policy",
        "rule",
        "--policy",
        "llm",
        "--max-time",
        "30",
        "--jobs",
        "2",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([out.display().to_string()])
    .collect()
}

fn run_sweep(out: &Path, extra: &[&str]) -> Output {
    let mut a = sweep_args(out);
    a.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = a.iter().map(String::as_str).collect();
    canopy(&refs)
}

fn report(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("report.json")).expect("report.json");
    serde_json::from_str(&text).expect("report.json is JSON")
}

/// The report less what measures the machine (throughput, and the wall
/// time per mission among the LLM figures).
fn comparable(mut v: Value) -> Value {
    v.as_object_mut().expect("object").remove("throughput");
    fn drop_wall(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.remove("wall_time_s");
                m.values_mut().for_each(drop_wall);
            }
            Value::Array(a) => a.iter_mut().for_each(drop_wall),
            _ => {}
        }
    }
    for key in ["policies", "groups", "llm_runs"] {
        if let Some(x) = v.get_mut(key) {
            drop_wall(x);
        }
    }
    v["sweep"].as_object_mut().expect("sweep").remove("shard");
    v.as_object_mut().expect("object").remove("planned");
    v
}

#[test]
fn report_schema() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_sweep(dir.path(), &["--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout: Value = serde_json::from_slice(&o.stdout).expect("--json prints the report");
    let v = report(dir.path());
    assert_eq!(stdout, v, "--json prints what report.json holds");
    // The typed report reads it back (every field, with its type).
    let typed: Report = serde_json::from_value(v.clone()).expect("report.json matches Report");
    assert_eq!(typed.schema, REPORT_SCHEMA);
    assert_eq!(
        (typed.planned, typed.finished, typed.complete),
        (16, 16, true)
    );
    // One group per world x faults x policy.
    assert_eq!(typed.groups.len(), 8);
    for g in &typed.groups {
        let m = &g.metrics;
        assert_eq!(m.episodes, 2, "{g:?}");
        let [lo, hi] = m.success_ci95;
        assert!(lo <= m.success_rate && m.success_rate <= hi, "{g:?}");
        assert!(lo >= 0.0 && hi <= 1.0);
        // 30 s is too short to shop: every episode ran into the bound.
        assert_eq!(m.successes, 0);
        assert_eq!(m.timeouts, 2);
        assert_eq!(m.sim_time_s.n, 0, "times are over successful episodes");
    }
    assert_eq!(typed.policies["rule"].episodes, 8);
    assert_eq!(typed.policies["llm"].episodes, 8);
    // Two policies: a paired comparison over the same 8 episodes.
    assert_eq!(typed.comparisons.len(), 1);
    let c = &typed.comparisons[0];
    assert_eq!(
        (c.a.as_str(), c.b.as_str(), c.pairs, c.neither),
        ("rule", "llm", 8, 8)
    );
    assert_eq!(c.mcnemar_p, 1.0);
    // Every failure is classed; the classes add up to the failures.
    let classed: usize = typed.failure_classes.iter().map(|c| c.count).sum();
    assert_eq!(classed, 16);
    assert!(typed
        .failure_classes
        .iter()
        .all(|c| c.class.starts_with("time limit")));
    let t = typed.throughput.expect("a run reports its throughput");
    assert_eq!((t.jobs, t.episodes), (2, 16));
    assert!(t.episodes_per_s > 0.0);
    // Episodes: one line each, and the generated worlds are kept to rerun.
    let lines = std::fs::read_to_string(dir.path().join("episodes.jsonl")).unwrap();
    let recs: Vec<Record> = lines
        .lines()
        .map(|l| serde_json::from_str(l).expect("episode line"))
        .collect();
    assert_eq!(recs.len(), 16);
    for r in &recs {
        assert!(r.sim_time_s >= 30.0 - 0.1 && r.sim_time_s < 31.0, "{r:?}");
        // Every world here has an oracle route, computed from its file.
        let od = r.oracle_distance_m.expect("oracle distance");
        assert!(
            od > 0.0 && r.oracle_time_s.is_some_and(|t| t > 0.0),
            "{r:?}"
        );
        if r.world == "default" {
            assert!((od - 10.25).abs() < 1e-6, "{r:?}");
        }
        assert_eq!(r.tree_success, None);
        if r.world.starts_with("gen:") {
            let f = r.world_file.as_deref().expect("world file");
            assert!(Path::new(f).is_file(), "{f}");
        }
    }
    // The table names every world and the comparison.
    let o = run_sweep(dir.path(), &[]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("resumed: 16 episodes"), "{table}");
    assert!(
        table.contains("gen:2x3") && table.contains("paired rule vs llm"),
        "{table}"
    );
}

/// A finished mission is measured against the oracle route of its world:
/// the ratios in the report are the record's distance and time over the
/// oracle's, and the table shows them.
#[test]
fn oracle_ratios() {
    let dir = tempfile::tempdir().unwrap();
    let o = canopy(&[
        "eval",
        "--worlds",
        "default",
        "--seeds",
        "1",
        "--jobs",
        "1",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("x oracle dist"), "{table}");
    let rep: Report = serde_json::from_value(report(dir.path())).unwrap();
    let lines = std::fs::read_to_string(dir.path().join("episodes.jsonl")).unwrap();
    let r: Record = serde_json::from_str(lines.lines().next().unwrap()).unwrap();
    assert!(r.success, "{r:?}");
    let m = &rep.policies["rule"];
    let dr = m.distance_ratio.median.expect("a distance ratio");
    let tr = m.time_ratio.median.expect("a time ratio");
    assert!((dr - r.distance_m / 10.25).abs() < 1e-9, "{dr} {r:?}");
    assert!((tr - r.sim_time_s / r.oracle_time_s.unwrap()).abs() < 1e-9);
    // The oracle is a lower bound on the corridor distance.
    assert!(dr > 1.0 && tr > 0.5, "{dr} {tr}");
    assert!(table.contains(&format!("{dr:.2}/{dr:.2}")), "{table}");
    // The ahead-first bound (2.75 m north to the first junction, then
    // 10.40 m): its own ratio, beside the oracle's, and in the table.
    let ad = r.oracle_ahead_distance_m.expect("the ahead-first bound");
    assert!((ad - 13.15).abs() < 1e-6, "{r:?}");
    let ar = m.ahead_ratio.median.expect("an ahead-first ratio");
    assert!((ar - r.distance_m / 13.15).abs() < 1e-9, "{ar} {r:?}");
    assert!(table.contains("x ahead dist") && table.contains(&format!("{ar:.2}/{ar:.2}")));
}

#[test]
fn shards_merge_to_the_single_run() {
    let one = tempfile::tempdir().unwrap();
    let o = run_sweep(one.path(), &[]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let shards = tempfile::tempdir().unwrap();
    let mut dirs = Vec::new();
    for i in 0..3 {
        let d = shards.path().join(format!("s{i}"));
        let o = run_sweep(&d, &["--shard", &format!("{i}/3")]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let part: Report = serde_json::from_value(report(&d)).unwrap();
        assert_eq!(part.finished, part.planned);
        assert!(part.planned < 16);
        dirs.push(d.display().to_string());
    }
    let merged = shards.path().join("merged");
    let mut args = vec!["eval", "merge", "--out", merged.to_str().unwrap()];
    args.extend(dirs.iter().map(String::as_str));
    let o = canopy(&args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(comparable(report(&merged)), comparable(report(one.path())));
    // A shard of another sweep does not merge.
    let other = shards.path().join("other");
    let o = canopy(&[
        "eval",
        "--worlds",
        "default",
        "--seeds",
        "1",
        "--max-time",
        "5",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0));
    let o = canopy(&[
        "eval",
        "merge",
        "--out",
        merged.to_str().unwrap(),
        &dirs[0],
        other.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different sweep"));
}

#[test]
fn a_killed_sweep_resumes_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    let eps = out.join("episodes.jsonl");
    // Longer episodes (120 s simulated) so the kill lands mid-sweep.
    let mut a = sweep_args(&out);
    let i = a.iter().position(|s| s == "30").unwrap();
    a[i] = "120".into();
    let mut child = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(&a)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        let n = std::fs::read_to_string(&eps).map_or(0, |t| t.lines().count());
        if n >= 3 || t0.elapsed() > Duration::from_secs(300) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    let _ = child.wait();
    let before = std::fs::read_to_string(&eps).unwrap();
    let kept = before
        .lines()
        .filter(|l| serde_json::from_str::<Record>(l).is_ok())
        .count();
    assert!(
        (3..16).contains(&kept),
        "the kill came at {kept} of 16 episodes"
    );
    // A line cut short, as a kill mid-write leaves it.
    std::fs::write(&eps, format!("{before}{{\"index\": 3, \"id\"")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(&a)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("resumed: {kept} episodes")),
        "{stdout}"
    );
    let recs: Vec<Record> = std::fs::read_to_string(&eps)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("every line is whole after the resume"))
        .collect();
    let mut idx: Vec<usize> = recs.iter().map(|r| r.index).collect();
    idx.sort();
    assert_eq!(idx, (0..16).collect::<Vec<_>>(), "each episode once");
    // The resumed sweep reports what one uninterrupted run does.
    let fresh = dir.path().join("fresh");
    let mut b = a.clone();
    *b.last_mut().unwrap() = fresh.display().to_string();
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(&b)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(comparable(report(&out)), comparable(report(&fresh)));
    // The same --out with another sweep is refused, not mixed in.
    let mut c = a.clone();
    let i = c.iter().position(|s| s == "2").unwrap();
    c[i] = "3".into();
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(&c)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different sweep"));
}

#[test]
fn bad_input_exits_2_naming_the_flag_and_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().display().to_string();
    let cases: &[(&[&str], &str)] = &[
        (&["--worlds", "gen:1x4"], "--worlds `gen:1x4`"),
        (
            &["--worlds", "mall:4x4"],
            "--worlds `mall:4x4`: no such world file",
        ),
        (&["--worlds", "nowhere/*.yaml"], "the glob matches no file"),
        (
            &["--worlds", "gen:2x2..3x5"],
            "grows rows and columns together",
        ),
        (&["--shard", "3/3"], "--shard `3/3`"),
        (&["--shard", "x"], "--shard `x`"),
        (&["--seeds", "0"], "--seeds `0`"),
        (&["--faults", "pose_nois=3"], "--faults `pose_nois=3`"),
        (&["--orders", "2 unicorns"], "--orders `2 unicorns`"),
        (&["--jobs", "0"], "--jobs `0`"),
        (&["--tree", "no/such/tree.yaml"], "no/such/tree.yaml"),
    ];
    for (args, want) in cases {
        let mut a = vec!["eval", "--out", &out];
        a.extend_from_slice(args);
        let o = canopy(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    let o = canopy(&["eval", "--seeds", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out"));
    let o = canopy(&["eval", "merge", "--out", &out, "/no/such/dir"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/no/such/dir"));
}
