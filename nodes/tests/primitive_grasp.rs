//! `grasp` in the simulated mall, in front of the phar_white shelf
//! (medicine at (0.70, -1.15) and (0.72, -0.78), the store front at x = 0.75):
//! approaches by the 3-D point, grasps, verifies the object is gone,
//! decrements the order only then, retries failed grasps within a limit.

mod primitive_common;

use canopy_nodes::domain::Order;
use canopy_port::DetClass;
use canopy_runtime::Status;
use primitive_common::*;

fn medicine(n: u32) -> Order {
    Order {
        medicine: n,
        ..Order::default()
    }
}

fn scene(sim: canopy_sim::Sim, order: Order) -> Scene {
    let mut s = Scene::new("grasp: { collected: \"{collected}\" }", sim);
    s.place(0.0, -1.15, 0.0);
    s.env.mission.order.set(order);
    s
}

fn carried_medicine(s: &Scene) -> u32 {
    s.env
        .robot
        .sim
        .ground_truth()
        .carried_items()
        .iter()
        .find(|(c, _)| *c == DetClass::Medicine)
        .map_or(0, |(_, n)| *n)
}

#[test]
fn grasps_a_wanted_item_and_decrements_the_order_after_verifying() {
    let mut s = scene(ideal_sim(), medicine(1));
    s.run_to(90.0, Status::Success, "");
    assert_eq!(carried_medicine(&s), 1);
    assert_eq!(s.env.mission.order.remaining, Order::default());
    assert_eq!(s.env.mission.order.collected, medicine(1));
    assert_eq!(s.env.record.counters.grasps_verified, 1);
    assert_eq!(s.env.record.counters.grasp_attempts, 1);
    assert_eq!(s.entry::<i64>("collected"), Some(1));
    assert_eq!(s.env.robot.sim.ground_truth().collisions, 0);
    assert_eq!(s.env.mission.facts.grasps_succeeded, 1);
}

#[test]
fn leaves_unwanted_items_alone() {
    let mut s = scene(
        ideal_sim(),
        Order {
            hamburger: 2,
            ..Order::default()
        },
    );
    assert_eq!(s.run(30.0), Some(Status::Success));
    assert_eq!(s.env.record.counters.grasp_attempts, 0);
    assert_eq!(carried_medicine(&s), 0);
    assert_eq!(s.env.mission.order.remaining.hamburger, 2);
}

#[test]
fn retries_a_failed_grasp() {
    // With half the grasps failing, some seeds fail first and then succeed.
    let mut retried = 0;
    for seed in 1..=12 {
        let mut s = scene(grasp_fail_sim(0.5, seed), medicine(1));
        let st = s.run(120.0);
        let c = s.env.record.counters;
        let carried = carried_medicine(&s);
        // The order drops exactly when an object really left the shelf.
        assert_eq!(c.grasps_verified, carried, "seed {seed}");
        assert_eq!(
            s.env.mission.order.remaining.medicine,
            1 - carried,
            "seed {seed}"
        );
        assert!(c.grasp_attempts <= 2 * 3, "seed {seed}: {c:?}");
        assert_eq!(
            c.grasp_failures + c.grasps_verified,
            c.grasp_attempts,
            "seed {seed}"
        );
        if carried == 1 {
            assert_eq!(st, Some(Status::Success), "seed {seed}");
            if c.grasp_failures > 0 {
                retried += 1;
            }
        }
    }
    assert!(
        retried > 0,
        "no seed showed a failed grasp followed by a success"
    );
}

#[test]
fn gives_up_after_the_attempt_limit() {
    let mut s = scene(grasp_fail_sim(1.0, 7), medicine(1));
    s.run_to(180.0, Status::Failure, "");
    let c = s.env.record.counters;
    // Three attempts on each of the two medicine boxes in view at most.
    assert!(c.grasp_attempts >= 3 && c.grasp_attempts <= 6, "{c:?}");
    assert_eq!(c.grasps_verified, 0);
    assert_eq!(s.env.mission.order.remaining, medicine(1));
    assert!(s.last_cmd().is_none_or(|c| c.is_zero()));
}

#[test]
fn a_halted_grasp_stops_the_base_and_cancels_the_arm() {
    let mut s = Scene::ideal_at(
        "timeout: { seconds: 4.0, child: { grasp: {} } }",
        [0.0, -1.15, 0.0],
    );
    s.env.mission.order.set(medicine(1));
    let t = s.run_until_halted(200, "grasp");
    s.assert_stopped_at(t, "grasp");
    assert_eq!(s.env.mission.order.remaining, medicine(1));
}

#[test]
fn scans_the_shelf_sideways_for_wanted_items_out_of_view() {
    // At y = -1.15 the second medicine (y = -0.78) lies 0.37 m to the left,
    // beyond the object camera's view at the grasp standoff: only a
    // lateral scan finds it.
    let mut s = scene(ideal_sim(), medicine(2));
    s.run_to(120.0, Status::Success, "");
    assert_eq!(
        carried_medicine(&s),
        2,
        "the shelf scan found the second one"
    );
    assert_eq!(s.env.mission.order.remaining, Order::default());
    assert_eq!(s.env.robot.sim.ground_truth().collisions, 0);
    // The contrast: without the scan (one station) the second stays.
    let mut s = Scene::ideal_at(
        "grasp: { collected: \"{collected}\", scan_stations: 1 }",
        [0.0, -1.15, 0.0],
    );
    s.env.mission.order.set(medicine(2));
    assert_eq!(s.run(120.0), Some(Status::Success));
    assert_eq!(
        carried_medicine(&s),
        1,
        "no scan: the out-of-view one is left"
    );
}

#[test]
fn a_cut_short_visit_is_recorded_as_leaving_stock_behind() {
    use canopy_nodes::history::EventKind;
    // Far more wanted than the shelf holds: the leaf scans, finds nothing
    // more and ends; the history says whether the shelf was done.
    let mut s = scene(ideal_sim(), medicine(5));
    s.env.record_event(
        0.0,
        EventKind::StoreEntry {
            junction: "junction_1".into(),
            direction: canopy_nodes::domain::Direction::Left,
            store: canopy_nodes::domain::StoreType::Pharmacy,
            success: true,
            missed: false,
        },
    );
    s.run_to(120.0, Status::Success, "");
    assert_eq!(carried_medicine(&s), 2);
    let v = &s.env.mission.facts.visits[0];
    assert_eq!((v.entries, v.collected_last, v.left_stock), (1, 2, false));
}

/// Stock left on the shelf under detection misses (issue 12, mechanism 1):
/// an item missed in 60 % of the frames is seen in three frames of ten
/// often, but rarely in three frames in a row, so a leaf that wants a run
/// of `min_hits` frames finds the shelf empty and leaves.
#[test]
fn confirms_items_the_detector_misses_in_most_frames() {
    let seeds = 1..=4u64;
    let carried = |body: &str| -> Vec<u32> {
        seeds
            .clone()
            .map(|seed| {
                let mut s = Scene::new(body, detection_miss_sim(0.6, seed));
                s.place(0.0, -1.15, 0.0);
                s.env.mission.order.set(medicine(2));
                s.run_to(120.0, Status::Success, &format!("seed {seed}"));
                carried_medicine(&s)
            })
            .collect()
    };
    let windowed = carried("grasp: { collected: \"{collected}\" }");
    assert_eq!(windowed, vec![2; 4], "both medicines, every seed");
    // The contrast: hits counted in a row (a window of min_hits frames).
    let in_a_row = carried("grasp: { collected: \"{collected}\", hit_window: 3 }");
    assert!(
        in_a_row.iter().sum::<u32>() < 8,
        "in a row should leave stock behind: {in_a_row:?}"
    );
}

/// Pinned against a wall (issue 12, mechanism 2) inside the grasp: a
/// robot that odometry drift left beside the SW block's west face, turned
/// 9° toward it, approaches burger_red's hamburger ahead and its corner
/// pushes into the face, where the base stops for good. The stalled
/// approach gives that instance up and ends the visit in seconds instead
/// of pushing on until the leaf's 120 s timeout.
#[test]
fn a_stalled_approach_gives_up_instead_of_pushing_into_the_wall() {
    let run = |body: &str| {
        let mut s = Scene::ideal_at(body, [-1.414, -1.7085, 1.4085]);
        s.env.mission.order.set(Order {
            hamburger: 1,
            ..Order::default()
        });
        let status = s.run(40.0);
        (status, s)
    };
    let (status, s) = run("grasp: { collected: \"{collected}\" }");
    assert_eq!(status, Some(Status::Failure), "{:?}", s.truth());
    s.assert_failed_with("every wanted item here failed to grasp");
    // No grasp was tried on an instance it could not reach.
    assert_eq!(s.env.record.counters.grasp_attempts, 0);
    // The contrast: without the stall check it is still pushing at 40 s.
    let (status, s) = run("grasp: { collected: \"{collected}\", stall_timeout: 60.0 }");
    assert_eq!(status, None, "{:?}", s.env.record.failures);
    assert!(s.env.robot.sim.ground_truth().in_contact);
}

/// An item beyond `max_range` stands on another store's shelf (the leaf
/// starts within about 0.8 m of its own): it is not approached. In front of
/// phar_white the medicine is about 0.6 m away; with the bound below that
/// the leaf sees nothing wanted, scans, and ends without an attempt.
#[test]
fn items_beyond_max_range_are_not_approached() {
    let mut s = scene(ideal_sim(), medicine(1));
    s.run_to(90.0, Status::Success, "");
    assert_eq!(
        s.env.record.counters.grasp_attempts, 1,
        "in range by default"
    );

    let mut s = Scene::new("grasp: { max_range: 0.4 }", ideal_sim());
    s.place(0.0, -1.15, 0.0);
    s.env.mission.order.set(medicine(1));
    assert_eq!(s.run(60.0), Some(Status::Success));
    assert_eq!(s.env.record.counters.grasp_attempts, 0);
    assert_eq!(carried_medicine(&s), 0);
    assert!(s.truth().x < 0.1, "never drove toward it: {:?}", s.truth());
}
