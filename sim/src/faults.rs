//! Fault knobs: seeded, named disturbances set in a world file's `faults:`
//! section or on the command line (`canopy run --fault NAME=VALUE`).

use canopy_diag::did_you_mean;
use serde::{Deserialize, Serialize};

/// Every fault the simulator knows, all off (0) by default.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Faults {
    /// Probability a visible tag is lost in a frame, 0–1.
    pub tag_dropout: f64,
    /// Seconds of consecutive total tag loss; bursts start at random moments,
    /// on average one every [`TAG_BURST_MEAN_GAP`] seconds. 0 = off.
    pub tag_burst: f64,
    /// Tag pose noise scale: the nominal σ is multiplied by `1 + pose_noise`
    /// (and a floor of 0.005 m / 0.02 rad per unit is added so it bites even
    /// on noise-free sensors).
    pub pose_noise: f64,
    /// Probability an arrow, icon, store front or item goes undetected in a frame, 0–1.
    pub detection_miss: f64,
    /// Probability a POI icon or store-front box carries a wrong POI class, 0–1.
    pub detection_swap: f64,
    /// Probability per frame of one spurious box on each camera, 0–1.
    pub false_positive: f64,
    /// Odometry drift: σ of the scale error (per unit travelled) and of the
    /// heading error per metre travelled (rad/m).
    pub odom_drift: f64,
    /// Extra probability a grasp fails, 0–1.
    pub grasp_fail: f64,
    /// Seconds the base ignores commands, once, starting at a random moment
    /// in [`STUCK_WINDOW`]. 0 = off.
    pub stuck: f64,
    /// Rendered frames only (the pixel path, docs/perception.md): σ of the
    /// per-pixel Gaussian noise, in units of full scale (0.02 = 5 levels).
    #[serde(skip_serializing_if = "is_zero")]
    pub image_noise: f64,
    /// Rendered frames only: box-blur radius, px (rounded).
    #[serde(skip_serializing_if = "is_zero")]
    pub blur: f64,
    /// Rendered frames only: each frame's brightness is scaled by a factor
    /// drawn uniformly from 1 ± `exposure`.
    #[serde(skip_serializing_if = "is_zero")]
    pub exposure: f64,
    /// Rendered frames only: probability per frame that a dark object
    /// covers part of the image (10–40% of its width), 0–1.
    #[serde(skip_serializing_if = "is_zero")]
    pub occlusion: f64,
}

// The image faults are left out of written worlds while off, so worlds
// written before they existed read back byte for byte.
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// Mean time between tag-loss bursts, s.
pub const TAG_BURST_MEAN_GAP: f64 = 10.0;

/// The window of simulated time in which a `stuck` episode starts, s.
pub const STUCK_WINDOW: (f64, f64) = (5.0, 60.0);

/// The fault names, in documentation order.
pub const FAULT_NAMES: [&str; 13] = [
    "tag_dropout",
    "tag_burst",
    "pose_noise",
    "detection_miss",
    "detection_swap",
    "false_positive",
    "odom_drift",
    "grasp_fail",
    "stuck",
    "image_noise",
    "blur",
    "exposure",
    "occlusion",
];

/// `(name, value range, effect)` of every fault, in [`FAULT_NAMES`] order:
/// what `canopy faults` and `canopy run --help` print.
pub const FAULT_CATALOGUE: [(&str, &str, &str); FAULT_NAMES.len()] = [
    (
        "tag_dropout",
        "0..=1",
        "probability a visible AprilTag is lost in a frame",
    ),
    (
        "tag_burst",
        ">= 0 s",
        "seconds of total tag loss per burst (one burst per 10 s on average)",
    ),
    (
        "pose_noise",
        ">= 0",
        "tag pose noise scale: sigma x (1 + value), plus a floor",
    ),
    (
        "detection_miss",
        "0..=1",
        "probability an arrow, icon, store front or item is missed in a frame",
    ),
    (
        "detection_swap",
        "0..=1",
        "probability a POI icon or store front carries a wrong class",
    ),
    (
        "false_positive",
        "0..=1",
        "probability per frame of one spurious box on each camera",
    ),
    (
        "odom_drift",
        ">= 0",
        "sigma of the odometry scale error and heading error per metre",
    ),
    ("grasp_fail", "0..=1", "extra probability a grasp fails"),
    (
        "stuck",
        ">= 0 s",
        "seconds the base ignores commands, once, starting between 5 and 60 s",
    ),
    (
        "image_noise",
        ">= 0",
        "rendered frames only: sigma of per-pixel Gaussian noise, in full scale",
    ),
    ("blur", ">= 0 px", "rendered frames only: box-blur radius"),
    (
        "exposure",
        ">= 0",
        "rendered frames only: brightness scaled by a factor in 1 +- value",
    ),
    (
        "occlusion",
        "0..=1",
        "rendered frames only: probability per frame of a dark occluder",
    ),
];

/// A bad `NAME=VALUE` fault setting.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FaultError {
    #[error("fault `{0}` has no value: write NAME=VALUE, e.g. `tag_dropout=0.2`")]
    MissingValue(String),
    #[error("unknown fault `{name}`{}", suggestion_text(.suggestion))]
    UnknownName {
        name: String,
        suggestion: Option<String>,
    },
    #[error("fault `{name}`: `{value}` is not a number")]
    NotANumber { name: String, value: String },
    #[error("fault `{name}` = {} is out of range: {expected}", short_num(*.value))]
    OutOfRange {
        name: String,
        value: f64,
        expected: &'static str,
    },
}

fn suggestion_text(s: &Option<String>) -> String {
    match s {
        Some(s) => format!(" (did you mean `{s}`?)"),
        None => format!(" (known faults: {})", FAULT_NAMES.join(", ")),
    }
}

/// Parses one `NAME=VALUE` setting and checks the value's range.
pub fn parse_fault(s: &str) -> Result<(String, f64), FaultError> {
    let Some((name, value)) = s.split_once('=') else {
        return Err(FaultError::MissingValue(s.trim().to_string()));
    };
    let name = name.trim();
    let value = value.trim();
    if !FAULT_NAMES.contains(&name) {
        return Err(FaultError::UnknownName {
            name: name.to_string(),
            suggestion: did_you_mean(name, FAULT_NAMES),
        });
    }
    let v: f64 = value.parse().map_err(|_| FaultError::NotANumber {
        name: name.to_string(),
        value: value.to_string(),
    })?;
    check_range(name, v)?;
    Ok((name.to_string(), v))
}

/// Whether `name` takes a probability (0–1) rather than a non-negative amount.
pub(crate) fn is_probability(name: &str) -> bool {
    matches!(
        name,
        "tag_dropout"
            | "detection_miss"
            | "detection_swap"
            | "false_positive"
            | "grasp_fail"
            | "occlusion"
    )
}

/// The largest amount fault (metres, seconds, rates): far beyond any
/// meaningful setting, small enough to print plainly.
pub const MAX_AMOUNT: f64 = 1000.0;

/// Checks one fault value against its range.
pub fn check_range(name: &str, v: f64) -> Result<(), FaultError> {
    if is_probability(name) {
        if !(0.0..=1.0).contains(&v) {
            return Err(FaultError::OutOfRange {
                name: name.to_string(),
                value: v,
                expected: "a probability in 0..=1",
            });
        }
    } else if !(v.is_finite() && (0.0..=MAX_AMOUNT).contains(&v)) {
        return Err(FaultError::OutOfRange {
            name: name.to_string(),
            value: v,
            expected: "a number in 0..=1000",
        });
    }
    Ok(())
}

impl Faults {
    /// Sets one fault by name (after range checks).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), FaultError> {
        let slot = self.slot_mut(name).ok_or_else(|| FaultError::UnknownName {
            name: name.to_string(),
            suggestion: did_you_mean(name, FAULT_NAMES),
        })?;
        check_range(name, value)?;
        *slot = value;
        Ok(())
    }

    /// Parses and applies a `NAME=VALUE` setting.
    pub fn apply(&mut self, setting: &str) -> Result<(), FaultError> {
        let (name, v) = parse_fault(setting)?;
        self.set(&name, v)
    }

    /// A fault's value by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        let mut copy = self.clone();
        copy.slot_mut(name).map(|v| *v)
    }

    fn slot_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "tag_dropout" => &mut self.tag_dropout,
            "tag_burst" => &mut self.tag_burst,
            "pose_noise" => &mut self.pose_noise,
            "detection_miss" => &mut self.detection_miss,
            "detection_swap" => &mut self.detection_swap,
            "false_positive" => &mut self.false_positive,
            "odom_drift" => &mut self.odom_drift,
            "grasp_fail" => &mut self.grasp_fail,
            "stuck" => &mut self.stuck,
            "image_noise" => &mut self.image_noise,
            "blur" => &mut self.blur,
            "exposure" => &mut self.exposure,
            "occlusion" => &mut self.occlusion,
            _ => return None,
        })
    }

    /// Every (name, value) pair, in [`FAULT_NAMES`] order.
    pub fn entries(&self) -> [(&'static str, f64); 13] {
        FAULT_NAMES.map(|n| (n, self.get(n).unwrap_or(0.0)))
    }

    /// The first out-of-range value, for validation of world files.
    pub fn validate(&self) -> Result<(), FaultError> {
        for (n, v) in self.entries() {
            check_range(n, v)?;
        }
        Ok(())
    }
}

/// A number as a message shows it: plainly, or in exponent form when it is
/// huge or tiny (`1e308`, not 309 digits).
fn short_num(v: f64) -> String {
    if v == 0.0 || (1e-4..1e6).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_good_settings() {
        assert_eq!(
            parse_fault("tag_dropout=0.25").unwrap(),
            ("tag_dropout".to_string(), 0.25)
        );
        assert_eq!(
            parse_fault(" stuck = 3 ").unwrap(),
            ("stuck".to_string(), 3.0)
        );
        let mut f = Faults::default();
        f.apply("grasp_fail=1").unwrap();
        assert_eq!(f.grasp_fail, 1.0);
        assert_eq!(f.get("grasp_fail"), Some(1.0));
    }

    #[test]
    fn unknown_name_suggests() {
        let e = parse_fault("tag_dropuot=0.1").unwrap_err();
        assert_eq!(
            e,
            FaultError::UnknownName {
                name: "tag_dropuot".into(),
                suggestion: Some("tag_dropout".into())
            }
        );
        assert_eq!(
            e.to_string(),
            "unknown fault `tag_dropuot` (did you mean `tag_dropout`?)"
        );
        let e = parse_fault("zzz=1").unwrap_err();
        assert!(e.to_string().contains("known faults: tag_dropout"), "{e}");
    }

    #[test]
    fn bad_values() {
        assert!(matches!(
            parse_fault("stuck").unwrap_err(),
            FaultError::MissingValue(_)
        ));
        assert!(matches!(
            parse_fault("stuck=abc").unwrap_err(),
            FaultError::NotANumber { .. }
        ));
        assert!(matches!(
            parse_fault("tag_dropout=1.5").unwrap_err(),
            FaultError::OutOfRange { .. }
        ));
        assert!(matches!(
            parse_fault("stuck=-1").unwrap_err(),
            FaultError::OutOfRange { .. }
        ));
        assert!(matches!(
            parse_fault("odom_drift=inf").unwrap_err(),
            FaultError::OutOfRange { .. }
        ));
    }
}

#[cfg(test)]
mod catalogue_tests {
    use super::*;

    #[test]
    fn the_catalogue_lists_every_fault_in_name_order() {
        let names: Vec<&str> = FAULT_CATALOGUE.iter().map(|(n, _, _)| *n).collect();
        assert_eq!(names, FAULT_NAMES);
    }
}
