//! `canopy decide`: print the decision a policy makes at one junction.
//!
//! The first line is the decision in the original `/next_controller_action`
//! form (`right---pharmacy`), the second the reason. `--json` prints
//! `{"direction", "target", "code", "reason", "junction", "policy"}` instead
//! (with `--policy graph`, also `"plan"`: goal, path, cost).
//!
//! `--policy graph` plans on a topological map: `--topo FILE`, else the
//! `topo_map.json` beside `--map` when it exists, else the one built from
//! `--history` (driven transitions), else none (paths through untried
//! branches only). Its reason gives the goal, the path and why.
//! Exit 2 on bad input (missing or malformed files, unknown junction,
//! unknown policy, an order with nothing in it).

use canopy_nodes::domain::Order;
use canopy_nodes::history::{self, HistoryFacts};
use canopy_nodes::llm::{LlmConfig, LlmLog, LlmPolicy, LlmServices, LlmSettings};
use canopy_nodes::order::{order_from_json_str, parse_order_text, read_order_file};
use canopy_nodes::policy::{self, Decision, DecisionInput, GraphPolicy, Policy};
use canopy_nodes::semantic_map::{JunctionRecord, SemanticMap};
use canopy_nodes::topo_map::TopoMap;
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::task::Poll;

/// Print the decision a policy makes at one junction.
#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  canopy decide --map runs/last/semantic_map.json --junction 3 --order \"two burgers\"\n\nExit codes: 0 a decision was printed, 2 bad input."
)]
pub struct Cmd {
    /// The semantic map (`semantic_map.json`, the original format).
    #[arg(long, value_name = "FILE")]
    pub map: PathBuf,
    /// The junction the robot stands at: `junction_3`, `junction 3` or `3`.
    #[arg(long, value_name = "NAME")]
    pub junction: String,
    /// An order file (`{"hamburger": 3, ...}`) if the path exists, inline
    /// order JSON if it starts with `{`, else order text parsed by the rule
    /// parser ("two burgers and a latte").
    #[arg(long, value_name = "FILE|TEXT")]
    pub order: String,
    /// History: the original text log or a `history.jsonl`.
    #[arg(long, value_name = "FILE")]
    pub history: Option<PathBuf>,
    /// The policy: `rule`, `graph` (shortest paths on the topological
    /// map), or `llm` (an OpenAI-compatible endpoint; falls back to `rule`,
    /// with a note, when none is configured).
    #[arg(long, default_value = "rule")]
    pub policy: String,
    /// The topological map for `--policy graph` [default: `topo_map.json`
    /// beside `--map`, else built from `--history`].
    #[arg(long, value_name = "FILE")]
    pub topo: Option<PathBuf>,
    /// LLM base URL (`--policy llm`), e.g. `http://localhost:11434/v1`;
    /// default: `CANOPY_LLM_URL`. The key comes from `CANOPY_LLM_API_KEY`
    /// or `OPENAI_API_KEY`.
    #[arg(long, value_name = "URL")]
    pub llm_url: Option<String>,
    /// LLM model name (`--policy llm`); default: `CANOPY_LLM_MODEL`.
    #[arg(long, value_name = "NAME")]
    pub llm_model: Option<String>,
    /// Print JSON instead of two lines.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: Cmd) -> ExitCode {
    match decide(&cmd) {
        Ok(out) => {
            println!("{out}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// A policy this command can run.
enum Chosen {
    Sync(Box<dyn Policy + Send>),
    /// `llm` with an endpoint: started, then polled here (off any tick).
    Llm(LlmPolicy),
}

impl Chosen {
    fn name(&self) -> &str {
        match self {
            Chosen::Sync(p) => p.name(),
            Chosen::Llm(_) => "llm",
        }
    }

    fn decide(&mut self, input: &DecisionInput) -> Result<Decision, String> {
        match self {
            Chosen::Sync(p) => p.decide(input).map_err(|e| e.to_string()),
            Chosen::Llm(p) => {
                let mut pending = p.start(input, 0.0);
                loop {
                    if let Poll::Ready(o) = pending.poll() {
                        return o.decision.map_err(|e| e.to_string());
                    }
                    std::thread::sleep(std::time::Duration::from_millis(5));
                }
            }
        }
    }
}

/// Builds the named policy. New policies add an arm here.
fn make_policy(name: &str, cmd: &Cmd) -> Result<Chosen, String> {
    if name == "llm" {
        return make_llm_policy(cmd);
    }
    policy::builtin(name)
        .map(Chosen::Sync)
        .ok_or_else(|| format!("unknown policy {name:?} (available: rule, graph, llm)"))
}

/// `--policy llm`: the endpoint from the flags over the environment; none
/// configured → the rule policy, with a note on stderr.
fn make_llm_policy(cmd: &Cmd) -> Result<Chosen, String> {
    let settings = LlmSettings {
        url: cmd.llm_url.clone(),
        model: cmd.llm_model.clone(),
        ..LlmSettings::default()
    };
    let services = match LlmConfig::from_env_and(&settings).map_err(|e| e.to_string())? {
        Some(cfg) => LlmServices::new(Some(cfg), LlmLog::memory()).map_err(|e| e.to_string())?,
        None => {
            eprintln!("note: {}", LlmServices::offline().describe());
            return policy::builtin("rule")
                .map(Chosen::Sync)
                .ok_or_else(|| "the rule policy is missing".into());
        }
    };
    eprintln!("note: {}", services.describe());
    Ok(Chosen::Llm(services.policy()))
}

fn find_junction<'m>(
    map: &'m SemanticMap,
    name: &str,
    path: &Path,
) -> Result<&'m JunctionRecord, String> {
    let trimmed = name.trim();
    let canonical = match trimmed
        .strip_prefix("junction")
        .map(|r| r.trim_start_matches(['_', ' ']))
        .unwrap_or(trimmed)
        .parse::<u32>()
    {
        Ok(n) => format!("junction_{n}"),
        Err(_) => trimmed.to_string(),
    };
    if let Some(j) = map.get(&canonical) {
        return Ok(j);
    }
    let hint = match map.suggest(trimmed) {
        Some(s) => format!("; did you mean {s}?"),
        None if map.is_empty() => "; the map is empty".to_string(),
        None => format!(
            "; known: {}",
            map.junctions
                .iter()
                .map(|j| j.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    Err(format!(
        "junction {name:?} is not in {}{hint}",
        path.display()
    ))
}

fn load_order(arg: &str) -> Result<Order, String> {
    let p = Path::new(arg);
    // Anything that exists is a file to read, under the input limits (a
    // device or a directory is refused there, not parsed as order text).
    if std::fs::metadata(p).is_ok() {
        return read_order_file(p).map_err(|e| e.to_string());
    }
    if arg.trim_start().starts_with('{') {
        // Inline order-file JSON.
        return order_from_json_str(arg, Path::new("--order")).map_err(|e| e.to_string());
    }
    let parsed = parse_order_text(arg).map_err(|e| format!("order {arg:?}: {e}"))?;
    if !parsed.unknown.is_empty() {
        eprintln!(
            "note: order items not understood: {}",
            parsed.unknown.join(", ")
        );
    }
    for c in &parsed.clamped {
        eprintln!("note: {} {} clamped to 20", c.requested, c.item);
    }
    Ok(parsed.order)
}

/// The topological map `--policy graph` plans on (module docs).
fn load_topo(cmd: &Cmd) -> Result<TopoMap, String> {
    if let Some(p) = &cmd.topo {
        return TopoMap::load(p).map_err(|e| e.to_string());
    }
    let beside = TopoMap::path_beside(&cmd.map);
    if beside.is_file() {
        return TopoMap::load(&beside).map_err(|e| e.to_string());
    }
    match &cmd.history {
        Some(p) => {
            let log = history::read_any(p).map_err(|e| e.to_string())?;
            Ok(TopoMap::from_events(&log.events))
        }
        None => Ok(TopoMap::new()),
    }
}

fn load_facts(path: &Path) -> Result<HistoryFacts, String> {
    let log = history::read_any(path).map_err(|e| e.to_string())?;
    if let Some(w) = log.warnings.first() {
        eprintln!(
            "warning: {}: {} line(s) skipped (first: line {}: {})",
            path.display(),
            log.warnings.len(),
            w.line,
            w.message
        );
    }
    Ok(HistoryFacts::from_events(&log.events))
}

fn decide(cmd: &Cmd) -> Result<String, String> {
    let map = SemanticMap::load(&cmd.map).map_err(|e| e.to_string())?;
    let junction = find_junction(&map, &cmd.junction, &cmd.map)?.clone();
    let order = load_order(&cmd.order)?;
    let facts = match &cmd.history {
        Some(p) => load_facts(p)?,
        None => HistoryFacts::default(),
    };
    let input = DecisionInput {
        order,
        junction,
        map,
        facts,
        pose: None,
    };
    let (mut policy, plan) = if cmd.policy == "graph" {
        let g = GraphPolicy::new(load_topo(cmd)?);
        let plan = g.plan(&input).map_err(|e| e.to_string())?;
        (Chosen::Sync(Box::new(g)), plan)
    } else {
        (make_policy(&cmd.policy, cmd)?, None)
    };
    let d = policy.decide(&input)?;
    if cmd.json {
        let mut v = serde_json::json!({
            "direction": d.action.direction.label(),
            "target": d.action.target.label(),
            "code": d.code,
            "reason": d.reason,
            "junction": input.junction.name,
            "policy": policy.name(),
        });
        if let Some(p) = plan {
            v["plan"] = serde_json::to_value(&p).map_err(|e| e.to_string())?;
        }
        Ok(v.to_string())
    } else {
        Ok(format!("{}\n{}", d.action, d.reason))
    }
}
