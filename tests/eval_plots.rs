//! The plots `canopy eval` writes (plots/ beside report.json), through the
//! binary: the files exist, decode as PNGs of the stated size, show what
//! the episodes did (bars in the policies' colours where runs succeeded,
//! none where they all failed), are written again by `eval merge`, and an
//! output that cannot be written is exit 2 naming it.

mod common;
use canopy::eval::plots::{PLOTS_DIR, PLOT_SIZE};
use canopy_viz::plot::policy_colour;
use canopy_viz::Image;
use common::canopy;
use std::path::Path;
use std::process::Output;

fn sweep(out: &Path, max_time: &str) -> Output {
    canopy(&[
        "eval",
        "--worlds",
        "default,gen:2x3",
        "--seeds",
        "2",
        "--policy",
        "rule",
        "--policy",
        "graph",
        "--max-time",
        max_time,
        "--jobs",
        "2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ])
}

fn load(path: &Path) -> Image {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let img = Image::from_png(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!((img.width, img.height), PLOT_SIZE, "{}", path.display());
    img
}

/// Pixels of exactly this colour.
fn count(img: &Image, c: [u8; 4]) -> usize {
    img.rgba.chunks_exact(4).filter(|p| *p == c).count()
}

#[test]
fn a_sweep_writes_readable_plots_of_what_its_episodes_did() {
    let dir = tempfile::tempdir().unwrap();
    let o = sweep(dir.path(), "1800");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("plots in"), "{stdout}");
    let plots = dir.path().join(PLOTS_DIR);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("report.json")).unwrap()).unwrap();
    let ok = |p: &str| report["policies"][p]["successes"].as_u64().unwrap();
    // The shipped policies finish these malls within 30 simulated minutes.
    assert!(ok("rule") > 0 && ok("graph") > 0, "{report}");

    let success = load(&plots.join("success.png"));
    let (rule, graph) = (policy_colour(0).to_array(), policy_colour(1).to_array());
    // Bars: a solid area per successful family, at least 30 px wide and
    // 100 px tall for a rate of 50 % or more.
    assert!(count(&success, rule) > 3000, "rule's bars are missing");
    assert!(count(&success, graph) > 3000, "graph's bars are missing");
    let times = load(&plots.join("sim_time.png"));
    assert!(count(&times, rule) > 20 && count(&times, graph) > 20);
    // Two policies: the first against the second.
    let pair = load(&plots.join("rule_vs_graph.png"));
    assert!(
        count(&pair, [30, 30, 30, 255]) > 20,
        "no both-succeeded dots"
    );
    let names: Vec<String> = std::fs::read_dir(&plots)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");

    // A merge of the directory plots the same episodes the same way.
    let merged = tempfile::tempdir().unwrap();
    let m = merged.path().join("m");
    let o = canopy(&[
        "eval",
        "merge",
        "--out",
        m.to_str().unwrap(),
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in ["success.png", "sim_time.png", "rule_vs_graph.png"] {
        assert_eq!(
            std::fs::read(plots.join(f)).unwrap(),
            std::fs::read(m.join(PLOTS_DIR).join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn failed_episodes_draw_no_bars_and_an_unwritable_plot_folder_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    // 20 s is too short to shop: every episode fails at the bound.
    let o = sweep(dir.path(), "20");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let plots = dir.path().join(PLOTS_DIR);
    let success = load(&plots.join("success.png"));
    let rule = policy_colour(0).to_array();
    // The legend's swatch only: no bar.
    assert!(
        count(&success, rule) < 200,
        "a bar for runs that all failed"
    );
    assert!(count(&success, rule) > 50, "the legend names the policy");

    // A file where the plot folder goes: the sweep (resumed, all done) fails
    // to write its plots and says where.
    std::fs::remove_dir_all(&plots).unwrap();
    std::fs::write(&plots, "in the way").unwrap();
    let o = sweep(dir.path(), "20");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("error:") && err.contains(PLOTS_DIR), "{err}");
}
