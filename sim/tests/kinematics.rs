//! The base: limits, command timeout, collisions, odometry, the gripper.

mod common;
use canopy_port::{DetClass, Detection, GripperState, Pose2D, Robot, Twist};
use canopy_sim::{Sim, SimConfig};
use common::*;

fn drive(sim: &mut Sim, cmd: Twist, seconds: f64) {
    let n = (seconds / sim.physics_dt()).round() as usize;
    for _ in 0..n {
        sim.command_velocity(cmd);
        sim.step();
    }
}

#[test]
fn velocity_and_acceleration_limits() {
    let mut sim = ideal_at(0.0, -2.0, N);
    // 1.0 m/s asked, 0.6 allowed, reached at 2 m/s² after 0.3 s.
    drive(&mut sim, Twist::new(1.0, 0.0, 0.0), 0.1);
    assert!((sim.ground_truth().velocity.vx - 0.2).abs() < 1e-9);
    drive(&mut sim, Twist::new(1.0, 0.0, 0.0), 0.9);
    let gt = sim.ground_truth();
    assert!((gt.velocity.vx - 0.6).abs() < 1e-12);
    // Distance: 0.6·1.0 − ½·0.6·0.3 = 0.51 m (to the step discretisation).
    assert!((gt.pose.y - (-2.0 + 0.51)).abs() < 0.005, "{:?}", gt.pose);
    assert!((gt.distance - 0.51).abs() < 0.005);
    assert!(gt.pose.x.abs() < 1e-9);
}

#[test]
fn yaw_rate_is_capped_symmetrically() {
    // original-stack §7.17: the SIM plugin capped only +yaw. Not here.
    for sign in [1.0, -1.0] {
        let mut sim = ideal_at(0.0, -1.0, N);
        drive(&mut sim, Twist::new(0.0, 0.0, 3.0 * sign), 1.0);
        let w = sim.ground_truth().velocity.wz;
        assert!((w - sign * 1.0).abs() < 1e-12, "wz {w}");
    }
}

#[test]
fn holonomic_strafe_moves_sideways() {
    let mut sim = ideal_at(0.0, -1.0, N);
    drive(&mut sim, Twist::new(0.0, 0.3, 0.0), 1.0);
    let p = sim.ground_truth().pose;
    // Heading north, +vy (left) is −x in the world.
    assert!(p.x < -0.25 && p.x > -0.3, "{p:?}");
    assert!((p.y + 1.0).abs() < 1e-9);
}

#[test]
fn stale_commands_stop_the_base() {
    let mut sim = ideal_at(0.0, -2.0, N);
    sim.command_velocity(Twist::new(0.5, 0.0, 0.0));
    sim.run_for(2.0);
    let gt = sim.ground_truth();
    assert!(gt.velocity.is_zero());
    // 0.25 s of acceleration (to 0.5 m/s) and 0.25 s of braking: ~0.125 m.
    assert!(gt.distance > 0.1 && gt.distance < 0.15, "{}", gt.distance);
}

#[test]
fn collisions_stop_the_base_and_are_counted_once_per_contact() {
    // Strafe left (west) into the SW block face at x = −0.75.
    let mut sim = ideal_at(0.0, -1.0, N);
    drive(&mut sim, Twist::new(0.0, 0.5, 0.0), 3.0);
    let gt = sim.ground_truth().clone();
    assert_eq!(gt.collisions, 1);
    assert!(gt.in_contact);
    assert!(gt.velocity.is_zero());
    let half_width = sim.config().robot.width / 2.0;
    assert!(gt.pose.x > -0.75 + half_width - 1e-9, "{:?}", gt.pose);
    assert!(gt.pose.x < -0.75 + half_width + 0.01, "{:?}", gt.pose);
    // Back off, then hit again: a second contact.
    drive(&mut sim, Twist::new(0.0, -0.3, 0.0), 1.0);
    assert!(!sim.ground_truth().in_contact);
    drive(&mut sim, Twist::new(0.0, 0.5, 0.0), 2.0);
    assert_eq!(sim.ground_truth().collisions, 2);
}

#[test]
fn odometry_is_exact_without_drift_and_drifts_with_it() {
    let script = |sim: &mut Sim| {
        drive(sim, Twist::new(0.4, 0.0, 0.0), 4.0);
        drive(sim, Twist::new(0.0, 0.0, 0.5), 3.0);
        drive(sim, Twist::new(0.3, 0.1, 0.0), 2.0);
    };
    let mut clean = ideal_at(0.0, -2.0, N);
    script(&mut clean);
    let o = clean.odometry().unwrap().data;
    let t = clean.ground_truth().pose;
    assert!((o.x - t.x).abs() < 1e-9 && (o.y - t.y).abs() < 1e-9 && (o.yaw - t.yaw).abs() < 1e-9);

    let w = mall();
    let mut cfg = SimConfig::ideal(&w).with_seed(7);
    cfg.faults.odom_drift = 0.05;
    let mut drifty = Sim::new(w, cfg);
    script(&mut drifty);
    let o = drifty.odometry().unwrap().data;
    let t = drifty.ground_truth().pose;
    assert_eq!(
        t,
        clean.ground_truth().pose,
        "drift never touches the truth"
    );
    let err = (o.x - t.x).hypot(o.y - t.y);
    assert!(err > 1e-4, "odometry should drift: {err}");
}

fn sim_with(f: impl FnOnce(&mut SimConfig)) -> Sim {
    let w = mall();
    let mut cfg = SimConfig::ideal(&w);
    f(&mut cfg);
    Sim::new(w, cfg)
}

/// In front of burger_red's hand-placed burger (track id 1), aimed at it.
/// From (-1.6, `y`) facing east, starts grasping item 1 (the burger) at
/// the point its detection gives.
fn start_burger_grasp(sim: &mut Sim, y: f64) -> Detection {
    sim.set_pose(Pose2D { x: -1.6, y, yaw: E });
    let det = *sim
        .object_detections()
        .unwrap()
        .data
        .iter()
        .find(|d| d.track_id == Some(1))
        .unwrap();
    sim.start_grasp(det.class, det.point.unwrap()).unwrap();
    det
}

fn grasp_burger(sim: &mut Sim) -> GripperState {
    let det = start_burger_grasp(sim, -1.0);
    assert_eq!(sim.gripper(), GripperState::Busy);
    assert!(
        sim.start_grasp(det.class, det.point.unwrap()).is_err(),
        "busy"
    );
    sim.run_for(2.9);
    assert_eq!(sim.gripper(), GripperState::Busy);
    sim.run_for(0.2);
    sim.gripper()
}

#[test]
fn a_good_grasp_removes_the_object_and_carries_it() {
    let mut sim = sim_with(|c| c.sensors.grasp.base_success = 1.0);
    let before = sim.objects().len();
    assert_eq!(grasp_burger(&mut sim), GripperState::Succeeded);
    assert_eq!(sim.objects().len(), before - 1);
    assert_eq!(sim.ground_truth().carried, [1, 0, 0, 0]);
    assert_eq!(
        sim.ground_truth().carried_items(),
        vec![(DetClass::Hamburger, 1)]
    );
    sim.run_for(0.2);
    assert!(!sim
        .object_detections()
        .unwrap()
        .data
        .iter()
        .any(|d| d.track_id == Some(1)));
    sim.reset_gripper();
    assert_eq!(sim.gripper(), GripperState::Idle);
}

#[test]
fn a_crowded_shelf_makes_grasps_fail() {
    // The second hamburger on the shelf sits 0.13 m away; a crowd radius
    // of 0.2 m makes it a neighbour, and a full penalty makes it fatal.
    let mut sim = sim_with(|c| {
        c.sensors.grasp.base_success = 1.0;
        c.sensors.grasp.crowd_radius = 0.2;
        c.sensors.grasp.crowd_penalty = 1.0;
    });
    let before = sim.objects().len();
    assert_eq!(grasp_burger(&mut sim), GripperState::Failed);
    assert_eq!(sim.objects().len(), before);
    assert_eq!(sim.ground_truth().carried, [0; 4]);
}

#[test]
fn misaligned_or_moving_grasps_fail() {
    // Aim at the right point but stand 0.1 m off to the side.
    let mut sim = sim_with(|c| c.sensors.grasp.base_success = 1.0);
    start_burger_grasp(&mut sim, -0.92);
    sim.run_for(3.1);
    assert_eq!(sim.gripper(), GripperState::Failed);
    // Aligned, but driving away during the grasp.
    let mut sim = sim_with(|c| c.sensors.grasp.base_success = 1.0);
    start_burger_grasp(&mut sim, -1.0);
    drive(&mut sim, Twist::new(-0.2, 0.0, 0.0), 3.1);
    assert_eq!(sim.gripper(), GripperState::Failed);
    // Not an item.
    assert!(sim.start_grasp(DetClass::Left, [0.0, 0.0, 0.3]).is_err());
}

#[test]
fn grasp_fail_fault_forces_failure() {
    let mut sim = sim_with(|c| {
        c.sensors.grasp.base_success = 1.0;
        c.faults.grasp_fail = 1.0;
    });
    assert_eq!(grasp_burger(&mut sim), GripperState::Failed);
}

#[test]
fn pickup_zone_in_ground_truth() {
    let sim = ideal_at(0.0, 3.2, N);
    assert!(sim.ground_truth().in_pickup_zone);
    let sim = ideal_at(0.0, 2.5, N);
    assert!(!sim.ground_truth().in_pickup_zone);
}

#[test]
fn nonsense_programmatic_settings_do_not_panic() {
    let w = mall();
    let mut cfg = SimConfig::ideal(&w);
    cfg.sensors.costmap.resolution = f64::NAN;
    cfg.sensors.costmap.width = 0;
    cfg.sensors.tags.rate = -1.0;
    cfg.robot.physics_rate = 0.0;
    let mut sim = Sim::new(w, cfg);
    sim.command_velocity(Twist::new(f64::NAN, 0.1, f64::INFINITY));
    for _ in 0..50 {
        sim.step();
    }
    assert!(sim.tags().is_none(), "a negative rate disables the stream");
    assert!(sim.ground_truth().pose.x.is_finite());
}
