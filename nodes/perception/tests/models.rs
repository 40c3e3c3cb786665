//! The loader and decoder on the generated test models
//! (scripts/perception/make_models.py, written by
//! scripts/setup/perception.sh into target/perception-models/, which also
//! exports ORT_DYLIB_PATH). A missing model or runtime fails these tests.

use canopy_perception::{Detector, DetectorConfig, Layout, PerceptionError, RgbFrame};
use canopy_port::{BBox, DetClass};
use std::path::PathBuf;

fn models() -> PathBuf {
    let dir = std::env::var_os("CANOPY_PERCEPTION_MODELS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/perception-models")
        });
    assert!(
        dir.join("const.onnx").is_file(),
        "test models missing in {}: run `source scripts/setup/perception.sh`",
        dir.display()
    );
    dir
}

fn load(name: &str) -> Result<Detector, PerceptionError> {
    Detector::load(&models().join(name), DetectorConfig::default())
}

fn close(a: BBox, b: [f64; 4]) {
    let got = [a.x1, a.y1, a.x2, a.y2];
    for (g, w) in got.iter().zip(b) {
        assert!((g - w).abs() < 1e-3, "box {got:?}, want {b:?}");
    }
}

/// The constant model's boxes (make_models.py CONST_ROWS), hand-computed:
/// the 0.6 `left` box overlaps the 0.9 one by IoU 720/880 = 0.82 > 0.45 and
/// goes; `right` over `left` stays (other class); the 0.2 `straight` is
/// under the 0.25 threshold; anchor 4 is `cafe` (0.7 beats pickup's 0.3).
fn check_const(det: &mut Detector) {
    let img = vec![0u8; 640 * 640 * 3];
    let d = det
        .detect_raw(RgbFrame::new(640, 640, &img).unwrap())
        .unwrap();
    let got: Vec<(usize, f32)> = d.raw.iter().map(|r| (r.class, r.confidence)).collect();
    assert_eq!(got, vec![(0, 0.9), (1, 0.8), (4, 0.7)]);
    close(d.raw[0].bbox, [80.0, 190.0, 120.0, 210.0]);
    close(d.raw[1].bbox, [80.0, 190.0, 120.0, 210.0]);
    close(d.raw[2].bbox, [288.0, 484.0, 352.0, 516.0]);
    // A 1280x720 frame is letterboxed at 0.5 with 140 px above: boxes map
    // back x2, minus the padding; the cafe box is clipped at the bottom.
    let img = vec![0u8; 1280 * 720 * 3];
    let d = det
        .detect_raw(RgbFrame::new(1280, 720, &img).unwrap())
        .unwrap();
    assert_eq!(d.letterbox.pad_y, 140.0);
    close(d.raw[0].bbox, [160.0, 100.0, 240.0, 140.0]);
    close(d.raw[2].bbox, [576.0, 688.0, 704.0, 720.0]);
}

#[test]
fn both_layouts_decode_the_same() {
    let mut a = load("const.onnx").unwrap();
    assert_eq!(a.info().layout, Layout::FieldsFirst);
    assert_eq!(a.info().anchors, 8);
    assert_eq!(a.info().names.len(), 14);
    assert_eq!(a.info().names[13], "negative");
    assert_eq!(a.info().classes[0], Some(DetClass::Left));
    assert_eq!(a.info().classes[13], None);
    check_const(&mut a);
    let mut b = load("const_t.onnx").unwrap();
    assert_eq!(b.info().layout, Layout::AnchorsFirst);
    check_const(&mut b);
}

#[test]
fn a_dynamic_export_is_sized_by_its_imgsz_metadata() {
    let mut d = load("const_dynamic.onnx").unwrap();
    assert_eq!((d.info().width, d.info().height), (640, 640));
    check_const(&mut d);
}

#[test]
fn thresholds_are_settings() {
    let cfg = DetectorConfig {
        conf: 0.1,
        iou: 0.9,
        ..DetectorConfig::default()
    };
    let mut d = Detector::load(&models().join("const.onnx"), cfg).unwrap();
    let img = vec![0u8; 64 * 64 * 3];
    let r = d.detect_raw(RgbFrame::new(64, 64, &img).unwrap()).unwrap();
    // Now the 0.2 box passes and the 0.82-IoU pair is below 0.9: all five.
    assert_eq!(r.raw.len(), 5);
    let cfg = DetectorConfig {
        max_det: 2,
        ..DetectorConfig::default()
    };
    let mut d = Detector::load(&models().join("const.onnx"), cfg).unwrap();
    let r = d.detect_raw(RgbFrame::new(64, 64, &img).unwrap()).unwrap();
    assert_eq!(r.raw.len(), 2);
}

#[test]
fn labels_file_names_the_classes() {
    let cfg = DetectorConfig {
        labels: Some(models().join("labels.txt")),
        ..DetectorConfig::default()
    };
    let mut d = Detector::load(&models().join("const_nonames.onnx"), cfg).unwrap();
    assert!(d.info().names_from.starts_with("labels file"));
    check_const(&mut d);
}

#[test]
fn glyph_model_loads_in_both_layouts() {
    let a = load("glyph.onnx").unwrap();
    let b = load("glyph_t.onnx").unwrap();
    assert_eq!((a.info().width, a.info().height), (640, 384));
    assert_eq!(a.info().layout, Layout::FieldsFirst);
    assert_eq!(b.info().layout, Layout::AnchorsFirst);
    assert_eq!(a.info().anchors, b.info().anchors);
}

fn err(name: &str) -> String {
    load(name).unwrap_err().to_string()
}

#[test]
fn bad_models_are_clear_errors() {
    // Each model file and the parts its error must name.
    let cases: [(&str, &[&str]); 6] = [
        ("no_such_model.onnx", &["no_such_model.onnx: no such file"]),
        ("not_a_model.onnx", &["not a loadable ONNX model"]),
        (
            "bad_output.onnx",
            &["[1, 7, 8]", "[1, 18, N] or [1, N, 18]"],
        ),
        ("bad_input.onnx", &["expected [1, 3, H, W]"]),
        ("const_nonames.onnx", &["no `names` metadata", "--labels"]),
        (
            "const_fewnames.onnx",
            &["lack classes", "left, right, straight"],
        ),
    ];
    for (name, parts) in cases {
        let e = err(name);
        for part in parts {
            assert!(e.contains(part), "{name}: {part:?} not in {e}");
        }
    }
    let cfg = DetectorConfig {
        labels: Some(models().join("missing_labels.txt")),
        ..DetectorConfig::default()
    };
    let e = Detector::load(&models().join("const.onnx"), cfg)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("labels file") && e.contains("missing_labels.txt"),
        "{e}"
    );
    let cfg = DetectorConfig {
        conf: 1.5,
        ..DetectorConfig::default()
    };
    let e = Detector::load(&models().join("const.onnx"), cfg)
        .unwrap_err()
        .to_string();
    assert!(e.contains("confidence threshold"), "{e}");
}
