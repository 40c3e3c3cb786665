//! The file format: what a world file holds, as written (serde types, with
//! the defaults of every optional key).

use crate::config::{RobotConfig, SensorConfig};
use crate::faults::Faults;
use crate::geom::{wrap_angle, Aabb};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};

/// A heading in the plane, radians CCW from +x. Written in files as a
/// compass letter (`N` = +y, `E` = +x, `S`, `W`) or as degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heading(pub f64);

impl Heading {
    pub const N: Heading = Heading(FRAC_PI_2);
    pub const E: Heading = Heading(0.0);
    pub const S: Heading = Heading(-FRAC_PI_2);
    pub const W: Heading = Heading(PI);

    /// The compass letter, when the heading is one.
    pub fn compass(self) -> Option<&'static str> {
        let a = wrap_angle(self.0);
        [("E", 0.0), ("N", FRAC_PI_2), ("W", PI), ("S", -FRAC_PI_2)]
            .into_iter()
            .find(|(_, v)| (wrap_angle(a - v)).abs() < 1e-9)
            .map(|(n, _)| n)
    }
}

impl Serialize for Heading {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.compass() {
            Some(c) => s.serialize_str(c),
            None => s.serialize_f64(self.0.to_degrees()),
        }
    }
}

impl<'de> Deserialize<'de> for Heading {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Heading, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Heading;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a heading: N, E, S, W or degrees")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Heading, E> {
                match v {
                    "N" => Ok(Heading::N),
                    "E" => Ok(Heading::E),
                    "S" => Ok(Heading::S),
                    "W" => Ok(Heading::W),
                    _ => Err(E::custom(format!(
                        "unknown heading `{v}`, expected N, E, S, W or degrees"
                    ))),
                }
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Heading, E> {
                if v.is_finite() {
                    Ok(Heading(wrap_angle(v.to_radians())))
                } else {
                    Err(E::custom("a heading must be a finite number of degrees"))
                }
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Heading, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Heading, E> {
                self.visit_f64(v as f64)
            }
        }
        d.deserialize_any(V)
    }
}

/// An axis-aligned rectangle `{ min: [x, y], max: [x, y] }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RectSpec {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl RectSpec {
    pub fn aabb(&self) -> Aabb {
        Aabb::new(self.min.into(), self.max.into())
    }
}

/// A solid block (the walls around it are its four faces).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub min: [f64; 2],
    pub max: [f64; 2],
}

/// A thin wall from one point to another.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub from: [f64; 2],
    pub to: [f64; 2],
}

/// A junction: where corridors meet (signboards belong to one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JunctionSpec {
    pub name: String,
    pub pos: [f64; 2],
    /// Informational shape: `L`, `T`, `X` or `end`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(schema_with = "crate::schema::junction_kind")]
    pub kind: Option<String>,
}

/// One arrow of a signboard: its direction, the POI icon under it, and the
/// AprilTag in its slot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArrowSpec {
    /// `left`, `straight` or `right`, as read facing the board.
    #[schemars(schema_with = "crate::schema::direction")]
    pub dir: String,
    /// `pickup`, `cafe`, `convenience_store`, `hamburger_store`, `pharmacy`.
    #[schemars(schema_with = "crate::schema::poi")]
    pub poi: String,
    /// AprilTag id in this arrow's slot.
    pub tag: u32,
    /// Slot offset along the board to the reader's right, m (default by
    /// direction: left −0.0655, straight 0.0112, right 0.0879).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slot: Option<f64>,
}

/// A signboard hanging at a junction, read by a robot with heading
/// `read_heading`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SignboardSpec {
    pub name: String,
    pub pos: [f64; 2],
    pub read_heading: Heading,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub junction: Option<String>,
    /// Height of the board centre, m.
    #[serde(default = "d_board_z")]
    pub height: f64,
    /// Board width, m.
    #[serde(default = "d_board_w")]
    pub width: f64,
    /// Board height (vertical extent), m.
    #[serde(default = "d_board_h")]
    pub board_height: f64,
    /// Height of the tag centres, m.
    #[serde(default = "d_tag_z")]
    pub tag_height: f64,
    /// Tag side; default the world's `tag_size`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tag_size: Option<f64>,
    pub arrows: Vec<ArrowSpec>,
}

/// The defaults of optional keys, one function each (serde's `default =`
/// names a function).
macro_rules! defaults {
    ($($vis:vis $name:ident = $v:expr;)*) => {
        $($vis fn $name() -> f64 {
            $v
        })*
    };
}

defaults! {
    d_board_z = 0.405;
    d_board_w = 0.23;
    d_board_h = 0.062;
    d_tag_z = 0.325;
    d_tag_size = 0.021;
    pub(crate) d_shelf_w = 0.4;
    pub(crate) d_shelf_spacing = 0.08;
    pub(crate) d_shelf_z = 0.25;
    pub(super) d_sign_w = 0.4;
    pub(super) d_sign_h = 0.3;
    pub(super) d_sign_z = 0.2;
    d_conf = 0.25;
    d_iou = 0.45;
}

/// The shelf (table) in front of a store front holding its items.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShelfSpec {
    /// Centre of the shelf's front line, m.
    pub pos: [f64; 2],
    /// Length along the store front, m.
    #[serde(default = "d_shelf_w")]
    pub width: f64,
    /// Gap between auto-placed items, m.
    #[serde(default = "d_shelf_spacing")]
    pub spacing: f64,
    /// Height of the items' centres, m.
    #[serde(default = "d_shelf_z")]
    pub height: f64,
}

/// A store: its front (with the type icon), entrance, shelf and stock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StoreSpec {
    pub name: String,
    /// `cafe`, `convenience_store`, `hamburger_store` or `pharmacy`.
    #[serde(rename = "type")]
    #[schemars(schema_with = "crate::schema::store_type")]
    pub kind: String,
    /// Centre of the store front on a wall face.
    pub pos: [f64; 2],
    /// The direction the front looks (out into the corridor).
    pub facing: Heading,
    /// A free point in front of the store.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub entrance: Option<[f64; 2]>,
    /// Store-front plane: width, height and centre height, m.
    #[serde(default = "d_sign_w")]
    pub sign_width: f64,
    #[serde(default = "d_sign_h")]
    pub sign_height: f64,
    #[serde(default = "d_sign_z")]
    pub sign_z: f64,
    /// Default: 0.06 m out from the front, 0.4 m wide.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shelf: Option<ShelfSpec>,
    /// Items on the shelf: `{ hamburger: 2, ... }`.
    #[serde(default)]
    #[schemars(schema_with = "crate::schema::inventory")]
    pub inventory: BTreeMap<String, u32>,
}

/// A hand-placed item on a store's shelf.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// `hamburger`, `iced_coffee`, `hot_coffee` or `medicine`.
    #[schemars(schema_with = "crate::schema::item")]
    pub class: String,
    pub pos: [f64; 2],
    pub store: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
}

/// The robot's start pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    pub pos: [f64; 2],
    pub heading: Heading,
}

/// A whole world file, as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorldFile {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    pub arena: RectSpec,
    #[serde(default)]
    pub blocks: Vec<BlockSpec>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<WallSpec>,
    #[serde(default)]
    pub junctions: Vec<JunctionSpec>,
    #[serde(default = "d_tag_size")]
    pub tag_size: f64,
    #[serde(default)]
    pub signboards: Vec<SignboardSpec>,
    #[serde(default)]
    pub stores: Vec<StoreSpec>,
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
    pub pickup: RectSpec,
    pub start: StartSpec,
    #[serde(default)]
    pub robot: RobotConfig,
    #[serde(default)]
    pub sensors: SensorConfig,
    #[serde(default)]
    pub faults: Faults,
    /// Where a mission in this world takes its sign and item detections
    /// from (default: the synthetic boxes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionSpec>,
}

/// The detector of a world's missions.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum DetectorKind {
    /// Boxes synthesised from the geometry (fast).
    #[default]
    Synthetic,
    /// Rendered camera frames through a YOLO11 ONNX model.
    Onnx,
}

/// `perception:` of a world file (docs/world-format.md): the pixel path
/// as the world's default for `canopy run` (its flags override it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PerceptionSpec {
    pub detector: DetectorKind,
    /// The model file, relative to the world file's directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// A labels file (one class name a line), relative like `model`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels: Option<String>,
    /// Confidence threshold, 0..=1.
    #[serde(default = "d_conf")]
    pub conf: f64,
    /// NMS IoU threshold, 0..=1.
    #[serde(default = "d_iou")]
    pub iou: f64,
}
