//! The pickup zone's own signs at the mapping step (issue 12, mechanism 5):
//! a generated mall's pickup zone is its whole top corridor, and the boards
//! inside it point on to other places (never `pickup`). A robot reading a
//! board there sees the zone's wall signs (detector class `pickup`, sign
//! size) and records a `pickup` pair for the direction they lie in; a board
//! outside the zone is recorded exactly as its arrows say.

mod primitive_common;

use canopy_nodes::domain::{Direction, Poi};
use canopy_nodes::semantic_map::{format_pair, pair_strings, parse_pair};
use canopy_runtime::Status;
use canopy_sim::gen::{generate, GenParams};
use canopy_sim::world::{from_spec, WorldFile};
use canopy_sim::{Sim, SimConfig};
use primitive_common::*;

/// The tag-approach standoff in front of a board, m (as after `approach`).
const STANDOFF: f64 = 0.32;

fn mall() -> WorldFile {
    generate(&GenParams::new(3, 3, 1)).expect("a 3 x 3 mall")
}

fn sim(spec: &WorldFile) -> Sim {
    let world = from_spec(spec.clone()).expect("the generated mall validates");
    let cfg = SimConfig::ideal(&world);
    Sim::new(world, cfg)
}

/// The board's arrows as sorted pair strings.
fn board_pairs(spec: &WorldFile, name: &str) -> Vec<String> {
    let b = spec
        .signboards
        .iter()
        .find(|b| b.name == name)
        .unwrap_or_else(|| panic!("no board {name}"));
    let pairs: Vec<(Direction, Poi)> = b
        .arrows
        .iter()
        .map(|a| parse_pair(&format!("{} --- {}", a.dir, a.poi)).expect("a board pair"))
        .collect();
    pair_strings(&pairs)
}

/// Maps the board `name` from its reading spot (`STANDOFF` in front of it,
/// facing it): the recorded pairs.
fn map_board(spec: &WorldFile, name: &str, params: &str) -> Vec<String> {
    let b = spec.signboards.iter().find(|b| b.name == name).unwrap();
    let yaw = b.read_heading.0;
    let mut s = Scene::new(&format!("semantic_mapping: {{ {params} }}"), sim(spec));
    s.place(
        b.pos[0] - STANDOFF * yaw.cos(),
        b.pos[1] - STANDOFF * yaw.sin(),
        yaw,
    );
    s.run_to(10.0, Status::Success, name);
    assert_eq!(s.env.mission.map.len(), 1);
    s.env.mission.map.junctions[0].poi_pairs.clone()
}

#[test]
fn a_board_facing_the_zones_wall_adds_straight_pickup() {
    let spec = mall();
    // J2_1 is on the top corridor; arriving heading north, the zone's far
    // wall (with its signs) is straight ahead, and the board itself points
    // left and right along the corridor, never to pickup.
    let arrows = board_pairs(&spec, "SB2_1_N");
    assert!(arrows.iter().all(|p| !p.ends_with("pickup")), "{arrows:?}");
    let mut want = arrows.clone();
    want.push(format_pair(Direction::Straight, Poi::Pickup));
    want.sort();
    assert_eq!(map_board(&spec, "SB2_1_N", ""), want);
    // The zone's signs are told from a board's icons by their size: with the
    // threshold above what the zone's signs measure from here, the board's
    // arrows alone.
    assert_eq!(map_board(&spec, "SB2_1_N", "zone_min_px: 1500.0"), arrows);
}

#[test]
fn a_board_inside_the_zone_corridor_adds_pickup_toward_its_walls() {
    let spec = mall();
    // Driving east along the top corridor: its walls ahead carry the zone's
    // signs, so the record gains a pickup direction the board never signs.
    let arrows = board_pairs(&spec, "SB2_1_E");
    assert!(arrows.iter().all(|p| !p.ends_with("pickup")), "{arrows:?}");
    let got = map_board(&spec, "SB2_1_E", "");
    let added: Vec<&String> = got.iter().filter(|p| !arrows.contains(p)).collect();
    assert!(!added.is_empty(), "{got:?}");
    assert!(added.iter().all(|p| p.ends_with("--- pickup")), "{got:?}");
    assert!(arrows.iter().all(|p| got.contains(p)), "{got:?}");
}

#[test]
fn a_board_outside_the_zone_is_recorded_as_its_arrows_say() {
    let spec = mall();
    // Below the zone (rows 0 and 1) no zone sign is in view: the record is
    // the board, including the generator's own pickup arrow on a climb.
    for name in ["SB1_1_N", "SB1_1_E", "SB1_0_N", "SB0_1_E"] {
        assert_eq!(
            map_board(&spec, name, ""),
            board_pairs(&spec, name),
            "{name}"
        );
    }
}
