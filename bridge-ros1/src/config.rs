//! The bridge's own settings, read from the node's private ROS parameters,
//! and the mapping of the remaining private parameters onto tree
//! parameters (`~wall_avoid/forward_speed`, `~explore/safe_distance`).
//!
//! Topic names are not parameters: they are ROS names, remapped as in any
//! ROS node (`/cmd_vel:=/base/cmd_vel`).

use canopy_runtime::ir::{NodeDef, NodeKind, TreeSet, Value};
use canopy_runtime::{ParamType, Registry};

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

/// Applies private parameters to the loaded tree: `SELECTOR/PARAM`, where
/// SELECTOR is a leaf type (`wall_avoid`: every node of that type) or a
/// node's `name:` (`explore_wall`: that node only). Each value is checked
/// against the registry's declaration of the parameter, the same type and
/// range rules as a tree file. A parameter that matches no node is an error
/// (a typo must not pass silently). Returns how many nodes of the main
/// tree were changed.
///
/// This is canopy's one place where parameters override a loaded tree; a
/// loader-level `--set PATH.PARAM=VALUE` can replace its body later.
pub fn apply_tree_overrides<C>(
    set: &mut TreeSet,
    registry: &Registry<C>,
    overrides: &[RosParam],
) -> Result<usize, Vec<ParamError>> {
    let mut errs = Vec::new();
    let mut applied = 0;
    for o in overrides {
        let Some((selector, param)) = o.name.rsplit_once('/') else {
            errs.push(perr(
                &o.name,
                "not a bridge parameter, and not of the form LEAF_TYPE/PARAM or NODE_NAME/PARAM",
            ));
            continue;
        };
        let mut hits = 0;
        let mut err: Option<ParamError> = None;
        let main = set.main.clone();
        for tree in set.trees.values_mut() {
            let in_main = tree.name == main;
            walk(&mut tree.root, &mut |node| {
                let NodeKind::Leaf {
                    type_name, params, ..
                } = &mut node.kind
                else {
                    return;
                };
                if type_name != selector && node.name.as_deref() != Some(selector) {
                    return;
                }
                let Some(spec) = registry.spec(type_name) else {
                    return;
                };
                let Some(ps) = spec.params.iter().find(|p| p.name == param) else {
                    let known: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
                    err = Some(perr(
                        &o.name,
                        format!(
                            "`{type_name}` has no parameter `{param}` (it has: {})",
                            known.join(", ")
                        ),
                    ));
                    return;
                };
                match check_value(&ps.ty, &o.value) {
                    Ok(v) => {
                        params.insert(param.to_string(), v);
                        // Counted once: in the main tree, where subtrees
                        // are expanded (the named trees hold copies).
                        hits += in_main as usize;
                    }
                    Err(m) => {
                        err = Some(perr(
                            &o.name,
                            format!("parameter `{param}` of `{type_name}`: {m}"),
                        ))
                    }
                }
            });
        }
        if let Some(e) = err {
            errs.push(e);
        } else if hits == 0 {
            errs.push(perr(
                &o.name,
                format!("no leaf of type `{selector}` and no node named `{selector}` in the tree"),
            ));
        } else {
            applied += hits;
        }
    }
    if errs.is_empty() {
        Ok(applied)
    } else {
        Err(errs)
    }
}

fn walk(n: &mut NodeDef, f: &mut dyn FnMut(&mut NodeDef)) {
    f(n);
    for c in &mut n.children {
        walk(c, f);
    }
}

/// The tree-file rules for a parameter value.
fn check_value(ty: &ParamType, v: &Value) -> Result<Value, String> {
    match (ty, v) {
        (ParamType::Bool, Value::Bool(_)) => Ok(v.clone()),
        (ParamType::Int { min, max }, Value::Int(i)) => {
            if min.is_some_and(|m| *i < m) || max.is_some_and(|m| *i > m) {
                return Err(format!("{i} is outside {}", range(min, max)));
            }
            Ok(v.clone())
        }
        (ParamType::Float { min, max }, Value::Float(_) | Value::Int(_)) => {
            let f = match v {
                Value::Int(i) => *i as f64,
                Value::Float(f) => *f,
                _ => f64::NAN,
            };
            if f.is_nan() {
                return Err("NaN is not allowed".into());
            }
            if min.is_some_and(|m| f < m) || max.is_some_and(|m| f > m) {
                return Err(format!("{f} is outside {}", range(min, max)));
            }
            Ok(Value::Float(f))
        }
        (ParamType::Str { choices }, Value::Str(s)) => {
            if let Some(ch) = choices {
                if !ch.contains(&s.as_str()) {
                    return Err(format!(
                        "`{s}` is not one of the accepted values ({})",
                        ch.join(", ")
                    ));
                }
            }
            Ok(v.clone())
        }
        (t, v) => Err(format!("expected {}, got {v:?}", type_word(t))),
    }
}

fn range<T: std::fmt::Display>(min: &Option<T>, max: &Option<T>) -> String {
    match (min, max) {
        (Some(a), Some(b)) => format!("the range [{a}, {b}]"),
        (Some(a), None) => format!("the range [{a}, ∞)"),
        (None, Some(b)) => format!("the range (-∞, {b}]"),
        (None, None) => "the range".into(),
    }
}

fn type_word(t: &ParamType) -> &'static str {
    match t {
        ParamType::Bool => "a boolean",
        ParamType::Int { .. } => "an integer",
        ParamType::Float { .. } => "a number",
        ParamType::Str { .. } => "a string",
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
}
