//! The default mall under the faults of issue 12 at the levels its goals
//! name, over a few fixed seeds (the full sweep is `canopy eval --worlds
//! default --seeds 40 --faults ...`, docs/eval.md). Each seed here once
//! failed through one of the mechanisms fixed since, so a regression of
//! any of them fails this test:
//! - `detection_miss=0.6` seed 5: the pickup zone's sign missed on the
//!   final approach; the pickup leaf now looks again from a readable
//!   distance (it failed, and the retry pushed `pre_enter` into the wall).
//! - `detection_miss=0.6` seed 9: items missed in most frames; the grasp
//!   leaf counts hits over a window, not in a row (the shelves looked
//!   empty, the order was never filled).
//! - `pose_noise=10` seed 27: a misread board sent the robot to a wall
//!   outside the zone; the failed pickup now goes back to shopping.
//! - `odom_drift=0.2` seed 31: drifted odometry turned the robot to a wall
//!   outside the zone while the zone's signs were in view across it; the
//!   pickup leaf counts only a sign on the wall ahead (the run ended in
//!   the tree's Success outside the zone).
//! - `odom_drift=0.2` seed 2: odometry over-reading distance ended the
//!   strafe to a store short of it every time; the strafe's bound is now on
//!   strafing blind.
//!
//! Every run must deliver, and none may end in the tree's Success unless
//! ground truth agrees.

use canopy::mission::{run_mission, MissionConfig, Outcome, RunOptions, Summary};
use std::path::PathBuf;

fn run(fault: &str, level: f64, seed: u64) -> Summary {
    let cfg = MissionConfig {
        tree: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("trees/shopping_mission.yaml"),
        seed,
        faults: vec![(fault.into(), level)],
        ..MissionConfig::default()
    };
    match run_mission(cfg, RunOptions::default()) {
        Ok(Outcome { summary, .. }) => summary,
        Err(e) => panic!("the mission did not start: {e}"),
    }
}

#[test]
fn the_default_mall_delivers_under_each_fault() {
    const CASES: [(&str, f64, u64); 5] = [
        ("detection_miss", 0.6, 5),
        ("detection_miss", 0.6, 9),
        ("pose_noise", 10.0, 27),
        ("odom_drift", 0.2, 31),
        ("odom_drift", 0.2, 2),
    ];
    // Two threads: the CI machine has two cores.
    let (a, b): (Vec<_>, Vec<_>) = CASES.iter().enumerate().partition(|(i, _)| i % 2 == 0);
    let other = std::thread::spawn(move || {
        a.into_iter()
            .map(|(_, &(f, l, s))| ((f, l, s), run(f, l, s)))
            .collect::<Vec<_>>()
    });
    let mut results: Vec<_> = b
        .into_iter()
        .map(|(_, &(f, l, s))| ((f, l, s), run(f, l, s)))
        .collect();
    results.extend(other.join().expect("mission thread"));
    for ((fault, level, seed), s) in &results {
        let what = format!("{fault}={level} seed {seed}");
        let tree_success = s.reason.contains("ended with success")
            || s.reason.starts_with("every item collected and");
        assert!(
            !tree_success || s.success,
            "{what}: false success: {}",
            s.reason
        );
        assert!(
            s.success,
            "{what}: {} (collected {:?} of {:?}, in pickup zone {}, failures {:?})",
            s.reason, s.collected, s.order, s.in_pickup_zone, s.failures
        );
        assert!(s.in_pickup_zone, "{what}");
    }
}
