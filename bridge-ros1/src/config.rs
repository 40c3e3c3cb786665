//! The bridge's own settings, read from the node's private ROS parameters,
//! and the mapping of the remaining private parameters onto tree
//! parameter overrides (`~wall_avoid/forward_speed`, `~explore/safe_distance`)
//! through `canopy_runtime::loader::overrides`, as `canopy run --set`.
//!
//! Topic names are not parameters: they are ROS names, remapped as in any
//! ROS node (`/cmd_vel:=/base/cmd_vel`).

use canopy_diag::Diagnostic;
use canopy_runtime::ir::{TreeSet, Value};
use canopy_runtime::loader::overrides::{self, Override};
use canopy_runtime::Registry;

/// Where the robot pose comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseSource {
    /// `nav_msgs/Odometry` on `/odom`.
    Odometry,
    /// `geometry_msgs/PoseStamped` on `/orb_slam3/pose_corrected` (the original's).
    PoseStamped,
}

/// Which signboard detector stream is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SignSource {
    /// `/yolo_rs/xy` PointStamped (SIM).
    Xy,
    /// `/yolo_usb/center_point` PointStamped (REAL).
    CenterPoint,
    /// `/yolo_usb/detections_2d` String boxes (REAL).
    Detections2d,
}

/// The bridge's settings (private parameters of the node; defaults below).
#[derive(Clone, Debug, PartialEq)]
pub struct BridgeConfig {
    /// `~pose_source`: `pose_stamped` (default) or `odometry`.
    pub pose_source: PoseSource,
    /// `~sign_source`: `xy` (default), `center_point` or `detections_2d`.
    pub sign_source: SignSource,
    /// `~start_active`: act as if `/activate_main_controller` had sent 1.
    pub start_active: bool,
    /// `~max_age/pose`: the pose older than this is stale, s.
    pub max_age_pose: f64,
    /// `~max_age/costmap`, s.
    pub max_age_costmap: f64,
    /// `~watchdog_timeout`: wall seconds without a tick before `/cmd_vel`
    /// is zeroed.
    pub watchdog_timeout: f64,
    /// `~grasp_timeout`: seconds to wait for `/grasping_success_mark`.
    pub grasp_timeout: f64,
    /// `~frame_timeout`: a detector silent this long has an empty frame, s.
    pub frame_timeout: f64,
    /// `~sign_camera/width|height|hfov` (hfov in radians).
    pub sign_camera: canopy_port::CameraInfo,
    /// `~object_camera/width|height|hfov`.
    pub object_camera: canopy_port::CameraInfo,
    /// `~tick_on_input`: tick as soon as an input arrives, besides the
    /// periodic ticks, so its effect is published without waiting for the
    /// next period. Unset: on under real time, off under `/use_sim_time`
    /// (where ticks follow `/clock`, so a run is reproducible).
    pub tick_on_input: Option<bool>,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        BridgeConfig {
            pose_source: PoseSource::PoseStamped,
            sign_source: SignSource::Xy,
            start_active: false,
            max_age_pose: 0.5,
            max_age_costmap: 0.5,
            watchdog_timeout: 0.1,
            grasp_timeout: 8.0,
            frame_timeout: 0.3,
            sign_camera: canopy_port::CameraInfo {
                width: 960,
                height: 540,
                hfov: 69.4f64.to_radians(),
            },
            object_camera: canopy_port::CameraInfo {
                width: 640,
                height: 480,
                hfov: 69.4f64.to_radians(),
            },
            tick_on_input: None,
        }
    }
}

/// A private parameter as read from the parameter server.
#[derive(Clone, Debug, PartialEq)]
pub struct RosParam {
    /// Relative to the node's private namespace: `wall_avoid/forward_speed`.
    pub name: String,
    pub value: Value,
}

/// A parameter problem: the message names the ROS parameter.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("ROS parameter `~{param}`: {message}")]
pub struct ParamError {
    pub param: String,
    pub message: String,
}

fn perr(param: &str, message: impl Into<String>) -> ParamError {
    ParamError {
        param: param.to_string(),
        message: message.into(),
    }
}

/// Names of the bridge's own parameters (the rest go to the tree).
pub const BRIDGE_PARAMS: &[&str] = &[
    "pose_source",
    "sign_source",
    "start_active",
    "max_age/pose",
    "max_age/costmap",
    "watchdog_timeout",
    "grasp_timeout",
    "frame_timeout",
    "sign_camera/width",
    "sign_camera/height",
    "sign_camera/hfov",
    "object_camera/width",
    "object_camera/height",
    "object_camera/hfov",
    "tick_on_input",
];

fn num(p: &RosParam) -> Result<f64, ParamError> {
    match p.value {
        Value::Float(f) if f.is_finite() => Ok(f),
        Value::Int(i) => Ok(i as f64),
        _ => Err(perr(
            &p.name,
            format!("expected a number, got {:?}", p.value),
        )),
    }
}

fn boolean(p: &RosParam) -> Result<bool, ParamError> {
    match p.value {
        Value::Bool(b) => Ok(b),
        Value::Int(i) => Ok(i != 0),
        ref v => Err(perr(&p.name, format!("expected a boolean, got {v:?}"))),
    }
}

fn pos(p: &RosParam) -> Result<f64, ParamError> {
    let v = num(p)?;
    if v <= 0.0 {
        return Err(perr(&p.name, format!("must be positive, got {v}")));
    }
    Ok(v)
}

/// Splits the private parameters into the bridge's settings and the tree
/// overrides (every parameter not in [`BRIDGE_PARAMS`]).
pub fn split_params(params: &[RosParam]) -> Result<(BridgeConfig, Vec<RosParam>), Vec<ParamError>> {
    let mut c = BridgeConfig::default();
    let mut rest = Vec::new();
    let mut errs = Vec::new();
    for p in params {
        let r: Result<(), ParamError> = (|| {
            match p.name.as_str() {
                "pose_source" => {
                    c.pose_source = match &p.value {
                        Value::Str(s) if s == "odometry" => PoseSource::Odometry,
                        Value::Str(s) if s == "pose_stamped" => PoseSource::PoseStamped,
                        v => {
                            return Err(perr(
                                &p.name,
                                format!("expected `odometry` or `pose_stamped`, got {v:?}"),
                            ))
                        }
                    }
                }
                "sign_source" => {
                    c.sign_source = match &p.value {
                        Value::Str(s) if s == "xy" => SignSource::Xy,
                        Value::Str(s) if s == "center_point" => SignSource::CenterPoint,
                        Value::Str(s) if s == "detections_2d" => SignSource::Detections2d,
                        v => {
                            return Err(perr(
                                &p.name,
                                format!(
                                    "expected `xy`, `center_point` or `detections_2d`, got {v:?}"
                                ),
                            ))
                        }
                    }
                }
                "start_active" => c.start_active = boolean(p)?,
                "tick_on_input" => c.tick_on_input = Some(boolean(p)?),
                "max_age/pose" => c.max_age_pose = pos(p)?,
                "max_age/costmap" => c.max_age_costmap = pos(p)?,
                "watchdog_timeout" => c.watchdog_timeout = pos(p)?,
                "grasp_timeout" => c.grasp_timeout = pos(p)?,
                "frame_timeout" => c.frame_timeout = pos(p)?,
                "sign_camera/width" => c.sign_camera.width = pos(p)? as u32,
                "sign_camera/height" => c.sign_camera.height = pos(p)? as u32,
                "sign_camera/hfov" => c.sign_camera.hfov = pos(p)?,
                "object_camera/width" => c.object_camera.width = pos(p)? as u32,
                "object_camera/height" => c.object_camera.height = pos(p)? as u32,
                "object_camera/hfov" => c.object_camera.hfov = pos(p)?,
                _ => rest.push(p.clone()),
            }
            Ok(())
        })();
        if let Err(e) = r {
            errs.push(e);
        }
    }
    if errs.is_empty() {
        Ok((c, rest))
    } else {
        Err(errs)
    }
}

/// Where a tree override from a private parameter came from, as
/// diagnostics name it (`--> ROS parameter ~wall_avoid/forward_speed:1:…`).
pub const ORIGIN: &str = "ROS parameter";

/// The private parameters that are not the bridge's as tree overrides:
/// `~SELECTOR/PARAM`, where SELECTOR is a leaf type (`wall_avoid`: every
/// leaf of that type) or a node path as `canopy run --set` takes it (a
/// node's `name:`, `approach/tag_approach`). This is
/// `canopy_runtime::loader::overrides`, the mechanism behind `--set`: the
/// same type and range checks as a tree file, the same located
/// diagnostics, shown on the parameter as a parameter file writes it.
pub fn tree_overrides(params: &[RosParam]) -> Result<Vec<Override>, Vec<Diagnostic>> {
    let mut out = Vec::new();
    let mut errs = Vec::new();
    for p in params {
        match Override::keyed(&format!("~{}", p.name), &yaml_scalar(&p.value), ORIGIN) {
            Ok(o) => out.push(o.leaf_type_or_node()),
            Err(d) => errs.push(d.note(
                "a private parameter that is not the bridge's own sets a tree parameter: ~LEAF_TYPE/PARAM or ~NODE/PARAM",
            )),
        }
    }
    if errs.is_empty() {
        Ok(out)
    } else {
        Err(errs)
    }
}

/// Applies [`tree_overrides`] to the loaded tree; returns how many node
/// parameters were set. A parameter that matches no node is an error (a
/// typo must not pass silently).
pub fn apply_tree_overrides<C>(
    set: &mut TreeSet,
    registry: &Registry<C>,
    params: &[RosParam],
) -> Result<usize, Vec<Diagnostic>> {
    let o = tree_overrides(params)?;
    overrides::apply_counted(set, &o, registry)
}

/// A parameter server value as the YAML scalar an override reads (a string
/// stays a string: `"0.3"` is not a number).
fn yaml_scalar(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(f) if f.is_nan() => ".nan".into(),
        Value::Float(f) if f.is_infinite() => if *f > 0.0 { ".inf" } else { "-.inf" }.into(),
        Value::Float(f) => format!("{f:?}"),
        Value::Str(s) => serde_json::to_string(s).unwrap_or_default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(name: &str, value: Value) -> RosParam {
        RosParam {
            name: name.into(),
            value,
        }
    }

    #[test]
    fn bridge_params_are_split_off_and_checked() {
        let (c, rest) = split_params(&[
            p("pose_source", Value::Str("odometry".into())),
            p("max_age/costmap", Value::Int(1)),
            p("wall_avoid/forward_speed", Value::Float(0.3)),
        ])
        .unwrap();
        assert_eq!(c.pose_source, PoseSource::Odometry);
        assert_eq!(c.max_age_costmap, 1.0);
        assert_eq!(rest.len(), 1);
        let e = split_params(&[p("watchdog_timeout", Value::Float(-1.0))]).unwrap_err();
        assert!(e[0].to_string().contains("~watchdog_timeout"), "{e:?}");
    }

    #[test]
    fn parameter_values_become_the_yaml_scalars_they_were() {
        assert_eq!(yaml_scalar(&Value::Float(0.3)), "0.3");
        assert_eq!(yaml_scalar(&Value::Float(1.0)), "1.0");
        assert_eq!(yaml_scalar(&Value::Float(f64::NAN)), ".nan");
        assert_eq!(yaml_scalar(&Value::Int(-2)), "-2");
        assert_eq!(yaml_scalar(&Value::Bool(true)), "true");
        assert_eq!(yaml_scalar(&Value::Str("0.3".into())), "\"0.3\"");
        assert_eq!(
            yaml_scalar(&Value::Str("a \"b\"".into())),
            "\"a \\\"b\\\"\""
        );
        let o = tree_overrides(&[p("wall_avoid/forward_speed", Value::Float(0.3))]).unwrap();
        assert_eq!(
            (o[0].path.as_str(), o[0].param.as_str()),
            ("wall_avoid", "forward_speed")
        );
        assert!(tree_overrides(&[p("forward_speed", Value::Float(0.3))]).is_err());
    }
}
