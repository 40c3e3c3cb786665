//! `canopy replay TRACE`: re-run the configuration recorded in a trace's
//! header (tree, world, order, policy, seed, faults) and check that the new
//! trace is identical byte for byte.
//!
//! Exit codes: 0 identical, 1 the traces differ (the first divergent tick
//! is printed), 2 bad input (no such trace, a header without a usable
//! configuration, a tree or world that no longer loads).
//!
//! Relative paths in the header (tree, world, map) are those of the
//! directory the run started in: when they do not resolve from here, the
//! replay runs from the nearest directory above the trace where they do
//! (a run directory sits under the project's `runs/`). A tree edited since
//! the recording (its digest differs from the header's `tree_hash`) is
//! said so before the comparison.

use crate::mission::{
    HeaderConfigError, Mission, MissionConfig, MissionError, PolicyChoice, RunOptions,
};
use canopy_runtime::trace::analyze;
use canopy_runtime::trace::reader::{TraceError, TraceReader};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Re-run a trace's recorded configuration and compare.
#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  canopy replay runs/20260101-120000/trace.jsonl\n  canopy replay trace.jsonl --out /tmp/replay --json\n\nExit codes: 0 identical, 1 the traces differ, 2 bad input."
)]
pub struct Cmd {
    /// The trace to replay (a run's trace.jsonl).
    pub trace: PathBuf,
    /// Where the new run writes its files [default: a temporary directory];
    /// must be empty or new.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Empty a non-empty --out directory first (else it is refused).
    #[arg(long)]
    pub force: bool,
    /// The OpenAI-compatible endpoint for a `--policy llm` trace. The
    /// trace header's `llm_url` is never contacted (a trace may come from
    /// anyone), nor CANOPY_LLM_URL: only an endpoint named here.
    #[arg(long, value_name = "URL")]
    pub llm_url: Option<String>,
    /// Print the comparison as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The outcome of a replay.
#[derive(Debug, serde::Serialize)]
pub struct ReplayReport {
    pub identical: bool,
    pub original: String,
    pub replay: String,
    pub ticks_compared: u64,
    /// The tree sources differ from those recorded (`tree_hash`).
    pub tree_edited: bool,
    /// The diff when not identical.
    pub diff: Option<analyze::DiffReport>,
}

/// Why a replay could not run (bad input: exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A trace (the original or the new one) does not read.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// The header's configuration does not rebuild a run.
    #[error("{}: {source}", path.display())]
    Header {
        path: PathBuf,
        source: HeaderConfigError,
    },
    /// The recorded run does not start any more (a tree or world that no
    /// longer loads, ...).
    #[error(transparent)]
    Mission(#[from] MissionError),
    #[error("cd {}: {source}", dir.display())]
    Chdir {
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error("read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl ReplayError {
    /// The error as the CLI prints it (see [`MissionError::report`]).
    pub fn report(&self) -> String {
        match self {
            ReplayError::Mission(m) => m.report(),
            other => format!("error: {}", other.to_string().trim_end()),
        }
    }
}

/// Reads the run configuration from a trace header.
pub fn config_from_trace(path: &Path) -> Result<MissionConfig, ReplayError> {
    let r = TraceReader::open(path)?;
    MissionConfig::from_json(&r.header().config).map_err(|source| ReplayError::Header {
        path: path.to_path_buf(),
        source,
    })
}

/// Where the header's relative paths resolve: the current directory, else
/// the nearest directory above the trace holding the recorded tree.
fn base_dir(trace: &Path, config: &MissionConfig) -> Option<PathBuf> {
    if config.tree.is_absolute() || config.tree.exists() {
        return None;
    }
    let abs = std::fs::canonicalize(trace).ok()?;
    abs.ancestors()
        .skip(1)
        .find(|d| d.join(&config.tree).exists())
        .map(Path::to_path_buf)
}

/// Replays `trace` into `out` and compares the traces.
/// `llm_url` is the only endpoint the replay may contact (the header's is
/// ignored).
pub fn replay(
    trace: &Path,
    out: &Path,
    llm_url: Option<&str>,
) -> Result<ReplayReport, ReplayError> {
    let mut config = config_from_trace(trace)?;
    config.llm_url = llm_url.map(str::to_string);
    // Absolute before any change of directory.
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (trace, out) = (abs(trace), abs(out));
    let (trace, out) = (trace.as_path(), out.as_path());
    if let Some(dir) = base_dir(trace, &config) {
        eprintln!(
            "note: replaying from {} (where the trace's relative paths resolve)",
            dir.display()
        );
        std::env::set_current_dir(&dir).map_err(|source| ReplayError::Chdir {
            dir: dir.clone(),
            source,
        })?;
    }
    let recorded_hash = TraceReader::open(trace)?.header().tree_hash.clone();
    if config.policy == PolicyChoice::Llm {
        eprintln!(
            "note: this run used --policy llm; a model's answers (and the wall-clock pacing \
             while it thinks) need not repeat, so the traces may differ"
        );
    }
    let opts = RunOptions {
        out: Some(out.to_path_buf()),
        trace: true,
        progress: false,
        llm_url_from_env: false,
        interrupt: None,
    };
    let m = Mission::prepare(config, opts)?;
    let tree_edited = match (&recorded_hash, m.tree.tree_hash()) {
        (Some(a), Some(b)) => a != b,
        _ => false,
    };
    if tree_edited {
        eprintln!(
            "note: the tree was edited since this trace was recorded (its files' digest differs \
             from the header's tree_hash); differences may come from the edit"
        );
    }
    m.run();
    let new_trace = out.join("trace.jsonl");
    let (same, lines) = same_bytes(trace, &new_trace)?;
    if same {
        return Ok(ReplayReport {
            identical: true,
            original: trace.display().to_string(),
            replay: new_trace.display().to_string(),
            ticks_compared: lines.saturating_sub(1),
            tree_edited,
            diff: None,
        });
    }
    let mut ra = TraceReader::open(trace)?.allow_truncated_tail(true);
    let mut rb = TraceReader::open(&new_trace)?;
    let d = analyze::diff(&mut ra, &mut rb)?;
    Ok(ReplayReport {
        identical: false,
        original: trace.display().to_string(),
        replay: new_trace.display().to_string(),
        ticks_compared: d.ticks_compared,
        tree_edited,
        diff: Some(d),
    })
}

/// Whether two files hold the same bytes, and the first's line count,
/// read in chunks (a trace of a long run never sits in memory whole).
fn same_bytes(a: &Path, b: &Path) -> Result<(bool, u64), ReplayError> {
    use std::io::Read;
    let failed = |p: &Path| {
        let path = p.to_path_buf();
        move |source| ReplayError::Read { path, source }
    };
    let open = |p: &Path| {
        std::fs::File::open(p)
            .map(|f| std::io::BufReader::with_capacity(1 << 16, f))
            .map_err(failed(p))
    };
    let (mut ra, mut rb) = (open(a)?, open(b)?);
    let (mut ba, mut bb) = (vec![0u8; 1 << 16], vec![0u8; 1 << 16]);
    let mut lines = 0u64;
    loop {
        let n = ra.read(&mut ba).map_err(failed(a))?;
        lines += ba[..n].iter().filter(|&&c| c == b'\n').count() as u64;
        // Fill the same length from b (reads may come back short).
        let mut m = 0;
        while m < n {
            let k = rb.read(&mut bb[m..n]).map_err(failed(b))?;
            if k == 0 {
                break;
            }
            m += k;
        }
        if m != n || ba[..n] != bb[..n] {
            return Ok((false, lines));
        }
        if n == 0 {
            // a ended: the same only if b ends too.
            let k = rb.read(&mut bb[..1]).map_err(failed(b))?;
            return Ok((k == 0, lines));
        }
    }
}

pub fn run(cmd: Cmd) -> ExitCode {
    let tmp;
    let out = match &cmd.out {
        Some(o) => o.clone(),
        None => match tempfile::Builder::new().prefix("canopy-replay-").tempdir() {
            Ok(d) => {
                tmp = d;
                tmp.path().to_path_buf()
            }
            Err(e) => {
                eprintln!("error: cannot create a temporary directory: {e}");
                return ExitCode::from(2);
            }
        },
    };
    if cmd.out.is_some() {
        if let Err(e) = crate::mission::prepare_out_dir(&out, cmd.force) {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    let report = match replay(&cmd.trace, &out, cmd.llm_url.as_deref()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{}", e.report());
            return ExitCode::from(2);
        }
    };
    if cmd.json {
        let mut v = serde_json::to_value(&report).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert("status".into(), crate::status::of(report.identical).into());
        }
        match serde_json::to_string_pretty(&v) {
            Ok(j) => println!("{j}"),
            Err(e) => eprintln!("error: {e}"),
        }
    } else if report.identical {
        anstream::println!(
            "replay {}: {} tick lines, byte for byte ({})",
            super::color::statuses("identical"),
            report.ticks_compared,
            report.original
        );
    } else {
        anstream::println!(
            "replay {} from {}",
            super::color::statuses("DIFFERS"),
            report.original
        );
        if let Some(d) = &report.diff {
            anstream::print!(
                "{}",
                super::color::statuses(&analyze::render_diff(d, &report.original, &report.replay))
            );
            if d.identical {
                // Same records, different bytes (e.g. float formatting).
                println!("  (the records agree; the bytes differ)");
            }
        }
    }
    if report.identical {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
