//! The pixel path: the regenerated glyph model (scripts/perception/
//! make_models.py) on frames the simulator renders, against the synthetic
//! detector's boxes at the same poses; a whole default mission with
//! `--perception onnx`; `canopy camera` and `canopy detect` from the
//! command line. Needs `source scripts/setup/perception.sh` (models and
//! ORT_DYLIB_PATH); a missing model or runtime fails.

use canopy::mission::{run_mission, MissionConfig, PerceptionSpec, RunOptions};
use canopy_perception::{DepthFrame, Detector, DetectorConfig, Intrinsics, RgbFrame};
use canopy_port::{Detection, Pose2D, Robot};
use canopy_sim::geom::Vec2;
use canopy_sim::{builtin_world, Sim, SimConfig};
use std::path::PathBuf;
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

fn detector() -> Detector {
    Detector::load(&models().join("glyph.onnx"), DetectorConfig::default()).unwrap()
}

fn detect(det: &mut Detector, f: &canopy_sim::camera::Frame, depth: bool) -> Vec<Detection> {
    let rgb = RgbFrame::new(f.width, f.height, &f.rgb).unwrap();
    let k = Intrinsics {
        fx: f.focal,
        fy: f.focal,
        cx: f.cx,
        cy: f.cy,
    };
    let d = DepthFrame {
        width: f.width,
        height: f.height,
        data: &f.depth,
    };
    det.detect(rgb, depth.then_some((&d, &k))).unwrap()
}

/// Matches every expected box to the nearest found box of its class;
/// returns (matched, expected, centre errors of the matches).
fn score(expected: &[Detection], found: &[Detection], tol_px: f64) -> (usize, usize, Vec<f64>) {
    let mut errs = Vec::new();
    for e in expected {
        let (ue, ve) = e.bbox.center();
        let best = found
            .iter()
            .filter(|f| f.class == e.class)
            .map(|f| {
                let (u, v) = f.bbox.center();
                (u - ue).hypot(v - ve)
            })
            .fold(f64::INFINITY, f64::min);
        if best <= tol_px {
            errs.push(best);
        }
    }
    (errs.len(), expected.len(), errs)
}

#[test]
fn the_glyph_model_reads_rendered_signboards_at_known_poses() {
    // Boards only: store fronts (half hidden by shelves) are not signboards.
    let mut world = builtin_world().unwrap();
    world.stores.clear();
    world.objects.clear();
    world.pickup_signs.clear();
    world.reindex();
    let mut ideal = Sim::new(world.clone(), SimConfig::ideal(&world));
    let mut det = detector();
    let (mut matched, mut total, mut errs) = (0, 0, Vec::new());
    let (mut found_n, mut spurious) = (0, 0);
    let boards = world.boards.clone();
    for b in &boards {
        let normal = Vec2::from_angle(b.read_heading + std::f64::consts::PI);
        for dist in [0.6, 1.0, 1.6] {
            for off_deg in [-12.0f64, 0.0, 12.0] {
                // Facing the board from `dist` along its normal, turned a little.
                let p = b.center.plus(normal.scale(dist));
                let pose = Pose2D {
                    x: p.x,
                    y: p.y,
                    yaw: b.read_heading + off_deg.to_radians(),
                };
                ideal.set_pose(pose);
                let expected: Vec<Detection> = ideal
                    .sign_detections()
                    .map(|f| f.data.clone())
                    .unwrap_or_default()
                    .into_iter()
                    .filter(|d| d.class.is_direction() || d.class.is_poi())
                    .collect();
                let cam = ideal.config().sensors.sign_camera.clone();
                let frame = ideal.render(&cam, false);
                let found = detect(&mut det, &frame, false);
                let (m, t, e) = score(&expected, &found, 4.0);
                // Found boxes that match no expected one (duplicates,
                // fragments); boxes under 8 px (boards beyond the synthetic
                // detector's 2.5 m range, which it does not report) are left out.
                let big: Vec<Detection> = found
                    .iter()
                    .filter(|d| (d.bbox.x2 - d.bbox.x1).min(d.bbox.y2 - d.bbox.y1) >= 8.0)
                    .copied()
                    .collect();
                let (ok, n, _) = score(&big, &expected, 4.0);
                found_n += n;
                spurious += n - ok;
                if (m < t || ok < n) && std::env::var_os("CANOPY_DEBUG_MISSES").is_some() {
                    eprintln!(
                        "{} d={dist} off={off_deg}: expected {:?}\n  found {:?}",
                        b.name,
                        expected
                            .iter()
                            .map(|d| (d.class, d.bbox))
                            .collect::<Vec<_>>(),
                        found.iter().map(|d| (d.class, d.bbox)).collect::<Vec<_>>()
                    );
                }
                matched += m;
                total += t;
                errs.extend(e);
            }
        }
    }
    let recall = matched as f64 / total as f64;
    let mean = errs.iter().sum::<f64>() / errs.len().max(1) as f64;
    let max = errs.iter().cloned().fold(0.0, f64::max);
    let precision = 1.0 - spurious as f64 / found_n.max(1) as f64;
    println!(
        "signboard glyphs: recall {matched}/{total} = {recall:.3}, precision {:.3} ({spurious} of {found_n} boxes match nothing), centre error mean {mean:.2} px, max {max:.2} px",
        precision
    );
    assert!(total > 100, "too few expected glyphs: {total}");
    assert!(recall >= 0.95, "recall {recall:.3}");
    assert!(mean <= 1.5, "mean centre error {mean:.2} px");
    assert!(precision >= 0.95, "precision {precision:.3}");
}

#[test]
fn the_glyph_model_finds_shelf_items_with_3d_points() {
    let world = builtin_world().unwrap();
    let mut ideal = Sim::new(world.clone(), SimConfig::ideal(&world));
    let mut det = detector();
    let (mut matched, mut total, mut point_err) = (0, 0, Vec::new());
    let stores = world.stores.clone();
    for st in &stores {
        let out_n = Vec2::from_angle(st.facing);
        for dist in [0.25, 0.35, 0.5] {
            let p = st.shelf.center.plus(out_n.scale(dist));
            ideal.set_pose(Pose2D {
                x: p.x,
                y: p.y,
                yaw: st.facing + std::f64::consts::PI,
            });
            let expected = ideal
                .object_detections()
                .map(|f| f.data.clone())
                .unwrap_or_default();
            let cam = ideal.config().sensors.object_camera.clone();
            let frame = ideal.render(&cam, true);
            let found = detect(&mut det, &frame, true);
            let (m, t, _) = score(&expected, &found, 6.0);
            matched += m;
            total += t;
            for e in &expected {
                let (ue, ve) = e.bbox.center();
                if let Some(f) = found.iter().filter(|f| f.class == e.class).min_by(|a, b| {
                    let d = |x: &Detection| {
                        let (u, v) = x.bbox.center();
                        (u - ue).hypot(v - ve)
                    };
                    d(a).total_cmp(&d(b))
                }) {
                    if let (Some(p), Some(q)) = (f.point, e.point) {
                        point_err.push(
                            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                                .sqrt(),
                        );
                    }
                }
            }
        }
    }
    let recall = matched as f64 / total.max(1) as f64;
    let mean = point_err.iter().sum::<f64>() / point_err.len().max(1) as f64;
    println!(
        "shelf items: recall {matched}/{total} = {recall:.3}, 3-D point error mean {:.1} mm",
        mean * 1e3
    );
    assert!(total >= 8, "too few expected items: {total}");
    assert!(recall >= 0.9, "recall {recall:.3}");
    assert!(mean <= 0.01, "mean point error {mean:.4} m");
}

#[test]
fn the_default_mission_succeeds_on_the_pixel_path() {
    let cfg = MissionConfig {
        perception: Some(PerceptionSpec {
            model: models().join("glyph.onnx"),
            labels: None,
            conf: 0.25,
            iou: 0.45,
        }),
        ..MissionConfig::default()
    };
    let out = run_mission(cfg, RunOptions::default()).unwrap();
    let s = &out.summary;
    println!(
        "pixel-path mission: success {}, {:.1} s simulated, {:.1} s wall, {:.1}x real time",
        s.success, s.sim_time_s, s.wall_time_s, s.real_time_factor
    );
    assert!(s.success, "{}: collected {:?}", s.reason, s.collected);
}

fn canopy(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn canopy_detect_reads_a_rendered_frame() {
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("sign.png");
    let f = frame.to_str().unwrap();
    // Facing board SB02 of the built-in mall from 0.8 m.
    let o = canopy(&["camera", "--pose=-2,-0.17,90", "--out", f]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let model = models().join("glyph.onnx");
    let ann = dir.path().join("ann.png");
    let o = canopy(&[
        "detect",
        f,
        "--model",
        model.to_str().unwrap(),
        "--json",
        "--annotate",
        ann.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let labels: Vec<&str> = v[0]["detections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["label"].as_str().unwrap())
        .collect();
    for want in ["straight", "right", "pickup", "convenience_store"] {
        assert!(labels.contains(&want), "{want} not in {labels:?}");
    }
    let a = image::open(&ann).unwrap();
    assert_eq!((a.width(), a.height()), (960, 540));

    // Bad input: exit 2 with the culprit named.
    let o = canopy(&["detect", "nope.png", "--model", model.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.png"));
    let o = canopy(&["detect", f, "--model", "nope.onnx"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.onnx: no such file"));
    let o = Command::new(env!("CARGO_BIN_EXE_canopy"))
        .args(["detect", f, "--model", model.to_str().unwrap()])
        .env("ORT_DYLIB_PATH", dir.path().join("libonnxruntime.so"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("ONNX Runtime library not found") && e.contains("pip install onnxruntime"),
        "{e}"
    );
    // The mission checks its model before anything moves.
    let o = canopy(&[
        "run",
        "--perception",
        "onnx",
        "--quiet",
        "--out",
        dir.path().join("r").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--perception onnx needs --model"));
    let few = models().join("const_fewnames.onnx");
    let o = canopy(&[
        "run",
        "--perception",
        "onnx",
        "--model",
        few.to_str().unwrap(),
        "--quiet",
        "--out",
        dir.path().join("r2").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("lack classes"));
}
