//! `summary.json`: what a run did, for people and for scripts.

use super::Mission;
use canopy_nodes::domain::{Item, Order};
use serde::Serialize;
use std::collections::BTreeMap;

/// The run summary (`summary.json`, docs/json-output.md).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// `success`, `failure`, `running` (written while the run goes on; a
    /// killed run leaves it) or `interrupted` (Ctrl-C, SIGTERM): the
    /// vocabulary of every `--json` output (docs/json-output.md).
    pub status: &'static str,
    /// Every requested item collected and the robot in the pickup zone
    /// (simulator ground truth).
    pub success: bool,
    pub reason: String,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    pub ticks: u64,
    /// The order as requested.
    pub order: BTreeMap<&'static str, u32>,
    /// Items the robot really carries (ground truth).
    pub collected: BTreeMap<&'static str, u32>,
    /// Items the robot believes it collected (verified grasps).
    pub collected_believed: BTreeMap<&'static str, u32>,
    pub in_pickup_zone: bool,
    /// Where the robot really ended: [x, y, yaw] (ground truth).
    pub final_pose: [f64; 3],
    pub stores_entered: u32,
    pub junctions_mapped: u32,
    /// Junctions in the semantic map at the end.
    pub map_junctions: usize,
    /// Signboards the robot's sign camera had in view at least once
    /// (simulator ground truth), of `signboards_total` in the world.
    pub signboards_seen: u32,
    pub signboards_total: usize,
    /// `signboards_seen / signboards_total` (1 for a world without boards).
    pub mapping_coverage: f64,
    pub distance_m: f64,
    pub collisions: u32,
    pub recoveries: u32,
    pub grasp_attempts: u32,
    pub grasp_failures: u32,
    pub decisions: u32,
    pub primitive_failures: u32,
    pub mapping_failures: u32,
    pub policy: &'static str,
    pub llm_calls: u32,
    pub llm_exchanges: u32,
    pub policy_fallbacks: u32,
    /// LLM faults by kind (`timeout`, `invalid_reply`, ...).
    pub llm_faults: BTreeMap<String, u32>,
    /// How often a valid LLM answer agreed with the rule policy.
    pub agreement_rate: Option<f64>,
    /// Whether an LLM endpoint was configured (`--policy llm` only).
    pub llm_endpoint: bool,
    /// Whose counts the order used: `rule` (the rule parser), `llm` (the
    /// model's, checked against the text) or `rule+llm` (gaps filled by the
    /// model); null for a tree without `parse_order`.
    pub order_source: Option<String>,
    /// Where the model's order counts were overruled, and why.
    pub order_disagreement: Option<String>,
    /// Decision requests whose model answer was valid and used, over all
    /// decision requests (null without any).
    pub llm_decision_valid_rate: Option<f64>,
    /// Answers from structured-output (JSON Schema) requests.
    pub llm_structured_answers: u32,
    /// Latency per exchange, median and 95th percentile, ms.
    pub llm_latency_p50_ms: Option<f64>,
    pub llm_latency_p95_ms: Option<f64>,
    pub seed: u64,
    /// Fault settings in force (non-zero ones).
    pub faults: BTreeMap<&'static str, f64>,
    /// The latest primitive failure reasons (bounded; the trace keeps every
    /// one, in the tick where it happened: `canopy trace show --status failure`).
    pub failures: Vec<String>,
    /// Older failure reasons left out of `failures`.
    pub failures_dropped: u32,
    /// File writes that failed during the run.
    pub io_errors: Vec<String>,
    /// The writer thread's counters (every run file but the final summary
    /// goes through it, so a tick never waits on the disk): writes queued,
    /// writes that found the queue full and waited (back-pressure: a disk
    /// slower than the run), writes that failed. Null without files.
    pub file_writes: Option<canopy_nodes::files::QueueStats>,
    pub tree: String,
    pub world: String,
    pub order_text: String,
}

fn order_map(o: &Order) -> BTreeMap<&'static str, u32> {
    Item::ALL.iter().map(|i| (i.key(), o.get(*i))).collect()
}

impl Summary {
    pub(crate) fn collect(m: &Mission, success: bool, reason: &str, sim_time: f64) -> Summary {
        let env = &m.env;
        let truth = env.robot.ground_truth();
        let carried: BTreeMap<&'static str, u32> = Item::ALL
            .iter()
            .enumerate()
            .map(|(i, it)| (it.key(), truth.carried[i]))
            .collect();
        let llm = match env.llm.log.lock() {
            Ok(l) => l.summary().clone(),
            Err(p) => p.into_inner().summary().clone(),
        };
        let wall = m.wall_time();
        let c = env.record.counters;
        let faults = env
            .robot
            .config()
            .faults
            .entries()
            .into_iter()
            .filter(|(_, v)| *v != 0.0)
            .collect();
        let status = if success {
            crate::status::SUCCESS
        } else if reason == super::INTERRUPTED {
            crate::status::INTERRUPTED
        } else if reason == super::IN_PROGRESS {
            crate::status::RUNNING
        } else {
            crate::status::FAILURE
        };
        Summary {
            status,
            success,
            reason: reason.to_string(),
            sim_time_s: sim_time,
            wall_time_s: wall,
            real_time_factor: if wall > 0.0 { sim_time / wall } else { 0.0 },
            ticks: m.tree.ticks(),
            order: order_map(&m.requested()),
            collected: carried,
            collected_believed: order_map(&env.mission.order.collected),
            in_pickup_zone: truth.in_pickup_zone,
            final_pose: [truth.pose.x, truth.pose.y, truth.pose.yaw],
            stores_entered: c.stores_entered,
            junctions_mapped: c.junctions_mapped,
            map_junctions: env.mission.map.len(),
            signboards_seen: truth.signboards_seen,
            signboards_total: env.robot.world().boards.len(),
            mapping_coverage: match env.robot.world().boards.len() {
                0 => 1.0,
                n => f64::from(truth.signboards_seen) / n as f64,
            },
            distance_m: truth.distance,
            collisions: truth.collisions,
            recoveries: c.recoveries,
            grasp_attempts: c.grasp_attempts,
            grasp_failures: c.grasp_failures,
            decisions: c.decisions,
            primitive_failures: c.primitive_failures,
            mapping_failures: c.mapping_failures,
            policy: m.config.policy.label(),
            llm_calls: llm.calls,
            llm_exchanges: llm.exchanges,
            policy_fallbacks: env.record.policy_fallbacks,
            llm_faults: llm
                .faults
                .iter()
                .map(|(k, n)| (k.as_str().to_string(), *n))
                .collect(),
            agreement_rate: llm.agreement_rate,
            llm_endpoint: env.llm.client.is_some(),
            order_source: llm
                .order_source
                .clone()
                .or_else(|| m.parses_order.then(|| "rule".to_owned())),
            order_disagreement: llm.order_disagreement.clone(),
            llm_decision_valid_rate: llm.decision_valid_rate,
            llm_structured_answers: llm.structured_answers,
            llm_latency_p50_ms: llm.latency_p50_ms,
            llm_latency_p95_ms: llm.latency_p95_ms,
            seed: m.config.seed,
            faults,
            failures: env.record.failures.clone(),
            failures_dropped: env.record.failures_dropped,
            io_errors: env.record.io_errors.clone(),
            file_writes: env.record.files.as_ref().map(|q| q.stats()),
            tree: m.config.tree.display().to_string(),
            world: m
                .config
                .world
                .as_ref()
                .map_or(super::config::BUILTIN_WORLD.to_string(), |p| {
                    p.display().to_string()
                }),
            order_text: m.config.order.clone(),
        }
    }

    /// The human summary printed on stdout.
    pub fn render(&self) -> String {
        let mut s = String::new();
        let items = |m: &BTreeMap<&'static str, u32>| {
            Item::ALL
                .iter()
                .map(|i| format!("{} {}", m.get(i.key()).copied().unwrap_or(0), i.key()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        s.push_str(&format!(
            "mission {}: {}\n",
            if self.success { "SUCCEEDED" } else { "FAILED" },
            self.reason
        ));
        s.push_str(&format!("  order:      {}\n", items(&self.order)));
        s.push_str(&format!("  collected:  {}\n", items(&self.collected)));
        s.push_str(&format!(
            "  time:       {:.1} s simulated in {:.3} s wall ({:.0}x real time), {} ticks\n",
            self.sim_time_s, self.wall_time_s, self.real_time_factor, self.ticks
        ));
        s.push_str(&format!(
            "  junctions mapped {}, stores entered {}, grasps {} ({} failed), distance {:.1} m, collisions {}, recoveries {}\n",
            self.junctions_mapped,
            self.stores_entered,
            self.grasp_attempts,
            self.grasp_failures,
            self.distance_m,
            self.collisions,
            self.recoveries
        ));
        s.push_str(&format!(
            "  mapping coverage: {} of {} signboards seen ({:.0}%)\n",
            self.signboards_seen,
            self.signboards_total,
            self.mapping_coverage * 100.0
        ));
        s.push_str(&format!(
            "  policy {}: {} decisions, {} LLM calls, {} fallbacks",
            self.policy, self.decisions, self.llm_calls, self.policy_fallbacks
        ));
        if let Some(r) = self.agreement_rate {
            s.push_str(&format!(", agreement with rule {:.0}%", r * 100.0));
        }
        if !self.llm_faults.is_empty() {
            let f: Vec<String> = self
                .llm_faults
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect();
            s.push_str(&format!(" (faults: {})", f.join(", ")));
        }
        s.push('\n');
        if let Some(d) = &self.order_disagreement {
            s.push_str(&format!(
                "  order: the model's counts were overruled ({d}); counts from {}\n",
                self.order_source.as_deref().unwrap_or("rule")
            ));
        }
        if self.policy == "llm" && !self.llm_endpoint {
            s.push_str("  no LLM endpoint configured (--llm-url or CANOPY_LLM_URL): every decision came from the rule policy fallback\n");
        }
        if !self.faults.is_empty() {
            let f: Vec<String> = self
                .faults
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect();
            s.push_str(&format!("  faults: {}\n", f.join(", ")));
        }
        s.push_str(&format!("  seed {}\n", self.seed));
        s
    }
}
