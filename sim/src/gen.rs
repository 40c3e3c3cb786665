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
    /// Distance between corridor centre lines, m (> corridor width + 0.5).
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
    #[error("spacing {spacing} m must exceed the corridor width {corridor} m by at least 0.5 m")]
    BadSpacing { spacing: f64, corridor: f64 },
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
    if !(p.spacing.is_finite() && p.corridor.is_finite() && p.corridor > 0.0)
        || p.spacing < p.corridor + 0.5
    {
        return Err(GenError::BadSpacing {
            spacing: p.spacing,
            corridor: p.corridor,
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let s = p.spacing;
    let hc = p.corridor * 0.5;
    let x0 = -((cols - 1) as f64) * s * 0.5;
    let y0 = -((rows - 1) as f64) * s * 0.5;
    let jx = |c: usize| round3(x0 + c as f64 * s);
    let jy = |r: usize| round3(y0 + r as f64 * s);
    let idx = |r: usize, c: usize| r * cols + c;
    let arena = RectSpec {
        min: [round3(jx(0) - hc), round3(jy(0) - hc)],
        max: [round3(jx(cols - 1) + hc), round3(jy(rows - 1) + hc)],
    };

    // Blocks, one per grid cell.
    let mut blocks = Vec::new();
    for r in 0..rows - 1 {
        for c in 0..cols - 1 {
            blocks.push(BlockSpec {
                name: Some(format!("B{r}_{c}")),
                min: [round3(jx(c) + hc), round3(jy(r) + hc)],
                max: [round3(jx(c + 1) - hc), round3(jy(r + 1) - hc)],
            });
        }
    }

    // Junctions.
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
                pos: [jx(c), jy(r)],
                kind: Some(kind.to_string()),
            });
        }
    }

    // Stores on random wall faces. On 2-row malls the climbs from the bottom
    // row into the top (pickup) corridor are kept free of stores, so every approach board
    // below one signs `pickup` on it (an exit with a store on its edge signs
    // the store instead): a robot done shopping meets a signed way home from
    // every junction of that row, whichever way it circles the blocks (on a
    // 2 x 2 mall every junction is an L and it can only circle one way).
    // A 2 x 2 mall has only two other edges, too few for one store per
    // edge: there only the start's column (the one the robot climbs) is kept.
    let other_edges = rows * (cols - 1) + (rows - 1) * cols - cols;
    let all_climbs = other_edges >= 4;
    let climb = |a: usize, b: usize| a / cols == rows - 2 && b / cols == rows - 1;
    // Malls of three or more rows have climbs enough that stores rarely
    // hold them all; those keep their random layout (checked below).
    let small = rows == 2;
    let reserved =
        |a: usize, b: usize| small && climb(a, b) && (all_climbs || a % cols == cols / 2);
    let mut faces: Vec<Face> = Vec::new();
    for r in 0..rows - 1 {
        for c in 0..cols - 1 {
            for (d, &(dx, dy, _)) in DIRS.iter().enumerate() {
                let (bx0, bx1) = (jx(c) + hc, jx(c + 1) - hc);
                let (by0, by1) = (jy(r) + hc, jy(r + 1) - hc);
                let (cx, cy) = ((bx0 + bx1) * 0.5, (by0 + by1) * 0.5);
                let mid = [
                    cx + dx as f64 * (bx1 - bx0) * 0.5,
                    cy + dy as f64 * (by1 - by0) * 0.5,
                ];
                // The corridor in front of the face runs between two junctions.
                let (a, b) = match d {
                    0 => (idx(r + 1, c), idx(r + 1, c + 1)),
                    2 => (idx(r, c), idx(r, c + 1)),
                    1 => (idx(r, c + 1), idx(r + 1, c + 1)),
                    _ => (idx(r, c), idx(r + 1, c)),
                };
                faces.push(Face { mid, dir: d, a, b });
            }
        }
    }
    // How many stores the mall gets: a third of the block faces, at least
    // one per type.
    let n_stores = (faces.len() / 3).max(4);
    faces.retain(|f| !reserved(f.a, f.b));
    faces.shuffle(&mut rng);
    if small {
        // Where the blocks offer too few edges (2-row malls), the arena's
        // outer walls take the rest, facing into the border corridors.
        let mut outer: Vec<Face> = Vec::new();
        for c in 0..cols - 1 {
            let mx = (jx(c) + jx(c + 1)) * 0.5;
            outer.push(Face {
                mid: [mx, jy(0) - hc],
                dir: 0,
                a: idx(0, c),
                b: idx(0, c + 1),
            });
            outer.push(Face {
                mid: [mx, jy(rows - 1) + hc],
                dir: 2,
                a: idx(rows - 1, c),
                b: idx(rows - 1, c + 1),
            });
        }
        for r in 0..rows - 1 {
            let my = (jy(r) + jy(r + 1)) * 0.5;
            outer.push(Face {
                mid: [jx(0) - hc, my],
                dir: 1,
                a: idx(r, 0),
                b: idx(r + 1, 0),
            });
            outer.push(Face {
                mid: [jx(cols - 1) + hc, my],
                dir: 3,
                a: idx(r, cols - 1),
                b: idx(r + 1, cols - 1),
            });
        }
        outer.retain(|f| !reserved(f.a, f.b));
        outer.shuffle(&mut rng);
        faces.extend(outer);
    }
    // At most one store per corridor edge, on every mall: a board signs one
    // POI per exit, so a second store on an edge would never be signed and
    // could only be found by chance (and entering a store that faces
    // another across the corridor failed in trials).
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
    // A mall with fewer than four free edges (2 x 2: three) gets no
    // convenience store rather than an unsigned second store on an edge:
    // the hamburger store, the cafe and the pharmacy fill the order alone.
    let mut spare: Vec<Face> = spare.into_iter().rev().collect();
    // A larger mall whose stores happen to hold every climb gives up the
    // stores on the start column's climb for the next free faces.
    let climbs_held = (0..cols).all(|c| {
        let (a, b) = (idx(rows - 2, c), idx(rows - 1, c));
        picked.iter().any(|f| (f.a, f.b) == (a, b))
    });
    if climbs_held {
        let keep = (idx(rows - 2, cols / 2), idx(rows - 1, cols / 2));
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
    let faces = picked;
    let n_stores = n_stores.min(faces.len());
    let mut types = if faces.len() >= 4 {
        vec!["hamburger_store", "cafe", "pharmacy", "convenience_store"]
    } else {
        vec!["hamburger_store", "cafe", "pharmacy"]
    };
    types.shuffle(&mut rng);
    let all_types = ["hamburger_store", "cafe", "pharmacy", "convenience_store"];
    while types.len() < n_stores {
        types.push(all_types[rng.gen_range(0..4)]);
    }
    let mut stores = Vec::new();
    // Where each store's entrance lies: on the corridor edge between two
    // junctions (a, b) at distance `along` from a.
    let mut attach: Vec<(usize, usize, f64, &'static str)> = Vec::new();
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
        let name = format!("{kind}_{n}");
        let mut inventory = BTreeMap::new();
        match kind {
            "hamburger_store" => {
                inventory.insert("hamburger".to_string(), rng.gen_range(3..=4));
            }
            "cafe" => {
                inventory.insert("iced_coffee".to_string(), rng.gen_range(2..=3));
                inventory.insert("hot_coffee".to_string(), rng.gen_range(3..=4));
            }
            "pharmacy" => {
                inventory.insert("medicine".to_string(), rng.gen_range(1..=3));
            }
            _ => {
                for item in ["hamburger", "iced_coffee", "hot_coffee", "medicine"] {
                    inventory.insert(item.to_string(), 1);
                }
            }
        }
        stores.push(StoreSpec {
            name,
            kind: kind.to_string(),
            pos: off(0.001),
            facing,
            entrance: Some(off(0.5)),
            sign_width: 0.4,
            sign_height: 0.3,
            sign_z: 0.2,
            shelf: Some(ShelfSpec {
                pos: off(0.05),
                width: 0.8,
                spacing: 0.1,
                height: 0.25,
            }),
            inventory,
        });
        let e = off(0.5);
        let (ar, ac) = (f.a / cols, f.a % cols);
        let along = if f.b / cols == ar {
            e[0] - jx(ac)
        } else {
            e[1] - jy(ar)
        };
        attach.push((f.a, f.b, along.abs(), kind));
    }

    // Shortest corridor distances from every junction to every POI type.
    let nj = rows * cols;
    let neighbours = |j: usize| {
        let (r, c) = ((j / cols) as i64, (j % cols) as i64);
        DIRS.iter()
            .filter_map(move |&(dx, dy, _)| {
                let (nr, nc) = (r + dy, c + dx);
                (nr >= 0 && nc >= 0 && (nr as usize) < rows && (nc as usize) < cols)
                    .then(|| (nr as usize) * cols + nc as usize)
            })
            .collect::<Vec<usize>>()
    };
    let mut targets: Vec<Target> = Vec::new();
    for kind in all_types {
        let mut seeds = vec![f64::INFINITY; nj];
        for &(a, b, along, k) in &attach {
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
    for c in 0..cols {
        seeds[idx(rows - 1, c)] = 0.0;
    }
    targets.push(Target {
        label: "pickup",
        dist: dijkstra(nj, &seeds, &neighbours, s),
    });

    // Signboards: one per approach of every junction.
    let mut boards = Vec::new();
    let mut tag = 1u32;
    for r in 0..rows {
        for c in 0..cols {
            let j = idx(r, c);
            let nb = neighbours(j);
            let has = |dx: i64, dy: i64| {
                let (nr, nc) = (r as i64 + dy, c as i64 + dx);
                (nr >= 0 && nc >= 0 && (nr as usize) < rows && (nc as usize) < cols)
                    .then(|| (nr as usize) * cols + nc as usize)
            };
            let _ = nb;
            for (hx, hy, heading) in DIRS {
                // Arriving with heading h means coming from the junction behind.
                if has(-hx, -hy).is_none() {
                    continue;
                }
                let hi = dir_index(hx, hy);
                let exits = [
                    ("left", DIRS[(hi + 3) % 4]),
                    ("straight", DIRS[hi]),
                    ("right", DIRS[(hi + 1) % 4]),
                ];
                let mut options: Vec<(&str, usize)> = Vec::new();
                for (name, (dx, dy, _)) in exits {
                    if let Some(n) = has(dx, dy) {
                        options.push((name, n));
                    }
                }
                options.shuffle(&mut rng);
                // Exits with a store on their own edge first; then an exit
                // that climbs into the top (pickup) corridor signs the
                // pickup point, so a robot done shopping reads "pickup" at
                // the junction below the pickup zone, as at the paper's mall.
                let direct = |n: usize| {
                    attach
                        .iter()
                        .any(|&(a, b, _, _)| (a == j && b == n) || (a == n && b == j))
                };
                let to_pickup = |n: usize| r + 2 == rows && n / cols == rows - 1;
                options.sort_by_key(|&(_, n)| (!direct(n), !to_pickup(n)));
                let mut used: Vec<&str> = Vec::new();
                let mut arrows = Vec::new();
                for (dir, n) in options {
                    if to_pickup(n) && !direct(n) && !used.contains(&"pickup") {
                        used.push("pickup");
                        arrows.push(ArrowSpec {
                            dir: dir.to_string(),
                            poi: "pickup".to_string(),
                            tag,
                            slot: None,
                        });
                        tag += 1;
                        continue;
                    }
                    // The POI this exit leads to with the least detour.
                    let mut best: Option<(f64, f64, &'static str)> = None;
                    for t in &targets {
                        // Pickup is signed only where the exit enters the
                        // pickup corridor (the pickup primitive drives in
                        // until the far wall), handled above.
                        // Stores right on this corridor edge count as direct.
                        let direct = attach.iter().any(|&(a, b, _, k)| {
                            k == t.label && ((a == j && b == n) || (a == n && b == j))
                        });
                        // A POI once per board, except a store on the
                        // exit's own edge: two pharmacies beside one
                        // junction are both signed, each on its corridor
                        // (or one could be signed nowhere).
                        if used.contains(&t.label) && !direct
                            || !t.dist[j].is_finite()
                            || t.label == "pickup"
                        {
                            continue;
                        }
                        let via = s + t.dist[n];
                        let detour = via - t.dist[j];
                        // and win over any store further on (even one on a
                        // shortest path): a robot that takes this exit to a
                        // store looks for it on this corridor.
                        let detour = if direct { -1.0 } else { detour };
                        let key = (detour, via);
                        if detour <= 2.0 * s + 1e-9 && best.is_none_or_cmp(|b| key < (b.0, b.1)) {
                            best = Some((detour, via, t.label));
                        }
                    }
                    if let Some((_, _, label)) = best {
                        used.push(label);
                        arrows.push(ArrowSpec {
                            dir: dir.to_string(),
                            poi: label.to_string(),
                            tag,
                            slot: None,
                        });
                        tag += 1;
                    }
                }
                if arrows.is_empty() {
                    continue;
                }
                // Left, straight, right order, as a board reads.
                arrows.sort_by_key(|a| match a.dir.as_str() {
                    "left" => 0,
                    "straight" => 1,
                    _ => 2,
                });
                let (bx, by) = (
                    round3(jx(c) - hx as f64 * BOARD_OFFSET),
                    round3(jy(r) - hy as f64 * BOARD_OFFSET),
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

    let top = jy(rows - 1);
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
            pos: [jx(cols / 2), round3((jy(0) + jy(1)) * 0.5)],
            heading: Heading::N,
        },
        robot: RobotConfig::default(),
        sensors: SensorConfig::default(),
        faults: Faults::default(),
        perception: None,
    })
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

/// Generates and validates a world, returning it as YAML text.
pub fn generate_yaml(p: &GenParams) -> Result<String, Vec<String>> {
    let spec = generate(p).map_err(|e| vec![e.to_string()])?;
    let world = crate::world::from_spec(spec)?;
    Ok(format!(
        "# A grid mall generated by `canopy world gen --rows {} --cols {} --seed {}`.\n{}",
        p.rows,
        p.cols,
        p.seed,
        world.to_yaml()
    ))
}
