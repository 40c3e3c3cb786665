//! The eval report (`report.json`, schema [`REPORT_SCHEMA`]) and its
//! terminal table. Built from episode records alone, in sweep order, so
//! shards merged give the report one run gives (less `throughput`, which
//! measures the machine).
//!
//! Metrics are a struct per group, so a column (such as the ratio of the
//! distance driven to an oracle's shortest route) is one more field
//! computed from the records.

use super::{Record, SweepFile};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The report's schema name; bumped when a field changes meaning.
pub const REPORT_SCHEMA: &str = "canopy-eval-report/1";

/// Median, 95th percentile and mean of a sample (nearest-rank).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dist {
    pub n: usize,
    pub median: Option<f64>,
    pub p95: Option<f64>,
    pub mean: Option<f64>,
}

impl Dist {
    /// The distribution of no sample.
    pub fn empty() -> Dist {
        Dist::of(Vec::new())
    }

    pub fn of(mut v: Vec<f64>) -> Dist {
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let rank = |q: f64| -> Option<f64> {
            if n == 0 {
                return None;
            }
            let k = ((q * n as f64).ceil() as usize).clamp(1, n);
            Some(v[k - 1])
        };
        Dist {
            n,
            median: rank(0.5),
            p95: rank(0.95),
            mean: (n > 0).then(|| v.iter().sum::<f64>() / n as f64),
        }
    }
}

/// The Wilson score interval for `k` successes in `n` trials at 95 %.
pub fn wilson95(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * ((p * (1.0 - p) + z * z / (4.0 * n)) / n).sqrt() / d;
    [(c - h).max(0.0), (c + h).min(1.0)]
}

/// Aggregates over a set of episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// 95 % Wilson score interval of the success rate.
    pub success_ci95: [f64; 2],
    /// Simulated mission time of the successful episodes, s.
    pub sim_time_s: Dist,
    /// Distance driven in the successful episodes, m.
    pub distance_m: Dist,
    /// Distance driven over the oracle route's, successful episodes whose
    /// world has an oracle route (absent in reports of older sweeps).
    #[serde(default = "Dist::empty")]
    pub distance_ratio: Dist,
    /// Sim time over the oracle route's estimated time, likewise.
    #[serde(default = "Dist::empty")]
    pub time_ratio: Dist,
    /// Distance driven over the ahead-first bound's, likewise.
    #[serde(default = "Dist::empty")]
    pub ahead_ratio: Dist,
    pub collisions: u32,
    pub episodes_with_collisions: usize,
    pub recoveries: u32,
    pub grasp_attempts: u32,
    pub grasp_failures: u32,
    pub llm_calls: u32,
    pub policy_fallbacks: u32,
    /// Mean over episodes with valid LLM answers of how often they agreed
    /// with the rule policy.
    pub llm_agreement: Option<f64>,
    /// Episodes whose tree reported Success while ground truth disagreed.
    pub false_successes: usize,
    /// Episodes that ran into the time bound.
    pub timeouts: usize,
    /// The LLM layer's figures over the `--policy llm` episodes (absent
    /// without any).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub llm: Option<super::llm::LlmMetrics>,
}

impl Metrics {
    pub fn of(rs: &[&Record]) -> Metrics {
        let n = rs.len();
        let ok: Vec<&&Record> = rs.iter().filter(|r| r.success).collect();
        let k = ok.len();
        let agree: Vec<f64> = rs.iter().filter_map(|r| r.agreement_rate).collect();
        Metrics {
            episodes: n,
            successes: k,
            success_rate: if n > 0 { k as f64 / n as f64 } else { 0.0 },
            success_ci95: wilson95(k, n),
            sim_time_s: Dist::of(ok.iter().map(|r| r.sim_time_s).collect()),
            distance_m: Dist::of(ok.iter().map(|r| r.distance_m).collect()),
            distance_ratio: Dist::of(ok.iter().filter_map(|r| r.distance_ratio()).collect()),
            time_ratio: Dist::of(ok.iter().filter_map(|r| r.time_ratio()).collect()),
            ahead_ratio: Dist::of(ok.iter().filter_map(|r| r.ahead_ratio()).collect()),
            collisions: rs.iter().map(|r| r.collisions).sum(),
            episodes_with_collisions: rs.iter().filter(|r| r.collisions > 0).count(),
            recoveries: rs.iter().map(|r| r.recoveries).sum(),
            grasp_attempts: rs.iter().map(|r| r.grasp_attempts).sum(),
            grasp_failures: rs.iter().map(|r| r.grasp_failures).sum(),
            llm_calls: rs.iter().map(|r| r.llm_calls).sum(),
            policy_fallbacks: rs.iter().map(|r| r.policy_fallbacks).sum(),
            llm_agreement: (!agree.is_empty())
                .then(|| agree.iter().sum::<f64>() / agree.len() as f64),
            false_successes: rs
                .iter()
                .filter(|r| !r.success && r.tree_success == Some(true))
                .count(),
            timeouts: rs.iter().filter(|r| r.tree_success.is_none()).count(),
            llm: super::llm::LlmMetrics::of(rs),
        }
    }
}

/// One world × order × fault setting × policy cell of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub world: String,
    pub order: usize,
    pub faults: String,
    pub policy: String,
    pub metrics: Metrics,
}

/// How often a failure class ended an episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailureClass {
    pub policy: String,
    pub class: String,
    pub count: usize,
    /// Up to five episode ids, to rerun with `canopy run`.
    pub examples: Vec<String>,
}

/// Two policies on the same episodes (same world, order, faults, seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    pub a: String,
    pub b: String,
    pub pairs: usize,
    pub both_succeeded: usize,
    pub only_a: usize,
    pub only_b: usize,
    pub neither: usize,
    /// Exact two-sided McNemar p-value on the discordant pairs.
    pub mcnemar_p: f64,
    /// b − a over the pairs where both succeeded.
    pub sim_time_diff_s: Dist,
    pub distance_diff_m: Dist,
}

/// How fast this run went (machine-dependent; absent from merged reports).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Throughput {
    pub jobs: usize,
    /// Episodes this run ran (resumed ones not counted).
    pub episodes: usize,
    pub wall_s: f64,
    pub episodes_per_s: f64,
    pub sim_s_per_wall_s: f64,
}

/// `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub schema: String,
    pub sweep: SweepFile,
    /// Episodes this report covers (the shard's, or the sweep's).
    pub planned: usize,
    pub finished: usize,
    pub complete: bool,
    pub groups: Vec<Group>,
    /// Per policy, over every episode it ran.
    pub policies: BTreeMap<String, Metrics>,
    pub comparisons: Vec<Paired>,
    /// Most frequent first.
    pub failure_classes: Vec<FailureClass>,
    /// Ids of the episodes whose tree reported Success against ground truth.
    pub false_successes: Vec<String>,
    pub throughput: Option<Throughput>,
    /// Every `--policy llm` episode's LLM figures, in sweep order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub llm_runs: Vec<super::llm::LlmRun>,
}

fn binom_two_sided(k: usize, n: usize) -> f64 {
    if n == 0 {
        return 1.0;
    }
    // P(X <= min(k, n-k)) * 2 under Binomial(n, 1/2), in log space.
    let m = k.min(n - k);
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_c = 0.0f64; // ln C(n, 0)
    let mut tail = 0.0f64;
    for i in 0..=m {
        if i > 0 {
            ln_c += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        tail += (ln_c + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

impl Report {
    /// The report over `records` (any order; duplicates by index ignored).
    pub fn build(header: &SweepFile, records: &[Record]) -> Report {
        let mut rs: Vec<&Record> = Vec::new();
        {
            let mut sorted: Vec<&Record> = records.iter().collect();
            sorted.sort_by_key(|r| r.index);
            for r in sorted {
                if rs.last().is_none_or(|l: &&Record| l.index != r.index) {
                    rs.push(r);
                }
            }
        }
        let planned = (0..header.episodes)
            .filter(|i| header.shard.holds(*i))
            .count();
        let sw = &header.sweep;
        let mut groups = Vec::new();
        for w in &sw.worlds {
            for o in 0..sw.orders.len() {
                for f in &sw.faults {
                    let fl = super::spec::faults_label(f);
                    for p in &sw.policies {
                        let cell: Vec<&Record> = rs
                            .iter()
                            .copied()
                            .filter(|r| {
                                r.world == w.label()
                                    && r.order == o
                                    && r.faults == fl
                                    && r.policy == p.label()
                            })
                            .collect();
                        if cell.is_empty() {
                            continue;
                        }
                        groups.push(Group {
                            world: w.label(),
                            order: o,
                            faults: fl.clone(),
                            policy: p.label().to_string(),
                            metrics: Metrics::of(&cell),
                        });
                    }
                }
            }
        }
        let mut policies = BTreeMap::new();
        for p in &sw.policies {
            let of: Vec<&Record> = rs
                .iter()
                .copied()
                .filter(|r| r.policy == p.label())
                .collect();
            if !of.is_empty() {
                policies.insert(p.label().to_string(), Metrics::of(&of));
            }
        }
        let mut comparisons = Vec::new();
        if let Some((first, rest)) = sw.policies.split_first() {
            for other in rest {
                comparisons.push(paired(&rs, first.label(), other.label()));
            }
        }
        let mut classes: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
        for r in &rs {
            if let Some(c) = &r.failure_class {
                classes
                    .entry((r.policy.clone(), c.clone()))
                    .or_default()
                    .push(r.id.clone());
            }
        }
        let mut failure_classes: Vec<FailureClass> = classes
            .into_iter()
            .map(|((policy, class), ids)| FailureClass {
                policy,
                class,
                count: ids.len(),
                examples: ids.into_iter().take(5).collect(),
            })
            .collect();
        failure_classes.sort_by(|a, b| b.count.cmp(&a.count).then(a.class.cmp(&b.class)));
        Report {
            schema: REPORT_SCHEMA.to_string(),
            sweep: header.clone(),
            planned,
            finished: rs.len(),
            complete: rs.len() >= planned,
            groups,
            policies,
            comparisons,
            failure_classes,
            false_successes: rs
                .iter()
                .filter(|r| !r.success && r.tree_success == Some(true))
                .map(|r| r.id.clone())
                .collect(),
            throughput: None,
            llm_runs: super::llm::LlmRun::list(&rs),
        }
    }

    /// The terminal table.
    pub fn render(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!(
            "{} of {} episodes{}\n",
            self.finished,
            self.planned,
            if self.complete {
                ""
            } else {
                " (incomplete: rerun with the same --out to resume)"
            }
        ));
        let head = [
            "world",
            "faults",
            "order",
            "policy",
            "n",
            "success",
            "95% CI",
            "time med/p95/mean s",
            "dist med/p95 m",
            "x oracle dist",
            "x ahead dist",
            "x oracle time",
            "coll",
            "recov",
            "grasps (fail)",
            "llm calls/fb",
        ];
        let fmt_d = |d: &Dist| match (d.median, d.p95) {
            (Some(m), Some(p)) => format!("{m:.0}/{p:.0}"),
            _ => "-".into(),
        };
        let fmt_r = |d: &Dist| match (d.median, d.p95) {
            (Some(m), Some(p)) => format!("{m:.2}/{p:.2}"),
            _ => "-".into(),
        };
        let mut rows: Vec<Vec<String>> = vec![head.iter().map(|h| h.to_string()).collect()];
        let row = |world: &str, faults: &str, order: String, policy: &str, m: &Metrics| {
            vec![
                world.to_string(),
                faults.to_string(),
                order,
                policy.to_string(),
                m.episodes.to_string(),
                format!("{:.1}%", m.success_rate * 100.0),
                format!(
                    "{:.1}-{:.1}%",
                    m.success_ci95[0] * 100.0,
                    m.success_ci95[1] * 100.0
                ),
                match m.sim_time_s.mean {
                    Some(mean) => format!("{}/{mean:.0}", fmt_d(&m.sim_time_s)),
                    None => fmt_d(&m.sim_time_s),
                },
                fmt_d(&m.distance_m),
                fmt_r(&m.distance_ratio),
                fmt_r(&m.ahead_ratio),
                fmt_r(&m.time_ratio),
                m.collisions.to_string(),
                m.recoveries.to_string(),
                format!("{} ({})", m.grasp_attempts, m.grasp_failures),
                format!("{}/{}", m.llm_calls, m.policy_fallbacks),
            ]
        };
        for g in &self.groups {
            rows.push(row(
                &g.world,
                &g.faults,
                g.order.to_string(),
                &g.policy,
                &g.metrics,
            ));
        }
        if self.groups.len() > 1 {
            for (p, m) in &self.policies {
                rows.push(row("all", "", String::new(), p, m));
            }
        }
        let widths: Vec<usize> = (0..head.len())
            .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
            .collect();
        for r in &rows {
            let line: Vec<String> = r
                .iter()
                .zip(&widths)
                .enumerate()
                .map(|(i, (cell, w))| {
                    if i < 4 {
                        format!("{cell:<w$}")
                    } else {
                        format!("{cell:>w$}")
                    }
                })
                .collect();
            s.push_str(line.join("  ").trim_end());
            s.push('\n');
        }
        for c in &self.comparisons {
            s.push_str(&format!(
                "paired {} vs {}: {} pairs, both {} / only {} {} / only {} {} / neither {}, McNemar p = {:.3}\n",
                c.a, c.b, c.pairs, c.both_succeeded, c.a, c.only_a, c.b, c.only_b, c.neither, c.mcnemar_p
            ));
        }
        if !self.false_successes.is_empty() {
            s.push_str(&format!(
                "tree Success against ground truth: {}\n",
                self.false_successes.join(", ")
            ));
        }
        if !self.failure_classes.is_empty() {
            s.push_str("failure classes (how it ended | the last leaf failure):\n");
            for c in self.failure_classes.iter().take(10) {
                s.push_str(&format!(
                    "  {:>4}  [{}] {}  e.g. {}\n",
                    c.count,
                    c.policy,
                    c.class,
                    c.examples.first().map_or("", String::as_str)
                ));
            }
        }
        for (p, m) in &self.policies {
            if let Some(l) = &m.llm {
                s.push_str(&l.render(p));
            }
        }
        s.push_str(&super::llm::render_runs(&self.llm_runs));
        if let Some(t) = &self.throughput {
            s.push_str(&format!(
                "{} episodes in {:.1} s wall on {} jobs: {:.2} episodes/s, {:.0}x real time\n",
                t.episodes, t.wall_s, t.jobs, t.episodes_per_s, t.sim_s_per_wall_s
            ));
        }
        s
    }
}

fn paired(rs: &[&Record], a: &str, b: &str) -> Paired {
    let key = |r: &Record| (r.world.clone(), r.order, r.faults.clone(), r.seed);
    let mut by: BTreeMap<_, (Option<&Record>, Option<&Record>)> = BTreeMap::new();
    for r in rs {
        if r.policy == a {
            by.entry(key(r)).or_default().0 = Some(r);
        } else if r.policy == b {
            by.entry(key(r)).or_default().1 = Some(r);
        }
    }
    let (mut both, mut oa, mut ob, mut neither) = (0, 0, 0, 0);
    let (mut dt, mut dd) = (Vec::new(), Vec::new());
    let mut pairs = 0;
    for (ra, rb) in by.values() {
        let (Some(ra), Some(rb)) = (ra, rb) else {
            continue;
        };
        pairs += 1;
        match (ra.success, rb.success) {
            (true, true) => {
                both += 1;
                dt.push(rb.sim_time_s - ra.sim_time_s);
                dd.push(rb.distance_m - ra.distance_m);
            }
            (true, false) => oa += 1,
            (false, true) => ob += 1,
            (false, false) => neither += 1,
        }
    }
    Paired {
        a: a.into(),
        b: b.into(),
        pairs,
        both_succeeded: both,
        only_a: oa,
        only_b: ob,
        neither,
        mcnemar_p: binom_two_sided(oa, oa + ob),
        sim_time_diff_s: Dist::of(dt),
        distance_diff_m: Dist::of(dd),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval() {
        let [lo, hi] = wilson95(40, 40);
        assert!((lo - 0.9124).abs() < 1e-3 && hi == 1.0, "{lo} {hi}");
        let [lo, hi] = wilson95(5, 10);
        assert!((lo - 0.2366).abs() < 1e-3 && (hi - 0.7634).abs() < 1e-3);
        assert_eq!(wilson95(0, 0), [0.0, 1.0]);
    }

    #[test]
    fn quantiles() {
        let d = Dist::of((1..=20).map(f64::from).collect());
        assert_eq!(d.median, Some(10.0));
        assert_eq!(d.p95, Some(19.0));
        assert_eq!(Dist::of(vec![]).median, None);
    }

    #[test]
    fn mcnemar() {
        assert!((binom_two_sided(0, 6) - 0.03125).abs() < 1e-12);
        assert_eq!(binom_two_sided(3, 6), 1.0);
        assert_eq!(binom_two_sided(0, 0), 1.0);
    }
}
