//! The pixel path's figures (docs/perception.md):
//! - decode + NMS of one [1, 18, 8400] output (goal <= 0.5 ms);
//! - letterbox of a 960x540 frame into 640x640 (goal <= 3 ms);
//! - rendering a sign-camera and an object-camera frame;
//! - inference of the glyph model on a rendered frame;
//! - the default mission with --perception onnx: real-time factor
//!   (goal >= 10x), printed once.
//!
//! `source scripts/setup/perception.sh && cargo bench --bench perception`.

use canopy::mission::{run_mission, MissionConfig, PerceptionSpec, RunOptions};
use canopy_perception::decode::{decode, nms, Layout, RawDetection};
use canopy_perception::{letterbox, Detector, DetectorConfig, RgbFrame};
use canopy_port::Pose2D;
use canopy_sim::{builtin_world, Sim, SimConfig};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use std::path::PathBuf;
use std::time::Instant;

fn models() -> PathBuf {
    std::env::var_os("CANOPY_PERCEPTION_MODELS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/perception-models")
        })
}

/// A YOLO11-like output: low background scores everywhere, 40 objects of
/// 14 classes each seen by a cluster of 9 anchors with jittered boxes.
fn synthetic_output(n: usize, nc: usize) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut out = vec![0.0f32; (4 + nc) * n];
    for i in 0..n {
        for c in 0..nc {
            out[(4 + c) * n + i] = rng.gen_range(0.0..0.05);
        }
        for k in 0..4 {
            out[k * n + i] = rng.gen_range(5.0..600.0);
        }
    }
    for obj in 0..40 {
        let (cx, cy) = (rng.gen_range(20.0..620.0f32), rng.gen_range(20.0..620.0f32));
        let c = obj % nc;
        for j in 0..9 {
            let i = rng.gen_range(0..n);
            out[i] = cx + rng.gen_range(-2.0..2.0);
            out[n + i] = cy + rng.gen_range(-2.0..2.0);
            out[2 * n + i] = 30.0 + rng.gen_range(-2.0..2.0);
            out[3 * n + i] = 20.0 + rng.gen_range(-2.0..2.0);
            out[(4 + c) * n + i] = 0.5 + 0.05 * j as f32;
        }
    }
    out
}

fn figures(c: &mut Criterion) {
    let (n, nc) = (8400, 14);
    let out = synthetic_output(n, nc);
    let mut dets: Vec<RawDetection> = Vec::new();
    c.bench_function("decode_nms_1x18x8400", |b| {
        b.iter(|| {
            decode(black_box(&out), Layout::FieldsFirst, nc, n, 0.25, &mut dets);
            nms(&mut dets, 0.45, 300);
            dets.len()
        })
    });

    let world = builtin_world().unwrap();
    let mut sim = Sim::new(world.clone(), SimConfig::for_world(&world));
    sim.set_pose(Pose2D {
        x: -2.0,
        y: -0.17,
        yaw: std::f64::consts::FRAC_PI_2,
    });
    let sign_cam = sim.config().sensors.sign_camera.clone();
    let obj_cam = sim.config().sensors.object_camera.clone();
    let frame = sim.render(&sign_cam, false);
    let mut input = Vec::new();
    c.bench_function("letterbox_960x540_to_640x640", |b| {
        b.iter(|| {
            let f = RgbFrame::new(frame.width, frame.height, &frame.rgb).unwrap();
            letterbox(f, 640, 640, &mut input).scale
        })
    });
    c.bench_function("render_sign_960x540", |b| {
        b.iter(|| sim.render(&sign_cam, false).rgb.len())
    });
    c.bench_function("render_object_640x480_depth", |b| {
        b.iter(|| sim.render(&obj_cam, true).depth.len())
    });

    let model = models().join("glyph.onnx");
    // A missing model or runtime is an error, not a shorter report.
    let mut det = match Detector::load(&model, DetectorConfig::default()) {
        Ok(d) => d,
        Err(e) => panic!("the model figures need the test model and ONNX Runtime: {e} (source scripts/setup/perception.sh)"),
    };
    c.bench_function("glyph_model_sign_frame", |b| {
        b.iter(|| {
            let f = RgbFrame::new(frame.width, frame.height, &frame.rgb).unwrap();
            det.detect(f, None).map(|v| v.len())
        })
    });

    let cfg = MissionConfig {
        perception: Some(PerceptionSpec {
            model,
            labels: None,
            conf: 0.25,
            iou: 0.45,
        }),
        ..MissionConfig::default()
    };
    let t0 = Instant::now();
    match run_mission(cfg, RunOptions::default()) {
        Ok(o) => {
            let wall = t0.elapsed().as_secs_f64();
            println!(
                "pixel-path mission: success {}, {:.1} s simulated in {:.2} s wall = {:.1}x real time",
                o.summary.success,
                o.summary.sim_time_s,
                wall,
                o.summary.sim_time_s / wall
            );
        }
        Err(e) => panic!("the pixel-path mission cannot start: {e}"),
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = figures
}
criterion_main!(benches);
