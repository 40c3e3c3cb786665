//! The limits a world file's `robot:` and `sensors:` values must keep: one
//! table ([`LIMITS`]) of key path, range, meaning and accessor, which the
//! validator walks in order (so the diagnostics come in file order) and
//! the docs are checked against (docs/world-format.md lists every key).

use crate::world::WorldFile;

/// The lower end of a range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lower {
    /// `v > lo`.
    Above(f64),
    /// `v >= lo`.
    AtLeast(f64),
}

/// The upper end of a range (always inclusive).
#[derive(Clone, Copy, Debug)]
pub enum Upper {
    /// A fixed bound.
    At(f64),
    /// The physics rate (a sensor cannot run faster than the physics).
    PhysicsRate,
    /// Another value of the file (e.g. a `min_range` is at most its
    /// `range`): its key path and accessor.
    Of(&'static str, fn(&WorldFile) -> f64),
}

/// What a row checks.
#[derive(Clone, Copy, Debug)]
pub enum Rule {
    /// The value (read by the accessor) lies in the range.
    Range {
        get: fn(&WorldFile) -> f64,
        lower: Lower,
        upper: Upper,
    },
    /// A check that is not a range: the message when it fails.
    Holds {
        ok: fn(&WorldFile) -> bool,
        message: &'static str,
    },
}

/// One row of [`LIMITS`].
#[derive(Clone, Copy, Debug)]
pub struct Limit {
    /// The key path in the world file, e.g. `["sensors", "tags", "range"]`.
    pub path: &'static [&'static str],
    /// What is checked.
    pub rule: Rule,
    /// What the value means, with its unit.
    pub doc: &'static str,
}

impl Limit {
    /// The key (the last step of the path), as messages name it.
    pub fn key(&self) -> &'static str {
        self.path.last().copied().unwrap_or("")
    }

    /// The problem with this row's value in `w`, if any.
    pub fn violation(&self, w: &WorldFile) -> Option<String> {
        match self.rule {
            Rule::Holds { ok, message } => (!ok(w)).then(|| message.to_string()),
            Rule::Range { get, lower, upper } => {
                let v = get(w);
                let hi = upper.value(w);
                let (lo, lo_ok, lo_s) = match lower {
                    Lower::Above(lo) => (lo, v > lo, ">"),
                    Lower::AtLeast(lo) => (lo, v >= lo, ">="),
                };
                let ok = v.is_finite() && lo_ok && v <= hi;
                (!ok).then(|| {
                    format!(
                        "{} = {v} is out of range: expected {lo_s} {lo} and <= {hi}",
                        self.key()
                    )
                })
            }
        }
    }
}

impl Upper {
    /// The bound's value for the world `w`.
    pub fn value(self, w: &WorldFile) -> f64 {
        match self {
            Upper::At(v) => v,
            Upper::PhysicsRate => {
                let r = w.robot.physics_rate;
                if r.is_finite() {
                    r
                } else {
                    100.0
                }
            }
            Upper::Of(_, get) => get(w),
        }
    }
}

/// A range row: `limit!(robot.max_vx, > 0.0, At(10.0), "doc")`; the key
/// path is the accessor's field path.
macro_rules! limit {
    ($first:ident $(. $rest:ident)+, $op:tt $lo:literal, $upper:expr, $doc:literal) => {
        Limit {
            path: &[stringify!($first) $(, stringify!($rest))+],
            rule: Rule::Range {
                get: |w| f64::from(w.$first $(.$rest)+),
                lower: limit!(@lower $op $lo),
                upper: $upper,
            },
            doc: $doc,
        }
    };
    (@lower > $lo:literal) => { Lower::Above($lo) };
    (@lower >= $lo:literal) => { Lower::AtLeast($lo) };
}

use Upper::{At, Of, PhysicsRate as PHYS};

/// Every limit of `robot:` and `sensors:`, in file order.
pub const LIMITS: &[Limit] = &[
    limit!(robot.length, > 0.0, At(3.0), "footprint length along the heading, m"),
    limit!(robot.width, > 0.0, At(3.0), "footprint width, m"),
    limit!(robot.max_vx, > 0.0, At(10.0), "|vx| limit, m/s"),
    limit!(robot.max_vy, >= 0.0, At(10.0), "|vy| limit, m/s"),
    limit!(robot.max_wz, > 0.0, At(20.0), "|wz| limit, rad/s"),
    limit!(robot.max_accel, > 0.0, At(100.0), "linear acceleration limit per axis, m/s²"),
    limit!(robot.max_alpha, > 0.0, At(200.0), "angular acceleration limit, rad/s²"),
    limit!(robot.cmd_timeout, > 0.0, At(10.0), "age at which a command is stale and the base stops, s"),
    limit!(robot.physics_rate, >= 1.0, At(10_000.0), "physics steps per second"),
    limit!(sensors.odometry_rate, > 0.0, PHYS, "odometry messages per second"),
    limit!(sensors.costmap.rate, > 0.0, PHYS, "costmap updates per second"),
    limit!(sensors.costmap.resolution, > 0.0, At(2.0), "cell side, m"),
    limit!(sensors.costmap.width, > 0.0, At(2000.0), "grid width, cells"),
    limit!(sensors.costmap.height, > 0.0, At(2000.0), "grid height, cells"),
    limit!(sensors.costmap.range, > 0.0, At(50.0), "range of the scan that fills it, m"),
    limit!(
        sensors.costmap.min_range,
        >= 0.0,
        Of("sensors.costmap.range", |w| w.sensors.costmap.range),
        "blind zone of the scan, m"
    ),
    limit!(sensors.costmap.fov_deg, > 0.0, At(360.0), "field of view of the scan, degrees"),
    Limit {
        path: &["sensors", "costmap", "robot_cell"],
        rule: Rule::Holds {
            ok: |w| {
                let c = &w.sensors.costmap;
                c.robot_cell
                    .is_none_or(|[col, row]| col < c.width && row < c.height)
            },
            message: "robot_cell lies outside the grid",
        },
        doc: "the robot's cell [col, row] (default: the centre)",
    },
    limit!(sensors.sign_camera.width, > 0.0, At(10_000.0), "image width, px"),
    limit!(sensors.sign_camera.height, > 0.0, At(10_000.0), "image height, px"),
    limit!(sensors.sign_camera.hfov_deg, > 0.0, At(170.0), "horizontal field of view, degrees"),
    limit!(sensors.sign_camera.mount_height, > 0.0, At(3.0), "optical centre above the floor, m"),
    limit!(sensors.sign_camera.mount_forward, >= -2.0, At(2.0), "optical centre ahead of the base centre, m"),
    limit!(sensors.object_camera.width, > 0.0, At(10_000.0), "image width, px"),
    limit!(sensors.object_camera.height, > 0.0, At(10_000.0), "image height, px"),
    limit!(sensors.object_camera.hfov_deg, > 0.0, At(170.0), "horizontal field of view, degrees"),
    limit!(sensors.object_camera.mount_height, > 0.0, At(3.0), "optical centre above the floor, m"),
    limit!(sensors.object_camera.mount_forward, >= -2.0, At(2.0), "optical centre ahead of the base centre, m"),
    limit!(sensors.tags.rate, > 0.0, PHYS, "tag detections per second"),
    limit!(sensors.tags.range, > 0.0, At(50.0), "reading range of a 21 mm tag, m"),
    limit!(
        sensors.tags.min_range,
        >= 0.0,
        Of("sensors.tags.range", |w| w.sensors.tags.range),
        "closest readable distance, m"
    ),
    limit!(sensors.tags.max_incidence_deg, > 0.0, At(90.0), "largest readable viewing angle, degrees"),
    limit!(sensors.tags.position_sigma, >= 0.0, At(1.0), "position noise of a 21 mm tag, m"),
    limit!(sensors.tags.yaw_sigma, >= 0.0, At(1.0), "yaw noise, rad"),
    limit!(sensors.tags.dropout, >= 0.0, At(1.0), "probability a visible tag is missed"),
    limit!(sensors.signs.rate, > 0.0, PHYS, "sign detections per second"),
    limit!(sensors.signs.range, > 0.0, At(50.0), "reading range of a board, m"),
    limit!(sensors.signs.max_incidence_deg, > 0.0, At(90.0), "largest readable viewing angle, degrees"),
    limit!(sensors.signs.min_box_px, >= 0.0, At(10_000.0), "smallest box detected, px"),
    limit!(sensors.signs.box_sigma_px, >= 0.0, At(100.0), "box corner noise, px"),
    limit!(sensors.objects.rate, > 0.0, PHYS, "item detections per second"),
    limit!(sensors.objects.range, > 0.0, At(50.0), "detection range, m"),
    limit!(
        sensors.objects.min_range,
        >= 0.0,
        Of("sensors.objects.range", |w| w.sensors.objects.range),
        "closest detectable distance, m"
    ),
    limit!(sensors.objects.point_sigma, >= 0.0, At(1.0), "grasp point noise, m"),
    limit!(sensors.grasp.duration, >= 0.0, At(600.0), "time a grasp takes, s"),
    limit!(sensors.grasp.base_success, >= 0.0, At(1.0), "success probability of a well-placed grasp"),
    limit!(sensors.grasp.max_lateral, >= 0.0, At(2.0), "largest sideways offset of the item, m"),
    limit!(
        sensors.grasp.min_depth,
        >= 0.0,
        Of("sensors.grasp.max_depth", |w| w.sensors.grasp.max_depth),
        "closest reachable item, m"
    ),
    limit!(sensors.grasp.max_depth, > 0.0, At(5.0), "farthest reachable item, m"),
    limit!(sensors.grasp.max_point_error, > 0.0, At(2.0), "largest grasp point error that still succeeds, m"),
    limit!(sensors.grasp.crowd_radius, >= 0.0, At(2.0), "radius in which neighbours lower the success, m"),
    limit!(sensors.grasp.crowd_penalty, >= 0.0, At(1.0), "success lost per neighbour"),
    limit!(sensors.grasp.max_base_motion, >= 0.0, At(10.0), "base motion that aborts a grasp, m"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_keep_every_limit() {
        let w: WorldFile = serde_yaml::from_str(crate::world::MALL_YAML).unwrap();
        for l in LIMITS {
            assert_eq!(l.violation(&w), None, "{:?}", l.path);
        }
    }

    #[test]
    fn every_path_is_a_key_of_the_file_format() {
        // The path names the field the accessor reads: break the value
        // through YAML at that path and the row must notice.
        let base: serde_yaml::Value = serde_yaml::from_str(crate::world::MALL_YAML).unwrap();
        for l in LIMITS
            .iter()
            .filter(|l| matches!(l.rule, Rule::Range { .. }))
        {
            let mut v = base.clone();
            let mut cur = &mut v;
            for (i, k) in l.path.iter().enumerate() {
                let map = cur.as_mapping_mut().unwrap();
                if !map.contains_key(*k) {
                    let empty = if i + 1 == l.path.len() {
                        serde_yaml::Value::Null
                    } else {
                        serde_yaml::Value::Mapping(Default::default())
                    };
                    map.insert((*k).into(), empty);
                }
                cur = map.get_mut(*k).unwrap();
            }
            *cur = serde_yaml::Value::from(1_000_000_000u64);
            let w: WorldFile = serde_yaml::from_value(v).unwrap();
            let msg = l.violation(&w).unwrap_or_else(|| panic!("{:?}", l.path));
            assert!(
                msg.starts_with(&format!("{} = 1000000000 ", l.key())),
                "{msg}"
            );
        }
    }

    #[test]
    fn the_world_format_page_names_every_key() {
        let page = include_str!("../../docs/world-format.md");
        for l in LIMITS {
            assert!(page.contains(&format!("`{}`", l.key())), "{:?}", l.path);
        }
    }
}
