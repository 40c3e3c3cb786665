//! The shipped trees: `canopy check trees/*.yaml` passes, and each tree's
//! `canopy test` scenarios (tests/scenarios/) pass.

mod common;
use common::canopy;

#[test]
fn every_shipped_tree_checks_clean() {
    let mut files: Vec<String> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/trees"))
        .expect("trees/")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .map(|p| format!("trees/{}", p.file_name().unwrap().to_string_lossy()))
        .collect();
    files.sort();
    for want in [
        "main_controller",
        "shopping_mission",
        "explore_mission",
        "fetch_one",
    ] {
        assert!(files.contains(&format!("trees/{want}.yaml")), "{files:?}");
    }
    let args: Vec<&str> = std::iter::once("check")
        .chain(files.iter().map(String::as_str))
        .collect();
    let o = canopy(&args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn scenario(tree: &str, scn: &str) {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.jsonl");
    let o = canopy(&[
        "test",
        &format!("trees/{tree}.yaml"),
        "--scenario",
        &format!("tests/scenarios/{scn}.yaml"),
        "--trace",
        &trace.display().to_string(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("PASSED"), "{out}");
    assert!(!out.contains("FAIL "), "{out}");
}

#[test]
fn main_controller_visits_a_store_and_comes_out() {
    scenario("main_controller", "main-controller-store");
}

#[test]
fn main_controller_recovers_into_exploring_when_a_store_is_not_found() {
    scenario("main_controller", "main-controller-recovery");
}

#[test]
fn explore_mission_maps_then_returns_to_pickup() {
    scenario("explore_mission", "explore-mission");
}

#[test]
fn fetch_one_parses_its_own_order_and_visits_a_store() {
    scenario("fetch_one", "fetch-one");
}
