//! A behaviour tree drawn as an outline: one row per node, indented by
//! depth, joined by elbow lines, each row a badge coloured by status. Used
//! for the tree at a tick (snapshots, the viewer) and the static tree
//! (`canopy tree render`).

use egui::{Align2, Color32, FontId, Painter, Pos2, Rect, Stroke, Vec2};

/// A status colour class.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tone {
    Running,
    Success,
    Failure,
    Halted,
    Idle,
    /// A status from an earlier tick (paler).
    EarlierSuccess,
    EarlierFailure,
    EarlierRunning,
    /// Static trees: no status.
    Plain,
}

impl Tone {
    /// (fill, text) colours; the five live states differ in hue and
    /// lightness so they part even in grey print.
    pub fn colours(self) -> (Color32, Color32) {
        match self {
            Tone::Running => (Color32::from_rgb(31, 119, 220), Color32::WHITE),
            Tone::Success => (Color32::from_rgb(46, 160, 67), Color32::WHITE),
            Tone::Failure => (Color32::from_rgb(214, 39, 40), Color32::WHITE),
            Tone::Halted => (Color32::from_rgb(255, 170, 40), Color32::BLACK),
            Tone::Idle => (Color32::from_rgb(236, 236, 236), Color32::from_gray(90)),
            Tone::EarlierSuccess => (Color32::from_rgb(200, 235, 205), Color32::from_gray(40)),
            Tone::EarlierFailure => (Color32::from_rgb(248, 205, 205), Color32::from_gray(40)),
            Tone::EarlierRunning => (Color32::from_rgb(205, 222, 248), Color32::from_gray(40)),
            Tone::Plain => (Color32::from_rgb(242, 244, 248), Color32::from_gray(20)),
        }
    }

    /// Word for the legend.
    pub fn word(self) -> &'static str {
        match self {
            Tone::Running => "running",
            Tone::Success => "success",
            Tone::Failure => "failure",
            Tone::Halted => "halted",
            Tone::Idle => "idle",
            Tone::EarlierSuccess => "success earlier",
            Tone::EarlierFailure => "failure earlier",
            Tone::EarlierRunning => "running earlier",
            Tone::Plain => "",
        }
    }
}

/// One row of the outline.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub depth: usize,
    /// The node's name (or leaf type, or kind).
    pub label: String,
    /// Grey text after the label: kind, parameters.
    pub detail: String,
    pub tone: Tone,
    /// Drawn with a heavy outline (the running leaf).
    pub emphasis: bool,
    /// A red line under the row (a failure reason).
    pub note: Option<String>,
    /// Descendants not shown (collapsed), if any.
    pub hidden: usize,
}

/// Row metrics.
pub const ROW_H: f32 = 17.0;
const NOTE_H: f32 = 14.0;
const INDENT: f32 = 14.0;

/// The height the rows need.
pub fn height(rows: &[Row]) -> f32 {
    rows.iter()
        .map(|r| ROW_H + if r.note.is_some() { NOTE_H } else { 0.0 })
        .sum()
}

/// Draws `rows` from the top of `rect`; rows that do not fit are counted
/// in a last line. Returns the number of rows drawn.
pub fn draw(painter: &Painter, rect: Rect, rows: &[Row]) -> usize {
    let font = FontId::proportional(12.0);
    let small = FontId::proportional(11.0);
    let mut y = rect.top();
    // The x and bottom of the last row drawn at each depth, for the elbows.
    let mut stems: Vec<Option<Pos2>> = Vec::new();
    let mut drawn = 0;
    for (i, r) in rows.iter().enumerate() {
        let need = ROW_H + if r.note.is_some() { NOTE_H } else { 0.0 };
        if y + need > rect.bottom() - ROW_H && i + 1 < rows.len() {
            painter.text(
                Pos2::new(rect.left() + 4.0, y + 2.0),
                Align2::LEFT_TOP,
                format!("… {} more rows (use a larger --size)", rows.len() - i),
                small.clone(),
                Color32::from_gray(90),
            );
            break;
        }
        let x = rect.left() + r.depth as f32 * INDENT;
        let mid = y + ROW_H / 2.0;
        // Elbow from the parent's stem.
        if r.depth > 0 {
            if let Some(Some(p)) = stems.get(r.depth - 1) {
                let sx = p.x;
                let line = Stroke::new(1.0, Color32::from_gray(160));
                painter.line_segment([Pos2::new(sx, p.y), Pos2::new(sx, mid)], line);
                painter.line_segment([Pos2::new(sx, mid), Pos2::new(x, mid)], line);
            }
        }
        let (fill, ink) = r.tone.colours();
        let label = painter.layout_no_wrap(r.label.clone(), font.clone(), ink);
        let badge = Rect::from_min_size(
            Pos2::new(x, y + 1.0),
            Vec2::new(label.size().x + 10.0, ROW_H - 2.0),
        );
        painter.rect_filled(badge, 3.0, fill);
        if r.emphasis {
            painter.rect_stroke(
                badge.expand(1.5),
                4.0,
                Stroke::new(2.5, Color32::BLACK),
                egui::StrokeKind::Outside,
            );
        } else if r.tone == Tone::Idle || r.tone == Tone::Plain {
            painter.rect_stroke(
                badge,
                3.0,
                Stroke::new(1.0, Color32::from_gray(190)),
                egui::StrokeKind::Inside,
            );
        }
        painter.galley(Pos2::new(x + 5.0, mid - label.size().y / 2.0), label, ink);
        let mut dx = badge.right() + 6.0;
        if r.hidden > 0 {
            let t = format!("+{} hidden", r.hidden);
            let g = painter.layout_no_wrap(t, small.clone(), Color32::from_gray(110));
            let w = g.size().x;
            painter.galley(Pos2::new(dx, mid - g.size().y / 2.0), g, Color32::BLACK);
            dx += w + 6.0;
        }
        if !r.detail.is_empty() {
            let room = (rect.right() - dx).max(0.0);
            let text = fit(painter, &r.detail, &small, room);
            painter.text(
                Pos2::new(dx, mid),
                Align2::LEFT_CENTER,
                text,
                small.clone(),
                Color32::from_gray(100),
            );
        }
        if stems.len() <= r.depth {
            stems.resize(r.depth + 1, None);
        }
        stems[r.depth] = Some(Pos2::new(x + 5.0, badge.bottom()));
        stems.truncate(r.depth + 1);
        y += ROW_H;
        if let Some(n) = &r.note {
            let room = (rect.right() - x - 12.0).max(0.0);
            painter.text(
                Pos2::new(x + 12.0, y + NOTE_H / 2.0 - 1.0),
                Align2::LEFT_CENTER,
                fit(painter, &format!("why: {n}"), &small, room),
                small.clone(),
                Color32::from_rgb(190, 20, 20),
            );
            y += NOTE_H;
        }
        drawn += 1;
    }
    drawn
}

/// `text`, cut with an ellipsis to fit `width` points.
pub fn fit(painter: &Painter, text: &str, font: &FontId, width: f32) -> String {
    let w = |s: &str| {
        painter
            .layout_no_wrap(s.to_string(), font.clone(), Color32::BLACK)
            .size()
            .x
    };
    if w(text) <= width {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    let (mut lo, mut hi) = (0usize, chars.len());
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        let s: String = chars[..mid].iter().collect::<String>() + "…";
        if w(&s) <= width {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    chars[..lo].iter().collect::<String>() + "…"
}

/// A legend of tones, one row, from `at`; returns its right end.
pub fn legend(painter: &Painter, at: Pos2, tones: &[Tone]) -> f32 {
    let font = FontId::proportional(11.0);
    let mut x = at.x;
    for t in tones {
        let (fill, ink) = t.colours();
        let g = painter.layout_no_wrap(t.word().to_string(), font.clone(), ink);
        let r = Rect::from_min_size(Pos2::new(x, at.y), Vec2::new(g.size().x + 8.0, 15.0));
        painter.rect_filled(r, 3.0, fill);
        if *t == Tone::Idle {
            painter.rect_stroke(
                r,
                3.0,
                Stroke::new(1.0, Color32::from_gray(190)),
                egui::StrokeKind::Inside,
            );
        }
        let h = g.size().y;
        painter.galley(Pos2::new(x + 4.0, at.y + 7.5 - h / 2.0), g, ink);
        x = r.right() + 4.0;
    }
    x
}
