//! Finding and loading the ONNX Runtime shared library.
//!
//! Order: `ORT_DYLIB_PATH` (a file, or a directory holding
//! `libonnxruntime.so*`); otherwise the `capi/` folder of an installed
//! `onnxruntime` Python wheel, looked for under the site-packages of
//! `python3` on PATH (asked once) and the usual prefixes. The library is
//! opened and checked here, so a missing or broken one is a clear error
//! rather than a panic inside ort.

use crate::PerceptionError;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

static INIT: OnceLock<Result<PathBuf, String>> = OnceLock::new();

/// The library `find_library` settled on, after [`init`] succeeded.
pub fn loaded() -> Option<PathBuf> {
    INIT.get().and_then(|r| r.as_ref().ok().cloned())
}

/// Finds the library without loading it.
pub fn find_library() -> Result<PathBuf, PerceptionError> {
    if let Some(v) = std::env::var_os("ORT_DYLIB_PATH").filter(|v| !v.is_empty()) {
        let p = PathBuf::from(v);
        if p.is_dir() {
            return lib_in(&p).ok_or_else(|| PerceptionError::RuntimeMissing {
                path: Some(p.clone()),
                reason: "ORT_DYLIB_PATH is a directory without libonnxruntime.so*".into(),
            });
        }
        if !p.is_file() {
            return Err(PerceptionError::RuntimeMissing {
                path: Some(p),
                reason: "ORT_DYLIB_PATH names no file".into(),
            });
        }
        return Ok(p);
    }
    for dir in wheel_dirs() {
        if let Some(p) = lib_in(&dir) {
            return Ok(p);
        }
    }
    Err(PerceptionError::RuntimeMissing {
        path: None,
        reason: "ORT_DYLIB_PATH is unset and no onnxruntime wheel was found in python3's \
                 site-packages"
            .into(),
    })
}

fn lib_in(dir: &Path) -> Option<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("libonnxruntime.so") || n == "libonnxruntime.dylib")
        })
        .filter(|p| p.is_file())
        .collect();
    // The plain name sorts first, then the versioned ones.
    found.sort();
    found.into_iter().next()
}

fn wheel_dirs() -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> = Vec::new();
    if let Ok(out) = std::process::Command::new("python3")
        .args([
            "-c",
            "import site, sys; print('\\n'.join(site.getsitepackages() + [site.getusersitepackages()]))",
        ])
        .stderr(std::process::Stdio::null())
        .output()
    {
        if out.status.success() {
            roots.extend(
                String::from_utf8_lossy(&out.stdout)
                    .lines()
                    .filter(|l| !l.is_empty())
                    .map(PathBuf::from),
            );
        }
    }
    for prefix in ["/usr/local/lib", "/usr/lib"] {
        if let Ok(rd) = std::fs::read_dir(prefix) {
            for e in rd.flatten() {
                let n = e.file_name();
                if n.to_string_lossy().starts_with("python3") {
                    roots.push(e.path().join("site-packages"));
                    roots.push(e.path().join("dist-packages"));
                }
            }
        }
    }
    roots
        .into_iter()
        .map(|r| r.join("onnxruntime").join("capi"))
        .filter(|d| d.is_dir())
        .collect()
}

/// Finds, opens and checks the library, then hands it to ort (once per
/// process; later calls return the first outcome).
pub fn init() -> Result<PathBuf, PerceptionError> {
    let r = INIT.get_or_init(|| {
        let path = find_library().map_err(|e| e.to_string())?;
        probe(&path).map_err(|e| e.to_string())?;
        let ok = std::panic::catch_unwind(|| ort::init_from(path.to_string_lossy()).commit());
        match ok {
            Ok(Ok(_)) => Ok(path),
            Ok(Err(e)) => Err(format!(
                "ONNX Runtime at {} failed to start: {e}",
                path.display()
            )),
            Err(_) => Err(format!(
                "ONNX Runtime at {} is not usable by this build (it expects ONNX Runtime 1.{} or newer)",
                path.display(),
                ort::MINOR_VERSION
            )),
        }
    });
    r.clone()
        .map_err(|reason| PerceptionError::RuntimeMissing { path: None, reason })
}

/// Opens the library and checks its entry point and version.
fn probe(path: &Path) -> Result<(), PerceptionError> {
    let err = |reason: String| PerceptionError::RuntimeMissing {
        path: Some(path.to_path_buf()),
        reason,
    };
    // SAFETY: loading a shared library runs its initialisers; this is the
    // library ort itself would load, checked here first for a clear error.
    let lib = unsafe { libloading::Library::new(path) }.map_err(|e| err(e.to_string()))?;
    type Base = unsafe extern "C" fn() -> *const ort::sys::OrtApiBase;
    // SAFETY: the symbol's type is the ONNX Runtime C API's.
    let get: libloading::Symbol<Base> = unsafe { lib.get(b"OrtGetApiBase") }
        .map_err(|_| err("not an ONNX Runtime library (no OrtGetApiBase)".into()))?;
    // SAFETY: OrtGetApiBase takes no arguments and returns a static table.
    let base = unsafe { get() };
    if base.is_null() {
        return Err(err("OrtGetApiBase returned nothing".into()));
    }
    // SAFETY: a non-null OrtApiBase from the library holds a valid function.
    let v = unsafe { std::ffi::CStr::from_ptr(((*base).GetVersionString)()) }
        .to_string_lossy()
        .into_owned();
    let minor = v
        .split('.')
        .nth(1)
        .and_then(|m| m.parse::<u32>().ok())
        .unwrap_or(0);
    if minor < ort::MINOR_VERSION {
        return Err(err(format!(
            "version {v} is older than the 1.{} this build needs",
            ort::MINOR_VERSION
        )));
    }
    // Keep it loaded: ort opens the same file again and unloading an ONNX
    // Runtime with live threads is unsafe.
    std::mem::forget(lib);
    Ok(())
}
