//! Semantic checks of a world file and construction of the [`World`].
//!
//! Each problem is an [`Issue`] with the path of the offending node, turned
//! into a located diagnostic by the loader.

use crate::faults::{fault_spec, FaultError};
use crate::geom::{wrap_angle, Aabb, Segment, Vec2};
use crate::limits::LIMITS;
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

    /// A name that is none of `names`: `unknown {what} `{name}` (expected
    /// one of ...)` with a did-you-mean.
    fn unknown(&mut self, path: Vec<Seg>, what: &str, name: &str, names: &[&str]) -> &mut Issue {
        self.err_help(
            path,
            format!(
                "unknown {what} `{name}` (expected one of {})",
                names.join(", ")
            ),
            hint(did_you_mean(name, names.iter().copied())),
        );
        let last = self.issues.len() - 1;
        &mut self.issues[last]
    }

    /// Records the name of entry `i` of `section`, reporting a second use
    /// (with the first as the related location).
    fn unique_name<'a>(
        &mut self,
        seen: &mut BTreeMap<&'a str, usize>,
        section: &str,
        i: usize,
        name: &'a str,
        what: &str,
    ) {
        let Some(&first) = seen.get(name) else {
            seen.insert(name, i);
            return;
        };
        self.issues.push(Issue {
            path: p![section, i, "name"],
            message: format!("duplicate {what} name `{name}`"),
            help: None,
            at_key: false,
            related: Some(("first defined here".into(), p![section, first, "name"])),
        });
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
    let mut b = WorldBuilder::new(&spec);
    b.blocks();
    b.walls();
    b.provisional_walls();
    b.junctions();
    b.signboards();
    b.stores();
    b.objects();
    b.stock();
    b.pickup();
    b.robot();
    b.faults();
    b.perception();
    b.start();
    b.reachability();
    b.finish()
}

/// `did_you_mean`'s suggestion as a diagnostic's help line.
fn hint(suggestion: Option<String>) -> Option<String> {
    suggestion.map(|s| format!("did you mean `{s}`?"))
}

/// Builds a [`World`] from a file one section at a time, in file order,
/// collecting every problem. The world under construction doubles as the
/// geometry later sections are checked against (free space, walls).
struct WorldBuilder<'s> {
    spec: &'s WorldFile,
    c: Checker,
    world: World,
    arena_ok: bool,
    /// The file index of each kept block (`world.blocks[k]`).
    block_idx: Vec<usize>,
    /// Junction names → file index.
    jnames: BTreeMap<&'s str, usize>,
    /// Tag id → (signboard, arrow) of its first use.
    tag_at: BTreeMap<u32, (usize, usize)>,
    /// Hand-placed objects per store and item.
    placed: Vec<[u32; 4]>,
    next_id: u32,
}

impl<'s> WorldBuilder<'s> {
    /// Starts with the arena (every later check needs it).
    fn new(spec: &'s WorldFile) -> Self {
        let mut c = Checker { issues: Vec::new() };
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
        let world = World {
            spec: spec.clone(),
            arena,
            blocks: Vec::new(),
            thin_walls: Vec::new(),
            segments: Vec::new(),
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
        WorldBuilder {
            spec,
            c,
            world,
            arena_ok,
            block_idx: Vec::new(),
            jnames: BTreeMap::new(),
            tag_at: BTreeMap::new(),
            placed: Vec::new(),
            next_id: 1,
        }
    }

    /// `blocks:`: each one finite, not degenerate, inside the arena, and
    /// overlapping no other.
    fn blocks(&mut self) {
        let arena = self.world.arena;
        for (i, b) in self.spec.blocks.iter().enumerate() {
            if !self
                .c
                .finite(p!["blocks", i], &[b.min[0], b.min[1], b.max[0], b.max[1]])
            {
                continue;
            }
            let r = Aabb::new(b.min.into(), b.max.into());
            if r.width() <= 1e-3 || r.height() <= 1e-3 {
                self.c.err(
                    p!["blocks", i],
                    format!(
                        "degenerate block: {:.3} x {:.3} m (min must be below max on both axes)",
                        r.width(),
                        r.height()
                    ),
                );
                continue;
            }
            if self.arena_ok && (!arena.contains(r.min) || !arena.contains(r.max)) {
                self.c.err(p!["blocks", i], "block lies outside the arena");
            }
            self.world.blocks.push(r);
            self.block_idx.push(i);
        }
        self.block_overlaps();
    }

    /// Overlaps: a sweep over x (blocks sorted by min x, compared only while
    /// their x ranges meet), each block reported once, with the first block
    /// it overlaps: n log n for any layout a file can hold, where all pairs
    /// took 2,001,000 errors for 2,000 copies of one block.
    fn block_overlaps(&mut self) {
        let blocks = &self.world.blocks;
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
                let (i, j) = (self.block_idx[k], self.block_idx[o]);
                self.c.issues.push(Issue {
                    path: p!["blocks", i],
                    message: format!("block overlaps block {j}"),
                    help: Some("blocks must not overlap; merge them or move one".into()),
                    at_key: false,
                    related: Some(("the other block is here".into(), p!["blocks", j])),
                });
            }
        }
    }

    /// `walls:` (thin walls): finite, not degenerate, inside the arena, no
    /// two collinear and overlapping.
    fn walls(&mut self) {
        let arena = self.world.arena;
        let mut thin_idx: Vec<usize> = Vec::new();
        for (i, w) in self.spec.walls.iter().enumerate() {
            if !self
                .c
                .finite(p!["walls", i], &[w.from[0], w.from[1], w.to[0], w.to[1]])
            {
                continue;
            }
            let s = Segment::new(w.from.into(), w.to.into());
            if s.length() < 1e-3 {
                self.c
                    .err(p!["walls", i], "degenerate wall: its two ends coincide");
                continue;
            }
            if self.arena_ok && (!arena.contains(s.a) || !arena.contains(s.b)) {
                self.c.err(p!["walls", i], "wall lies outside the arena");
            }
            // Once per wall: n copies of one wall give n - 1 errors, not n².
            if let Some(k) = self
                .world
                .thin_walls
                .iter()
                .position(|o| collinear_overlap(&s, o))
            {
                let j = thin_idx[k];
                self.c.issues.push(Issue {
                    path: p!["walls", i],
                    message: format!("wall overlaps wall {j} (collinear)"),
                    help: Some("merge the two walls into one".into()),
                    at_key: false,
                    related: Some(("the other wall is here".into(), p!["walls", j])),
                });
            }
            self.world.thin_walls.push(s);
            thin_idx.push(i);
        }
    }

    /// Every wall surface, for the free-space queries of the later sections.
    fn provisional_walls(&mut self) {
        let w = &mut self.world;
        if self.arena_ok {
            w.segments.extend(w.arena.edges());
        }
        for b in &w.blocks {
            w.segments.extend(b.edges());
        }
        w.segments.extend(w.thin_walls.iter().copied());
    }

    /// `junctions:`: unique names, known kinds, in free space.
    fn junctions(&mut self) {
        const KINDS: [&str; 4] = ["L", "T", "X", "end"];
        for (i, j) in self.spec.junctions.iter().enumerate() {
            self.c
                .unique_name(&mut self.jnames, "junctions", i, &j.name, "junction");
            if let Some(k) = &j.kind {
                if !KINDS.contains(&k.as_str()) {
                    self.c.err_help(
                        p!["junctions", i, "kind"],
                        format!("unknown junction kind `{k}` (expected L, T, X or end)"),
                        hint(did_you_mean(k, KINDS)),
                    );
                }
            }
            if self.c.finite(p!["junctions", i, "pos"], &j.pos) && !self.world.is_free(j.pos.into())
            {
                self.c.err(
                    p!["junctions", i, "pos"],
                    format!("junction `{}` lies inside a wall", j.name),
                );
            }
            self.world.junctions.push(Junction {
                name: j.name.clone(),
                pos: j.pos.into(),
            });
        }
    }

    /// `tag_size` and `signboards:` with their arrows and tags.
    fn signboards(&mut self) {
        let spec = self.spec;
        self.c
            .range(p!["tag_size"], spec.tag_size, 0.0, 0.5, false, "tag_size");
        let mut bnames: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, b) in spec.signboards.iter().enumerate() {
            self.c
                .unique_name(&mut bnames, "signboards", i, &b.name, "signboard");
            self.signboard(i, b);
        }
        self.world.tags.sort_by_key(|t| t.id);
    }

    fn signboard(&mut self, i: usize, b: &'s SignboardSpec) {
        if !self.c.finite(p!["signboards", i, "pos"], &b.pos) {
            return;
        }
        let c = &mut self.c;
        c.range(
            p!["signboards", i, "width"],
            b.width,
            0.0,
            2.0,
            false,
            "width",
        );
        c.range(
            p!["signboards", i, "board_height"],
            b.board_height,
            0.0,
            2.0,
            false,
            "board_height",
        );
        c.range(
            p!["signboards", i, "height"],
            b.height,
            0.0,
            3.0,
            false,
            "height",
        );
        c.range(
            p!["signboards", i, "tag_height"],
            b.tag_height,
            0.0,
            3.0,
            false,
            "tag_height",
        );
        if let Some(ts) = b.tag_size {
            c.range(
                p!["signboards", i, "tag_size"],
                ts,
                0.0,
                0.5,
                false,
                "tag_size",
            );
        }
        let junction = self.board_junction(i, b);
        if b.arrows.is_empty() {
            self.c.err(
                p!["signboards", i, "arrows"],
                format!("signboard `{}` has no arrows", b.name),
            );
        }
        let read = wrap_angle(b.read_heading.0);
        let mut arrows = Vec::new();
        let mut seen_dirs: BTreeMap<DetClass, usize> = BTreeMap::new();
        for (k, a) in b.arrows.iter().enumerate() {
            if let Some(arrow) = self.arrow(i, k, b, a, &mut seen_dirs) {
                self.arrow_corridor(i, k, b, &arrow, junction, read);
                self.world.tags.push(Tag {
                    id: a.tag,
                    center: Vec2::from(b.pos).plus(
                        Vec2::from_angle(read - std::f64::consts::FRAC_PI_2).scale(arrow.slot),
                    ),
                    z: b.tag_height,
                    read_heading: read,
                    size: b.tag_size.unwrap_or(self.spec.tag_size),
                    board: self.world.boards.len(),
                });
                arrows.push(arrow);
            }
        }
        self.world.boards.push(Board {
            name: b.name.clone(),
            center: b.pos.into(),
            z: b.height,
            read_heading: read,
            width: b.width,
            height: b.board_height,
            junction: junction.unwrap_or(0),
            arrows,
        });
    }

    /// The junction a board belongs to: named, or the nearest within 0.5 m.
    fn board_junction(&mut self, i: usize, b: &SignboardSpec) -> Option<usize> {
        let center: Vec2 = b.pos.into();
        match &b.junction {
            Some(name) => {
                let j = self.jnames.get(name.as_str()).copied();
                if j.is_none() {
                    self.c.err_help(
                        p!["signboards", i, "junction"],
                        format!("unknown junction `{name}`"),
                        hint(did_you_mean(name, self.jnames.keys().copied())),
                    );
                }
                j
            }
            None => {
                let near = self
                    .world
                    .junctions
                    .iter()
                    .enumerate()
                    .map(|(k, j)| (j.pos.dist(center), k))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                match near {
                    Some((d, k)) if d <= 0.5 => Some(k),
                    _ => {
                        self.c.err_help(
                            p!["signboards", i, "pos"],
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
        }
    }

    /// Arrow `k` of board `i`: known direction and POI, a unique tag, one
    /// arrow per direction, its slot on the board.
    fn arrow(
        &mut self,
        i: usize,
        k: usize,
        b: &SignboardSpec,
        a: &ArrowSpec,
        seen_dirs: &mut BTreeMap<DetClass, usize>,
    ) -> Option<Arrow> {
        let c = &mut self.c;
        let dir = class_named(&a.dir, DetClass::is_direction);
        if dir.is_none() {
            c.err_help(
                p!["signboards", i, "arrows", k, "dir"],
                format!(
                    "unknown arrow direction `{}` (expected left, straight or right)",
                    a.dir
                ),
                hint(did_you_mean(&a.dir, ["left", "straight", "right"])),
            );
        }
        let poi = class_named(&a.poi, DetClass::is_poi);
        if poi.is_none() {
            let path = p!["signboards", i, "arrows", k, "poi"];
            c.unknown(path, "point of interest", &a.poi, &labels(DetClass::is_poi));
        }
        if let Some(&(bi, ki)) = self.tag_at.get(&a.tag) {
            c.issues.push(Issue {
                path: p!["signboards", i, "arrows", k, "tag"],
                message: format!("duplicate tag id {}", a.tag),
                help: Some("every AprilTag id must be unique in a world".into()),
                at_key: false,
                related: Some((
                    format!("tag {} is first used here", a.tag),
                    p!["signboards", bi, "arrows", ki, "tag"],
                )),
            });
        } else {
            self.tag_at.insert(a.tag, (i, k));
        }
        let (dir, poi) = (dir?, poi?);
        if let Some(first) = seen_dirs.insert(dir, k) {
            c.issues.push(Issue {
                path: p!["signboards", i, "arrows", k, "dir"],
                message: format!("signboard `{}` has two `{}` arrows", b.name, dir.label()),
                help: None,
                at_key: false,
                related: Some((
                    "the first one is here".into(),
                    p!["signboards", i, "arrows", first, "dir"],
                )),
            });
        }
        let slot = a.slot.unwrap_or_else(|| default_slot(dir));
        if !slot.is_finite() || slot.abs() > b.width * 0.5 {
            c.err(
                p!["signboards", i, "arrows", k, "slot"],
                format!("slot {slot} lies off the {} m board", b.width),
            );
        }
        Some(Arrow {
            dir,
            poi,
            tag: a.tag,
            slot,
        })
    }

    /// An arrow must point down a corridor of its junction.
    fn arrow_corridor(
        &mut self,
        i: usize,
        k: usize,
        b: &SignboardSpec,
        arrow: &Arrow,
        junction: Option<usize>,
        read: f64,
    ) {
        let Some(j) = junction else {
            return;
        };
        let world = &self.world;
        let from = world.junctions[j].pos;
        let h = arrow.world_heading(read);
        let to = from.plus(Vec2::from_angle(h).scale(ARROW_PROBE));
        if !world.is_free(from) || world.segment_blocked(from, to) {
            self.c.err_help(
                p!["signboards", i, "arrows", k, "dir"],
                format!(
                    "arrow `{}` of signboard `{}` points into a wall: no corridor within {ARROW_PROBE} m of junction `{}` towards {:.0}°",
                    arrow.dir.label(),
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

    /// `stores:`: unique names, known types, fronts on walls facing free
    /// space, reachable-looking entrances, shelves and stock.
    fn stores(&mut self) {
        let mut snames: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, s) in self.spec.stores.iter().enumerate() {
            self.c
                .unique_name(&mut snames, "stores", i, &s.name, "store");
            self.store(i, s);
        }
        self.placed = vec![[0; 4]; self.world.stores.len()];
    }

    fn store(&mut self, i: usize, s: &StoreSpec) {
        let kind = class_named(&s.kind, is_store_type);
        if kind.is_none() {
            let names = labels(is_store_type);
            self.c
                .unknown(p!["stores", i, "type"], "store type", &s.kind, &names);
        }
        if !self.c.finite(p!["stores", i, "pos"], &s.pos) {
            return;
        }
        let pos: Vec2 = s.pos.into();
        let wall_d = self
            .world
            .segments
            .iter()
            .map(|w| w.distance_to(pos))
            .fold(f64::INFINITY, f64::min);
        if wall_d > 0.05 {
            self.c.err(
                p!["stores", i, "pos"],
                format!("store `{}` is not on a wall: its front is {wall_d:.3} m from the nearest wall (at most 0.05)", s.name),
            );
        }
        let facing = wrap_angle(s.facing.0);
        let front_probe = pos.plus(Vec2::from_angle(facing).scale(0.1));
        if !self.world.is_free(front_probe) {
            self.c.err_help(
                p!["stores", i, "facing"],
                format!("store `{}` faces into a wall", s.name),
                Some(
                    "`facing` is the direction the store front looks, out into the corridor".into(),
                ),
            );
        }
        let entrance = self.entrance(i, s, pos, facing);
        for (key, v) in [
            ("sign_width", s.sign_width),
            ("sign_height", s.sign_height),
            ("sign_z", s.sign_z),
        ] {
            self.c.range(p!["stores", i, key], v, 0.0, 3.0, false, key);
        }
        let shelf = self.shelf(i, s, pos, facing);
        let inventory = self.inventory(i, s, kind);
        self.world.stores.push(Store {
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

    /// A store's entrance: given, finite, free, within 1.5 m of the front.
    fn entrance(&mut self, i: usize, s: &StoreSpec, pos: Vec2, facing: f64) -> Option<Vec2> {
        let Some(e) = s.entrance else {
            self.c.err_help(
                p!["stores", i, "name"],
                format!("store `{}` has no entrance", s.name),
                Some(format!(
                    "add `entrance: [x, y]`, a free point in front of the store, e.g. [{:.2}, {:.2}]",
                    pos.x + 0.5 * facing.cos(),
                    pos.y + 0.5 * facing.sin()
                )),
            );
            return None;
        };
        let ev: Vec2 = e.into();
        if !self.c.finite(p!["stores", i, "entrance"], &e) {
            None
        } else if !self.world.is_free(ev) {
            self.c.err(
                p!["stores", i, "entrance"],
                format!("the entrance of store `{}` lies inside a wall", s.name),
            );
            None
        } else if ev.dist(pos) > 1.5 {
            self.c.err(
                p!["stores", i, "entrance"],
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

    /// A store's shelf: given (and in range), or the default in front.
    fn shelf(&mut self, i: usize, s: &StoreSpec, pos: Vec2, facing: f64) -> Shelf {
        let shelf = match &s.shelf {
            Some(sh) => {
                let c = &mut self.c;
                c.finite(p!["stores", i, "shelf", "pos"], &sh.pos);
                for (key, v, hi) in [
                    ("width", sh.width, 5.0),
                    ("spacing", sh.spacing, 1.0),
                    ("height", sh.height, 3.0),
                ] {
                    c.range(p!["stores", i, "shelf", key], v, 0.0, hi, false, key);
                }
                Shelf {
                    center: sh.pos.into(),
                    width: sh.width,
                    spacing: sh.spacing,
                    z: sh.height,
                }
            }
            // The defaults a written `shelf:` gets, 6 cm in front.
            None => Shelf {
                center: pos.plus(Vec2::from_angle(facing).scale(0.06)),
                width: d_shelf_w(),
                spacing: d_shelf_spacing(),
                z: d_shelf_z(),
            },
        };
        if shelf.center.x.is_finite() && !self.world.is_free(shelf.center) {
            self.c.err(
                p!["stores", i, "shelf", "pos"],
                format!("the shelf of store `{}` lies inside a wall", s.name),
            );
        }
        shelf
    }

    /// A store's inventory: known items it sells, at most 100 of each.
    fn inventory(&mut self, i: usize, s: &StoreSpec, kind: Option<DetClass>) -> [u32; 4] {
        let mut inventory = [0u32; 4];
        for (item, n) in &s.inventory {
            let path = p!["stores", i, "inventory", item.clone()];
            let Some(cls) = class_named(item, DetClass::is_item) else {
                let names = labels(DetClass::is_item);
                self.c.unknown(path, "item", item, &names).at_key = true;
                continue;
            };
            if let Some(k) = kind {
                if !sells(k, cls) && *n > 0 {
                    self.c.issues.push(Issue {
                        path: path.clone(),
                        message: format!("a {} does not sell {item}", k.label()),
                        help: None,
                        at_key: true,
                        related: None,
                    });
                }
            }
            if *n > 100 {
                self.c.err(
                    path,
                    format!("{n} {item} is more than a shelf holds (at most 100)"),
                );
            }
            if let Some(ix) = item_index(cls) {
                inventory[ix] = *n;
            }
        }
        inventory
    }

    /// `objects:` (hand-placed items): known class and store, on its shelf,
    /// within its inventory.
    fn objects(&mut self) {
        for (i, o) in self.spec.objects.iter().enumerate() {
            self.object(i, o);
        }
    }

    fn object(&mut self, i: usize, o: &ObjectSpec) {
        let c = &mut self.c;
        let class = class_named(&o.class, DetClass::is_item);
        if class.is_none() {
            let names = labels(DetClass::is_item);
            c.unknown(p!["objects", i, "class"], "item class", &o.class, &names);
        }
        let stores = &self.world.stores;
        let store = stores.iter().position(|s| s.name == o.store);
        if store.is_none() {
            c.err_help(
                p!["objects", i, "store"],
                format!("unknown store `{}`", o.store),
                hint(did_you_mean(
                    &o.store,
                    stores.iter().map(|s| s.name.as_str()),
                )),
            );
        }
        if !c.finite(p!["objects", i, "pos"], &o.pos) {
            return;
        }
        let pos: Vec2 = o.pos.into();
        if !self.world.is_free(pos) {
            c.err(
                p!["objects", i, "pos"],
                format!("object {i} ({}) lies inside a wall", o.class),
            );
        }
        let (Some(class), Some(si)) = (class, store) else {
            return;
        };
        let st = &self.world.stores[si];
        let Some(ix) = item_index(class) else {
            return;
        };
        let along = shelf_offset(st, pos);
        if pos.dist(st.shelf.center) > st.shelf.width * 0.5 + 0.15 || along.1.abs() > 0.2 {
            c.err(
                p!["objects", i, "pos"],
                format!(
                    "object {i} is not on the shelf of store `{}` ({:.2} m from the shelf centre)",
                    st.name,
                    pos.dist(st.shelf.center)
                ),
            );
        }
        self.placed[si][ix] += 1;
        if self.placed[si][ix] > st.inventory[ix] {
            c.err_help(
                p!["objects", i, "class"],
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
        self.world.objects.push(Object {
            id: self.next_id,
            class,
            pos,
            z,
            store: si,
        });
        self.next_id += 1;
    }

    /// Auto-placed stock: fill each shelf with what the placed objects leave.
    fn stock(&mut self) {
        let world = &mut self.world;
        for (si, st) in world.stores.iter().enumerate() {
            let mut slots = shelf_slots(st);
            slots.retain(|p| {
                !world
                    .objects
                    .iter()
                    .any(|o| o.store == si && o.pos.dist(*p) < st.shelf.spacing * 0.5)
            });
            let mut it = slots.into_iter();
            for (ix, item) in ITEMS.iter().enumerate() {
                let missing = st.inventory[ix].saturating_sub(self.placed[si][ix]);
                for _ in 0..missing {
                    let Some(p) = it.next() else {
                        self.c.err_help(
                            p!["stores", si, "inventory"],
                            format!(
                                "the shelf of store `{}` is too small for its inventory",
                                st.name
                            ),
                            Some("widen `shelf.width` or reduce `shelf.spacing`".into()),
                        );
                        break;
                    };
                    world.objects.push(Object {
                        id: self.next_id,
                        class: *item,
                        pos: p,
                        z: st.shelf.z,
                        store: si,
                    });
                    self.next_id += 1;
                }
            }
        }
    }

    /// `pickup:`: a real rectangle inside the arena, its centre free.
    fn pickup(&mut self) {
        let (pz, arena) = (self.world.pickup, self.world.arena);
        if !self
            .c
            .finite(p!["pickup"], &[pz.min.x, pz.min.y, pz.max.x, pz.max.y])
        {
            return;
        }
        if pz.width() <= 1e-3 || pz.height() <= 1e-3 {
            self.c.err(
                p!["pickup"],
                "degenerate pickup zone (min must be below max on both axes)",
            );
        } else if self.arena_ok && !(arena.contains(pz.min) && arena.contains(pz.max)) {
            self.c
                .err(p!["pickup"], "the pickup zone lies outside the arena");
        } else if !self.world.is_free(pz.center()) {
            self.c
                .err(p!["pickup"], "the pickup zone's centre lies inside a wall");
        }
    }

    /// `robot:` and `sensors:`: every row of [`LIMITS`], in file order.
    fn robot(&mut self) {
        for l in LIMITS {
            if let Some(message) = l.violation(self.spec) {
                let path = l.path.iter().map(|k| Seg::from(*k)).collect();
                self.c.err(path, message);
            }
        }
    }

    /// `faults:`: the first out-of-range value.
    fn faults(&mut self) {
        if let Err(e) = self.spec.faults.validate() {
            let path = match &e {
                FaultError::OutOfRange { name, .. } if fault_spec(name).is_some() => {
                    p!["faults", name.clone()]
                }
                _ => p!["faults"],
            };
            self.c.err(path, e.to_string());
        }
    }

    /// `perception:`: a model exactly when the detector is ONNX.
    fn perception(&mut self) {
        let Some(pc) = &self.spec.perception else {
            return;
        };
        let c = &mut self.c;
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

    /// `start:`: free, and the footprint clear of the walls.
    fn start(&mut self) {
        let spec = self.spec;
        if !self.c.finite(p!["start", "pos"], &spec.start.pos) {
            return;
        }
        let world = &self.world;
        if !world.is_free(spec.start.pos.into()) {
            self.c
                .err(p!["start", "pos"], "the start pose lies inside a wall");
        } else if world.footprint_collides(world.start, spec.robot.length, spec.robot.width) {
            self.c.err_help(
                p!["start", "pos"],
                "the start pose is too close to a wall: the robot's footprint overlaps it",
                Some(format!(
                    "the footprint is {} x {} m",
                    spec.robot.length, spec.robot.width
                )),
            );
        }
    }

    /// Every entrance and the pickup zone reachable from the start (only
    /// checked on an otherwise valid world: the search needs sound geometry).
    fn reachability(&mut self) {
        if !self.c.issues.is_empty() {
            return;
        }
        let world = &self.world;
        let reach = crate::reach::Reach::new(world, self.spec.robot.width * 0.5);
        let from = reach.component_of(self.spec.start.pos.into());
        for (i, s) in world.stores.iter().enumerate() {
            if !reach.contains(&from, s.entrance) {
                self.c.err(
                    p!["stores", i, "entrance"],
                    format!(
                        "the entrance of store `{}` cannot be reached from the start pose",
                        s.name
                    ),
                );
            }
        }
        if !reach.contains_any(&from, &world.pickup) {
            self.c.err(
                p!["pickup"],
                "the pickup zone cannot be reached from the start pose",
            );
        }
    }

    /// The derived parts (pickup signs, spatial index), or every problem.
    fn finish(self) -> Result<World, Vec<Issue>> {
        let mut world = self.world;
        world.pickup_signs =
            crate::world::pickup_signs(&world.segments, &world.pickup, |p| world.is_free(p));
        world.index = crate::index::WorldIndex::new(&world);
        if self.c.issues.is_empty() {
            Ok(world)
        } else {
            Err(self.c.issues)
        }
    }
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
