//! The oracle bound: on the paper's mall against routes computed by hand,
//! on generated malls against its own invariants.

use canopy_sim::gen::{generate, GenParams};
use canopy_sim::oracle::{shortest_fill_route, CorridorGraph, NodeKind, OracleError};
use canopy_sim::{builtin_world, oracle, world};

fn mall() -> canopy_sim::World {
    builtin_world().expect("the built-in mall loads")
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-6
}

#[test]
fn default_mall_corridor_graph() {
    let w = mall();
    let cg = CorridorGraph::from_world(&w).unwrap();
    let g = &cg.graph;
    let junctions = g
        .node_indices()
        .filter(|&i| matches!(g[i].kind, NodeKind::Junction(_)))
        .count();
    assert_eq!(junctions, 6);
    // Every store's entrance lies on a corridor centre line's side.
    assert!(
        cg.stores.iter().all(Option::is_some),
        "every store attaches"
    );
    assert!(!cg.pickup.is_empty());
    // J4 -> top corridor and J6 -> top corridor are stubs entering the zone.
    let entries: Vec<[f64; 2]> = cg.pickup.iter().map(|&p| g[p].pos).collect();
    assert!(entries.iter().any(|p| near(p[0], -2.0) && near(p[1], 2.75)));
    assert!(entries.iter().any(|p| near(p[0], 2.0) && near(p[1], 2.75)));
}

#[test]
fn default_order_on_the_default_mall_matches_the_hand_computed_route() {
    // Hand computed on the corridor centre lines (x = -2, 0, 2; y = -2.75,
    // 0.75), stores at their entrances' feet; three routes tie at 10.25 m:
    //   A: start (0,-2) -> J2 0.75 -> store_green (-1,-2.75) 1.0 -> J2 1.0
    //      -> cafe_yellow (1,-2.75) 1.0 -> J3 1.0 -> burger_yellow (2,-1) 1.75
    //      -> J6 1.75 -> zone (2, 2.75) 2.0
    //   A': its mirror: J2 -> cafe_yellow -> J2 -> store_green -> J1
    //      -> burger_red (-2,-1) -> J4 -> zone (-2, 2.75)
    //   B: start -> cafe_blue (0,-0.7) 1.3 -> J5 1.45 -> store_blue (-1,0.75)
    //      1.0 -> J4 1.0 -> burger_red 1.75 -> J4 1.75 -> zone (-2, 2.75) 2.0
    // Each takes 3 hamburgers, 2 iced and 3 hot coffees, 1 medicine from
    // three stores; two stores never hold 3 hamburgers and 3 hot coffees.
    let r = shortest_fill_route(&mall(), &[3, 2, 3, 1]).unwrap();
    assert!(near(r.distance_m, 10.25), "{}", r.render());
    let names: Vec<&str> = r.stops.iter().map(|s| s.store.as_str()).collect();
    let at: Vec<f64> = r.stops.iter().map(|s| s.distance_m).collect();
    let routes: [([&str; 3], [f64; 3], f64); 3] = [
        (
            ["store_green", "cafe_yellow", "burger_yellow"],
            [1.75, 3.75, 6.5],
            2.0,
        ),
        (
            ["cafe_yellow", "store_green", "burger_red"],
            [1.75, 3.75, 6.5],
            -2.0,
        ),
        (
            ["cafe_blue", "store_blue", "burger_red"],
            [1.3, 3.75, 6.5],
            -2.0,
        ),
    ];
    let hit = routes
        .iter()
        .find(|(n, _, _)| names == n)
        .unwrap_or_else(|| panic!("{}", r.render()));
    assert!(
        hit.1.iter().zip(&at).all(|(a, b)| near(*a, *b)),
        "{}",
        r.render()
    );
    assert!(near(r.pickup_at[0], hit.2) && near(r.pickup_at[1], 2.75));
    let mut taken = [0u32; 4];
    for s in &r.stops {
        for (t, n) in taken.iter_mut().zip(s.takes) {
            *t += n;
        }
    }
    assert_eq!(taken, [3, 2, 3, 1]);
    // The polyline is as long as the route.
    let len: f64 = r
        .waypoints
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    assert!(near(len, r.distance_m), "{len} vs {}", r.distance_m);
    // Time: 10.25 m at 0.25 m/s, 3 stores, 9 items.
    assert!(near(r.time_s, 41.0 + 3.0 * 16.0 + 49.5), "{}", r.time_s);
}

#[test]
fn small_orders_and_the_empty_order() {
    // Straight home: start -> J5 2.75 -> J4 (or J6) 2.0 -> zone 2.0.
    let empty = shortest_fill_route(&mall(), &[0, 0, 0, 0]).unwrap();
    assert!(near(empty.distance_m, 6.75));
    assert!(empty.stops.is_empty());
    // One medicine lies on the way (phar_white's foot at (0,-1.3), or
    // store_blue on J5-J4): no extra metre.
    let med = shortest_fill_route(&mall(), &[0, 0, 0, 1]).unwrap();
    assert!(near(med.distance_m, 6.75), "{}", med.render());
    assert_eq!(med.stops.len(), 1);
    // Two hamburgers: start -> J2 0.75 -> J1 2.0 -> burger_red (-2,-1) 1.75
    // -> J4 1.75 -> zone 2.0 = 8.25 (the mirror through burger_yellow ties).
    let ham = shortest_fill_route(&mall(), &[2, 0, 0, 0]).unwrap();
    assert!(near(ham.distance_m, 8.25), "{}", ham.render());
    assert!(near(ham.stops[0].distance_m, 4.5));
}

#[test]
fn an_order_the_mall_cannot_fill_is_an_error_naming_what_is_missing() {
    // Six medicines in the mall: two pharmacies of 2, two convenience stores of 1.
    let e = shortest_fill_route(&mall(), &[0, 0, 0, 9]).unwrap_err();
    match &e {
        OracleError::Unfillable { missing } => assert_eq!(missing, "3 medicine"),
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("3 medicine"));
}

#[test]
fn generated_malls_have_routes_that_grow_with_the_order() {
    for (rows, cols, seed) in [(2, 2, 1), (3, 3, 2), (4, 5, 3), (6, 6, 4)] {
        let spec = generate(&GenParams::new(rows, cols, seed)).unwrap();
        let w = world::from_spec(spec).unwrap();
        let home = shortest_fill_route(&w, &[0, 0, 0, 0]).unwrap();
        let one = shortest_fill_route(&w, &[1, 0, 0, 0]).unwrap();
        let full = shortest_fill_route(&w, &[3, 2, 3, 1]).unwrap();
        assert!(home.distance_m > 0.0);
        assert!(one.distance_m + 1e-9 >= home.distance_m);
        assert!(
            full.distance_m + 1e-9 >= one.distance_m,
            "{rows}x{cols}/{seed}: {} < {}",
            full.distance_m,
            one.distance_m
        );
        let mut taken = [0u32; 4];
        for s in &full.stops {
            for (t, n) in taken.iter_mut().zip(s.takes) {
                *t += n;
            }
        }
        assert_eq!(taken, [3, 2, 3, 1], "{rows}x{cols}/{seed}");
        // The route ends in the pickup zone.
        let p = canopy_sim::geom::Vec2::new(full.pickup_at[0], full.pickup_at[1]);
        assert!(w.pickup.contains(p), "{rows}x{cols}/{seed}: {p:?}");
    }
}

/// The ahead-first bound on the paper's mall, by hand: from the start
/// (0, -2) facing north the first junction ahead is J5 (0, 0.75), 2.75 m;
/// from there the cafe beside the start (0, -0.7) 1.45 m back south, back
/// north to J5 and west to the convenience store (-1, 0.75), 2.45 m more,
/// on west to J4 and south to the hamburger store (-2, -1), 2.75 m, then
/// north to the pickup zone (y = 2.75), 3.75 m: 2.75 + 10.40 = 13.15 m.
#[test]
fn the_ahead_first_bound_on_the_default_mall_matches_the_hand_computed_route() {
    let w = mall();
    let (j, ahead) = oracle::first_junction_ahead(&w).expect("a junction ahead");
    assert_eq!(w.junctions[j].name, "J5");
    assert!(near(ahead, 2.75), "{ahead}");
    let r = oracle::shortest_fill_route_ahead(&w, &[3, 2, 3, 1]).unwrap();
    assert!(near(r.distance_m, 13.15), "{}", r.render());
    let stops: Vec<(&str, f64)> = r
        .stops
        .iter()
        .map(|s| (s.store.as_str(), s.distance_m))
        .collect();
    assert_eq!(stops.len(), 3, "{}", r.render());
    assert_eq!(stops[0].0, "cafe_blue");
    assert!(near(stops[0].1, 4.20));
    assert_eq!(stops[1].0, "store_blue");
    assert!(near(stops[1].1, 6.65));
    assert_eq!(stops[2].0, "burger_red");
    assert!(near(stops[2].1, 9.40));
    assert_eq!(r.waypoints[0], [0.0, -2.0]);
    // Never below the full-knowledge bound.
    let full = shortest_fill_route(&w, &[3, 2, 3, 1]).unwrap();
    assert!(r.distance_m >= full.distance_m);
    // Facing west from the start a block is ahead and no junction: an error.
    let mut west = w.clone();
    west.start.yaw = std::f64::consts::PI;
    assert_eq!(
        oracle::shortest_fill_route_ahead(&west, &[3, 2, 3, 1]).unwrap_err(),
        OracleError::NoJunctionAhead
    );
}
