//! `canopy ros1 run|sim|skill`: canopy as ROS 1 nodes (docs/ros1.md).
//!
//! Exit codes: 0 the mission finished with success (or the node was
//! stopped by SIGINT/SIGTERM), 1 the mission failed, 2 bad input (tree,
//! parameters, arguments) or no ROS master.

use clap::{Args, Subcommand};
use std::process::ExitCode;

#[path = "ros1_detect.rs"]
pub mod detect;
#[path = "ros1_run.rs"]
pub mod run;
#[path = "ros1_sim.rs"]
pub mod sim;
#[path = "ros1_skill.rs"]
pub mod skill;

/// canopy on ROS 1.
#[derive(Args, Debug)]
#[command(after_help = "\
Examples:
  canopy ros1 sim --speed 10                      # the simulator as a ROS node, 10x real time
  canopy ros1 run --order '2 hamburgers'          # the MainController and every skill in one node
  canopy ros1 run /cmd_vel:=/base/cmd_vel _wall_avoid/forward_speed:=0.3
  canopy ros1 skill entering-store                # one skill node in place of the original's
  canopy ros1 detect --model best.onnx            # the YOLO node: camera images -> /yolo_rs/*
  rostopic pub -1 /activate_main_controller std_msgs/Int32 1

Remapping (from:=to), private parameters (_name:=value) and __name:= work as
in any ROS node; see docs/ros1.md for the topic contract.

Exit codes: 0 success or stopped by a signal, 1 mission failed, 2 bad input or no ROS master.")]
pub struct Cmd {
    #[command(subcommand)]
    pub command: Sub,
}

#[derive(Subcommand, Debug)]
pub enum Sub {
    /// Run a mission tree as one ROS node (in place of the original control stack).
    Run(run::Cmd),
    /// Run the built-in simulator as a ROS node (publishes /clock and the sensor topics).
    Sim(sim::Cmd),
    /// Run one of canopy's primitives as a gated skill node on the original's topics.
    Skill(skill::Cmd),
    /// Run a YOLO11 ONNX model on camera images, publishing the original YOLO node's topics.
    Detect(detect::Cmd),
}

pub fn run(cmd: Cmd) -> ExitCode {
    match cmd.command {
        Sub::Run(c) => run::run(c),
        Sub::Sim(c) => sim::run(c),
        Sub::Skill(c) => skill::run(c),
        Sub::Detect(c) => detect::run(c),
    }
}

/// Prints `error: MSG` and returns exit code 2.
pub(crate) fn fail2(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {}", msg.to_string().trim_end());
    ExitCode::from(2)
}

/// Prints located diagnostics (each carries its own `error:` header and
/// source excerpt) and returns exit code 2.
pub(crate) fn fail2_diags(diags: &[canopy_diag::Diagnostic]) -> ExitCode {
    eprintln!("{}", canopy_diag::render_all(diags).trim_end());
    ExitCode::from(2)
}
