//! Plots of many runs (for `canopy eval`), one picture each: the success
//! rate per world family and policy ([`render_success`]), the simulated
//! mission times per family and policy ([`render_times`]), and one policy
//! against another on the same episodes ([`render_pair`]). Drawn with
//! egui's painter and rendered like every other picture here.
//!
//! Families and policies keep the order in which they first appear in the
//! runs (a sweep's order), so the first policy given is the baseline.

use crate::raster::{self, Image};
use egui::epaint::TextShape;
use egui::text::{LayoutJob, TextWrapping};
use egui::{Align2, Color32, FontId, Painter, Pos2, Rect, Shape, Stroke, Vec2};
use std::collections::BTreeMap;

/// One evaluated run.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalRun {
    /// The world family (e.g. `default`, `gen:3x3`), as the plots name it.
    pub family: String,
    /// The policy that ran (e.g. `rule`, `llm`, `graph`).
    pub policy: String,
    /// Pairs runs across policies: the same world, order, faults and seed.
    pub case: String,
    pub success: bool,
    /// Simulated mission time, seconds.
    pub sim_time: f64,
}

/// A palette that tells up to eight policies apart (also in grey scale:
/// the first four differ in lightness).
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

const INK: Color32 = Color32::from_gray(25);
const MUTED: Color32 = Color32::from_gray(95);
const GRID: Color32 = Color32::from_gray(226);

/// The distinct values in order of first appearance.
pub fn first_seen<'a>(it: impl Iterator<Item = &'a String>) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for s in it {
        if !v.contains(s) {
            v.push(s.clone());
        }
    }
    v
}

/// The 95 % Wilson score interval of `k` successes in `n` runs.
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

/// A "nice" axis top and step (1, 2, 2.5 or 5 times a power of ten) with
/// about five steps up to `max`.
pub fn nice_axis(max: f64) -> (f64, f64) {
    let max = if max.is_finite() && max > 0.0 {
        max
    } else {
        1.0
    };
    let raw = max / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    ((max / step).ceil() * step, step)
}

fn fmt_tick(v: f64, step: f64) -> String {
    if step.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// The frame of one chart: white page, title and subtitle, a legend row,
/// axis titles (the y title turned upright); returns the plotting area.
struct Frame<'a> {
    title: &'a str,
    subtitle: &'a str,
    x_title: &'a str,
    y_title: &'a str,
    legend: &'a [(Swatch, String)],
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
enum Swatch {
    Box(Color32),
    Dot(Color32),
    Ring(Color32),
    Line(Color32),
    Dash(Color32),
}

fn draw_swatch(p: &Painter, c: Pos2, s: Swatch) {
    match s {
        Swatch::Box(col) => {
            p.rect_filled(Rect::from_center_size(c, Vec2::splat(12.0)), 1.0, col);
        }
        Swatch::Dot(col) => {
            p.circle_filled(c, 4.5, col);
        }
        Swatch::Ring(col) => {
            p.circle_stroke(c, 4.0, Stroke::new(1.5, col));
        }
        Swatch::Line(col) => {
            p.line_segment(
                [c - Vec2::new(8.0, 0.0), c + Vec2::new(8.0, 0.0)],
                Stroke::new(3.0, col),
            );
        }
        Swatch::Dash(col) => {
            p.extend(Shape::dashed_line(
                &[c - Vec2::new(9.0, 0.0), c + Vec2::new(9.0, 0.0)],
                Stroke::new(1.5, col),
                4.0,
                3.0,
            ));
        }
    }
}

/// Draws the legend entries left to right from `at`, wrapping at `right`;
/// returns the y below the last row.
fn legend(p: &Painter, at: Pos2, right: f32, items: &[(Swatch, String)]) -> f32 {
    let font = FontId::proportional(13.0);
    let row_h = 20.0;
    let (mut x, mut y) = (at.x, at.y);
    for (s, label) in items {
        let g = p.layout_no_wrap(label.clone(), font.clone(), INK);
        let w = 22.0 + g.size().x + 18.0;
        if x + w > right && x > at.x {
            x = at.x;
            y += row_h;
        }
        draw_swatch(p, Pos2::new(x + 8.0, y + row_h / 2.0), *s);
        p.galley(Pos2::new(x + 22.0, y + (row_h - g.size().y) / 2.0), g, INK);
        x += w;
    }
    y + row_h
}

impl Frame<'_> {
    fn draw(&self, p: &Painter, rect: Rect) -> Rect {
        p.rect_filled(rect, 0.0, Color32::WHITE);
        let left = rect.left() + 16.0;
        p.text(
            Pos2::new(left, rect.top() + 12.0),
            Align2::LEFT_TOP,
            self.title,
            FontId::proportional(20.0),
            INK,
        );
        let sub = p.layout(
            self.subtitle.to_string(),
            FontId::proportional(13.0),
            MUTED,
            rect.width() - 32.0,
        );
        let sub_h = sub.size().y;
        p.galley(Pos2::new(left, rect.top() + 40.0), sub, MUTED);
        let below = legend(
            p,
            Pos2::new(left, rect.top() + 46.0 + sub_h),
            rect.right() - 16.0,
            self.legend,
        );
        let inner = Rect::from_min_max(
            Pos2::new(rect.left() + 78.0, below + 14.0),
            Pos2::new(rect.right() - 24.0, rect.bottom() - 70.0),
        );
        // Axis titles: x under the tick labels, y turned to read upwards.
        p.text(
            Pos2::new(inner.center().x, rect.bottom() - 12.0),
            Align2::CENTER_BOTTOM,
            self.x_title,
            FontId::proportional(14.0),
            INK,
        );
        let g = p.layout_no_wrap(self.y_title.to_string(), FontId::proportional(14.0), INK);
        let w = g.size().x;
        p.add(
            TextShape::new(
                Pos2::new(rect.left() + 14.0, inner.center().y + w / 2.0),
                g,
                INK,
            )
            .with_angle(-std::f32::consts::FRAC_PI_2),
        );
        inner
    }
}

/// Horizontal grid lines and labelled ticks from 0 to `top` every `step`.
fn y_axis(p: &Painter, inner: Rect, top: f64, step: f64, fmt: impl Fn(f64) -> String) {
    let ink = Stroke::new(1.0, Color32::from_gray(60));
    let n = (top / step).round() as usize;
    for i in 0..=n {
        let v = step * i as f64;
        let y = inner.bottom() - inner.height() * (v / top) as f32;
        if i > 0 {
            p.line_segment(
                [Pos2::new(inner.left(), y), Pos2::new(inner.right(), y)],
                Stroke::new(1.0, GRID),
            );
        }
        p.line_segment(
            [Pos2::new(inner.left() - 5.0, y), Pos2::new(inner.left(), y)],
            ink,
        );
        p.text(
            Pos2::new(inner.left() - 8.0, y),
            Align2::RIGHT_CENTER,
            fmt(v),
            FontId::proportional(13.0),
            MUTED,
        );
    }
    p.line_segment([inner.left_bottom(), inner.left_top()], ink);
    p.line_segment([inner.left_bottom(), inner.right_bottom()], ink);
}

/// A category label under the x axis, centred on `x`, wrapped into `width`
/// (two rows at most, then an ellipsis) so neighbours never overlap.
fn category_label(p: &Painter, x: f32, y: f32, width: f32, text: &str) {
    let mut job = LayoutJob::simple(text.to_string(), FontId::proportional(13.0), INK, width);
    job.wrap = TextWrapping {
        max_width: width.max(8.0),
        max_rows: 2,
        break_anywhere: false,
        overflow_character: Some('…'),
    };
    job.halign = egui::Align::Center;
    let g = p.layout_job(job);
    p.galley(Pos2::new(x, y), g, INK);
}

fn no_data(p: &Painter, inner: Rect, why: &str) {
    p.text(
        inner.center(),
        Align2::CENTER_CENTER,
        why,
        FontId::proportional(15.0),
        MUTED,
    );
}

fn policy_legend(pols: &[String], swatch: fn(Color32) -> Swatch) -> Vec<(Swatch, String)> {
    pols.iter()
        .enumerate()
        .map(|(i, p)| (swatch(policy_colour(i)), p.clone()))
        .collect()
}

/// One bar of the success chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    pub family: String,
    pub policy: String,
    pub successes: usize,
    pub runs: usize,
    pub rate: f64,
    /// The bar, from the axis to its rate.
    pub rect: Rect,
}

/// The success bars laid out in `plot` (the plotting area, 0 % at the
/// bottom, 100 % at the top).
pub fn success_bars(runs: &[EvalRun], plot: Rect) -> Vec<Bar> {
    let fams = first_seen(runs.iter().map(|r| &r.family));
    let pols = first_seen(runs.iter().map(|r| &r.policy));
    let mut out = Vec::new();
    if fams.is_empty() {
        return out;
    }
    let group_w = plot.width() / fams.len() as f32;
    // Bars no wider than 90 px, centred in their family's slot.
    let bar_w = ((group_w * 0.8) / pols.len() as f32).min(90.0);
    let pad = (group_w - bar_w * pols.len() as f32) / 2.0;
    for (fi, f) in fams.iter().enumerate() {
        for (pi, p) in pols.iter().enumerate() {
            let rs: Vec<&EvalRun> = runs
                .iter()
                .filter(|r| &r.family == f && &r.policy == p)
                .collect();
            if rs.is_empty() {
                continue;
            }
            let k = rs.iter().filter(|r| r.success).count();
            let rate = k as f64 / rs.len() as f64;
            let x = plot.left() + fi as f32 * group_w + pad + pi as f32 * bar_w;
            let top = plot.bottom() - plot.height() * rate as f32;
            out.push(Bar {
                family: f.clone(),
                policy: p.clone(),
                successes: k,
                runs: rs.len(),
                rate,
                rect: Rect::from_min_max(
                    Pos2::new(x + bar_w * 0.05, top),
                    Pos2::new(x + bar_w * 0.95, plot.bottom()),
                ),
            });
        }
    }
    out
}

/// Where [`draw_success`] puts the bars' 0..100 % scale inside the frame's
/// plotting area: headroom above 100 % for the counts.
fn success_scale(inner: Rect) -> Rect {
    Rect::from_min_max(inner.min + Vec2::new(0.0, 26.0), inner.max)
}

/// The success chart: a bar per family and policy with its 95 % interval
/// and `successes/runs` over it.
pub fn draw_success(p: &Painter, rect: Rect, runs: &[EvalRun]) -> Rect {
    let pols = first_seen(runs.iter().map(|r| &r.policy));
    let fams = first_seen(runs.iter().map(|r| &r.family));
    let legend = policy_legend(&pols, Swatch::Box);
    let inner = Frame {
        title: "Success rate per world family",
        subtitle: "Successful runs / runs over each bar; whiskers: 95 % Wilson interval. \
                   Success is ground truth: every item delivered and the robot back in the pickup zone.",
        x_title: "world family",
        y_title: "success rate",
        legend: &legend,
    }
    .draw(p, rect);
    let scale = success_scale(inner);
    // Ticks on the 0..100 % scale, the headroom above unlabelled.
    let ink = Stroke::new(1.0, Color32::from_gray(60));
    for i in 0..=5 {
        let y = scale.bottom() - scale.height() * i as f32 / 5.0;
        if i > 0 {
            p.line_segment(
                [Pos2::new(scale.left(), y), Pos2::new(scale.right(), y)],
                Stroke::new(1.0, GRID),
            );
        }
        p.line_segment(
            [Pos2::new(scale.left() - 5.0, y), Pos2::new(scale.left(), y)],
            ink,
        );
        p.text(
            Pos2::new(scale.left() - 8.0, y),
            Align2::RIGHT_CENTER,
            format!("{}%", i * 20),
            FontId::proportional(13.0),
            MUTED,
        );
    }
    p.line_segment([inner.left_bottom(), inner.left_top()], ink);
    p.line_segment([inner.left_bottom(), inner.right_bottom()], ink);
    if runs.is_empty() {
        no_data(p, inner, "no finished runs");
        return scale;
    }
    let bars = success_bars(runs, scale);
    for b in &bars {
        let c = policy_colour(pols.iter().position(|x| x == &b.policy).unwrap_or(0));
        p.rect_filled(b.rect, 0.0, c);
        let [lo, hi] = wilson95(b.successes, b.runs);
        let y = |v: f64| scale.bottom() - scale.height() * v as f32;
        let cx = b.rect.center().x;
        let w = Stroke::new(1.5, Color32::from_gray(35));
        let half = (b.rect.width() * 0.2).clamp(2.0, 8.0);
        p.line_segment([Pos2::new(cx, y(lo)), Pos2::new(cx, y(hi))], w);
        for v in [lo, hi] {
            p.line_segment([Pos2::new(cx - half, y(v)), Pos2::new(cx + half, y(v))], w);
        }
        // The count over the whisker, smaller if the bar is narrow, left
        // out if even that would run into the neighbour.
        let text = format!("{}/{}", b.successes, b.runs);
        let slot = b.rect.width() / 0.9;
        for size in [13.0, 10.5] {
            let g = p.layout_no_wrap(text.clone(), FontId::proportional(size), INK);
            if g.size().x <= slot {
                let top = y(hi).min(b.rect.top()) - 5.0;
                p.galley(Pos2::new(cx - g.size().x / 2.0, top - g.size().y), g, INK);
                break;
            }
        }
    }
    let gw = inner.width() / fams.len() as f32;
    for (i, f) in fams.iter().enumerate() {
        category_label(
            p,
            inner.left() + gw * (i as f32 + 0.5),
            inner.bottom() + 6.0,
            gw - 6.0,
            f,
        );
    }
    scale
}

/// The success chart as a picture.
pub fn render_success(runs: &[EvalRun], width: u32, height: u32) -> Image {
    raster::render(width, height, 1.0, Color32::WHITE, |ctx| {
        let p = ctx.layer_painter(egui::LayerId::background());
        draw_success(&p, ctx.content_rect(), runs);
    })
}

/// The time chart: every run a dot (hollow if it failed), the median of
/// the successful runs a bar, and the time bound (if given) dashed.
pub fn draw_times(p: &Painter, rect: Rect, runs: &[EvalRun], time_bound: Option<f64>) {
    let pols = first_seen(runs.iter().map(|r| &r.policy));
    let fams = first_seen(runs.iter().map(|r| &r.family));
    let data_max = runs
        .iter()
        .map(|r| r.sim_time)
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max);
    // The bound is drawn when the data come near it; far above every run it
    // would squash the dots into the bottom of the chart, so it is named.
    let bound = time_bound.filter(|b| b.is_finite() && *b > 0.0);
    let shown_bound = bound.filter(|b| data_max >= 0.6 * b);
    let mut legend = policy_legend(&pols, Swatch::Dot);
    legend.push((Swatch::Ring(MUTED), "failed run".into()));
    legend.push((Swatch::Line(MUTED), "median of the successful runs".into()));
    match (bound, shown_bound) {
        (Some(b), Some(_)) => legend.push((
            Swatch::Dash(Color32::from_gray(80)),
            format!("time bound ({b:.0} s)"),
        )),
        (Some(b), None) => legend.push((
            Swatch::Dash(Color32::from_gray(80)),
            format!("time bound {b:.0} s, above every run"),
        )),
        _ => {}
    }
    let inner = Frame {
        title: "Simulated mission time per world family",
        subtitle: "One dot per run, spread sideways so equal times stay visible. \
                   A run that hit the time bound failed at the bound.",
        x_title: "world family",
        y_title: "simulated time (s)",
        legend: &legend,
    }
    .draw(p, rect);
    let tmax = data_max.max(shown_bound.unwrap_or(0.0));
    let (top, step) = nice_axis(tmax * 1.02);
    y_axis(p, inner, top, step, |v| fmt_tick(v, step));
    if runs.is_empty() {
        no_data(p, inner, "no finished runs");
        return;
    }
    let y = |t: f64| inner.bottom() - inner.height() * (t.clamp(0.0, top) / top) as f32;
    if let Some(b) = shown_bound {
        p.extend(Shape::dashed_line(
            &[
                Pos2::new(inner.left(), y(b)),
                Pos2::new(inner.right(), y(b)),
            ],
            Stroke::new(1.5, Color32::from_gray(80)),
            6.0,
            4.0,
        ));
    }
    let gw = inner.width() / fams.len() as f32;
    let bw = (gw * 0.8 / pols.len() as f32).min(110.0);
    let pad = (gw - bw * pols.len() as f32) / 2.0;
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
            let cx = inner.left() + fi as f32 * gw + pad + (pi as f32 + 0.5) * bw;
            let c = policy_colour(pi);
            let n = ts.len();
            for (j, (t, ok)) in ts.iter().enumerate() {
                // Alternate sides so a run of equal times fans out.
                let dx = if n > 1 {
                    let k = (j % 7) as f32 - 3.0;
                    k / 3.0 * bw * 0.3
                } else {
                    0.0
                };
                let at = Pos2::new(cx + dx, y(*t));
                if *ok {
                    p.circle_filled(at, 3.5, c);
                } else {
                    p.circle_stroke(at, 3.5, Stroke::new(1.5, c));
                }
            }
            let ok: Vec<f64> = ts.iter().filter(|t| t.1).map(|t| t.0).collect();
            if !ok.is_empty() {
                let med = ok[(ok.len() - 1) / 2];
                p.line_segment(
                    [
                        Pos2::new(cx - bw * 0.42, y(med)),
                        Pos2::new(cx + bw * 0.42, y(med)),
                    ],
                    Stroke::new(3.0, c),
                );
            }
        }
        category_label(
            p,
            inner.left() + gw * (fi as f32 + 0.5),
            inner.bottom() + 6.0,
            gw - 6.0,
            f,
        );
    }
}

/// The time chart as a picture.
pub fn render_times(runs: &[EvalRun], time_bound: Option<f64>, width: u32, height: u32) -> Image {
    raster::render(width, height, 1.0, Color32::WHITE, |ctx| {
        let p = ctx.layer_painter(egui::LayerId::background());
        draw_times(&p, ctx.content_rect(), runs, time_bound);
    })
}

/// What happened to one case under the two policies of a pair chart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairOutcome {
    Both,
    OnlyA,
    OnlyB,
    Neither,
}

/// The cases both policies ran: `(a's time, b's time, outcome)`, in case
/// order.
pub fn pairs(runs: &[EvalRun], a: &str, b: &str) -> Vec<(f64, f64, PairOutcome)> {
    let by_case = |pol: &str| -> BTreeMap<&str, &EvalRun> {
        runs.iter()
            .filter(|r| r.policy == pol)
            .map(|r| (r.case.as_str(), r))
            .collect()
    };
    let (ma, mb) = (by_case(a), by_case(b));
    ma.iter()
        .filter_map(|(case, ra)| {
            let rb = mb.get(case)?;
            let o = match (ra.success, rb.success) {
                (true, true) => PairOutcome::Both,
                (true, false) => PairOutcome::OnlyA,
                (false, true) => PairOutcome::OnlyB,
                (false, false) => PairOutcome::Neither,
            };
            Some((ra.sim_time, rb.sim_time, o))
        })
        .collect()
}

/// The colours of a pair chart's outcomes, given the two policies' colours.
pub fn pair_colour(o: PairOutcome, ca: Color32, cb: Color32) -> Color32 {
    match o {
        PairOutcome::Both => Color32::from_gray(30),
        PairOutcome::OnlyA => ca,
        PairOutcome::OnlyB => cb,
        PairOutcome::Neither => Color32::from_gray(150),
    }
}

/// Policy `b` against policy `a` on the same cases: a's time across, b's
/// up, equal scales, the diagonal for equal times. `ca`/`cb` are the
/// policies' colours (as in the other charts). Returns the plotting area.
pub fn draw_pair(
    p: &Painter,
    rect: Rect,
    runs: &[EvalRun],
    (a, ca): (&str, Color32),
    (b, cb): (&str, Color32),
) -> (Rect, f64) {
    let ps = pairs(runs, a, b);
    let count = |o: PairOutcome| ps.iter().filter(|x| x.2 == o).count();
    let legend = vec![
        (
            Swatch::Dot(pair_colour(PairOutcome::Both, ca, cb)),
            format!("both succeeded ({})", count(PairOutcome::Both)),
        ),
        (
            Swatch::Dot(ca),
            format!("only {a} succeeded ({})", count(PairOutcome::OnlyA)),
        ),
        (
            Swatch::Dot(cb),
            format!("only {b} succeeded ({})", count(PairOutcome::OnlyB)),
        ),
        (
            Swatch::Ring(pair_colour(PairOutcome::Neither, ca, cb)),
            format!("neither ({})", count(PairOutcome::Neither)),
        ),
    ];
    let title = format!("{b} against {a} on the same episodes");
    let x_title = format!("{a}: simulated time (s)");
    let y_title = format!("{b}: simulated time (s)");
    let frame = Frame {
        title: &title,
        subtitle: "Same world, order, faults and seed. Below the diagonal the second policy was faster, above it the first.",
        x_title: "",
        y_title: &y_title,
        legend: &legend,
    }
    .draw(p, rect);
    // Equal scales: a square plotting area at the left of the frame's, the
    // numbers of the comparison to its right.
    let side = frame.width().min(frame.height());
    let inner = Rect::from_min_size(
        Pos2::new(frame.left(), frame.bottom() - side),
        Vec2::splat(side),
    );
    p.text(
        Pos2::new(inner.center().x, rect.bottom() - 12.0),
        Align2::CENTER_BOTTOM,
        &x_title,
        FontId::proportional(14.0),
        INK,
    );
    pair_summary(p, rect, inner, &ps, a, b);
    let tmax = ps
        .iter()
        .flat_map(|x| [x.0, x.1])
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max);
    let (top, step) = nice_axis(tmax * 1.02);
    y_axis(p, inner, top, step, |v| fmt_tick(v, step));
    x_axis(p, inner, top, step);
    let pos = |ta: f64, tb: f64| {
        Pos2::new(
            inner.left() + inner.width() * (ta.clamp(0.0, top) / top) as f32,
            inner.bottom() - inner.height() * (tb.clamp(0.0, top) / top) as f32,
        )
    };
    p.line_segment(
        [pos(0.0, 0.0), pos(top, top)],
        Stroke::new(1.0, Color32::from_gray(140)),
    );
    let diag = p.layout_no_wrap("equal time".into(), FontId::proportional(12.0), MUTED);
    let at = pos(top * 0.8, top * 0.8);
    p.add(
        TextShape::new(at + Vec2::new(9.0, 9.0), diag, MUTED)
            .with_angle(-std::f32::consts::FRAC_PI_4),
    );
    if ps.is_empty() {
        no_data(p, inner, &format!("no episode ran under both {a} and {b}"));
    }
    // Failures under neither policy first, so the informative dots are on top.
    for pass in [true, false] {
        for (ta, tb, o) in &ps {
            if (*o == PairOutcome::Neither) != pass {
                continue;
            }
            let at = pos(*ta, *tb);
            let c = pair_colour(*o, ca, cb);
            if *o == PairOutcome::Neither {
                p.circle_stroke(at, 4.0, Stroke::new(1.5, c));
            } else {
                p.circle_filled(at, 4.0, c);
            }
        }
    }
    // Deterministic runs often coincide: say how many dots share a place.
    let mut stacks: BTreeMap<(i32, i32), usize> = BTreeMap::new();
    for (ta, tb, _) in &ps {
        let at = pos(*ta, *tb);
        *stacks
            .entry((at.x.round() as i32, at.y.round() as i32))
            .or_default() += 1;
    }
    for ((x, y), n) in stacks {
        if n > 1 {
            p.text(
                Pos2::new(x as f32 + 7.0, y as f32),
                Align2::LEFT_CENTER,
                format!("×{n}"),
                FontId::proportional(12.0),
                MUTED,
            );
        }
    }
    (inner, top)
}

/// The numbers of a pair comparison, as lines right of the plot when
/// there is room.
fn pair_summary(
    p: &Painter,
    rect: Rect,
    inner: Rect,
    ps: &[(f64, f64, PairOutcome)],
    a: &str,
    b: &str,
) {
    let count = |o: PairOutcome| ps.iter().filter(|x| x.2 == o).count();
    let both: Vec<f64> = ps
        .iter()
        .filter(|x| x.2 == PairOutcome::Both)
        .map(|x| x.1 - x.0)
        .collect();
    let mut lines = vec![
        format!("{} episodes ran under both policies.", ps.len()),
        format!(
            "Successes: {a} {}, {b} {}.",
            count(PairOutcome::Both) + count(PairOutcome::OnlyA),
            count(PairOutcome::Both) + count(PairOutcome::OnlyB)
        ),
    ];
    if !both.is_empty() {
        let faster = |f: fn(&f64) -> bool| both.iter().filter(|d| f(d)).count();
        let mut d = both.clone();
        d.sort_by(f64::total_cmp);
        lines.push(format!(
            "Where both succeeded ({}): {b} faster in {}, {a} faster in {}, equal in {}.",
            both.len(),
            faster(|d| *d < -0.05),
            faster(|d| *d > 0.05),
            faster(|d| d.abs() <= 0.05),
        ));
        lines.push(format!(
            "Median time {b} − {a}: {:+.1} s.",
            d[(d.len() - 1) / 2]
        ));
    }
    let text_left = inner.right() + 40.0;
    if rect.right() - 16.0 - text_left > 120.0 {
        let mut y = inner.top() + 10.0;
        for l in lines {
            let g = p.layout(
                l,
                FontId::proportional(14.0),
                INK,
                rect.right() - 16.0 - text_left,
            );
            let h = g.size().y;
            p.galley(Pos2::new(text_left, y), g, INK);
            y += h + 8.0;
        }
    }
}

/// Ticks, labels and vertical grid lines of an x axis from 0 to `top`.
fn x_axis(p: &Painter, inner: Rect, top: f64, step: f64) {
    let n = (top / step).round() as usize;
    for i in 0..=n {
        let v = step * i as f64;
        let x = inner.left() + inner.width() * (v / top) as f32;
        if i > 0 {
            p.line_segment(
                [Pos2::new(x, inner.top()), Pos2::new(x, inner.bottom())],
                Stroke::new(1.0, GRID),
            );
        }
        p.line_segment(
            [
                Pos2::new(x, inner.bottom()),
                Pos2::new(x, inner.bottom() + 5.0),
            ],
            Stroke::new(1.0, Color32::from_gray(60)),
        );
        p.text(
            Pos2::new(x, inner.bottom() + 7.0),
            Align2::CENTER_TOP,
            fmt_tick(v, step),
            FontId::proportional(13.0),
            MUTED,
        );
    }
}

/// The pair chart as a picture; `ia`/`ib` are the policies' palette
/// indices (their places in the sweep), so colours match the other charts.
pub fn render_pair(
    runs: &[EvalRun],
    (a, ia): (&str, usize),
    (b, ib): (&str, usize),
    width: u32,
    height: u32,
) -> Image {
    raster::render(width, height, 1.0, Color32::WHITE, |ctx| {
        let p = ctx.layer_painter(egui::LayerId::background());
        draw_pair(
            &p,
            ctx.content_rect(),
            runs,
            (a, policy_colour(ia)),
            (b, policy_colour(ib)),
        );
    })
}

/// Every plot of a set of runs, named by the file it is written to:
/// `success.png`, `sim_time.png`, and with two or more policies
/// `A_vs_B.png` for the first policy (the baseline) against each other.
pub fn render_all(
    runs: &[EvalRun],
    time_bound: Option<f64>,
    width: u32,
    height: u32,
) -> Vec<(String, Image)> {
    let pols = first_seen(runs.iter().map(|r| &r.policy));
    let mut out = vec![
        (
            "success.png".to_string(),
            render_success(runs, width, height),
        ),
        (
            "sim_time.png".to_string(),
            render_times(runs, time_bound, width, height),
        ),
    ];
    for (ib, b) in pols.iter().enumerate().skip(1) {
        out.push((
            format!("{}_vs_{}.png", file_safe(&pols[0]), file_safe(b)),
            render_pair(runs, (&pols[0], 0), (b, ib), width, height),
        ));
    }
    out
}

fn file_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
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

    fn sample() -> Vec<EvalRun> {
        let mut runs = Vec::new();
        for i in 0..4 {
            runs.push(run("grid", "rule", i, i < 3, 300.0 + i as f64));
            runs.push(run("grid", "llm", i, i < 1, 250.0));
            runs.push(run("mall", "rule", i, true, 330.0));
            runs.push(run("mall", "llm", i, false, 900.0));
        }
        runs
    }

    #[test]
    fn nice_axes_cover_the_data_in_round_steps() {
        assert_eq!(nice_axis(900.0), (1000.0, 200.0));
        assert_eq!(nice_axis(31.0), (40.0, 10.0));
        assert_eq!(nice_axis(450.0), (500.0, 100.0));
        assert_eq!(nice_axis(1.0), (1.0, 0.2));
        assert_eq!(nice_axis(0.0), (1.0, 0.2));
        let (top, step) = nice_axis(1234.0);
        assert!(top >= 1234.0 && (top / step) <= 6.0);
    }

    #[test]
    fn bars_are_as_tall_as_the_success_rate_and_drawn_in_the_policy_colour() {
        let runs = sample();
        let plot = Rect::from_min_max(Pos2::new(0.0, 0.0), Pos2::new(400.0, 200.0));
        let bars = success_bars(&runs, plot);
        assert_eq!(bars.len(), 4);
        let find = |bars: &[Bar], f: &str, p: &str| {
            bars.iter()
                .find(|b| b.family == f && b.policy == p)
                .unwrap()
                .clone()
        };
        assert_eq!(find(&bars, "grid", "rule").rate, 0.75);
        assert!((find(&bars, "grid", "rule").rect.height() - 150.0).abs() < 0.01);
        assert_eq!(find(&bars, "mall", "llm").rect.height(), 0.0);
        assert_eq!(find(&bars, "mall", "rule").runs, 4);

        // In the picture: lay the chart out the same way, sample the middle
        // of a full bar (rule: the first policy seen, the first colour).
        let img = render_success(&runs, 1000, 600);
        let mut scale = Rect::NOTHING;
        let _ = raster::render(1000, 600, 1.0, Color32::WHITE, |ctx| {
            let p = ctx.layer_painter(egui::LayerId::background());
            scale = draw_success(&p, ctx.content_rect(), &runs);
        });
        let bars = success_bars(&runs, scale);
        // Off the centre line, where the whisker runs.
        let off = |b: Bar| b.rect.center() - Vec2::new(b.rect.width() * 0.25, 0.0);
        let c = off(find(&bars, "mall", "rule"));
        assert_eq!(
            img.pixel(c.x as u32, c.y as u32),
            Some(policy_colour(0).to_array())
        );
        let c = off(find(&bars, "grid", "llm"));
        assert_eq!(
            img.pixel(c.x as u32, c.y as u32),
            Some(policy_colour(1).to_array())
        );
        // Above an empty bar is the page, not the policy's colour.
        let e = find(&bars, "mall", "llm").rect.center() - Vec2::new(0.0, 60.0);
        assert_ne!(
            img.pixel(e.x as u32, e.y as u32),
            Some(policy_colour(1).to_array())
        );
    }

    #[test]
    fn pairs_match_cases_and_class_the_outcomes() {
        let runs = sample();
        let ps = pairs(&runs, "rule", "llm");
        assert_eq!(ps.len(), 8);
        let n = |o| ps.iter().filter(|x| x.2 == o).count();
        assert_eq!(n(PairOutcome::Both), 1);
        assert_eq!(n(PairOutcome::OnlyA), 6);
        assert_eq!(n(PairOutcome::OnlyB), 0);
        assert_eq!(n(PairOutcome::Neither), 1);
        // Each pair is a dot at (a's time, b's time) in its outcome colour.
        let ca = policy_colour(0);
        let cb = policy_colour(1);
        let img = render_pair(&runs, ("rule", 0), ("llm", 1), 1000, 700);
        let mut layout = (Rect::NOTHING, 0.0);
        let _ = raster::render(1000, 700, 1.0, Color32::WHITE, |ctx| {
            let p = ctx.layer_painter(egui::LayerId::background());
            layout = draw_pair(&p, ctx.content_rect(), &runs, ("rule", ca), ("llm", cb));
        });
        let (inner, top) = layout;
        // mall: rule 330 s succeeded, llm 900 s failed -> only rule.
        let at = Pos2::new(
            inner.left() + inner.width() * (330.0 / top) as f32,
            inner.bottom() - inner.height() * (900.0 / top) as f32,
        );
        assert_eq!(img.pixel(at.x as u32, at.y as u32), Some(ca.to_array()));
    }

    #[test]
    fn every_chart_is_written_and_the_pair_only_with_two_policies() {
        let runs = sample();
        let all = render_all(&runs, Some(900.0), 800, 500);
        let names: Vec<&str> = all.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["success.png", "sim_time.png", "rule_vs_llm.png"]);
        let one: Vec<EvalRun> = runs.into_iter().filter(|r| r.policy == "rule").collect();
        assert_eq!(render_all(&one, None, 800, 500).len(), 2);
        // No runs: the charts still draw (saying so), nothing panics.
        assert_eq!(render_all(&[], None, 800, 500).len(), 2);
    }
}
