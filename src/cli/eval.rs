//! `canopy eval`: run a sweep of missions in parallel and report.
//!
//! Exit codes: 0 the sweep (or shard) finished, 1 it was stopped before the
//! end (Ctrl-C; finished episodes are kept, rerun to resume), 2 bad input.

use crate::eval::{self, Progress, Record, Shard, Sweep};
use crate::mission::{self, PolicyChoice};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

const AFTER_HELP: &str = "\
Examples:
  canopy eval --worlds gen:2x2..6x6 --seeds 40 --out evals/gen
  canopy eval --worlds default --seeds 20 --faults none --faults pose_noise=10 \\
      --faults detection_miss=0.6 --out evals/faults
  canopy eval --worlds 'worlds/*.yaml' --policy rule --policy llm --out evals/pair
  canopy eval --seeds 10 --policy llm --llm-url http://127.0.0.1:8080/v1 \
      --llm-model gemma-3-270m --out evals/llm      # LLM figures (docs/eval.md)
  canopy eval --worlds gen:10x10 --seeds 100 --shard $SLURM_ARRAY_TASK_ID/8 --out evals/s$SLURM_ARRAY_TASK_ID
  canopy eval merge --out evals/all evals/s0 evals/s1 ...

Files in --out: sweep.json (the sweep), episodes.jsonl (one line per finished
episode, appended as they finish), report.json, worlds/ (generated malls),
plots/ (success.png, sim_time.png, and BASELINE_vs_OTHER.png when --policy
is repeated: the first policy against each other on the same episodes).
Rerunning with the same flags and --out resumes: finished episodes are kept.
Reproduce an episode: canopy run --world <world_file> --seed <seed> (see episodes.jsonl).

Exit codes: 0 finished, 1 stopped early (Ctrl-C; rerun to resume), 2 bad input.";

/// Run many missions (worlds x orders x faults x seeds x policies) and report.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, after_help = AFTER_HELP)]
pub struct Cmd {
    #[command(subcommand)]
    pub action: Option<Action>,
    #[command(flatten)]
    pub sweep: SweepArgs,
}

#[derive(Subcommand, Debug)]
pub enum Action {
    /// Join the directories of shards (or partial runs) of one sweep.
    Merge(MergeArgs),
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Where the merged sweep.json, episodes.jsonl and report.json go.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The shards' --out directories.
    #[arg(required = true, value_name = "DIR")]
    pub inputs: Vec<PathBuf>,
    /// Print the report as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Worlds: comma-separated `default`, FILE, GLOB, `gen:RxC`, `gen:RxC..RxC`.
    #[arg(long, value_name = "SPEC", default_value = "default")]
    pub worlds: String,
    /// Seeds: N (1 to N) or A..B. A generated mall is generated with the seed.
    #[arg(long, value_name = "N|A..B", default_value = "10")]
    pub seeds: String,
    /// An order: `default`, `@FILE` (one per line) or the text (repeatable).
    #[arg(long, value_name = "SPEC")]
    pub orders: Vec<String>,
    /// A fault setting: `none` or NAME=VALUE[,NAME=VALUE] (repeatable).
    #[arg(long, value_name = "SPEC")]
    pub faults: Vec<String>,
    /// Policy (repeat for a paired comparison on the same episodes).
    #[arg(long, value_enum)]
    pub policy: Vec<PolicyChoice>,
    /// Mission tree [default: trees/shopping_mission.yaml].
    #[arg(long, value_name = "FILE")]
    pub tree: Option<PathBuf>,
    /// Episodes run at once [default: the number of CPUs; 1 when a policy is
    /// llm: while a request is in flight simulated time follows wall time,
    /// so episodes queueing at one model server would wait for each other].
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Output directory (rerun with the same one to resume).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run only the episodes whose index is I mod N (I from 0).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Bound on each episode's simulated time, seconds.
    #[arg(long, value_name = "S", default_value_t = mission::config::DEFAULT_MAX_TIME)]
    pub max_time: f64,
    /// Override a node parameter in every episode, PATH.PARAM=VALUE
    /// (repeatable; as `canopy run --set`), e.g. `--set
    /// wait_next_action/timeout.seconds=300` for a slow local model.
    #[arg(long = "set", value_name = "PATH.PARAM=VALUE")]
    pub set: Vec<String>,
    /// OpenAI-compatible base URL (else CANOPY_LLM_URL), for --policy llm.
    #[arg(long, value_name = "URL")]
    pub llm_url: Option<String>,
    /// Model name (else CANOPY_LLM_MODEL), for --policy llm.
    #[arg(long, value_name = "NAME")]
    pub llm_model: Option<String>,
    /// Print the report as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

fn bad(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {}", e.to_string().trim_end());
    ExitCode::from(2)
}

/// The sweep the flags describe.
pub fn sweep_of(a: &SweepArgs) -> Result<(Sweep, Shard), eval::EvalError> {
    let worlds = eval::spec::parse_worlds(&a.worlds)?;
    let seeds = eval::spec::parse_seeds(&a.seeds)?;
    let orders = eval::spec::parse_orders(&a.orders)?;
    let faults = eval::spec::parse_faults(&a.faults)?;
    let mut policies: Vec<PolicyChoice> = Vec::new();
    for p in &a.policy {
        if policies.contains(p) {
            return Err(eval::SpecError {
                flag: "--policy",
                value: p.label().into(),
                message: "named twice".into(),
            }
            .into());
        }
        policies.push(*p);
    }
    if policies.is_empty() {
        policies.push(PolicyChoice::Rule);
    }
    let shard = match &a.shard {
        None => Shard::ALL,
        Some(s) => Shard::parse(s)?,
    };
    Ok((
        Sweep {
            tree: a
                .tree
                .clone()
                .unwrap_or_else(mission::config::default_tree_path),
            worlds,
            seeds,
            orders,
            faults,
            policies,
            max_time: a.max_time,
            llm_url: a.llm_url.clone(),
            llm_model: a.llm_model.clone(),
            set: a.set.clone(),
        },
        shard,
    ))
}

/// The progress bar (indicatif), shown only on a terminal.
struct Bar {
    bar: ProgressBar,
    failed: AtomicUsize,
}

impl Progress for Bar {
    fn start(&self, total: usize, done: usize) {
        self.bar.set_length(total as u64);
        self.bar.set_position(done as u64);
        self.bar.reset_eta();
    }
    fn finished(&self, r: &Record) {
        if !r.success {
            let f = self.failed.fetch_add(1, Ordering::Relaxed) + 1;
            self.bar.set_message(format!("{f} failed"));
        }
        self.bar.inc(1);
    }
    fn end(&self) {
        self.bar.finish_and_clear();
    }
}

/// Ctrl-C: the first stops new episodes, the second exits at once (the
/// finished episodes are on disk either way).
fn stop_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\nstopping: episodes under way finish, then the report is written (Ctrl-C again to quit now)");
        });
        flag
    })
    .clone()
}

pub fn run(cmd: Cmd) -> ExitCode {
    if let Some(Action::Merge(m)) = cmd.action {
        return merge(m);
    }
    let a = cmd.sweep;
    let Some(out) = a.out.clone() else {
        return bad(
            "--out DIR is required (where episodes.jsonl and report.json go; the same DIR resumes)",
        );
    };
    let (sweep, shard) = match sweep_of(&a) {
        Ok(s) => s,
        Err(e) => return bad(e),
    };
    let jobs = match a.jobs {
        Some(0) => return bad("--jobs `0`: at least one job"),
        Some(j) => j,
        // LLM episodes share one model server: run them one at a time, so
        // that no request waits behind another episode's and counts as the
        // robot's waiting time (sim time follows wall time in flight).
        None if sweep.policies.contains(&PolicyChoice::Llm) => 1,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let stop = stop_flag();
    let show = !a.quiet && !a.json && std::io::stderr().is_terminal();
    let result = if show {
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} episodes  {elapsed_precise} elapsed, ETA {eta_precise}  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        let p = Bar {
            bar,
            failed: AtomicUsize::new(0),
        };
        eval::run(&sweep, shard, &out, jobs, &stop, &p)
    } else {
        eval::run(&sweep, shard, &out, jobs, &stop, &eval::Silent)
    };
    let r = match result {
        Ok(r) => r,
        Err(e) => return bad(e),
    };
    if a.json {
        match serde_json::to_string_pretty(&r.report) {
            Ok(j) => println!("{j}"),
            Err(e) => return bad(e),
        }
    } else {
        if r.resumed > 0 {
            println!("resumed: {} episodes were already done", r.resumed);
        }
        print!("{}", r.report.render());
        println!("report in {}", out.join(eval::REPORT_FILE).display());
        println!("plots in {}", out.join(eval::plots::PLOTS_DIR).display());
    }
    if r.complete {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn merge(m: MergeArgs) -> ExitCode {
    let report = match eval::merge(&m.inputs, &m.out) {
        Ok(r) => r,
        Err(e) => return bad(e),
    };
    if m.json {
        match serde_json::to_string_pretty(&report) {
            Ok(j) => println!("{j}"),
            Err(e) => return bad(e),
        }
    } else {
        print!("{}", report.render());
        println!("report in {}", m.out.join(eval::REPORT_FILE).display());
        println!("plots in {}", m.out.join(eval::plots::PLOTS_DIR).display());
    }
    ExitCode::SUCCESS
}
