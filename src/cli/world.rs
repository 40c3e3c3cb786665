//! `canopy world`: work with simulator world files.
//!
//! `canopy world gen --rows R --cols C --seed S [--out FILE]` writes a valid,
//! solvable grid mall (see `canopy_sim::gen`); the world is validated before
//! it is written, and `--out` replaces the file atomically.
//!
//! `canopy world route [--world FILE] [--order TEXT] [--json]` prints the
//! full-knowledge bound (`canopy_sim::oracle`): the shortest route that
//! fills the order and ends in the pickup zone. Exit 2 on bad input or
//! when no route exists (an order the world cannot fill).

use clap::{Args, Subcommand};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Work with simulator world files (generate, oracle route).
#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  canopy world gen --rows 3 --cols 4 --seed 2 --out worlds/grid.yaml\n  canopy run --world worlds/grid.yaml\n\nThe format: docs/world-format.md.\nExit codes: 0 written, 2 bad input."
)]
pub struct Cmd {
    #[command(subcommand)]
    pub action: Action,
}

#[derive(Subcommand, Debug)]
pub enum Action {
    /// Generate a grid mall: a junction grid with corridors, stores of all
    /// four types, signboards that match the layout and a pickup zone.
    Gen(GenArgs),
    /// The oracle bound: the shortest route (corridor centre lines) that
    /// fills the order and ends in the pickup zone, with full knowledge of
    /// the world file. For evaluation: `distance` of a run / this distance.
    ///
    /// Examples:
    ///   canopy world route
    ///   canopy world route --world mall.yaml --order "2 burgers and a latte" --json
    ///   canopy world route --ahead-first   # first drive ahead to the first junction
    ///
    /// Exit codes: 0 a route was found, 2 bad input or no route exists.
    #[command(verbatim_doc_comment)]
    Route(RouteArgs),
}

#[derive(Args, Debug)]
pub struct RouteArgs {
    /// World file [default: the built-in mall].
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// The order in natural language [default: the original's example order].
    #[arg(long, value_name = "TEXT")]
    pub order: Option<String>,
    /// Print JSON: distance_m, time_s, stops, waypoints, pickup_at.
    #[arg(long)]
    pub json: bool,
    /// The ahead-first bound instead: drive straight ahead from the start to
    /// the first junction (as the shipped trees must, knowing nothing
    /// before the first board), then the full-knowledge route.
    #[arg(long)]
    pub ahead_first: bool,
}

#[derive(Args, Debug)]
pub struct GenArgs {
    /// Junction rows (along y), at least 2.
    #[arg(long)]
    pub rows: usize,
    /// Junction columns (along x), at least 2.
    #[arg(long)]
    pub cols: usize,
    /// Seed of the random store placement (same seed, same world).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true, value_parser = crate::cli::run::parse_seed)]
    pub seed: u64,
    /// Distance between neighbouring junctions' centres, m (at least the
    /// corridor width plus 0.8, the width of a store's shelf).
    #[arg(long, default_value_t = 2.5)]
    pub spacing: f64,
    /// Corridor width, m.
    #[arg(long, default_value_t = 1.5)]
    pub corridor: f64,
    /// Write the world here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(cmd: Cmd) -> ExitCode {
    match cmd.action {
        Action::Gen(g) => gen(g),
        Action::Route(r) => route(r),
    }
}

fn route(r: RouteArgs) -> ExitCode {
    let world = match crate::mission::load_world(r.world.as_deref()) {
        Ok(w) => w,
        Err(e) => return crate::cli::run::bad_input(&e),
    };
    let text = r
        .order
        .clone()
        .unwrap_or_else(|| crate::mission::DEFAULT_ORDER.to_string());
    let parsed = match canopy_nodes::order::parse_order_text(&text) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: order {text:?}: {e}");
            return ExitCode::from(2);
        }
    };
    let want = oracle_order(&parsed.order);
    let route = if r.ahead_first {
        canopy_sim::oracle::shortest_fill_route_ahead(&world, &want)
    } else {
        canopy_sim::oracle::shortest_fill_route(&world, &want)
    };
    match route {
        Ok(route) if r.json => {
            let stops: Vec<serde_json::Value> = route
                .stops
                .iter()
                .map(|s| {
                    serde_json::json!({
                        "store": s.store, "type": s.kind, "at": s.at,
                        "takes": items_json(&s.takes), "distance_m": s.distance_m,
                    })
                })
                .collect();
            let v = serde_json::json!({
                "distance_m": route.distance_m,
                "time_s": route.time_s,
                "order": items_json(&want),
                "stops": stops,
                "waypoints": route.waypoints,
                "pickup_at": route.pickup_at,
            });
            println!("{v}");
            ExitCode::SUCCESS
        }
        Ok(route) => {
            print!("{}", route.render());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// An order as the oracle counts it (`canopy_sim::world::ITEMS` order).
pub fn oracle_order(o: &canopy_nodes::domain::Order) -> [u32; 4] {
    canopy_sim::world::ITEMS
        .map(|c| canopy_nodes::domain::Item::from_key(c.label()).map_or(0, |i| o.get(i)))
}

fn items_json(counts: &[u32; 4]) -> serde_json::Value {
    let m: serde_json::Map<String, serde_json::Value> = canopy_sim::world::ITEMS
        .iter()
        .zip(counts)
        .map(|(c, n)| (c.label().to_string(), serde_json::Value::from(*n)))
        .collect();
    serde_json::Value::Object(m)
}

fn gen(g: GenArgs) -> ExitCode {
    let params = canopy_sim::gen::GenParams {
        spacing: g.spacing,
        corridor: g.corridor,
        ..canopy_sim::gen::GenParams::new(g.rows, g.cols, g.seed)
    };
    let text = match canopy_sim::gen::generate_yaml(&params) {
        Ok(t) => t,
        Err(errors) => {
            for e in errors.messages() {
                eprintln!("error: {e}");
            }
            return ExitCode::from(2);
        }
    };
    match &g.out {
        None => {
            let mut out = std::io::stdout().lock();
            if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                eprintln!("error: cannot write the world: {e}");
                return ExitCode::from(2);
            }
        }
        Some(path) => {
            if let Err(e) = write_atomic(path, &text) {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                return ExitCode::from(2);
            }
        }
    }
    ExitCode::SUCCESS
}

/// Temp file in the same directory, fsync, rename.
fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "world.yaml".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
