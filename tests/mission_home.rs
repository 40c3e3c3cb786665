//! Whole missions home to the pickup zone on generated malls (issue 12,
//! mechanisms 5 and 6), fixed seeds of the 10 x 10 family whose order used
//! to complete inside or near the zone (the top corridor, where no board
//! signs pickup) and then wander until the bound. The full sweep is
//! `canopy eval --worlds gen:10x10 --seeds 40` (docs/world-generator.md).

mod common;

use canopy::mission::{MissionConfig, PolicyChoice, RunOptions, Summary};
use canopy_nodes::history::{read_jsonl, EventKind};
use canopy_nodes::semantic_map::SemanticMap;
use common::generated_world as world;
use std::path::{Path, PathBuf};

fn shipped(rel: &str) -> PathBuf {
    common::repo().join(rel)
}

fn run(cfg: MissionConfig, out: &Path) -> Summary {
    let opts = RunOptions {
        out: Some(out.to_path_buf()),
        ..RunOptions::default()
    };
    common::mission(cfg, opts)
}

fn assert_home(s: &Summary, what: &str) {
    assert!(
        s.success && s.in_pickup_zone,
        "{what}: {} (collected {:?} of {:?}, in pickup zone {}, failures {:?})",
        s.reason,
        s.collected,
        s.order,
        s.in_pickup_zone,
        s.failures
    );
}

/// The decisions of a run: `(junction, reason)`.
fn decisions(out: &Path) -> Vec<(String, String)> {
    read_jsonl(&out.join("history.jsonl"))
        .unwrap()
        .into_iter()
        .filter_map(|e| match e.kind {
            EventKind::Decision {
                junction, reason, ..
            } => Some((junction, reason)),
            _ => None,
        })
        .collect()
}

#[test]
fn the_zones_own_signs_bring_the_robot_home_where_no_board_signs_pickup() {
    let dir = tempfile::tempdir().unwrap();
    for (policy, name) in [(PolicyChoice::Rule, "rule"), (PolicyChoice::Graph, "graph")] {
        for seed in [4, 11] {
            let what = format!("{name}, gen 10x10 seed {seed}");
            let out = dir.path().join(format!("{name}{seed}"));
            let s = run(
                MissionConfig {
                    tree: shipped("trees/shopping_mission.yaml"),
                    world: Some(world(dir.path(), 10, 10, seed)),
                    seed,
                    policy,
                    ..MissionConfig::default()
                },
                &out,
            );
            assert_home(&s, &what);
            // The last decision sent the robot to pickup from a record
            // mapped inside the zone (the top corridor, y >= 10.5 m here),
            // where the generator's boards never sign pickup: its pickup
            // pair came from the zone's wall signs.
            let (junction, reason) = decisions(&out).pop().expect("decisions");
            assert!(reason.contains("pickup"), "{what}: {reason}");
            let map = SemanticMap::load(&out.join("semantic_map.json")).unwrap();
            let rec = map.get(&junction).expect("the record");
            assert!(rec.has_pickup(), "{what}: {rec:?}");
            assert!(rec.robot_pose_2d.y >= 10.5, "{what}: {rec:?}");
        }
    }
}

#[test]
fn blind_to_the_zone_the_homeward_search_heads_for_untried_branches() {
    // The zone's signs ignored (no pickup icon is that tall): the robot
    // must find a board that signs pickup. Seed 10 completes its order
    // with every branch of the junction it stands at driven, so the
    // homeward search goes for the nearest untried branch (twice) on the
    // way to a board that signs pickup; rotating through driven branches
    // used to spend the rest of the bound. (Blind, 32 of 40 10x10 seeds
    // get home; seed 19, once the example here, no longer does since the
    // fault-handling changes to the primitives.)
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("blind");
    let s = run(
        MissionConfig {
            tree: shipped("trees/shopping_mission.yaml"),
            world: Some(world(dir.path(), 10, 10, 10)),
            seed: 10,
            set: vec!["mapping.zone_min_px=2000".into()],
            ..MissionConfig::default()
        },
        &out,
    );
    assert_home(&s, "rule, gen 10x10 seed 10, zone signs ignored");
    let d = decisions(&out);
    assert!(
        d.iter().any(|(_, r)| r.starts_with("[explore-frontier]")),
        "{d:?}"
    );
}
