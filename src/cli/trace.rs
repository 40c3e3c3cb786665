//! `canopy trace`: read tick traces (show, transitions, stats, diff).
//!
//! Exit codes: 0 success (for `diff`: identical), 1 (`diff` only) the
//! traces differ, 2 bad input: an unreadable, corrupt or truncated-beyond-use
//! trace, or a question the trace cannot answer (unknown node, tick out of
//! range). A last line cut mid-way (a run killed while writing) is reported
//! on stderr and the complete lines before it are used.

use canopy_runtime::trace::analyze::{self, Moment};
use canopy_runtime::trace::reader::{TraceError, TraceReader};
use clap::{Args, Subcommand};
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Read tick traces: show, transitions, stats, diff.
#[derive(Args, Debug)]
pub struct Cmd {
    #[command(subcommand)]
    pub action: Action,
}

#[derive(Subcommand, Debug)]
pub enum Action {
    /// Print the tree with each node's status at a tick or time, and the
    /// blackboard as of then.
    Show {
        /// The trace file (JSON Lines).
        trace: PathBuf,
        /// The tick number.
        #[arg(long, conflicts_with = "time", required_unless_present = "time")]
        tick: Option<u64>,
        /// A time in seconds: the last tick at or before it.
        #[arg(long)]
        time: Option<f64>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// List a node's status changes with tick and time.
    Transitions {
        trace: PathBuf,
        /// Node path: exact, or a unique suffix or substring
        /// (e.g. `sequence[2] > subtree`).
        #[arg(long)]
        node: String,
        #[arg(long)]
        json: bool,
    },
    /// Per-node counts: ticks visited, successes, failures, running, time
    /// Running, halts.
    Stats {
        trace: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Report the first tick where two traces diverge (and header
    /// differences). Exit 0 if identical, 1 if they differ.
    Diff {
        a: PathBuf,
        b: PathBuf,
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

fn run_inner(cmd: Cmd) -> Result<ExitCode, Bad> {
    match cmd.action {
        Action::Show {
            trace,
            tick,
            time,
            json,
        } => {
            let moment = match (tick, time) {
                (Some(n), _) => Moment::Tick(n),
                (None, Some(t)) if t.is_finite() => Moment::Time(t),
                (None, Some(t)) => return Err(Bad(format!("--time {t} is not a number"))),
                (None, None) => return Err(Bad("give --tick N or --time T".into())),
            };
            let mut r = open(&trace)?;
            let snap = analyze::snapshot(&mut r, moment);
            warn_truncated(&r);
            let snap = snap?;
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
                        }
                        Ok(o)
                    })
                    .collect::<Result<_, serde_json::Error>>()?;
                let mut out = serde_json::json!({
                    "tick": snap.tick, "t": snap.t, "nodes": nodes, "bb": snap.bb,
                });
                if let (Some(o), Some(robot)) = (out.as_object_mut(), &snap.robot) {
                    o.insert("robot".into(), robot.clone());
                }
                print_json(&out)?;
            } else {
                print!("{}", analyze::render_snapshot(r.header(), &snap));
                if let Some(robot) = &snap.robot {
                    let nodes = &r.header().nodes;
                    print!("{}", crate::mission::robot_trace::render(robot, nodes));
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Action::Transitions { trace, node, json } => {
            let mut r = open(&trace)?;
            let id = analyze::resolve_node(r.header(), &node)
                .map_err(|e| Bad(format!("{}: {e}", trace.display())))?;
            let path = r.header().nodes[id as usize].path.clone();
            let ts = analyze::transitions(&mut r, id);
            warn_truncated(&r);
            let ts = ts?;
            if json {
                print_json(&serde_json::json!({ "node": path, "id": id, "transitions": ts }))?;
            } else {
                println!("{path}");
                if ts.is_empty() {
                    println!("  never visited");
                }
                for t in &ts {
                    println!(
                        "  tick {:>6}  t = {:>9.3} s  {:>8} -> {}",
                        t.tick,
                        t.t,
                        t.from.map(|s| s.word()).unwrap_or("(start)"),
                        t.to.word()
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Action::Stats { trace, json } => {
            let mut r = open(&trace)?;
            let s = analyze::stats(&mut r);
            warn_truncated(&r);
            let s = s?;
            if json {
                print_json(&s)?;
            } else {
                print!("{}", analyze::render_stats(r.header(), &s));
            }
            Ok(ExitCode::SUCCESS)
        }
        Action::Diff { a, b, json } => {
            let mut ra = open(&a)?;
            let mut rb = open(&b)?;
            let d = analyze::diff(&mut ra, &mut rb);
            warn_truncated(&ra);
            warn_truncated(&rb);
            let d = d?;
            if json {
                print_json(&d)?;
            } else {
                print!(
                    "{}",
                    analyze::render_diff(&d, &a.display().to_string(), &b.display().to_string())
                );
            }
            Ok(if d.identical {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
    }
}
