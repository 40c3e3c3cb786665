//! Semantic checks of a world file and construction of the [`World`].
//!
//! Each problem is an [`Issue`] with the path of the offending node, turned
//! into a located diagnostic by the loader.

use crate::faults::FAULT_NAMES;
use crate::geom::{wrap_angle, Aabb, Segment, Vec2};
use crate::world::*;
use canopy_diag::{did_you_mean, Diagnostic, SourceFile, Yaml};
use canopy_port::{DetClass, Pose2D};
use std::collections::BTreeMap;

/// One step of a node path.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Seg {
    Key(String),
    Index(usize),
}

/// A semantic problem at a node.
#[derive(Clone, Debug)]
pub(crate) struct Issue {
    pub path: Vec<Seg>,
    pub message: String,
    pub help: Option<String>,
    /// Underline the last key rather than its value.
    pub at_key: bool,
    /// A second location (e.g. the first of two duplicates).
    pub related: Option<(String, Vec<Seg>)>,
}

impl Issue {
    pub fn path_text(&self) -> String {
        let mut s = String::new();
        for seg in &self.path {
            match seg {
                Seg::Key(k) => {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(k);
                }
                Seg::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }

    pub fn into_diagnostic(self, file: &SourceFile, doc: &Yaml) -> Diagnostic {
        let span = locate(doc, &self.path, self.at_key);
        let mut d = Diagnostic::error(self.message.clone()).at(file, span);
        let p = self.path_text();
        if !p.is_empty() {
            d = d.node(p);
        }
        if let Some(h) = self.help {
            d = d.help(h);
        }
        if let Some((msg, path)) = self.related {
            let span = locate(doc, &path, false);
            let rel = Issue {
                path,
                message: String::new(),
                help: None,
                at_key: false,
                related: None,
            };
            d = d.related(msg, file, span, Some(&rel.path_text()));
        }
        d
    }
}

/// The deepest node the path reaches: its key span or its head span.
fn locate(doc: &Yaml, path: &[Seg], at_key: bool) -> canopy_diag::Span {
    let mut cur = doc;
    let mut key_span = None;
    for seg in path {
        let next = match seg {
            Seg::Key(k) => cur.entry(k).map(|(key, v)| {
                key_span = Some(key.span);
                v
            }),
            Seg::Index(i) => {
                key_span = None;
                cur.as_seq().and_then(|s| s.get(*i))
            }
        };
        match next {
            Some(n) => cur = n,
            None => return key_span.unwrap_or_else(|| cur.head_span()),
        }
    }
    if at_key {
        if let Some(k) = key_span {
            return k;
        }
    }
    cur.head_span()
}

/// Builds node paths tersely: `p!["stores", 3, "entrance"]`.
macro_rules! p {
    ($($s:expr),* $(,)?) => { vec![$(Seg::from($s)),*] };
}

impl From<&str> for Seg {
    fn from(s: &str) -> Seg {
        Seg::Key(s.to_string())
    }
}
impl From<String> for Seg {
    fn from(s: String) -> Seg {
        Seg::Key(s)
    }
}
impl From<usize> for Seg {
    fn from(i: usize) -> Seg {
        Seg::Index(i)
    }
}

struct Checker {
    issues: Vec<Issue>,
}

impl Checker {
    fn err(&mut self, path: Vec<Seg>, message: impl Into<String>) {
        self.issues.push(Issue {
            path,
            message: message.into(),
            help: None,
            at_key: false,
            related: None,
        });
    }

    fn err_help(&mut self, path: Vec<Seg>, message: impl Into<String>, help: Option<String>) {
        self.issues.push(Issue {
            path,
            message: message.into(),
            help,
            at_key: false,
            related: None,
        });
    }

    fn finite(&mut self, path: Vec<Seg>, v: &[f64]) -> bool {
        if v.iter().all(|x| x.is_finite()) {
            true
        } else {
            self.err(path, "coordinates must be finite numbers");
            false
        }
    }

    /// `v` must satisfy `lo < v <= hi` (or `lo <= v` when `incl`).
    fn range(&mut self, path: Vec<Seg>, v: f64, lo: f64, hi: f64, incl: bool, what: &str) {
        let ok = v.is_finite() && (if incl { v >= lo } else { v > lo }) && v <= hi;
        if !ok {
            let lo_s = if incl { ">=" } else { ">" };
            self.err(
                path,
                format!("{what} = {v} is out of range: expected {lo_s} {lo} and <= {hi}"),
            );
        }
    }
}

fn class_named(name: &str, pred: fn(DetClass) -> bool) -> Option<DetClass> {
    DetClass::from_label(name).filter(|c| pred(*c))
}

pub(crate) fn labels(pred: fn(DetClass) -> bool) -> Vec<&'static str> {
    DetClass::ALL
        .iter()
        .filter(|c| pred(**c))
        .map(|c| c.label())
        .collect()
}

pub(crate) fn is_store_type(c: DetClass) -> bool {
    c.is_poi() && c != DetClass::Pickup
}

/// The default tag slot of a direction along the 0.23 m board.
pub fn default_slot(dir: DetClass) -> f64 {
    match dir {
        DetClass::Left => -0.0655,
        DetClass::Right => 0.0879,
        _ => 0.0112,
    }
}

/// How far from a junction centre an arrow's corridor must be free, m.
pub const ARROW_PROBE: f64 = 1.0;

/// Checks a spec and builds the world, or returns every problem found.
pub(crate) fn build(spec: WorldFile) -> Result<World, Vec<Issue>> {
    let mut c = Checker { issues: Vec::new() };

    // Arena.
    let arena = spec.arena.aabb();
    let arena_ok = c.finite(
        p!["arena"],
        &[arena.min.x, arena.min.y, arena.max.x, arena.max.y],
    );
    if arena_ok && (arena.width() < 0.5 || arena.height() < 0.5) {
        c.err(
            p!["arena"],
            format!(
                "degenerate arena: {:.3} x {:.3} m (min must be below max, at least 0.5 m each way)",
                arena.width(),
                arena.height()
            ),
        );
    }

    // Blocks.
    let mut blocks: Vec<Aabb> = Vec::new();
    let mut block_idx: Vec<usize> = Vec::new();
    for (i, b) in spec.blocks.iter().enumerate() {
        if !c.finite(p!["blocks", i], &[b.min[0], b.min[1], b.max[0], b.max[1]]) {
            continue;
        }
        let r = Aabb::new(b.min.into(), b.max.into());
        if r.width() <= 1e-3 || r.height() <= 1e-3 {
            c.err(
                p!["blocks", i],
                format!(
                    "degenerate block: {:.3} x {:.3} m (min must be below max on both axes)",
                    r.width(),
                    r.height()
                ),
            );
            continue;
        }
        if arena_ok && (!arena.contains(r.min) || !arena.contains(r.max)) {
            c.err(p!["blocks", i], "block lies outside the arena");
        }
        blocks.push(r);
        block_idx.push(i);
    }
    // Overlaps: a sweep over x (blocks sorted by min x, compared only while
    // their x ranges meet), each block reported once, with the first block
    // it overlaps: n log n for any layout a file can hold, where all pairs
    // took 2,001,000 errors for 2,000 copies of one block.
    {
        let mut order: Vec<usize> = (0..blocks.len()).collect();
        order.sort_by(|&a, &b| blocks[a].min.x.total_cmp(&blocks[b].min.x).then(a.cmp(&b)));
        let mut first: Vec<Option<usize>> = vec![None; blocks.len()];
        let mut active: Vec<usize> = Vec::new();
        for &k in &order {
            let r = blocks[k];
            active.retain(|&a| blocks[a].max.x > r.min.x);
            for &a in &active {
                if r.overlaps(&blocks[a]) {
                    let (lo, hi) = if a < k { (a, k) } else { (k, a) };
                    if first[hi].is_none() {
                        first[hi] = Some(lo);
                    }
                    break;
                }
            }
            active.push(k);
        }
        for (k, f) in first.iter().enumerate() {
            if let Some(o) = *f {
                let (i, j) = (block_idx[k], block_idx[o]);
                c.issues.push(Issue {
                    path: p!["blocks", i],
                    message: format!("block overlaps block {j}"),
                    help: Some("blocks must not overlap; merge them or move one".into()),
                    at_key: false,
                    related: Some(("the other block is here".into(), p!["blocks", j])),
                });
            }
        }
    }

    // Thin walls.
    let mut thin: Vec<Segment> = Vec::new();
    let mut thin_idx: Vec<usize> = Vec::new();
    for (i, w) in spec.walls.iter().enumerate() {
        if !c.finite(p!["walls", i], &[w.from[0], w.from[1], w.to[0], w.to[1]]) {
            continue;
        }
        let s = Segment::new(w.from.into(), w.to.into());
        if s.length() < 1e-3 {
            c.err(p!["walls", i], "degenerate wall: its two ends coincide");
            continue;
        }
        if arena_ok && (!arena.contains(s.a) || !arena.contains(s.b)) {
            c.err(p!["walls", i], "wall lies outside the arena");
        }
        for (k, o) in thin.iter().enumerate() {
            if collinear_overlap(&s, o) {
                let j = thin_idx[k];
                c.issues.push(Issue {
                    path: p!["walls", i],
                    message: format!("wall overlaps wall {j} (collinear)"),
                    help: Some("merge the two walls into one".into()),
                    at_key: false,
                    related: Some(("the other wall is here".into(), p!["walls", j])),
                });
                // Once per wall: n copies of one wall give n - 1 errors, not n².
                break;
            }
        }
        thin.push(s);
        thin_idx.push(i);
    }

    let mut segments: Vec<Segment> = Vec::new();
    if arena_ok {
        segments.extend(arena.edges());
    }
    for b in &blocks {
        segments.extend(b.edges());
    }
    segments.extend(thin.iter().copied());

    // A provisional world for free-space queries during the checks.
    let mut world = World {
        spec: spec.clone(),
        arena,
        blocks,
        thin_walls: thin,
        segments,
        junctions: Vec::new(),
        boards: Vec::new(),
        tags: Vec::new(),
        stores: Vec::new(),
        objects: Vec::new(),
        pickup: spec.pickup.aabb(),
        pickup_signs: Vec::new(),
        index: Default::default(),
        start: Pose2D {
            x: spec.start.pos[0],
            y: spec.start.pos[1],
            yaw: spec.start.heading.0,
        },
    };

    // Junctions.
    let mut jnames: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, j) in spec.junctions.iter().enumerate() {
        if let Some(first) = jnames.get(j.name.as_str()) {
            dup(
                &mut c,
                p!["junctions", i, "name"],
                p!["junctions", *first, "name"],
                "junction",
                &j.name,
            );
        } else {
            jnames.insert(&j.name, i);
        }
        if let Some(k) = &j.kind {
            if !["L", "T", "X", "end"].contains(&k.as_str()) {
                c.err_help(
                    p!["junctions", i, "kind"],
                    format!("unknown junction kind `{k}` (expected L, T, X or end)"),
                    did_you_mean(k, ["L", "T", "X", "end"]).map(|s| format!("did you mean `{s}`?")),
                );
            }
        }
        if c.finite(p!["junctions", i, "pos"], &j.pos) && !world.is_free(j.pos.into()) {
            c.err(
                p!["junctions", i, "pos"],
                format!("junction `{}` lies inside a wall", j.name),
            );
        }
        world.junctions.push(Junction {
            name: j.name.clone(),
            pos: j.pos.into(),
        });
    }

    // Signboards and tags.
    c.range(p!["tag_size"], spec.tag_size, 0.0, 0.5, false, "tag_size");
    let mut bnames: BTreeMap<&str, usize> = BTreeMap::new();
    let mut tag_at: BTreeMap<u32, (usize, usize)> = BTreeMap::new();
    for (i, b) in spec.signboards.iter().enumerate() {
        let bp = |rest: Vec<Seg>| {
            let mut v = p!["signboards", i];
            v.extend(rest);
            v
        };
        if let Some(first) = bnames.get(b.name.as_str()) {
            dup(
                &mut c,
                bp(p!["name"]),
                p!["signboards", *first, "name"],
                "signboard",
                &b.name,
            );
        } else {
            bnames.insert(&b.name, i);
        }
        if !c.finite(bp(p!["pos"]), &b.pos) {
            continue;
        }
        c.range(bp(p!["width"]), b.width, 0.0, 2.0, false, "width");
        c.range(
            bp(p!["board_height"]),
            b.board_height,
            0.0,
            2.0,
            false,
            "board_height",
        );
        c.range(bp(p!["height"]), b.height, 0.0, 3.0, false, "height");
        c.range(
            bp(p!["tag_height"]),
            b.tag_height,
            0.0,
            3.0,
            false,
            "tag_height",
        );
        let tag_size = b.tag_size.unwrap_or(spec.tag_size);
        if let Some(ts) = b.tag_size {
            c.range(bp(p!["tag_size"]), ts, 0.0, 0.5, false, "tag_size");
        }
        let center: Vec2 = b.pos.into();
        let junction = match &b.junction {
            Some(name) => match jnames.get(name.as_str()) {
                Some(j) => Some(*j),
                None => {
                    c.err_help(
                        bp(p!["junction"]),
                        format!("unknown junction `{name}`"),
                        did_you_mean(name, jnames.keys().copied())
                            .map(|s| format!("did you mean `{s}`?")),
                    );
                    None
                }
            },
            None => {
                let near = world
                    .junctions
                    .iter()
                    .enumerate()
                    .map(|(k, j)| (j.pos.dist(center), k))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                match near {
                    Some((d, k)) if d <= 0.5 => Some(k),
                    _ => {
                        c.err_help(
                            bp(p!["pos"]),
                            format!(
                                "signboard `{}` is not at a junction (none within 0.5 m)",
                                b.name
                            ),
                            Some("add a junction here or name one with `junction:`".into()),
                        );
                        None
                    }
                }
            }
        };
        if b.arrows.is_empty() {
            c.err(
                bp(p!["arrows"]),
                format!("signboard `{}` has no arrows", b.name),
            );
        }
        let read = wrap_angle(b.read_heading.0);
        let mut arrows = Vec::new();
        let mut seen_dirs: BTreeMap<DetClass, usize> = BTreeMap::new();
        for (k, a) in b.arrows.iter().enumerate() {
            let ap = |f: &str| bp(p!["arrows", k, f]);
            let dir = class_named(&a.dir, DetClass::is_direction);
            if dir.is_none() {
                c.err_help(
                    ap("dir"),
                    format!(
                        "unknown arrow direction `{}` (expected left, straight or right)",
                        a.dir
                    ),
                    did_you_mean(&a.dir, ["left", "straight", "right"])
                        .map(|s| format!("did you mean `{s}`?")),
                );
            }
            let poi = class_named(&a.poi, DetClass::is_poi);
            if poi.is_none() {
                let names = labels(DetClass::is_poi);
                c.err_help(
                    ap("poi"),
                    format!(
                        "unknown point of interest `{}` (expected one of {})",
                        a.poi,
                        names.join(", ")
                    ),
                    did_you_mean(&a.poi, names.iter().copied())
                        .map(|s| format!("did you mean `{s}`?")),
                );
            }
            if let Some(&(bi, ki)) = tag_at.get(&a.tag) {
                c.issues.push(Issue {
                    path: ap("tag"),
                    message: format!("duplicate tag id {}", a.tag),
                    help: Some("every AprilTag id must be unique in a world".into()),
                    at_key: false,
                    related: Some((
                        format!("tag {} is first used here", a.tag),
                        p!["signboards", bi, "arrows", ki, "tag"],
                    )),
                });
            } else {
                tag_at.insert(a.tag, (i, k));
            }
            let (Some(dir), Some(poi)) = (dir, poi) else {
                continue;
            };
            if let Some(first) = seen_dirs.insert(dir, k) {
                c.issues.push(Issue {
                    path: ap("dir"),
                    message: format!("signboard `{}` has two `{}` arrows", b.name, dir.label()),
                    help: None,
                    at_key: false,
                    related: Some((
                        "the first one is here".into(),
                        bp(p!["arrows", first, "dir"]),
                    )),
                });
            }
            let slot = a.slot.unwrap_or_else(|| default_slot(dir));
            if !slot.is_finite() || slot.abs() > b.width * 0.5 {
                c.err(
                    ap("slot"),
                    format!("slot {slot} lies off the {} m board", b.width),
                );
            }
            let arrow = Arrow {
                dir,
                poi,
                tag: a.tag,
                slot,
            };
            if let Some(j) = junction {
                let from = world.junctions[j].pos;
                let h = arrow.world_heading(read);
                let to = from.plus(Vec2::from_angle(h).scale(ARROW_PROBE));
                if !world.is_free(from) || world.segment_blocked(from, to) {
                    c.err_help(
                        ap("dir"),
                        format!(
                            "arrow `{}` of signboard `{}` points into a wall: no corridor within {ARROW_PROBE} m of junction `{}` towards {:.0}°",
                            dir.label(),
                            b.name,
                            world.junctions[j].name,
                            h.to_degrees()
                        ),
                        Some(format!(
                            "a reader with heading {:.0}° sees `left` at +90°, `right` at −90°",
                            read.to_degrees()
                        )),
                    );
                }
            }
            arrows.push(arrow);
            world.tags.push(Tag {
                id: a.tag,
                center: center
                    .plus(Vec2::from_angle(read - std::f64::consts::FRAC_PI_2).scale(slot)),
                z: b.tag_height,
                read_heading: read,
                size: tag_size,
                board: world.boards.len(),
            });
        }
        world.boards.push(Board {
            name: b.name.clone(),
            center,
            z: b.height,
            read_heading: read,
            width: b.width,
            height: b.board_height,
            junction: junction.unwrap_or(0),
            arrows,
        });
    }
    world.tags.sort_by_key(|t| t.id);

    // Stores.
    let mut snames: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, s) in spec.stores.iter().enumerate() {
        let sp = |rest: Vec<Seg>| {
            let mut v = p!["stores", i];
            v.extend(rest);
            v
        };
        if let Some(first) = snames.get(s.name.as_str()) {
            dup(
                &mut c,
                sp(p!["name"]),
                p!["stores", *first, "name"],
                "store",
                &s.name,
            );
        } else {
            snames.insert(&s.name, i);
        }
        let kind = class_named(&s.kind, is_store_type);
        if kind.is_none() {
            let names = labels(is_store_type);
            c.err_help(
                sp(p!["type"]),
                format!(
                    "unknown store type `{}` (expected one of {})",
                    s.kind,
                    names.join(", ")
                ),
                did_you_mean(&s.kind, names.iter().copied())
                    .map(|x| format!("did you mean `{x}`?")),
            );
        }
        if !c.finite(sp(p!["pos"]), &s.pos) {
            continue;
        }
        let pos: Vec2 = s.pos.into();
        let wall_d = world
            .segments
            .iter()
            .map(|w| w.distance_to(pos))
            .fold(f64::INFINITY, f64::min);
        if wall_d > 0.05 {
            c.err(
                sp(p!["pos"]),
                format!("store `{}` is not on a wall: its front is {wall_d:.3} m from the nearest wall (at most 0.05)", s.name),
            );
        }
        let facing = wrap_angle(s.facing.0);
        let front_probe = pos.plus(Vec2::from_angle(facing).scale(0.1));
        if !world.is_free(front_probe) {
            c.err_help(
                sp(p!["facing"]),
                format!("store `{}` faces into a wall", s.name),
                Some(
                    "`facing` is the direction the store front looks, out into the corridor".into(),
                ),
            );
        }
        let entrance = match s.entrance {
            None => {
                c.err_help(
                    sp(p!["name"]),
                    format!("store `{}` has no entrance", s.name),
                    Some(format!(
                        "add `entrance: [x, y]`, a free point in front of the store, e.g. [{:.2}, {:.2}]",
                        pos.x + 0.5 * facing.cos(),
                        pos.y + 0.5 * facing.sin()
                    )),
                );
                None
            }
            Some(e) => {
                let ev: Vec2 = e.into();
                if !c.finite(sp(p!["entrance"]), &e) {
                    None
                } else if !world.is_free(ev) {
                    c.err(
                        sp(p!["entrance"]),
                        format!("the entrance of store `{}` lies inside a wall", s.name),
                    );
                    None
                } else if ev.dist(pos) > 1.5 {
                    c.err(
                        sp(p!["entrance"]),
                        format!(
                            "the entrance of store `{}` is {:.2} m from its front (at most 1.5)",
                            s.name,
                            ev.dist(pos)
                        ),
                    );
                    None
                } else {
                    Some(ev)
                }
            }
        };
        c.range(
            sp(p!["sign_width"]),
            s.sign_width,
            0.0,
            3.0,
            false,
            "sign_width",
        );
        c.range(
            sp(p!["sign_height"]),
            s.sign_height,
            0.0,
            3.0,
            false,
            "sign_height",
        );
        c.range(sp(p!["sign_z"]), s.sign_z, 0.0, 3.0, false, "sign_z");
        let shelf = match &s.shelf {
            Some(sh) => {
                c.finite(sp(p!["shelf", "pos"]), &sh.pos);
                c.range(sp(p!["shelf", "width"]), sh.width, 0.0, 5.0, false, "width");
                c.range(
                    sp(p!["shelf", "spacing"]),
                    sh.spacing,
                    0.0,
                    1.0,
                    false,
                    "spacing",
                );
                c.range(
                    sp(p!["shelf", "height"]),
                    sh.height,
                    0.0,
                    3.0,
                    false,
                    "height",
                );
                Shelf {
                    center: sh.pos.into(),
                    width: sh.width,
                    spacing: sh.spacing,
                    z: sh.height,
                }
            }
            None => Shelf {
                center: pos.plus(Vec2::from_angle(facing).scale(0.06)),
                width: 0.4,
                spacing: 0.08,
                z: 0.25,
            },
        };
        if shelf.center.x.is_finite() && !world.is_free(shelf.center) {
            c.err(
                sp(p!["shelf", "pos"]),
                format!("the shelf of store `{}` lies inside a wall", s.name),
            );
        }
        let mut inventory = [0u32; 4];
        for (item, n) in &s.inventory {
            match class_named(item, DetClass::is_item) {
                None => {
                    let names = labels(DetClass::is_item);
                    c.issues.push(Issue {
                        path: sp(p!["inventory", item.clone()]),
                        message: format!(
                            "unknown item `{item}` (expected one of {})",
                            names.join(", ")
                        ),
                        help: did_you_mean(item, names.iter().copied())
                            .map(|x| format!("did you mean `{x}`?")),
                        at_key: true,
                        related: None,
                    });
                }
                Some(cls) => {
                    if let Some(k) = kind {
                        if !sells(k, cls) && *n > 0 {
                            c.issues.push(Issue {
                                path: sp(p!["inventory", item.clone()]),
                                message: format!("a {} does not sell {item}", k.label()),
                                help: None,
                                at_key: true,
                                related: None,
                            });
                        }
                    }
                    if *n > 100 {
                        c.err(
                            sp(p!["inventory", item.clone()]),
                            format!("{n} {item} is more than a shelf holds (at most 100)"),
                        );
                    }
                    if let Some(ix) = item_index(cls) {
                        inventory[ix] = *n;
                    }
                }
            }
        }
        world.stores.push(Store {
            name: s.name.clone(),
            kind: kind.unwrap_or(DetClass::ConvenienceStore),
            pos,
            facing,
            entrance: entrance.unwrap_or(pos),
            sign_width: s.sign_width,
            sign_height: s.sign_height,
            sign_z: s.sign_z,
            shelf,
            inventory,
        });
    }

    // Hand-placed objects.
    let mut placed: Vec<[u32; 4]> = vec![[0; 4]; world.stores.len()];
    let mut next_id = 1u32;
    for (i, o) in spec.objects.iter().enumerate() {
        let op = |f: &str| p!["objects", i, f];
        let class = class_named(&o.class, DetClass::is_item);
        if class.is_none() {
            let names = labels(DetClass::is_item);
            c.err_help(
                op("class"),
                format!(
                    "unknown item class `{}` (expected one of {})",
                    o.class,
                    names.join(", ")
                ),
                did_you_mean(&o.class, names.iter().copied())
                    .map(|x| format!("did you mean `{x}`?")),
            );
        }
        let store = world.stores.iter().position(|s| s.name == o.store);
        if store.is_none() {
            c.err_help(
                op("store"),
                format!("unknown store `{}`", o.store),
                did_you_mean(&o.store, world.stores.iter().map(|s| s.name.as_str()))
                    .map(|x| format!("did you mean `{x}`?")),
            );
        }
        if !c.finite(op("pos"), &o.pos) {
            continue;
        }
        let pos: Vec2 = o.pos.into();
        if !world.is_free(pos) {
            c.err(
                op("pos"),
                format!("object {i} ({}) lies inside a wall", o.class),
            );
        }
        let (Some(class), Some(si)) = (class, store) else {
            continue;
        };
        let st = &world.stores[si];
        let Some(ix) = item_index(class) else {
            continue;
        };
        let along = shelf_offset(st, pos);
        if pos.dist(st.shelf.center) > st.shelf.width * 0.5 + 0.15 || along.1.abs() > 0.2 {
            c.err(
                op("pos"),
                format!(
                    "object {i} is not on the shelf of store `{}` ({:.2} m from the shelf centre)",
                    st.name,
                    pos.dist(st.shelf.center)
                ),
            );
        }
        placed[si][ix] += 1;
        if placed[si][ix] > st.inventory[ix] {
            c.err_help(
                op("class"),
                format!(
                    "store `{}` holds {} {} but more are placed on its shelf",
                    st.name,
                    st.inventory[ix],
                    class.label()
                ),
                Some("raise the store's inventory; placed objects are part of it".into()),
            );
        }
        let z = o.height.unwrap_or(st.shelf.z);
        world.objects.push(Object {
            id: next_id,
            class,
            pos,
            z,
            store: si,
        });
        next_id += 1;
    }

    // Auto-placed stock: fill the shelf with what the placed objects leave.
    for (si, st) in world.stores.clone().iter().enumerate() {
        let mut slots = shelf_slots(st);
        slots.retain(|p| {
            !world
                .objects
                .iter()
                .any(|o| o.store == si && o.pos.dist(*p) < st.shelf.spacing * 0.5)
        });
        let mut it = slots.into_iter();
        for (ix, item) in ITEMS.iter().enumerate() {
            let missing = st.inventory[ix].saturating_sub(placed[si][ix]);
            for _ in 0..missing {
                match it.next() {
                    Some(p) => {
                        world.objects.push(Object {
                            id: next_id,
                            class: *item,
                            pos: p,
                            z: st.shelf.z,
                            store: si,
                        });
                        next_id += 1;
                    }
                    None => {
                        c.err_help(
                            p!["stores", si, "inventory"],
                            format!(
                                "the shelf of store `{}` is too small for its inventory",
                                st.name
                            ),
                            Some("widen `shelf.width` or reduce `shelf.spacing`".into()),
                        );
                        break;
                    }
                }
            }
        }
    }

    // Pickup zone.
    let pz = world.pickup;
    if c.finite(p!["pickup"], &[pz.min.x, pz.min.y, pz.max.x, pz.max.y]) {
        if pz.width() <= 1e-3 || pz.height() <= 1e-3 {
            c.err(
                p!["pickup"],
                "degenerate pickup zone (min must be below max on both axes)",
            );
        } else if arena_ok && !(arena.contains(pz.min) && arena.contains(pz.max)) {
            c.err(p!["pickup"], "the pickup zone lies outside the arena");
        } else if !world.is_free(pz.center()) {
            c.err(p!["pickup"], "the pickup zone's centre lies inside a wall");
        }
    }

    // Robot and sensors.
    check_robot(&mut c, &spec);
    if let Err(e) = spec.faults.validate() {
        let name = match &e {
            crate::faults::FaultError::OutOfRange { name, .. } => name.clone(),
            _ => String::new(),
        };
        let path = if FAULT_NAMES.contains(&name.as_str()) {
            p!["faults", name]
        } else {
            p!["faults"]
        };
        c.err(path, e.to_string());
    }

    // Perception.
    if let Some(pc) = &spec.perception {
        use crate::world::DetectorKind;
        match (pc.detector, &pc.model) {
            (DetectorKind::Onnx, None) => c.err_help(
                p!["perception", "model"],
                "`detector: onnx` needs a `model` (a YOLO11 ONNX export)",
                Some("give the model's path relative to the world file".into()),
            ),
            (DetectorKind::Onnx, Some(m)) if m.trim().is_empty() => {
                c.err(p!["perception", "model"], "the model path is empty")
            }
            (DetectorKind::Synthetic, Some(_)) => c.err_help(
                p!["perception", "model"],
                "a model is only used with `detector: onnx`",
                Some("set `detector: onnx`, or remove `model`".into()),
            ),
            _ => {}
        }
        if pc.labels.is_some() && pc.detector != DetectorKind::Onnx {
            c.err(
                p!["perception", "labels"],
                "labels are only used with `detector: onnx`",
            );
        }
        for (k, v) in [("conf", pc.conf), ("iou", pc.iou)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                c.err(
                    p!["perception", k],
                    format!("`{k}` must be in 0..=1, got {v}"),
                );
            }
        }
    }

    // Start pose.
    let start: Vec2 = spec.start.pos.into();
    if c.finite(p!["start", "pos"], &spec.start.pos) {
        if !world.is_free(start) {
            c.err(p!["start", "pos"], "the start pose lies inside a wall");
        } else if world.footprint_collides(world.start, spec.robot.length, spec.robot.width) {
            c.err_help(
                p!["start", "pos"],
                "the start pose is too close to a wall: the robot's footprint overlaps it",
                Some(format!(
                    "the footprint is {} x {} m",
                    spec.robot.length, spec.robot.width
                )),
            );
        }
    }

    // Reachability: every entrance and the pickup zone from the start.
    if c.issues.is_empty() {
        let reach = crate::reach::Reach::new(&world, spec.robot.width * 0.5);
        let from = reach.component_of(start);
        for (i, s) in world.stores.iter().enumerate() {
            if !reach.contains(&from, s.entrance) {
                c.err(
                    p!["stores", i, "entrance"],
                    format!(
                        "the entrance of store `{}` cannot be reached from the start pose",
                        s.name
                    ),
                );
            }
        }
        if !reach.contains_any(&from, &world.pickup) {
            c.err(
                p!["pickup"],
                "the pickup zone cannot be reached from the start pose",
            );
        }
    }

    world.pickup_signs =
        crate::world::pickup_signs(&world.segments, &world.pickup, |p| world.is_free(p));
    world.index = crate::index::WorldIndex::new(&world);

    if c.issues.is_empty() {
        Ok(world)
    } else {
        Err(c.issues)
    }
}

fn dup(c: &mut Checker, path: Vec<Seg>, first: Vec<Seg>, what: &str, name: &str) {
    c.issues.push(Issue {
        path,
        message: format!("duplicate {what} name `{name}`"),
        help: None,
        at_key: false,
        related: Some(("first defined here".into(), first)),
    });
}

/// (along, out) of a point relative to a store's shelf centre.
fn shelf_offset(st: &Store, p: Vec2) -> (f64, f64) {
    let out = Vec2::from_angle(st.facing);
    let along = Vec2::new(-out.y, out.x);
    let d = p.minus(st.shelf.center);
    (d.dot(along), d.dot(out))
}

/// Candidate item positions on a shelf, nearest the centre first.
fn shelf_slots(st: &Store) -> Vec<Vec2> {
    let out = Vec2::from_angle(st.facing);
    let along = Vec2::new(-out.y, out.x);
    let sp = st.shelf.spacing.max(1e-3);
    let half = ((st.shelf.width * 0.5) / sp).floor().clamp(0.0, 500.0) as i64;
    let mut offs: Vec<i64> = (-half..=half).collect();
    offs.sort_by_key(|k| (k.abs(), *k));
    offs.into_iter()
        .map(|k| st.shelf.center.plus(along.scale(k as f64 * sp)))
        .collect()
}

fn collinear_overlap(a: &Segment, b: &Segment) -> bool {
    let e = a.b.minus(a.a);
    let len = e.norm();
    let cross1 = e.cross(b.a.minus(a.a)) / len;
    let cross2 = e.cross(b.b.minus(a.a)) / len;
    if cross1.abs() > 1e-6 || cross2.abs() > 1e-6 {
        return false;
    }
    let t1 = e.dot(b.a.minus(a.a)) / len;
    let t2 = e.dot(b.b.minus(a.a)) / len;
    let (lo, hi) = (t1.min(t2), t1.max(t2));
    hi > 1e-6 && lo < len - 1e-6
}

fn check_robot(c: &mut Checker, spec: &WorldFile) {
    let r = &spec.robot;
    let rp = |f: &str| p!["robot", f];
    c.range(rp("length"), r.length, 0.0, 3.0, false, "length");
    c.range(rp("width"), r.width, 0.0, 3.0, false, "width");
    c.range(rp("max_vx"), r.max_vx, 0.0, 10.0, false, "max_vx");
    c.range(rp("max_vy"), r.max_vy, 0.0, 10.0, true, "max_vy");
    c.range(rp("max_wz"), r.max_wz, 0.0, 20.0, false, "max_wz");
    c.range(rp("max_accel"), r.max_accel, 0.0, 100.0, false, "max_accel");
    c.range(rp("max_alpha"), r.max_alpha, 0.0, 200.0, false, "max_alpha");
    c.range(
        rp("cmd_timeout"),
        r.cmd_timeout,
        0.0,
        10.0,
        false,
        "cmd_timeout",
    );
    c.range(
        rp("physics_rate"),
        r.physics_rate,
        1.0,
        10_000.0,
        true,
        "physics_rate",
    );
    let s = &spec.sensors;
    let phys = if r.physics_rate.is_finite() {
        r.physics_rate
    } else {
        100.0
    };
    let sp = |a: &str, b: &str| p!["sensors", a, b];
    c.range(
        p!["sensors", "odometry_rate"],
        s.odometry_rate,
        0.0,
        phys,
        false,
        "odometry_rate",
    );
    c.range(
        sp("costmap", "rate"),
        s.costmap.rate,
        0.0,
        phys,
        false,
        "rate",
    );
    c.range(
        sp("costmap", "resolution"),
        s.costmap.resolution,
        0.0,
        2.0,
        false,
        "resolution",
    );
    c.range(
        sp("costmap", "width"),
        s.costmap.width as f64,
        0.0,
        2000.0,
        false,
        "width",
    );
    c.range(
        sp("costmap", "height"),
        s.costmap.height as f64,
        0.0,
        2000.0,
        false,
        "height",
    );
    c.range(
        sp("costmap", "range"),
        s.costmap.range,
        0.0,
        50.0,
        false,
        "range",
    );
    c.range(
        sp("costmap", "min_range"),
        s.costmap.min_range,
        0.0,
        s.costmap.range,
        true,
        "min_range",
    );
    c.range(
        sp("costmap", "fov_deg"),
        s.costmap.fov_deg,
        0.0,
        360.0,
        false,
        "fov_deg",
    );
    if let Some([col, row]) = s.costmap.robot_cell {
        if col >= s.costmap.width || row >= s.costmap.height {
            c.err(
                sp("costmap", "robot_cell"),
                "robot_cell lies outside the grid",
            );
        }
    }
    for (name, cam) in [
        ("sign_camera", &s.sign_camera),
        ("object_camera", &s.object_camera),
    ] {
        c.range(
            sp(name, "width"),
            cam.width as f64,
            0.0,
            10_000.0,
            false,
            "width",
        );
        c.range(
            sp(name, "height"),
            cam.height as f64,
            0.0,
            10_000.0,
            false,
            "height",
        );
        c.range(
            sp(name, "hfov_deg"),
            cam.hfov_deg,
            0.0,
            170.0,
            false,
            "hfov_deg",
        );
        c.range(
            sp(name, "mount_height"),
            cam.mount_height,
            0.0,
            3.0,
            false,
            "mount_height",
        );
        c.range(
            sp(name, "mount_forward"),
            cam.mount_forward,
            -2.0,
            2.0,
            true,
            "mount_forward",
        );
    }
    c.range(sp("tags", "rate"), s.tags.rate, 0.0, phys, false, "rate");
    c.range(sp("tags", "range"), s.tags.range, 0.0, 50.0, false, "range");
    c.range(
        sp("tags", "min_range"),
        s.tags.min_range,
        0.0,
        s.tags.range,
        true,
        "min_range",
    );
    c.range(
        sp("tags", "max_incidence_deg"),
        s.tags.max_incidence_deg,
        0.0,
        90.0,
        false,
        "max_incidence_deg",
    );
    c.range(
        sp("tags", "position_sigma"),
        s.tags.position_sigma,
        0.0,
        1.0,
        true,
        "position_sigma",
    );
    c.range(
        sp("tags", "yaw_sigma"),
        s.tags.yaw_sigma,
        0.0,
        1.0,
        true,
        "yaw_sigma",
    );
    c.range(
        sp("tags", "dropout"),
        s.tags.dropout,
        0.0,
        1.0,
        true,
        "dropout",
    );
    c.range(sp("signs", "rate"), s.signs.rate, 0.0, phys, false, "rate");
    c.range(
        sp("signs", "range"),
        s.signs.range,
        0.0,
        50.0,
        false,
        "range",
    );
    c.range(
        sp("signs", "max_incidence_deg"),
        s.signs.max_incidence_deg,
        0.0,
        90.0,
        false,
        "max_incidence_deg",
    );
    c.range(
        sp("signs", "min_box_px"),
        s.signs.min_box_px,
        0.0,
        10_000.0,
        true,
        "min_box_px",
    );
    c.range(
        sp("signs", "box_sigma_px"),
        s.signs.box_sigma_px,
        0.0,
        100.0,
        true,
        "box_sigma_px",
    );
    c.range(
        sp("objects", "rate"),
        s.objects.rate,
        0.0,
        phys,
        false,
        "rate",
    );
    c.range(
        sp("objects", "range"),
        s.objects.range,
        0.0,
        50.0,
        false,
        "range",
    );
    c.range(
        sp("objects", "min_range"),
        s.objects.min_range,
        0.0,
        s.objects.range,
        true,
        "min_range",
    );
    c.range(
        sp("objects", "point_sigma"),
        s.objects.point_sigma,
        0.0,
        1.0,
        true,
        "point_sigma",
    );
    let g = &s.grasp;
    c.range(
        sp("grasp", "duration"),
        g.duration,
        0.0,
        600.0,
        true,
        "duration",
    );
    c.range(
        sp("grasp", "base_success"),
        g.base_success,
        0.0,
        1.0,
        true,
        "base_success",
    );
    c.range(
        sp("grasp", "max_lateral"),
        g.max_lateral,
        0.0,
        2.0,
        true,
        "max_lateral",
    );
    c.range(
        sp("grasp", "min_depth"),
        g.min_depth,
        0.0,
        g.max_depth,
        true,
        "min_depth",
    );
    c.range(
        sp("grasp", "max_depth"),
        g.max_depth,
        0.0,
        5.0,
        false,
        "max_depth",
    );
    c.range(
        sp("grasp", "max_point_error"),
        g.max_point_error,
        0.0,
        2.0,
        false,
        "max_point_error",
    );
    c.range(
        sp("grasp", "crowd_radius"),
        g.crowd_radius,
        0.0,
        2.0,
        true,
        "crowd_radius",
    );
    c.range(
        sp("grasp", "crowd_penalty"),
        g.crowd_penalty,
        0.0,
        1.0,
        true,
        "crowd_penalty",
    );
    c.range(
        sp("grasp", "max_base_motion"),
        g.max_base_motion,
        0.0,
        10.0,
        true,
        "max_base_motion",
    );
}
