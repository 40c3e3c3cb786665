//! The semantic map: the junctions the robot has mapped, each with its
//! direction–POI pairs and the robot pose at the time of mapping.
//!
//! The file is the original `semantic_map.json`, a JSON array of
//!
//! ```json
//! {"name": "junction_1",
//!  "poi_pairs": ["left --- convenience_store", "right --- pharmacy"],
//!  "created_at_unix": 1766719743.92,
//!  "robot_pose_2d": {"x": 0.0125, "y": 0.3058, "z": 0.0, "yaw": 1.551}}
//! ```
//!
//! `poi_pairs` are kept sorted as strings (as the original does). A revisit
//! of the same junction with the same heading merges into the existing
//! record: the union of the pairs, the first `created_at_unix` and the first
//! pose (the anchor does not drift with repeated visits).
//!
//! # Junction identity
//! A record is one signboard read from one heading. Its identity is the set
//! of AprilTag ids seen on that board (the original localised on tag
//! bundles), kept in the optional `tag_ids` field: an observation that sees
//! any of a record's tags *is* that record, wherever odometry puts it (the
//! same board revisited under drift, or approached from another standoff,
//! is recorded 0.5–0.9 m apart). The pose is only the fallback: an
//! observation without tags merges into a record within [`MERGE_DIST_M`] and
//! [`MERGE_YAW_DEG`], and a tagged observation falls back to the pose only
//! against records that have no tags (the authors' files, or a board whose
//! tags were all missed); a record whose tags are known and disjoint is
//! another board. Files without `tag_ids` (the original's) load unchanged,
//! and a record without tags is written without the field.

use crate::domain::{Direction, Poi};
use crate::files::{self, FileError};
use canopy_port::Pose2D;
use nalgebra::{Isometry2, Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Position tolerance for merging a revisit into an existing junction, metres (inclusive).
pub const MERGE_DIST_M: f64 = 0.3;
/// Heading tolerance for merging a revisit into an existing junction, degrees (inclusive).
pub const MERGE_YAW_DEG: f64 = 20.0;

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    // Values already in range pass unchanged, so boundaries such as −π/6 stay exact.
    if a > -PI && a <= PI {
        return a;
    }
    let mut r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r -= 2.0 * PI;
    }
    r
}

/// The original `robot_pose_2d` object (`z` is always written as 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotPose2d {
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub z: f64,
    pub yaw: f64,
}

impl RobotPose2d {
    /// The record's frame in the world: a planar rigid transform.
    pub fn isometry(self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x, self.y), self.yaw)
    }

    /// The point `dist` ahead of the pose along heading `yaw` (which may
    /// differ from the pose's own, e.g. a branch's heading).
    pub fn ahead(self, yaw: f64, dist: f64) -> Point2<f64> {
        RobotPose2d { yaw, ..self }.isometry() * Point2::new(dist, 0.0)
    }

    pub fn to_pose(self) -> Pose2D {
        Pose2D {
            x: self.x,
            y: self.y,
            yaw: self.yaw,
        }
    }
}

impl From<Pose2D> for RobotPose2d {
    fn from(p: Pose2D) -> Self {
        RobotPose2d {
            x: p.x,
            y: p.y,
            z: 0.0,
            yaw: p.yaw,
        }
    }
}

/// Formats a pair in the original form, `"left --- pharmacy"`.
pub fn format_pair(d: Direction, p: Poi) -> String {
    format!("{} --- {}", d.label(), p.label())
}

/// Parses `"left --- pharmacy"` (whitespace and case tolerant).
pub fn parse_pair(s: &str) -> Option<(Direction, Poi)> {
    let (d, p) = s.split_once("---")?;
    let d = Direction::from_label(&d.trim().to_lowercase())?;
    let p = Poi::from_label(&p.trim().to_lowercase())?;
    Some((d, p))
}

/// Sorted, de-duplicated pair strings, as the original stores them.
pub fn pair_strings(pairs: &[(Direction, Poi)]) -> Vec<String> {
    let mut v: Vec<String> = pairs.iter().map(|&(d, p)| format_pair(d, p)).collect();
    v.sort();
    v.dedup();
    v
}

/// One junction of the map, serde-compatible with the original file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JunctionRecord {
    pub name: String,
    pub poi_pairs: Vec<String>,
    pub created_at_unix: f64,
    pub robot_pose_2d: RobotPose2d,
    /// AprilTag ids seen on this board, sorted (canopy's addition to the
    /// original format; absent in the authors' files).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tag_ids: Vec<u32>,
}

impl JunctionRecord {
    /// The pairs as typed values, in `poi_pairs` order. Strings that do not
    /// parse are skipped ([`SemanticMap::load`] rejects them up front).
    pub fn pairs(&self) -> Vec<(Direction, Poi)> {
        self.poi_pairs
            .iter()
            .filter_map(|s| parse_pair(s))
            .collect()
    }

    /// Directions that have at least one POI, in the order left, straight, right.
    pub fn directions(&self) -> Vec<Direction> {
        let pairs = self.pairs();
        Direction::ALL
            .iter()
            .copied()
            .filter(|d| pairs.iter().any(|(pd, _)| pd == d))
            .collect()
    }

    /// Every POI signed in direction `d` (usually one; a merge can add more).
    pub fn pois_in(&self, d: Direction) -> Vec<Poi> {
        self.pairs()
            .into_iter()
            .filter(|(pd, _)| *pd == d)
            .map(|(_, p)| p)
            .collect()
    }

    /// Whether direction `d` leads (also) to the pickup point.
    pub fn is_pickup_direction(&self, d: Direction) -> bool {
        self.pois_in(d).contains(&Poi::Pickup)
    }

    /// Whether any direction leads to the pickup point.
    pub fn has_pickup(&self) -> bool {
        self.pairs().iter().any(|(_, p)| *p == Poi::Pickup)
    }

    /// The pose as a planar pose.
    pub fn pose(&self) -> Pose2D {
        self.robot_pose_2d.to_pose()
    }

    /// The number in `junction_<n>`, if the name has that form.
    pub fn number(&self) -> Option<u32> {
        junction_number(&self.name)
    }
}

/// The number in a `junction_<n>` name.
pub fn junction_number(name: &str) -> Option<u32> {
    name.strip_prefix("junction_")?.parse().ok()
}

/// A store (or pickup) instance: one POI reached by one direction of one
/// junction. The paper identifies instances by exactly this triple.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct StoreInstance {
    pub junction: String,
    pub direction: Direction,
    pub poi: Poi,
}

/// Whether an observation created a junction or merged into one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MergeKind {
    New,
    Updated,
}

/// A semantic-map file that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    #[error(transparent)]
    File(#[from] FileError),
    /// Not a readable input file (a device, too large, not UTF-8).
    #[error("semantic map: {0}")]
    Read(canopy_diag::ReadError),
    #[error("semantic map {path} does not exist")]
    Missing { path: PathBuf },
    #[error("semantic map {path} is empty")]
    Empty { path: PathBuf },
    #[error("semantic map {0}")]
    Json(crate::files::JsonSyntaxError),
    #[error("semantic map {path}: junction #{index} ({name}): {message}")]
    Invalid {
        path: PathBuf,
        index: usize,
        name: String,
        message: String,
    },
}

/// The semantic map: the list of junction records, in creation order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SemanticMap {
    pub junctions: Vec<JunctionRecord>,
}

impl SemanticMap {
    pub fn new() -> Self {
        SemanticMap::default()
    }

    pub fn len(&self) -> usize {
        self.junctions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.junctions.is_empty()
    }

    /// The junction named `name`.
    pub fn get(&self, name: &str) -> Option<&JunctionRecord> {
        self.junctions.iter().find(|j| j.name == name)
    }

    /// The closest junction name to `name`, for "did you mean" messages
    /// (the one suggestion rule every diagnostic uses:
    /// [`canopy_diag::did_you_mean`]).
    pub fn suggest(&self, name: &str) -> Option<String> {
        canopy_diag::did_you_mean(name, self.junctions.iter().map(|j| j.name.as_str()))
    }

    /// Every (junction, direction, POI) instance in the map, in map order.
    pub fn instances(&self) -> Vec<StoreInstance> {
        self.junctions
            .iter()
            .flat_map(|j| {
                j.pairs().into_iter().map(move |(d, p)| StoreInstance {
                    junction: j.name.clone(),
                    direction: d,
                    poi: p,
                })
            })
            .collect()
    }

    /// The existing junction an observation at `pose` belongs to: within
    /// [`MERGE_DIST_M`] and [`MERGE_YAW_DEG`] (both inclusive, the heading
    /// difference wrapped to ±180°); the nearest such one.
    pub fn find_match(&self, pose: Pose2D) -> Option<usize> {
        let yaw_tol = MERGE_YAW_DEG.to_radians();
        self.junctions
            .iter()
            .enumerate()
            .filter_map(|(i, j)| {
                let p = j.robot_pose_2d;
                let d = (p.x - pose.x).hypot(p.y - pose.y);
                let dyaw = wrap_angle(p.yaw - pose.yaw).abs();
                // A small epsilon keeps values that print as exactly 0.3 m / 20° inside.
                (d <= MERGE_DIST_M + 1e-9 && dyaw <= yaw_tol + 1e-9).then_some((i, d))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// The record an observation of the board with `tags` (any order) at
    /// `pose` belongs to: the record sharing the most tag ids (the first of
    /// equals); with no shared tag, the pose match ([`Self::find_match`])
    /// among the records that could be this board (any record when `tags`
    /// is empty, else only records without tags).
    pub fn find_match_tagged(&self, pose: Pose2D, tags: &[u32]) -> Option<usize> {
        if !tags.is_empty() {
            let by_tags = self
                .junctions
                .iter()
                .enumerate()
                .map(|(i, j)| (i, j.tag_ids.iter().filter(|t| tags.contains(t)).count()))
                .filter(|(_, n)| *n > 0)
                // max_by_key keeps the last of equals; reversed, the first.
                .rev()
                .max_by_key(|(_, n)| *n)
                .map(|(i, _)| i);
            if by_tags.is_some() {
                return by_tags;
            }
        }
        let i = self.find_match(pose)?;
        (tags.is_empty() || self.junctions[i].tag_ids.is_empty()).then_some(i)
    }

    /// Adds one mapping observation without tags (pose identity only): see
    /// [`Self::merge_observation_tagged`].
    pub fn merge_observation(
        &mut self,
        pose: Pose2D,
        pairs: &[(Direction, Poi)],
        now_unix: f64,
    ) -> (String, MergeKind) {
        self.merge_observation_tagged(pose, pairs, &[], now_unix)
    }

    /// Adds one mapping observation of a board whose tags `tags` were seen:
    /// merges it into the matching record ([`Self::find_match_tagged`]:
    /// union of pairs and tags; first `created_at_unix` and pose kept) or
    /// creates `junction_<len+1>` (the next free number if that name is
    /// taken).
    pub fn merge_observation_tagged(
        &mut self,
        pose: Pose2D,
        pairs: &[(Direction, Poi)],
        tags: &[u32],
        now_unix: f64,
    ) -> (String, MergeKind) {
        if let Some(i) = self.find_match_tagged(pose, tags) {
            let j = &mut self.junctions[i];
            for t in tags {
                if !j.tag_ids.contains(t) {
                    j.tag_ids.push(*t);
                }
            }
            j.tag_ids.sort_unstable();
            let mut all = j.pairs();
            all.extend_from_slice(pairs);
            // Keep strings that did not parse too: they came from the file.
            let mut strings = pair_strings(&all);
            for s in &j.poi_pairs {
                if parse_pair(s).is_none() && !strings.contains(s) {
                    strings.push(s.clone());
                }
            }
            strings.sort();
            j.poi_pairs = strings;
            return (j.name.clone(), MergeKind::Updated);
        }
        let mut n = self.junctions.len() + 1;
        while self.get(&format!("junction_{n}")).is_some() {
            n += 1;
        }
        let name = format!("junction_{n}");
        self.junctions.push(JunctionRecord {
            name: name.clone(),
            poi_pairs: pair_strings(pairs),
            created_at_unix: now_unix,
            robot_pose_2d: pose.into(),
            tag_ids: {
                let mut t = tags.to_vec();
                t.sort_unstable();
                t.dedup();
                t
            },
        });
        (name, MergeKind::New)
    }

    /// Parses a map from JSON text; `path` names the source in errors.
    pub fn from_json_str(text: &str, path: &Path) -> Result<Self, MapError> {
        let map: SemanticMap = serde_json::from_str(text)
            .map_err(|e| MapError::Json(crate::files::JsonSyntaxError::new(path, &e)))?;
        map.validate(path)?;
        Ok(map)
    }

    fn validate(&self, path: &Path) -> Result<(), MapError> {
        for (index, j) in self.junctions.iter().enumerate() {
            let invalid = |message: String| MapError::Invalid {
                path: path.to_path_buf(),
                index,
                name: j.name.clone(),
                message,
            };
            if j.name.trim().is_empty() {
                return Err(invalid("empty name".into()));
            }
            if self.junctions[..index].iter().any(|o| o.name == j.name) {
                return Err(invalid("duplicate name".into()));
            }
            for s in &j.poi_pairs {
                if parse_pair(s).is_none() {
                    return Err(invalid(format!(
                        "poi pair {s:?} is not \"<left|straight|right> --- <poi>\""
                    )));
                }
            }
            let p = j.robot_pose_2d;
            if ![p.x, p.y, p.z, p.yaw, j.created_at_unix]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(invalid("non-finite pose or time".into()));
            }
        }
        Ok(())
    }

    /// Loads an existing map. A missing or empty file is an error
    /// (use [`SemanticMap::load_or_empty`] to start fresh).
    pub fn load(path: &Path) -> Result<Self, MapError> {
        let text = match files::read_text(path) {
            Ok(t) => t,
            Err(canopy_diag::ReadError::Io { source, .. })
                if source.kind() == std::io::ErrorKind::NotFound =>
            {
                return Err(MapError::Missing {
                    path: path.to_path_buf(),
                })
            }
            Err(e) => return Err(MapError::Read(e)),
        };
        if text.trim().is_empty() {
            return Err(MapError::Empty {
                path: path.to_path_buf(),
            });
        }
        Self::from_json_str(&text, path)
    }

    /// Loads a map to continue from, or an empty map when the file is
    /// missing or empty (a fresh start). Malformed files are still errors.
    pub fn load_or_empty(path: &Path) -> Result<Self, MapError> {
        match Self::load(path) {
            Err(MapError::Missing { .. }) | Err(MapError::Empty { .. }) => Ok(SemanticMap::new()),
            r => r,
        }
    }

    /// Writes the map in the original format, atomically.
    pub fn save(&self, path: &Path) -> Result<(), FileError> {
        files::write_json_atomic(path, self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.1 - 2.0 * PI) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn pair_parse_and_format() {
        let p = parse_pair(" Left ---Pharmacy ").unwrap();
        assert_eq!(
            p,
            (
                Direction::Left,
                Poi::Store(crate::domain::StoreType::Pharmacy)
            )
        );
        assert_eq!(format_pair(p.0, p.1), "left --- pharmacy");
        assert!(parse_pair("up --- pharmacy").is_none());
        assert!(parse_pair("left --- bakery").is_none());
        assert!(parse_pair("left pharmacy").is_none());
    }
}
