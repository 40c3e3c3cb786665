//! Whole missions through the library API (no files unless a test needs
//! them): the default mission over many seeds, faults, the other shipped
//! missions, determinism.

mod common;

use canopy::mission::{MissionConfig, RunOptions, Summary};
use common::generated_world;
use std::path::PathBuf;

fn shipped(rel: &str) -> PathBuf {
    common::repo().join(rel)
}

fn config(seed: u64) -> MissionConfig {
    MissionConfig {
        tree: shipped("trees/shopping_mission.yaml"),
        seed,
        ..MissionConfig::default()
    }
}

fn run(cfg: MissionConfig) -> Summary {
    common::mission(cfg, RunOptions::default())
}

fn assert_delivered(s: &Summary, what: &str) {
    assert!(
        s.success,
        "{what}: {} (collected {:?} of {:?}, in pickup zone {}, failures {:?})",
        s.reason, s.collected, s.order, s.in_pickup_zone, s.failures
    );
    for (item, want) in &s.order {
        assert!(s.collected[item] >= *want, "{what}: {item}");
    }
    assert!(s.in_pickup_zone, "{what}");
}

/// Runs `seeds` on two threads (the CI machine has two cores).
fn run_seeds(seeds: Vec<u64>, make: fn(u64) -> MissionConfig) -> Vec<(u64, Summary)> {
    let (a, b): (Vec<u64>, Vec<u64>) = seeds.iter().partition(|s| *s % 2 == 0);
    let h =
        std::thread::spawn(move || a.into_iter().map(|s| (s, run(make(s)))).collect::<Vec<_>>());
    let mut out: Vec<(u64, Summary)> = b.into_iter().map(|s| (s, run(make(s)))).collect();
    out.extend(h.join().expect("mission thread"));
    out.sort_by_key(|(s, _)| *s);
    out
}

#[test]
fn default_mission_succeeds_for_seeds_1_to_20() {
    let results = run_seeds((1..=20).collect(), config);
    let failed: Vec<String> = results
        .iter()
        .filter(|(_, s)| !s.success)
        .map(|(seed, s)| format!("seed {seed}: {}", s.reason))
        .collect();
    assert!(failed.is_empty(), "{failed:#?}");
    for (seed, s) in &results {
        assert_delivered(s, &format!("seed {seed}"));
        assert_eq!(s.order["hamburger"], 3);
        assert_eq!(s.order["iced_coffee"], 2);
        assert_eq!(s.order["hot_coffee"], 3);
        assert_eq!(s.order["medicine"], 1);
        assert!(
            s.stores_entered >= 3,
            "seed {seed}: {} stores",
            s.stores_entered
        );
        assert_eq!(s.collisions, 0, "seed {seed}");
    }
}

fn faulty(seed: u64) -> MissionConfig {
    MissionConfig {
        faults: vec![
            ("tag_dropout".into(), 0.3),
            ("tag_burst".into(), 1.0),
            ("detection_miss".into(), 0.1),
            ("detection_swap".into(), 0.05),
        ],
        ..config(seed)
    }
}

#[test]
fn mission_succeeds_through_recovery_with_tag_dropout_bursts_and_arrow_misdetections() {
    let results = run_seeds((1..=4).collect(), faulty);
    for (seed, s) in &results {
        assert_delivered(s, &format!("faulty seed {seed}"));
        assert_eq!(s.faults.get("tag_dropout"), Some(&0.3));
        assert_eq!(s.faults.get("detection_miss"), Some(&0.1));
    }
    // Faults make leaves fail: every run recovered (back to exploring, or
    // re-acquiring the tag) and its summary counts it; tag-loss bursts are
    // among the failures (a short run may meet none).
    for (seed, s) in &results {
        assert!(s.recoveries > 0, "faulty seed {seed}: no recovery counted");
    }
    assert!(
        results
            .iter()
            .any(|(_, s)| s.failures.iter().any(|f| f.contains("tag lost"))),
        "no run lost a tag"
    );
}

/// Ground truth agrees with the tree (issue 12): under the fault levels
/// that once ended runs in the tree's Success at a wall outside the pickup
/// zone, no run reports Success unless every item was delivered and the
/// robot stands in the pickup zone (the pickup leaf confirms the zone by
/// its sign). Under odometry drift the semantic map keys junctions on their
/// tags, so it holds no more records than the mall has boards.
#[test]
fn no_faulted_run_ends_in_the_trees_success_unless_ground_truth_agrees() {
    fn faulted(key: u64) -> MissionConfig {
        let (name, level) = [
            ("pose_noise", 10.0),
            ("detection_miss", 0.6),
            ("false_positive", 0.6),
            ("odom_drift", 0.2),
        ][(key % 4) as usize];
        MissionConfig {
            faults: vec![(name.into(), level)],
            ..config(key / 4 + 1)
        }
    }
    let results = run_seeds((0..8).collect(), faulted);
    let boards = canopy_sim::builtin_world().unwrap().boards.len();
    for (key, s) in &results {
        let what = format!("faults {:?} seed {}: {}", s.faults, key / 4 + 1, s.reason);
        let tree_success = s.reason.contains("tree ended with success")
            || s.reason.starts_with("every item collected and")
            || s.reason.starts_with("nothing to collect");
        assert!(!tree_success || s.success, "{what}");
        assert!(
            s.success || !s.reason.contains("ended with success"),
            "{what}"
        );
        assert!(
            s.map_junctions <= boards,
            "{what}: {} records",
            s.map_junctions
        );
    }
}

#[test]
fn explore_mission_maps_the_mall_and_returns_to_pickup() {
    let s = run(MissionConfig {
        tree: shipped("trees/explore_mission.yaml"),
        ..config(3)
    });
    assert!(s.success, "{}", s.reason);
    assert!(s.in_pickup_zone);
    assert_eq!(s.stores_entered, 0, "exploring enters no store");
    assert!(
        s.map_junctions >= 6,
        "only {} junctions mapped",
        s.map_junctions
    );
    assert_eq!(s.order.values().sum::<u32>(), 0);
}

#[test]
fn fetch_one_brings_back_the_one_item_its_tree_names() {
    let s = run(MissionConfig {
        tree: shipped("trees/fetch_one.yaml"),
        ..config(2)
    });
    assert_delivered(&s, "fetch_one");
    assert_eq!(s.order["medicine"], 1);
    assert_eq!(s.order.values().sum::<u32>(), 1);
    assert_eq!(s.stores_entered, 1);
}

#[test]
fn time_bound_ends_a_mission_as_a_failure_with_the_reason() {
    let s = run(MissionConfig {
        max_time: 20.0,
        ..config(1)
    });
    assert!(!s.success);
    assert!(s.reason.contains("time limit"), "{}", s.reason);
    assert!(
        s.sim_time_s >= 20.0 && s.sim_time_s < 21.0,
        "{}",
        s.sim_time_s
    );
}

#[test]
fn same_seed_gives_the_same_trace_bytes_and_another_seed_does_not() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trace = |name: &str, seed: u64| {
        let out = dir.path().join(name);
        let s = common::mission(
            MissionConfig {
                max_time: 120.0,
                ..config(seed)
            },
            RunOptions {
                out: Some(out.clone()),
                trace: true,
                progress: false,
                ..RunOptions::default()
            },
        );
        assert!(s.ticks > 2000);
        std::fs::read(out.join("trace.jsonl")).expect("trace written")
    };
    let a = trace("a", 7);
    let b = trace("b", 7);
    let c = trace("c", 8);
    assert!(a == b, "two runs of seed 7 wrote different traces");
    assert!(a != c, "seeds 7 and 8 wrote the same trace");
}

/// A generated grid mall (`canopy world gen`), written to `dir`.
/// (2x2 malls are a ring where every climb into the pickup corridor holds a
/// store, so no board signs pickup: not among the sizes tested.)
#[test]
fn missions_succeed_on_generated_malls_of_several_sizes() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (rows, cols, seed) in [
        (2, 3, 1),
        (2, 3, 2),
        (2, 3, 4),
        (3, 3, 3),
        (3, 4, 2),
        (4, 5, 1),
    ] {
        let world = generated_world(dir.path(), rows, cols, seed);
        let s = run(MissionConfig {
            world: Some(world),
            ..config(1)
        });
        assert_delivered(&s, &format!("generated {rows}x{cols} mall, seed {seed}"));
        assert!(
            s.world.contains(&format!("grid_{rows}x{cols}")),
            "{}",
            s.world
        );
    }
}

/// Generated 3 x 3 mall, seed 15: its hamburger store faces into the top
/// corridor (the pickup zone), and the boards that lead there sign the
/// climbs `pickup`. The rule policy avoids pickup branches while shopping,
/// so it circled the lower blocks until the 1500 s bound with 2 hamburgers
/// missing; once its progress watchdog trips the avoidance lapses.
#[test]
fn a_store_on_the_zone_corridor_is_found_through_a_pickup_branch() {
    let dir = tempfile::tempdir().expect("tempdir");
    let world = generated_world(dir.path(), 3, 3, 15);
    let s = run(MissionConfig {
        world: Some(world),
        ..config(15)
    });
    assert_delivered(&s, "generated 3x3 mall, seed 15");
}

/// A board signs the store an exit leads to, which may lie beyond the next
/// junction. On this mall the first board signs a convenience store
/// straight ahead that is one corridor further on: `enter_store` sees its
/// icon on neither scan, and the robot drives on to the next board
/// (`store_further_on`) instead of failing the cycle into a recovery that
/// backs off and wanders. The topological map keeps the branch as driven.
#[test]
fn a_store_signed_further_on_is_driven_to_not_recovered_from() {
    let dir = tempfile::tempdir().expect("tempdir");
    let world = generated_world(dir.path(), 5, 5, 19);
    let out = dir.path().join("run");
    let s = common::mission(
        MissionConfig {
            world: Some(world),
            ..config(19)
        },
        RunOptions {
            out: Some(out.clone()),
            ..RunOptions::default()
        },
    );
    assert_delivered(&s, "generated 5x5 mall, seed 19");
    let misses: Vec<&String> = s
        .failures
        .iter()
        .filter(|f| f.ends_with("enter_store: store icon not found"))
        .collect();
    assert_eq!(misses.len(), 1, "{:?}", s.failures);
    assert_eq!(s.recoveries, 0, "{:?}", s.failures);
    let history = std::fs::read_to_string(out.join("history.jsonl")).expect("history");
    assert_eq!(history.matches("\"missed\":true").count(), 1);
    let topo = canopy_nodes::topo_map::TopoMap::load(&out.join("topo_map.json")).expect("topo map");
    let e = topo
        .edge("junction_1", canopy_nodes::domain::Direction::Straight)
        .expect("the branch of the missed entry, driven");
    assert_eq!(e.to, "junction_2");
}

/// `cfg` on the generated `(rows, cols, seed)` mall with junctions
/// `spacing` m apart and corridors `corridor` m wide.
fn run_proportioned(
    (rows, cols, seed): (usize, usize, u64),
    spacing: f64,
    corridor: f64,
    cfg: MissionConfig,
) -> Summary {
    let dir = tempfile::tempdir().expect("tempdir");
    let gen = canopy_sim::gen::GenParams {
        spacing,
        corridor,
        ..canopy_sim::gen::GenParams::new(rows, cols, seed)
    };
    run(MissionConfig {
        world: Some(common::generated_world_of(dir.path(), &gen)),
        ..cfg
    })
}

/// Malls of other proportions than the generator's default (2.5 m between
/// junctions, 1.5 m corridors), which the original stack's primitives
/// assumed.
///
/// Long corridors (8 m between junctions): a store lies about 4 m from
/// either junction, beyond the sign camera's reach from there and from
/// the original's one advance of 1.5 m; `enter_store` drives on along the
/// corridor watching for it. Before, every entry missed and the mission
/// ran out of time with nothing collected.
#[test]
fn a_mall_with_long_corridors_is_shopped() {
    let s = run_proportioned((3, 3, 1), 8.0, 1.5, config(1));
    assert_delivered(&s, "generated 3x3 mall with 8 m corridors, seed 1");
    assert_eq!(s.collisions, 0, "{:?}", s.failures);
}

/// The same long corridors with odometry whose heading drifts with
/// distance (`odom_drift=0.2`): driving on after a missed scan while
/// holding the odometry's heading steered the base into the side wall
/// within a few metres, and every entry missed. It now drives straight
/// with no turn command, centred between the walls on the costmap.
#[test]
fn long_corridors_are_shopped_under_odometry_drift() {
    let s = run_proportioned(
        (4, 4, 3),
        8.0,
        1.5,
        MissionConfig {
            faults: vec![("odom_drift".into(), 0.2)],
            ..config(1)
        },
    );
    assert_delivered(
        &s,
        "generated 4x4 mall with 8 m corridors, seed 3, odom_drift=0.2",
    );
}

/// A climb into the pickup zone 8 m long: the `pickup` leaf gave up after
/// its former 8 m `max_distance`, short of the zone's wall, and the robot
/// never ended in the zone.
#[test]
fn a_long_climb_into_the_zone_is_driven_to_its_end() {
    let s = run_proportioned((4, 4, 2), 8.0, 1.5, config(2));
    assert_delivered(&s, "generated 4x4 mall with 8 m corridors, seed 2");
    assert!(
        !s.failures
            .iter()
            .any(|f| f.contains("no wall within max_distance")),
        "{:?}",
        s.failures
    );
}

/// Wide corridors (2.5 m): centred on a store's icon in the corridor's
/// middle, the shelf is beyond the object camera's reach; `enter_store`
/// closes in to the store front first. Before, every visit saw the shelf
/// as another store's and collected nothing.
#[test]
fn a_mall_with_wide_corridors_is_shopped() {
    let s = run_proportioned((3, 3, 1), 4.0, 2.5, config(1));
    assert_delivered(&s, "generated 3x3 mall with 2.5 m corridors, seed 1");
    assert_eq!(s.collisions, 0, "{:?}", s.failures);
    assert_eq!(s.grasp_failures, 0, "{:?}", s.failures);
}

/// Generated malls the robot was never tuned for: a few fixed seeds per
/// size (the full sweep is `canopy eval --worlds gen:2x2..6x6 --seeds 40`).
/// 2 x 2 malls put two stores on one corridor; before the shelf scan and
/// the return to a store that left stock, every one of them failed.
#[test]
fn generated_malls_of_several_sizes_succeed() {
    fn gen_config(key: u64) -> MissionConfig {
        let (rows, cols, seed) = match key {
            0..=2 => (2, 2, key + 1),
            3..=4 => (3, 3, key - 2),
            _ => (4, 4, key - 4),
        };
        let dir = std::env::temp_dir().join(format!("canopy-mission-gen-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        MissionConfig {
            world: Some(generated_world(&dir, rows, cols, seed)),
            ..config(seed)
        }
    }
    let results = run_seeds((0..=5).collect(), gen_config);
    for (key, s) in &results {
        assert_delivered(s, &format!("generated mall {key} ({})", s.world));
    }
}
