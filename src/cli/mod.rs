//! The command line. Exit codes: 0 success, 1 mission failed, 2 bad input.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod camera;
pub mod check;
pub mod color;
pub mod decide;
pub mod detect;
pub mod eval;
pub mod extra;
pub mod nodes_cmd;
pub mod picture;
pub mod replay;
pub mod ros1;
pub mod run;
pub mod schema;
pub mod test_cmd;
pub mod trace;
pub mod world;

/// Behavior-tree orchestration for a shopping mobile manipulator.
#[derive(Parser, Debug)]
#[command(name = "canopy", version, about, long_about = None, after_help = "Examples:\n  canopy                          # run the shopping mission (same as `canopy run`)\n  canopy init my_mission          # a starter project\n  canopy check trees/*.yaml\n  canopy trace show runs/<stamp>/trace.jsonl --status failure\n\nExit codes: 0 success, 1 the mission (or test, or diff) failed, 2 bad input.")]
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
    /// Print the JSON Schema of tree, world or scenario files.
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
    /// Write a starter mission project (trees, schema, world, scenario).
    Init(extra::InitCmd),
    /// List the simulator's fault knobs with their value ranges.
    Faults(extra::FaultsCmd),
    /// Print a shell completion script (bash, zsh, fish, ...).
    Completions(extra::CompletionsCmd),
    /// Draw a picture of a run at one tick (map, robot, paths, order, tree).
    Snapshot(picture::SnapshotCmd),
    /// Draw a tree file (PNG, SVG or Graphviz DOT).
    Tree(picture::TreeCmd),
    /// Browse a run in a window (timeline, map, tree, trace lines).
    #[cfg(feature = "view")]
    View(picture::ViewCmd),
    /// Run many missions in parallel and report success rates.
    Eval(eval::Cmd),
    /// canopy on ROS 1: run a tree as a node, or the simulator as a node.
    Ros1(ros1::Cmd),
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
        Some(Command::Init(c)) => extra::init(c),
        Some(Command::Faults(c)) => extra::faults(c),
        Some(Command::Completions(c)) => extra::completions(c),
        Some(Command::Snapshot(c)) => picture::snapshot(c),
        Some(Command::Tree(c)) => picture::tree(c),
        #[cfg(feature = "view")]
        Some(Command::View(c)) => picture::view(c),
        Some(Command::Eval(c)) => eval::run(c),
        Some(Command::Ros1(c)) => ros1::run(c),
        Some(Command::Detect(c)) => detect::run(c),
        Some(Command::Camera(c)) => camera::run(c),
    }
}

/// The leaf registry every command validates trees against and generates
/// the schema and reference from: all of canopy-nodes' leaves, over the
/// built-in simulator's robot.
///
/// The gated ROS leaves (`ros_gated_skill`, `ros_topic_is`) are declared
/// too, so trees that use them check, and the schema and reference
/// document them; they connect to ROS only under `canopy ros1 run`.
pub fn registry() -> canopy_runtime::Registry<canopy_nodes::env::Env<canopy_sim::Sim>> {
    let mut reg = canopy_nodes::registry::registry();
    canopy_bridge_ros1::gated::register::<ros1::run::NodesTypes, _>(&mut reg);
    reg
}
