//! Sensor streams against hand-computed geometry.

mod common;
use canopy_port::{occupancy, DetClass, Detection, Robot};
use common::*;

#[test]
fn costmap_marks_walls_at_known_distances_and_hides_what_is_behind() {
    // In the x = 0 corridor, heading north: the SW block face (x = -0.75) is
    // 0.77 m to the left, the SE face (x = 0.75) 0.73 m to the right, the
    // arena wall (y = -3.5) 2.5 m behind.
    let sim = ideal_at(0.02, -1.0, N);
    let cm = &sim.costmap().unwrap().data;
    assert_eq!((cm.width, cm.height, cm.resolution), (61, 61, 0.1));
    assert!((cm.origin_x + 3.05).abs() < 1e-12 && (cm.origin_y + 3.05).abs() < 1e-12);
    let robot = cm.cell_of(0.0, 0.0);
    assert_eq!(robot, (30, 30));
    assert_eq!(cm.get(30, 30), Some(occupancy::FREE));
    // Left (+y in the robot frame): row of y = 0.77 is 38.
    assert_eq!(cm.cell_of(0.0, 0.77), (30, 38));
    assert_eq!(cm.get(30, 37), Some(occupancy::FREE));
    assert_eq!(cm.get(30, 38), Some(occupancy::OCCUPIED));
    assert_eq!(
        cm.get(30, 39),
        Some(occupancy::UNKNOWN),
        "inside the block: not seen"
    );
    assert_eq!(cm.get(30, 45), Some(occupancy::UNKNOWN));
    // Right: y = -0.73 is row 23.
    assert_eq!(cm.get(30, 24), Some(occupancy::FREE));
    assert_eq!(cm.get(30, 23), Some(occupancy::OCCUPIED));
    assert_eq!(cm.get(30, 22), Some(occupancy::UNKNOWN));
    // Behind: x = -2.5 is column 5; beyond the arena wall nothing is free.
    assert_eq!(cm.get(6, 30), Some(occupancy::FREE));
    assert_eq!(cm.get(5, 30), Some(occupancy::OCCUPIED));
    assert_eq!(cm.get(4, 30), Some(occupancy::UNKNOWN));
    // Ahead: the N block's south face (y = 1.5) is 2.5 m away: column 55.
    assert_eq!(cm.get(54, 30), Some(occupancy::FREE));
    assert_eq!(cm.get(55, 30), Some(occupancy::OCCUPIED));
    assert_eq!(cm.get(56, 30), Some(occupancy::UNKNOWN));
    // Ahead-left, the y = 0.75 corridor opens to the west: beyond the 3 m
    // range nothing is seen (row 30 + 29 = 2.9 m to the left is out of range
    // diagonally).
    assert_eq!(cm.get(48, 59), Some(occupancy::UNKNOWN));
    // No cell behind a wall is ever free: some point of every free cell is
    // in free space and in sight of the robot.
    let w = sim.world();
    let robot = canopy_sim::geom::Vec2::new(0.02, -1.0);
    let mut free = 0;
    for row in 0..cm.height as i64 {
        for col in 0..cm.width as i64 {
            if cm.get(col, row) != Some(occupancy::FREE) {
                continue;
            }
            free += 1;
            let visible = (0..=10).any(|i| {
                (0..=10).any(|j| {
                    let x = cm.origin_x + (col as f64 + i as f64 / 10.0) * 0.1;
                    let y = cm.origin_y + (row as f64 + j as f64 / 10.0) * 0.1;
                    // Robot frame -> world, heading north: x_r -> +y, y_r -> -x.
                    let p = canopy_sim::geom::Vec2::new(0.02 - y, -1.0 + x);
                    w.is_free(p) && !w.segment_blocked(robot, p)
                })
            });
            assert!(visible, "free cell ({col},{row}) is behind a wall");
        }
    }
    assert!(free > 300, "only {free} free cells");
}

#[test]
fn costmap_blind_zone_only_when_configured() {
    let w = mall();
    let mut cfg = canopy_sim::SimConfig::ideal(&w);
    cfg.sensors.costmap.min_range = 0.9;
    let mut sim = canopy_sim::Sim::new(w, cfg);
    sim.set_pose(canopy_port::Pose2D {
        x: 0.02,
        y: -1.0,
        yaw: N,
    });
    let cm = &sim.costmap().unwrap().data;
    // The side walls at 0.73/0.77 m are inside the 0.9 m blind zone: invisible.
    assert_eq!(cm.get(30, 38), Some(occupancy::UNKNOWN));
    assert_eq!(cm.get(30, 23), Some(occupancy::UNKNOWN));
    // The wall behind, 2.5 m away, is still seen.
    assert_eq!(cm.get(5, 30), Some(occupancy::OCCUPIED));
}

#[test]
fn tag_pose_facing_the_board_squarely() {
    // SB09 at (0, 0.629), read heading N; tags 15 (left slot -0.0655) and
    // 16 (right slot +0.0879) at z 0.325. Camera at z 0.30, 0.5 m in front.
    let sim = ideal_at(0.0, 0.129, N);
    let tags = &sim.tags().unwrap().data;
    let ids: Vec<u32> = tags.iter().map(|t| t.id).collect();
    assert_eq!(ids, vec![15, 16]);
    let t15 = tags[0];
    let t16 = tags[1];
    assert!((t15.x + 0.0655).abs() < 1e-9, "{t15:?}");
    assert!((t16.x - 0.0879).abs() < 1e-9, "{t16:?}");
    assert!((t16.z - 0.5).abs() < 1e-9);
    assert!((t16.y + 0.025).abs() < 1e-9, "tag above the camera: y < 0");
    assert!(t16.yaw.abs() < 1e-12);
    assert_eq!(t16.size, 0.021);
}

#[test]
fn tag_pose_at_an_angle() {
    // Same spot, robot turned 0.2 rad to the left (CCW): the tag needs the
    // robot to turn right, yaw = read heading - robot heading = -0.2.
    let a: f64 = 0.2;
    let sim = ideal_at(0.0, 0.129, N + a);
    let t16 = sim
        .tags()
        .unwrap()
        .data
        .iter()
        .find(|t| t.id == 16)
        .copied()
        .unwrap();
    let (dx, dy) = (0.0879, 0.5);
    let z = -dx * a.sin() + dy * a.cos();
    let x = dx * a.cos() + dy * a.sin();
    assert!(
        (t16.z - z).abs() < 1e-9 && (t16.x - x).abs() < 1e-9,
        "{t16:?}"
    );
    assert!((t16.yaw + a).abs() < 1e-9);
}

#[test]
fn tag_field_of_view_edges() {
    // hfov 69.4 deg: half 34.7 deg. Tag 16 at depth 0.5, lateral offset
    // 0.5 tan(34 deg) is inside, 0.5 tan(35.5 deg) outside.
    for (deg, seen) in [
        (34.0f64, true),
        (35.5, false),
        (-34.0, true),
        (-35.5, false),
    ] {
        let lateral = 0.5 * deg.to_radians().tan();
        let sim = ideal_at(0.0879 - lateral, 0.129, N);
        let has = sim.tags().unwrap().data.iter().any(|t| t.id == 16);
        assert_eq!(has, seen, "at {deg} deg");
    }
}

#[test]
fn tag_range_and_incidence_limits() {
    // Range 2.0 m.
    let sim = ideal_at(0.0879, 0.629 - 1.95, N);
    assert!(sim.tags().unwrap().data.iter().any(|t| t.id == 16));
    let sim = ideal_at(0.0879, 0.629 - 2.05, N);
    assert!(!sim.tags().unwrap().data.iter().any(|t| t.id == 16));
    // Incidence limit 60 deg: look at tag 16 from 55 and 65 deg off its normal.
    for (deg, seen) in [(55.0f64, true), (65.0, false)] {
        let r = deg.to_radians();
        let (tx, ty) = (0.0879, 0.629);
        let (x, y) = (tx + 0.6 * r.sin(), ty - 0.6 * r.cos());
        let heading = (ty - y).atan2(tx - x);
        let sim = ideal_at(x, y, heading);
        let has = sim.tags().unwrap().data.iter().any(|t| t.id == 16);
        assert_eq!(has, seen, "at {deg} deg");
    }
}

/// The mall with every tag's side set to `size`, robot at `(x, y, yaw)`.
fn ideal_with_tag_size(size: f64, x: f64, y: f64, yaw: f64) -> canopy_sim::Sim {
    let mut w = mall();
    for t in &mut w.tags {
        t.size = size;
    }
    let cfg = canopy_sim::SimConfig::ideal(&w);
    let mut sim = canopy_sim::Sim::new(w, cfg);
    sim.set_pose(canopy_port::Pose2D { x, y, yaw });
    sim
}

#[test]
fn a_tags_side_scales_its_detection_range_and_noise() {
    // Range 2.0 m is for a 21 mm tag: a 10.5 mm tag is read to 1.0 m, a
    // 31.5 mm one to 3.0 m.
    let seen = |size: f64, depth: f64| {
        let sim = ideal_with_tag_size(size, 0.0879, 0.629 - depth, N);
        let t = sim
            .tags()
            .unwrap()
            .data
            .iter()
            .find(|t| t.id == 16)
            .copied();
        if let Some(t) = t {
            assert_eq!(t.size, size, "the detection reports the tag's side");
        }
        t.is_some()
    };
    assert_eq!(canopy_sim::REFERENCE_TAG_SIZE, 0.021);
    assert!(seen(0.0105, 0.95));
    assert!(!seen(0.0105, 1.05));
    assert!(seen(0.021, 1.95));
    assert!(!seen(0.021, 2.05));
    assert!(seen(0.0315, 2.9));
    // Noise: the spread of the depth estimate at 0.9 m shrinks with the side.
    let spread = |size: f64| {
        let mut w = mall();
        for t in &mut w.tags {
            t.size = size;
        }
        let cfg = canopy_sim::SimConfig::for_world(&w).with_seed(7);
        let mut sim = canopy_sim::Sim::new(w, cfg);
        sim.set_pose(canopy_port::Pose2D {
            x: 0.0879,
            y: 0.629 - 0.9,
            yaw: N,
        });
        let mut zs = Vec::new();
        for _ in 0..400 {
            sim.step();
            if let Some(t) = sim.tags().unwrap().data.iter().find(|t| t.id == 16) {
                zs.push(t.z);
            }
        }
        assert!(zs.len() > 20, "{} detections", zs.len());
        let m = zs.iter().sum::<f64>() / zs.len() as f64;
        (zs.iter().map(|z| (z - m).powi(2)).sum::<f64>() / zs.len() as f64).sqrt()
    };
    let (small, big) = (spread(0.0105), spread(0.042));
    assert!(small > 2.5 * big, "σ {small} (10.5 mm) vs {big} (42 mm)");
}

#[test]
fn tags_behind_walls_are_not_seen() {
    // SB04 (-1.879, -2.75), read heading W, tag 6. From (-0.6, -2.4) the
    // sight line stays south of the SW block; from (-0.6, -1.5) it crosses it.
    let aim = |x: f64, y: f64| (-2.75 - y).atan2(-1.879 - x);
    let sim = ideal_at(-0.6, -2.4, aim(-0.6, -2.4));
    assert!(sim.tags().unwrap().data.iter().any(|t| t.id == 6));
    let sim = ideal_at(-0.6, -1.5, aim(-0.6, -1.5));
    assert!(!sim.tags().unwrap().data.iter().any(|t| t.id == 6));
}

fn board_boxes(dets: &[Detection]) -> Vec<Detection> {
    // Arrow and icon boxes are small; store fronts are large.
    dets.iter()
        .filter(|d| (d.bbox.x2 - d.bbox.x1) * (d.bbox.y2 - d.bbox.y1) < 4000.0)
        .copied()
        .collect()
}

/// The original pairing: each arrow with the nearest icon in pixels.
fn pair(dets: &[Detection]) -> Vec<(DetClass, DetClass)> {
    let mut out = Vec::new();
    for a in dets.iter().filter(|d| d.class.is_direction()) {
        let (ax, ay) = a.bbox.center();
        let icon = dets
            .iter()
            .filter(|d| d.class.is_poi())
            .min_by(|p, q| {
                let (px, py) = p.bbox.center();
                let (qx, qy) = q.bbox.center();
                ((px - ax).hypot(py - ay)).total_cmp(&(qx - ax).hypot(qy - ay))
            })
            .unwrap();
        out.push((a.class, icon.class));
    }
    out.sort();
    out
}

#[test]
fn board_layout_seen_from_the_left_and_the_right() {
    let expect = vec![
        (DetClass::Left, DetClass::ConvenienceStore),
        (DetClass::Right, DetClass::Pharmacy),
    ];
    let height = |d: &Detection| d.bbox.y2 - d.bbox.y1;
    for (x, from_left) in [(-0.3, true), (0.3, false)] {
        let heading = (0.629f64 - 0.129).atan2(0.0 - x);
        let sim = ideal_at(x, 0.129, heading);
        let dets = board_boxes(&sim.sign_detections().unwrap().data);
        assert_eq!(dets.len(), 4, "{dets:?}");
        assert_eq!(
            pair(&dets),
            expect,
            "from the {}",
            if from_left { "left" } else { "right" }
        );
        let left = dets.iter().find(|d| d.class == DetClass::Left).unwrap();
        let right = dets.iter().find(|d| d.class == DetClass::Right).unwrap();
        // Left arrow left of the right arrow in the image, each above its icon.
        assert!(left.bbox.center().0 < right.bbox.center().0);
        let conv = dets
            .iter()
            .find(|d| d.class == DetClass::ConvenienceStore)
            .unwrap();
        assert!(left.bbox.center().1 < conv.bbox.center().1);
        // The nearer slot looks bigger: from the left, the left slot.
        if from_left {
            assert!(height(left) > height(right));
        } else {
            assert!(height(left) < height(right));
        }
    }
}

#[test]
fn board_box_projection_matches_pinhole_numbers() {
    // Square in front of SB09 at 0.5 m: the right arrow's centre is at
    // x = 0.0879 m, z = 0.405 + 0.0155 m, camera at z 0.30.
    let sim = ideal_at(0.0, 0.129, N);
    let f = 480.0 / (69.4f64.to_radians() / 2.0).tan();
    let dets = board_boxes(&sim.sign_detections().unwrap().data);
    let right = dets.iter().find(|d| d.class == DetClass::Right).unwrap();
    let (u, v) = right.bbox.center();
    assert!((u - (480.0 + f * 0.0879 / 0.5)).abs() < 1e-6, "u {u}");
    assert!(
        (v - (270.0 - f * (0.405 + 0.0155 - 0.30) / 0.5)).abs() < 1e-6,
        "v {v}"
    );
}

#[test]
fn store_fronts_and_items_are_detected_in_front_of_a_store() {
    // 0.3 m in front of burger_red (front at x = -1.25, facing W), looking east.
    let sim = ideal_at(-1.6, -1.0, E);
    let signs = &sim.sign_detections().unwrap().data;
    assert!(signs.iter().any(|d| d.class == DetClass::HamburgerStore));
    let objs = &sim.object_detections().unwrap().data;
    assert_eq!(objs.len(), 2, "{objs:?}");
    // The hand-placed burger at (-1.302, -1.030): 0.298 ahead, 0.03 right,
    // 0.05 below the camera (items at z 0.25, camera at 0.30).
    let b = objs.iter().find(|d| d.track_id == Some(1)).unwrap();
    assert_eq!(b.class, DetClass::Hamburger);
    let p = b.point.unwrap();
    assert!(
        (p[0] - 0.03).abs() < 1e-9 && (p[1] - 0.05).abs() < 1e-9 && (p[2] - 0.298).abs() < 1e-9,
        "{p:?}"
    );
    // Track ids are stable from frame to frame.
    let ids: Vec<_> = objs.iter().map(|d| d.track_id).collect();
    let mut sim = sim;
    sim.run_for(0.5);
    let again: Vec<_> = sim
        .object_detections()
        .unwrap()
        .data
        .iter()
        .map(|d| d.track_id)
        .collect();
    assert_eq!(ids, again);
}

#[test]
fn sensor_rates_and_sequence_numbers() {
    let mut sim = ideal_at(0.0, -2.0, N);
    let mut last = [
        sim.costmap().unwrap().seq,
        sim.tags().unwrap().seq,
        sim.sign_detections().unwrap().seq,
        sim.object_detections().unwrap().seq,
        sim.odometry().unwrap().seq,
    ];
    let mut counts = [0u32; 5];
    for _ in 0..100 {
        sim.step();
        let seqs = [
            sim.costmap().unwrap().seq,
            sim.tags().unwrap().seq,
            sim.sign_detections().unwrap().seq,
            sim.object_detections().unwrap().seq,
            sim.odometry().unwrap().seq,
        ];
        for k in 0..5 {
            if seqs[k] != last[k] {
                assert_eq!(seqs[k], last[k] + 1);
                counts[k] += 1;
                last[k] = seqs[k];
            }
        }
    }
    // One second: costmap 10 Hz, tags 20 Hz, signs 10 Hz, objects 15 Hz, odometry 50 Hz.
    assert_eq!(counts, [10, 20, 10, 15, 50]);
    assert!((sim.costmap().unwrap().stamp - 1.0).abs() < 1e-9);
}
