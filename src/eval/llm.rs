//! Figures of the LLM layer in `canopy eval` (docs/eval.md, "LLM figures"):
//! per episode of `--policy llm` ([`LlmFigures`], in `episodes.jsonl`) and
//! pooled over a group or a policy ([`LlmMetrics`], in `report.json`).
//!
//! Latency percentiles over many episodes are taken over every exchange of
//! every episode (each episode keeps its latencies), never as a median of
//! per-episode medians. Agreement is over the junction decisions the model
//! answered validly and the rule policy answered too (the log's
//! `rule_answer`).

use super::report::Dist;
use super::Record;
use canopy_nodes::llm::LlmSummary;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One `--policy llm` episode's LLM figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LlmFigures {
    /// Junction decisions in the mission (the model's and the rule
    /// policy's: once the order is complete the rules lead back).
    pub decisions: u32,
    /// Decisions sent to the model (a request went out), halted ones
    /// included.
    pub model_decisions: u32,
    /// Of those, halted before the answer (the tree's bound on the wait,
    /// `wait_next_action`, ran out): fallbacks.
    #[serde(default)]
    pub halted_decisions: u32,
    /// Of those, the model's answer was valid and used (no fallback).
    pub valid_decisions: u32,
    /// valid_decisions / model_decisions (null without model decisions).
    pub valid_rate: Option<f64>,
    /// Valid model decisions the rule policy also answered.
    pub rule_compared: u32,
    /// Of those, the model chose what the rule policy chose.
    pub rule_agreements: u32,
    /// rule_agreements / rule_compared (null when nothing was compared).
    pub agreement_rate: Option<f64>,
    /// Exchanges that sent a request (order and decisions).
    pub exchanges: u32,
    /// Latency per exchange (nearest rank), ms.
    pub latency_p50_ms: Option<f64>,
    pub latency_p95_ms: Option<f64>,
    /// Every exchange's latency, ms, in the order they happened.
    pub latencies_ms: Vec<f64>,
    /// Answers that came from structured-output (JSON Schema) requests.
    pub structured_answers: u32,
    /// Whose order counts were used (`llm`, `rule+llm`, `rule`).
    pub order_source: Option<String>,
    /// Where the model's order counts were overruled, and why.
    pub order_disagreement: Option<String>,
    /// Faults by kind (snake_case).
    pub faults: BTreeMap<String, u32>,
}

impl LlmFigures {
    /// The figures of an episode from its LLM log counters and the number
    /// of junction decisions the mission made.
    pub fn of(llm: &LlmSummary, decisions: u32) -> LlmFigures {
        LlmFigures {
            decisions,
            model_decisions: llm.decision_calls + llm.decision_halted,
            halted_decisions: llm.decision_halted,
            valid_decisions: llm.decision_valid,
            valid_rate: ratio(llm.decision_valid, llm.decision_calls + llm.decision_halted),
            rule_compared: llm.decision_compared,
            rule_agreements: llm.decision_agreements,
            agreement_rate: ratio(llm.decision_agreements, llm.decision_compared),
            exchanges: llm.calls,
            latency_p50_ms: llm.latency_p50_ms,
            latency_p95_ms: llm.latency_p95_ms,
            latencies_ms: llm.latencies_ms().to_vec(),
            structured_answers: llm.structured_answers,
            order_source: llm.order_source.clone(),
            order_disagreement: llm.order_disagreement.clone(),
            faults: llm
                .faults
                .iter()
                .map(|(k, v)| (k.as_str().to_owned(), *v))
                .collect(),
        }
    }
}

fn ratio(k: u32, n: u32) -> Option<f64> {
    (n > 0).then(|| f64::from(k) / f64::from(n))
}

/// LLM figures pooled over the `--policy llm` episodes of a group or policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LlmMetrics {
    pub episodes: usize,
    /// Mission success (ground truth) over these episodes.
    pub successes: usize,
    pub success_rate: f64,
    pub success_ci95: [f64; 2],
    /// Junction decisions per mission.
    pub decisions_per_mission: Dist,
    pub model_decisions: u32,
    /// Model decisions halted before the answer.
    #[serde(default)]
    pub halted_decisions: u32,
    pub valid_decisions: u32,
    /// Valid without fallback, over every model decision of every episode.
    pub valid_rate: Option<f64>,
    pub rule_compared: u32,
    pub rule_agreements: u32,
    /// Agreement with the rule policy over every compared decision.
    pub agreement_rate: Option<f64>,
    /// Latency per exchange, over every exchange of every episode, ms.
    pub latency_ms: Dist,
    /// Wall-clock time per mission, s (machine- and server-dependent).
    pub wall_time_s: Dist,
    /// Episodes by whose order counts they used.
    pub order_sources: BTreeMap<String, usize>,
    /// Episodes where the model's order counts were overruled.
    pub order_disagreements: usize,
    /// Faults by kind, summed.
    pub faults: BTreeMap<String, u32>,
}

impl LlmMetrics {
    /// The pooled figures of the records that carry LLM figures (`None`
    /// when none does).
    pub fn of(rs: &[&Record]) -> Option<LlmMetrics> {
        let with: Vec<(&Record, &LlmFigures)> = rs
            .iter()
            .filter_map(|r| r.llm.as_ref().map(|f| (*r, f)))
            .collect();
        if with.is_empty() {
            return None;
        }
        let n = with.len();
        let k = with.iter().filter(|(r, _)| r.success).count();
        let sum = |f: fn(&LlmFigures) -> u32| with.iter().map(|(_, x)| f(x)).sum::<u32>();
        let (md, vd) = (sum(|f| f.model_decisions), sum(|f| f.valid_decisions));
        let (rc, ra) = (sum(|f| f.rule_compared), sum(|f| f.rule_agreements));
        let mut order_sources = BTreeMap::new();
        let mut faults = BTreeMap::new();
        for (_, f) in &with {
            if let Some(s) = &f.order_source {
                *order_sources.entry(s.clone()).or_insert(0) += 1;
            }
            for (kind, c) in &f.faults {
                *faults.entry(kind.clone()).or_insert(0) += c;
            }
        }
        Some(LlmMetrics {
            episodes: n,
            successes: k,
            success_rate: k as f64 / n as f64,
            success_ci95: super::report::wilson95(k, n),
            decisions_per_mission: Dist::of(
                with.iter().map(|(_, f)| f64::from(f.decisions)).collect(),
            ),
            model_decisions: md,
            halted_decisions: sum(|f| f.halted_decisions),
            valid_decisions: vd,
            valid_rate: ratio(vd, md),
            rule_compared: rc,
            rule_agreements: ra,
            agreement_rate: ratio(ra, rc),
            latency_ms: Dist::of(
                with.iter()
                    .flat_map(|(_, f)| f.latencies_ms.iter().copied())
                    .collect(),
            ),
            wall_time_s: Dist::of(with.iter().map(|(r, _)| r.wall_time_s).collect()),
            order_sources,
            order_disagreements: with
                .iter()
                .filter(|(_, f)| f.order_disagreement.is_some())
                .count(),
            faults,
        })
    }

    /// The report's LLM section for one policy (`label`): the pooled lines.
    pub fn render(&self, label: &str) -> String {
        let pct = |k: u32, n: u32| {
            if n == 0 {
                "-".to_string()
            } else {
                format!("{k}/{n} = {:.1}%", 100.0 * f64::from(k) / f64::from(n))
            }
        };
        let d = |x: &Dist, digits: usize| match (x.median, x.p95, x.mean) {
            (Some(m), Some(p), Some(a)) => {
                format!("p50 {m:.digits$}, p95 {p:.digits$}, mean {a:.digits$}")
            }
            _ => "-".into(),
        };
        let mut s = format!(
            "LLM figures [{label}]: {} episodes, mission success {}/{} = {:.1}% (95% CI {:.1}-{:.1}%)\n",
            self.episodes,
            self.successes,
            self.episodes,
            self.success_rate * 100.0,
            self.success_ci95[0] * 100.0,
            self.success_ci95[1] * 100.0
        );
        s.push_str(&format!(
            "  decisions per mission: {}\n",
            d(&self.decisions_per_mission, 1)
        ));
        s.push_str(&format!(
            "  valid without fallback: {} model decisions ({} halted before the answer)\n",
            pct(self.valid_decisions, self.model_decisions),
            self.halted_decisions
        ));
        s.push_str(&format!(
            "  agreement with the rule policy: {} valid decisions\n",
            pct(self.rule_agreements, self.rule_compared)
        ));
        s.push_str(&format!(
            "  latency per exchange, ms: {} ({} exchanges)\n",
            d(&self.latency_ms, 0),
            self.latency_ms.n
        ));
        s.push_str(&format!(
            "  wall time per mission, s: {}\n",
            d(&self.wall_time_s, 1)
        ));
        let sources: Vec<String> = self
            .order_sources
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        s.push_str(&format!(
            "  order counts from: {}; overruled in {} episodes\n",
            if sources.is_empty() {
                "-".into()
            } else {
                sources.join(", ")
            },
            self.order_disagreements
        ));
        if !self.faults.is_empty() {
            let f: Vec<String> = self
                .faults
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect();
            s.push_str(&format!("  faults: {}\n", f.join(", ")));
        }
        s
    }
}

/// Per-episode rows shown in the terminal report (the rest are in
/// `episodes.jsonl` and `report.json`).
pub const MAX_ROWS: usize = 50;

/// One `--policy llm` episode in `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LlmRun {
    pub id: String,
    pub seed: u64,
    pub success: bool,
    pub wall_time_s: f64,
    pub sim_time_s: f64,
    pub figures: LlmFigures,
}

impl LlmRun {
    /// The LLM episodes of `rs`, in the order given.
    pub fn list(rs: &[&Record]) -> Vec<LlmRun> {
        rs.iter()
            .filter_map(|r| {
                r.llm.as_ref().map(|f| LlmRun {
                    id: r.id.clone(),
                    seed: r.seed,
                    success: r.success,
                    wall_time_s: r.wall_time_s,
                    sim_time_s: r.sim_time_s,
                    figures: f.clone(),
                })
            })
            .collect()
    }
}

/// The per-episode table of LLM figures.
pub fn render_runs(runs: &[LlmRun]) -> String {
    if runs.is_empty() {
        return String::new();
    }
    let head = [
        "episode",
        "success",
        "decisions",
        "asked",
        "halted",
        "valid",
        "agree",
        "latency p50/p95 ms",
        "wall s",
        "sim s",
        "order",
    ];
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.0}"));
    let mut rows: Vec<Vec<String>> = vec![head.iter().map(|h| h.to_string()).collect()];
    for r in runs.iter().take(MAX_ROWS) {
        let f = &r.figures;
        rows.push(vec![
            r.id.clone(),
            if r.success { "yes" } else { "no" }.into(),
            f.decisions.to_string(),
            f.model_decisions.to_string(),
            f.halted_decisions.to_string(),
            f.valid_decisions.to_string(),
            format!("{}/{}", f.rule_agreements, f.rule_compared),
            format!("{}/{}", opt(f.latency_p50_ms), opt(f.latency_p95_ms)),
            format!("{:.1}", r.wall_time_s),
            format!("{:.1}", r.sim_time_s),
            match (&f.order_source, &f.order_disagreement) {
                (Some(s), Some(_)) => format!("{s} (overruled)"),
                (Some(s), None) => s.clone(),
                (None, _) => "-".into(),
            },
        ]);
    }
    let widths: Vec<usize> = (0..head.len())
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    let mut s = String::from("LLM figures per episode:\n");
    for r in &rows {
        let line: Vec<String> = r
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(i, (cell, w))| {
                if i == 0 || i == 10 {
                    format!("{cell:<w$}")
                } else {
                    format!("{cell:>w$}")
                }
            })
            .collect();
        s.push_str("  ");
        s.push_str(line.join("  ").trim_end());
        s.push('\n');
    }
    if runs.len() > MAX_ROWS {
        s.push_str(&format!(
            "  ... {} more in report.json (llm_runs)\n",
            runs.len() - MAX_ROWS
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figures(lat: &[f64], asked: u32, valid: u32, cmp: u32, agree: u32) -> LlmFigures {
        LlmFigures {
            decisions: asked + 2,
            model_decisions: asked,
            halted_decisions: 0,
            valid_decisions: valid,
            valid_rate: ratio(valid, asked),
            rule_compared: cmp,
            rule_agreements: agree,
            agreement_rate: ratio(agree, cmp),
            exchanges: lat.len() as u32,
            latency_p50_ms: None,
            latency_p95_ms: None,
            latencies_ms: lat.to_vec(),
            structured_answers: valid,
            order_source: Some("llm".into()),
            order_disagreement: None,
            faults: BTreeMap::new(),
        }
    }

    #[test]
    fn pooled_figures_pool_exchanges_and_decisions_not_per_episode_rates() {
        let base: Record = serde_json::from_value(serde_json::json!({
            "index": 0, "id": "default/o0/f0/s1/llm", "world": "default", "world_file": null,
            "order": 0, "faults": "none", "seed": 1, "policy": "llm", "success": true,
            "tree_success": true, "reason": "", "failure_class": null, "last_failure": null,
            "sim_time_s": 100.0, "distance_m": 10.0, "collisions": 0, "recoveries": 0,
            "grasp_attempts": 0, "grasp_failures": 0, "stores_entered": 0,
            "junctions_mapped": 0, "decisions": 0, "llm_calls": 0, "policy_fallbacks": 0,
            "agreement_rate": null, "ticks": 0, "wall_time_s": 10.0
        }))
        .unwrap();
        let mut a = base.clone();
        a.llm = Some(figures(&[100.0, 200.0, 300.0], 2, 2, 2, 1));
        let mut b = base.clone();
        b.success = false;
        b.wall_time_s = 30.0;
        b.llm = Some(figures(&[400.0; 7], 6, 3, 3, 3));
        let rule = base.clone();
        let m = LlmMetrics::of(&[&a, &b, &rule]).unwrap();
        assert_eq!((m.episodes, m.successes), (2, 1));
        assert_eq!((m.model_decisions, m.valid_decisions), (8, 5));
        assert_eq!(m.valid_rate, Some(5.0 / 8.0));
        assert_eq!(m.agreement_rate, Some(4.0 / 5.0));
        assert_eq!(m.latency_ms.n, 10);
        assert_eq!(m.latency_ms.median, Some(400.0));
        assert_eq!(m.wall_time_s.mean, Some(20.0));
        assert_eq!(m.decisions_per_mission.median, Some(4.0));
        assert_eq!(m.order_sources["llm"], 2);
        assert!(LlmMetrics::of(&[&rule]).is_none());
        let text = m.render("llm");
        assert!(
            text.contains("valid without fallback: 5/8 = 62.5%"),
            "{text}"
        );
        assert!(
            text.contains("agreement with the rule policy: 4/5 = 80.0%"),
            "{text}"
        );
    }
}
