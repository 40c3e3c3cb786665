//! Errors of the perception crate: each names the file or tensor at fault
//! and, where the user can fix it, how.

use std::path::PathBuf;

/// Everything that can go wrong loading or running a detector.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    #[error("model {}: no such file", .0.display())]
    ModelMissing(PathBuf),
    #[error(
        "ONNX Runtime library not found{}: {reason}. Install it with `pip install onnxruntime` \
         (scripts/setup/perception.sh does) or point ORT_DYLIB_PATH at libonnxruntime.so \
         (e.g. `export ORT_DYLIB_PATH=$(python3 -c 'import onnxruntime, os; \
         print(os.path.join(os.path.dirname(onnxruntime.__file__), \"capi\"))')/libonnxruntime.so.<version>`)",
        .path.as_ref().map(|p| format!(" at {}", p.display())).unwrap_or_default()
    )]
    RuntimeMissing {
        path: Option<PathBuf>,
        reason: String,
    },
    #[error("model {}: {message}", .path.display())]
    Model { path: PathBuf, message: String },
    #[error("model {}: {message}", .path.display())]
    Shape { path: PathBuf, message: String },
    #[error("model {}: class names: {message}", .path.display())]
    Names { path: PathBuf, message: String },
    #[error("labels file {}: {message}", .path.display())]
    Labels { path: PathBuf, message: String },
    #[error(
        "model {}: its classes lack {} that the trees need ({}); give a labels file \
         (--labels) if the model's names are spelled differently",
        .path.display(),
        if .missing.len() == 1 { "a class" } else { "classes" },
        .missing.join(", ")
    )]
    MissingClasses { path: PathBuf, missing: Vec<String> },
    #[error("bad frame: {0}")]
    Frame(String),
    #[error("bad setting: {0}")]
    Config(String),
    #[error("inference failed: {0}")]
    Run(String),
    #[error("image {}: {message}", .path.display())]
    Image { path: PathBuf, message: String },
}
