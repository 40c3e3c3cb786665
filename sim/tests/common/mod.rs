//! Shared helpers of the simulator tests.
#![allow(dead_code)]

use canopy_port::Pose2D;
use canopy_sim::{Sim, SimConfig, World};

pub fn mall() -> World {
    match canopy_sim::builtin_world() {
        Ok(w) => w,
        Err(d) => panic!("{}", canopy_diag::render_all(&d)),
    }
}

/// A noise-free simulator of the mall, robot at `pose`.
pub fn ideal_at(x: f64, y: f64, yaw: f64) -> Sim {
    let w = mall();
    let cfg = SimConfig::ideal(&w);
    let mut sim = Sim::new(w, cfg);
    sim.set_pose(Pose2D { x, y, yaw });
    sim
}

pub const N: f64 = std::f64::consts::FRAC_PI_2;
pub const S: f64 = -std::f64::consts::FRAC_PI_2;
pub const E: f64 = 0.0;
pub const W: f64 = std::f64::consts::PI;
