//! The command line. Exit codes: 0 success, 1 mission failed, 2 bad input.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod camera;
pub mod check;
pub mod decide;
pub mod detect;
pub mod nodes_cmd;
pub mod replay;
pub mod run;
pub mod schema;
pub mod test_cmd;
pub mod trace;
pub mod world;

/// Behavior-tree orchestration for a shopping mobile manipulator.
#[derive(Parser, Debug)]
#[command(name = "canopy", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a mission in the built-in simulator (the default command).
    Run(run::Cmd),
    /// Validate tree and world files without running them.
    Check(check::Cmd),
    /// Print the JSON Schema of the tree language.
    Schema(schema::Cmd),
    /// List the registered node types (the tree-language reference).
    Nodes(nodes_cmd::Cmd),
    /// Read tick traces: show, transitions, stats, diff.
    Trace(trace::Cmd),
    /// Tick a tree against a scenario of scripted leaf outcomes.
    Test(test_cmd::Cmd),
    /// Re-run a trace's recorded configuration and compare.
    Replay(replay::Cmd),
    /// Print the decision a policy makes at one junction.
    Decide(decide::Cmd),
    /// Work with simulator world files.
    World(world::Cmd),
    /// Run a YOLO11 ONNX detector on images (PNG/JPEG).
    Detect(detect::Cmd),
    /// Render a simulated camera image from a pose.
    Camera(camera::Cmd),
}

pub fn dispatch(cli: Cli) -> ExitCode {
    match cli.command {
        None => run::run(run::Cmd::default()),
        Some(Command::Run(c)) => run::run(c),
        Some(Command::Check(c)) => check::run(c),
        Some(Command::Schema(c)) => schema::run(c),
        Some(Command::Nodes(c)) => nodes_cmd::run(c),
        Some(Command::Trace(c)) => trace::run(c),
        Some(Command::Test(c)) => test_cmd::run(c),
        Some(Command::Replay(c)) => replay::run(c),
        Some(Command::Decide(c)) => decide::run(c),
        Some(Command::World(c)) => world::run(c),
        Some(Command::Detect(c)) => detect::run(c),
        Some(Command::Camera(c)) => camera::run(c),
    }
}

/// The leaf registry every command validates trees against and generates
/// the schema and reference from: all of canopy-nodes' leaves, over the
/// built-in simulator's robot.
pub fn registry() -> canopy_runtime::Registry<canopy_nodes::env::Env<canopy_sim::Sim>> {
    canopy_nodes::registry::registry()
}
