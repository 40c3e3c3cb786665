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
    /// An OpenAI-compatible model, validated, falling back to `rule`.
    Llm,
}

impl PolicyChoice {
    pub fn label(self) -> &'static str {
        match self {
            PolicyChoice::Rule => "rule",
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
    /// `--perception onnx`: detections from rendered frames through this
    /// model; `None` (the default) keeps the synthetic boxes.
    pub perception: Option<PerceptionSpec>,
}

/// The pixel path's model and thresholds (docs/perception.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerceptionSpec {
    /// A YOLO11 ONNX detect model.
    pub model: PathBuf,
    /// Class names instead of the model's `names` metadata.
    pub labels: Option<PathBuf>,
    /// Confidence threshold.
    pub conf: f32,
    /// NMS IoU threshold.
    pub iou: f64,
}

impl PerceptionSpec {
    fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "model": self.model.display().to_string(),
            "labels": self.labels.as_ref().map(|p| p.display().to_string()),
            "conf": self.conf,
            "iou": self.iou,
        })
    }

    fn from_json(v: &serde_json::Value) -> Result<PerceptionSpec, String> {
        let bad = || format!("the trace header's config has a bad `perception`: {v}");
        let model = v.get("model").and_then(|x| x.as_str()).ok_or_else(bad)?;
        Ok(PerceptionSpec {
            model: PathBuf::from(model),
            labels: v.get("labels").and_then(|x| x.as_str()).map(PathBuf::from),
            conf: v.get("conf").and_then(|x| x.as_f64()).ok_or_else(bad)? as f32,
            iou: v.get("iou").and_then(|x| x.as_f64()).ok_or_else(bad)?,
        })
    }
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
            perception: None,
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
        // Only pixel-path runs carry the key: default traces are unchanged.
        if let (Some(p), Some(o)) = (&self.perception, v.as_object_mut()) {
            o.insert("perception".into(), p.to_json());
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
            perception: match obj.get("perception") {
                None | Some(serde_json::Value::Null) => None,
                Some(p) => Some(PerceptionSpec::from_json(p)?),
            },
        })
    }
}

/// `trees/shopping_mission.yaml` relative to the working directory when it
/// exists there (a clone's root), else the copy in this source tree.
pub fn default_tree_path() -> PathBuf {
    shipped(DEFAULT_TREE)
}

/// A shipped file (`trees/...`) relative to the working directory when it
/// exists there, else in the source tree canopy was built from.
pub fn shipped(rel: &str) -> PathBuf {
    let here = Path::new(rel);
    if here.exists() {
        return here.to_path_buf();
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}
