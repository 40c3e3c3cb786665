//! canopy-sim: the built-in simulator of the corridor mall.
//!
//! - [`world`]: world files (YAML) — format, loading with located
//!   diagnostics ([`world::load_file`], [`world::check_file`]), the validated
//!   [`World`], and the embedded default [`builtin_world`] (the paper's mall);
//! - [`Sim`]: a holonomic base at 100 Hz with velocity/acceleration limits,
//!   command timeout and footprint collisions; odometry with optional drift;
//!   the local costmap, AprilTags, signboard/store-front boxes and item
//!   detections synthesised from the geometry; a gripper; [`GroundTruth`]
//!   kept apart from what the robot sees. `Sim` implements
//!   [`canopy_port::Robot`];
//! - [`faults`]: seeded fault knobs ([`faults::parse_fault`] for
//!   `--fault NAME=VALUE`);
//! - [`gen`]: a generator of valid, solvable grid malls;
//! - [`oracle`]: the full-knowledge bound for evaluation: the shortest
//!   route that fills an order and ends in the pickup zone.
//!
//! Determinism: the same world, config (seed) and command sequence give the
//! same sensor stream and ground truth, bit for bit. Nothing reads the wall
//! clock; every noise source has its own seeded ChaCha stream.

#![allow(clippy::result_large_err)]

pub mod camera;
pub mod config;
pub mod faults;
pub mod gen;
pub mod geom;
pub mod index;
pub mod limits;
pub mod oracle;
mod reach;
pub mod schema;
pub mod sensors;
pub mod sim;
mod validate;
pub mod world;

pub use config::{
    CameraConfig, CostmapConfig, GraspConfig, ObjectConfig, RobotConfig, SensorConfig, SignConfig,
    TagConfig, REFERENCE_TAG_SIZE,
};
pub use faults::{parse_fault, FaultError, Faults, FAULT_NAMES};
pub use sim::{GroundTruth, Sim, SimConfig};
pub use world::{builtin_world, World, WorldFile, MALL_YAML};
