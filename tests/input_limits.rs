//! Bounded, safe inputs through the binary: devices and endless files are
//! refused with the tree/world messages, diagnostics are capped per file,
//! a BOM is accepted, bad UTF-8 is located by line and column, absurd
//! numbers are refused plainly, and `canopy test` keeps the simulator on
//! the tree's clock at any rate.

mod common;
use common::{canopy, text};
use std::path::Path;

fn p(d: &Path) -> String {
    d.display().to_string()
}

#[test]
fn devices_are_refused_for_maps_histories_and_traces() {
    // On main `decide --map /dev/zero` grew to 4.1 GB and `trace stats
    // /dev/zero` aborted on an 8 GiB allocation.
    let o = canopy(&[
        "decide",
        "--map",
        "/dev/zero",
        "--junction",
        "junction_1",
        "--order",
        "a hamburger",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("`/dev/zero` is not a regular file"),
        "{}",
        text(&o.stderr)
    );
    let o = canopy(&["trace", "stats", "/dev/zero"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("not a regular file"),
        "{}",
        text(&o.stderr)
    );
    let o = canopy(&[
        "decide",
        "--map",
        "nodes/tests/fixtures/original/semantic_map.json",
        "--junction",
        "junction_1",
        "--order",
        "a hamburger",
        "--history",
        "/dev/zero",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("not a regular file"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_missing_map_names_its_path_once() {
    let o = canopy(&["run", "--map", "/nonexistent/map.json", "--max-time", "1"]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert_eq!(err.matches("/nonexistent/map.json").count(), 1, "{err}");
}

#[test]
fn world_diagnostics_are_capped_per_file() {
    // 2,000 copies of one block: on main 2,001,000 errors (903 MB).
    let dir = tempfile::tempdir().unwrap();
    let mut w =
        String::from("name: many\narena: { min: [-5.0, -5.0], max: [5.0, 5.0] }\nblocks:\n");
    for _ in 0..2000 {
        w.push_str("  - { name: B, min: [-0.5, -0.5], max: [0.5, 0.5] }\n");
    }
    w.push_str(
        "pickup: { min: [-5.0, 4.0], max: [5.0, 5.0] }\nstart: { pos: [-4.0, -4.0], heading: N }\n",
    );
    let f = dir.path().join("many.yaml");
    std::fs::write(&f, w).unwrap();
    let o = canopy(&["check", "--kind", "world", &p(&f)]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.len() < 200_000, "{} bytes of diagnostics", err.len());
    assert_eq!(err.matches("error: block overlaps").count(), 50, "{err}");
    assert!(
        err.contains("more errors in this file (only the first 50 are shown)"),
        "{err}"
    );
}

#[test]
fn a_tree_with_a_bom_loads_and_bad_utf8_is_located_by_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let tree = "trees:\n  main:\n    wait: { seconds: 1 }\n";
    let bom = dir.path().join("bom.yaml");
    let mut bytes = vec![0xEF, 0xBB, 0xBF];
    bytes.extend_from_slice(tree.as_bytes());
    std::fs::write(&bom, bytes).unwrap();
    let o = canopy(&["check", &p(&bom)]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));

    let bad = dir.path().join("bad.yaml");
    std::fs::write(&bad, b"trees:\n  ma\xffin:\n").unwrap();
    let o = canopy(&["check", &p(&bad)]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("line 2, column 5"), "{err}");
}

#[test]
fn absurd_amounts_and_rates_are_refused_plainly() {
    let o = canopy(&["run", "--fault", "pose_noise=1e308", "--max-time", "1"]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("1e308") && err.len() < 400, "{err}");

    let dir = tempfile::tempdir().unwrap();
    let scn = dir.path().join("slow.yaml");
    std::fs::write(
        &scn,
        "rate_hz: 1e-300\nmax_ticks: 3\nexpect: { status: running }\n",
    )
    .unwrap();
    let o = canopy(&[
        "test",
        "trees/explore_mission.yaml",
        "--scenario",
        &p(&scn),
        "--trace",
        &p(&dir.path().join("t.jsonl")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("rate_hz"), "{}", text(&o.stderr));
}

#[test]
fn canopy_test_keeps_the_simulator_on_the_tree_clock_at_any_rate() {
    // wall_avoid alone at 30 Hz or 7 Hz: on main the simulator lagged the
    // tree clock by 10% per tick and the costmap looked stale.
    let dir = tempfile::tempdir().unwrap();
    let tree = dir.path().join("wa.yaml");
    std::fs::write(&tree, "trees:\n  main:\n    wall_avoid: {}\n").unwrap();
    for rate in ["30", "7", "20"] {
        let scn = dir.path().join(format!("wa-{rate}.yaml"));
        std::fs::write(
            &scn,
            format!("rate_hz: {rate}\nmax_time: 20\nexpect: {{ status: running }}\n"),
        )
        .unwrap();
        let o = canopy(&[
            "test",
            &p(&tree),
            "--scenario",
            &p(&scn),
            "--trace",
            &p(&dir.path().join(format!("t{rate}.jsonl"))),
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{rate} Hz: {}{}",
            text(&o.stdout),
            text(&o.stderr)
        );
    }
}

/// A sparse file of `len` bytes (no disk cost).
fn sparse(dir: &Path, name: &str, len: u64) -> String {
    let f = dir.join(name);
    std::fs::File::create(&f).unwrap().set_len(len).unwrap();
    p(&f)
}

#[test]
fn every_file_decide_reads_is_bounded_devices_and_huge_files_alike() {
    let dir = tempfile::tempdir().unwrap();
    let huge = sparse(dir.path(), "huge.json", 17 * 1024 * 1024);
    let map = "nodes/tests/fixtures/original/semantic_map.json";
    for (flag, bad) in [
        ("--order", "/dev/zero"),
        ("--order", huge.as_str()),
        ("--topo", "/dev/zero"),
        ("--topo", huge.as_str()),
        ("--history", huge.as_str()),
        ("--map", huge.as_str()),
    ] {
        let mut args = vec!["decide", "--junction", "junction_1", "--policy", "graph"];
        if flag != "--map" {
            args.extend(["--map", map]);
        }
        if flag != "--order" {
            args.extend(["--order", "a hamburger"]);
        }
        args.extend([flag, bad]);
        let o = canopy(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag} {bad}: {err}");
        let want = if bad == "/dev/zero" {
            "`/dev/zero` is not a regular file".to_string()
        } else {
            format!("`{bad}` is too large (17825792 bytes; the limit is 16777216)")
        };
        assert!(err.contains(&want), "{flag} {bad}: {err}");
    }
}

#[test]
fn images_and_doc_files_are_bounded_too() {
    let o = canopy(&["detect", "/dev/zero", "--model", "/nonexistent.onnx"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("`/dev/zero` is not a regular file"),
        "{}",
        text(&o.stderr)
    );
    let o = canopy(&["nodes", "--update-doc", "/dev/zero"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("`/dev/zero` is not a regular file"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_huge_generated_tree_is_refused_early_and_named_for_what_it_is() {
    // On main a 15 MB tree took 7-10 s and 1 GB, then blamed "subtrees used
    // many times inside each other".
    let dir = tempfile::tempdir().unwrap();
    let mut t = String::from("trees:\n  main:\n    sequence:\n");
    while t.len() < 15_000_000 {
        t.push_str("      - wait: { seconds: 1 }\n");
    }
    let f = dir.path().join("huge.yaml");
    std::fs::write(&f, &t).unwrap();
    let o = canopy(&["check", &p(&f)]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("more than 500000 YAML values"), "{err}");
    assert!(!err.contains("subtrees used many times"), "{err}");

    // Fewer values, but more nodes than one load may hold, as written.
    let mut t = String::from("trees:\n  main:\n    sequence:\n");
    for _ in 0..100_500 {
        t.push_str("      - stop_base: {}\n");
    }
    std::fs::write(&f, &t).unwrap();
    let o = canopy(&["check", &p(&f)]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("the trees define 100501 nodes, more than the 100000 one load may hold"),
        "{err}"
    );
    assert!(!err.contains("subtrees used many times"), "{err}");
}

#[test]
fn a_negative_seed_is_refused_with_a_usable_message() {
    for cmd in [
        vec!["run", "--seed", "-1", "--max-time", "1"],
        vec!["world", "gen", "--rows", "2", "--cols", "2", "--seed", "-1"],
        vec!["camera", "--seed", "-1"],
        vec!["ros1", "sim", "--seed", "-1"],
    ] {
        let o = canopy(&cmd);
        assert_eq!(o.status.code(), Some(2), "{cmd:?}");
        let err = text(&o.stderr);
        assert!(
            err.contains("the seed is a whole number from 0 to 18446744073709551615, got `-1`"),
            "{cmd:?}: {err}"
        );
        assert!(
            !err.contains("-- -1"),
            "{cmd:?}: the unusable tip is gone: {err}"
        );
    }
}

#[test]
fn trace_show_time_inf_says_it_must_be_finite() {
    let o = canopy(&["trace", "show", "tests/traces/small.jsonl", "--time", "inf"]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("--time must be a finite number of seconds, got inf"),
        "{err}"
    );
}

#[test]
fn world_gen_refuses_blocks_too_narrow_for_a_shelf_and_writes_other_proportions() {
    for (spacing, why) in [
        (
            "2.2",
            "must exceed the corridor width 1.5 m by at least 0.8 m",
        ),
        ("nan", "must be finite"),
        ("inf", "must be finite"),
    ] {
        let o = canopy(&[
            "world",
            "gen",
            "--rows",
            "3",
            "--cols",
            "3",
            "--spacing",
            spacing,
        ]);
        assert_eq!(o.status.code(), Some(2), "--spacing {spacing}");
        let err = text(&o.stderr);
        assert!(err.contains(why), "--spacing {spacing}: {err}");
        assert!(o.stdout.is_empty(), "--spacing {spacing}: nothing written");
    }
    let o = canopy(&[
        "world",
        "gen",
        "--rows",
        "2",
        "--cols",
        "2",
        "--spacing",
        "5",
        "--corridor",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // Junctions 5 m apart: the 2 x 2 grid's centres at x = ±2.5.
    let yaml = text(&o.stdout);
    assert!(yaml.contains("pos: [-2.5, -2.5]"), "{yaml}");
}
