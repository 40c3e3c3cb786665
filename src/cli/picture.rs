//! `canopy snapshot` and `canopy tree render`: pictures of a run and of a
//! tree (docs/pictures.md). Exit codes: 0 written, 2 bad input (no trace,
//! a tick or time outside the run, a bad size, an unwritable output).

use canopy_viz::{Moment, Run};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Draw one moment of a run: the map with the robot, its paths and the
/// semantic map, the order, the robot's state, and the tree's statuses.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  canopy snapshot runs/20260101-120000            # the end of the run -> RUN_DIR/snapshot.png
  canopy snapshot runs/x --tick 900 -o t900.png
  canopy snapshot runs/x --time 120.5 --size 1920x1080

Reads only the run directory (trace.jsonl, world.yaml, history.jsonl,
summary.json). A killed run's trace works: its complete ticks are used.

Exit codes: 0 written, 2 bad input (no trace, tick or time outside the run,
bad --size, output not writable).")]
pub struct SnapshotCmd {
    /// The run directory (`canopy run --out DIR`).
    pub run_dir: PathBuf,
    /// Draw this tick.
    #[arg(long, conflicts_with_all = ["time", "end"])]
    pub tick: Option<u64>,
    /// Draw the last tick at or before this time, seconds.
    #[arg(long, conflicts_with = "end", allow_negative_numbers = true)]
    pub time: Option<f64>,
    /// Draw the last tick (the default).
    #[arg(long)]
    pub end: bool,
    /// Output PNG [default: RUN_DIR/snapshot.png].
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Picture size in pixels, WxH.
    #[arg(long, default_value = "1600x1000", value_parser = parse_size)]
    pub size: (u32, u32),
}

/// The picture size when none is given.
pub const DEFAULT_SIZE: (u32, u32) = (1600, 1000);

/// Parses `WxH` (each 200..=8000 pixels).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WxH (e.g. 1600x1000)"))?;
    let n = |t: &str| -> Result<u32, String> {
        let v: u32 = t
            .trim()
            .parse()
            .map_err(|_| format!("`{t}` in `{s}` is not a whole number of pixels"))?;
        if (200..=8000).contains(&v) {
            Ok(v)
        } else {
            Err(format!("{v} pixels in `{s}` is outside 200..=8000"))
        }
    };
    Ok((n(w)?, n(h)?))
}

fn bad(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(2)
}

/// Writes `bytes` to `path`, with an error that names the file.
pub fn write_output(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Renders the picture of a run directory at a moment into `out`.
pub fn snapshot_to(dir: &Path, moment: Moment, out: &Path, size: (u32, u32)) -> Result<(), String> {
    let run = Run::load(dir).map_err(|e| e.to_string())?;
    if let Some(cut) = &run.truncated {
        eprintln!("warning: {cut}; drawing the complete ticks before it");
    }
    let k = run.index_of(moment).map_err(|e| e.to_string())?;
    let img = canopy_viz::snapshot(&run, k, size.0, size.1);
    let png = img.to_png().map_err(|e| format!("PNG encoding: {e}"))?;
    write_output(out, &png)
}

pub fn snapshot(c: SnapshotCmd) -> ExitCode {
    let moment = match (c.tick, c.time) {
        (Some(n), _) => Moment::Tick(n),
        (None, Some(t)) if t.is_finite() => Moment::Time(t),
        (None, Some(t)) => return bad(format!("--time {t} is not a number of seconds")),
        (None, None) => Moment::End,
    };
    let out = c.output.unwrap_or_else(|| c.run_dir.join("snapshot.png"));
    match snapshot_to(&c.run_dir, moment, &out, c.size) {
        Ok(()) => {
            println!("wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => bad(e),
    }
}

/// Draw trees.
#[derive(Args, Debug)]
pub struct TreeCmd {
    #[command(subcommand)]
    pub action: TreeAction,
}

#[derive(clap::Subcommand, Debug)]
pub enum TreeAction {
    /// Draw a tree file: kinds, names, parameters that differ from the
    /// defaults, subtrees expanded in place (or collapsed below --depth).
    #[command(after_help = "Examples:
  canopy tree render trees/shopping_mission.yaml                 # -> shopping_mission.png
  canopy tree render trees/main_controller.yaml --depth 3 -o mc.svg
  canopy tree render trees/shopping_mission.yaml -o tree.dot && dot -Tpdf tree.dot > tree.pdf

The output format follows the extension of -o: .png, .svg or .dot.

Exit codes: 0 written, 2 bad input (a tree that does not load, an unknown
extension, output not writable).")]
    Render {
        /// The tree file.
        tree: PathBuf,
        /// Output file, .png, .svg or .dot [default: TREE's name with .png, in the current directory].
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
        /// Expand nodes down to this depth (root 0); deeper ones are collapsed and counted.
        #[arg(long)]
        depth: Option<usize>,
        /// PNG width in pixels (the height follows the tree).
        #[arg(long, default_value_t = 1100, value_parser = clap::value_parser!(u32).range(300..=8000))]
        width: u32,
    },
}

pub fn tree(c: TreeCmd) -> ExitCode {
    let TreeAction::Render {
        tree,
        output,
        depth,
        width,
    } = c.action;
    let reg = super::registry();
    let set = match canopy_runtime::loader::load_file(&tree, &reg) {
        Ok(s) => s,
        Err(d) => {
            eprint!("{}", canopy_diag::render_all(&d));
            return ExitCode::from(2);
        }
    };
    let out = output.unwrap_or_else(|| {
        let stem = tree
            .file_stem()
            .map_or("tree".into(), |s| s.to_string_lossy().into_owned());
        PathBuf::from(format!("{stem}.png"))
    });
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let items = canopy_viz::tree::items(&set, &reg, depth);
    let title = format!("{}  ({})", set.main, tree.display());
    let bytes = match ext.as_str() {
        "png" => match canopy_viz::tree::render(&title, &items, width).to_png() {
            Ok(b) => b,
            Err(e) => return bad(format!("PNG encoding: {e}")),
        },
        "svg" => canopy_viz::tree::to_svg(&title, &items).into_bytes(),
        "dot" | "gv" => canopy_viz::tree::to_dot(&title, &items).into_bytes(),
        _ => {
            return bad(format!(
                "{}: unknown output format `.{ext}` (use .png, .svg or .dot)",
                out.display()
            ))
        }
    };
    match write_output(&out, &bytes) {
        Ok(()) => {
            println!("wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => bad(e),
    }
}

/// Browse a run in a window: a timeline over the ticks, the map and tree
/// panels of `canopy snapshot`, and the trace lines of the tick.
#[cfg(feature = "view")]
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  canopy view runs/20260101-120000
  canopy view runs/x --tick 900

Keys: Left/Right one tick, PageUp/PageDown 100, Home/End, Space plays.
Needs a display; built only with the `view` feature
(cargo install --path . --features view).

Exit codes: 0 closed, 2 bad input (no trace, tick out of range, no display).")]
pub struct ViewCmd {
    /// The run directory.
    pub run_dir: PathBuf,
    /// Start at this tick [default: the last].
    #[arg(long)]
    pub tick: Option<u64>,
}

#[cfg(feature = "view")]
pub fn view(c: ViewCmd) -> ExitCode {
    let run = match Run::load(&c.run_dir) {
        Ok(r) => r,
        Err(e) => return bad(e),
    };
    let moment = c.tick.map_or(Moment::End, Moment::Tick);
    let k = match run.index_of(moment) {
        Ok(k) => k,
        Err(e) => return bad(e),
    };
    match canopy_viz::app::show(run, k) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => bad(e),
    }
}
