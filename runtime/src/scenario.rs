//! Scenarios: tick a tree with chosen leaves replaced by scripted outcomes,
//! record the trace, and check expectations. This is `canopy test`'s
//! engine; the format is documented in `docs/scenarios.md`.
//!
//! ```yaml
//! tree: main                 # optional: which tree of the file
//! rate_hz: 20
//! max_ticks: 2000            # and/or max_time (seconds)
//! seed: 1
//! blackboard: { policy: rule }
//! substitute:
//!   - match: { path: "sequence[0] > explore_until_tag" }
//!     script: [running, running, success]
//!   - match: { leaf: decide_next_action }
//!     running_for: 3
//!     then: success
//!     writes: { next_action: "left---cafe" }
//! expect:
//!   status: success
//!   reached: ["pickup"]
//!   halted: ["explore_until_tag"]
//!   ticks_at_most: 500
//! ```
//!
//! The engine is generic over the environment `C`: the caller passes the
//! real registry and environment; matched leaves are built as
//! [`ScriptedLeaf`]s, every other leaf runs for real.

// Diagnostics travel only on the error path of reading a scenario; boxing
// them would buy nothing measurable.
#![allow(clippy::result_large_err)]

use crate::exec::{RunEnd, Runner, Step, TickOutcome, TraceMeta, Tree};
use crate::ir::Value;
use crate::leaf::{BuildError, Ctx, Leaf, LeafConfig, Status};
use crate::registry::{BbType, Registry};
use crate::trace::analyze::{normalize_path, resolve_path, LookupError};
use crate::trace::writer::{TickView, TraceSink};
use crate::trace::{EndRecord, Header};
use canopy_diag::{did_you_mean, quoted_list, Diagnostic, Fields, SourceFile, Span, Yaml};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Ticks run when a scenario gives neither `max_ticks` nor `max_time`.
pub const DEFAULT_MAX_TICKS: u64 = 10_000;

/// Top-level keys of a scenario file.
pub const TOP_LEVEL_KEYS: &[&str] = &[
    "tree",
    "rate_hz",
    "max_ticks",
    "max_time",
    "seed",
    "blackboard",
    "substitute",
    "expect",
];

pub(crate) const SUBSTITUTE_KEYS: &[&str] = &["match", "script", "running_for", "then", "writes"];
pub(crate) const MATCH_KEYS: &[&str] = &["path", "leaf"];
pub(crate) const EXPECT_KEYS: &[&str] = &[
    "status",
    "reached",
    "not_reached",
    "halted",
    "not_halted",
    "ticks_at_most",
    "ticks_at_least",
    "blackboard",
];
pub(crate) const STATUS_WORDS: &[&str] = &["success", "failure", "running"];
pub(crate) const FINAL_WORDS: &[&str] = &["success", "failure", "running", "error"];

/// A value with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Spanned<T> {
    pub value: T,
    pub span: Span,
}

/// Which leaves a substitution replaces.
#[derive(Clone, Debug, PartialEq)]
pub enum Matcher {
    /// The one leaf with this path (exact, or a unique ` > `-suffix).
    Path(String),
    /// Every leaf of this registered type.
    Leaf(String),
}

/// What a scripted leaf returns.
#[derive(Clone, Debug, PartialEq)]
pub enum Script {
    /// One status per tick of the leaf over the whole run (activations and
    /// halts do not rewind it); the last one repeats.
    Tape(Vec<Status>),
    /// Per activation: Running for `ticks` ticks, then `then`.
    RunningFor { ticks: u32, then: Status },
}

/// One `substitute:` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Substitution {
    pub matcher: Matcher,
    /// The span of the `match:` value, for diagnostics.
    pub match_span: Span,
    pub script: Script,
    /// Blackboard writes when the leaf finishes (Success or Failure): the
    /// key is one of the leaf's port names or a blackboard key.
    pub writes: Vec<(Spanned<String>, Value)>,
}

/// The final status a scenario may expect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FinalStatus {
    Success,
    Failure,
    /// Still running when the tick or time limit was reached.
    Running,
    /// A tick raised an error (exclusive-channel violation, leaf failure).
    Error,
}

impl FinalStatus {
    pub fn word(self) -> &'static str {
        match self {
            FinalStatus::Success => "success",
            FinalStatus::Failure => "failure",
            FinalStatus::Running => "running",
            FinalStatus::Error => "error",
        }
    }
}

/// The `expect:` section.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Expectations {
    pub status: Option<Spanned<FinalStatus>>,
    /// Nodes ticked at least once.
    pub reached: Vec<Spanned<String>>,
    /// Nodes never ticked.
    pub not_reached: Vec<Spanned<String>>,
    /// Nodes halted at least once during the run (halts by the end of the
    /// run itself, at the tick limit, do not count).
    pub halted: Vec<Spanned<String>>,
    pub not_halted: Vec<Spanned<String>>,
    pub ticks_at_most: Option<Spanned<u64>>,
    pub ticks_at_least: Option<Spanned<u64>>,
    /// Final blackboard values, compared as the trace writes them (JSON).
    pub blackboard: Vec<(Spanned<String>, serde_json::Value)>,
}

impl Expectations {
    fn count(&self) -> usize {
        self.status.is_some() as usize
            + self.reached.len()
            + self.not_reached.len()
            + self.halted.len()
            + self.not_halted.len()
            + self.ticks_at_most.is_some() as usize
            + self.ticks_at_least.is_some() as usize
            + self.blackboard.len()
    }
}

/// A parsed scenario file.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub source: Arc<SourceFile>,
    pub tree: Option<Spanned<String>>,
    pub rate_hz: f64,
    pub max_ticks: Option<u64>,
    pub max_time: Option<f64>,
    pub seed: u64,
    /// Initial blackboard entries, converted by each entry's port type.
    pub blackboard: Vec<(Spanned<String>, Value)>,
    pub substitute: Vec<Substitution>,
    pub expect: Expectations,
}

// ---------------------------------------------------------------- parse

fn yaml_value(file: &SourceFile, y: &Yaml, what: &str) -> Result<Value, Diagnostic> {
    let Some(s) = y.as_scalar() else {
        return Err(canopy_diag::wrong_type(
            file,
            y,
            what,
            "a scalar (bool, number or string)",
        ));
    };
    if s.quoted {
        return Ok(Value::Str(s.raw.clone()));
    }
    if let Some(b) = s.as_bool() {
        return Ok(Value::Bool(b));
    }
    if let Some(i) = s.as_i64() {
        return Ok(Value::Int(i));
    }
    if let Some(f) = s.as_f64() {
        return Ok(Value::Float(f));
    }
    if s.is_null() {
        return Err(canopy_diag::wrong_type(file, y, what, "a value"));
    }
    Ok(Value::Str(s.raw.clone()))
}

fn yaml_json(y: &Yaml) -> serde_json::Value {
    use canopy_diag::YamlKind;
    match &y.kind {
        YamlKind::Map(m) => serde_json::Value::Object(
            m.iter()
                .map(|(k, v)| (k.text.clone(), yaml_json(v)))
                .collect(),
        ),
        YamlKind::Seq(s) => serde_json::Value::Array(s.iter().map(yaml_json).collect()),
        YamlKind::Scalar(s) => {
            if s.quoted {
                serde_json::Value::String(s.raw.clone())
            } else if s.is_null() {
                serde_json::Value::Null
            } else if let Some(b) = s.as_bool() {
                serde_json::Value::Bool(b)
            } else if let Some(i) = s.as_i64() {
                serde_json::Value::from(i)
            } else if let Some(f) = s.as_f64().and_then(serde_json::Number::from_f64) {
                serde_json::Value::Number(f)
            } else {
                serde_json::Value::String(s.raw.clone())
            }
        }
    }
}

fn status_word(
    file: &SourceFile,
    y: &Yaml,
    what: &str,
    words: &[&str],
) -> Result<&'static str, Diagnostic> {
    let Some(s) = y.as_str() else {
        return Err(canopy_diag::wrong_type(file, y, what, "a status word"));
    };
    let lower = s.to_ascii_lowercase();
    FINAL_WORDS
        .iter()
        .copied()
        .find(|w| *w == lower && words.contains(w))
        .ok_or_else(|| {
            Diagnostic::error(format!("{what}: `{s}` is not a status"))
                .at(file, y.span)
                .suggest(did_you_mean(s, words.iter().copied()))
                .note(format!("expected one of: {}", quoted_list(words)))
        })
}

fn to_status(w: &str) -> Status {
    match w {
        "success" => Status::Success,
        "failure" => Status::Failure,
        _ => Status::Running,
    }
}

fn spanned_str(
    file: &SourceFile,
    y: &Yaml,
    what: &str,
    diags: &mut Vec<Diagnostic>,
) -> Option<Spanned<String>> {
    match y.as_str() {
        Some(s) => Some(Spanned {
            value: s.to_string(),
            span: y.span,
        }),
        None => {
            diags.push(canopy_diag::wrong_type(file, y, what, "a string"));
            None
        }
    }
}

fn str_list(
    file: &SourceFile,
    f: &mut Fields<'_>,
    key: &str,
    diags: &mut Vec<Diagnostic>,
) -> Vec<Spanned<String>> {
    f.opt_seq(key)
        .unwrap_or_default()
        .iter()
        .filter_map(|y| spanned_str(file, y, &format!("`{key}` entry"), diags))
        .collect()
}

/// Mapping entries as `(key, value)` pairs, reporting a non-mapping.
fn map_entries<'a>(
    file: &SourceFile,
    y: Option<&'a Yaml>,
    what: &str,
    diags: &mut Vec<Diagnostic>,
) -> &'a [(canopy_diag::Key, Yaml)] {
    match y {
        None => &[],
        Some(y) if y.is_null() => &[],
        Some(y) => match y.as_map() {
            Some(m) => m,
            None => {
                diags.push(canopy_diag::wrong_type(file, y, what, "a mapping"));
                &[]
            }
        },
    }
}

impl Scenario {
    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, Vec<Diagnostic>> {
        let file = SourceFile::read(path)
            .map_err(|e| vec![Diagnostic::error(e.to_string()).in_file(path)])?;
        Scenario::parse(file)
    }

    /// Parses scenario text; every problem is a located diagnostic.
    pub fn parse(file: Arc<SourceFile>) -> Result<Scenario, Vec<Diagnostic>> {
        let doc = canopy_diag::yaml::parse(&file).map_err(|d| vec![d])?;
        let mut diags = Vec::new();
        let mut f = Fields::new(&file, &doc, TOP_LEVEL_KEYS).path("scenario");
        let tree = f
            .get("tree")
            .and_then(|y| spanned_str(&file, y, "`tree`", &mut diags));
        let rate_hz = f
            // A tick period above 100 s is no control rate; 1e-300 Hz made
            // the embedder step its simulator ~1e302 times per tick.
            .opt_f64_in("rate_hz", Some(MIN_RATE_HZ), Some(10_000.0))
            .unwrap_or(20.0);
        let max_ticks = f.opt_i64_in("max_ticks", Some(1), None).map(|v| v as u64);
        let max_time = f.opt_f64_in("max_time", Some(0.0), Some(1e9));
        let seed = f.opt_i64_in("seed", Some(0), None).unwrap_or(0) as u64;
        let blackboard = map_entries(&file, f.get("blackboard"), "`blackboard`", &mut diags)
            .iter()
            .filter_map(|(k, v)| {
                let what = format!("blackboard entry `{}`", k.text);
                match yaml_value(&file, v, &what) {
                    Ok(val) => Some((
                        Spanned {
                            value: k.text.clone(),
                            span: k.span,
                        },
                        val,
                    )),
                    Err(d) => {
                        diags.push(d);
                        None
                    }
                }
            })
            .collect();
        let substitute = f
            .opt_seq("substitute")
            .unwrap_or_default()
            .iter()
            .enumerate()
            .filter_map(|(i, y)| parse_substitution(&file, y, i, &mut diags))
            .collect();
        let expect = match f.get("expect") {
            Some(y) => parse_expect(&file, y, &mut diags),
            None => Expectations::default(),
        };
        diags.extend(f.finish());
        if !diags.is_empty() {
            canopy_diag::sort_dedup(&mut diags);
            return Err(diags);
        }
        Ok(Scenario {
            source: file,
            tree,
            rate_hz,
            max_ticks,
            max_time,
            seed,
            blackboard,
            substitute,
            expect,
        })
    }

    /// The file the scenario was read from.
    pub fn path(&self) -> &Path {
        &self.source.path
    }

    /// Ticks the run may take: the smaller of `max_ticks` and the ticks
    /// that fit in `max_time` (ticks at 0, 1/rate, ... up to max_time).
    pub fn tick_limit(&self) -> u64 {
        let by_time = self
            .max_time
            .map(|t| (t * self.rate_hz + 1e-9).floor() as u64 + 1);
        match (self.max_ticks, by_time) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => DEFAULT_MAX_TICKS,
        }
    }

    fn diag(&self, span: Span, msg: impl Into<String>) -> Diagnostic {
        Diagnostic::error(msg).at(&self.source, span)
    }
}

fn parse_substitution(
    file: &SourceFile,
    y: &Yaml,
    index: usize,
    diags: &mut Vec<Diagnostic>,
) -> Option<Substitution> {
    let here = format!("scenario > substitute[{index}]");
    let mut f = Fields::new(file, y, SUBSTITUTE_KEYS).path(here.clone());
    let m = f.req("match");
    let matcher = m.and_then(|m| {
        let mut mf = Fields::new(file, m, MATCH_KEYS).path(format!("{here} > match"));
        let path = mf.opt_str("path");
        let leaf = mf.opt_str("leaf");
        let r = match (path, leaf) {
            (Some(p), None) => Some(Matcher::Path(normalize_path(p))),
            (None, Some(l)) => Some(Matcher::Leaf(l.to_string())),
            (Some(_), Some(_)) => {
                mf.push(
                    Diagnostic::error("`match` takes either `path` or `leaf`, not both")
                        .at(file, m.span),
                );
                None
            }
            (None, None) if m.as_map().is_some() => {
                mf.push(
                    Diagnostic::error("`match` needs `path: <node path>` or `leaf: <leaf type>`")
                        .at(file, m.span),
                );
                None
            }
            (None, None) => None,
        };
        diags.extend(mf.finish());
        r
    });
    let script = match (f.get("script"), f.get("running_for")) {
        (Some(s), None) => {
            if f.get("then").is_some() {
                let then = f.get("then").map(|t| t.span).unwrap_or(y.span);
                f.push(
                    Diagnostic::error("`then` goes with `running_for`, not with `script`")
                        .at(file, then),
                );
            }
            match s.as_seq() {
                Some(items) if !items.is_empty() => {
                    let mut tape = Vec::with_capacity(items.len());
                    for it in items {
                        match status_word(file, it, "`script` entry", STATUS_WORDS) {
                            Ok(w) => tape.push(to_status(w)),
                            Err(d) => f.push(d),
                        }
                    }
                    (tape.len() == items.len()).then_some(Script::Tape(tape))
                }
                Some(_) => {
                    f.push(
                        Diagnostic::error("`script` needs at least one status").at(file, s.span),
                    );
                    None
                }
                None => {
                    f.push(canopy_diag::wrong_type(
                        file,
                        s,
                        "`script`",
                        "a list of statuses",
                    ));
                    None
                }
            }
        }
        (None, Some(_)) => {
            let ticks = f.opt_i64_in("running_for", Some(0), Some(u32::MAX as i64));
            let then = match f.get("then") {
                None => Some(Status::Success),
                Some(t) => match status_word(file, t, "`then`", &["success", "failure"]) {
                    Ok(w) => Some(to_status(w)),
                    Err(d) => {
                        f.push(d);
                        None
                    }
                },
            };
            match (ticks, then) {
                (Some(t), Some(then)) => Some(Script::RunningFor {
                    ticks: t as u32,
                    then,
                }),
                _ => None,
            }
        }
        (Some(s), Some(_)) => {
            f.push(
                Diagnostic::error("give either `script` or `running_for`, not both")
                    .at(file, s.span),
            );
            None
        }
        (None, None) => {
            f.push(
                Diagnostic::error(
                    "a substitution needs `script: [statuses...]` or `running_for: N`",
                )
                .at(file, y.head_span()),
            );
            None
        }
    };
    let mut writes = Vec::new();
    for (k, v) in map_entries(file, f.get("writes"), "`writes`", diags) {
        match yaml_value(file, v, &format!("`writes` entry `{}`", k.text)) {
            Ok(val) => writes.push((
                Spanned {
                    value: k.text.clone(),
                    span: k.span,
                },
                val,
            )),
            Err(d) => diags.push(d),
        }
    }
    diags.extend(f.finish());
    Some(Substitution {
        matcher: matcher?,
        match_span: m?.span,
        script: script?,
        writes,
    })
}

fn parse_expect(file: &SourceFile, y: &Yaml, diags: &mut Vec<Diagnostic>) -> Expectations {
    let mut f = Fields::new(file, y, EXPECT_KEYS).path("scenario > expect");
    let status =
        f.get("status")
            .and_then(|s| match status_word(file, s, "`status`", FINAL_WORDS) {
                Ok(w) => Some(Spanned {
                    value: match w {
                        "success" => FinalStatus::Success,
                        "failure" => FinalStatus::Failure,
                        "running" => FinalStatus::Running,
                        _ => FinalStatus::Error,
                    },
                    span: s.span,
                }),
                Err(d) => {
                    diags.push(d);
                    None
                }
            });
    let reached = str_list(file, &mut f, "reached", diags);
    let not_reached = str_list(file, &mut f, "not_reached", diags);
    let halted = str_list(file, &mut f, "halted", diags);
    let not_halted = str_list(file, &mut f, "not_halted", diags);
    let mut ticks_limit = |key: &str| {
        let span = f.get(key).map(|y| y.span)?;
        f.opt_i64_in(key, Some(0), None).map(|v| Spanned {
            value: v as u64,
            span,
        })
    };
    let ticks_at_most = ticks_limit("ticks_at_most");
    let ticks_at_least = ticks_limit("ticks_at_least");
    let blackboard = map_entries(file, f.get("blackboard"), "`blackboard`", diags)
        .iter()
        .map(|(k, v)| {
            (
                Spanned {
                    value: k.text.clone(),
                    span: k.span,
                },
                yaml_json(v),
            )
        })
        .collect();
    diags.extend(f.finish());
    Expectations {
        status,
        reached,
        not_reached,
        halted,
        not_halted,
        ticks_at_most,
        ticks_at_least,
        blackboard,
    }
}

// -------------------------------------------------------- scripted leaf

/// Where a scripted leaf's write goes.
#[derive(Clone, Debug)]
enum WriteTarget {
    /// Resolved at build time from one of the leaf's ports.
    Slot(u32, BbType),
    /// A blackboard key, resolved when first written (checked to exist
    /// before the run starts).
    Key(String),
}

/// A leaf that returns scripted statuses (see [`Script`]) and optionally
/// writes blackboard entries when it finishes.
pub struct ScriptedLeaf {
    script: Script,
    /// Ticks so far: over the run for a tape, per activation for `running_for`.
    n: u64,
    writes: Vec<(WriteTarget, Value)>,
}

impl ScriptedLeaf {
    fn new(sub: &Substitution, cfg: &LeafConfig) -> Result<ScriptedLeaf, BuildError> {
        let mut writes = Vec::new();
        for (k, v) in &sub.writes {
            let target = match cfg.ports.get(&k.value) {
                Some(p) => {
                    let Some(slot) = p.slot else {
                        return Err(BuildError::Port {
                            path: cfg.path.clone(),
                            port: k.value.clone(),
                            message: "is not bound to a blackboard entry".into(),
                        });
                    };
                    if convert(&p.ty, v).is_none() {
                        return Err(BuildError::Port {
                            path: cfg.path.clone(),
                            port: k.value.clone(),
                            message: format!("cannot hold {} (type {})", show(v), p.ty.name),
                        });
                    }
                    WriteTarget::Slot(slot, p.ty)
                }
                None => WriteTarget::Key(k.value.clone()),
            };
            writes.push((target, v.clone()));
        }
        Ok(ScriptedLeaf {
            script: sub.script.clone(),
            n: 0,
            writes,
        })
    }

    fn next(&mut self) -> Status {
        self.n += 1;
        match &self.script {
            Script::Tape(t) => {
                let i = (self.n as usize - 1).min(t.len() - 1);
                t[i]
            }
            Script::RunningFor { ticks, then } => {
                if self.n <= *ticks as u64 {
                    Status::Running
                } else {
                    *then
                }
            }
        }
    }

    fn finish<C>(&self, ctx: &mut Ctx<'_, C>, s: Status) -> Status {
        if s == Status::Running {
            return s;
        }
        for (target, v) in &self.writes {
            let (slot, ty) = match target {
                WriteTarget::Slot(slot, ty) => (*slot, *ty),
                WriteTarget::Key(k) => match ctx.bb.keys.iter().position(|x| x == k) {
                    Some(i) => (i as u32, ctx.bb.types[i]),
                    None => {
                        ctx.fail(format!("scenario write: no blackboard entry `{k}`"));
                        return Status::Failure;
                    }
                },
            };
            if !write_literal(ctx.bb, slot, &ty, v) {
                ctx.fail(format!(
                    "scenario write: {} does not convert to {}",
                    show(v),
                    ty.name
                ));
                return Status::Failure;
            }
        }
        s
    }
}

impl<C> Leaf<C> for ScriptedLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        if matches!(self.script, Script::RunningFor { .. }) {
            self.n = 0;
        }
        let s = self.next();
        self.finish(ctx, s)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        let s = self.next();
        self.finish(ctx, s)
    }
}

fn show(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(f) => f.to_string(),
        Value::Str(s) => format!("\"{s}\""),
    }
}

fn convert(ty: &BbType, v: &Value) -> Option<Box<dyn std::any::Any + Send>> {
    (ty.from_literal?)(v)
}

/// Writes a literal into a slot through the slot type's literal conversion.
fn write_literal(bb: &mut crate::leaf::Blackboard, slot: u32, ty: &BbType, v: &Value) -> bool {
    let Some(b) = convert(ty, v) else {
        return false;
    };
    let i = slot as usize;
    if i >= bb.slots.len() {
        return false;
    }
    bb.slots[i] = Some(b);
    if !bb.written_flag[i] {
        bb.written_flag[i] = true;
        bb.written.push(slot);
    }
    true
}

// --------------------------------------------------------- substitution

/// Per substitution, the paths of the leaves it replaced while the tree was built.
pub type Hits = Arc<Mutex<Vec<Vec<String>>>>;

fn path_matches(pattern: &str, path: &str) -> bool {
    path == pattern
        || (path.ends_with(pattern) && path[..path.len() - pattern.len()].ends_with(" > "))
}

/// Wraps every factory of `base`: a leaf that a substitution matches is
/// built as a [`ScriptedLeaf`] (path matches win over leaf-type matches,
/// the first entry over later ones); any other leaf is built by `base`.
/// The second value records, per substitution, the paths it replaced.
pub fn substitute<C: 'static>(base: Registry<C>, subs: &[Substitution]) -> (Registry<C>, Hits) {
    let base = Arc::new(base);
    let subs: Arc<Vec<Substitution>> = Arc::new(subs.to_vec());
    let hits: Hits = Arc::new(Mutex::new(vec![Vec::new(); subs.len()]));
    let mut reg = Registry::new();
    for spec in base.specs() {
        let name = spec.type_name;
        let (base, subs, hits) = (base.clone(), subs.clone(), hits.clone());
        reg.register(
            spec.clone(),
            Box::new(move |cfg: &LeafConfig| {
                let by_path = subs.iter().position(
                    |s| matches!(&s.matcher, Matcher::Path(p) if path_matches(p, &cfg.path)),
                );
                let by_leaf = || {
                    subs.iter()
                        .position(|s| matches!(&s.matcher, Matcher::Leaf(t) if *t == cfg.type_name))
                };
                if let Some(i) = by_path.or_else(by_leaf) {
                    if let Ok(mut h) = hits.lock() {
                        h[i].push(cfg.path.clone());
                    }
                    return Ok(Box::new(ScriptedLeaf::new(&subs[i], cfg)?) as Box<dyn Leaf<C>>);
                }
                let factory = base.factory(name).ok_or_else(|| BuildError::Other {
                    path: cfg.path.clone(),
                    message: format!("leaf type `{name}` vanished from the registry"),
                })?;
                factory(cfg)
            }),
        );
    }
    (reg, hits)
}

// ------------------------------------------------------------- observer

/// What the engine needs from the trace, gathered as it is written.
#[derive(Debug, Default)]
struct Observed {
    visits: Vec<u64>,
    halts: Vec<u64>,
    bb: BTreeMap<String, serde_json::Value>,
    ticks: u64,
    last_t: f64,
    root_status: Option<Status>,
    end: Option<EndRecord>,
}

/// A trace sink that keeps [`Observed`] and forwards to an optional sink.
struct Observer {
    seen: Arc<Mutex<Observed>>,
    inner: Option<Box<dyn TraceSink>>,
}

impl TraceSink for Observer {
    fn header(&mut self, header: &Header) -> std::io::Result<()> {
        if let Ok(mut o) = self.seen.lock() {
            o.visits = vec![0; header.nodes.len()];
            o.halts = vec![0; header.nodes.len()];
        }
        match &mut self.inner {
            Some(s) => s.header(header),
            None => Ok(()),
        }
    }

    fn tick(&mut self, tick: &TickView<'_>) -> std::io::Result<()> {
        if let Ok(mut o) = self.seen.lock() {
            for &(id, s) in tick.nodes {
                if let Some(v) = o.visits.get_mut(id as usize) {
                    *v += 1;
                }
                if id == 0 {
                    o.root_status = Some(s);
                }
            }
            for &id in tick.halted {
                if let Some(h) = o.halts.get_mut(id as usize) {
                    *h += 1;
                }
            }
            for (k, v) in tick.bb.iter() {
                o.bb.insert(k.to_string(), v);
            }
            o.ticks += 1;
            o.last_t = tick.t;
        }
        match &mut self.inner {
            Some(s) => s.tick(tick),
            None => Ok(()),
        }
    }

    fn end(&mut self, end: &EndRecord) -> std::io::Result<()> {
        if let Ok(mut o) = self.seen.lock() {
            o.end = Some(end.clone());
        }
        match &mut self.inner {
            Some(s) => s.end(end),
            None => Ok(()),
        }
    }
}

// ---------------------------------------------------------------- run

/// One checked expectation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Check {
    /// What was expected, e.g. `status is success`, `reached main > ... > pickup`.
    pub what: String,
    pub passed: bool,
    /// What was seen.
    pub detail: String,
    /// `file:line:col` of the expectation in the scenario.
    pub at: String,
}

/// The outcome of a scenario run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScenarioReport {
    pub scenario: String,
    pub tree: String,
    pub ticks: u64,
    /// Time of the last tick, seconds.
    pub t_last: f64,
    pub status: &'static str,
    /// The tick error, when `status` is `error`.
    pub error: Option<String>,
    /// Per substitution: the leaf paths it replaced.
    pub substituted: Vec<Vec<String>>,
    pub checks: Vec<Check>,
}

impl ScenarioReport {
    /// Whether every expectation held.
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    /// A PASS/FAIL line per expectation and a summary line.
    pub fn render(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "scenario {} on tree `{}`: {} ticks, t = {:.3} s, root {}",
            self.scenario, self.tree, self.ticks, self.t_last, self.status
        );
        if let Some(e) = &self.error {
            let _ = writeln!(out, "  error: {e}");
        }
        for c in &self.checks {
            let _ = writeln!(
                out,
                "{} {}  ({})  [{}]",
                if c.passed { "PASS" } else { "FAIL" },
                c.what,
                c.detail,
                c.at
            );
        }
        let failed = self.checks.iter().filter(|c| !c.passed).count();
        if self.checks.is_empty() {
            let _ = writeln!(out, "no expectations given");
        } else if failed == 0 {
            let _ = writeln!(out, "PASSED: {} expectation(s)", self.checks.len());
        } else {
            let _ = writeln!(
                out,
                "FAILED: {failed} of {} expectation(s)",
                self.checks.len()
            );
        }
        out
    }
}

/// What [`run`] needs besides the scenario.
pub struct RunSetup<'a, C> {
    /// The tree file.
    pub tree_file: &'a Path,
    /// The real leaf registry (substituted leaves are replaced in it).
    pub registry: Registry<C>,
    /// Where the trace goes besides the engine's own observer.
    pub trace: Option<Box<dyn TraceSink>>,
    /// Extra run configuration recorded in the trace header.
    pub config: serde_json::Value,
    /// Blackboard entries the embedding program writes before a real run
    /// (`canopy run` seeds `policy` and `order_text`): written first, for
    /// the keys the tree has, so the scenario sees what a run sees; the
    /// scenario's own `blackboard:` entries then win.
    pub initial_blackboard: Vec<(String, Value)>,
}

/// Loads the tree, substitutes leaves, ticks it on a manual clock at the
/// scenario's rate, and checks the expectations.
///
/// `step` runs after each tick (before the clock advances one period) so
/// the caller can move its environment on (step a simulator). Bad input
/// (tree or scenario) is `Err` with located diagnostics; a run whose
/// expectations fail is `Ok` with failing checks.
pub fn run<C: 'static>(
    scenario: &Scenario,
    setup: RunSetup<'_, C>,
    env: &mut C,
    mut step: impl FnMut(&mut C, &Step),
) -> Result<ScenarioReport, Vec<Diagnostic>> {
    let mut diags = Vec::new();
    // Leaf types must exist before the tree is loaded against them.
    for s in &scenario.substitute {
        if let Matcher::Leaf(t) = &s.matcher {
            if setup.registry.spec(t).is_none() {
                diags.push(
                    scenario
                        .diag(s.match_span, format!("unknown leaf type `{t}`"))
                        .suggest(did_you_mean(t, setup.registry.type_names())),
                );
            }
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    let (registry, hits) = substitute(setup.registry, &scenario.substitute);
    let set = crate::loader::load_file(setup.tree_file, &registry)?;
    let name = match &scenario.tree {
        Some(t) if !set.trees.contains_key(&t.value) => {
            return Err(vec![scenario
                .diag(
                    t.span,
                    format!("no tree `{}` in {}", t.value, setup.tree_file.display()),
                )
                .suggest(did_you_mean(&t.value, set.trees.keys().map(String::as_str)))
                .note(format!(
                    "trees: {}",
                    quoted_list(&set.trees.keys().collect::<Vec<_>>())
                ))]);
        }
        Some(t) => t.value.clone(),
        None => set.main.clone(),
    };
    let mut tree = Tree::build_named(&set, &name, &registry)
        .map_err(|e| vec![Diagnostic::error(e.to_string()).in_file(setup.tree_file)])?;

    let hits: Vec<Vec<String>> = hits.lock().map(|h| h.clone()).unwrap_or_default();
    check_hits(scenario, &tree, &registry, &hits, &mut diags);
    let checks_plan = plan_checks(scenario, &tree, &mut diags);
    for (k, v) in &setup.initial_blackboard {
        let bb = tree.blackboard_mut();
        if let Some(i) = bb.keys().iter().position(|x| x == k) {
            let ty = bb.types()[i];
            write_literal(bb, i as u32, &ty, v);
        }
    }
    init_blackboard(scenario, &mut tree, &mut diags);
    if !diags.is_empty() {
        return Err(diags);
    }

    let seen = Arc::new(Mutex::new(Observed::default()));
    let meta = TraceMeta {
        config: serde_json::json!({
            "scenario": scenario.path().display().to_string(),
            "tree_file": setup.tree_file.display().to_string(),
            "tree": name,
            "max_ticks": scenario.tick_limit(),
            "run": setup.config,
        }),
        seed: scenario.seed,
        rate_hz: scenario.rate_hz,
    };
    let sink = Observer {
        seen: seen.clone(),
        inner: setup.trace,
    };
    tree.set_trace(Box::new(sink), &meta)
        .map_err(|e| vec![Diagnostic::error(format!("cannot write the trace: {e}"))])?;

    let clock = crate::clock::ManualClock::new();
    let runner = match Runner::new(scenario.rate_hz) {
        Some(r) => r.with_max_ticks(scenario.tick_limit()),
        None => {
            return Err(vec![Diagnostic::error(format!(
                "rate_hz {} is not a positive rate",
                scenario.rate_hz
            ))
            .in_file(scenario.path())])
        }
    };
    // A controller tree restarts its root; a scenario runs one pass.
    let mut restarted: Option<Status> = None;
    let result = runner.run(&mut tree, env, &clock, |env, info| {
        if let TickOutcome::Restarting(s) = info.outcome {
            restarted = Some(s);
            return ControlFlow::Break(());
        }
        step(env, info);
        clock.advance(info.period);
        ControlFlow::Continue(())
    });
    drop(tree.take_trace());
    let (status, error) = match (result.as_ref().map(|r| r.end), restarted) {
        (Err(e), _) => (FinalStatus::Error, Some(e.to_string())),
        (Ok(_), Some(s)) | (Ok(RunEnd::Finished(s)), None) => (
            match s {
                Status::Success => FinalStatus::Success,
                Status::Failure => FinalStatus::Failure,
                Status::Running => FinalStatus::Running,
            },
            None,
        ),
        (Ok(_), None) => (FinalStatus::Running, None),
    };
    let seen = match seen.lock() {
        Ok(mut o) => std::mem::take(&mut *o),
        Err(_) => Observed::default(),
    };
    let checks = evaluate(scenario, &tree, &checks_plan, &seen, status);
    Ok(ScenarioReport {
        scenario: scenario.path().display().to_string(),
        tree: name,
        ticks: seen.ticks,
        t_last: seen.last_t,
        status: status.word(),
        error,
        substituted: hits,
        checks,
    })
}

/// Every substitution must replace something; a path names one leaf.
fn check_hits<C>(
    scenario: &Scenario,
    tree: &Tree<C>,
    registry: &Registry<C>,
    hits: &[Vec<String>],
    diags: &mut Vec<Diagnostic>,
) {
    let leaf_paths: Vec<&str> = tree
        .nodes()
        .iter()
        .filter(|n| n.leaf_type.is_some())
        .map(|n| n.path.as_str())
        .collect();
    for (s, hit) in scenario.substitute.iter().zip(hits) {
        match &s.matcher {
            Matcher::Path(p) if hit.is_empty() => {
                let mut d = scenario.diag(
                    s.match_span,
                    format!("no leaf of tree `{}` has the path `{p}`", tree.name()),
                );
                // A control node there? Say so: only leaves can be scripted.
                if let Some(n) = tree.nodes().iter().find(|n| path_matches(p, &n.path)) {
                    d = d.note(format!(
                        "`{}` is a `{}` node; only registered leaves can be substituted",
                        n.path, n.kind
                    ));
                } else {
                    let sugg = canopy_diag::near_paths(&leaf_paths, p);
                    d = d.suggest(sugg.into_iter().next());
                }
                diags.push(d);
            }
            Matcher::Path(p) if hit.len() > 1 => diags.push(
                scenario
                    .diag(
                        s.match_span,
                        format!(
                            "the path `{p}` matches {} leaves; write more of it",
                            hit.len()
                        ),
                    )
                    .note(format!("matches: {}", quoted_list(hit))),
            ),
            Matcher::Leaf(t) if hit.is_empty() => {
                let used: Vec<&str> = tree
                    .nodes()
                    .iter()
                    .filter_map(|n| n.leaf_type.as_deref())
                    .collect();
                let mut d = scenario.diag(
                    s.match_span,
                    format!("tree `{}` has no leaf of type `{t}`", tree.name()),
                );
                d = d.suggest(did_you_mean(t, used.iter().copied()));
                diags.push(d);
            }
            _ => {}
        }
        // A write names a port of the leaf or an existing blackboard entry.
        let ports: Vec<&str> = hit
            .iter()
            .filter_map(|p| tree.node_by_path(p)?.leaf_type.as_deref())
            .filter_map(|t| registry.spec(t))
            .flat_map(|spec| spec.ports.iter().map(|p| p.name))
            .collect();
        for (k, v) in &s.writes {
            let keys = tree.blackboard().keys();
            match keys.iter().position(|x| *x == k.value) {
                Some(i) => {
                    let ty = tree.blackboard().types()[i];
                    if !ports.contains(&k.value.as_str()) && convert(&ty, v).is_none() {
                        diags.push(scenario.diag(
                            k.span,
                            format!(
                                "blackboard entry `{}` has type {}; {} does not convert to it",
                                k.value,
                                ty.name,
                                show(v)
                            ),
                        ));
                    }
                }
                None if ports.contains(&k.value.as_str()) || hit.is_empty() => {}
                None => diags.push(
                    scenario
                        .diag(
                            k.span,
                            format!(
                                "`{}` is neither a port of the leaf nor a blackboard entry",
                                k.value
                            ),
                        )
                        .suggest(did_you_mean(
                            &k.value,
                            ports.iter().copied().chain(keys.iter().map(String::as_str)),
                        )),
                ),
            }
        }
    }
}

/// An expectation with its node resolved.
enum Planned {
    Status(FinalStatus, Span),
    Reached(u32, Span),
    NotReached(u32, Span),
    Halted(u32, Span),
    NotHalted(u32, Span),
    TicksAtMost(u64, Span),
    TicksAtLeast(u64, Span),
    Bb(String, serde_json::Value, Span),
}

fn plan_checks<C>(
    scenario: &Scenario,
    tree: &Tree<C>,
    diags: &mut Vec<Diagnostic>,
) -> Vec<Planned> {
    let paths: Vec<&str> = tree.nodes().iter().map(|n| n.path.as_str()).collect();
    let e = &scenario.expect;
    let mut out = Vec::with_capacity(e.count());
    if let Some(s) = &e.status {
        out.push(Planned::Status(s.value, s.span));
    }
    let mut resolve =
        |q: &Spanned<String>, mk: fn(u32, Span) -> Planned, out: &mut Vec<Planned>| {
            match resolve_path(&paths, &q.value) {
                Ok(i) => out.push(mk(i as u32, q.span)),
                Err(LookupError::Unknown { suggestions, .. }) => {
                    let mut d = scenario.diag(
                        q.span,
                        format!("no node of tree `{}` matches `{}`", tree.name(), q.value),
                    );
                    d = d.suggest(suggestions.into_iter().next());
                    diags.push(d);
                }
                Err(LookupError::Ambiguous { candidates, .. }) => diags.push(
                    scenario
                        .diag(
                            q.span,
                            format!(
                                "`{}` matches {} nodes; write more of the path",
                                q.value,
                                candidates.len()
                            ),
                        )
                        .note(format!("matches: {}", quoted_list(&candidates))),
                ),
            }
        };
    for q in &e.reached {
        resolve(q, Planned::Reached, &mut out);
    }
    for q in &e.not_reached {
        resolve(q, Planned::NotReached, &mut out);
    }
    for q in &e.halted {
        resolve(q, Planned::Halted, &mut out);
    }
    for q in &e.not_halted {
        resolve(q, Planned::NotHalted, &mut out);
    }
    if let Some(n) = &e.ticks_at_most {
        out.push(Planned::TicksAtMost(n.value, n.span));
    }
    if let Some(n) = &e.ticks_at_least {
        out.push(Planned::TicksAtLeast(n.value, n.span));
    }
    let keys = tree.blackboard().keys();
    for (k, v) in &e.blackboard {
        if keys.contains(&k.value) {
            out.push(Planned::Bb(k.value.clone(), v.clone(), k.span));
        } else {
            diags.push(
                scenario
                    .diag(
                        k.span,
                        format!(
                            "tree `{}` has no blackboard entry `{}`",
                            tree.name(),
                            k.value
                        ),
                    )
                    .suggest(did_you_mean(&k.value, keys.iter().map(String::as_str))),
            );
        }
    }
    out
}

fn init_blackboard<C>(scenario: &Scenario, tree: &mut Tree<C>, diags: &mut Vec<Diagnostic>) {
    for (k, v) in &scenario.blackboard {
        let bb = tree.blackboard_mut();
        let Some(i) = bb.keys().iter().position(|x| *x == k.value) else {
            let keys: Vec<String> = bb.keys().to_vec();
            diags.push(
                scenario
                    .diag(
                        k.span,
                        format!("the tree has no blackboard entry `{}`", k.value),
                    )
                    .suggest(did_you_mean(&k.value, keys.iter().map(String::as_str)))
                    .note(if keys.is_empty() {
                        "the tree declares no blackboard entries".to_string()
                    } else {
                        format!("entries: {}", quoted_list(&keys))
                    }),
            );
            continue;
        };
        let ty = bb.types()[i];
        if !write_literal(bb, i as u32, &ty, v) {
            let why = if ty.from_literal.is_none() {
                format!("type {} has no literal form", ty.name)
            } else {
                format!("{} does not convert to {}", show(v), ty.name)
            };
            diags.push(scenario.diag(k.span, format!("blackboard entry `{}`: {why}", k.value)));
        }
    }
}

fn evaluate<C>(
    scenario: &Scenario,
    tree: &Tree<C>,
    plan: &[Planned],
    seen: &Observed,
    status: FinalStatus,
) -> Vec<Check> {
    let at = |span: Span| {
        let (l, c) = scenario.source.line_col(span.start);
        format!("{}:{l}:{c}", scenario.path().display())
    };
    let path = |id: u32| tree.nodes()[id as usize].path.clone();
    let count = |v: &[u64], id: u32| v.get(id as usize).copied().unwrap_or(0);
    plan.iter()
        .map(|p| match p {
            Planned::Status(want, span) => Check {
                what: format!("status is {}", want.word()),
                passed: *want == status,
                detail: format!("root {} after {} ticks", status.word(), seen.ticks),
                at: at(*span),
            },
            Planned::Reached(id, span) => {
                let n = count(&seen.visits, *id);
                Check {
                    what: format!("reached {}", path(*id)),
                    passed: n > 0,
                    detail: times("ticked", n),
                    at: at(*span),
                }
            }
            Planned::NotReached(id, span) => {
                let n = count(&seen.visits, *id);
                Check {
                    what: format!("not reached {}", path(*id)),
                    passed: n == 0,
                    detail: times("ticked", n),
                    at: at(*span),
                }
            }
            Planned::Halted(id, span) => {
                let n = count(&seen.halts, *id);
                Check {
                    what: format!("halted {}", path(*id)),
                    passed: n > 0,
                    detail: times("halted", n),
                    at: at(*span),
                }
            }
            Planned::NotHalted(id, span) => {
                let n = count(&seen.halts, *id);
                Check {
                    what: format!("not halted {}", path(*id)),
                    passed: n == 0,
                    detail: times("halted", n),
                    at: at(*span),
                }
            }
            Planned::TicksAtMost(n, span) => Check {
                what: format!("ticks at most {n}"),
                passed: seen.ticks <= *n,
                detail: format!("{} ticks", seen.ticks),
                at: at(*span),
            },
            Planned::TicksAtLeast(n, span) => Check {
                what: format!("ticks at least {n}"),
                passed: seen.ticks >= *n,
                detail: format!("{} ticks", seen.ticks),
                at: at(*span),
            },
            Planned::Bb(k, want, span) => {
                let got = seen.bb.get(k);
                Check {
                    what: format!("blackboard {k} = {want}"),
                    passed: got.is_some_and(|g| json_eq(g, want)),
                    detail: match got {
                        Some(g) => format!("was {g}"),
                        None => "never written".to_string(),
                    },
                    at: at(*span),
                }
            }
        })
        .collect()
}

fn times(verb: &str, n: u64) -> String {
    match n {
        0 => format!("never {verb}"),
        1 => format!("{verb} once"),
        n => format!("{verb} {n} times"),
    }
}

/// JSON equality where numbers compare by value (`1` equals `1.0`).
fn json_eq(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    use serde_json::Value as J;
    match (a, b) {
        (J::Number(x), J::Number(y)) => x.as_f64() == y.as_f64(),
        (J::Array(x), J::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| json_eq(p, q))
        }
        (J::Object(x), J::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, v)| y.get(k).is_some_and(|w| json_eq(v, w)))
        }
        _ => a == b,
    }
}

/// The slowest scenario tick rate, Hz (a period of 100 s).
pub const MIN_RATE_HZ: f64 = 0.01;
