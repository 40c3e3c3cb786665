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

/// Tick rate of the tree, Hz (docs/architecture.md, "The tick").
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
    /// `--perception onnx`: detections from rendered frames through this
    /// model; `None` (the default) keeps the synthetic boxes.
    pub perception: Option<PerceptionSpec>,
}

/// Why a trace header's `config` does not rebuild a [`MissionConfig`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum HeaderConfigError {
    #[error("the trace header's `config` is not an object")]
    NotAnObject,
    #[error("the trace header's config has no `{0}`")]
    Missing(&'static str),
    /// `value` as recorded.
    #[error("the trace header's config has a bad `{key}`: {value}")]
    Bad { key: &'static str, value: String },
    #[error("the trace header's config has a bad `set` (not a list)")]
    SetNotAList,
    /// An item of the `faults` or `set` list.
    #[error("the trace header's config has a bad {list} entry: {value}")]
    BadEntry { list: &'static str, value: String },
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

    fn from_json(v: &serde_json::Value) -> Result<PerceptionSpec, HeaderConfigError> {
        let bad = || HeaderConfigError::Bad {
            key: "perception",
            value: v.to_string(),
        };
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
            set: Vec::new(),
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
            "llm_url": self.llm_url.as_deref().map(redact_url),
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
        // Only pixel-path runs carry the key: default traces are unchanged.
        if let (Some(p), Some(o)) = (&self.perception, v.as_object_mut()) {
            o.insert("perception".into(), p.to_json());
        }
        v
    }

    /// Rebuilds a configuration from a trace header's `config`.
    pub fn from_json(v: &serde_json::Value) -> Result<MissionConfig, HeaderConfigError> {
        use HeaderConfigError::Missing;
        let obj = v.as_object().ok_or(HeaderConfigError::NotAnObject)?;
        let s = |k: &str| obj.get(k).and_then(|x| x.as_str()).map(str::to_string);
        let tree = s("tree").ok_or(Missing("tree"))?;
        let world = match s("world") {
            None => return Err(Missing("world")),
            Some(w) if w == BUILTIN_WORLD => None,
            Some(w) => Some(PathBuf::from(w)),
        };
        let order = s("order").ok_or(Missing("order"))?;
        let policy = match s("policy").as_deref() {
            Some("rule") => PolicyChoice::Rule,
            Some("graph") => PolicyChoice::Graph,
            Some("llm") => PolicyChoice::Llm,
            other => {
                return Err(HeaderConfigError::Bad {
                    key: "policy",
                    value: format!("{other:?}"),
                })
            }
        };
        let seed = obj
            .get("seed")
            .and_then(|x| x.as_u64())
            .ok_or(Missing("seed"))?;
        let mut faults = Vec::new();
        if let Some(list) = obj.get("faults").and_then(|x| x.as_array()) {
            for f in list {
                let pair = f.as_array().filter(|a| a.len() == 2);
                let (Some(name), Some(val)) = (
                    pair.and_then(|a| a[0].as_str()),
                    pair.and_then(|a| a[1].as_f64()),
                ) else {
                    return Err(HeaderConfigError::BadEntry {
                        list: "fault",
                        value: f.to_string(),
                    });
                };
                faults.push((name.to_string(), val));
            }
        }
        let mut set = Vec::new();
        if let Some(list) = obj.get("set") {
            let Some(items) = list.as_array() else {
                return Err(HeaderConfigError::SetNotAList);
            };
            for i in items {
                let Some(s) = i.as_str() else {
                    return Err(HeaderConfigError::BadEntry {
                        list: "`set`",
                        value: i.to_string(),
                    });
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
            perception: match obj.get("perception") {
                None | Some(serde_json::Value::Null) => None,
                Some(p) => Some(PerceptionSpec::from_json(p)?),
            },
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

/// A URL as it may be recorded (trace header, messages): the userinfo of
/// `scheme://user:KEY@host` and the values of query parameters that carry
/// secrets (`api_key`, `key`, `token`, `sig`, ...) become `<redacted>`.
pub fn redact_url(url: &str) -> String {
    const MARK: &str = "<redacted>";
    let (body, fragment) = match url.find('#') {
        Some(i) => url.split_at(i),
        None => (url, ""),
    };
    let (head, query) = match body.find('?') {
        Some(i) => (&body[..i], Some(&body[i + 1..])),
        None => (body, None),
    };
    let mut out = String::with_capacity(url.len());
    match head.find("://") {
        Some(a) => {
            let rest = &head[a + 3..];
            let auth_end = rest.find('/').unwrap_or(rest.len());
            let (auth, path) = rest.split_at(auth_end);
            out.push_str(&head[..a + 3]);
            match auth.rfind('@') {
                Some(at) => {
                    out.push_str(MARK);
                    out.push_str(&auth[at..]);
                }
                None => out.push_str(auth),
            }
            out.push_str(path);
        }
        None => out.push_str(head),
    }
    if let Some(q) = query {
        out.push('?');
        for (i, pair) in q.split('&').enumerate() {
            if i > 0 {
                out.push('&');
            }
            match pair.split_once('=') {
                Some((k, _)) if secret_param(k) => {
                    out.push_str(k);
                    out.push('=');
                    out.push_str(MARK);
                }
                _ => out.push_str(pair),
            }
        }
    }
    if !fragment.is_empty() {
        out.push('#');
        out.push_str(MARK);
    }
    out
}

/// Whether a query parameter's name says it carries a credential.
fn secret_param(name: &str) -> bool {
    let n = name.to_ascii_lowercase().replace(['-', '_'], "");
    [
        "key",
        "token",
        "secret",
        "password",
        "passwd",
        "pwd",
        "sig",
        "signature",
        "auth",
        "credential",
        "session",
    ]
    .iter()
    .any(|w| n.contains(w))
        && n != "apiversion"
}

#[cfg(test)]
mod redact_tests {
    use super::redact_url;

    #[test]
    fn credentials_in_userinfo_query_and_fragment_are_redacted() {
        let u = "http://user:KEY123@host:8080/v1/chat?api_key=KEY456&api-version=2024-01&x-goog-signature=S1#tok";
        let r = redact_url(u);
        assert_eq!(
            r,
            "http://<redacted>@host:8080/v1/chat?api_key=<redacted>&api-version=2024-01&x-goog-signature=<redacted>#<redacted>"
        );
        for secret in ["user", "KEY123", "KEY456", "S1", "tok"] {
            assert!(!r.contains(secret), "{secret} in {r}");
        }
    }

    #[test]
    fn plain_urls_are_kept_and_an_at_in_the_path_is_not_userinfo() {
        for u in [
            "http://127.0.0.1:8080/v1",
            "https://host/a@b/c",
            "host:1234",
            "",
        ] {
            assert_eq!(redact_url(u), u);
        }
    }
}
