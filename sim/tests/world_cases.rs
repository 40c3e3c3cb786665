//! The world case files in `tests/worlds/`: every `valid-*.yaml` loads,
//! every `invalid-*.yaml` fails with the diagnostics in its `.expected`
//! file (the rendered text, exactly).

use std::path::{Path, PathBuf};

fn cases() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/worlds");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    v.sort();
    v
}

fn render(path: &Path) -> Result<(), String> {
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    let text = std::fs::read_to_string(path).unwrap();
    canopy_sim::world::load_str(&name, &text)
        .map(|_| ())
        .map_err(|d| canopy_diag::render_all(&d))
}

#[test]
fn valid_worlds_load() {
    let mut n = 0;
    for p in cases() {
        if p.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("valid-")
        {
            n += 1;
            if let Err(e) = render(&p) {
                panic!("{}:\n{e}", p.display());
            }
        }
    }
    assert!(n >= 2);
}

#[test]
fn invalid_worlds_fail_with_the_expected_diagnostics() {
    let bless = std::env::var_os("BLESS").is_some();
    let mut n = 0;
    for p in cases() {
        if !p
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("invalid-")
        {
            continue;
        }
        n += 1;
        let got = match render(&p) {
            Ok(()) => panic!("{} loaded but should not", p.display()),
            Err(e) => e,
        };
        let exp_path = p.with_extension("expected");
        if bless {
            std::fs::write(&exp_path, &got).unwrap();
            continue;
        }
        let expected = std::fs::read_to_string(&exp_path)
            .unwrap_or_else(|_| panic!("missing {}:\n{got}", exp_path.display()));
        assert_eq!(got, expected, "{}", p.display());
    }
    assert!(n >= 15);
}
