//! What a mission run is made of: tree, world, order, policy, seed, faults.
//!
//! The same configuration is written into the trace header (`config`), so
//! `canopy replay` can rebuild it from a trace alone.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The original stack's example order (original-stack §4).
pub const DEFAULT_ORDER: &str = "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine";

/// The shipped shopping mission, relative to the repository root.
pub const DEFAULT_TREE: &str = "trees/shopping_mission.yaml";

/// The name the built-in world goes by in configurations and traces.
pub const BUILTIN_WORLD: &str = "builtin:mall";

/// Tick rate of the tree, Hz (DESIGN.md "Runtime semantics").
pub const TICK_HZ: f64 = 20.0;

/// Default bound on simulated time, s.
pub const DEFAULT_MAX_TIME: f64 = 1800.0;

/// Which policy answers `decide_next_action`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum PolicyChoice {
    /// Alg. 4, deterministic, offline.
    #[default]
    Rule,
    /// Shortest paths on the topological map built while driving, offline.
    Graph,
    /// An OpenAI-compatible model, validated, falling back to `rule`.
    Llm,
}

impl PolicyChoice {
    pub fn label(self) -> &'static str {
        match self {
            PolicyChoice::Rule => "rule",
            PolicyChoice::Graph => "graph",
            PolicyChoice::Llm => "llm",
        }
    }
}

/// A mission run's configuration (everything but where files go).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionConfig {
    /// The mission tree file.
    pub tree: PathBuf,
    /// The world file; `None` is the built-in mall.
    pub world: Option<PathBuf>,
    /// The order, in natural language.
    pub order: String,
    pub policy: PolicyChoice,
    /// `--llm-url` (else `CANOPY_LLM_URL`).
    pub llm_url: Option<String>,
    /// `--llm-model` (else `CANOPY_LLM_MODEL`).
    pub llm_model: Option<String>,
    pub seed: u64,
    /// `--fault NAME=VALUE`, in the order given (later wins).
    pub faults: Vec<(String, f64)>,
    /// Start from this semantic map (original format).
    pub map: Option<PathBuf>,
    /// Bound on simulated time, s.
    pub max_time: f64,
    /// Parameter overrides, `PATH.PARAM=VALUE`, in the order given (`--set`;
    /// see `canopy_runtime::loader::overrides`).
    pub set: Vec<String>,
}

impl Default for MissionConfig {
    fn default() -> Self {
        MissionConfig {
            tree: default_tree_path(),
            world: None,
            order: DEFAULT_ORDER.to_string(),
            policy: PolicyChoice::Rule,
            llm_url: None,
            llm_model: None,
            seed: 1,
            faults: Vec::new(),
            map: None,
            max_time: DEFAULT_MAX_TIME,
            set: Vec::new(),
        }
    }
}

impl MissionConfig {
    /// The configuration as the trace header records it.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::json!({
            "tree": self.tree.display().to_string(),
            "world": self.world.as_ref().map_or(BUILTIN_WORLD.to_string(), |p| p.display().to_string()),
            "order": self.order,
            "policy": self.policy.label(),
            "llm_url": self.llm_url,
            "llm_model": self.llm_model,
            "seed": self.seed,
            "faults": self.faults.iter().map(|(k, v)| serde_json::json!([k, v])).collect::<Vec<_>>(),
            "map": self.map.as_ref().map(|p| p.display().to_string()),
            "max_time": self.max_time,
        });
        // Only when given, so traces of runs without overrides keep their header.
        if let (false, Some(o)) = (self.set.is_empty(), v.as_object_mut()) {
            o.insert("set".into(), serde_json::json!(self.set));
        }
        v
    }

    /// Rebuilds a configuration from a trace header's `config`.
    pub fn from_json(v: &serde_json::Value) -> Result<MissionConfig, String> {
        let obj = v
            .as_object()
            .ok_or("the trace header's `config` is not an object")?;
        let s = |k: &str| obj.get(k).and_then(|x| x.as_str()).map(str::to_string);
        let tree = s("tree").ok_or("the trace header's config has no `tree`")?;
        let world = match s("world") {
            None => return Err("the trace header's config has no `world`".into()),
            Some(w) if w == BUILTIN_WORLD => None,
            Some(w) => Some(PathBuf::from(w)),
        };
        let order = s("order").ok_or("the trace header's config has no `order`")?;
        let policy = match s("policy").as_deref() {
            Some("rule") => PolicyChoice::Rule,
            Some("graph") => PolicyChoice::Graph,
            Some("llm") => PolicyChoice::Llm,
            other => {
                return Err(format!(
                    "the trace header's config has a bad `policy`: {other:?}"
                ))
            }
        };
        let seed = obj
            .get("seed")
            .and_then(|x| x.as_u64())
            .ok_or("the trace header's config has no `seed`")?;
        let mut faults = Vec::new();
        if let Some(list) = obj.get("faults").and_then(|x| x.as_array()) {
            for f in list {
                let pair = f.as_array().filter(|a| a.len() == 2);
                let (Some(name), Some(val)) = (
                    pair.and_then(|a| a[0].as_str()),
                    pair.and_then(|a| a[1].as_f64()),
                ) else {
                    return Err(format!(
                        "the trace header's config has a bad fault entry: {f}"
                    ));
                };
                faults.push((name.to_string(), val));
            }
        }
        let mut set = Vec::new();
        if let Some(list) = obj.get("set") {
            let Some(items) = list.as_array() else {
                return Err("the trace header's config has a bad `set` (not a list)".into());
            };
            for i in items {
                let Some(s) = i.as_str() else {
                    return Err(format!(
                        "the trace header's config has a bad `set` entry: {i}"
                    ));
                };
                set.push(s.to_string());
            }
        }
        let max_time = obj
            .get("max_time")
            .and_then(|x| x.as_f64())
            .unwrap_or(DEFAULT_MAX_TIME);
        Ok(MissionConfig {
            tree: PathBuf::from(tree),
            world,
            order,
            policy,
            llm_url: s("llm_url"),
            llm_model: s("llm_model"),
            seed,
            faults,
            map: s("map").map(PathBuf::from),
            max_time,
            set,
        })
    }
}

/// `trees/shopping_mission.yaml` relative to the working directory when it
/// exists there (a clone's root), else the copy compiled into the binary.
pub fn default_tree_path() -> PathBuf {
    shipped(DEFAULT_TREE)
}

/// A shipped file (`trees/...`) relative to the working directory when it
/// exists there, else the copy compiled into the binary (written out once,
/// see [`crate::shipped::materialize`]); a file canopy does not ship is
/// returned as given, for the loader to report.
pub fn shipped(rel: &str) -> PathBuf {
    crate::shipped::materialize(rel).unwrap_or_else(|| Path::new(rel).to_path_buf())
}
