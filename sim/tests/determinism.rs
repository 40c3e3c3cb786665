//! Same world, seed and commands: the same streams and truth, bit for bit.
//! Fault knobs change what the robot senses in the documented way.

mod common;
use canopy_port::{Robot, Twist};
use canopy_sim::{Faults, Sim, SimConfig};
use common::*;

/// Everything the robot saw and what really happened, per step.
fn record(cfg: SimConfig, seconds: f64) -> Vec<String> {
    let mut sim = Sim::new(mall(), cfg);
    let n = (seconds / sim.physics_dt()) as usize;
    let mut log = Vec::with_capacity(n);
    for i in 0..n {
        // A scripted drive: north, a turn, a strafe, a stop.
        let t = i as f64 * 0.01;
        let cmd = if t < 4.0 {
            Twist::new(0.4, 0.0, 0.0)
        } else if t < 6.0 {
            Twist::new(0.0, 0.0, 0.6)
        } else if t < 8.0 {
            Twist::new(0.2, -0.2, -0.3)
        } else {
            Twist::ZERO
        };
        sim.command_velocity(cmd);
        sim.step();
        log.push(format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            sim.odometry(),
            sim.costmap().map(|c| (
                c.seq,
                c.stamp,
                c.data.data.iter().map(|v| *v as i64).sum::<i64>()
            )),
            sim.tags(),
            sim.sign_detections(),
            sim.object_detections(),
            sim.ground_truth(),
            sim.gripper(),
        ));
    }
    log
}

fn noisy(seed: u64) -> SimConfig {
    let w = mall();
    let mut cfg = SimConfig::for_world(&w).with_seed(seed);
    cfg.sensors.tags.dropout = 0.1;
    cfg.faults = Faults {
        tag_dropout: 0.1,
        tag_burst: 0.5,
        pose_noise: 1.0,
        detection_miss: 0.1,
        detection_swap: 0.1,
        false_positive: 0.2,
        odom_drift: 0.02,
        grasp_fail: 0.1,
        stuck: 1.0,
        // The image faults act on rendered frames only (the pixel path).
        ..Faults::default()
    };
    cfg
}

#[test]
fn same_seed_same_everything() {
    let a = record(noisy(42), 10.0);
    let b = record(noisy(42), 10.0);
    assert_eq!(a.len(), 1000);
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "diverged at step {i}");
    }
}

#[test]
fn another_seed_gives_another_stream() {
    let a = record(noisy(1), 10.0);
    let b = record(noisy(2), 10.0);
    assert_ne!(a, b);
}

#[test]
fn full_costmap_is_identical_across_runs() {
    let run = || {
        let mut sim = Sim::new(mall(), noisy(5));
        for _ in 0..300 {
            sim.command_velocity(Twist::new(0.3, 0.0, 0.2));
            sim.step();
        }
        sim.costmap().unwrap().clone()
    };
    assert_eq!(run(), run());
}

fn count_tags(cfg: SimConfig, seconds: f64) -> (usize, usize) {
    // Parked 0.5 m in front of SB09: both tags visible every frame.
    let mut sim = Sim::new(mall(), cfg);
    sim.set_pose(canopy_port::Pose2D {
        x: 0.0,
        y: 0.129,
        yaw: N,
    });
    let mut frames = 0;
    let mut seen = 0;
    let mut last = u64::MAX;
    for _ in 0..(seconds / 0.01) as usize {
        sim.step();
        let t = sim.tags().unwrap();
        if t.seq != last {
            last = t.seq;
            frames += 1;
            seen += t.data.len();
        }
    }
    (frames, seen)
}

#[test]
fn tag_dropout_loses_that_share_of_tags() {
    let w = mall();
    let (frames, seen) = count_tags(SimConfig::ideal(&w), 20.0);
    assert_eq!(seen, 2 * frames);
    let mut cfg = SimConfig::ideal(&w).with_seed(3);
    cfg.faults.tag_dropout = 0.3;
    let (frames, seen) = count_tags(cfg, 20.0);
    let share = 1.0 - seen as f64 / (2 * frames) as f64;
    assert!((share - 0.3).abs() < 0.06, "lost {share}");
    let mut cfg = SimConfig::ideal(&w);
    cfg.faults.tag_dropout = 1.0;
    assert_eq!(count_tags(cfg, 2.0).1, 0);
}

#[test]
fn tag_bursts_lose_whole_stretches() {
    let w = mall();
    let mut cfg = SimConfig::ideal(&w).with_seed(11);
    cfg.faults.tag_burst = 2.0;
    let mut sim = Sim::new(w, cfg);
    sim.set_pose(canopy_port::Pose2D {
        x: 0.0,
        y: 0.129,
        yaw: N,
    });
    let mut empty_run = 0.0f64;
    let mut longest = 0.0f64;
    for _ in 0..6000 {
        sim.step();
        if sim.tags().unwrap().data.is_empty() {
            empty_run += 0.01;
            longest = longest.max(empty_run);
        } else {
            empty_run = 0.0;
        }
    }
    assert!(longest > 1.9 && longest < 2.2, "longest loss {longest}");
}

#[test]
fn stuck_fault_freezes_the_base_for_its_duration() {
    let w = mall();
    let mut cfg = SimConfig::ideal(&w).with_seed(9);
    cfg.faults.stuck = 3.0;
    let mut sim = Sim::new(w, cfg);
    sim.set_pose(canopy_port::Pose2D {
        x: -2.0,
        y: -2.75,
        yaw: N,
    });
    let mut stuck_time = 0.0;
    for _ in 0..6500 {
        // Drive up and down the x = -2 corridor (never into a wall).
        let phase = (sim.time() / 8.0) as i64 % 2;
        let vx = if phase == 0 { 0.5 } else { -0.5 };
        sim.command_velocity(Twist::new(vx, 0.0, 0.0));
        let before = sim.ground_truth().pose;
        sim.step();
        if sim.ground_truth().stuck {
            stuck_time += 0.01;
            assert_eq!(sim.ground_truth().pose, before);
        }
    }
    assert!((stuck_time - 3.0f64).abs() < 0.02, "stuck for {stuck_time}");
}

#[test]
fn detection_faults_miss_swap_and_invent_boxes() {
    let parked = |f: &dyn Fn(&mut SimConfig)| {
        let w = mall();
        let mut cfg = SimConfig::ideal(&w).with_seed(4);
        f(&mut cfg);
        let mut sim = Sim::new(w, cfg);
        sim.set_pose(canopy_port::Pose2D {
            x: 0.0,
            y: 0.129,
            yaw: N,
        });
        let mut boxes = Vec::new();
        let mut last = u64::MAX;
        for _ in 0..2000 {
            sim.step();
            let d = sim.sign_detections().unwrap();
            if d.seq != last {
                last = d.seq;
                boxes.push(d.data.clone());
            }
        }
        boxes
    };
    let clean = parked(&|_| {});
    let n0: usize = clean.iter().map(Vec::len).sum();
    let missed = parked(&|c| c.faults.detection_miss = 0.5);
    let n1: usize = missed.iter().map(Vec::len).sum();
    assert!((n1 as f64 / n0 as f64 - 0.5).abs() < 0.08, "{n1}/{n0}");
    let swapped = parked(&|c| c.faults.detection_swap = 1.0);
    // Every icon changed class; arrows did not.
    let classes = |b: &[Vec<canopy_port::Detection>], c: canopy_port::DetClass| {
        b.iter().flatten().filter(|d| d.class == c).count()
    };
    assert_eq!(
        classes(&swapped, canopy_port::DetClass::Left),
        classes(&clean, canopy_port::DetClass::Left)
    );
    // Noise-free boxes are identical from frame to frame: the box where the
    // pharmacy icon is never carries `pharmacy` once every icon is swapped.
    let icon = clean[0]
        .iter()
        .find(|d| d.class == canopy_port::DetClass::Pharmacy && (d.bbox.x2 - d.bbox.x1) < 80.0)
        .unwrap()
        .bbox;
    for frame in &swapped {
        let d = frame.iter().find(|d| d.bbox == icon).unwrap();
        assert_ne!(d.class, canopy_port::DetClass::Pharmacy);
        assert!(d.class.is_poi());
    }
    let spurious = parked(&|c| c.faults.false_positive = 0.5);
    let n2: usize = spurious.iter().map(Vec::len).sum();
    let extra = (n2 - n0) as f64 / clean.len() as f64;
    assert!((extra - 0.5).abs() < 0.1, "extra per frame {extra}");
}
