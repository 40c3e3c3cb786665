//! `canopy snapshot`, `canopy tree render` and `canopy run --snapshot`
//! through the binary: golden images, a killed run's trace, bad input.
//!
//! Golden images live in tests/golden/. A picture matches when at most
//! 0.5 % of its pixels differ from the golden by more than 24 in some
//! channel (rendering is on the CPU and deterministic, so in practice the
//! bytes are equal; the tolerance absorbs nothing but future rounding
//! changes in egui's tessellator). After an intended change, bless with
//! `CANOPY_BLESS=1 cargo test --test pictures`; a failing comparison
//! writes the new picture beside the golden as `*.new.png` to look at.

mod common;
use canopy_viz::egui;
use canopy_viz::raster::{diff_fraction, Image};
use common::canopy;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

const MAX_DIFF_SHARE: f64 = 0.005;
const CHANNEL_TOLERANCE: u8 = 24;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The default mission, run once for every test of this file.
fn default_run() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let o = canopy(&["run", "--out", out.to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        (tmp, out)
    })
    .1
}

fn golden(name: &str, png: &Path) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let want_path = dir.join(format!("{name}.png"));
    let got_bytes = std::fs::read(png).unwrap();
    let got = Image::from_png(&got_bytes).expect("the output is a PNG");
    if canopy_runtime::testing::blessing() {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(&want_path, &got_bytes).unwrap();
        return;
    }
    let want = std::fs::read(&want_path)
        .unwrap_or_else(|e| panic!("{}: {e}; bless with CANOPY_BLESS=1", want_path.display()));
    let want = Image::from_png(&want).unwrap();
    let share = diff_fraction(&got, &want, CHANNEL_TOLERANCE);
    if !matches!(share, Some(s) if s <= MAX_DIFF_SHARE) {
        let new = dir.join(format!("{name}.new.png"));
        std::fs::write(&new, &got_bytes).unwrap();
        panic!(
            "{name}: {} differs from the golden {} ({}x{} vs {}x{}, {:?} of the pixels); \
             look at it, then bless with CANOPY_BLESS=1 if intended",
            new.display(),
            want_path.display(),
            got.width,
            got.height,
            want.width,
            want.height,
            share
        );
    }
}

#[test]
fn snapshots_of_the_default_run_match_the_goldens() {
    let run = default_run();
    let tmp = tempfile::tempdir().unwrap();
    for tick in ["900", "3000"] {
        let png = tmp.path().join(format!("t{tick}.png"));
        let o = canopy(&[
            "snapshot",
            run.to_str().unwrap(),
            "--tick",
            tick,
            "-o",
            png.to_str().unwrap(),
            "--size",
            "1400x900",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        golden(&format!("default_run_tick{tick}"), &png);
    }
    // The end, by default into the run directory; and --time lands on a tick.
    let o = canopy(&["snapshot", run.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let end = Image::from_png(&std::fs::read(run.join("snapshot.png")).unwrap()).unwrap();
    assert_eq!((end.width, end.height), (1600, 1000));
    let a = tmp.path().join("a.png");
    let b = tmp.path().join("b.png");
    canopy(&[
        "snapshot",
        run.to_str().unwrap(),
        "--time",
        "45.0",
        "-o",
        a.to_str().unwrap(),
        "--size",
        "1400x900",
    ]);
    canopy(&[
        "snapshot",
        run.to_str().unwrap(),
        "--tick",
        "900",
        "-o",
        b.to_str().unwrap(),
        "--size",
        "1400x900",
    ]);
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "t = 45.0 s is tick 900"
    );
}

#[test]
fn a_rendered_tree_matches_its_golden_and_svg_and_dot_name_every_node() {
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("tree.png");
    let o = canopy(&[
        "tree",
        "render",
        "trees/shopping_mission.yaml",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    golden("tree_shopping_mission", &png);

    let svg = tmp.path().join("t.svg");
    let dot = tmp.path().join("t.dot");
    let mission = "trees/shopping_mission.yaml";
    assert_eq!(
        canopy(&["tree", "render", mission, "-o", svg.to_str().unwrap()])
            .status
            .code(),
        Some(0)
    );
    assert_eq!(
        canopy(&[
            "tree",
            "render",
            mission,
            "-o",
            dot.to_str().unwrap(),
            "--depth",
            "3"
        ])
        .status
        .code(),
        Some(0)
    );
    let svg = std::fs::read_to_string(svg).unwrap();
    for name in [
        "parse_order",
        "tag_approach",
        "grasp_or_give_up",
        "subtree -&gt; visit_store",
        "lateral_width=0.3",
    ] {
        assert!(svg.contains(name), "svg lacks {name}");
    }
    let dot = std::fs::read_to_string(dot).unwrap();
    assert!(
        dot.starts_with("digraph") && dot.contains("mission_bound") && dot.contains("hidden)"),
        "{dot}"
    );
    assert!(
        !dot.contains("tag_approach"),
        "depth 3 collapses the deep leaves"
    );
}

#[test]
fn a_killed_runs_trace_still_draws() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("killed");
    std::fs::create_dir_all(&dir).unwrap();
    let src = default_run();
    for f in ["world.yaml", "history.jsonl"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    // The first 2000 lines and half of the next: no end line, a cut tail.
    let text = std::fs::read_to_string(src.join("trace.jsonl")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut cut = lines[..2001].join("\n");
    cut.push('\n');
    cut.push_str(&lines[2001][..lines[2001].len() / 2]);
    std::fs::write(dir.join("trace.jsonl"), cut).unwrap();
    let png = tmp.path().join("k.png");
    let o = canopy(&[
        "snapshot",
        dir.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--size",
        "1400x900",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning") && stderr(&o).contains("cut"),
        "{}",
        stderr(&o)
    );
    golden("killed_run_end", &png);
    // Past the last complete tick is out of range.
    let o = canopy(&[
        "snapshot",
        dir.to_str().unwrap(),
        "--tick",
        "2000",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("tick 2000 is not in the trace: the trace has ticks 0..=1999"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_input_exits_2_with_a_message_naming_it() {
    let run = default_run();
    let tmp = tempfile::tempdir().unwrap();
    let r = run.to_str().unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["snapshot".into(), tmp.path().display().to_string()],
            "no trace.jsonl",
        ),
        (
            vec![
                "snapshot".into(),
                r.into(),
                "--tick".into(),
                "99999999".into(),
            ],
            "tick 99999999 is not in the trace",
        ),
        (
            vec!["snapshot".into(), r.into(), "--time".into(), "-3".into()],
            "time -3 s is outside the run",
        ),
        (
            vec!["snapshot".into(), r.into(), "--time".into(), "1e9".into()],
            "outside the run",
        ),
        (
            vec![
                "snapshot".into(),
                r.into(),
                "-o".into(),
                "/nonexistent-dir/x.png".into(),
            ],
            "cannot write /nonexistent-dir/x.png",
        ),
        (
            vec!["snapshot".into(), r.into(), "--size".into(), "10x10".into()],
            "outside 200..=8000",
        ),
        (
            vec!["snapshot".into(), r.into(), "--size".into(), "big".into()],
            "is not WxH",
        ),
        (
            vec![
                "tree".into(),
                "render".into(),
                "trees/shopping_mission.yaml".into(),
                "-o".into(),
                "x.jpg".into(),
            ],
            "unknown output format `.jpg`",
        ),
        (
            vec![
                "tree".into(),
                "render".into(),
                "tests/trees/invalid-unknown-leaf.yaml".into(),
                "-o".into(),
                "x.png".into(),
            ],
            "invalid-unknown-leaf.yaml",
        ),
        (
            vec![
                "tree".into(),
                "render".into(),
                "trees/shopping_mission.yaml".into(),
                "-o".into(),
                "/nonexistent-dir/t.svg".into(),
            ],
            "cannot write /nonexistent-dir/t.svg",
        ),
        (
            vec![
                "run".into(),
                "--snapshot".into(),
                "/nonexistent-dir/end.png".into(),
                "-q".into(),
            ],
            "does not exist",
        ),
    ];
    for (args, want) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = canopy(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(want),
            "{args:?}: want `{want}` in: {}",
            stderr(&o)
        );
    }
    // A run directory without world.yaml (made before pictures existed).
    let old = tmp.path().join("old");
    std::fs::create_dir_all(&old).unwrap();
    std::fs::copy(run.join("trace.jsonl"), old.join("trace.jsonl")).unwrap();
    let o = canopy(&["snapshot", old.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no world.yaml"), "{}", stderr(&o));
}

#[test]
fn run_snapshot_writes_the_end_picture() {
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("end.png");
    let out = tmp.path().join("run");
    let o = canopy(&[
        "run",
        "--max-time",
        "20",
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--snapshot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let img = Image::from_png(&std::fs::read(&png).unwrap()).unwrap();
    assert_eq!((img.width, img.height), (1600, 1000));
    // The same picture as drawing the end of that run afterwards.
    let again = tmp.path().join("again.png");
    let o = canopy(&[
        "snapshot",
        out.to_str().unwrap(),
        "--end",
        "-o",
        again.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read(&png).unwrap(), std::fs::read(&again).unwrap());
}

/// The viewer's UI, driven headless: keys move the timeline, the frame
/// draws the snapshot's panels and the tick's trace lines.
#[test]
fn the_viewer_ui_steps_through_ticks_headless() {
    use canopy_viz::viewer::{tick_lines, ui, ViewerState};
    let run = canopy_viz::Run::load(default_run()).unwrap();
    let ctx = egui::Context::default();
    let mut st = ViewerState::new(900);
    let key = |k: egui::Key| egui::Event::Key {
        key: k,
        physical_key: None,
        pressed: true,
        repeat: false,
        modifiers: egui::Modifiers::NONE,
    };
    let frame = |events: Vec<egui::Event>, st: &mut ViewerState| {
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(1400.0, 900.0),
            )),
            events,
            ..Default::default()
        };
        let _ = ctx.run(input, |c| ui(c, &run, st, 0.05));
    };
    frame(vec![], &mut st);
    frame(vec![key(egui::Key::ArrowRight)], &mut st);
    assert_eq!(st.k, 901);
    frame(vec![key(egui::Key::PageUp)], &mut st);
    assert_eq!(st.k, 801);
    frame(vec![key(egui::Key::End)], &mut st);
    assert_eq!(st.k, run.ticks.len() - 1);
    frame(vec![key(egui::Key::Home), key(egui::Key::Space)], &mut st);
    assert!(st.playing);
    // Playing: 20 ticks per second, so a frame of 0.05 s is one tick
    // (the frame that pressed Space already played one).
    assert_eq!(st.k, 1);
    frame(vec![], &mut st);
    assert_eq!(st.k, 2);
    frame(vec![key(egui::Key::Space)], &mut st);
    frame(vec![], &mut st);
    assert_eq!(st.k, 2, "paused");

    let lines = tick_lines(&run, 900);
    assert!(lines[0].starts_with("tick 900  t = 45.000 s"), "{lines:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("running") && l.ends_with("> grasp")),
        "{lines:?}"
    );
    assert!(
        lines.iter().any(|l| l.starts_with("  robot truth")),
        "{lines:?}"
    );

    // The same frame drawn to pixels: the map and the panels are there.
    let mut st = ViewerState::new(900);
    let img = canopy_viz::raster::render(1400, 900, 1.0, egui::Color32::WHITE, |c| {
        ui(c, &run, &mut st, 0.0)
    });
    let distinct: std::collections::BTreeSet<[u8; 4]> = img
        .rgba
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2], p[3]])
        .collect();
    assert!(distinct.len() > 50, "a drawn frame, not a blank one");
}
