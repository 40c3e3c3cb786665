//! `canopy run`: run a mission in the built-in simulator.
//!
//! Exit codes: 0 the mission really succeeded (ground truth), 1 it failed
//! (the reason is printed) or its `summary.json` could not be written, 2
//! bad input (a diagnostic on stderr, e.g. a non-empty `--out` without
//! `--force`), 130 interrupted (Ctrl-C or SIGTERM: the tree is halted, the
//! base stopped, every file flushed, the summary's reason `interrupted`; a
//! second signal exits at once).

use crate::mission::{self, MissionConfig, MissionError, PolicyChoice, RunOptions};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// What `canopy run --help` prints after the options: examples, the
/// fault catalogue, the LLM environment, exit codes.
pub fn after_help() -> String {
    use canopy_nodes::llm::config::{ENV_KEYS, ENV_MODEL, ENV_URL};
    format!(
        "Examples:
  canopy run                                         # the shopping mission, built-in mall
  canopy run --order \"two burgers and a medicine\" --seed 3
  canopy run --fault tag_dropout=0.3 --fault stuck=4 --max-time 600
  canopy run --set approach/tag_approach.timeout=30 --set mission_bound.seconds=900
  canopy run --policy llm --llm-url http://localhost:8080/v1

{faults}
LLM environment (for --policy llm; flags win):
  {ENV_URL:<20} OpenAI-compatible base URL (like --llm-url); unset: the rule policy decides
  {ENV_MODEL:<20} model name (like --llm-model)
  {:<20} API key, sent as a bearer token (first set wins: {})

Files: runs/<stamp>/ (or --out) gets trace.jsonl, summary.json, history.jsonl,
llm_log.jsonl, semantic_map.json, order.json; read the trace with `canopy trace`.

Exit codes: 0 the mission succeeded (simulator ground truth), 1 it failed
            (the reason is printed), 2 bad input (a located diagnostic on stderr).",
        ENV_KEYS[0],
        ENV_KEYS.join(", "),
        faults = super::extra::fault_table(),
    )
}

/// The flags `canopy run` and `canopy ros1 run` share: the tree, its
/// parameter overrides, the decision policy and the starting map.
#[derive(Args, Debug, Clone, Default)]
pub struct TreeArgs {
    /// Mission tree file [default: trees/shopping_mission.yaml].
    #[arg(long, value_name = "FILE")]
    pub tree: Option<PathBuf>,
    /// Junction decision policy.
    #[arg(long, value_enum, default_value_t = PolicyChoice::Rule)]
    pub policy: PolicyChoice,
    /// OpenAI-compatible base URL (else CANOPY_LLM_URL), for --policy llm.
    #[arg(long, value_name = "URL")]
    pub llm_url: Option<String>,
    /// Model name (else CANOPY_LLM_MODEL), for --policy llm.
    #[arg(long, value_name = "NAME")]
    pub llm_model: Option<String>,
    /// Start from an existing semantic map (original format).
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// Override a node parameter, PATH.PARAM=VALUE (repeatable; PATH a
    /// node path or name as `canopy trace` takes it), e.g.
    /// `--set approach/tag_approach.timeout=30`. Checked like the tree
    /// file; recorded in the trace header.
    #[arg(long = "set", value_name = "PATH.PARAM=VALUE")]
    pub set: Vec<String>,
}

/// Run a mission in the built-in simulator.
#[derive(Args, Debug, Clone)]
#[command(after_help = after_help())]
pub struct Cmd {
    #[command(flatten)]
    pub tree_args: TreeArgs,
    /// World file [default: the built-in mall, sim/worlds/mall.yaml].
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// The order in natural language [default: the original's example order].
    #[arg(long, value_name = "TEXT")]
    pub order: Option<String>,
    /// Seed of every noise source.
    #[arg(long, value_name = "N", default_value_t = 1, allow_hyphen_values = true, value_parser = crate::cli::run::parse_seed)]
    pub seed: u64,
    /// Run directory [default: runs/<timestamp>/]; must be empty or new.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Empty a non-empty --out directory first (else it is refused).
    #[arg(long)]
    pub force: bool,
    /// A fault knob, NAME=VALUE (repeatable), e.g. tag_dropout=0.3; the
    /// knobs and their ranges are listed below and by `canopy faults`.
    #[arg(long = "fault", value_name = "NAME=VALUE")]
    pub faults: Vec<String>,
    /// Bound on simulated time, seconds.
    #[arg(long, value_name = "S", default_value_t = mission::config::DEFAULT_MAX_TIME)]
    pub max_time: f64,
    /// Do not write trace.jsonl.
    #[arg(long)]
    pub no_trace: bool,
    /// Also draw the end of the run into this PNG (as `canopy snapshot RUN_DIR --end`).
    #[arg(long, value_name = "FILE.png", conflicts_with = "no_trace")]
    pub snapshot: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress line on stderr (there is one only when stderr is a terminal).
    #[arg(long, short)]
    pub quiet: bool,
    /// Where sign and item detections come from: `synthetic` boxes from the
    /// geometry (fast), or `onnx`: rendered camera frames through --model
    /// (docs/perception.md) [default: the world's `perception:`, else
    /// synthetic].
    #[arg(long, value_enum)]
    pub perception: Option<Perception>,
    /// YOLO11 ONNX detect model, for --perception onnx.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Class names, one a line, instead of the model's `names` metadata.
    #[arg(long, value_name = "FILE")]
    pub labels: Option<PathBuf>,
    /// Detector confidence threshold, for --perception onnx.
    #[arg(long, value_name = "P", default_value_t = 0.25)]
    pub conf: f32,
    /// Detector NMS IoU threshold, for --perception onnx.
    #[arg(long, value_name = "P", default_value_t = 0.45)]
    pub iou: f64,
}

/// The source of detections.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Perception {
    /// Boxes synthesised from the world geometry.
    #[default]
    Synthetic,
    /// A YOLO11 ONNX model on rendered frames.
    Onnx,
}

impl Default for Cmd {
    /// `canopy` with no arguments: the same as `canopy run`.
    fn default() -> Self {
        Cmd {
            tree_args: TreeArgs::default(),
            world: None,
            order: None,
            seed: 1,
            out: None,
            force: false,
            faults: Vec::new(),
            max_time: mission::config::DEFAULT_MAX_TIME,
            no_trace: false,
            snapshot: None,
            json: false,
            quiet: false,
            perception: None,
            model: None,
            labels: None,
            conf: 0.25,
            iou: 0.45,
        }
    }
}

/// Turns the flags into a configuration (bad flags are bad input).
pub fn config_of(cmd: &Cmd) -> Result<MissionConfig, MissionError> {
    let mut faults = Vec::new();
    for f in &cmd.faults {
        faults.push(canopy_sim::parse_fault(f)?);
    }
    let chosen = match (cmd.perception, &cmd.model) {
        (Some(p), _) => Some(p),
        // --model alone is an error below, as with --perception synthetic.
        (None, Some(_)) => Some(Perception::Synthetic),
        (None, None) if cmd.labels.is_some() => Some(Perception::Synthetic),
        (None, None) => None,
    };
    let perception = match (chosen, &cmd.model) {
        (None, _) => world_perception(cmd.world.as_deref())?,
        (Some(Perception::Synthetic), None) => {
            if cmd.labels.is_some() {
                return Err(MissionError::Config(
                    "--labels needs --perception onnx --model FILE".into(),
                ));
            }
            None
        }
        (Some(Perception::Synthetic), Some(_)) => {
            return Err(MissionError::Config(
                "--model is for --perception onnx; add `--perception onnx`".into(),
            ))
        }
        (Some(Perception::Onnx), None) => {
            return Err(MissionError::Config(
                "--perception onnx needs --model FILE (a YOLO11 ONNX export)".into(),
            ))
        }
        (Some(Perception::Onnx), Some(m)) => Some(mission::PerceptionSpec {
            model: m.clone(),
            labels: cmd.labels.clone(),
            conf: cmd.conf,
            iou: cmd.iou,
        }),
    };
    Ok(MissionConfig {
        perception,
        tree: cmd
            .tree_args
            .tree
            .clone()
            .unwrap_or_else(mission::config::default_tree_path),
        world: cmd.world.clone(),
        order: cmd
            .order
            .clone()
            .unwrap_or_else(|| mission::DEFAULT_ORDER.to_string()),
        policy: cmd.tree_args.policy,
        llm_url: cmd.tree_args.llm_url.clone(),
        llm_model: cmd.tree_args.llm_model.clone(),
        seed: cmd.seed,
        faults,
        map: cmd.tree_args.map.clone(),
        max_time: cmd.max_time,
        set: cmd.tree_args.set.clone(),
    })
}

/// The pixel path a world file asks for (`perception:`, paths relative to
/// the world file), checked with the rest of the world.
fn world_perception(
    world: Option<&std::path::Path>,
) -> Result<Option<mission::PerceptionSpec>, MissionError> {
    let Some(path) = world else {
        return Ok(None);
    };
    let w = canopy_sim::world::load_file(path).map_err(MissionError::World)?;
    let Some(p) = &w.spec.perception else {
        return Ok(None);
    };
    if p.detector != canopy_sim::world::DetectorKind::Onnx {
        return Ok(None);
    }
    let dir = path.parent().unwrap_or(std::path::Path::new(""));
    let model = p.model.as_deref().ok_or_else(|| {
        MissionError::Config(format!("{}: perception.model is missing", path.display()))
    })?;
    Ok(Some(mission::PerceptionSpec {
        model: dir.join(model),
        labels: p.labels.as_deref().map(|l| dir.join(l)),
        conf: p.conf as f32,
        iou: p.iou,
    }))
}

/// `runs/<UTC timestamp>` (with a suffix when it exists already).
fn default_out_dir() -> PathBuf {
    let stamp = chrono::Utc::now().format("%Y%m%d-%H%M%S").to_string();
    let base = PathBuf::from("runs").join(&stamp);
    if !base.exists() {
        return base;
    }
    (1..)
        .map(|i| PathBuf::from("runs").join(format!("{stamp}-{i}")))
        .find(|p| !p.exists())
        .unwrap_or(base)
}

pub fn run(cmd: Cmd) -> ExitCode {
    let config = match config_of(&cmd) {
        Ok(c) => c,
        Err(e) => return bad_input(&e),
    };
    let out = cmd.out.clone().unwrap_or_else(default_out_dir);
    if let Some(p) = &cmd.snapshot {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
        if dir.is_some_and(|d| !d.is_dir()) {
            eprintln!(
                "error: --snapshot {}: the directory {} does not exist",
                p.display(),
                dir.map_or(String::new(), |d| d.display().to_string())
            );
            return ExitCode::from(2);
        }
    }
    if let Err(e) = mission::prepare_out_dir(&out, cmd.force) {
        return bad_input(&e);
    }
    let interrupt = match interrupt_flag() {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: cannot install the Ctrl-C / SIGTERM handler: {e}");
            return ExitCode::from(2);
        }
    };
    let opts = RunOptions {
        out: Some(out.clone()),
        trace: !cmd.no_trace,
        // A live line, redrawn in place: only for a person at a terminal.
        progress: !cmd.quiet && !cmd.json && std::io::IsTerminal::is_terminal(&std::io::stderr()),
        llm_url_from_env: true,
        interrupt: Some(interrupt),
    };
    if config.policy == PolicyChoice::Llm && !cmd.quiet {
        eprintln!("{}", llm_line(&config));
    }
    let m = match mission::Mission::prepare(config, opts) {
        Ok(m) => m,
        Err(e) => return bad_input(&e),
    };
    if !cmd.quiet && !cmd.json {
        eprintln!("running {} -> {}", m.config.tree.display(), out.display());
    }
    let outcome = m.run();
    let s = &outcome.summary;
    // Everything is written before stdout is: `canopy run | head` ends
    // the program at its first write to the closed pipe (SIGPIPE, quietly),
    // so nothing may be left to do after it.
    let snapshot = cmd.snapshot.as_ref().map(|p| {
        let size = super::picture::DEFAULT_SIZE;
        super::picture::snapshot_to(&out, canopy_viz::Moment::End, p, size).map(|()| p)
    });
    if cmd.json {
        match serde_json::to_string_pretty(s) {
            Ok(j) => println!("{j}"),
            Err(e) => {
                eprintln!("error: cannot serialise the summary: {e}");
                return ExitCode::from(1);
            }
        }
    } else {
        anstream::print!("{}", super::color::statuses(&s.render()));
        println!("  files in {}", out.display());
    }
    match snapshot {
        Some(Err(e)) => {
            eprintln!("error: --snapshot: {e}");
            return ExitCode::from(2);
        }
        Some(Ok(p)) if !cmd.quiet && !cmd.json => println!("  snapshot   {}", p.display()),
        _ => {}
    }
    if let Some(e) = &outcome.summary_error {
        eprintln!("error: cannot write the run summary: {e}");
        return ExitCode::from(if outcome.interrupted { 130 } else { 1 });
    }
    if outcome.interrupted {
        ExitCode::from(130)
    } else if s.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// A flag set by the first SIGINT or SIGTERM; a second one exits at once
/// with 130.
fn interrupt_flag() -> std::io::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use signal_hook::flag;
    let f = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        flag::register_conditional_shutdown(sig, 130, std::sync::Arc::clone(&f))?;
        flag::register(sig, std::sync::Arc::clone(&f))?;
    }
    Ok(f)
}

fn llm_line(c: &MissionConfig) -> String {
    let has_url = c.llm_url.is_some()
        || std::env::var(canopy_nodes::llm::config::ENV_URL).is_ok_and(|v| !v.trim().is_empty());
    if has_url {
        "policy llm: decisions from the model, validated; faults fall back to the rule policy"
            .into()
    } else {
        "policy llm: no LLM endpoint configured (--llm-url or CANOPY_LLM_URL); the mission runs on the rule policy fallback".into()
    }
}

pub(crate) fn bad_input(e: &MissionError) -> ExitCode {
    super::color::eprint_diags(&format!("{}\n", e.report()));
    ExitCode::from(2)
}

/// `--seed N`: a whole number from 0 to 2^64 - 1. Said plainly (clap's own
/// message for `-1` suggested `-- -1`, which does not work for an option).
pub(crate) fn parse_seed(s: &str) -> Result<u64, String> {
    s.trim().parse::<u64>().map_err(|_| {
        format!(
            "the seed is a whole number from 0 to {}, got `{s}`",
            u64::MAX
        )
    })
}
