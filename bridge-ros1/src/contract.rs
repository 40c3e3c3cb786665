//! The topic contract of the original stack (docs/ros1.md): default topic
//! names and the conversions between its messages and the robot port's
//! types, in both directions. Everything here is pure (no ROS connection),
//! so the conventions are unit-tested without a master.
//!
//! Conventions kept from the original:
//! - `/tag_detections`: `pose.pose.pose` in the camera optical frame
//!   (x right, y down, z depth), `orientation.z` read as the relative yaw,
//!   `id[0]` the tag id, `size[0]` its side.
//! - `/map/local_map/obstacle`: a robot-frame grid (x forward, y left),
//!   row-major, origin = the robot-frame corner of cell (0, 0).
//! - `/yolo_rs/xy`, `/yolo_usb/center_point`: one PointStamped per box,
//!   `frame_id` = class label, x, y = box centre in pixels; boxes of one
//!   image share `header.stamp`. `z` is 0 in the original; canopy reads a
//!   positive `z` as the box height in pixels (its simulator sends it).
//! - `/yolo_rs/depth_xyz`: one PointStamped per item, XYZ in metres in the
//!   optical frame, `frame_id` = `class` (SIM) or `class:track_id` (REAL).
//! - `/yolo_usb/detections_2d`: `class_id,x1,y1,x2,y2,conf`, one box per
//!   line (or `;`-separated); one message is one image.

// Generated ROS messages have many fields; filling a default one field by
// field reads like the message definition.
#![allow(clippy::field_reassign_with_default)]

use crate::msgs::{apriltag_ros, geometry_msgs, nav_msgs, std_msgs};
use canopy_port::{BBox, Costmap, DetClass, Detection, Pose2D, TagDetection, Twist};

/// Default topic names (the original's, original-stack §1).
pub mod topics {
    pub const MAIN_GATE: &str = "/activate_main_controller";
    pub const ORDER: &str = "/input_order_list";
    pub const ODOMETRY: &str = "/odom";
    pub const POSE: &str = "/orb_slam3/pose_corrected";
    pub const COSTMAP: &str = "/map/local_map/obstacle";
    pub const TAGS: &str = "/tag_detections";
    pub const SIGNS_XY: &str = "/yolo_rs/xy";
    pub const SIGNS_CENTER: &str = "/yolo_usb/center_point";
    pub const SIGNS_2D: &str = "/yolo_usb/detections_2d";
    pub const OBJECTS: &str = "/yolo_rs/depth_xyz";
    pub const OBJECT_DETECTED: &str = "/yolo_rs/object_detected";
    pub const GRASP_SUCCESS: &str = "/grasping_success_mark";
    pub const GRASP_TRIGGER: &str = "/activate_object_grasping";
    pub const CMD_VEL: &str = "/cmd_vel";
    pub const SEMANTIC_ENTRIES: &str = "/semantic_mapping_entries";
    pub const NEXT_ACTION: &str = "/next_controller_action";
    pub const MARKERS: &str = "/semantic_map_markers";
    pub const STATUS: &str = "~status";
    pub const CLOCK: &str = "/clock";
    /// Ground truth of `canopy ros1 sim`, for evaluation only (JSON).
    pub const GROUND_TRUTH: &str = "/canopy_sim/ground_truth";
}

/// Why a message is out of contract.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ContractError {
    #[error("{0}")]
    Bad(String),
}

fn bad<T>(msg: impl Into<String>) -> Result<T, ContractError> {
    Err(ContractError::Bad(msg.into()))
}

/// Seconds of a ROS time.
pub fn secs(t: rosrust::Time) -> f64 {
    t.sec as f64 + t.nsec as f64 * 1e-9
}

/// A ROS time from seconds (negative or non-finite: 0).
pub fn time_of(s: f64) -> rosrust::Time {
    if !(s.is_finite() && s > 0.0) {
        return rosrust::Time::new();
    }
    rosrust::Time::from_nanos((s * 1e9).round() as i64)
}

fn finite(vals: &[f64]) -> bool {
    vals.iter().all(|v| v.is_finite())
}

/// Yaw (about z) of a unit quaternion.
pub fn yaw_of(q: &geometry_msgs::Quaternion) -> f64 {
    (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z))
}

/// The quaternion of a rotation by `yaw` about z.
pub fn quat_of_yaw(yaw: f64) -> geometry_msgs::Quaternion {
    geometry_msgs::Quaternion {
        x: 0.0,
        y: 0.0,
        z: (yaw * 0.5).sin(),
        w: (yaw * 0.5).cos(),
    }
}

/// A planar pose from a 3-D pose (z dropped, yaw from the quaternion).
pub fn pose2d(p: &geometry_msgs::Pose) -> Result<Pose2D, ContractError> {
    let o = &p.orientation;
    let q = [o.x, o.y, o.z, o.w];
    if !finite(&[p.position.x, p.position.y]) || !finite(&q) {
        return bad("pose has a non-finite component");
    }
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(0.5..=1.5).contains(&n) {
        return bad(format!(
            "orientation is not a unit quaternion (norm {n:.3})"
        ));
    }
    Ok(Pose2D {
        x: p.position.x,
        y: p.position.y,
        yaw: yaw_of(o),
    })
}

/// A 3-D pose (z = 0) from a planar one.
pub fn pose3d(p: Pose2D) -> geometry_msgs::Pose {
    geometry_msgs::Pose {
        position: geometry_msgs::Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        orientation: quat_of_yaw(p.yaw),
    }
}

/// The port's costmap from an OccupancyGrid (robot frame, no rotation).
pub fn costmap_of(m: &nav_msgs::OccupancyGrid) -> Result<Costmap, ContractError> {
    let i = &m.info;
    // float32 on the wire: take the shortest decimal that is this f32
    // (0.1, not 0.10000000149), so cell arithmetic matches the sender's.
    let res = i.resolution.to_string().parse::<f64>().unwrap_or(f64::NAN);
    if !(res.is_finite() && res > 0.0) {
        return bad(format!("resolution {res} is not a positive number"));
    }
    let cells = i.width as u64 * i.height as u64;
    if i.width == 0 || i.height == 0 || cells != m.data.len() as u64 {
        return bad(format!(
            "grid is {}x{} but holds {} cells",
            i.width,
            i.height,
            m.data.len()
        ));
    }
    let o = &i.origin;
    if !finite(&[o.position.x, o.position.y]) {
        return bad("origin is not finite");
    }
    let yaw = yaw_of(&o.orientation);
    if !yaw.is_finite() || yaw.abs() > 1e-6 {
        return bad("a rotated grid origin is not supported (the grid must be in the robot frame)");
    }
    if let Some(v) = m.data.iter().find(|v| **v < -1 || **v > 100) {
        return bad(format!("cell value {v} outside -1..=100"));
    }
    Ok(Costmap {
        width: i.width,
        height: i.height,
        resolution: res,
        origin_x: o.position.x,
        origin_y: o.position.y,
        data: m.data.clone(),
    })
}

/// An OccupancyGrid from the port's costmap (frame `frame`).
pub fn grid_of(c: &Costmap, stamp: rosrust::Time, frame: &str) -> nav_msgs::OccupancyGrid {
    let mut m = nav_msgs::OccupancyGrid::default();
    m.header.stamp = stamp;
    m.header.frame_id = frame.to_string();
    m.info.map_load_time = stamp;
    m.info.resolution = c.resolution as f32;
    m.info.width = c.width;
    m.info.height = c.height;
    m.info.origin = pose3d(Pose2D {
        x: c.origin_x,
        y: c.origin_y,
        yaw: 0.0,
    });
    m.data = c.data.clone();
    m
}

/// The tags of an AprilTagDetectionArray.
pub fn tags_of(
    m: &apriltag_ros::AprilTagDetectionArray,
) -> Result<Vec<TagDetection>, ContractError> {
    let mut out = Vec::with_capacity(m.detections.len());
    for (k, d) in m.detections.iter().enumerate() {
        let Some(&id) = d.id.first() else {
            return bad(format!("detection {k} has no id"));
        };
        if id < 0 {
            return bad(format!("detection {k} has a negative id {id}"));
        }
        let p = &d.pose.pose.pose;
        let v = [p.position.x, p.position.y, p.position.z, p.orientation.z];
        if !finite(&v) {
            return bad(format!("detection {k} (id {id}) has a non-finite pose"));
        }
        out.push(TagDetection {
            id: id as u32,
            x: v[0],
            y: v[1],
            z: v[2],
            yaw: v[3],
            size: d
                .size
                .first()
                .copied()
                .filter(|s| s.is_finite())
                .unwrap_or(0.0),
        });
    }
    Ok(out)
}

/// An AprilTagDetectionArray from port tags. `orientation.z` carries the
/// relative yaw, as the original controller reads it; `w` completes a unit
/// quaternion (|yaw| is clamped to 1 for that).
pub fn tag_array_of(
    tags: &[TagDetection],
    stamp: rosrust::Time,
    frame: &str,
) -> apriltag_ros::AprilTagDetectionArray {
    let mut m = apriltag_ros::AprilTagDetectionArray::default();
    m.header.stamp = stamp;
    m.header.frame_id = frame.to_string();
    for t in tags {
        let mut d = apriltag_ros::AprilTagDetection::default();
        d.id = vec![t.id as i32];
        d.size = vec![t.size];
        d.pose.header = m.header.clone();
        let p = &mut d.pose.pose.pose;
        p.position.x = t.x;
        p.position.y = t.y;
        p.position.z = t.z;
        let z = t.yaw.clamp(-1.0, 1.0);
        p.orientation.z = z;
        p.orientation.w = (1.0 - z * z).max(0.0).sqrt();
        m.detections.push(d);
    }
    m
}

/// Default box side for a centre-only sign detection (the original's
/// `z = 0`), px.
pub const NOMINAL_BOX_PX: f64 = 24.0;

/// A sign detection from a `/yolo_rs/xy`-style PointStamped.
pub fn sign_of_point(m: &geometry_msgs::PointStamped) -> Result<Detection, ContractError> {
    let label = m.header.frame_id.trim();
    let Some(class) = DetClass::from_label(label) else {
        return bad(format!("unknown class `{label}` in frame_id"));
    };
    let p = &m.point;
    if !finite(&[p.x, p.y, p.z]) || p.x < 0.0 || p.y < 0.0 || p.z < 0.0 {
        return bad(format!(
            "box centre ({}, {}, {}) is not a pixel position",
            p.x, p.y, p.z
        ));
    }
    let h = if p.z > 0.0 { p.z } else { NOMINAL_BOX_PX };
    Ok(Detection {
        class,
        confidence: 1.0,
        bbox: BBox {
            x1: p.x - h * 0.5,
            y1: p.y - h * 0.5,
            x2: p.x + h * 0.5,
            y2: p.y + h * 0.5,
        },
        point: None,
        track_id: None,
    })
}

/// A `/yolo_rs/xy` PointStamped from a detection (z = box height).
pub fn point_of_sign(d: &Detection, stamp: rosrust::Time) -> geometry_msgs::PointStamped {
    let (u, v) = d.bbox.center();
    let mut m = geometry_msgs::PointStamped::default();
    m.header.stamp = stamp;
    m.header.frame_id = d.class.label().to_string();
    m.point.x = u;
    m.point.y = v;
    m.point.z = (d.bbox.y2 - d.bbox.y1).max(0.0);
    m
}

/// An object detection from a `/yolo_rs/depth_xyz` PointStamped.
pub fn object_of_point(m: &geometry_msgs::PointStamped) -> Result<Detection, ContractError> {
    let id = m.header.frame_id.trim();
    let (label, track) = match id.split_once(':') {
        None => (id, None),
        Some((l, t)) => match t.trim().parse::<u32>() {
            Ok(n) => (l.trim(), Some(n)),
            Err(_) => return bad(format!("frame_id `{id}`: track id `{t}` is not a number")),
        },
    };
    let Some(class) = DetClass::from_label(label) else {
        return bad(format!("unknown class `{label}` in frame_id"));
    };
    let p = &m.point;
    if !finite(&[p.x, p.y, p.z]) || p.z <= 0.0 {
        return bad(format!(
            "point ({}, {}, {}) has no positive depth",
            p.x, p.y, p.z
        ));
    }
    Ok(Detection {
        class,
        confidence: 1.0,
        bbox: BBox::default(),
        point: Some([p.x, p.y, p.z]),
        track_id: track,
    })
}

/// A `/yolo_rs/depth_xyz` PointStamped (`class:track_id` when tracked).
pub fn point_of_object(d: &Detection, stamp: rosrust::Time) -> Option<geometry_msgs::PointStamped> {
    let p = d.point?;
    let mut m = geometry_msgs::PointStamped::default();
    m.header.stamp = stamp;
    m.header.frame_id = match d.track_id {
        Some(t) => format!("{}:{t}", d.class.label()),
        None => d.class.label().to_string(),
    };
    m.point.x = p[0];
    m.point.y = p[1];
    m.point.z = p[2];
    Some(m)
}

/// The boxes of one `/yolo_usb/detections_2d` message; `classes[id]` names
/// class index `id`.
pub fn signs_of_2d(text: &str, classes: &[DetClass]) -> Result<Vec<Detection>, ContractError> {
    let mut out = Vec::new();
    for line in text
        .split(['\n', ';'])
        .map(str::trim)
        .filter(|l| !l.is_empty())
    {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 6 {
            return bad(format!("`{line}`: expected class_id,x1,y1,x2,y2,conf"));
        }
        let Ok(id) = f[0].parse::<usize>() else {
            return bad(format!("`{line}`: class_id `{}` is not a number", f[0]));
        };
        let Some(&class) = classes.get(id) else {
            return bad(format!("`{line}`: class_id {id} outside the class list"));
        };
        let mut v = [0.0f64; 5];
        for (k, s) in f[1..].iter().enumerate() {
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() => v[k] = x,
                _ => return bad(format!("`{line}`: `{s}` is not a finite number")),
            }
        }
        if v[2] < v[0] || v[3] < v[1] || !(0.0..=1.0).contains(&v[4]) {
            return bad(format!(
                "`{line}`: box corners out of order or confidence outside 0..1"
            ));
        }
        out.push(Detection {
            class,
            confidence: v[4] as f32,
            bbox: BBox {
                x1: v[0],
                y1: v[1],
                x2: v[2],
                y2: v[3],
            },
            point: None,
            track_id: None,
        });
    }
    Ok(out)
}

/// One `/yolo_usb/detections_2d` message for a frame of boxes.
pub fn text_of_2d(dets: &[Detection]) -> String {
    dets.iter()
        .filter_map(|d| {
            let id = DetClass::ALL.iter().position(|c| *c == d.class)?;
            let b = d.bbox;
            Some(format!(
                "{id},{:.1},{:.1},{:.1},{:.1},{:.3}",
                b.x1, b.y1, b.x2, b.y2, d.confidence
            ))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The port's command from a Twist (non-finite components are out of contract).
pub fn twist_of(m: &geometry_msgs::Twist) -> Result<Twist, ContractError> {
    let v = [m.linear.x, m.linear.y, m.angular.z];
    if !finite(&v) {
        return bad("non-finite velocity");
    }
    Ok(Twist::new(v[0], v[1], v[2]))
}

/// A Twist from the port's command.
pub fn twist_msg(t: Twist) -> geometry_msgs::Twist {
    let mut m = geometry_msgs::Twist::default();
    m.linear.x = t.vx;
    m.linear.y = t.vy;
    m.angular.z = t.wz;
    m
}

/// A std_msgs/String.
pub fn string_msg(s: impl Into<String>) -> std_msgs::String {
    std_msgs::String { data: s.into() }
}

/// A std_msgs/Int32.
pub fn int_msg(v: i32) -> std_msgs::Int32 {
    std_msgs::Int32 { data: v }
}

/// An order text: non-empty and bounded.
pub fn order_of(m: &std_msgs::String) -> Result<String, ContractError> {
    let t = m.data.trim();
    if t.is_empty() {
        return bad("empty order text");
    }
    if t.len() > 4096 {
        return bad(format!("order text of {} bytes (limit 4096)", t.len()));
    }
    Ok(t.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn costmap_round_trip_and_bad_sizes() {
        let c = Costmap {
            width: 3,
            height: 2,
            resolution: 0.1,
            origin_x: -0.15,
            origin_y: -0.1,
            data: vec![0, 100, -1, 0, 97, 0],
        };
        let g = grid_of(&c, time_of(1.5), "camera_link");
        assert_eq!(costmap_of(&g).unwrap(), c);
        let mut short = g.clone();
        short.data.pop();
        assert!(costmap_of(&short).unwrap_err().to_string().contains("3x2"));
        let mut nan = g.clone();
        nan.info.resolution = f32::NAN;
        assert!(costmap_of(&nan).is_err());
        let mut rot = g;
        rot.info.origin.orientation = quat_of_yaw(0.3);
        assert!(costmap_of(&rot).is_err());
    }

    #[test]
    fn tags_keep_the_original_yaw_convention() {
        let t = TagDetection {
            id: 7,
            x: 0.1,
            y: -0.05,
            z: 0.8,
            yaw: 0.2,
            size: 0.021,
        };
        let m = tag_array_of(&[t], time_of(2.0), "camera_optical");
        assert_eq!(m.detections[0].pose.pose.pose.orientation.z, 0.2);
        assert_eq!(tags_of(&m).unwrap(), vec![t]);
        let mut nan = m.clone();
        nan.detections[0].pose.pose.pose.position.z = f64::NAN;
        assert!(tags_of(&nan).is_err());
        let mut noid = m;
        noid.detections[0].id.clear();
        assert!(tags_of(&noid).is_err());
    }

    #[test]
    fn object_frame_ids_in_both_forms() {
        let mut m = geometry_msgs::PointStamped::default();
        m.header.frame_id = "hamburger".into();
        m.point.z = 0.3;
        assert_eq!(object_of_point(&m).unwrap().track_id, None);
        m.header.frame_id = "hamburger:12".into();
        let d = object_of_point(&m).unwrap();
        assert_eq!((d.class, d.track_id), (DetClass::Hamburger, Some(12)));
        m.header.frame_id = "hamburger:x".into();
        assert!(object_of_point(&m).is_err());
        m.header.frame_id = "pizza".into();
        assert!(object_of_point(&m).is_err());
        let d = Detection {
            point: Some([0.0, 0.1, 0.3]),
            track_id: Some(4),
            ..d
        };
        let back = point_of_object(&d, time_of(1.0)).unwrap();
        assert_eq!(back.header.frame_id, "hamburger:4");
    }

    #[test]
    fn sign_points_and_2d_text() {
        let d = Detection {
            class: DetClass::Left,
            confidence: 0.9,
            bbox: BBox {
                x1: 100.0,
                y1: 50.0,
                x2: 130.0,
                y2: 80.0,
            },
            point: None,
            track_id: None,
        };
        let back = sign_of_point(&point_of_sign(&d, time_of(1.0))).unwrap();
        assert_eq!(back.bbox.center(), d.bbox.center());
        assert_eq!(back.bbox.y2 - back.bbox.y1, 30.0);
        let text = text_of_2d(&[d]);
        let parsed = signs_of_2d(&text, &DetClass::ALL).unwrap();
        assert_eq!(parsed[0].class, DetClass::Left);
        assert!(signs_of_2d("0,1,2,3", &DetClass::ALL).is_err());
        assert!(signs_of_2d("99,1,2,3,4,0.5", &DetClass::ALL).is_err());
        assert!(signs_of_2d("0,1,2,nan,4,0.5", &DetClass::ALL).is_err());
    }
}
