//! Feeds arbitrary bytes to the tree loader: it must return diagnostics or
//! a tree set, never panic or hang.
#![no_main]

#[path = "../../tests/loader_support/mod.rs"]
mod loader_support;

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(file) = canopy_diag::SourceFile::from_bytes(Path::new("fuzz.yaml"), data.to_vec())
    else {
        return;
    };
    let reg = loader_support::registry();
    if let Err(diags) = canopy_runtime::loader::load_source(file, &reg) {
        for d in &diags {
            let _ = d.render();
        }
    }
});
