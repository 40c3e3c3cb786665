//! Plots of many runs (for `canopy eval`): success rate per world family
//! and policy, simulated-time distributions, and policy against policy on
//! the same worlds. One picture, three panels, drawn with egui's painter
//! and rendered like every other picture here.

use crate::raster::{self, Image};
use egui::{Align2, Color32, FontId, Painter, Pos2, Rect, Stroke, Vec2};
use std::collections::BTreeMap;

/// One evaluated run.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalRun {
    /// The world family (e.g. `mall`, `grid3x4`).
    pub family: String,
    /// The policy that ran (e.g. `rule`, `llm`, `graph`).
    pub policy: String,
    /// Pairs runs across policies: the same world and seed.
    pub case: String,
    pub success: bool,
    /// Simulated mission time, seconds.
    pub sim_time: f64,
}

/// A palette that tells up to eight policies apart.
pub fn policy_colour(i: usize) -> Color32 {
    const P: [Color32; 8] = [
        Color32::from_rgb(31, 119, 180),
        Color32::from_rgb(255, 127, 14),
        Color32::from_rgb(44, 160, 44),
        Color32::from_rgb(214, 39, 40),
        Color32::from_rgb(148, 103, 189),
        Color32::from_rgb(140, 86, 75),
        Color32::from_rgb(227, 119, 194),
        Color32::from_rgb(127, 127, 127),
    ];
    P[i % P.len()]
}

fn sorted_unique<'a>(it: impl Iterator<Item = &'a String>) -> Vec<String> {
    let mut v: Vec<String> = it.cloned().collect();
    v.sort();
    v.dedup();
    v
}

/// One bar of the success panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    pub family: String,
    pub policy: String,
    pub rate: f64,
    pub runs: usize,
    pub rect: Rect,
}

/// The success bars laid out in `plot` (the axes' inner rectangle).
pub fn success_bars(runs: &[EvalRun], plot: Rect) -> Vec<Bar> {
    let fams = sorted_unique(runs.iter().map(|r| &r.family));
    let pols = sorted_unique(runs.iter().map(|r| &r.policy));
    let mut out = Vec::new();
    if fams.is_empty() || pols.is_empty() {
        return out;
    }
    let group_w = plot.width() / fams.len() as f32;
    let bar_w = (group_w * 0.8) / pols.len() as f32;
    for (fi, f) in fams.iter().enumerate() {
        for (pi, p) in pols.iter().enumerate() {
            let rs: Vec<&EvalRun> = runs
                .iter()
                .filter(|r| &r.family == f && &r.policy == p)
                .collect();
            if rs.is_empty() {
                continue;
            }
            let rate = rs.iter().filter(|r| r.success).count() as f64 / rs.len() as f64;
            let x = plot.left() + fi as f32 * group_w + group_w * 0.1 + pi as f32 * bar_w;
            let top = plot.bottom() - plot.height() * rate as f32;
            out.push(Bar {
                family: f.clone(),
                policy: p.clone(),
                rate,
                runs: rs.len(),
                rect: Rect::from_min_max(
                    Pos2::new(x, top),
                    Pos2::new(x + bar_w * 0.92, plot.bottom()),
                ),
            });
        }
    }
    out
}

fn axes(p: &Painter, r: Rect, title: &str, y_label: &str) -> Rect {
    let font = FontId::proportional(13.0);
    p.text(
        r.left_top() + Vec2::new(4.0, 2.0),
        Align2::LEFT_TOP,
        title,
        font,
        Color32::from_gray(20),
    );
    let inner = Rect::from_min_max(r.min + Vec2::new(52.0, 30.0), r.max - Vec2::new(12.0, 40.0));
    let ink = Stroke::new(1.0, Color32::from_gray(60));
    p.line_segment([inner.left_bottom(), inner.right_bottom()], ink);
    p.line_segment([inner.left_bottom(), inner.left_top()], ink);
    p.text(
        Pos2::new(inner.left() + 4.0, inner.top() - 14.0),
        Align2::LEFT_TOP,
        y_label,
        FontId::proportional(11.0),
        Color32::from_gray(70),
    );
    inner
}

fn y_ticks(p: &Painter, inner: Rect, max: f64, fmt: impl Fn(f64) -> String) {
    for i in 0..=4 {
        let v = max * i as f64 / 4.0;
        let y = inner.bottom() - inner.height() * i as f32 / 4.0;
        p.line_segment(
            [Pos2::new(inner.left() - 4.0, y), Pos2::new(inner.left(), y)],
            Stroke::new(1.0, Color32::from_gray(60)),
        );
        p.line_segment(
            [Pos2::new(inner.left(), y), Pos2::new(inner.right(), y)],
            Stroke::new(0.5, Color32::from_gray(225)),
        );
        p.text(
            Pos2::new(inner.left() - 6.0, y),
            Align2::RIGHT_CENTER,
            fmt(v),
            FontId::proportional(10.0),
            Color32::from_gray(60),
        );
    }
}

/// Draws the three panels into `rect`.
pub fn draw(p: &Painter, rect: Rect, runs: &[EvalRun]) {
    p.rect_filled(rect, 0.0, Color32::WHITE);
    let pols = sorted_unique(runs.iter().map(|r| &r.policy));
    let fams = sorted_unique(runs.iter().map(|r| &r.family));
    let colour = |pol: &str| policy_colour(pols.iter().position(|x| x == pol).unwrap_or(0));
    let w = rect.width() / 3.0;
    let panel = |i: usize| {
        Rect::from_min_size(
            rect.min + Vec2::new(w * i as f32, 0.0),
            Vec2::new(w, rect.height() - 24.0),
        )
    };
    let small = FontId::proportional(10.5);

    // 1. Success rate per family and policy.
    let inner = axes(p, panel(0), "Success rate per world family", "success");
    y_ticks(p, inner, 1.0, |v| format!("{:.0}%", v * 100.0));
    for b in success_bars(runs, inner) {
        p.rect_filled(b.rect, 0.0, colour(&b.policy));
        p.text(
            b.rect.center_top() - Vec2::new(0.0, 2.0),
            Align2::CENTER_BOTTOM,
            format!("{}", b.runs),
            small.clone(),
            Color32::from_gray(60),
        );
    }
    let gw = inner.width() / fams.len().max(1) as f32;
    for (i, f) in fams.iter().enumerate() {
        p.text(
            Pos2::new(inner.left() + gw * (i as f32 + 0.5), inner.bottom() + 4.0),
            Align2::CENTER_TOP,
            f,
            small.clone(),
            Color32::from_gray(30),
        );
    }

    // 2. Simulated time per family and policy: every run a dot (hollow if
    // it failed), the median a bar.
    let tmax = runs
        .iter()
        .map(|r| r.sim_time)
        .filter(|t| t.is_finite())
        .fold(1.0, f64::max)
        * 1.05;
    let inner = axes(p, panel(1), "Simulated mission time", "seconds");
    y_ticks(p, inner, tmax, |v| format!("{v:.0}"));
    let gw = inner.width() / fams.len().max(1) as f32;
    let bw = gw * 0.8 / pols.len().max(1) as f32;
    for (fi, f) in fams.iter().enumerate() {
        for (pi, pol) in pols.iter().enumerate() {
            let mut ts: Vec<(f64, bool)> = runs
                .iter()
                .filter(|r| &r.family == f && &r.policy == pol && r.sim_time.is_finite())
                .map(|r| (r.sim_time, r.success))
                .collect();
            if ts.is_empty() {
                continue;
            }
            ts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let cx = inner.left() + fi as f32 * gw + gw * 0.1 + (pi as f32 + 0.5) * bw;
            let y = |t: f64| inner.bottom() - inner.height() * (t / tmax) as f32;
            let c = colour(pol);
            let n = ts.len();
            for (j, (t, ok)) in ts.iter().enumerate() {
                // Spread the dots sideways so equal times stay visible.
                let dx = if n > 1 {
                    (j as f32 / (n - 1) as f32 - 0.5) * bw * 0.6
                } else {
                    0.0
                };
                let at = Pos2::new(cx + dx, y(*t));
                if *ok {
                    p.circle_filled(at, 2.5, c);
                } else {
                    p.circle_stroke(at, 2.5, Stroke::new(1.0, c));
                }
            }
            let med = ts[n / 2].0;
            p.line_segment(
                [
                    Pos2::new(cx - bw * 0.4, y(med)),
                    Pos2::new(cx + bw * 0.4, y(med)),
                ],
                Stroke::new(2.5, c),
            );
        }
        p.text(
            Pos2::new(inner.left() + gw * (fi as f32 + 0.5), inner.bottom() + 4.0),
            Align2::CENTER_TOP,
            f,
            small.clone(),
            Color32::from_gray(30),
        );
    }

    // 3. Policy against policy: the first two policies' times on the same
    // case; below the diagonal the second is faster.
    let inner = axes(
        p,
        panel(2),
        "Policy against policy (same world and seed)",
        "",
    );
    if pols.len() >= 2 {
        let (a, b) = (&pols[0], &pols[1]);
        let by_case = |pol: &str| -> BTreeMap<&str, &EvalRun> {
            runs.iter()
                .filter(|r| r.policy == pol)
                .map(|r| (r.case.as_str(), r))
                .collect()
        };
        let (ma, mb) = (by_case(a), by_case(b));
        y_ticks(p, inner, tmax, |v| format!("{v:.0}"));
        let pos = |ta: f64, tb: f64| {
            Pos2::new(
                inner.left() + inner.width() * (ta / tmax) as f32,
                inner.bottom() - inner.height() * (tb / tmax) as f32,
            )
        };
        p.line_segment(
            [pos(0.0, 0.0), pos(tmax, tmax)],
            Stroke::new(1.0, Color32::from_gray(150)),
        );
        for (case, ra) in &ma {
            if let Some(rb) = mb.get(case) {
                let c = match (ra.success, rb.success) {
                    (true, true) => Color32::from_gray(40),
                    (true, false) => colour(a),
                    (false, true) => colour(b),
                    (false, false) => Color32::from_gray(170),
                };
                p.circle_filled(pos(ra.sim_time.max(0.0), rb.sim_time.max(0.0)), 3.0, c);
            }
        }
        p.text(
            Pos2::new(inner.center().x, inner.bottom() + 4.0),
            Align2::CENTER_TOP,
            format!("{a}: seconds"),
            small.clone(),
            Color32::from_gray(30),
        );
        p.text(
            Pos2::new(inner.left() + 4.0, inner.top() + 2.0),
            Align2::LEFT_TOP,
            format!("{b}: seconds (colour: only that policy succeeded)"),
            small.clone(),
            Color32::from_gray(60),
        );
    } else {
        p.text(
            inner.center(),
            Align2::CENTER_CENTER,
            "needs runs of two policies",
            small.clone(),
            Color32::from_gray(110),
        );
    }

    // Legend.
    let mut x = rect.left() + 10.0;
    let y = rect.bottom() - 12.0;
    for pol in &pols {
        p.rect_filled(
            Rect::from_center_size(Pos2::new(x + 5.0, y), Vec2::splat(9.0)),
            0.0,
            colour(pol),
        );
        let g = p.layout_no_wrap(
            pol.clone(),
            FontId::proportional(11.0),
            Color32::from_gray(30),
        );
        let gw = g.size().x;
        p.galley(Pos2::new(x + 13.0, y - g.size().y / 2.0), g, Color32::BLACK);
        x += gw + 30.0;
    }
    p.text(
        Pos2::new(x, y),
        Align2::LEFT_CENTER,
        "hollow dot: failed run; bar: median; number over a bar: runs",
        FontId::proportional(11.0),
        Color32::from_gray(90),
    );
}

/// The plots as one picture.
pub fn render(runs: &[EvalRun], width: u32, height: u32) -> Image {
    raster::render(width, height, 1.0, Color32::WHITE, |ctx| {
        let p = ctx.layer_painter(egui::LayerId::background());
        draw(&p, ctx.content_rect(), runs);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(family: &str, policy: &str, case: u32, success: bool, t: f64) -> EvalRun {
        EvalRun {
            family: family.into(),
            policy: policy.into(),
            case: format!("{family}/{case}"),
            success,
            sim_time: t,
        }
    }

    #[test]
    fn bars_are_as_tall_as_the_success_rate_and_drawn_in_the_policy_colour() {
        let mut runs = Vec::new();
        for i in 0..4 {
            runs.push(run("grid", "rule", i, i < 3, 300.0 + i as f64));
            runs.push(run("grid", "llm", i, i < 1, 250.0));
            runs.push(run("mall", "rule", i, true, 330.0));
            runs.push(run("mall", "llm", i, false, 900.0));
        }
        let plot = Rect::from_min_max(Pos2::new(0.0, 0.0), Pos2::new(400.0, 200.0));
        let bars = success_bars(&runs, plot);
        assert_eq!(bars.len(), 4);
        let find = |f: &str, p: &str| {
            bars.iter()
                .find(|b| b.family == f && b.policy == p)
                .unwrap()
        };
        assert_eq!(find("grid", "rule").rate, 0.75);
        assert!((find("grid", "rule").rect.height() - 150.0).abs() < 0.01);
        assert_eq!(find("mall", "llm").rect.height(), 0.0);
        assert_eq!(find("mall", "rule").runs, 4);

        // In the picture: the first panel's inner rectangle is where the
        // bars are laid out; sample the middle of a full bar.
        let img = render(&runs, 1200, 420);
        let panel = Rect::from_min_size(Pos2::ZERO, Vec2::new(400.0, 420.0 - 24.0));
        let inner = Rect::from_min_max(
            panel.min + Vec2::new(52.0, 30.0),
            panel.max - Vec2::new(12.0, 40.0),
        );
        let bars = success_bars(&runs, inner);
        let full = bars
            .iter()
            .find(|b| b.family == "mall" && b.policy == "rule")
            .unwrap();
        let c = full.rect.center();
        // Policies sort as llm, rule: rule is the second colour.
        let want = policy_colour(1).to_array();
        assert_eq!(img.pixel(c.x as u32, c.y as u32), Some(want));
        let empty = bars
            .iter()
            .find(|b| b.family == "mall" && b.policy == "llm")
            .unwrap();
        let above = empty.rect.center() - Vec2::new(0.0, 40.0);
        assert_ne!(
            img.pixel(above.x as u32, above.y as u32),
            Some(policy_colour(0).to_array())
        );
    }
}
