//! The shipped trees, schemas, world and an example scenario, compiled into
//! the binary, so an installed `canopy` (`cargo install`) runs without its
//! source tree and `canopy init` can write a starter project.
//!
//! A tree file names its includes by path, so the embedded trees are
//! written out once into a per-version directory under the system's temp
//! directory when a run needs one and the working directory has no copy.

use std::path::{Path, PathBuf};

/// `(path relative to the repository, contents)` of every shipped tree file
/// and the tree-language schema beside them.
pub const TREES: &[(&str, &str)] = &[
    (
        "trees/shopping_mission.yaml",
        include_str!("../trees/shopping_mission.yaml"),
    ),
    (
        "trees/main_controller.yaml",
        include_str!("../trees/main_controller.yaml"),
    ),
    (
        "trees/fetch_one.yaml",
        include_str!("../trees/fetch_one.yaml"),
    ),
    (
        "trees/explore_mission.yaml",
        include_str!("../trees/explore_mission.yaml"),
    ),
    (
        "trees/tree-language.schema.json",
        include_str!("../trees/tree-language.schema.json"),
    ),
];

/// The built-in world, as a file.
pub const WORLD: (&str, &str) = ("worlds/mall.yaml", canopy_sim::MALL_YAML);

/// A scenario for the shopping mission (`canopy test`).
pub const SCENARIO: (&str, &str) = (
    "scenarios/shopping-mission.yaml",
    include_str!("../tests/scenarios/shopping-mission.yaml"),
);

/// The world-file schema, beside the world (its modeline names it).
pub const WORLD_SCHEMA: (&str, &str) = (
    "worlds/world.schema.json",
    include_str!("../sim/worlds/world.schema.json"),
);

/// The scenario-file schema, beside the scenario.
pub const SCENARIO_SCHEMA: (&str, &str) = (
    "scenarios/scenario.schema.json",
    include_str!("../tests/scenarios/scenario.schema.json"),
);

/// The embedded file `rel` (e.g. `trees/shopping_mission.yaml`).
pub fn embedded(rel: &str) -> Option<&'static str> {
    TREES.iter().find(|(p, _)| *p == rel).map(|(_, t)| *t)
}

/// The directory the embedded trees are written into:
/// `<temp>/canopy-<version>-<digest>/`.
fn cache_dir() -> PathBuf {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for (p, t) in TREES {
        h.update(p.as_bytes());
        h.update(t.as_bytes());
    }
    let d = h.finalize();
    let tag: String = d.iter().take(6).map(|b| format!("{b:02x}")).collect();
    std::env::temp_dir().join(format!("canopy-{}-{tag}", env!("CARGO_PKG_VERSION")))
}

/// A real path holding the shipped file `rel`: `rel` itself when it exists
/// relative to the working directory (a clone's root), else the embedded
/// copy written out (with the files it includes). `None` when `rel` is not
/// shipped or cannot be written.
pub fn materialize(rel: &str) -> Option<PathBuf> {
    if Path::new(rel).exists() {
        return Some(PathBuf::from(rel));
    }
    embedded(rel)?;
    let dir = cache_dir();
    for (p, text) in TREES {
        let dst = dir.join(p);
        let same = std::fs::read_to_string(&dst).is_ok_and(|t| t == *text);
        if !same {
            let parent = dst.parent()?;
            std::fs::create_dir_all(parent).ok()?;
            // Written whole then renamed: two runs starting at once never
            // read half a file.
            let tmp = dst.with_extension(format!("tmp{}", std::process::id()));
            std::fs::write(&tmp, text).ok()?;
            std::fs::rename(&tmp, &dst).ok()?;
        }
    }
    Some(dir.join(rel))
}

/// The starter project's README.
const README: &str = "\
# A canopy mission project

Made by `canopy init`. What is here:

- `trees/shopping_mission.yaml`: the shopping mission (parse the order, run
  the MainController); `trees/main_controller.yaml` the controller itself,
  `trees/fetch_one.yaml` and `trees/explore_mission.yaml` two variations.
  Each starts with a `yaml-language-server` modeline, so an editor with the
  YAML language server checks it against `trees/tree-language.schema.json`
  as you type.
- `worlds/mall.yaml`: the simulated mall (the built-in world).
- `scenarios/shopping-mission.yaml`: scripted leaf outcomes and expectations
  for `canopy test`.
- The world and the scenario carry the modeline too, naming
  `worlds/world.schema.json` and `scenarios/scenario.schema.json`
  (`canopy schema --kind world|scenario` prints them).

Try:

    canopy check trees/*.yaml worlds/mall.yaml
    canopy run --tree trees/shopping_mission.yaml --world worlds/mall.yaml
    canopy test trees/shopping_mission.yaml --scenario scenarios/shopping-mission.yaml
    canopy trace show runs/<stamp>/trace.jsonl --status failure
    canopy run --tree trees/fetch_one.yaml --set parse_order.text='two iced coffees'

`canopy nodes` lists every node type with its parameters; `canopy --help`
every command.
";

/// Writes a starter project into `dir` (created; it must be empty or
/// absent). Returns the files written, relative to `dir`.
pub fn init(dir: &Path) -> Result<Vec<String>, String> {
    if dir.exists() {
        let mut entries =
            std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
        if entries.next().is_some() {
            return Err(format!(
                "{} is not empty; canopy init writes a new project into an empty or new directory",
                dir.display()
            ));
        }
    }
    let scenario = SCENARIO.1.replace(
        "(trees/shopping_mission.yaml)",
        "(../trees/shopping_mission.yaml)",
    );
    let mut files: Vec<(&str, String)> =
        TREES.iter().map(|(p, t)| (*p, (*t).to_string())).collect();
    files.push((WORLD.0, WORLD.1.to_string()));
    files.push((SCENARIO.0, scenario));
    // The schemas the world's and the scenario's modelines name.
    files.push((WORLD_SCHEMA.0, WORLD_SCHEMA.1.to_string()));
    files.push((SCENARIO_SCHEMA.0, SCENARIO_SCHEMA.1.to_string()));
    files.push(("README.md", README.to_string()));
    let mut written = Vec::new();
    for (rel, text) in files {
        let dst = dir.join(rel);
        if let Some(parent) = dst.parent() {
            std::fs::create_dir_all(parent)
                .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
        }
        std::fs::write(&dst, text).map_err(|e| format!("cannot write {}: {e}", dst.display()))?;
        written.push(rel.to_string());
    }
    Ok(written)
}
