//! `canopy test TREE --scenario FILE.yaml`: tick a tree with chosen leaves
//! replaced by scripted outcomes, record the trace, and check the
//! scenario's expectations (format: `docs/scenarios.md`).
//!
//! Exit codes: 0 every expectation holds, 1 one fails, 2 bad input (the
//! scenario or the tree; located diagnostics on stderr).
//!
//! Unsubstituted leaves run for real against the environment that
//! [`environment`] returns: the one place to wire a different registry or
//! environment.

use canopy_nodes::env::{Env, Owner};
use canopy_runtime::scenario::{self, RunSetup, Scenario};
use canopy_runtime::trace::writer::{JsonlWriter, TickView, TraceSink};
use canopy_runtime::trace::{EndRecord, Header};
use canopy_runtime::{Registry, Step};
use canopy_sim::Sim;
use clap::Args;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Tick a tree against a scenario of scripted leaf outcomes and check expectations.
#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  canopy test trees/shopping_mission.yaml --scenario tests/scenarios/shopping-mission.yaml\n\nThe blackboard starts as `canopy run` seeds it (policy, order_text), then the\nscenario's `blackboard:` entries. Format: docs/scenarios.md.\nExit codes: 0 every expectation holds, 1 one fails, 2 bad input."
)]
pub struct Cmd {
    /// The tree file.
    pub tree: PathBuf,
    /// The scenario file (YAML).
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,
    /// Where to write the tick trace [default: a file in the temp directory,
    /// printed at the end].
    #[arg(long, value_name = "OUT")]
    pub trace: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The environment the real (unsubstituted) leaves act on.
pub type TestEnv = Env<Sim>;

/// Moves the environment on by one tick period.
pub type StepFn = Box<dyn FnMut(&mut TestEnv, &Step)>;

/// What a scenario run needs from the embedding program.
pub struct Wiring {
    pub registry: Registry<TestEnv>,
    pub env: TestEnv,
    /// Moves the environment on by one tick period (steps the simulator).
    pub step: StepFn,
}

/// The registry and environment for `canopy test`: canopy's leaf library
/// over the built-in simulator in the default world, seeded by the scenario.
pub fn environment(seed: u64) -> Result<Wiring, String> {
    let world = canopy_sim::builtin_world().map_err(|d| canopy_diag::render_all(&d))?;
    let sim = Sim::from_world(world, seed);
    let (env, owner) = Env::with_owner(sim);
    Ok(Wiring {
        registry: canopy_nodes::registry::registry::<Sim>(),
        env,
        step: Box::new(move |env, step| step_sim(env, &owner, step)),
    })
}

/// Steps the simulator at its physics rate up to the next tick's time on
/// the tree clock, so the two clocks never drift apart (a period that is no
/// multiple of the physics step, as at 30 Hz or 7 Hz, once lost 10% per
/// tick and made sensor data look stale).
fn step_sim(env: &mut TestEnv, owner: &Owner, step: &Step) {
    let sim = env.robot_mut(owner);
    let dt = sim.physics_dt();
    let next = step.now + step.period;
    if !(dt > 0.0 && dt.is_finite()) {
        sim.step();
        return;
    }
    // Bounded: at most one period's worth of steps (plus rounding).
    let most = (step.period / dt).ceil() as u64 + 1;
    for _ in 0..most {
        if sim.time() + dt * 0.5 > next {
            break;
        }
        sim.step();
    }
}

/// A trace file created when the header comes, so a scenario or tree that
/// fails to load leaves no empty trace behind.
struct TraceFile {
    path: PathBuf,
    out: Option<JsonlWriter<BufWriter<File>>>,
}

impl TraceFile {
    fn writer(&mut self) -> std::io::Result<&mut JsonlWriter<BufWriter<File>>> {
        match &mut self.out {
            Some(w) => Ok(w),
            None => Err(std::io::Error::other("trace written before its header")),
        }
    }
}

impl TraceSink for TraceFile {
    fn header(&mut self, header: &Header) -> std::io::Result<()> {
        let f = File::create(&self.path)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", self.path.display())))?;
        self.out
            .insert(JsonlWriter::new(BufWriter::new(f)))
            .header(header)
    }

    fn tick(&mut self, tick: &TickView<'_>) -> std::io::Result<()> {
        self.writer()?.tick(tick)
    }

    fn end(&mut self, end: &EndRecord) -> std::io::Result<()> {
        self.writer()?.end(end)
    }
}

fn default_trace_path(scenario: &Path) -> PathBuf {
    let stem = scenario
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".into());
    std::env::temp_dir().join(format!("canopy-test-{}-{stem}.jsonl", std::process::id()))
}

pub fn run(cmd: Cmd) -> ExitCode {
    let scn = match Scenario::load(&cmd.scenario) {
        Ok(s) => s,
        Err(d) => {
            eprint!("{}", canopy_diag::render_all(&d));
            return ExitCode::from(2);
        }
    };
    let wiring = match environment(scn.seed) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("error: cannot set up the test environment: {e}");
            return ExitCode::from(2);
        }
    };
    let trace_path = cmd
        .trace
        .clone()
        .unwrap_or_else(|| default_trace_path(&cmd.scenario));
    let sink: Box<dyn TraceSink> = Box::new(TraceFile {
        path: trace_path.clone(),
        out: None,
    });
    let Wiring {
        registry,
        mut env,
        step,
    } = wiring;
    let setup = RunSetup {
        tree_file: &cmd.tree,
        registry,
        trace: Some(sink),
        config: serde_json::json!({ "command": "test" }),
        // What `canopy run` writes before the first tick (its default order
        // and policy), so a literal the run would override shows up here.
        initial_blackboard: crate::mission::initial_entries(
            &crate::mission::MissionConfig::default(),
        ),
    };
    let report = match scenario::run(&scn, setup, &mut env, step) {
        Ok(r) => r,
        Err(d) => {
            eprint!("{}", canopy_diag::render_all(&d));
            return ExitCode::from(2);
        }
    };
    if cmd.json {
        let mut v = serde_json::to_value(&report).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            // `status` is the verdict (the exit code's answer), as in every
            // `--json` output; the root's own status is `tree_status`.
            if let Some(tree) = o.remove("status") {
                o.insert("tree_status".into(), tree);
            }
            o.insert("status".into(), crate::status::of(report.passed()).into());
            o.insert("passed".into(), report.passed().into());
            o.insert("trace".into(), trace_path.display().to_string().into());
        }
        match serde_json::to_string_pretty(&v) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    } else {
        print!("{}", report.render());
        println!("trace: {}", trace_path.display());
    }
    if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
