//! The semantic map: the authors' file, merging, loading and saving.

use canopy_nodes::domain::{Direction, Poi, StoreType};
use canopy_nodes::semantic_map::{MapError, MergeKind, SemanticMap};
use canopy_port::Pose2D;
use std::f64::consts::PI;
use std::path::Path;

const AUTHORS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/original/semantic_map.json"
);

fn pose(x: f64, y: f64, yaw: f64) -> Pose2D {
    Pose2D { x, y, yaw }
}

const PHARMACY: Poi = Poi::Store(StoreType::Pharmacy);
const CAFE: Poi = Poi::Store(StoreType::Cafe);

#[test]
fn loads_the_authors_map_with_typed_accessors() {
    let m = SemanticMap::load(Path::new(AUTHORS)).unwrap();
    assert_eq!(m.len(), 14);
    let j1 = m.get("junction_1").unwrap();
    assert_eq!(
        j1.pairs(),
        vec![
            (Direction::Left, Poi::Store(StoreType::ConvenienceStore)),
            (Direction::Right, PHARMACY)
        ]
    );
    assert_eq!(j1.directions(), vec![Direction::Left, Direction::Right]);
    assert!((j1.robot_pose_2d.yaw - 1.5510477148395008).abs() < 1e-15);
    assert_eq!(j1.created_at_unix, 1766719743.923226);
    let j12 = m.get("junction_12").unwrap();
    assert!(j12.is_pickup_direction(Direction::Straight));
    assert!(!j12.is_pickup_direction(Direction::Right));
    assert_eq!(j12.number(), Some(12));
    // 14 junctions, 23 pairs.
    assert_eq!(m.instances().len(), 23);
    assert_eq!(m.suggest("junctoin_1").as_deref(), Some("junction_1"));
    assert_eq!(m.suggest("junction_99").as_deref(), Some("junction_9"));
    assert_eq!(m.suggest("pharmacy").as_deref(), None);
}

#[test]
fn authors_map_round_trips_byte_for_byte() {
    let original = std::fs::read_to_string(AUTHORS).unwrap();
    let m = SemanticMap::load(Path::new(AUTHORS)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("semantic_map.json");
    m.save(&p).unwrap();
    let written = std::fs::read_to_string(&p).unwrap();
    assert_eq!(written.trim_end(), original.trim_end());
    assert_eq!(SemanticMap::load(&p).unwrap(), m);
}

/// Junction identity: shared tag ids beat the pose; the pose is the
/// fallback only where tags cannot tell; tags round-trip in the file.
#[test]
fn tags_key_the_junction_and_the_pose_is_the_fallback() {
    let mut m = SemanticMap::new();
    m.merge_observation_tagged(
        pose(0.0, 0.0, 0.0),
        &[(Direction::Left, CAFE)],
        &[5, 4],
        1.0,
    );
    assert_eq!(m.junctions[0].tag_ids, [4, 5]);
    // 0.9 m away, 90° off (drift): the same board by its tag 5.
    let (n, k) = m.merge_observation_tagged(
        pose(0.9, 0.0, 1.57),
        &[(Direction::Right, PHARMACY)],
        &[5, 6],
        2.0,
    );
    assert_eq!((n.as_str(), k), ("junction_1", MergeKind::Updated));
    assert_eq!(m.junctions[0].tag_ids, [4, 5, 6]);
    assert_eq!(m.junctions[0].robot_pose_2d.x, 0.0, "the anchor stays");
    // At the same pose, other tags: another board.
    let (n, k) = m.merge_observation_tagged(pose(0.0, 0.0, 0.0), &[], &[9], 3.0);
    assert_eq!((n.as_str(), k), ("junction_2", MergeKind::New));
    // No tags seen (dropout): the pose decides, against any record.
    let (n, k) = m.merge_observation_tagged(pose(0.1, 0.0, 0.0), &[], &[], 4.0);
    assert_eq!((n.as_str(), k), ("junction_1", MergeKind::Updated));
    // A record without tags (the authors' files) is matched by pose and
    // learns the tags.
    m.merge_observation(pose(5.0, 5.0, 0.0), &[], 5.0);
    let (n, _) = m.merge_observation_tagged(pose(5.1, 5.0, 0.0), &[], &[11], 6.0);
    assert_eq!(n, "junction_3");
    assert_eq!(m.get("junction_3").unwrap().tag_ids, [11]);
    // The field is written only when there are tags, and reads back.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("semantic_map.json");
    m.merge_observation(pose(-5.0, 5.0, 0.0), &[], 7.0);
    m.save(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.matches("\"tag_ids\"").count(), 3, "{text}");
    assert_eq!(SemanticMap::load(&p).unwrap(), m);
}

#[test]
fn new_junctions_are_numbered_and_pairs_sorted() {
    let mut m = SemanticMap::new();
    let (n, k) = m.merge_observation(
        pose(0.0, 0.0, 0.0),
        &[(Direction::Straight, CAFE), (Direction::Left, PHARMACY)],
        100.0,
    );
    assert_eq!((n.as_str(), k), ("junction_1", MergeKind::New));
    assert_eq!(
        m.get("junction_1").unwrap().poi_pairs,
        vec!["left --- pharmacy", "straight --- cafe"]
    );
    let (n, k) = m.merge_observation(pose(5.0, 0.0, 0.0), &[(Direction::Left, CAFE)], 101.0);
    assert_eq!((n.as_str(), k), ("junction_2", MergeKind::New));
}

#[test]
fn merge_unions_pairs_and_keeps_first_time_and_pose() {
    let mut m = SemanticMap::new();
    m.merge_observation(pose(1.0, 2.0, 0.5), &[(Direction::Left, PHARMACY)], 100.0);
    let (n, k) = m.merge_observation(
        pose(1.1, 2.1, 0.6),
        &[(Direction::Right, CAFE), (Direction::Left, PHARMACY)],
        200.0,
    );
    assert_eq!((n.as_str(), k), ("junction_1", MergeKind::Updated));
    assert_eq!(m.len(), 1);
    let j = m.get("junction_1").unwrap();
    assert_eq!(j.poi_pairs, vec!["left --- pharmacy", "right --- cafe"]);
    assert_eq!(j.created_at_unix, 100.0);
    assert_eq!((j.robot_pose_2d.x, j.robot_pose_2d.yaw), (1.0, 0.5));
}

#[test]
fn merge_distance_boundary_is_0_3_m() {
    for (dx, merges) in [(0.29, true), (0.3, true), (0.31, false)] {
        let mut m = SemanticMap::new();
        m.merge_observation(pose(0.0, 0.0, 0.0), &[(Direction::Left, CAFE)], 1.0);
        // Along a diagonal too: the distance is Euclidean.
        let d = dx / 2f64.sqrt();
        let (_, k) = m.merge_observation(pose(d, d, 0.0), &[(Direction::Left, CAFE)], 2.0);
        assert_eq!(k == MergeKind::Updated, merges, "distance {dx}");
    }
}

#[test]
fn merge_heading_boundary_is_20_degrees() {
    for (deg, merges) in [
        (19.9, true),
        (20.0, true),
        (20.1, false),
        (-20.1, false),
        (-19.9, true),
    ] {
        let mut m = SemanticMap::new();
        m.merge_observation(pose(0.0, 0.0, 1.0), &[(Direction::Left, CAFE)], 1.0);
        let (_, k) = m.merge_observation(
            pose(0.0, 0.0, 1.0 + f64::to_radians(deg)),
            &[(Direction::Left, CAFE)],
            2.0,
        );
        assert_eq!(k == MergeKind::Updated, merges, "heading {deg}°");
    }
}

#[test]
fn merge_heading_wraps_around_pi() {
    // +179° and −179° are 2° apart.
    let mut m = SemanticMap::new();
    m.merge_observation(
        pose(0.0, 0.0, f64::to_radians(179.0)),
        &[(Direction::Left, CAFE)],
        1.0,
    );
    let (_, k) = m.merge_observation(pose(0.0, 0.0, f64::to_radians(-179.0)), &[], 2.0);
    assert_eq!(k, MergeKind::Updated);
    // π and −π are the same heading; so are 0 and 2π.
    let (_, k) = m.merge_observation(pose(0.0, 0.0, -PI), &[], 3.0);
    assert_eq!(k, MergeKind::Updated);
    let mut m = SemanticMap::new();
    m.merge_observation(pose(0.0, 0.0, 0.0), &[], 1.0);
    assert_eq!(
        m.merge_observation(pose(0.0, 0.0, 2.0 * PI), &[], 2.0).1,
        MergeKind::Updated
    );
    // The opposite heading at the same spot is another junction record.
    assert_eq!(
        m.merge_observation(pose(0.0, 0.0, PI), &[], 3.0).1,
        MergeKind::New
    );
}

#[test]
fn merge_picks_the_nearest_of_two_candidates() {
    let mut m = SemanticMap::new();
    m.merge_observation(pose(0.0, 0.0, 0.0), &[(Direction::Left, CAFE)], 1.0);
    m.merge_observation(pose(0.5, 0.0, 0.0), &[(Direction::Left, PHARMACY)], 2.0);
    let (n, k) = m.merge_observation(pose(0.3, 0.0, 0.0), &[(Direction::Right, CAFE)], 3.0);
    assert_eq!((n.as_str(), k), ("junction_2", MergeKind::Updated));
}

#[test]
fn new_name_skips_taken_numbers() {
    let json = r#"[{"name":"junction_2","poi_pairs":[],"created_at_unix":1.0,
        "robot_pose_2d":{"x":0.0,"y":0.0,"z":0.0,"yaw":0.0}}]"#;
    let mut m = SemanticMap::from_json_str(json, Path::new("m.json")).unwrap();
    let (n, _) = m.merge_observation(pose(9.0, 9.0, 0.0), &[], 2.0);
    assert_eq!(n, "junction_3");
}

#[test]
fn malformed_files_give_file_and_json_location() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.json");
    std::fs::write(
        &p,
        "[\n  {\"name\": \"junction_1\",\n   \"poi_pairs\": [1]\n  }\n]",
    )
    .unwrap();
    let e = SemanticMap::load(&p).unwrap_err();
    match &e {
        MapError::Json(j) => assert_eq!(j.line, 3),
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("bad.json"), "{e}");

    std::fs::write(
        &p,
        r#"[{"name":"junction_1","poi_pairs":["up --- mars"],"created_at_unix":1.0,
            "robot_pose_2d":{"x":0.0,"y":0.0,"z":0.0,"yaw":0.0}}]"#,
    )
    .unwrap();
    let e = SemanticMap::load(&p).unwrap_err().to_string();
    assert!(e.contains("junction_1") && e.contains("up --- mars"), "{e}");

    std::fs::write(&p, "{\"name\": 1}").unwrap();
    assert!(matches!(SemanticMap::load(&p), Err(MapError::Json(_))));
}

#[test]
fn missing_or_empty_is_an_empty_map_only_when_starting_fresh() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("none.json");
    assert!(matches!(
        SemanticMap::load(&missing),
        Err(MapError::Missing { .. })
    ));
    assert!(SemanticMap::load_or_empty(&missing).unwrap().is_empty());
    let empty = dir.path().join("empty.json");
    std::fs::write(&empty, "  \n").unwrap();
    assert!(matches!(
        SemanticMap::load(&empty),
        Err(MapError::Empty { .. })
    ));
    assert!(SemanticMap::load_or_empty(&empty).unwrap().is_empty());
    // The original resets the file to [] at start: that is a valid empty map.
    std::fs::write(&empty, "[]").unwrap();
    assert!(SemanticMap::load(&empty).unwrap().is_empty());
    // A malformed file is never silently replaced by an empty map.
    std::fs::write(&empty, "[{").unwrap();
    assert!(SemanticMap::load_or_empty(&empty).is_err());
}
