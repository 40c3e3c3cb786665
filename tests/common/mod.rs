//! Helpers the root tests share: the built binary, run from the
//! repository root with no LLM endpoint, key or colour setting from the
//! caller's environment (a test that wants one sets it), and its output as
//! text; whole missions through the library API and generated malls.
#![allow(dead_code)]

use canopy::mission::{run_mission, MissionConfig, Outcome, RunOptions, Summary};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (the package's manifest directory).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `rel` under the repository root, as a command-line argument.
pub fn repo_path(rel: &str) -> String {
    repo().join(rel).display().to_string()
}

/// `canopy ARGS`, ready to run from the repository root.
pub fn command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_canopy"));
    c.args(args)
        .current_dir(repo())
        .env_remove("CANOPY_LLM_URL")
        .env_remove("CANOPY_LLM_API_KEY")
        .env_remove("OPENAI_API_KEY")
        // Plain output whatever the caller's terminal settings.
        .env_remove("CLICOLOR_FORCE")
        .env_remove("NO_COLOR");
    c
}

/// `canopy ARGS` run from `dir` (the repository root when `None`).
pub fn canopy_in(dir: Option<&Path>, args: &[&str]) -> Output {
    let mut c = command(args);
    if let Some(d) = dir {
        c.current_dir(d);
    }
    c.output().expect("run canopy")
}

/// `canopy ARGS` run from the repository root.
pub fn canopy(args: &[&str]) -> Output {
    canopy_in(None, args)
}

/// Output bytes as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A whole mission through the library API; one that does not start fails
/// the test.
pub fn mission(cfg: MissionConfig, opts: RunOptions) -> Summary {
    match run_mission(cfg, opts) {
        Ok(Outcome { summary, .. }) => summary,
        Err(e) => panic!("the mission did not start: {e}"),
    }
}

/// A generated mall (`canopy world gen --rows R --cols C --seed S`) written
/// to `dir/` (see [`generated_world_of`]).
pub fn generated_world(dir: &Path, rows: usize, cols: usize, seed: u64) -> PathBuf {
    generated_world_of(dir, &canopy_sim::gen::GenParams::new(rows, cols, seed))
}

/// [`generated_world`] with any generator settings (spacing, corridor
/// width), written to `dir/grid_RxC_seedS_SPACING_CORRIDOR.yaml`.
pub fn generated_world_of(dir: &Path, gen: &canopy_sim::gen::GenParams) -> PathBuf {
    let (rows, cols, seed) = (gen.rows, gen.cols, gen.seed);
    let yaml = canopy_sim::gen::generate_yaml(gen)
        .unwrap_or_else(|e| panic!("generated mall {rows}x{cols} seed {seed}: {e:?}"));
    let path = dir.join(format!(
        "grid_{rows}x{cols}_seed{seed}_{}_{}.yaml",
        gen.spacing, gen.corridor
    ));
    std::fs::write(&path, yaml).expect("write the generated mall");
    path
}
