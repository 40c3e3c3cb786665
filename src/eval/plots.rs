//! The plots `canopy eval` writes beside its report (docs/eval.md):
//! `plots/success.png` (success per world family and policy),
//! `plots/sim_time.png` (simulated-time distributions) and, when the sweep
//! compares policies, `plots/BASELINE_vs_OTHER.png` for the first policy
//! against each other on the same episodes. Drawn by `canopy_viz::plot`
//! from the episode records alone, so a merged sweep plots like one run.

use super::{file_err, EvalError, Record, SweepFile};
use canopy_viz::plot::{self, EvalRun};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The folder inside an eval directory that holds the plots.
pub const PLOTS_DIR: &str = "plots";
/// The plots' size in pixels.
pub const PLOT_SIZE: (u32, u32) = (1100, 650);

/// A world's name on the plots: a file's stem (`worlds/l.yaml` → `l`)
/// where no other world of the sweep has that stem, else its label.
fn world_names(records: &[Record]) -> impl Fn(&str) -> String {
    let labels: BTreeSet<String> = records.iter().map(|r| r.world.clone()).collect();
    let stem = |l: &str| -> String {
        if l == "default" || l.starts_with("gen:") {
            return l.to_string();
        }
        Path::new(l)
            .file_stem()
            .map_or_else(|| l.to_string(), |s| s.to_string_lossy().into_owned())
    };
    let stems: Vec<String> = labels.iter().map(|l| stem(l)).collect();
    move |l: &str| {
        let s = stem(l);
        if stems.iter().filter(|x| **x == s).count() > 1 {
            l.to_string()
        } else {
            s
        }
    }
}

/// The runs as the plots see them. A family is a world; with several fault
/// settings (or orders) in the sweep it is the world under each setting,
/// so that a fault's effect is not averaged away.
pub fn eval_runs(header: &SweepFile, records: &[Record]) -> Vec<EvalRun> {
    let name = world_names(records);
    let many_faults = header.sweep.faults.len() > 1;
    let many_orders = header.sweep.orders.len() > 1;
    let mut sorted: Vec<&Record> = records.iter().collect();
    sorted.sort_by_key(|r| r.index);
    sorted
        .into_iter()
        .map(|r| {
            let mut family = name(&r.world);
            if many_orders {
                family.push_str(&format!(", order {}", r.order));
            }
            if many_faults {
                match r.faults.as_str() {
                    "none" | "" => family.push_str(", no faults"),
                    f => family.push_str(&format!(", {}", f.replace(',', ", "))),
                }
            }
            // The id is WORLD/oO/fF/sSEED/POLICY: less the policy, the case.
            let case =
                r.id.rsplit_once('/')
                    .map_or(r.id.as_str(), |(c, _)| c)
                    .to_string();
            EvalRun {
                family,
                policy: r.policy.clone(),
                case,
                success: r.success,
                sim_time: r.sim_time_s,
            }
        })
        .collect()
}

/// Draws the plots of `records` into `out/plots/`, replacing older ones;
/// returns the files written.
pub fn write(
    out: &Path,
    header: &SweepFile,
    records: &[Record],
) -> Result<Vec<PathBuf>, EvalError> {
    let dir = out.join(PLOTS_DIR);
    std::fs::create_dir_all(&dir).map_err(|e| file_err(&dir, e))?;
    let runs = eval_runs(header, records);
    let (w, h) = PLOT_SIZE;
    let mut written = Vec::new();
    for (file, img) in plot::render_all(&runs, Some(header.sweep.max_time), w, h) {
        let path = dir.join(file);
        let bytes = img.to_png().map_err(|e| file_err(&path, e))?;
        canopy_nodes::files::write_atomic(&path, &bytes).map_err(|e| file_err(&path, e))?;
        written.push(path);
    }
    Ok(written)
}
