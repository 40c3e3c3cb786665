//! A generator of valid, solvable grid malls (`canopy world gen`).
//!
//! A `rows × cols` grid of junctions joined by 1.5 m corridors, with a solid
//! block in every grid cell. Stores sit on block faces (random faces and
//! types, at least one of each of the four types (no convenience store on
//! a mall with fewer than four free edges), each stocked so that the
//! original's example order can be filled at one store of each type; where
//! the blocks have too few faces, on the arena's outer walls). At least one
//! climb into the top corridor holds no store, so its approach boards sign
//! `pickup` on it (on 2-row malls every climb, but on 2 x 2 only the start's
//! column; on larger malls the start's column if stores held them all). Every
//! approach to every junction has a signboard whose arrows show, for each
//! exit, a point of interest that exit leads to on a shortest path (or the
//! smallest detour; a store on the exit's own corridor edge first), each POI
//! at most once per board except a store on the exit's own edge. At most one
//! store per corridor edge, so every store is signed on its own corridor
//! (docs/world-generator.md states the rules). The pickup zone is the whole top corridor (a
//! robot driving along it is in the zone). Deterministic in the seed.

use crate::world::{
    ArrowSpec, BlockSpec, Heading, JunctionSpec, RectSpec, ShelfSpec, SignboardSpec, StartSpec,
    StoreSpec, WorldFile,
};
use crate::{config::RobotConfig, config::SensorConfig, faults::Faults};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// Generator settings.
#[derive(Clone, Debug, PartialEq)]
pub struct GenParams {
    /// Junction rows (along y), at least 2.
    pub rows: usize,
    /// Junction columns (along x), at least 2.
    pub cols: usize,
    pub seed: u64,
    /// Distance between corridor centre lines, m (at least the corridor
    /// width plus [`SHELF_WIDTH`]).
    pub spacing: f64,
    /// Corridor width, m.
    pub corridor: f64,
}

impl GenParams {
    pub fn new(rows: usize, cols: usize, seed: u64) -> GenParams {
        GenParams {
            rows,
            cols,
            seed,
            spacing: 2.5,
            corridor: 1.5,
        }
    }
}

/// Width of every generated store's shelf, m: the narrowest block face a
/// store fits on (a wider shelf would overhang into the next corridor).
pub const SHELF_WIDTH: f64 = 0.8;

/// Bad generator settings.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GenError {
    #[error("a grid mall needs at least 2 rows and 2 columns of junctions (got {rows} x {cols})")]
    TooSmall { rows: usize, cols: usize },
    #[error("at most {max} rows and columns (got {rows} x {cols})")]
    TooLarge {
        rows: usize,
        cols: usize,
        max: usize,
    },
    #[error(
        "spacing {spacing} m must exceed the corridor width {corridor} m by at least {SHELF_WIDTH} m: \
         a block face narrower than a store's shelf cannot hold the store"
    )]
    BadSpacing { spacing: f64, corridor: f64 },
    #[error(
        "spacing and corridor width must be finite and the corridor width above 0 \
         (got spacing {spacing} m, corridor {corridor} m)"
    )]
    BadSize { spacing: f64, corridor: f64 },
}

/// The largest grid side the generator accepts.
pub const MAX_SIDE: usize = 40;

const BOARD_OFFSET: f64 = 0.121;

fn round3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The four compass directions as (dx, dy) grid steps and headings.
const DIRS: [(i64, i64, Heading); 4] = [
    (0, 1, Heading::N),
    (1, 0, Heading::E),
    (0, -1, Heading::S),
    (-1, 0, Heading::W),
];

fn dir_index(dx: i64, dy: i64) -> usize {
    DIRS.iter()
        .position(|d| d.0 == dx && d.1 == dy)
        .unwrap_or(0)
}

/// A wall face a store may sit on: the middle of the face, the index in
/// [`DIRS`] of the direction the face looks, and the corridor edge (between
/// junctions `a` and `b`) in front of it.
struct Face {
    mid: [f64; 2],
    dir: usize,
    a: usize,
    b: usize,
}

struct Target {
    label: &'static str,
    /// Distance from each junction (shortest path along corridors).
    dist: Vec<f64>,
}

/// Generates a world spec (validate it with [`crate::world::from_spec`]).
pub fn generate(p: &GenParams) -> Result<WorldFile, GenError> {
    check_params(p)?;
    // The stages draw from one seeded stream, in this order.
    let mut g = Grid::new(p);
    let arena = g.arena();
    let blocks = g.blocks();
    let junctions = g.junctions();
    let faces = g.store_faces();
    let faces = g.one_store_per_edge(faces);
    let (stores, attach) = g.stores(&faces);
    let targets = g.targets(&attach);
    let boards = g.boards(&attach, &targets);
    let (rows, cols) = (g.rows, g.cols);
    let top = g.jy(rows - 1);
    Ok(WorldFile {
        name: format!("grid_{rows}x{cols}_seed{}", p.seed),
        description: Some(format!(
            "generated by `canopy world gen --rows {rows} --cols {cols} --seed {}`",
            p.seed
        )),
        arena,
        blocks,
        walls: Vec::new(),
        junctions,
        tag_size: 0.021,
        signboards: boards,
        stores,
        objects: Vec::new(),
        pickup: RectSpec {
            min: [arena.min[0], round3(top - 0.5 * p.corridor)],
            max: [arena.max[0], arena.max[1]],
        },
        start: StartSpec {
            pos: [g.jx(cols / 2), round3((g.jy(0) + g.jy(1)) * 0.5)],
            heading: Heading::N,
        },
        robot: RobotConfig::default(),
        sensors: SensorConfig::default(),
        faults: Faults::default(),
        perception: None,
    })
}

fn check_params(p: &GenParams) -> Result<(), GenError> {
    let (rows, cols) = (p.rows, p.cols);
    if rows < 2 || cols < 2 {
        return Err(GenError::TooSmall { rows, cols });
    }
    if rows > MAX_SIDE || cols > MAX_SIDE {
        return Err(GenError::TooLarge {
            rows,
            cols,
            max: MAX_SIDE,
        });
    }
    if !(p.spacing.is_finite() && p.corridor.is_finite() && p.corridor > 0.0) {
        return Err(GenError::BadSize {
            spacing: p.spacing,
            corridor: p.corridor,
        });
    }
    if p.spacing < p.corridor + SHELF_WIDTH {
        return Err(GenError::BadSpacing {
            spacing: p.spacing,
            corridor: p.corridor,
        });
    }
    Ok(())
}

/// Where a store's entrance lies: on the corridor edge between junctions
/// `a` and `b`, `along` from `a`; and the store's type.
type Attach = (usize, usize, f64, &'static str);

/// The four store types, in the order the POI distances are computed.
const ALL_TYPES: [&str; 4] = ["hamburger_store", "cafe", "pharmacy", "convenience_store"];

/// The junction grid being generated, and the seeded stream every random
/// choice draws from.
struct Grid {
    rows: usize,
    cols: usize,
    /// Distance between corridor centre lines.
    s: f64,
    /// Half the corridor width.
    hc: f64,
    x0: f64,
    y0: f64,
    rng: ChaCha8Rng,
}

impl Grid {
    fn new(p: &GenParams) -> Grid {
        Grid {
            rows: p.rows,
            cols: p.cols,
            s: p.spacing,
            hc: p.corridor * 0.5,
            x0: -((p.cols - 1) as f64) * p.spacing * 0.5,
            y0: -((p.rows - 1) as f64) * p.spacing * 0.5,
            rng: ChaCha8Rng::seed_from_u64(p.seed),
        }
    }

    fn jx(&self, c: usize) -> f64 {
        round3(self.x0 + c as f64 * self.s)
    }

    fn jy(&self, r: usize) -> f64 {
        round3(self.y0 + r as f64 * self.s)
    }

    fn idx(&self, r: usize, c: usize) -> usize {
        r * self.cols + c
    }

    /// The junction one grid step `(dx, dy)` from row `r`, column `c`.
    fn step(&self, r: usize, c: usize, dx: i64, dy: i64) -> Option<usize> {
        let (nr, nc) = (r as i64 + dy, c as i64 + dx);
        (nr >= 0 && nc >= 0 && (nr as usize) < self.rows && (nc as usize) < self.cols)
            .then(|| (nr as usize) * self.cols + nc as usize)
    }

    fn neighbours(&self, j: usize) -> Vec<usize> {
        let (r, c) = (j / self.cols, j % self.cols);
        DIRS.iter()
            .filter_map(|&(dx, dy, _)| self.step(r, c, dx, dy))
            .collect()
    }

    fn arena(&self) -> RectSpec {
        let (hc, rows, cols) = (self.hc, self.rows, self.cols);
        RectSpec {
            min: [round3(self.jx(0) - hc), round3(self.jy(0) - hc)],
            max: [
                round3(self.jx(cols - 1) + hc),
                round3(self.jy(rows - 1) + hc),
            ],
        }
    }

    /// Blocks, one per grid cell.
    fn blocks(&self) -> Vec<BlockSpec> {
        let hc = self.hc;
        let mut blocks = Vec::new();
        for r in 0..self.rows - 1 {
            for c in 0..self.cols - 1 {
                blocks.push(BlockSpec {
                    name: Some(format!("B{r}_{c}")),
                    min: [round3(self.jx(c) + hc), round3(self.jy(r) + hc)],
                    max: [round3(self.jx(c + 1) - hc), round3(self.jy(r + 1) - hc)],
                });
            }
        }
        blocks
    }

    fn junctions(&self) -> Vec<JunctionSpec> {
        let (rows, cols) = (self.rows, self.cols);
        let mut junctions = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                let border = (r == 0 || r == rows - 1) as u8 + (c == 0 || c == cols - 1) as u8;
                let kind = match border {
                    2 => "L",
                    1 => "T",
                    _ => "X",
                };
                junctions.push(JunctionSpec {
                    name: format!("J{r}_{c}"),
                    pos: [self.jx(c), self.jy(r)],
                    kind: Some(kind.to_string()),
                });
            }
        }
        junctions
    }

    /// The block faces (and on 2-row malls the outer walls) stores may take,
    /// shuffled, with the reserved climbs left out; the first
    /// [`Grid::store_count`] faces on distinct edges get stores.
    ///
    /// On 2-row malls the climbs from the bottom row into the top (pickup)
    /// corridor are kept free of stores, so every approach board below one
    /// signs `pickup` on it (an exit with a store on its edge signs the store
    /// instead): a robot done shopping meets a signed way home from every
    /// junction of that row, whichever way it circles the blocks (on a 2 x 2
    /// mall every junction is an L and it can only circle one way). A 2 x 2
    /// mall has only two other edges, too few for one store per edge: there
    /// only the start's column (the one the robot climbs) is kept. Malls of
    /// three or more rows have climbs enough that stores rarely hold them
    /// all; those keep their random layout ([`Grid::one_store_per_edge`]).
    fn store_faces(&mut self) -> Vec<Face> {
        let (rows, cols) = (self.rows, self.cols);
        let other_edges = rows * (cols - 1) + (rows - 1) * cols - cols;
        let all_climbs = other_edges >= 4;
        let climb = |a: usize, b: usize| a / cols == rows - 2 && b / cols == rows - 1;
        let small = rows == 2;
        let reserved =
            |f: &Face| small && climb(f.a, f.b) && (all_climbs || f.a % cols == cols / 2);
        let mut faces = self.block_faces();
        faces.retain(|f| !reserved(f));
        faces.shuffle(&mut self.rng);
        if small {
            // Where the blocks offer too few edges (2-row malls), the arena's
            // outer walls take the rest, facing into the border corridors.
            let mut outer = self.outer_faces();
            outer.retain(|f| !reserved(f));
            outer.shuffle(&mut self.rng);
            faces.extend(outer);
        }
        faces
    }

    /// How many stores the mall gets: a third of the block faces, at least
    /// one per type.
    fn store_count(&self) -> usize {
        ((self.rows - 1) * (self.cols - 1) * 4 / 3).max(4)
    }

    /// The four faces of every block.
    fn block_faces(&self) -> Vec<Face> {
        let hc = self.hc;
        let mut faces = Vec::new();
        for r in 0..self.rows - 1 {
            for c in 0..self.cols - 1 {
                for (d, &(dx, dy, _)) in DIRS.iter().enumerate() {
                    let (bx0, bx1) = (self.jx(c) + hc, self.jx(c + 1) - hc);
                    let (by0, by1) = (self.jy(r) + hc, self.jy(r + 1) - hc);
                    let (cx, cy) = ((bx0 + bx1) * 0.5, (by0 + by1) * 0.5);
                    let mid = [
                        cx + dx as f64 * (bx1 - bx0) * 0.5,
                        cy + dy as f64 * (by1 - by0) * 0.5,
                    ];
                    // The corridor in front of the face runs between two junctions.
                    let (a, b) = match d {
                        0 => (self.idx(r + 1, c), self.idx(r + 1, c + 1)),
                        2 => (self.idx(r, c), self.idx(r, c + 1)),
                        1 => (self.idx(r, c + 1), self.idx(r + 1, c + 1)),
                        _ => (self.idx(r, c), self.idx(r + 1, c)),
                    };
                    faces.push(Face { mid, dir: d, a, b });
                }
            }
        }
        faces
    }

    /// The arena's outer walls, facing into the border corridors.
    fn outer_faces(&self) -> Vec<Face> {
        let (rows, cols, hc) = (self.rows, self.cols, self.hc);
        let mut outer: Vec<Face> = Vec::new();
        for c in 0..cols - 1 {
            let mx = (self.jx(c) + self.jx(c + 1)) * 0.5;
            outer.push(Face {
                mid: [mx, self.jy(0) - hc],
                dir: 0,
                a: self.idx(0, c),
                b: self.idx(0, c + 1),
            });
            outer.push(Face {
                mid: [mx, self.jy(rows - 1) + hc],
                dir: 2,
                a: self.idx(rows - 1, c),
                b: self.idx(rows - 1, c + 1),
            });
        }
        for r in 0..rows - 1 {
            let my = (self.jy(r) + self.jy(r + 1)) * 0.5;
            outer.push(Face {
                mid: [self.jx(0) - hc, my],
                dir: 1,
                a: self.idx(r, 0),
                b: self.idx(r + 1, 0),
            });
            outer.push(Face {
                mid: [self.jx(cols - 1) + hc, my],
                dir: 3,
                a: self.idx(r, cols - 1),
                b: self.idx(r + 1, cols - 1),
            });
        }
        outer
    }

    /// The faces that get stores: at most one store per corridor edge, on
    /// every mall (a board signs one POI per exit, so a second store on an
    /// edge would never be signed and could only be found by chance, and
    /// entering a store that faces another across the corridor failed in
    /// trials). A mall with fewer than four free edges (2 x 2: three) gets
    /// no convenience store rather than an unsigned second store on an
    /// edge: the hamburger store, the cafe and the pharmacy fill the order
    /// alone. A larger mall whose stores happen to hold every climb gives up
    /// the stores on the start column's climb for the next free faces.
    fn one_store_per_edge(&self, faces: Vec<Face>) -> Vec<Face> {
        let (rows, cols) = (self.rows, self.cols);
        let n_stores = self.store_count();
        let mut picked: Vec<Face> = Vec::new();
        let mut spare: Vec<Face> = Vec::new();
        for f in faces {
            let shared = picked.iter().any(|g| (g.a, g.b) == (f.a, f.b));
            if picked.len() < n_stores && !shared {
                picked.push(f);
            } else {
                spare.push(f);
            }
        }
        let mut spare: Vec<Face> = spare.into_iter().rev().collect();
        let climbs_held = (0..cols).all(|c| {
            let (a, b) = (self.idx(rows - 2, c), self.idx(rows - 1, c));
            picked.iter().any(|f| (f.a, f.b) == (a, b))
        });
        if climbs_held {
            let keep = (self.idx(rows - 2, cols / 2), self.idx(rows - 1, cols / 2));
            let before = picked.len();
            picked.retain(|f| (f.a, f.b) != keep);
            spare.retain(|f| (f.a, f.b) != keep);
            // Replacements keep to one store per edge too.
            while picked.len() < before {
                let Some(f) = spare.pop() else { break };
                if !picked.iter().any(|g| (g.a, g.b) == (f.a, f.b)) {
                    picked.push(f);
                }
            }
        }
        picked
    }

    /// A store on each face, of shuffled types (each type at least once
    /// where there are four faces), stocked for the example order; and where
    /// each entrance attaches to the corridor graph.
    fn stores(&mut self, faces: &[Face]) -> (Vec<StoreSpec>, Vec<Attach>) {
        let n_stores = self.store_count().min(faces.len());
        let mut types = if faces.len() >= 4 {
            ALL_TYPES.to_vec()
        } else {
            ALL_TYPES[..3].to_vec()
        };
        types.shuffle(&mut self.rng);
        while types.len() < n_stores {
            types.push(ALL_TYPES[self.rng.gen_range(0..4)]);
        }
        let mut stores = Vec::new();
        let mut attach: Vec<Attach> = Vec::new();
        let mut per_type: BTreeMap<&str, usize> = BTreeMap::new();
        for (k, f) in faces.iter().take(n_stores).enumerate() {
            let kind = types[k];
            let (dx, dy, facing) = DIRS[f.dir];
            let mid = f.mid;
            let off = |m: f64| {
                [
                    round3(mid[0] + dx as f64 * m),
                    round3(mid[1] + dy as f64 * m),
                ]
            };
            let n = per_type.entry(kind).or_insert(0);
            *n += 1;
            stores.push(StoreSpec {
                name: format!("{kind}_{n}"),
                kind: kind.to_string(),
                pos: off(0.001),
                facing,
                entrance: Some(off(0.5)),
                sign_width: 0.4,
                sign_height: 0.3,
                sign_z: 0.2,
                shelf: Some(ShelfSpec {
                    pos: off(0.05),
                    width: SHELF_WIDTH,
                    spacing: 0.1,
                    height: 0.25,
                }),
                inventory: self.stock(kind),
            });
            let e = off(0.5);
            let (ar, ac) = (f.a / self.cols, f.a % self.cols);
            let along = if f.b / self.cols == ar {
                e[0] - self.jx(ac)
            } else {
                e[1] - self.jy(ar)
            };
            attach.push((f.a, f.b, along.abs(), kind));
        }
        (stores, attach)
    }

    /// A store's inventory: enough for the example order at one store of
    /// each type.
    fn stock(&mut self, kind: &str) -> BTreeMap<String, u32> {
        let mut inventory = BTreeMap::new();
        match kind {
            "hamburger_store" => {
                inventory.insert("hamburger".to_string(), self.rng.gen_range(3..=4));
            }
            "cafe" => {
                inventory.insert("iced_coffee".to_string(), self.rng.gen_range(2..=3));
                inventory.insert("hot_coffee".to_string(), self.rng.gen_range(3..=4));
            }
            "pharmacy" => {
                inventory.insert("medicine".to_string(), self.rng.gen_range(1..=3));
            }
            _ => {
                for item in ["hamburger", "iced_coffee", "hot_coffee", "medicine"] {
                    inventory.insert(item.to_string(), 1);
                }
            }
        }
        inventory
    }

    /// Shortest corridor distances from every junction to every POI type.
    fn targets(&self, attach: &[Attach]) -> Vec<Target> {
        let nj = self.rows * self.cols;
        let s = self.s;
        let neighbours = |j: usize| self.neighbours(j);
        let mut targets: Vec<Target> = Vec::new();
        for kind in ALL_TYPES {
            let mut seeds = vec![f64::INFINITY; nj];
            for &(a, b, along, k) in attach {
                if k == kind {
                    seeds[a] = seeds[a].min(along);
                    seeds[b] = seeds[b].min(s - along);
                }
            }
            targets.push(Target {
                label: kind,
                dist: dijkstra(nj, &seeds, &neighbours, s),
            });
        }
        let mut seeds = vec![f64::INFINITY; nj];
        for c in 0..self.cols {
            seeds[self.idx(self.rows - 1, c)] = 0.0;
        }
        targets.push(Target {
            label: "pickup",
            dist: dijkstra(nj, &seeds, &neighbours, s),
        });
        targets
    }

    /// Signboards: one per approach of every junction (where it has arrows).
    fn boards(&mut self, attach: &[Attach], targets: &[Target]) -> Vec<SignboardSpec> {
        let mut boards = Vec::new();
        let mut tag = 1u32;
        for r in 0..self.rows {
            for c in 0..self.cols {
                for (hx, hy, heading) in DIRS {
                    // Arriving with heading h means coming from the junction behind.
                    if self.step(r, c, -hx, -hy).is_none() {
                        continue;
                    }
                    let approach = Approach { r, c, hx, hy };
                    let arrows = self.arrows(&approach, attach, targets, &mut tag);
                    if arrows.is_empty() {
                        continue;
                    }
                    let (bx, by) = (
                        round3(self.jx(c) - hx as f64 * BOARD_OFFSET),
                        round3(self.jy(r) - hy as f64 * BOARD_OFFSET),
                    );
                    boards.push(SignboardSpec {
                        name: format!("SB{r}_{c}_{}", heading.compass().unwrap_or("?")),
                        pos: [bx, by],
                        read_heading: heading,
                        junction: Some(format!("J{r}_{c}")),
                        height: 0.405,
                        width: 0.23,
                        board_height: 0.062,
                        tag_height: 0.325,
                        tag_size: None,
                        arrows,
                    });
                }
            }
        }
        boards
    }

    /// The arrows of one approach's board, left, straight, right as a board
    /// reads, tags numbered from `tag`. Exits with a store on their own edge
    /// are signed first; then an exit that climbs into the top (pickup)
    /// corridor signs the pickup point, so a robot done shopping reads
    /// "pickup" at the junction below the pickup zone, as at the paper's
    /// mall; every other exit the POI it leads to with the least detour.
    fn arrows(
        &mut self,
        ap: &Approach,
        attach: &[Attach],
        targets: &[Target],
        tag: &mut u32,
    ) -> Vec<ArrowSpec> {
        let (r, c) = (ap.r, ap.c);
        let j = self.idx(r, c);
        let hi = dir_index(ap.hx, ap.hy);
        let exits = [
            ("left", DIRS[(hi + 3) % 4]),
            ("straight", DIRS[hi]),
            ("right", DIRS[(hi + 1) % 4]),
        ];
        let mut options: Vec<(&str, usize)> = Vec::new();
        for (name, (dx, dy, _)) in exits {
            if let Some(n) = self.step(r, c, dx, dy) {
                options.push((name, n));
            }
        }
        options.shuffle(&mut self.rng);
        let direct = |n: usize| {
            attach
                .iter()
                .any(|&(a, b, _, _)| (a == j && b == n) || (a == n && b == j))
        };
        let (rows, cols) = (self.rows, self.cols);
        let to_pickup = |n: usize| r + 2 == rows && n / cols == rows - 1;
        options.sort_by_key(|&(_, n)| (!direct(n), !to_pickup(n)));
        let mut used: Vec<&str> = Vec::new();
        let mut arrows = Vec::new();
        for (dir, n) in options {
            let poi = if to_pickup(n) && !direct(n) && !used.contains(&"pickup") {
                Some("pickup")
            } else {
                self.least_detour(j, n, attach, targets, &used)
            };
            if let Some(label) = poi {
                used.push(label);
                arrows.push(ArrowSpec {
                    dir: dir.to_string(),
                    poi: label.to_string(),
                    tag: *tag,
                    slot: None,
                });
                *tag += 1;
            }
        }
        arrows.sort_by_key(|a| match a.dir.as_str() {
            "left" => 0,
            "straight" => 1,
            _ => 2,
        });
        arrows
    }

    /// The POI the exit from junction `j` to `n` leads to with the least
    /// detour (at most two edges), not yet `used` on the board.
    fn least_detour(
        &self,
        j: usize,
        n: usize,
        attach: &[Attach],
        targets: &[Target],
        used: &[&str],
    ) -> Option<&'static str> {
        let s = self.s;
        let mut best: Option<(f64, f64, &'static str)> = None;
        for t in targets {
            // Pickup is signed only where the exit enters the pickup
            // corridor (the pickup primitive drives in until the far wall),
            // handled by the caller. Stores right on this corridor edge
            // count as direct.
            let direct = attach
                .iter()
                .any(|&(a, b, _, k)| k == t.label && ((a == j && b == n) || (a == n && b == j)));
            // A POI once per board, except a store on the exit's own edge:
            // two pharmacies beside one junction are both signed, each on
            // its corridor (or one could be signed nowhere).
            if used.contains(&t.label) && !direct || !t.dist[j].is_finite() || t.label == "pickup" {
                continue;
            }
            let via = s + t.dist[n];
            let detour = via - t.dist[j];
            // and win over any store further on (even one on a shortest
            // path): a robot that takes this exit to a store looks for it on
            // this corridor.
            let detour = if direct { -1.0 } else { detour };
            let key = (detour, via);
            if detour <= 2.0 * s + 1e-9 && best.is_none_or_cmp(|b| key < (b.0, b.1)) {
                best = Some((detour, via, t.label));
            }
        }
        best.map(|(_, _, label)| label)
    }
}

/// An approach to a junction: its row and column, and the heading of a
/// robot arriving (a grid step).
struct Approach {
    r: usize,
    c: usize,
    hx: i64,
    hy: i64,
}

trait OptCmp<T> {
    fn is_none_or_cmp(&self, f: impl FnOnce(&T) -> bool) -> bool;
}

impl<T> OptCmp<T> for Option<T> {
    fn is_none_or_cmp(&self, f: impl FnOnce(&T) -> bool) -> bool {
        match self {
            None => true,
            Some(v) => f(v),
        }
    }
}

/// Multi-source shortest paths on the junction grid (all edges `edge` long).
fn dijkstra(
    n: usize,
    seeds: &[f64],
    neighbours: &dyn Fn(usize) -> Vec<usize>,
    edge: f64,
) -> Vec<f64> {
    let mut dist = seeds.to_vec();
    let mut done = vec![false; n];
    for _ in 0..n {
        let mut best: Option<usize> = None;
        for i in 0..n {
            if !done[i] && dist[i].is_finite() && best.is_none_or_cmp(|b| dist[i] < dist[*b]) {
                best = Some(i);
            }
        }
        let Some(u) = best else {
            break;
        };
        done[u] = true;
        for v in neighbours(u) {
            let d = dist[u] + edge;
            if d < dist[v] {
                dist[v] = d;
            }
        }
    }
    dist
}

/// Why [`generate_yaml`] produced no world.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GenYamlError {
    /// The settings were refused.
    #[error(transparent)]
    Params(#[from] GenError),
    /// The generated world failed validation (a generator defect).
    #[error(transparent)]
    Invalid(#[from] crate::world::SpecError),
}

impl GenYamlError {
    /// Each problem as one line (`path: message` for validation problems).
    pub fn messages(&self) -> Vec<String> {
        match self {
            GenYamlError::Params(e) => vec![e.to_string()],
            GenYamlError::Invalid(e) => e.messages(),
        }
    }
}

/// Generates and validates a world, returning it as YAML text.
pub fn generate_yaml(p: &GenParams) -> Result<String, GenYamlError> {
    let spec = generate(p)?;
    let world = crate::world::from_spec(spec)?;
    Ok(format!(
        "# A grid mall generated by `canopy world gen --rows {} --cols {} --seed {}`.\n{}",
        p.rows,
        p.cols,
        p.seed,
        world.to_yaml()
    ))
}
