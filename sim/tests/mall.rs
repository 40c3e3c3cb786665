//! The default world loads, validates and matches original-stack §5.

use canopy_port::DetClass;
use canopy_sim::world::{self, ITEMS};

fn mall() -> canopy_sim::World {
    match canopy_sim::builtin_world() {
        Ok(w) => w,
        Err(d) => panic!("{}", canopy_diag::render_all(&d)),
    }
}

#[test]
fn builtin_mall_validates() {
    let w = mall();
    assert_eq!(w.junctions.len(), 6);
    assert_eq!(w.boards.len(), 16);
    assert_eq!(w.tags.len(), 28);
    assert_eq!(w.stores.len(), 8);
    let ids: Vec<u32> = w.tags.iter().map(|t| t.id).collect();
    assert_eq!(ids, (1..=28).collect::<Vec<u32>>());
    assert_eq!(w.start.x, 0.0);
    assert_eq!(w.start.y, -2.0);
    assert!((w.start.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
}

#[test]
fn mall_file_on_disk_checks() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/worlds/mall.yaml");
    if let Err(d) = world::check_file(path) {
        panic!("{}", canopy_diag::render_all(&d));
    }
}

#[test]
fn mall_stock_covers_the_example_order() {
    let w = mall();
    let mut total = [0u32; 4];
    for o in &w.objects {
        total[ITEMS.iter().position(|c| *c == o.class).unwrap()] += 1;
    }
    // hamburger 3, iced_coffee 2, hot_coffee 3, medicine 1.
    let order = [3, 2, 3, 1];
    for k in 0..4 {
        assert!(
            total[k] >= order[k],
            "{:?}: {} < {}",
            ITEMS[k],
            total[k],
            order[k]
        );
    }
    // Every store's inventory is on its shelf and sellable by its type.
    for (si, s) in w.stores.iter().enumerate() {
        for (k, item) in ITEMS.iter().enumerate() {
            let n = w
                .objects
                .iter()
                .filter(|o| o.store == si && o.class == *item)
                .count() as u32;
            assert_eq!(n, s.inventory[k], "{} {:?}", s.name, item);
            if n > 0 {
                assert!(world::sells(s.kind, *item));
            }
        }
    }
    // The hand-placed objects of final_map_object.world are exactly there.
    let burger = w
        .objects
        .iter()
        .find(|o| o.class == DetClass::Hamburger)
        .unwrap();
    assert_eq!((burger.pos.x, burger.pos.y), (-1.302, -1.030));
}

#[test]
fn mall_boards_match_the_table() {
    let w = mall();
    let sb09 = w.boards.iter().find(|b| b.name == "SB09").unwrap();
    assert_eq!((sb09.center.x, sb09.center.y), (0.0, 0.629));
    assert_eq!(w.junctions[sb09.junction].name, "J5");
    let pairs: Vec<(DetClass, DetClass, u32)> =
        sb09.arrows.iter().map(|a| (a.dir, a.poi, a.tag)).collect();
    assert_eq!(
        pairs,
        vec![
            (DetClass::Left, DetClass::ConvenienceStore, 15),
            (DetClass::Right, DetClass::Pharmacy, 16)
        ]
    );
    // Tag 16 sits in the right slot: +0.0879 m to the reader's right (east
    // for a reader facing north).
    let t16 = w.tags.iter().find(|t| t.id == 16).unwrap();
    assert!((t16.center.x - 0.0879).abs() < 1e-12 && (t16.center.y - 0.629).abs() < 1e-12);
    assert!((t16.z - 0.325).abs() < 1e-12);
}

#[test]
fn mall_round_trips_through_yaml() {
    let w = mall();
    let text = w.to_yaml();
    let again = match world::load_str("again.yaml", &text) {
        Ok(w) => w,
        Err(d) => panic!("{}\n{text}", canopy_diag::render_all(&d)),
    };
    assert_eq!(again.spec, w.spec);
    assert_eq!(again.objects, w.objects);
}

/// The pickup zone is marked by its own signs: on every wall face that
/// bounds it, facing into it, centres at most 0.8 m apart (separate panels);
/// none outside it.
#[test]
fn the_pickup_zone_carries_pickup_signs() {
    let w = mall();
    assert!(!w.pickup_signs.is_empty());
    for s in &w.pickup_signs {
        assert!(w.pickup.contains(s.pos), "{s:?}");
        let front = s
            .pos
            .plus(canopy_sim::geom::Vec2::from_angle(s.facing).scale(0.1));
        assert!(w.is_free(front) && w.pickup.contains(front), "{s:?}");
    }
    // The far (north) wall y = 3.5 from x = -2.75 to 2.75: 5.5 m / 0.8 m,
    // 7 signs.
    let north = w
        .pickup_signs
        .iter()
        .filter(|s| (s.pos.y - 3.48).abs() < 1e-9)
        .count();
    assert_eq!(north, 7);
}
