//! The static tree of a tree file (`canopy tree render`): kinds, names,
//! parameters that differ from their defaults, subtrees expanded in place
//! down to a depth; as a PNG (the outline of [`crate::outline`]), an SVG
//! of the same layout, or Graphviz DOT.

use crate::outline::{self, Row, Tone};
use crate::raster::{self, Image};
use canopy_runtime::ir::{ControlKind, NodeDef, NodeKind, PortBinding, TreeSet, Value};
use canopy_runtime::Registry;
use egui::{Color32, Pos2, Rect};

/// One node of the static tree, flattened in depth-first order.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub depth: usize,
    pub label: String,
    pub detail: String,
    /// Descendants not shown (beyond `--depth`).
    pub hidden: usize,
}

fn value(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(f) => format!("{f}"),
        Value::Str(s) => format!("{s:?}"),
    }
}

fn binding(b: &PortBinding) -> String {
    match b {
        PortBinding::Key(k) => format!("{{{k}}}"),
        PortBinding::Literal(v) => value(v),
    }
}

fn control_detail(c: &ControlKind) -> String {
    match c {
        ControlKind::Parallel {
            success_threshold,
            failure_threshold,
        } => format!("parallel  success {success_threshold}, failure {failure_threshold}"),
        ControlKind::Timeout { seconds } => format!("timeout  {seconds} s"),
        ControlKind::Retry { attempts } => format!("retry  attempts {attempts}"),
        ControlKind::Repeat { count: Some(n) } => format!("repeat  count {n}"),
        ControlKind::Repeat { count: None } => "repeat  forever".into(),
        ControlKind::Wait { seconds } => format!("wait  {seconds} s"),
        ControlKind::Subtree { tree, remap } => {
            let mut s = format!("subtree -> {tree}");
            if !remap.is_empty() {
                let r: Vec<String> = remap
                    .iter()
                    .map(|(k, b)| format!("{k}={}", binding(b)))
                    .collect();
                s.push_str(&format!("  ({})", r.join(", ")));
            }
            s
        }
        other => other.keyword().to_string(),
    }
}

/// Flattens the main tree of `set`; subtrees deeper than `depth` (root 0)
/// are collapsed and counted.
pub fn items<C>(set: &TreeSet, reg: &Registry<C>, depth: Option<usize>) -> Vec<Item> {
    let mut out = Vec::new();
    if let Some(t) = set.trees.get(&set.main) {
        walk(set, reg, &t.root, 0, depth.unwrap_or(usize::MAX), &mut out);
    }
    out
}

fn kids<'a>(set: &'a TreeSet, n: &'a NodeDef) -> Vec<&'a NodeDef> {
    match &n.kind {
        NodeKind::Control(ControlKind::Subtree { tree, .. }) if n.children.is_empty() => set
            .trees
            .get(tree)
            .map(|t| vec![&t.root])
            .unwrap_or_default(),
        _ => n.children.iter().collect(),
    }
}

fn count<'a>(set: &'a TreeSet, n: &'a NodeDef, guard: usize) -> usize {
    if guard == 0 {
        return 0;
    }
    kids(set, n)
        .iter()
        .map(|c| 1 + count(set, c, guard - 1))
        .sum()
}

fn walk<C>(
    set: &TreeSet,
    reg: &Registry<C>,
    n: &NodeDef,
    d: usize,
    max: usize,
    out: &mut Vec<Item>,
) {
    let (label, detail) = match &n.kind {
        NodeKind::Control(c) => {
            let detail = control_detail(c);
            match &n.name {
                Some(name) => (name.clone(), detail),
                // Unnamed: the kind is the label; say it once.
                None if detail == c.keyword() => (detail, String::new()),
                None => (c.keyword().to_string(), detail),
            }
        }
        NodeKind::Leaf {
            type_name,
            params,
            ports,
        } => {
            let spec = reg.spec(type_name);
            let mut parts = Vec::new();
            if n.name.as_deref().is_some_and(|x| x != type_name) {
                parts.push(type_name.clone());
            }
            for (k, v) in params {
                let default = spec
                    .and_then(|s| s.params.iter().find(|p| p.name == k))
                    .and_then(|p| p.default.as_ref());
                if default != Some(v) {
                    parts.push(format!("{k}={}", value(v)));
                }
            }
            for (k, b) in ports {
                let default = spec
                    .and_then(|s| s.ports.iter().find(|p| p.name == k))
                    .and_then(|p| p.default_key);
                let is_default =
                    matches!((b, default), (PortBinding::Key(key), Some(dk)) if key == dk);
                if !is_default {
                    parts.push(format!("{k}<-{}", binding(b)));
                }
            }
            (
                n.name.clone().unwrap_or_else(|| type_name.clone()),
                parts.join("  "),
            )
        }
    };
    let children = kids(set, n);
    let expand = d < max && d < 64;
    out.push(Item {
        depth: d,
        label,
        detail,
        hidden: if expand { 0 } else { count(set, n, 64) },
    });
    if expand {
        for c in children {
            walk(set, reg, c, d + 1, max, out);
        }
    }
}

fn rows(items: &[Item]) -> Vec<Row> {
    items
        .iter()
        .map(|i| Row {
            depth: i.depth,
            label: i.label.clone(),
            detail: i.detail.clone(),
            tone: Tone::Plain,
            emphasis: false,
            note: None,
            hidden: i.hidden,
        })
        .collect()
}

const TITLE_H: f32 = 30.0;

/// The outline as a PNG-ready image, `width` pixels wide, as tall as it needs.
pub fn render(title: &str, items: &[Item], width: u32) -> Image {
    let rows = rows(items);
    let height = (outline::height(&rows) + TITLE_H + 2.0 * outline::ROW_H).ceil() as u32;
    raster::render(width, height.clamp(60, 16000), 1.0, Color32::WHITE, |ctx| {
        let p = ctx.layer_painter(egui::LayerId::background());
        let r = ctx.content_rect().shrink(10.0);
        p.text(
            r.min,
            egui::Align2::LEFT_TOP,
            title,
            egui::FontId::proportional(15.0),
            Color32::from_gray(20),
        );
        outline::draw(
            &p,
            Rect::from_min_max(Pos2::new(r.left(), r.top() + TITLE_H), r.max),
            &rows,
        );
    })
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The same outline as SVG (text stays text: searchable, scalable).
pub fn to_svg(title: &str, items: &[Item]) -> String {
    let row_h = outline::ROW_H as f64;
    let h = items.len() as f64 * row_h + 50.0;
    let w = items
        .iter()
        .map(|i| i.depth as f64 * 14.0 + (i.label.len() + i.detail.len()) as f64 * 6.5 + 80.0)
        .fold(400.0, f64::max);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"10\" y=\"22\" font-size=\"15\">{}</text>\n",
        xml(title)
    );
    let mut stems: Vec<(f64, f64)> = Vec::new();
    for (i, it) in items.iter().enumerate() {
        let y = 40.0 + i as f64 * row_h;
        let x = 10.0 + it.depth as f64 * 14.0;
        let mid = y + row_h / 2.0;
        if it.depth > 0 {
            if let Some(&(sx, sy)) = stems.get(it.depth - 1) {
                s.push_str(&format!(
                    "<path d=\"M{sx:.1} {sy:.1} V{mid:.1} H{x:.1}\" fill=\"none\" stroke=\"#a0a0a0\"/>\n"
                ));
            }
        }
        let lw = it.label.len() as f64 * 7.0 + 10.0;
        s.push_str(&format!(
            "<rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{lw:.1}\" height=\"{:.1}\" rx=\"3\" fill=\"#f2f4f8\" stroke=\"#bebebe\"/>\n<text x=\"{:.1}\" y=\"{:.1}\">{}</text>\n",
            y + 1.0,
            row_h - 2.0,
            x + 5.0,
            mid + 4.0,
            xml(&it.label)
        ));
        let mut extra = String::new();
        if it.hidden > 0 {
            extra.push_str(&format!("+{} hidden  ", it.hidden));
        }
        extra.push_str(&it.detail);
        if !extra.is_empty() {
            s.push_str(&format!(
                "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"#646464\" font-size=\"11\">{}</text>\n",
                x + lw + 6.0,
                mid + 4.0,
                xml(&extra)
            ));
        }
        stems.truncate(it.depth);
        stems.push((x + 5.0, y + row_h - 1.0));
    }
    s.push_str("</svg>\n");
    s
}

/// Graphviz DOT: one box per node, edges parent to child.
pub fn to_dot(title: &str, items: &[Item]) -> String {
    let esc = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
    let mut s = format!(
        "digraph \"{}\" {{\n  rankdir=TB;\n  node [shape=box, style=\"rounded,filled\", fillcolor=\"#f2f4f8\", fontname=\"sans-serif\", fontsize=11];\n",
        esc(title)
    );
    let mut parents: Vec<usize> = Vec::new();
    for (i, it) in items.iter().enumerate() {
        let mut label = esc(&it.label);
        if !it.detail.is_empty() {
            label.push_str("\\n");
            label.push_str(&esc(&it.detail));
        }
        if it.hidden > 0 {
            label.push_str(&format!("\\n(+{} hidden)", it.hidden));
        }
        s.push_str(&format!("  n{i} [label=\"{label}\"];\n"));
        parents.truncate(it.depth);
        if let Some(&p) = parents.last() {
            s.push_str(&format!("  n{p} -> n{i};\n"));
        }
        parents.push(i);
    }
    s.push_str("}\n");
    s
}
