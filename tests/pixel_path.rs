//! The pixel path under image faults, and chosen by a world file.
//!
//! - Detection under `blur`, `exposure`, `occlusion` and `image_noise`:
//!   the glyph model on rendered signboards of every board of the built-in
//!   mall (1.0 m, facing), recall against the synthetic boxes per fault
//!   level (printed, and bounded as docs/perception.md states), and a
//!   mission stretch with every image fault at once that runs without an
//!   error.
//! - `perception:` in a world file: `canopy run --world` takes the pixel
//!   path from it (model relative to the world file), `--perception
//!   synthetic` overrides it, and a bad section is refused with exit 2.
//!
//! Needs `source scripts/setup/perception.sh` (models, ORT_DYLIB_PATH).

use canopy::mission::{run_mission, MissionConfig, PerceptionSpec, RunOptions};
use canopy_perception::{Detector, DetectorConfig, RgbFrame};
use canopy_port::{Detection, Pose2D, Robot};
use canopy_sim::geom::Vec2;
use canopy_sim::{builtin_world, Sim, SimConfig};
use std::path::{Path, PathBuf};
use std::process::Command;

fn models() -> PathBuf {
    let dir = std::env::var_os("CANOPY_PERCEPTION_MODELS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/perception-models")
        });
    assert!(
        dir.join("glyph.onnx").is_file(),
        "test models missing in {}: run `source scripts/setup/perception.sh`",
        dir.display()
    );
    dir
}

/// (matched within 4 px, expected, found boxes that match nothing).
fn score(expected: &[Detection], found: &[Detection]) -> (usize, usize, usize) {
    let near = |a: &Detection, b: &Detection| {
        let (ua, va) = a.bbox.center();
        let (ub, vb) = b.bbox.center();
        a.class == b.class && (ua - ub).hypot(va - vb) <= 4.0
    };
    let matched = expected
        .iter()
        .filter(|e| found.iter().any(|f| near(e, f)))
        .count();
    let big = |d: &&Detection| (d.bbox.x2 - d.bbox.x1).min(d.bbox.y2 - d.bbox.y1) >= 8.0;
    let spurious = found
        .iter()
        .filter(big)
        .filter(|f| !expected.iter().any(|e| near(e, f)))
        .count();
    (matched, expected.len(), spurious)
}

/// Recall and spurious boxes over every board at 1.0 m under `faults`.
fn recall_under(det: &mut Detector, faults: &[(&str, f64)]) -> (f64, usize, usize) {
    let mut world = builtin_world().unwrap();
    world.stores.clear();
    world.objects.clear();
    world.pickup_signs.clear();
    world.reindex();
    let mut cfg = SimConfig::ideal(&world).with_seed(7);
    for (k, v) in faults {
        cfg.faults.set(k, *v).unwrap();
    }
    let mut sim = Sim::new(world.clone(), cfg);
    let cam = sim.config().sensors.sign_camera.clone();
    let (mut m, mut t, mut sp) = (0, 0, 0);
    for b in &world.boards {
        let p = b
            .center
            .plus(Vec2::from_angle(b.read_heading + std::f64::consts::PI).scale(1.0));
        sim.set_pose(Pose2D {
            x: p.x,
            y: p.y,
            yaw: b.read_heading,
        });
        let expected: Vec<Detection> = sim
            .sign_detections()
            .map(|f| f.data.clone())
            .unwrap_or_default()
            .into_iter()
            .filter(|d| d.class.is_direction() || d.class.is_poi())
            .collect();
        let f = sim.render(&cam, false);
        let rgb = RgbFrame::new(f.width, f.height, &f.rgb).unwrap();
        // Nothing breaks: every faulty frame decodes.
        let found = det.detect(rgb, None).expect("detection on a faulty frame");
        let (a, b, c) = score(&expected, &found);
        m += a;
        t += b;
        sp += c;
    }
    (m as f64 / t.max(1) as f64, t, sp)
}

/// Fault settings, lowest and highest recall.
type Case = (&'static [(&'static str, f64)], f64, f64);

#[test]
fn image_faults_degrade_recall_as_stated_and_nothing_breaks() {
    let mut det = Detector::load(&models().join("glyph.onnx"), DetectorConfig::default()).unwrap();
    // (fault settings, lowest and highest recall stated in docs/perception.md):
    // blur, moderate exposure and noise leave the hue-keyed glyphs readable;
    // an occluder in every frame hides about a quarter of the boxes; heavy
    // noise breaks the hue test.
    let cases: &[Case] = &[
        (&[], 0.95, 1.0),
        (&[("blur", 1.0)], 0.95, 1.0),
        (&[("blur", 3.0)], 0.95, 1.0),
        (&[("blur", 6.0)], 0.9, 1.0),
        (&[("exposure", 0.3)], 0.95, 1.0),
        (&[("exposure", 0.6)], 0.85, 1.0),
        (&[("occlusion", 1.0)], 0.5, 0.9),
        (&[("image_noise", 0.03)], 0.95, 1.0),
        (&[("image_noise", 0.1)], 0.4, 0.9),
    ];
    let mut clean = 0.0;
    let mut lines = Vec::new();
    for (faults, floor, ceiling) in cases {
        let (r, total, spurious) = recall_under(&mut det, faults);
        let name = if faults.is_empty() {
            "none".to_string()
        } else {
            faults
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(",")
        };
        lines.push(format!(
            "  {name:<18} recall {r:.3} of {total} boxes, {spurious} spurious"
        ));
        if faults.is_empty() {
            clean = r;
        }
        assert!(total >= 40, "too few expected boxes: {total}");
        assert!(
            r >= *floor,
            "{name}: recall {r:.3} < {floor}\n{}",
            lines.join("\n")
        );
        assert!(
            r <= clean + 1e-9,
            "{name}: recall {r:.3} above the clean {clean:.3}"
        );
        assert!(
            r <= *ceiling,
            "{name}: recall {r:.3} did not degrade below {ceiling}"
        );
    }
    println!("glyph model on every board at 1.0 m:\n{}", lines.join("\n"));
}

#[test]
fn a_mission_stretch_with_every_image_fault_runs_without_errors() {
    let mut cfg = MissionConfig {
        perception: Some(PerceptionSpec {
            model: models().join("glyph.onnx"),
            labels: None,
            conf: 0.25,
            iou: 0.45,
        }),
        max_time: 25.0,
        ..MissionConfig::default()
    };
    cfg.faults = vec![
        ("blur".into(), 1.0),
        ("exposure".into(), 0.3),
        ("occlusion".into(), 0.3),
        ("image_noise".into(), 0.02),
    ];
    let out = run_mission(cfg, RunOptions::default()).unwrap();
    let s = &out.summary;
    println!(
        "25 s of the default mission under image faults: {}, {} junctions mapped, {:.1}x real time",
        s.reason, s.junctions_mapped, s.real_time_factor
    );
    // A stretch, not the whole mission: the time bound ends it, cleanly.
    assert!(s.sim_time_s >= 24.0, "{}", s.reason);
    assert!(
        s.junctions_mapped >= 1,
        "no junction read under image faults"
    );
}

fn canopy(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(args)
        .output()
        .unwrap()
}

fn header(run: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(run.join("trace.jsonl")).unwrap();
    serde_json::from_str(text.lines().next().unwrap()).unwrap()
}

#[test]
fn a_world_file_chooses_the_pixel_path() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("models")).unwrap();
    std::fs::copy(models().join("glyph.onnx"), d.join("models/glyph.onnx")).unwrap();
    let base = builtin_world().unwrap().to_yaml();
    let world = d.join("mall.yaml");
    std::fs::write(
        &world,
        format!("{base}perception:\n  detector: onnx\n  model: models/glyph.onnx\n  conf: 0.3\n"),
    )
    .unwrap();
    let w = world.to_str().unwrap();
    // Short runs: the header says which path ran.
    let run = d.join("run");
    let o = canopy(&[
        "run",
        "--world",
        w,
        "--max-time",
        "3",
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        o.status.code().is_some_and(|c| c <= 1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let p = &header(&run)["config"]["perception"];
    assert_eq!(
        p["model"].as_str(),
        Some(d.join("models/glyph.onnx").to_str().unwrap()),
        "{p}"
    );
    assert!((p["conf"].as_f64().unwrap() - 0.3).abs() < 1e-6);
    let run2 = d.join("run2");
    let o = canopy(&[
        "run",
        "--world",
        w,
        "--max-time",
        "3",
        "--perception",
        "synthetic",
        "--out",
        run2.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        o.status.code().is_some_and(|c| c <= 1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(header(&run2)["config"].get("perception").is_none());

    // A missing model file: exit 2 before anything moves, naming the file.
    let bad = d.join("bad.yaml");
    std::fs::write(
        &bad,
        format!("{base}perception:\n  detector: onnx\n  model: nowhere.onnx\n"),
    )
    .unwrap();
    let o = canopy(&[
        "run",
        "--world",
        bad.to_str().unwrap(),
        "--out",
        d.join("r3").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("nowhere.onnx"), "{err}");
    // A bad section: a located diagnostic from `canopy check` and `canopy run`.
    std::fs::write(
        &bad,
        format!("{base}perception:\n  detector: onnx\n  iou: 2\n"),
    )
    .unwrap();
    for args in [
        vec!["check", bad.to_str().unwrap()],
        vec!["run", "--world", bad.to_str().unwrap()],
    ] {
        let o = canopy(&args);
        let err =
            String::from_utf8_lossy(&o.stderr).to_string() + &String::from_utf8_lossy(&o.stdout);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("perception.model") && err.contains("perception.iou"),
            "{args:?}: {err}"
        );
    }
}
