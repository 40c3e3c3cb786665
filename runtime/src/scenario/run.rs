//! Running a scenario: build, tick, report.

use super::*;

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
