//! `canopy trace`: read tick traces (show, transitions, stats, bb, diff).
//!
//! Exit codes: 0 success (for `diff`: identical), 1 (`diff` only) the
//! traces differ, 2 bad input: an unreadable, corrupt or truncated-beyond-use
//! trace, or a question the trace cannot answer (unknown node or key, tick
//! out of range). A last line cut mid-way (a run killed while writing) is
//! reported on stderr and the complete lines before it are used.

use canopy_runtime::trace::analyze::{self, Moment, NodeState, Window};
use canopy_runtime::trace::reader::{TraceError, TraceReader};
use clap::{Args, Subcommand, ValueEnum};
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const AFTER_HELP: &str = "\
Examples:
  canopy trace show runs/last/trace.jsonl                      # the last tick
  canopy trace show runs/last/trace.jsonl --time 112.35
  canopy trace show runs/last/trace.jsonl --status failure     # every failure, with reasons
  canopy trace transitions runs/last/trace.jsonl --node approach/tag_approach
  canopy trace bb runs/last/trace.jsonl next_action --from 30 --to 90
  canopy trace stats runs/last/trace.jsonl --from-tick 100 --to-tick 400
  canopy trace diff a/trace.jsonl b/trace.jsonl

Node paths: a node is named by its path, `tree > named ancestor[i] > ... > node`
(a `name:` or, for a subtree, the tree it runs; `keyword[i]` for unnamed nodes).
--node takes the full path, a unique suffix, the named ancestors only
(`approach/tag_approach`; `/` and `>` both separate), or a unique substring.

Exit codes: 0 ok (diff: identical), 1 diff: the traces differ,
            2 bad input (unreadable or corrupt trace, unknown node or key, tick out of range).";

/// Read tick traces: show, transitions, stats, bb, diff.
#[derive(Args, Debug)]
#[command(after_help = AFTER_HELP)]
pub struct Cmd {
    #[command(subcommand)]
    pub action: Action,
}

/// The ticks a command looks at (bounds inclusive, all given must hold).
#[derive(Args, Debug, Clone, Default)]
pub struct WindowArgs {
    /// Only ticks at or after this time, seconds.
    #[arg(long, value_name = "SECONDS")]
    pub from: Option<f64>,
    /// Only ticks at or before this time, seconds.
    #[arg(long, value_name = "SECONDS")]
    pub to: Option<f64>,
    /// Only ticks numbered at least this.
    #[arg(long, value_name = "TICK")]
    pub from_tick: Option<u64>,
    /// Only ticks numbered at most this.
    #[arg(long, value_name = "TICK")]
    pub to_tick: Option<u64>,
}

impl WindowArgs {
    fn window(&self) -> Result<Window, Bad> {
        for (name, v) in [("--from", self.from), ("--to", self.to)] {
            if let Some(v) = v {
                if !v.is_finite() {
                    return Err(Bad(format!("{name} {v} is not a number of seconds")));
                }
            }
        }
        if let (Some(a), Some(b)) = (self.from, self.to) {
            if a > b {
                return Err(Bad(format!("--from {a} is after --to {b}")));
            }
        }
        if let (Some(a), Some(b)) = (self.from_tick, self.to_tick) {
            if a > b {
                return Err(Bad(format!("--from-tick {a} is after --to-tick {b}")));
            }
        }
        Ok(Window {
            from_t: self.from,
            to_t: self.to,
            from_tick: self.from_tick,
            to_tick: self.to_tick,
        })
    }
}

/// A node status, as every `--json` output writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum StatusArg {
    Success,
    Failure,
    Running,
    Halted,
}

impl From<StatusArg> for NodeState {
    fn from(s: StatusArg) -> Self {
        match s {
            StatusArg::Success => NodeState::Success,
            StatusArg::Failure => NodeState::Failure,
            StatusArg::Running => NodeState::Running,
            StatusArg::Halted => NodeState::Halted,
        }
    }
}

#[derive(Subcommand, Debug)]
pub enum Action {
    /// Print the tree with each node's status at a tick or time (default:
    /// the last tick), the reasons of the leaves that failed then, and the
    /// blackboard as of then. With --status, list every node reaching that
    /// status in a window instead.
    #[command(
        after_help = "Examples:\n  canopy trace show trace.jsonl\n  canopy trace show trace.jsonl --tick 240\n  canopy trace show trace.jsonl --status failure --from 30 --to 60\n\nExit codes: 0 ok, 2 bad input."
    )]
    Show {
        /// The trace file (JSON Lines, a run's trace.jsonl).
        trace: PathBuf,
        /// The tick number.
        #[arg(long, conflicts_with = "time")]
        tick: Option<u64>,
        /// A time in seconds: the last tick at or before it (past the end:
        /// the last tick).
        #[arg(long, value_name = "SECONDS")]
        time: Option<f64>,
        /// List every node that returned this status (or was halted) in the
        /// window, with failure reasons, instead of one tick's tree.
        #[arg(long, conflicts_with_all = ["tick", "time"])]
        status: Option<StatusArg>,
        /// With --status failure: also list the composites a failure
        /// propagated through (by default only where each failure started).
        #[arg(long, requires = "status")]
        all_nodes: bool,
        #[command(flatten)]
        window: WindowArgs,
        /// Print JSON on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
    /// List every activation and status change of one node (also repeated
    /// activations that end with the same status), with tick, time and
    /// failure reasons.
    #[command(
        after_help = "Examples:\n  canopy trace transitions trace.jsonl --node approach/tag_approach\n  canopy trace transitions trace.jsonl --node enter_store --status failure\n\nExit codes: 0 ok, 2 bad input (unknown or ambiguous node)."
    )]
    Transitions {
        /// The trace file (JSON Lines).
        trace: PathBuf,
        /// Node path: exact, a unique suffix, named ancestors only
        /// (`approach/tag_approach`), or a unique substring.
        #[arg(long, value_name = "PATH")]
        node: String,
        /// Only the steps that end in this status.
        #[arg(long)]
        status: Option<StatusArg>,
        #[command(flatten)]
        window: WindowArgs,
        /// Print JSON on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Per-node counts: ticks visited, successes, failures, running, time
    /// Running, halts (over the whole trace or a window).
    #[command(
        after_help = "Examples:\n  canopy trace stats trace.jsonl\n  canopy trace stats trace.jsonl --from 60 --to 120 --json\n\nExit codes: 0 ok, 2 bad input."
    )]
    Stats {
        /// The trace file (JSON Lines).
        trace: PathBuf,
        #[command(flatten)]
        window: WindowArgs,
        /// Print JSON on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
    /// One blackboard key's history: every write, its value, and the leaves
    /// that write the key and ran in that tick.
    #[command(
        after_help = "Examples:\n  canopy trace bb trace.jsonl next_action\n  canopy trace bb trace.jsonl order --json\n\nExit codes: 0 ok, 2 bad input (a key the trace never mentions)."
    )]
    Bb {
        /// The trace file (JSON Lines).
        trace: PathBuf,
        /// The blackboard key.
        key: String,
        #[command(flatten)]
        window: WindowArgs,
        /// Print JSON on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Report the first tick where two traces behave differently (by node
    /// path), then the header fields that differ. Exit 0 if identical, 1 if
    /// they differ.
    #[command(
        after_help = "Examples:\n  canopy trace diff seed1/trace.jsonl seed2/trace.jsonl\n\nExit codes: 0 identical, 1 the traces differ, 2 bad input."
    )]
    Diff {
        /// The first trace (A).
        a: PathBuf,
        /// The second trace (B).
        b: PathBuf,
        /// Print JSON on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// A failure that ends the command with exit code 2.
struct Bad(String);

impl<E: std::fmt::Display> From<E> for Bad {
    fn from(e: E) -> Self {
        Bad(e.to_string())
    }
}

pub fn run(cmd: Cmd) -> ExitCode {
    match run_inner(cmd) {
        Ok(code) => code,
        Err(Bad(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}

fn open(path: &Path) -> Result<TraceReader<BufReader<File>>, TraceError> {
    Ok(TraceReader::open(path)?.allow_truncated_tail(true))
}

/// Says on stderr that a cut last line was left out.
fn warn_truncated<R: std::io::BufRead>(r: &TraceReader<R>) {
    if let Some(t) = r.truncation() {
        eprintln!(
            "warning: {t}\nwarning: {}: using the {} complete tick(s) before it",
            r.file().display(),
            r.ticks_read()
        );
    }
}

fn print_json<T: serde::Serialize>(v: &T) -> Result<(), Bad> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

fn reason_suffix(r: &Option<String>) -> String {
    r.as_deref()
        .map(|r| format!("  because: {r}"))
        .unwrap_or_default()
}

fn run_inner(cmd: Cmd) -> Result<ExitCode, Bad> {
    match cmd.action {
        Action::Show {
            trace,
            status: Some(status),
            all_nodes,
            window,
            json,
            ..
        } => show_events(&trace, status, all_nodes, &window, json),
        Action::Show {
            trace,
            tick,
            time,
            json,
            ..
        } => show_snapshot(&trace, tick, time, json),
        Action::Transitions {
            trace,
            node,
            status,
            window,
            json,
        } => transitions(&trace, &node, status, &window, json),
        Action::Stats {
            trace,
            window,
            json,
        } => stats(&trace, &window, json),
        Action::Bb {
            trace,
            key,
            window,
            json,
        } => bb(&trace, &key, &window, json),
        Action::Diff { a, b, json } => diff(&a, &b, json),
    }
}

fn show_events(
    trace: &Path,
    status: StatusArg,
    all_nodes: bool,
    window: &WindowArgs,
    json: bool,
) -> Result<ExitCode, Bad> {
    let w = window.window()?;
    let mut r = open(trace)?;
    let evs = analyze::events(&mut r, status.into(), w, !all_nodes);
    warn_truncated(&r);
    let evs = evs?;
    if json {
        print_json(&serde_json::json!({ "status": NodeState::from(status), "events": evs }))?;
    } else {
        if evs.is_empty() {
            let word = NodeState::from(status).word();
            if status == StatusArg::Failure && !all_nodes {
                // Conditions answering "no" are routine: say
                // where they went rather than "nothing".
                anstream::println!(
                    "no failure started in this window (conditions that answered no without a reason are left out: --all-nodes lists them)"
                );
            } else {
                anstream::println!("no node {word} in this window");
            }
        }
        for e in &evs {
            anstream::println!(
                "tick {:>6}  t = {:>9.3} s  {} {}{}",
                e.tick,
                e.t,
                super::color::statuses(&format!("{:<8}", e.status.word())),
                e.path,
                reason_suffix(&e.reason)
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn show_snapshot(
    trace: &Path,
    tick: Option<u64>,
    time: Option<f64>,
    json: bool,
) -> Result<ExitCode, Bad> {
    let moment = match (tick, time) {
        (Some(n), _) => Moment::Tick(n),
        (None, Some(t)) if t.is_finite() => Moment::Time(t),
        (None, Some(t)) => {
            return Err(Bad(format!(
                "--time must be a finite number of seconds, got {t}"
            )))
        }
        (None, None) => Moment::Last,
    };
    let mut r = open(trace)?;
    let snap = analyze::snapshot(&mut r, moment);
    warn_truncated(&r);
    let snap = snap?;
    if snap.past_end {
        eprintln!(
            "note: {moment} is past the end of the trace; showing its last tick ({} at {:.3} s)",
            snap.tick, snap.t
        );
    }
    if json {
        let nodes: Vec<serde_json::Value> = r
            .header()
            .nodes
            .iter()
            .zip(&snap.nodes)
            .map(|(n, v)| {
                let mut o = serde_json::json!({ "id": n.id, "path": n.path });
                if let (Some(o), serde_json::Value::Object(v)) =
                    (o.as_object_mut(), serde_json::to_value(v)?)
                {
                    o.extend(v);
                    if let Some(why) = snap.reasons.get(&n.id) {
                        o.insert("reason".into(), why.clone().into());
                    }
                }
                Ok(o)
            })
            .collect::<Result<_, serde_json::Error>>()?;
        print_json(&serde_json::json!({
            "tick": snap.tick, "t": snap.t, "past_end": snap.past_end,
            "nodes": nodes, "bb": snap.bb, "robot": snap.robot,
        }))?;
    } else {
        anstream::print!(
            "{}",
            super::color::statuses(&analyze::render_snapshot(r.header(), &snap))
        );
        if let Some(robot) = &snap.robot {
            let nodes = &r.header().nodes;
            anstream::print!("{}", crate::mission::robot_trace::render(robot, nodes));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn transitions(
    trace: &Path,
    node: &str,
    status: Option<StatusArg>,
    window: &WindowArgs,
    json: bool,
) -> Result<ExitCode, Bad> {
    let w = window.window()?;
    let mut r = open(trace)?;
    let id = analyze::resolve_node(r.header(), node)
        .map_err(|e| Bad(format!("{}: {e}", trace.display())))?;
    let path = r.header().nodes[id as usize].path.clone();
    let ts = analyze::transitions(&mut r, id, w, status.map(Into::into));
    warn_truncated(&r);
    let ts = ts?;
    if json {
        print_json(&serde_json::json!({ "node": path, "id": id, "transitions": ts }))?;
    } else {
        anstream::println!("{path}");
        if ts.is_empty() {
            anstream::println!("  no activation in this window");
        }
        for t in &ts {
            anstream::println!(
                "  tick {:>6}  t = {:>9.3} s  {} -> {}{}",
                t.tick,
                t.t,
                super::color::statuses(&format!(
                    "{:>8}",
                    t.from.map(|s| s.word()).unwrap_or("(start)")
                )),
                super::color::statuses(t.to.word()),
                reason_suffix(&t.reason)
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn stats(trace: &Path, window: &WindowArgs, json: bool) -> Result<ExitCode, Bad> {
    let w = window.window()?;
    let mut r = open(trace)?;
    let s = analyze::stats(&mut r, w);
    warn_truncated(&r);
    let s = s?;
    if json {
        print_json(&s)?;
    } else {
        anstream::print!(
            "{}",
            super::color::statuses(&analyze::render_stats(r.header(), &s))
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn bb(trace: &Path, key: &str, window: &WindowArgs, json: bool) -> Result<ExitCode, Bad> {
    let w = window.window()?;
    let mut r = open(trace)?;
    let known = analyze::bb_keys(r.header());
    let hist = analyze::bb_history(&mut r, key, w);
    warn_truncated(&r);
    let hist = hist?;
    if hist.is_empty() && !known.iter().any(|k| k == key) && w == Window::all() {
        let mut msg = format!(
            "{}: no blackboard key `{key}` is written in this trace",
            trace.display()
        );
        let sugg = canopy_diag::did_you_mean(key, known.iter());
        msg.push_str(&canopy_diag::did_you_mean_clause(sugg.as_slice()));
        if !known.is_empty() {
            msg.push_str(&format!("\nkeys the leaves write: {}", known.join(", ")));
        }
        return Err(Bad(msg));
    }
    if json {
        print_json(&serde_json::json!({ "key": key, "writes": hist }))?;
    } else {
        anstream::println!("{key}");
        if hist.is_empty() {
            anstream::println!("  not written in this window");
        }
        for h in &hist {
            let by = if h.writers.is_empty() {
                "(set by the program)".to_string()
            } else {
                format!("by {}", h.writers.join(", "))
            };
            anstream::println!(
                "  tick {:>6}  t = {:>9.3} s  = {}  {by}",
                h.tick,
                h.t,
                h.value
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn diff(a: &Path, b: &Path, json: bool) -> Result<ExitCode, Bad> {
    let mut ra = open(a)?;
    let mut rb = open(b)?;
    let d = analyze::diff(&mut ra, &mut rb);
    warn_truncated(&ra);
    warn_truncated(&rb);
    let d = d?;
    if json {
        let mut v = serde_json::to_value(&d)?;
        if let Some(o) = v.as_object_mut() {
            o.insert("status".into(), crate::status::of(d.identical).into());
        }
        print_json(&v)?;
    } else {
        anstream::print!(
            "{}",
            super::color::statuses(&analyze::render_diff(
                &d,
                &a.display().to_string(),
                &b.display().to_string()
            ))
        );
    }
    Ok(if d.identical {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
