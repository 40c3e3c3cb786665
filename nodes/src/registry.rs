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
use crate::primitives as p;
use canopy_port::Robot;
use canopy_runtime::{BuildError, Leaf, LeafConfig, NodeSpec, Registry};

// The parameter and port builders are the runtime's (the ROS bridge's
// leaves use them too); re-exported so leaves import them from here.
pub use canopy_runtime::registry::{
    bparam, fparam, in_port, iparam, out_port, sparam, sparam_required,
};

type Built<R> = Result<Box<dyn Leaf<Env<R>>>, BuildError>;

fn add<R, F>(reg: &mut Registry<Env<R>>, spec: NodeSpec, build: F)
where
    R: Robot + 'static,
    F: Fn(&LeafConfig) -> Built<R> + Send + Sync + 'static,
{
    reg.register(spec, Box::new(build));
}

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
    add(reg, p::wall_avoid::spec(), |cfg| {
        Ok(Box::new(p::wall_avoid::WallAvoidLeaf::from_config(cfg)?))
    });
    add(reg, p::tag_approach::spec(), |cfg| {
        Ok(Box::new(p::tag_approach::TagApproachLeaf::from_config(
            cfg,
        )?))
    });
    add(reg, p::pre_enter::spec(), |cfg| {
        Ok(Box::new(p::pre_enter::PreEnterLeaf::from_config(cfg)?))
    });
    add(reg, p::post_grasp_turn::spec(), |cfg| {
        Ok(Box::new(
            p::post_grasp_turn::PostGraspTurnLeaf::from_config(cfg)?,
        ))
    });
    add(reg, p::backup::spec(), |cfg| {
        Ok(Box::new(p::backup::BackupLeaf::from_config(cfg)?))
    });
    add(reg, p::escape::spec(), |cfg| {
        Ok(Box::new(p::escape::EscapeLeaf::from_config(cfg)?))
    });
    add(reg, p::enter_store::spec(), |cfg| {
        Ok(Box::new(p::enter_store::EnterStoreLeaf::from_config(cfg)?))
    });
    add(reg, p::grasp::spec(), |cfg| {
        Ok(Box::new(p::grasp::GraspLeaf::from_config(cfg)?))
    });
    add(reg, p::pickup::spec(), |cfg| {
        Ok(Box::new(p::pickup::PickupLeaf::from_config(cfg)?))
    });

    // Mission leaves.
    add(reg, l::semantic_mapping::spec(), |cfg| {
        Ok(Box::new(
            l::semantic_mapping::SemanticMappingLeaf::from_config(cfg)?,
        ))
    });
    add(reg, l::parse_order::spec(), |cfg| {
        Ok(Box::new(l::parse_order::ParseOrderLeaf::from_config(cfg)?))
    });
    add(reg, l::decide_next_action::spec(), |cfg| {
        Ok(Box::new(
            l::decide_next_action::DecideNextActionLeaf::from_config(cfg)?,
        ))
    });
    add(reg, l::bookkeeping::start_cooldown_spec(), |_| {
        Ok(Box::new(l::bookkeeping::StartCooldown))
    });
    add(reg, l::bookkeeping::note_recovery_spec(), |cfg| {
        Ok(Box::new(l::bookkeeping::NoteRecovery {
            reason: cfg.str("reason")?.to_string(),
        }))
    });
    add(reg, l::bookkeeping::stop_base_spec(), |_| {
        Ok(Box::new(l::bookkeeping::StopBase))
    });
    add(reg, l::bookkeeping::set_next_action_spec(), |cfg| {
        Ok(Box::new(l::bookkeeping::SetNextAction::from_config(cfg)?))
    });

    // Conditions.
    add(reg, c::main_gate_open_spec(), |_| {
        Ok(Box::new(c::MainGateOpen))
    });
    add(reg, c::tag_recent_spec(), |cfg| {
        Ok(Box::new(c::TagRecent::from_config(cfg)?))
    });
    add(reg, c::tag_far_spec(), |cfg| {
        Ok(Box::new(c::TagFar::from_config(cfg)?))
    });
    add(reg, c::base_not_turning_spec(), |cfg| {
        Ok(Box::new(c::BaseNotTurning::from_config(cfg)?))
    });
    add(reg, c::cooldown_elapsed_spec(), |cfg| {
        Ok(Box::new(c::CooldownElapsed {
            cooldown: cfg.f64("cooldown")?,
        }))
    });
    add(reg, c::order_complete_spec(), |_| {
        Ok(Box::new(c::OrderComplete))
    });
    add(reg, c::next_action_is_spec(), |cfg| {
        Ok(Box::new(c::NextActionIs::from_config(cfg)?))
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use canopy_port::*;
    use canopy_runtime::ir::Value;
    use canopy_runtime::ParamType;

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

    #[test]
    fn every_spec_is_well_formed() {
        let reg = registry::<NullRobot>();
        let mut n = 0;
        for s in reg.specs() {
            n += 1;
            assert!(!s.doc.is_empty(), "{}", s.type_name);
            for p in &s.params {
                assert!(!p.doc.is_empty(), "{}.{}", s.type_name, p.name);
                if let (
                    ParamType::Float {
                        min: Some(lo),
                        max: Some(hi),
                    },
                    Some(Value::Float(d)),
                ) = (&p.ty, &p.default)
                {
                    assert!(
                        lo <= d && d <= hi,
                        "{}.{} default {d} outside [{lo}, {hi}]",
                        s.type_name,
                        p.name
                    );
                }
                if let (
                    ParamType::Int {
                        min: Some(lo),
                        max: Some(hi),
                    },
                    Some(Value::Int(d)),
                ) = (&p.ty, &p.default)
                {
                    assert!(lo <= d && d <= hi, "{}.{}", s.type_name, p.name);
                }
            }
            for q in &s.ports {
                assert!(!q.doc.is_empty(), "{}.{}", s.type_name, q.name);
            }
        }
        assert!(n >= 13, "{n}");
    }
}
