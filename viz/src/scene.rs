//! The picture of a run at one tick: the map on the left (world, robot,
//! path, semantic map, decisions), the order, the robot's state and the
//! behaviour tree on the right. Painter code only, so snapshots and the
//! viewer draw the same thing.

use crate::outline::{self, Row, Tone};
use crate::run::{collected_until, NodeState, Run};
use canopy_nodes::history::EventKind;
use canopy_port::DetClass;
use canopy_runtime::trace::TraceStatus;
use egui::{Align2, Color32, FontId, Painter, Pos2, Rect, Shape, Stroke, Vec2};

/// Colour of a store type or item class.
pub fn class_colour(c: DetClass) -> Color32 {
    match c {
        DetClass::Cafe => Color32::from_rgb(140, 86, 45),
        DetClass::ConvenienceStore => Color32::from_rgb(117, 90, 190),
        DetClass::HamburgerStore => Color32::from_rgb(235, 120, 20),
        DetClass::Pharmacy => Color32::from_rgb(30, 150, 90),
        DetClass::Pickup => Color32::from_rgb(20, 140, 160),
        DetClass::Hamburger => Color32::from_rgb(235, 120, 20),
        DetClass::IcedCoffee => Color32::from_rgb(70, 160, 230),
        DetClass::HotCoffee => Color32::from_rgb(140, 86, 45),
        DetClass::Medicine => Color32::from_rgb(220, 40, 90),
        _ => Color32::from_gray(90),
    }
}

const TRUTH: Color32 = Color32::from_rgb(20, 90, 200);
const ODOM: Color32 = Color32::from_rgb(230, 110, 0);
const DECISION: Color32 = Color32::from_rgb(150, 30, 160);
const INK: Color32 = Color32::from_gray(25);

/// World to screen: uniform scale, y up.
#[derive(Clone, Copy)]
pub struct View {
    origin: Pos2,
    min: [f64; 2],
    scale: f32,
}

impl View {
    /// Fits world box `min..max` into `rect` with a margin.
    pub fn fit(rect: Rect, min: [f64; 2], max: [f64; 2], margin: f32) -> View {
        let w = (max[0] - min[0]).max(1e-6) as f32;
        let h = (max[1] - min[1]).max(1e-6) as f32;
        let inner = rect.shrink(margin);
        let scale = (inner.width() / w).min(inner.height() / h).max(1e-3);
        let used = Vec2::new(w * scale, h * scale);
        let origin = Pos2::new(
            inner.left() + (inner.width() - used.x) / 2.0,
            inner.top() + (inner.height() - used.y) / 2.0 + used.y,
        );
        View { origin, min, scale }
    }

    pub fn p(&self, x: f64, y: f64) -> Pos2 {
        Pos2::new(
            self.origin.x + (x - self.min[0]) as f32 * self.scale,
            self.origin.y - (y - self.min[1]) as f32 * self.scale,
        )
    }

    /// Metres to points.
    pub fn len(&self, m: f64) -> f32 {
        m as f32 * self.scale
    }
}

/// Label placement that avoids earlier labels.
#[derive(Default)]
struct Labels {
    placed: Vec<Rect>,
}

impl Labels {
    /// Puts `text` near `anchor` at the first free of eight offsets (the
    /// first one if all are taken) and draws it on a white plate.
    fn put(
        &mut self,
        painter: &Painter,
        anchor: Pos2,
        text: &str,
        font: &FontId,
        ink: Color32,
        bounds: Rect,
    ) {
        let g = painter.layout(text.to_string(), font.clone(), ink, 220.0);
        let size = g.size() + Vec2::new(6.0, 2.0);
        let d = 7.0;
        let cands = [
            Vec2::new(d, -size.y - d * 0.3),
            Vec2::new(d, d * 0.3),
            Vec2::new(-size.x - d, -size.y - d * 0.3),
            Vec2::new(-size.x - d, d * 0.3),
            Vec2::new(-size.x / 2.0, -size.y - d),
            Vec2::new(-size.x / 2.0, d),
            Vec2::new(d * 2.5, -size.y / 2.0),
            Vec2::new(-size.x - d * 2.5, -size.y / 2.0),
        ];
        let rect_at = |o: Vec2| Rect::from_min_size(anchor + o, size);
        let chosen = cands
            .iter()
            .map(|&o| rect_at(o))
            .find(|r| bounds.contains_rect(*r) && !self.placed.iter().any(|p| p.intersects(*r)))
            .unwrap_or_else(|| rect_at(cands[0]));
        self.placed.push(chosen);
        painter.rect_filled(
            chosen,
            2.0,
            Color32::from_rgba_unmultiplied(255, 255, 255, 225),
        );
        painter.rect_stroke(
            chosen,
            2.0,
            Stroke::new(0.8, ink.gamma_multiply(0.6)),
            egui::StrokeKind::Inside,
        );
        painter.galley(chosen.min + Vec2::new(3.0, 1.0), g, ink);
    }
}

fn arrow(painter: &Painter, from: Pos2, to: Pos2, stroke: Stroke) {
    let v = to - from;
    let len = v.length();
    if len < 1e-3 {
        return;
    }
    let dir = v / len;
    let head = (len * 0.4).clamp(3.0, 8.0);
    let n = Vec2::new(-dir.y, dir.x);
    painter.line_segment([from, to - dir * head * 0.5], stroke);
    painter.add(Shape::convex_polygon(
        vec![
            to,
            to - dir * head + n * head * 0.5,
            to - dir * head - n * head * 0.5,
        ],
        stroke.color,
        Stroke::NONE,
    ));
}

fn heading_of(dir: canopy_nodes::domain::Direction, yaw: f64) -> f64 {
    use canopy_nodes::domain::Direction;
    match dir {
        Direction::Left => yaw + std::f64::consts::FRAC_PI_2,
        Direction::Right => yaw - std::f64::consts::FRAC_PI_2,
        Direction::Straight => yaw,
    }
}

/// The map of the run at tick index `k`, inside `rect`.
pub fn draw_map(painter: &Painter, rect: Rect, run: &Run, k: usize) {
    let w = &run.world;
    let full = rect;
    let rect = Rect::from_min_max(rect.min, Pos2::new(rect.right(), rect.bottom() - 40.0));
    let view = View::fit(
        rect,
        [w.arena.min.x, w.arena.min.y],
        [w.arena.max.x, w.arena.max.y],
        28.0,
    );
    let outer = painter;
    let painter = painter.with_clip_rect(rect);
    let small = FontId::proportional(11.0);
    let tick = &run.ticks[k];
    let t = tick.t;

    // Floor, pickup zone, walls.
    let floor = draw_floor(&painter, &view, run, &small);
    let robot = tick.robot.as_ref();
    let taken: &[u32] = robot.map_or(&[], |r| &r.taken);
    draw_stores(&painter, &view, run, taken);
    draw_boards(&painter, &view, run);
    draw_paths(&painter, &view, run, k);
    draw_semantic_map(&painter, &view, run, t, &small, rect);

    // The robot: costmap window, camera fields of view, footprint, heading.
    if let Some(r) = robot {
        if let Some(p) = r.truth {
            // The cameras and the costmap end at the mall's outer walls:
            // beyond them is margin (and, at the right, the tree panel).
            draw_robot(&painter.with_clip_rect(floor.expand(1.0)), &view, run, p);
        }
        if let Some(o) = r.odom {
            let c = view.p(o[0], o[1]);
            painter.circle_stroke(c, 4.0, Stroke::new(1.5, ODOM));
        }
    }

    scale_bar(&painter, &view, rect);
    let strip = Rect::from_min_max(Pos2::new(full.left(), rect.bottom()), full.max);
    map_legend(&outer.with_clip_rect(strip), strip);
}

/// Floor, pickup zone, blocks and walls; returns the floor's rectangle.
fn draw_floor(painter: &Painter, view: &View, run: &Run, small: &FontId) -> Rect {
    let w = &run.world;
    let floor = Rect::from_two_pos(
        view.p(w.arena.min.x, w.arena.min.y),
        view.p(w.arena.max.x, w.arena.max.y),
    );
    painter.rect_filled(floor, 0.0, Color32::from_rgb(250, 250, 246));
    let pz = Rect::from_two_pos(
        view.p(w.pickup.min.x, w.pickup.min.y),
        view.p(w.pickup.max.x, w.pickup.max.y),
    );
    painter.rect_filled(pz, 0.0, Color32::from_rgba_unmultiplied(20, 140, 160, 40));
    painter.rect_stroke(
        pz,
        0.0,
        Stroke::new(1.0, class_colour(DetClass::Pickup)),
        egui::StrokeKind::Inside,
    );
    painter.text(
        pz.left_top() + Vec2::new(4.0, 3.0),
        Align2::LEFT_TOP,
        "pickup zone",
        small.clone(),
        class_colour(DetClass::Pickup),
    );
    for b in &w.blocks {
        let r = Rect::from_two_pos(view.p(b.min.x, b.min.y), view.p(b.max.x, b.max.y));
        painter.rect_filled(r, 0.0, Color32::from_gray(120));
    }
    for s in &w.thin_walls {
        painter.line_segment(
            [view.p(s.a.x, s.a.y), view.p(s.b.x, s.b.y)],
            Stroke::new(3.0, Color32::from_gray(60)),
        );
    }
    painter.rect_stroke(
        floor,
        0.0,
        Stroke::new(3.0, Color32::from_gray(60)),
        egui::StrokeKind::Outside,
    );
    floor
}

/// Stores: a thick front in the type's colour, the shelf, the items
/// (`taken` ones hollow).
fn draw_stores(painter: &Painter, view: &View, run: &Run, taken: &[u32]) {
    let w = &run.world;
    for s in &w.stores {
        let c = class_colour(s.kind);
        let along = Vec2::new(-(s.facing.sin() as f32), -(s.facing.cos() as f32));
        let centre = view.p(s.pos.x, s.pos.y);
        let half = view.len(s.sign_width / 2.0).max(6.0);
        painter.line_segment(
            [centre - along * half, centre + along * half],
            Stroke::new(6.0, c),
        );
        let sc = view.p(s.shelf.center.x, s.shelf.center.y);
        let sh = view.len(s.shelf.width / 2.0);
        painter.line_segment(
            [sc - along * sh, sc + along * sh],
            Stroke::new(3.0, c.gamma_multiply(0.5)),
        );
    }
    for o in &w.objects {
        let p = view.p(o.pos.x, o.pos.y);
        let c = class_colour(o.class);
        if taken.contains(&o.id) {
            painter.circle_stroke(p, 3.0, Stroke::new(1.0, c.gamma_multiply(0.7)));
        } else {
            painter.circle_filled(p, 3.5, c);
        }
    }
}

/// Signboards: the board and one small arrow per sign, coloured by POI.
fn draw_boards(painter: &Painter, view: &View, run: &Run) {
    let w = &run.world;
    for b in &w.boards {
        let c = view.p(b.center.x, b.center.y);
        let right = b.right();
        let rv = Vec2::new(right.x as f32, -(right.y as f32));
        let half = view.len(b.width / 2.0).max(5.0);
        painter.line_segment([c - rv * half, c + rv * half], Stroke::new(4.0, INK));
        // Arrows drawn on the corridor side (towards the reader).
        let back = Vec2::new(-(b.read_heading.cos() as f32), b.read_heading.sin() as f32);
        for (i, a) in b.arrows.iter().enumerate() {
            let h = a.world_heading(b.read_heading);
            let d = Vec2::new(h.cos() as f32, -(h.sin() as f32));
            let base = c + rv * view.len(a.slot) + back * (7.0 + 9.0 * i as f32);
            arrow(
                painter,
                base - d * 5.0,
                base + d * 6.0,
                Stroke::new(2.0, class_colour(a.poi)),
            );
        }
    }
}

/// The ground-truth and odometry paths up to tick index `k`.
fn draw_paths(painter: &Painter, view: &View, run: &Run, k: usize) {
    let mut truth = Vec::new();
    let mut odom = Vec::new();
    for tk in &run.ticks[..=k] {
        if let Some(r) = &tk.robot {
            if let Some(p) = r.truth {
                truth.push(view.p(p[0], p[1]));
            }
            if let Some(p) = r.odom {
                odom.push(view.p(p[0], p[1]));
            }
        }
    }
    thin(&mut truth);
    thin(&mut odom);
    if odom.len() > 1 {
        painter.add(Shape::dashed_line(&odom, Stroke::new(1.5, ODOM), 5.0, 3.0));
    }
    if truth.len() > 1 {
        painter.add(Shape::line(truth, Stroke::new(2.0, TRUTH)));
    }
}

/// The semantic map at time `t`: junctions at their recorded poses, their
/// POI pairs, and the decision taken there.
fn draw_semantic_map(
    painter: &Painter,
    view: &View,
    run: &Run,
    t: f64,
    small: &FontId,
    rect: Rect,
) {
    let mut labels = Labels::default();
    let mut seen: Vec<(String, [f64; 3], Vec<String>)> = Vec::new();
    let mut decisions: Vec<(String, canopy_nodes::domain::NextAction)> = Vec::new();
    for e in run.events_until(t) {
        match &e.kind {
            EventKind::JunctionVisit {
                junction,
                pose,
                pairs,
            } => {
                let p = [pose.x, pose.y, pose.yaw];
                match seen.iter_mut().find(|s| s.0 == *junction) {
                    Some(s) => {
                        s.1 = p;
                        s.2 = pairs.clone();
                    }
                    None => seen.push((junction.clone(), p, pairs.clone())),
                }
            }
            EventKind::Decision {
                junction, action, ..
            } => decisions.push((junction.clone(), *action)),
            _ => {}
        }
    }
    for (name, p, _) in &seen {
        let c = view.p(p[0], p[1]);
        for (j, a) in decisions.iter().filter(|d| d.0 == *name) {
            let _ = j;
            let h = heading_of(a.direction, p[2]);
            let d = Vec2::new(h.cos() as f32, -(h.sin() as f32));
            arrow(
                painter,
                c + d * 6.0,
                c + d * 30.0,
                Stroke::new(3.0, DECISION),
            );
        }
    }
    for (name, p, pairs) in &seen {
        let c = view.p(p[0], p[1]);
        painter.add(Shape::convex_polygon(
            vec![
                c + Vec2::new(0.0, -6.0),
                c + Vec2::new(6.0, 0.0),
                c + Vec2::new(0.0, 6.0),
                c + Vec2::new(-6.0, 0.0),
            ],
            DECISION,
            Stroke::new(1.0, Color32::WHITE),
        ));
        let short: Vec<String> = pairs.iter().map(|s| short_pair(s)).collect();
        let mut text = format!("{}: {}", name.replace("junction_", "J"), short.join(", "));
        if let Some((_, a)) = decisions.iter().rev().find(|d| d.0 == *name) {
            text.push_str(&format!(
                "\ndecided: {} -> {}",
                a.direction.label(),
                a.target.label()
            ));
        }
        labels.put(painter, c, &text, small, INK, rect);
    }
}

/// Keeps a point only when it moved half a point from the last kept one.
fn thin(pts: &mut Vec<Pos2>) {
    let mut out: Vec<Pos2> = Vec::with_capacity(pts.len());
    for &p in pts.iter() {
        if out.last().is_none_or(|l| (*l - p).length() >= 0.5) {
            out.push(p);
        }
    }
    *pts = out;
}

fn short_pair(s: &str) -> String {
    let Some((dir, poi)) = s.split_once(" --- ") else {
        return s.to_string();
    };
    let d = match dir.trim() {
        "left" => "L",
        "right" => "R",
        "straight" => "S",
        other => other,
    };
    let p = match poi.trim() {
        "convenience_store" => "conv.",
        "hamburger_store" => "burger",
        "pharmacy" => "pharm.",
        other => other,
    };
    format!("{d} {p}")
}

fn draw_robot(painter: &Painter, view: &View, run: &Run, p: [f64; 3]) {
    let rc = &run.sim.robot;
    let sc = &run.sim.sensors;
    let c = view.p(p[0], p[1]);
    let yaw = p[2];
    let fwd = Vec2::new(yaw.cos() as f32, -(yaw.sin() as f32));
    let left = Vec2::new(-fwd.y, fwd.x) * -1.0;
    let world = |dx: f64, dy: f64| c + fwd * view.len(dx) + left * view.len(dy);

    // Costmap window (robot frame, centred on the robot cell).
    let cm = &sc.costmap;
    let (cw, ch) = (
        cm.width as f64 * cm.resolution,
        cm.height as f64 * cm.resolution,
    );
    let [rx, ry] = cm.robot_cell.unwrap_or([cm.width / 2, cm.height / 2]);
    let ox = -(rx as f64 + 0.5) * cm.resolution;
    let oy = -(ry as f64 + 0.5) * cm.resolution;
    let mut corners = vec![
        world(ox, oy),
        world(ox + cw, oy),
        world(ox + cw, oy + ch),
        world(ox, oy + ch),
    ];
    corners.push(corners[0]);
    painter.add(Shape::dashed_line(
        &corners,
        Stroke::new(1.0, Color32::from_gray(150)),
        4.0,
        4.0,
    ));
    painter.text(
        corners[2] + Vec2::new(3.0, 3.0),
        Align2::LEFT_TOP,
        "costmap",
        FontId::proportional(10.0),
        Color32::from_gray(130),
    );

    // Camera fields of view: sign camera to its detection range, depth
    // camera to its range.
    let wedge = |hfov_deg: f64, range: f64, fill: Color32| {
        let half = hfov_deg.to_radians() / 2.0;
        let mut pts = vec![c];
        for i in 0..=12 {
            let a = -half + 2.0 * half * i as f64 / 12.0;
            pts.push(world(range * a.cos(), range * a.sin()));
        }
        painter.add(Shape::convex_polygon(
            pts,
            fill,
            Stroke::new(0.8, fill.gamma_multiply(2.0)),
        ));
    };
    wedge(
        sc.sign_camera.hfov_deg,
        sc.signs.range,
        Color32::from_rgba_unmultiplied(255, 200, 0, 28),
    );
    wedge(
        sc.object_camera.hfov_deg,
        sc.objects.range,
        Color32::from_rgba_unmultiplied(220, 40, 90, 34),
    );

    let (l, w) = (rc.length / 2.0, rc.width / 2.0);
    let body = vec![world(-l, -w), world(l, -w), world(l, w), world(-l, w)];
    painter.add(Shape::convex_polygon(
        body,
        Color32::from_rgb(40, 40, 40),
        Stroke::new(1.0, Color32::WHITE),
    ));
    arrow(
        painter,
        c,
        world(l + 0.25, 0.0),
        Stroke::new(2.5, Color32::from_rgb(250, 200, 0)),
    );
}

fn scale_bar(painter: &Painter, view: &View, rect: Rect) {
    let px = view.len(1.0);
    let y = rect.bottom() - 14.0;
    let x = rect.left() + 12.0;
    let ink = Stroke::new(2.0, INK);
    painter.line_segment([Pos2::new(x, y), Pos2::new(x + px, y)], ink);
    painter.line_segment([Pos2::new(x, y - 4.0), Pos2::new(x, y + 4.0)], ink);
    painter.line_segment(
        [Pos2::new(x + px, y - 4.0), Pos2::new(x + px, y + 4.0)],
        ink,
    );
    painter.text(
        Pos2::new(x + px + 5.0, y),
        Align2::LEFT_CENTER,
        "1 m",
        FontId::proportional(11.0),
        INK,
    );
}

fn map_legend(painter: &Painter, rect: Rect) {
    let font = FontId::proportional(11.0);
    let mut x = rect.left() + 12.0;
    let y = rect.top() + 10.0;
    let mut item = |swatch: &dyn Fn(Pos2), text: &str| {
        swatch(Pos2::new(x, y));
        let g = painter.layout_no_wrap(text.to_string(), font.clone(), INK);
        let w = g.size().x;
        painter.galley(Pos2::new(x + 14.0, y - g.size().y / 2.0), g, INK);
        x += w + 24.0;
    };
    item(
        &|p| {
            painter.line_segment(
                [p - Vec2::new(0.0, 0.0), p + Vec2::new(10.0, 0.0)],
                Stroke::new(2.0, TRUTH),
            );
        },
        "true path",
    );
    item(
        &|p| {
            painter.line_segment([p, p + Vec2::new(10.0, 0.0)], Stroke::new(1.5, ODOM));
        },
        "odometry",
    );
    item(
        &|p| {
            painter.circle_filled(p + Vec2::new(5.0, 0.0), 4.0, DECISION);
        },
        "mapped junction, decision",
    );
    // Store fronts and items share colours by type: say which row is which.
    item(&|_| {}, "stores:");
    for (c, name) in [
        (DetClass::Cafe, "cafe"),
        (DetClass::ConvenienceStore, "convenience"),
        (DetClass::HamburgerStore, "hamburger"),
        (DetClass::Pharmacy, "pharmacy"),
    ] {
        item(
            &|p| {
                painter.line_segment(
                    [p, p + Vec2::new(10.0, 0.0)],
                    Stroke::new(5.0, class_colour(c)),
                );
            },
            name,
        );
    }
    let y2 = y + 17.0;
    let mut x2 = rect.left() + 12.0;
    let g = painter.layout_no_wrap("items:".into(), font.clone(), Color32::from_gray(80));
    let w = g.size().x;
    painter.galley(Pos2::new(x2, y2 - g.size().y / 2.0), g, INK);
    x2 += w + 6.0;
    for (c, name) in [
        (DetClass::Hamburger, "hamburger"),
        (DetClass::IcedCoffee, "iced coffee"),
        (DetClass::HotCoffee, "hot coffee"),
        (DetClass::Medicine, "medicine"),
    ] {
        painter.circle_filled(Pos2::new(x2 + 4.0, y2), 3.5, class_colour(c));
        let g = painter.layout_no_wrap(name.to_string(), font.clone(), INK);
        let w = g.size().x;
        painter.galley(Pos2::new(x2 + 11.0, y2 - g.size().y / 2.0), g, INK);
        x2 += w + 22.0;
    }
    let g = painter.layout_no_wrap(
        "(ring: taken)    yellow: sign camera    pink: depth camera    dashed: costmap".to_string(),
        font,
        Color32::from_gray(80),
    );
    painter.galley(Pos2::new(x2, y2 - g.size().y / 2.0), g, INK);
}

/// Rows of the tree at tick index `k`: every node on the active path with
/// its children; idle branches collapsed.
pub fn tree_rows(run: &Run, k: usize) -> (Vec<Row>, Option<u32>) {
    let states = run.node_states(k);
    let h = &run.header;
    let n = h.nodes.len();
    let mut kids: Vec<Vec<u32>> = vec![Vec::new(); n];
    for node in &h.nodes {
        if let Some(p) = node.parent {
            if let Some(v) = kids.get_mut(p as usize) {
                v.push(node.id);
            }
        }
    }
    let halted_now: Vec<u32> = run.ticks[k].halted.clone();
    let active =
        |id: u32| matches!(states[id as usize], NodeState::Now(_)) || halted_now.contains(&id);
    // The running leaf: the deepest running node visited now that is a leaf.
    let running_leaf = run.ticks[k]
        .nodes
        .iter()
        .filter(|(id, s)| {
            *s == TraceStatus::Running && kids.get(*id as usize).is_some_and(|v| v.is_empty())
        })
        .map(|(id, _)| *id)
        .next_back();
    let count = |id: u32| -> usize {
        let mut stack = kids[id as usize].clone();
        let mut c = 0;
        while let Some(x) = stack.pop() {
            c += 1;
            stack.extend(kids[x as usize].iter().copied());
        }
        c
    };
    let mut rows = Vec::new();
    let root = canopy_runtime::trace::analyze::root(h);
    let mut stack = vec![(root, 0usize)];
    while let Some((id, depth)) = stack.pop() {
        let node = &h.nodes[id as usize];
        let expand = depth == 0 || active(id);
        let tone = match states[id as usize] {
            NodeState::Idle => Tone::Idle,
            NodeState::Halted => Tone::Halted,
            NodeState::Now(TraceStatus::Running) => Tone::Running,
            NodeState::Now(TraceStatus::Success) => Tone::Success,
            NodeState::Now(TraceStatus::Failure) => Tone::Failure,
            NodeState::Earlier(TraceStatus::Running) => Tone::EarlierRunning,
            NodeState::Earlier(TraceStatus::Success) => Tone::EarlierSuccess,
            NodeState::Earlier(TraceStatus::Failure) => Tone::EarlierFailure,
        };
        let note = if tone == Tone::Failure && kids[id as usize].is_empty() {
            run.failure_for(&node.path, run.ticks[k].t)
        } else {
            None
        };
        let detail =
            if node.leaf_type.is_some() && node.name.as_deref() != node.leaf_type.as_deref() {
                format!("{} {}", node.kind, node.leaf_type.as_deref().unwrap_or(""))
            } else if node.label() != node.kind {
                // A named control node, a leaf named by its type, or a
                // subtree shown by the tree it runs: the kind.
                node.kind.clone()
            } else {
                String::new()
            };
        rows.push(Row {
            depth,
            label: node.label().to_string(),
            detail,
            tone,
            emphasis: Some(id) == running_leaf,
            note,
            hidden: if expand { 0 } else { count(id) },
        });
        if expand {
            for &c in kids[id as usize].iter().rev() {
                stack.push((c, depth + 1));
            }
        }
    }
    (rows, running_leaf)
}

/// The whole snapshot: map left, panels right.
pub fn draw_run(painter: &Painter, rect: Rect, run: &Run, k: usize) {
    painter.rect_filled(rect, 0.0, Color32::WHITE);
    let side_w = (rect.width() * 0.44).clamp(300.0, 760.0);
    let map_rect = Rect::from_min_max(rect.min, Pos2::new(rect.right() - side_w, rect.bottom()));
    let side = Rect::from_min_max(
        Pos2::new(map_rect.right() + 8.0, rect.top() + 8.0),
        rect.max - Vec2::new(8.0, 8.0),
    );
    draw_map(painter, map_rect, run, k);
    painter.line_segment(
        [
            Pos2::new(map_rect.right(), rect.top()),
            Pos2::new(map_rect.right(), rect.bottom()),
        ],
        Stroke::new(1.0, Color32::from_gray(200)),
    );

    let tick = &run.ticks[k];
    let title = FontId::proportional(15.0);
    let body = FontId::proportional(12.0);
    let mono = FontId::monospace(11.5);
    let mut col = Column {
        painter,
        left: side.left(),
        width: side.width(),
        y: side.top(),
    };
    let last = run.ticks.last().map_or(0, |t| t.tick);
    let state = match (&run.end, &run.truncated) {
        (Some(e), _) => format!("ended {} at tick {}", e.status.word(), e.tick),
        (None, Some(_)) => "killed: the trace's last line is cut".into(),
        (None, None) => "no end line (killed or still running)".into(),
    };
    col.line(
        format!(
            "{}  ·  tick {} of {}  ·  t = {:.2} s",
            run.header.main, tick.tick, last, tick.t
        ),
        &title,
        INK,
    );
    col.line(
        // The directory's own name: the picture is the same wherever the run lies.
        format!("run {}  ·  {state}", dir_name(&run.dir)),
        &body,
        Color32::from_gray(90),
    );
    col.y += 4.0;

    // The order.
    order_lines(&mut col, run, k, &mono, &body);
    // The robot.
    robot_lines(&mut col, run, k, &mono, &body);
    col.y += 4.0;

    // The tree.
    let (rows, running) = tree_rows(run, k);
    col.line("Behaviour tree".into(), &body, INK);
    if let Some(id) = running {
        let path = &run.header.nodes[id as usize].path;
        col.line(
            format!("running: {path}"),
            &FontId::proportional(11.0),
            Color32::from_gray(70),
        );
    }
    let x_end = outline::legend(
        painter,
        Pos2::new(side.left(), col.y),
        &[
            Tone::Running,
            Tone::Success,
            Tone::Failure,
            Tone::Halted,
            Tone::Idle,
        ],
    );
    outline::legend(
        painter,
        Pos2::new(x_end + 8.0, col.y),
        &[Tone::EarlierSuccess, Tone::EarlierFailure],
    );
    col.y += 20.0;
    outline::draw(
        painter,
        Rect::from_min_max(Pos2::new(side.left(), col.y), side.max),
        &rows,
    );
}

/// A column of text lines drawn top-down.
struct Column<'p> {
    painter: &'p Painter,
    left: f32,
    width: f32,
    y: f32,
}

impl Column<'_> {
    fn line(&mut self, text: String, font: &FontId, ink: Color32) {
        let g = self.painter.layout(text, font.clone(), ink, self.width);
        let h = g.size().y;
        self.painter.galley(Pos2::new(self.left, self.y), g, ink);
        self.y += h + 2.0;
    }
}

/// The order at tick index `k`: collected/requested per item, what is
/// left, and the basket's ground truth when it disagrees.
fn order_lines(col: &mut Column<'_>, run: &Run, k: usize, mono: &FontId, body: &FontId) {
    let tick = &run.ticks[k];
    let order = run.bb_at("order", k).cloned();
    let requested: [u32; 4] = canopy_nodes::domain::Item::ALL.map(|i| {
        order
            .as_ref()
            .and_then(|o| o.get(i.key()))
            .and_then(|v| v.as_u64())
            .unwrap_or(0) as u32
    });
    let collected = collected_until(run, tick.t);
    let carried = tick.robot.as_ref().map(|r| r.carried);
    let mut parts = Vec::new();
    let mut remaining = Vec::new();
    for (i, item) in canopy_nodes::domain::Item::ALL.iter().enumerate() {
        let left = requested[i].saturating_sub(collected[i]);
        parts.push(format!("{} {}/{}", item.key(), collected[i], requested[i]));
        if left > 0 {
            remaining.push(format!("{left} {}", item.key()));
        }
    }
    col.line("Order (collected/requested)".into(), body, INK);
    if order.is_none() {
        col.line("  not parsed yet".into(), mono, Color32::from_gray(90));
    } else {
        col.line(format!("  {}", parts.join("   ")), mono, INK);
        let rem = if remaining.is_empty() {
            "nothing".to_string()
        } else {
            remaining.join(", ")
        };
        col.line(format!("  remaining: {rem}"), mono, INK);
    }
    if let Some(c) = carried {
        if c != collected {
            col.line(
                format!("  in the basket (ground truth): {c:?}"),
                mono,
                Color32::from_rgb(190, 20, 20),
            );
        }
    }
}

/// The robot at tick index `k`: pose, command, collisions, detections.
fn robot_lines(col: &mut Column<'_>, run: &Run, k: usize, mono: &FontId, body: &FontId) {
    let tick = &run.ticks[k];
    if let Some(r) = &tick.robot {
        let by = r
            .cmd_by
            .and_then(|id| run.header.nodes.get(id as usize))
            .map_or("-".to_string(), |n| n.label().to_string());
        col.line("Robot".into(), body, INK);
        if let Some(p) = r.truth {
            let drift = r.odom.map_or(String::new(), |o| {
                format!(
                    "   odometry drift {:.3} m",
                    ((o[0] - p[0]).powi(2) + (o[1] - p[1]).powi(2)).sqrt()
                )
            });
            col.line(
                format!(
                    "  at ({:.2}, {:.2}) m, heading {:.0}°{drift}",
                    p[0],
                    p[1],
                    p[2].to_degrees().round() + 0.0
                ),
                mono,
                INK,
            );
        }
        col.line(
            format!(
                "  cmd vx {:.2} vy {:.2} wz {:.2}  by {by}",
                r.cmd[0], r.cmd[1], r.cmd[2]
            ),
            mono,
            INK,
        );
        let det: Vec<String> = r.det.iter().map(|(k, n)| format!("{k} {n}")).collect();
        let contact = if r.contact { "  IN CONTACT" } else { "" };
        col.line(
            format!(
                "  collisions {}{contact}   detections {}",
                r.collisions,
                det.join(", ")
            ),
            mono,
            if r.contact {
                Color32::from_rgb(190, 20, 20)
            } else {
                INK
            },
        );
    } else {
        col.line(
            "Robot: not recorded in this trace".into(),
            body,
            Color32::from_gray(90),
        );
    }
}

fn dir_name(dir: &std::path::Path) -> String {
    dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
