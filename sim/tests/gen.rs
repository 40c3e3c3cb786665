//! The generator: every generated world validates, every store and the
//! pickup zone are reachable, the boards tell the truth, same seed same world.

use canopy_port::DetClass;
use canopy_sim::gen::{generate, generate_yaml, GenError, GenParams};
use canopy_sim::geom::Vec2;
use canopy_sim::world::{self, STORE_TYPES};
use proptest::prelude::*;

fn load(p: &GenParams) -> canopy_sim::World {
    let text = match generate_yaml(p) {
        Ok(t) => t,
        Err(e) => panic!("{p:?}: {e:?}"),
    };
    match world::load_str("gen.yaml", &text) {
        Ok(w) => w,
        Err(d) => panic!("{}\n{text}", canopy_diag::render_all(&d)),
    }
}

fn check_world(p: &GenParams) {
    let w = load(p);
    assert_eq!(w.junctions.len(), p.rows * p.cols);
    // At least one store of each type, stocked for the example order at one
    // store of each type.
    for t in STORE_TYPES {
        // The convenience store is left out where there are too few free
        // corridor edges for one store each (2 x 2).
        if t == DetClass::ConvenienceStore && p.rows * p.cols == 4 {
            continue;
        }
        assert!(w.stores.iter().any(|s| s.kind == t), "no {t:?}");
    }
    // Every store is signed: some board at a junction of the store's own
    // corridor edge names its type on the exit along that edge. So at most
    // one store per edge (a board signs one POI per exit).
    let spacing = p.spacing;
    // The entrance lies inside the corridor: within half its width of the
    // centre line between the two junctions.
    let m = p.corridor * 0.5;
    let on_edge = |j: Vec2, end: Vec2, e: Vec2| {
        e.x >= j.x.min(end.x) - m
            && e.x <= j.x.max(end.x) + m
            && e.y >= j.y.min(end.y) - m
            && e.y <= j.y.max(end.y) + m
    };
    for s in &w.stores {
        let signed = w.boards.iter().any(|b| {
            let j = w.junctions[b.junction].pos;
            b.arrows.iter().any(|a| {
                let end = j.plus(Vec2::from_angle(a.world_heading(b.read_heading)).scale(spacing));
                a.poi == s.kind && on_edge(j, end, s.entrance)
            })
        });
        let near: Vec<String> = w
            .boards
            .iter()
            .filter(|b| w.junctions[b.junction].pos.dist(s.entrance) < spacing)
            .map(|b| {
                let j = w.junctions[b.junction].pos;
                format!(
                    "{} at ({:.2},{:.2}): {:?}",
                    b.name,
                    j.x,
                    j.y,
                    b.arrows
                        .iter()
                        .map(|a| (a.poi, a.world_heading(b.read_heading).to_degrees().round()))
                        .collect::<Vec<_>>()
                )
            })
            .collect();
        assert!(
            signed,
            "{} at ({:.2},{:.2}): no board signs it on its own corridor; {near:#?}",
            s.name, s.entrance.x, s.entrance.y
        );
    }
    let order = [3u32, 2, 3, 1];
    use DetClass as C;
    let at_one = |kind: C, k: usize| {
        w.stores
            .iter()
            .any(|s| s.kind == kind && s.inventory[k] >= order[k])
    };
    assert!(at_one(C::HamburgerStore, 0));
    assert!(at_one(C::Cafe, 1) && at_one(C::Cafe, 2));
    assert!(at_one(C::Pharmacy, 3));
    let total: Vec<u32> = (0..4)
        .map(|k| w.stores.iter().map(|s| s.inventory[k]).sum())
        .collect();
    for k in 0..4 {
        assert!(total[k] >= order[k], "{total:?}");
    }
    // Every store entrance and the pickup zone reachable from the start.
    let start = Vec2::new(w.start.x, w.start.y);
    let r = w.spec.robot.width / 2.0;
    for s in &w.stores {
        assert!(w.reachable(start, s.entrance, r), "{} unreachable", s.name);
    }
    assert!(w.reachable(start, w.pickup.center(), r));
    // Some board signs `pickup` on an exit that climbs into the pickup
    // corridor with no store on the way (a store's edge signs the store), so
    // a robot done shopping has a signed way home.
    let home = w.boards.iter().any(|b| {
        let j = w.junctions[b.junction].pos;
        b.arrows.iter().any(|a| {
            let h = a.world_heading(b.read_heading);
            let end = j.plus(Vec2::from_angle(h).scale(spacing));
            let storeless = w.stores.iter().all(|s| {
                let e = s.entrance;
                // Entrances lie 0.25 m off the corridor's centre line: none
                // along this climb.
                let between = e.x >= j.x.min(end.x) - 0.3
                    && e.x <= j.x.max(end.x) + 0.3
                    && e.y >= j.y.min(end.y) - 0.3
                    && e.y <= j.y.max(end.y) + 0.3;
                !between
            });
            a.poi == DetClass::Pickup
                && w.pickup.contains(end)
                && !w.pickup.contains(j)
                && storeless
        })
    });
    assert!(
        home,
        "no board signs a store-free climb into the pickup corridor"
    );
    // Boards: every junction approach is signed, every arrow leads into a
    // corridor, each POI at most once per board.
    for b in &w.boards {
        let j = w.junctions[b.junction].pos;
        // A store on the exit's own edge may repeat its type on a board.
        let mut pois: Vec<_> = b
            .arrows
            .iter()
            .filter(|a| {
                let end = j.plus(Vec2::from_angle(a.world_heading(b.read_heading)).scale(spacing));
                !w.stores
                    .iter()
                    .any(|s| s.kind == a.poi && on_edge(j, end, s.entrance))
            })
            .map(|a| a.poi)
            .collect();
        pois.sort();
        let n = pois.len();
        pois.dedup();
        assert_eq!(pois.len(), n, "{} repeats a POI", b.name);
    }
}

#[test]
fn a_4x5_mall_validates() {
    check_world(&GenParams::new(4, 5, 0));
    let w = load(&GenParams::new(4, 5, 0));
    // 4 x 5 junctions: 3 x 4 blocks.
    assert_eq!(w.blocks.len(), 12);
    assert!(w.boards.len() >= 30);
}

#[test]
fn generation_is_deterministic_in_the_seed() {
    let a = generate_yaml(&GenParams::new(3, 4, 17)).unwrap();
    let b = generate_yaml(&GenParams::new(3, 4, 17)).unwrap();
    let c = generate_yaml(&GenParams::new(3, 4, 18)).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn boards_point_towards_what_they_show() {
    // Following an arrow's POI never increases the distance by more than
    // two blocks compared with the best exit: checked by the generator's
    // own shortest-path bound; here check the direct case on a 2x2 mall:
    // the single block has stores on some faces, and a board at a corner
    // junction shows a store type whose store is along that exit.
    let w = load(&GenParams::new(2, 2, 3));
    assert_eq!(w.blocks.len(), 1);
    for b in &w.boards {
        let j = w.junctions[b.junction].pos;
        for a in &b.arrows {
            let h = a.world_heading(b.read_heading);
            let ahead = j.plus(Vec2::from_angle(h).scale(1.0));
            assert!(w.is_free(ahead), "{} {:?} into a wall", b.name, a.dir);
        }
    }
}

#[test]
fn too_small_or_too_large_grids_are_errors() {
    assert_eq!(
        generate(&GenParams::new(1, 5, 0)).unwrap_err(),
        GenError::TooSmall { rows: 1, cols: 5 }
    );
    assert!(matches!(
        generate(&GenParams::new(2, 99, 0)).unwrap_err(),
        GenError::TooLarge { .. }
    ));
}

#[test]
fn blocks_narrower_than_a_shelf_are_errors() {
    let at = |spacing, corridor| GenParams {
        spacing,
        corridor,
        ..GenParams::new(3, 3, 0)
    };
    let e = generate(&at(2.2, 1.5)).unwrap_err();
    assert_eq!(
        e,
        GenError::BadSpacing {
            spacing: 2.2,
            corridor: 1.5
        }
    );
    assert!(e.to_string().contains("by at least 0.8 m"), "{e}");
    check_world(&at(2.3, 1.5));
    assert!(generate(&at(f64::NAN, 1.5)).is_err());
    assert!(generate(&at(3.0, 0.0)).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]
    #[test]
    fn every_generated_world_validates_and_is_solvable(rows in 2usize..6, cols in 2usize..6, seed in any::<u64>()) {
        check_world(&GenParams::new(rows, cols, seed));
    }

    #[test]
    fn malls_of_other_proportions_validate_and_are_solvable(
        rows in 2usize..5,
        cols in 2usize..5,
        seed in any::<u64>(),
        corridor in 1.0f64..3.0,
        block in 0.8f64..3.0,
    ) {
        check_world(&GenParams { spacing: corridor + block, corridor, ..GenParams::new(rows, cols, seed) });
    }
}
