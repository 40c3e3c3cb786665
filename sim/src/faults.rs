//! Fault knobs: seeded, named disturbances set in a world file's `faults:`
//! section or on the command line (`canopy run --fault NAME=VALUE`).

use canopy_diag::did_you_mean;
use serde::{Deserialize, Serialize};

/// What values a fault takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultRange {
    /// A probability, 0..=1.
    Probability,
    /// A non-negative amount up to [`MAX_AMOUNT`], unitless.
    Amount,
    /// A non-negative number of seconds up to [`MAX_AMOUNT`].
    Seconds,
    /// A non-negative number of pixels up to [`MAX_AMOUNT`].
    Pixels,
}

impl FaultRange {
    /// The largest value accepted.
    pub const fn max(self) -> f64 {
        match self {
            FaultRange::Probability => 1.0,
            _ => MAX_AMOUNT,
        }
    }

    /// The range as `canopy faults` prints it.
    pub const fn text(self) -> &'static str {
        match self {
            FaultRange::Probability => "0..=1",
            FaultRange::Amount => ">= 0",
            FaultRange::Seconds => ">= 0 s",
            FaultRange::Pixels => ">= 0 px",
        }
    }

    /// What an out-of-range message says was expected.
    const fn expected(self) -> &'static str {
        match self {
            FaultRange::Probability => "a probability in 0..=1",
            _ => "a number in 0..=1000",
        }
    }
}

/// One fault knob: the row of [`FAULTS`] that parsing, validation,
/// `canopy faults`, the world schema and [`Faults::get`]/[`Faults::set`]
/// all read.
#[derive(Clone, Copy, Debug)]
pub struct FaultSpec {
    /// The name in `--fault NAME=VALUE` and a world file's `faults:`.
    pub name: &'static str,
    /// The values it takes.
    pub range: FaultRange,
    /// Its effect, in one line (`canopy faults`).
    pub doc: &'static str,
    /// Its field of [`Faults`].
    pub get: fn(&Faults) -> f64,
    /// Its field of [`Faults`], to set.
    pub get_mut: fn(&mut Faults) -> &mut f64,
}

/// Declares every fault once: the field of [`Faults`] (with the doc comment
/// the world schema shows) and its row of [`FAULTS`] (range and one-line
/// effect), in documentation order.
macro_rules! fault_table {
    ($( $(#[$attr:meta])* $name:ident: $range:expr, $doc:literal; )*) => {
        /// Every fault the simulator knows, all off (0) by default.
        #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
        #[serde(deny_unknown_fields, default)]
        pub struct Faults {
            $( $(#[$attr])* pub $name: f64, )*
        }

        /// Every fault, in documentation order.
        pub const FAULTS: [FaultSpec; [$(stringify!($name)),*].len()] = [
            $( FaultSpec {
                name: stringify!($name),
                range: $range,
                doc: $doc,
                get: |f| f.$name,
                get_mut: |f| &mut f.$name,
            }, )*
        ];
    };
}

use FaultRange::{Amount as AMOUNT, Pixels as PIXELS, Probability as P, Seconds as SECONDS};

fault_table! {
    /// Probability a visible tag is lost in a frame, 0–1.
    tag_dropout: P, "probability a visible AprilTag is lost in a frame";
    /// Seconds of consecutive total tag loss; bursts start at random moments,
    /// on average one every [`TAG_BURST_MEAN_GAP`] seconds. 0 = off.
    tag_burst: SECONDS, "seconds of total tag loss per burst (one burst per 10 s on average)";
    /// Tag pose noise scale: the nominal σ is multiplied by `1 + pose_noise`
    /// (and a floor of 0.005 m / 0.02 rad per unit is added so it bites even
    /// on noise-free sensors).
    pose_noise: AMOUNT, "tag pose noise scale: sigma x (1 + value), plus a floor";
    /// Probability an arrow, icon, store front or item goes undetected in a frame, 0–1.
    detection_miss: P, "probability an arrow, icon, store front or item is missed in a frame";
    /// Probability a POI icon or store-front box carries a wrong POI class, 0–1.
    detection_swap: P, "probability a POI icon or store front carries a wrong class";
    /// Probability per frame of one spurious box on each camera, 0–1.
    false_positive: P, "probability per frame of one spurious box on each camera";
    /// Odometry drift: σ of the scale error (per unit travelled) and of the
    /// heading error per metre travelled (rad/m).
    odom_drift: AMOUNT, "sigma of the odometry scale error and heading error per metre";
    /// Extra probability a grasp fails, 0–1.
    grasp_fail: P, "extra probability a grasp fails";
    /// Seconds the base ignores commands, once, starting at a random moment
    /// in [`STUCK_WINDOW`]. 0 = off.
    stuck: SECONDS, "seconds the base ignores commands, once, starting between 5 and 60 s";
    /// Rendered frames only (the pixel path, docs/perception.md): σ of the
    /// per-pixel Gaussian noise, in units of full scale (0.02 = 5 levels).
    #[serde(skip_serializing_if = "is_zero")]
    image_noise: AMOUNT, "rendered frames only: sigma of per-pixel Gaussian noise, in full scale";
    /// Rendered frames only: box-blur radius, px (rounded).
    #[serde(skip_serializing_if = "is_zero")]
    blur: PIXELS, "rendered frames only: box-blur radius";
    /// Rendered frames only: each frame's brightness is scaled by a factor
    /// drawn uniformly from 1 ± `exposure`.
    #[serde(skip_serializing_if = "is_zero")]
    exposure: AMOUNT, "rendered frames only: brightness scaled by a factor in 1 +- value";
    /// Rendered frames only: probability per frame that a dark object
    /// covers part of the image (10–40% of its width), 0–1.
    #[serde(skip_serializing_if = "is_zero")]
    occlusion: P, "rendered frames only: probability per frame of a dark occluder";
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

/// The number of faults.
pub const FAULT_COUNT: usize = FAULTS.len();

/// The fault names, in documentation order (a view of [`FAULTS`]).
pub const FAULT_NAMES: [&str; FAULT_COUNT] = {
    let mut names = [""; FAULT_COUNT];
    let mut i = 0;
    while i < FAULT_COUNT {
        names[i] = FAULTS[i].name;
        i += 1;
    }
    names
};

/// The row of [`FAULTS`] named `name`.
pub fn fault_spec(name: &str) -> Option<&'static FaultSpec> {
    FAULTS.iter().find(|f| f.name == name)
}

/// `(name, value range, effect)` of every fault, in [`FAULTS`] order:
/// what `canopy faults` and `canopy run --help` print (a view of [`FAULTS`]).
pub const FAULT_CATALOGUE: [(&str, &str, &str); FAULT_COUNT] = {
    let mut rows = [("", "", ""); FAULT_COUNT];
    let mut i = 0;
    while i < FAULT_COUNT {
        rows[i] = (FAULTS[i].name, FAULTS[i].range.text(), FAULTS[i].doc);
        i += 1;
    }
    rows
};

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
    let spec = lookup(name)?;
    let v: f64 = value.parse().map_err(|_| FaultError::NotANumber {
        name: name.to_string(),
        value: value.to_string(),
    })?;
    spec.check(v)?;
    Ok((name.to_string(), v))
}

/// The row named `name`, or the unknown-name error with a suggestion.
fn lookup(name: &str) -> Result<&'static FaultSpec, FaultError> {
    fault_spec(name).ok_or_else(|| FaultError::UnknownName {
        name: name.to_string(),
        suggestion: did_you_mean(name, FAULT_NAMES),
    })
}

/// The largest amount fault (metres, seconds, rates): far beyond any
/// meaningful setting, small enough to print plainly.
pub const MAX_AMOUNT: f64 = 1000.0;

impl FaultSpec {
    /// Checks a value against this fault's range.
    pub fn check(&self, v: f64) -> Result<(), FaultError> {
        if v.is_finite() && (0.0..=self.range.max()).contains(&v) {
            Ok(())
        } else {
            Err(FaultError::OutOfRange {
                name: self.name.to_string(),
                value: v,
                expected: self.range.expected(),
            })
        }
    }
}

/// Checks one fault value against its range.
pub fn check_range(name: &str, v: f64) -> Result<(), FaultError> {
    lookup(name)?.check(v)
}

impl Faults {
    /// Sets one fault by name (after range checks).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), FaultError> {
        let spec = lookup(name)?;
        spec.check(value)?;
        *(spec.get_mut)(self) = value;
        Ok(())
    }

    /// Parses and applies a `NAME=VALUE` setting.
    pub fn apply(&mut self, setting: &str) -> Result<(), FaultError> {
        let (name, v) = parse_fault(setting)?;
        self.set(&name, v)
    }

    /// A fault's value by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        fault_spec(name).map(|f| (f.get)(self))
    }

    /// Every (name, value) pair, in [`FAULTS`] order.
    pub fn entries(&self) -> [(&'static str, f64); FAULT_COUNT] {
        FAULTS.map(|f| (f.name, (f.get)(self)))
    }

    /// The first out-of-range value, for validation of world files.
    pub fn validate(&self) -> Result<(), FaultError> {
        FAULTS.iter().try_for_each(|f| f.check((f.get)(self)))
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

    #[test]
    fn every_row_reads_and_writes_its_own_field() {
        for (i, f) in FAULTS.iter().enumerate() {
            let mut faults = Faults::default();
            let v = 0.5 + i as f64 * 0.01;
            faults.set(f.name, v).unwrap();
            assert_eq!(faults.get(f.name), Some(v), "{}", f.name);
            // The field the row names, and no other: the YAML shows it.
            let yaml = serde_yaml::to_string(&faults).unwrap();
            assert!(yaml.contains(&format!("{}: {v}", f.name)), "{yaml}");
            let set = faults.entries().iter().filter(|(_, x)| *x != 0.0).count();
            assert_eq!(set, 1, "{}", f.name);
        }
    }

    #[test]
    fn the_docs_name_every_fault_with_its_range() {
        // The world format's table lists the mission faults; the pixel
        // path's page the rendered-frame ones.
        let world = include_str!("../../docs/world-format.md");
        let pixels = include_str!("../../docs/perception.md");
        for f in FAULTS {
            let row = format!("| `{}` | {} |", f.name, f.range.text());
            let named = format!("`{}`", f.name);
            assert!(
                world.contains(&row) || pixels.contains(&named),
                "{} is not documented",
                f.name
            );
        }
    }

    #[test]
    fn ranges_bound_both_ends() {
        for f in FAULTS {
            assert!(f.check(f.range.max()).is_ok());
            assert!(f.check(0.0).is_ok());
            assert!(f.check(-0.001).is_err());
            assert!(f.check(f.range.max() * 1.001).is_err());
            assert!(f.check(f64::NAN).is_err());
        }
    }
}
