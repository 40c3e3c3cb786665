//! The full leaf registry of canopy-nodes, and small helpers to declare
//! parameters and ports.
//!
//! [`registry`] registers every leaf type for an environment over any
//! robot. The registry is the single source of truth for tree validation,
//! `canopy schema` and the docs, so every parameter carries its type,
//! range, default (the original stack's value) and a one-line doc.

use crate::conditions as c;
use crate::env::Env;
use crate::leaves as l;
use crate::primitives::{self as p, MotionLeaf, Planned};
use canopy_port::Robot;
use canopy_runtime::{ConditionLeaf, Registry};

// The parameter and port builders are the runtime's (the ROS bridge's
// leaves use them too); re-exported so leaves import them from here.
pub use canopy_runtime::registry::{
    bparam, fparam, in_port, iparam, out_port, sparam, sparam_required,
};

/// Every leaf type of canopy-nodes, for an environment over robot `R`.
pub fn registry<R: Robot + 'static>() -> Registry<Env<R>> {
    let mut reg = Registry::new();
    register_all(&mut reg);
    reg
}

/// Adds every leaf type of canopy-nodes to `reg` (a caller may add its own
/// leaves before or after; a later registration of a name replaces it).
pub fn register_all<R: Robot + 'static>(reg: &mut Registry<Env<R>>) {
    // Motion primitives.
    reg.add::<MotionLeaf<p::wall_avoid::WallAvoid>>();
    reg.add::<MotionLeaf<p::tag_approach::TagApproach>>();
    reg.add::<MotionLeaf<Planned<p::pre_enter::PreEnter>>>();
    reg.add::<MotionLeaf<Planned<p::post_grasp_turn::PostGraspTurn>>>();
    reg.add::<MotionLeaf<Planned<p::backup::Backup>>>();
    reg.add::<MotionLeaf<p::escape::Escape>>();
    reg.add::<MotionLeaf<p::enter_store::EnterStoreLeaf>>();
    reg.add::<MotionLeaf<p::grasp::Grasp>>();
    reg.add::<MotionLeaf<p::pickup::Pickup>>();

    // Mission leaves.
    reg.add::<l::semantic_mapping::SemanticMappingLeaf>();
    reg.add::<l::parse_order::ParseOrderLeaf<R>>();
    reg.add::<l::decide_next_action::DecideNextActionLeaf<R>>();
    reg.add::<l::bookkeeping::StartCooldown>();
    reg.add::<l::bookkeeping::NoteRecovery>();
    reg.add::<l::bookkeeping::StopBase>();
    reg.add::<l::bookkeeping::SetNextAction>();

    // Conditions.
    reg.add::<ConditionLeaf<c::MainGateOpen>>();
    reg.add::<ConditionLeaf<c::TagRecent>>();
    reg.add::<ConditionLeaf<c::TagFar>>();
    reg.add::<ConditionLeaf<c::BaseNotTurning>>();
    reg.add::<ConditionLeaf<c::StoreMissed>>();
    reg.add::<ConditionLeaf<c::CooldownElapsed>>();
    reg.add::<ConditionLeaf<c::OrderComplete>>();
    reg.add::<ConditionLeaf<c::NextActionIs>>();
}

#[cfg(test)]
mod tests {
    use super::*;
    use canopy_port::*;
    use canopy_runtime::ir::Value;
    use canopy_runtime::{LeafConfig, ParamType};

    /// A robot with no sensors: enough to instantiate the registry.
    struct NullRobot;

    impl Robot for NullRobot {
        fn now(&self) -> f64 {
            0.0
        }
        fn odometry(&self) -> Option<Stamped<Pose2D>> {
            None
        }
        fn costmap(&self) -> Option<&Stamped<Costmap>> {
            None
        }
        fn tags(&self) -> Option<&Stamped<Vec<TagDetection>>> {
            None
        }
        fn sign_camera(&self) -> CameraInfo {
            CameraInfo {
                width: 960,
                height: 540,
                hfov: 1.2,
            }
        }
        fn sign_detections(&self) -> Option<&Stamped<Vec<Detection>>> {
            None
        }
        fn object_camera(&self) -> CameraInfo {
            self.sign_camera()
        }
        fn object_detections(&self) -> Option<&Stamped<Vec<Detection>>> {
            None
        }
        fn command_velocity(&mut self, _cmd: Twist) {}
        fn start_grasp(&mut self, _c: DetClass, _p: [f64; 3]) -> Result<(), PortError> {
            Err(PortError::Rejected("no arm".into()))
        }
        fn gripper(&self) -> GripperState {
            GripperState::Idle
        }
        fn reset_gripper(&mut self) {}
    }

    /// A leaf's defaults are written once (its `leaf_params!`
    /// declaration): the spec the loader fills in, the params struct's
    /// `Default` and what `from_config` reads from a tree that sets nothing
    /// all agree, for every leaf type.
    #[test]
    fn no_leaf_has_two_defaults() {
        let reg = registry::<NullRobot>();
        for s in reg.specs() {
            let probe = reg
                .params_probe(s.type_name)
                .unwrap_or_else(|| panic!("{} is not declared with Registry::add", s.type_name));
            let defaults = probe(None).unwrap();
            let names: Vec<&str> = defaults.iter().map(|(n, _)| *n).collect();
            let declared: Vec<&str> = s.params.iter().map(|p| p.name).collect();
            assert_eq!(names, declared, "{}", s.type_name);
            // What the loader builds for a tree that sets no parameter: the
            // spec's defaults (a required one takes the struct's value).
            let mut cfg = LeafConfig {
                type_name: s.type_name.to_string(),
                path: s.type_name.to_string(),
                params: Default::default(),
                ports: Default::default(),
            };
            for (p, (_, d)) in s.params.iter().zip(&defaults) {
                if let Some(spec_default) = &p.default {
                    assert_eq!(spec_default, d, "{}.{}", s.type_name, p.name);
                }
                let v = p.default.clone().unwrap_or_else(|| d.clone());
                cfg.params.insert(p.name.to_string(), v);
            }
            assert_eq!(probe(Some(&cfg)).unwrap(), defaults, "{}", s.type_name);
        }
    }

    #[test]
    fn every_spec_is_well_formed() {
        let reg = registry::<NullRobot>();
        let mut n = 0;
        for s in reg.specs() {
            n += 1;
            assert!(!s.doc.is_empty(), "{}", s.type_name);
            for p in &s.params {
                assert!(!p.doc.is_empty(), "{}.{}", s.type_name, p.name);
                // A number's default lies in its declared range (integers
                // compared as f64: exact at these magnitudes).
                let bounds = match (&p.ty, &p.default) {
                    (
                        ParamType::Float {
                            min: Some(lo),
                            max: Some(hi),
                        },
                        Some(Value::Float(d)),
                    ) => Some((*lo, *d, *hi)),
                    (
                        ParamType::Int {
                            min: Some(lo),
                            max: Some(hi),
                        },
                        Some(Value::Int(d)),
                    ) => Some((*lo as f64, *d as f64, *hi as f64)),
                    _ => None,
                };
                if let Some((lo, d, hi)) = bounds {
                    assert!(
                        lo <= d && d <= hi,
                        "{}.{} default {d} outside [{lo}, {hi}]",
                        s.type_name,
                        p.name
                    );
                }
            }
            for q in &s.ports {
                assert!(!q.doc.is_empty(), "{}.{}", s.type_name, q.name);
            }
        }
        assert!(n >= 13, "{n}");
    }
}
