//! The scenario engine (`canopy test`) on `tests/scenarios/`, with an
//! instrumented registry: each real leaf logs `label:start|running|halted`
//! into the environment, so the tests see which leaves ran for real and
//! which were scripted.

use canopy_runtime::ir::Value;
use canopy_runtime::scenario::{self, RunSetup, Scenario, ScenarioReport};
use canopy_runtime::testing::{factory, register_flag_condition, spec, str_param};
use canopy_runtime::trace::reader::TraceReader;
use canopy_runtime::trace::writer::{JsonlWriter, SharedBuffer};
use canopy_runtime::trace::TraceStatus;
use canopy_runtime::{
    bb_type, Ctx, InPort, Leaf, LeafCategory, OutPort, ParamSpec, ParamType, PortDir, PortSpec,
    Registry, Status,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Default)]
struct Env {
    log: Vec<String>,
    flags: BTreeMap<String, bool>,
}

struct Check {
    flag: String,
}

impl Leaf<Env> for Check {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.log.push(format!("{}:check", self.flag));
        match ctx.env.flags.get(&self.flag) {
            Some(true) => Status::Success,
            _ => Status::Failure,
        }
    }
}

/// Running for `ticks` ticks, then Success.
struct Act {
    label: String,
    ticks: i64,
    n: i64,
}

impl Act {
    fn step(&mut self) -> Status {
        self.n += 1;
        if self.n > self.ticks {
            Status::Success
        } else {
            Status::Running
        }
    }
}

impl Leaf<Env> for Act {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.log.push(format!("{}:start", self.label));
        self.n = 0;
        self.step()
    }
    fn on_running(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.log.push(format!("{}:running", self.label));
        self.step()
    }
    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env>) {
        ctx.env.log.push(format!("{}:halted", self.label));
    }
}

struct Decide {
    policy: InPort<String>,
    out: OutPort<String>,
}

impl Leaf<Env> for Decide {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.log.push("decide:start".into());
        let v = format!(
            "real:{}",
            ctx.get(&self.policy).cloned().unwrap_or_default()
        );
        ctx.set(&self.out, v);
        Status::Success
    }
}

/// Raises a tick error (as a leaf whose hardware faulted would).
struct Boom;

impl Leaf<Env> for Boom {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env>) -> Status {
        ctx.env.log.push("boom:start".into());
        ctx.fail("boom went off");
        Status::Failure
    }
}

fn string_type() -> canopy_runtime::BbType {
    bb_type!(String, |v| match v {
        Value::Str(s) => Some(Box::new(s.clone())),
        _ => None,
    })
}

fn param(name: &'static str, ty: ParamType, default: Option<Value>) -> ParamSpec {
    ParamSpec {
        name,
        ty,
        default,
        doc: "test parameter",
    }
}

fn port(name: &'static str, dir: PortDir) -> PortSpec {
    PortSpec {
        name,
        dir,
        ty: string_type(),
        required: false,
        default_key: None,
        doc: "test port",
        choices: &[],
    }
}

fn registry() -> Registry<Env> {
    let mut r = Registry::new();
    register_flag_condition(&mut r, "check", |flag| Check { flag });
    r.register(
        spec(
            "act",
            LeafCategory::Action,
            vec![
                str_param("label"),
                param(
                    "ticks",
                    ParamType::Int {
                        min: Some(0),
                        max: None,
                    },
                    Some(Value::Int(2)),
                ),
            ],
            vec![],
        ),
        factory(|cfg| {
            Ok(Box::new(Act {
                label: cfg.str("label")?.to_string(),
                ticks: cfg.i64("ticks")?,
                n: 0,
            }))
        }),
    );
    r.register(
        spec(
            "decide",
            LeafCategory::Action,
            vec![],
            vec![port("policy", PortDir::In), port("out", PortDir::Out)],
        ),
        factory(|cfg| {
            Ok(Box::new(Decide {
                policy: cfg.input("policy")?,
                out: cfg.output("out")?,
            }))
        }),
    );
    r.register(
        spec("boom", LeafCategory::Action, vec![], vec![]),
        factory(|_| Ok(Box::new(Boom))),
    );
    r
}

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/scenarios")
        .join(name)
}

/// Runs a scenario file against `mini.yaml`; returns the report, the
/// environment's log and the trace text.
fn run(name: &str) -> (ScenarioReport, Vec<String>, String) {
    let scn = Scenario::load(&path(name)).unwrap_or_else(|d| panic!("{d:?}"));
    run_parsed(&scn)
}

/// A run over `tree` with this file's registry: no trace, no config, no
/// initial entries.
fn setup(tree: &Path) -> RunSetup<'_, Env> {
    RunSetup {
        tree_file: tree,
        registry: registry(),
        trace: None,
        config: serde_json::Value::Null,
        initial_blackboard: Vec::new(),
    }
}

fn run_parsed(scn: &Scenario) -> (ScenarioReport, Vec<String>, String) {
    let buf = SharedBuffer::new();
    let mut env = Env::default();
    env.flags.insert("gate".into(), true);
    let tree = path("mini.yaml");
    let traced = RunSetup {
        trace: Some(Box::new(JsonlWriter::new(buf.clone()))),
        config: serde_json::json!({"test": true}),
        ..setup(&tree)
    };
    let report = scenario::run(scn, traced, &mut env, |_, _| {})
        .unwrap_or_else(|d| panic!("{}", canopy_diag::render_all(&d)));
    (report, env.log, buf.text())
}

/// Runs the scenario `text`, which must pass: the environment's log and
/// the trace text.
fn passes(text: &str) -> (Vec<String>, String) {
    let (report, log, trace) = run_parsed(&scenario_text(text));
    assert!(report.passed(), "{}", report.render());
    (log, trace)
}

/// Every one of `parts` is in `text`.
fn assert_mentions(text: &str, parts: &[&str]) {
    for part in parts {
        assert!(text.contains(part), "{part:?} not in {text}");
    }
}

fn errors(name: &str) -> String {
    let scn = match Scenario::load(&path(name)) {
        Err(d) => return canopy_diag::render_all(&d),
        Ok(s) => s,
    };
    let mut env = Env::default();
    let tree = path("mini.yaml");
    match scenario::run(&scn, setup(&tree), &mut env, |_, _| {}) {
        Err(d) => canopy_diag::render_all(&d),
        Ok(r) => panic!("{name}: expected errors, got a report:\n{}", r.render()),
    }
}

#[test]
fn passing_scenario_substitutes_by_path_and_by_leaf_type() {
    let (report, log, trace) = run("mini-pass.yaml");
    assert!(report.passed(), "{}", report.render());
    assert_eq!(report.status, "success");
    assert_eq!(report.ticks, 8);
    assert_eq!(report.checks.len(), 8);
    assert_eq!(
        report.substituted,
        vec![
            vec!["main > reactive_sequence[1] > sequence[0] > act".to_string()],
            vec!["main > reactive_sequence[1] > sequence[2] > decide".to_string()],
        ]
    );
    // explore and decide were scripted: their real leaves never ran.
    assert!(!log.iter().any(|l| l.starts_with("explore:")), "{log:?}");
    assert!(!log.iter().any(|l| l.starts_with("decide:")), "{log:?}");
    // approach (2 ticks Running) and pickup (1) ran for real.
    let real: Vec<&str> = log
        .iter()
        .filter(|l| !l.starts_with("gate:"))
        .map(String::as_str)
        .collect();
    assert_eq!(
        real,
        vec![
            "approach:start",
            "approach:running",
            "approach:running",
            "pickup:start",
            "pickup:running"
        ]
    );
    assert_eq!(log.iter().filter(|l| *l == "gate:check").count(), 8);
    let text = report.render();
    assert!(text.contains("PASS status is success"), "{text}");
    assert!(text.contains("PASSED: 8 expectation(s)"), "{text}");
    // The trace is a valid trace with the scripted statuses in it.
    let mut r = TraceReader::new(trace.as_bytes(), "scenario-trace").unwrap();
    assert_eq!(r.header().seed, 3);
    assert_eq!(r.header().rate_hz, 10.0);
    let explore =
        canopy_runtime::trace::analyze::resolve_node(r.header(), "sequence[0] > act").unwrap();
    let mut statuses = Vec::new();
    while let Some(t) = r.next_tick().unwrap() {
        if let Some(&(_, s)) = t.nodes.iter().find(|(id, _)| *id == explore) {
            statuses.push(s);
        }
    }
    use TraceStatus::*;
    assert_eq!(statuses, vec![Running, Running, Success]);
}

#[test]
fn failing_expectations_are_named() {
    let (report, log, _) = run("mini-fail.yaml");
    assert!(!report.passed());
    assert_eq!(report.status, "failure");
    assert_eq!(report.ticks, 4);
    let by_what: BTreeMap<&str, bool> = report
        .checks
        .iter()
        .map(|c| (c.what.as_str(), c.passed))
        .collect();
    let want = [
        ("status is success", false),
        (
            "reached main > reactive_sequence[1] > sequence[3] > act",
            false,
        ),
        (
            "halted main > reactive_sequence[1] > sequence[1] > act",
            true,
        ),
        ("ticks at most 8", true),
        ("blackboard next_action = \"left---cafe\"", false),
    ];
    for (what, passed) in want {
        assert_eq!(by_what.get(what), Some(&passed), "{what}");
    }
    // The real approach leaf was started, kept running, then halted.
    assert_eq!(
        log,
        vec!["approach:start", "approach:running", "approach:halted"]
    );
    let text = report.render();
    assert!(
        text.contains("FAIL status is success  (root failure after 4 ticks)"),
        "{text}"
    );
    assert!(text.contains("mini-fail.yaml:12:11"), "{text}");
    assert!(text.contains("FAILED: 3 of 5 expectation(s)"), "{text}");
}

fn scenario_text(text: &str) -> Scenario {
    let file = canopy_diag::SourceFile::new(path("inline.yaml"), text);
    Scenario::parse(file).unwrap_or_else(|d| panic!("{}", canopy_diag::render_all(&d)))
}

/// Statuses node `q` returned, tick by tick, in a trace text.
fn statuses_of(trace: &str, q: &str) -> Vec<TraceStatus> {
    let mut r = TraceReader::new(trace.as_bytes(), "t").unwrap();
    let id = canopy_runtime::trace::analyze::resolve_node(r.header(), q).unwrap();
    let mut out = Vec::new();
    while let Some(t) = r.next_tick().unwrap() {
        out.extend(t.nodes.iter().filter(|(n, _)| *n == id).map(|&(_, s)| s));
    }
    out
}

#[test]
fn running_for_restarts_each_activation() {
    let (log, trace) = passes(
        "tree: twice\nsubstitute:\n  - match: { leaf: act }\n    running_for: 1\n    then: success\nexpect: { status: success }\n",
    );
    assert!(log.is_empty(), "the real act never ran: {log:?}");
    use TraceStatus::*;
    assert_eq!(
        statuses_of(&trace, "repeat > act"),
        vec![Running, Success, Running, Success]
    );
}

#[test]
fn script_tape_runs_over_the_whole_run_and_repeats_its_last_status() {
    let scn = scenario_text(
        "tree: twice\nsubstitute:\n  - match: { leaf: act }\n    script: [running, success]\n",
    );
    let (report, _, trace) = run_parsed(&scn);
    assert_eq!(report.status, "success");
    use TraceStatus::*;
    assert_eq!(
        statuses_of(&trace, "repeat > act"),
        vec![Running, Success, Success]
    );
}

#[test]
fn running_at_the_tick_limit_and_failure_scripts() {
    passes(
        "max_time: 0.2\nrate_hz: 10\nsubstitute:\n  - match: { leaf: act }\n    script: [running]\nexpect:\n  status: running\n  ticks_at_most: 3\n  ticks_at_least: 3\n",
    );
    passes(
        "substitute:\n  - match: { leaf: act }\n    running_for: 0\n    then: failure\nexpect:\n  status: failure\n  not_reached: [decide]\n",
    );
}

#[test]
fn writes_to_a_blackboard_key_and_initial_entries() {
    // `next_action` is a key, not a port of `act`.
    let (log, _) = passes(
        "blackboard: { policy: llm }\nsubstitute:\n  - match: { path: \"sequence[3] > act\" }\n    script: [success]\n    writes: { next_action: done }\nexpect:\n  blackboard: { next_action: done }\n",
    );
    // decide ran for real before pickup and saw the initial policy.
    assert!(log.contains(&"decide:start".to_string()));
    passes("blackboard: { policy: llm }\nexpect:\n  blackboard: { next_action: \"real:llm\" }\n");
}

#[test]
fn scenario_syntax_errors_are_located_with_suggestions() {
    let e = errors("mini-bad.yaml");
    assert_mentions(
        &e,
        &[
            "mini-bad.yaml:2:1",
            "unknown key `substitue`",
            "substitute",
            "`sucess` is not a status",
            "mini-bad.yaml:11:11",
            "`succes` is not a status",
        ],
    );
}

#[test]
fn paths_and_keys_that_match_nothing_are_errors() {
    let e = errors("mini-bad-paths.yaml");
    assert_mentions(
        &e,
        &[
            "no leaf of tree `main` has the path `sequence[0] > akt`",
            "main > reactive_sequence[1] > sequence[0] > act",
            "the path `act` matches 3 leaves",
            "no node of tree `main` matches `sequence[3] > pikup`",
            "no blackboard entry `next_actoin`",
            "next_action",
            "mini-bad-paths.yaml:3:12",
        ],
    );
}

#[test]
fn unknown_leaf_types_and_trees() {
    let scn = scenario_text("substitute:\n  - match: { leaf: dcide }\n    script: [success]\n");
    let mut env = Env::default();
    let tree = path("mini.yaml");
    let e = scenario::run(&scn, setup(&tree), &mut env, |_, _| {}).unwrap_err();
    let text = canopy_diag::render_all(&e);
    assert!(text.contains("unknown leaf type `dcide`"), "{text}");
    assert!(text.contains("decide"), "{text}");
    let scn = scenario_text("tree: twise\n");
    let e = scenario::run(&scn, setup(&tree), &mut env, |_, _| {}).unwrap_err();
    let text = canopy_diag::render_all(&e);
    assert!(text.contains("no tree `twise`"), "{text}");
    assert!(text.contains("twice"), "{text}");
}

#[test]
fn a_restarting_tree_runs_one_pass() {
    // `looping` restarts its root; with boom scripted the first pass
    // succeeds at tick 2 and the run stops there.
    let (log, _) = passes(
        "tree: looping\nsubstitute:\n  - match: { leaf: boom }\n    script: [success]\nexpect:\n  status: success\n  ticks_at_most: 2\n  ticks_at_least: 2\n",
    );
    assert_eq!(log, vec!["first:start", "first:running"]);
}

#[test]
fn a_tick_error_is_the_error_status() {
    let scn = scenario_text("tree: looping\nexpect:\n  status: success\n");
    let (report, log, trace) = run_parsed(&scn);
    assert!(!report.passed());
    assert_eq!(report.status, "error");
    assert!(
        report
            .error
            .as_deref()
            .unwrap_or("")
            .contains("boom went off"),
        "{:?}",
        report.error
    );
    assert!(log.contains(&"boom:start".to_string()));
    assert!(report
        .render()
        .contains("FAIL status is success  (root error"));
    // The trace ends with an `error` end record the reader accepts.
    let mut r = TraceReader::new(trace.as_bytes(), "t").unwrap();
    while r.next_tick().unwrap().is_some() {}
    assert_eq!(
        r.end().map(|e| e.status),
        Some(canopy_runtime::trace::EndStatus::Error)
    );
    let scn = scenario_text("tree: looping\nexpect:\n  status: error\n");
    assert!(run_parsed(&scn).0.passed());
}
