//! Signboard pairing: per-frame nearest-icon pairing and voting across a window.

use canopy_nodes::domain::{Direction, Poi, StoreType};
use canopy_nodes::signboard::{
    pair_frame, pair_window, zone_sightings, PairingConfig, PairingError, SignFrame,
};
use canopy_port::{BBox, DetClass, Detection};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn det(class: DetClass, cx: f64, cy: f64, conf: f32) -> Detection {
    Detection {
        class,
        confidence: conf,
        bbox: BBox {
            x1: cx - 10.0,
            y1: cy - 10.0,
            x2: cx + 10.0,
            y2: cy + 10.0,
        },
        point: None,
        track_id: None,
    }
}

const PHARMACY: Poi = Poi::Store(StoreType::Pharmacy);
const CAFE: Poi = Poi::Store(StoreType::Cafe);

/// An arrow at `(x, 100)` (confidence 0.9) with its icon 40 px below it,
/// the icon seen with `icon_conf`.
fn arrow_over(arrow: DetClass, icon: DetClass, x: f64, icon_conf: f32) -> [Detection; 2] {
    [det(arrow, x, 100.0, 0.9), det(icon, x, 140.0, icon_conf)]
}

/// A signboard: left arrow over a pharmacy icon, right arrow over a cafe icon.
fn board(dx: f64) -> Vec<Detection> {
    [
        arrow_over(DetClass::Left, DetClass::Pharmacy, 100.0 + dx, 0.8),
        arrow_over(DetClass::Right, DetClass::Cafe, 300.0 + dx, 0.85),
    ]
    .concat()
}

fn frame(stamp: f64, detections: Vec<Detection>) -> SignFrame {
    SignFrame { stamp, detections }
}

#[test]
fn one_frame_pairs_each_arrow_with_its_nearest_icon() {
    let p = pair_frame(&board(0.0), &PairingConfig::default());
    let mut v: Vec<(Direction, Poi)> = p.iter().map(|&(d, poi, _, _)| (d, poi)).collect();
    v.sort();
    assert_eq!(
        v,
        vec![(Direction::Left, PHARMACY), (Direction::Right, CAFE)]
    );
    assert!(p.iter().all(|&(_, _, dist, _)| (dist - 40.0).abs() < 1e-9));
}

#[test]
fn greedy_assignment_uses_each_icon_once_per_frame() {
    // Both arrows are nearest to the cafe icon; the closer arrow gets it, the
    // other one falls back to the pharmacy icon.
    let dets = vec![
        det(DetClass::Left, 100.0, 100.0, 0.9),
        det(DetClass::Straight, 130.0, 100.0, 0.9),
        det(DetClass::Cafe, 120.0, 100.0, 0.9),
        det(DetClass::Pharmacy, 400.0, 100.0, 0.9),
    ];
    let p = pair_frame(&dets, &PairingConfig::default());
    let v: Vec<(Direction, Poi)> = p.iter().map(|&(d, poi, _, _)| (d, poi)).collect();
    assert_eq!(
        v,
        vec![(Direction::Straight, CAFE), (Direction::Left, PHARMACY)]
    );
}

#[test]
fn low_confidence_detections_are_ignored() {
    let mut dets = board(0.0);
    dets[3].confidence = 0.1; // the cafe icon
    let p = pair_frame(&dets, &PairingConfig::default());
    // The right arrow now takes no icon: the pharmacy is already used by left.
    assert_eq!(p.len(), 1);
    assert_eq!((p[0].0, p[0].1), (Direction::Left, PHARMACY));
}

#[test]
fn frames_vote_across_second_boundaries() {
    // The original bucketed by integer second (docs/original-stack.md O2): these frames straddle
    // 10.0 s and must still vote together.
    let frames = vec![
        frame(9.98, board(0.0)),
        frame(
            9.99,
            arrow_over(DetClass::Left, DetClass::Pharmacy, 100.0, 0.9).to_vec(),
        ),
        frame(10.01, board(2.0)),
    ];
    let r = pair_window(&frames, &PairingConfig::default()).unwrap();
    assert_eq!(
        r.pair_values(),
        vec![(Direction::Left, PHARMACY), (Direction::Right, CAFE)]
    );
    assert_eq!(r.sign_frames, 3);
    let left = &r.pairs[0];
    assert_eq!((left.votes, left.direction_frames), (3, 3));
    let right = &r.pairs[1];
    assert_eq!(right.votes, 2);
    assert!((right.support - 2.0 / 3.0).abs() < 1e-12);
}

#[test]
fn the_same_poi_may_sit_on_two_arrows() {
    // Bug 24: the original allowed each POI once per session.
    let dets = [
        arrow_over(DetClass::Left, DetClass::Pharmacy, 100.0, 0.9),
        arrow_over(DetClass::Right, DetClass::Pharmacy, 300.0, 0.9),
    ]
    .concat();
    let frames: Vec<SignFrame> = (0..5)
        .map(|i| frame(i as f64 * 0.1, dets.clone()))
        .collect();
    let r = pair_window(&frames, &PairingConfig::default()).unwrap();
    assert_eq!(
        r.pair_values(),
        vec![(Direction::Left, PHARMACY), (Direction::Right, PHARMACY)]
    );
}

#[test]
fn misdetections_and_swaps_are_outvoted() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut frames = Vec::new();
    for i in 0..40 {
        let mut dets = board(rng.gen_range(-5.0..5.0));
        let roll: f64 = rng.gen();
        if roll < 0.15 {
            // Swapped icons.
            dets[1].class = DetClass::Cafe;
            dets[3].class = DetClass::Pharmacy;
        } else if roll < 0.25 {
            // The left arrow read as straight.
            dets[0].class = DetClass::Straight;
        } else if roll < 0.4 {
            // A missed arrow.
            dets.remove(2);
        }
        frames.push(frame(i as f64 * 0.05, dets));
    }
    let r = pair_window(&frames, &PairingConfig::default()).unwrap();
    assert_eq!(
        r.pair_values(),
        vec![(Direction::Left, PHARMACY), (Direction::Right, CAFE)]
    );
    // The phantom straight arrow had too little support.
    assert!(r
        .rejected
        .iter()
        .any(|v| v.direction == Direction::Straight));
    for p in &r.pairs {
        assert!(p.agreement > 0.7 && p.support > 0.5, "{p:?}");
    }
}

#[test]
fn nothing_seen_is_a_clean_error() {
    let cfg = PairingConfig::default();
    assert_eq!(
        pair_window(&[], &cfg),
        Err(PairingError::NothingSeen { frames: 0 })
    );
    // Arrows without icons, icons without arrows, and other classes only.
    let frames = vec![
        frame(0.0, vec![det(DetClass::Left, 1.0, 1.0, 0.9)]),
        frame(0.1, vec![det(DetClass::Cafe, 1.0, 1.0, 0.9)]),
        frame(
            0.2,
            vec![
                det(DetClass::Hamburger, 1.0, 1.0, 0.9),
                det(DetClass::Apriltag, 2.0, 2.0, 0.9),
            ],
        ),
        frame(0.3, vec![]),
    ];
    assert_eq!(
        pair_window(&frames, &cfg),
        Err(PairingError::NothingSeen { frames: 4 })
    );
}

#[test]
fn unsupported_pairs_only_is_an_error() {
    let cfg = PairingConfig {
        min_votes: 3,
        ..PairingConfig::default()
    };
    let frames = vec![frame(0.0, board(0.0)), frame(0.1, board(0.0))];
    match pair_window(&frames, &cfg) {
        Err(PairingError::NoSupportedPair {
            sign_frames,
            rejected,
        }) => {
            assert_eq!(sign_frames, 2);
            assert_eq!(rejected.len(), 2);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn far_apart_arrow_and_icon_are_not_paired_when_limited() {
    let cfg = PairingConfig {
        max_pair_distance_px: 50.0,
        ..PairingConfig::default()
    };
    let dets = vec![
        det(DetClass::Left, 0.0, 0.0, 0.9),
        det(DetClass::Cafe, 200.0, 0.0, 0.9),
    ];
    assert!(pair_frame(&dets, &cfg).is_empty());
}

/// A `pickup` box `h` px tall centred at `cx` (a zone's wall sign when tall).
fn sign(cx: f64, h: f64, conf: f32) -> Detection {
    Detection {
        class: DetClass::Pickup,
        confidence: conf,
        bbox: BBox {
            x1: cx - h * 0.6,
            y1: 300.0,
            x2: cx + h * 0.6,
            y2: 300.0 + h,
        },
        point: None,
        track_id: None,
    }
}

/// Bearing of a box centre on a 960 px wide image with a 90° field of view
/// (f = 480 px), left positive.
fn bearing(d: &Detection) -> f64 {
    ((480.0 - d.bbox.center().0) / 480.0).atan()
}

#[test]
fn the_zones_own_sign_is_told_from_a_boards_icons_and_located() {
    let cfg = PairingConfig::default();
    let window = |f: &dyn Fn(usize) -> Vec<Detection>| -> Vec<SignFrame> {
        (0..20).map(|i| frame(i as f64 * 0.1, f(i))).collect()
    };
    // A tall pickup sign straight ahead beside a board: straight.
    let frames = window(&|_| {
        let mut v = board(0.0);
        v.push(sign(480.0, 120.0, 0.9));
        v
    });
    let z = zone_sightings(&frames, &cfg, 80.0, bearing);
    assert_eq!(z.len(), 1, "{z:?}");
    assert_eq!((z[0].direction, z[0].frames), (Direction::Straight, 20));
    // Far to the left of the image (bearing > 30°): left.
    let frames = window(&|_| vec![sign(100.0, 120.0, 0.9)]);
    let z = zone_sightings(&frames, &cfg, 80.0, bearing);
    assert_eq!(
        z.iter().map(|z| z.direction).collect::<Vec<_>>(),
        [Direction::Left]
    );
    // A board's own pickup icon (claimed by its arrow) is no zone sign,
    // however tall; nor is a small unclaimed one (a farther board's).
    let frames = window(&|_| {
        vec![
            det(DetClass::Straight, 480.0, 100.0, 0.9),
            sign(480.0, 120.0, 0.9),
            sign(700.0, 30.0, 0.9),
        ]
    });
    assert!(zone_sightings(&frames, &cfg, 80.0, bearing).is_empty());
    // One stray frame in twenty (a false detection) is outvoted.
    let frames = window(&|i| {
        if i == 7 {
            vec![sign(480.0, 120.0, 0.9)]
        } else {
            board(0.0)
        }
    });
    assert!(zone_sightings(&frames, &cfg, 80.0, bearing).is_empty());
    // Below the confidence threshold: nothing.
    let frames = window(&|_| vec![sign(480.0, 120.0, 0.1)]);
    assert!(zone_sightings(&frames, &cfg, 80.0, bearing).is_empty());
}

/// A frame of `board` in which the left slot's icon and the right slot's
/// arrow were missed: the left arrow's nearest icon is the right slot's.
fn board_missing_left_icon_and_right_arrow() -> Vec<Detection> {
    let full = board(0.0);
    vec![full[0], full[3]]
}

#[test]
fn an_arrow_whose_icon_was_missed_does_not_take_the_next_slots_icon() {
    // Half the frames miss the left icon and the right arrow; on a greedy
    // nearest pairing alone the left arrow then votes for the cafe as often
    // as for its pharmacy, and the cafe's higher confidence wins the tie.
    let mut frames = Vec::new();
    for k in 0..4 {
        frames.push(frame(0.2 * f64::from(k), board(0.0)));
        frames.push(frame(
            0.2 * f64::from(k) + 0.1,
            board_missing_left_icon_and_right_arrow(),
        ));
    }
    let left = |cfg: &PairingConfig| {
        pair_window(&frames, cfg)
            .unwrap()
            .pairs
            .into_iter()
            .find(|p| p.direction == Direction::Left)
            .map(|p| (p.poi, p.votes))
    };
    let pharmacy = Poi::Store(StoreType::Pharmacy);
    assert_eq!(left(&PairingConfig::default()), Some((pharmacy, 4)));
    let unchecked = PairingConfig {
        layout_tolerance: f64::INFINITY,
        ..PairingConfig::default()
    };
    assert_eq!(
        left(&unchecked),
        Some((Poi::Store(StoreType::Cafe), 4)),
        "without the layout check the next slot's icon wins"
    );
}

#[test]
fn the_layout_check_follows_the_boards_own_layout() {
    // Icons beside their arrows (to the right) instead of below: the
    // window's median offset is learned, not assumed.
    let beside = |dx: f64| {
        vec![
            det(DetClass::Left, 100.0 + dx, 100.0, 0.9),
            det(DetClass::Pharmacy, 125.0 + dx, 100.0, 0.8),
            det(DetClass::Right, 300.0 + dx, 100.0, 0.9),
            det(DetClass::Cafe, 325.0 + dx, 100.0, 0.85),
        ]
    };
    let frames: Vec<SignFrame> = (0..4)
        .map(|k| frame(0.1 * f64::from(k), beside(f64::from(k))))
        .collect();
    let got = pair_window(&frames, &PairingConfig::default()).unwrap();
    assert_eq!(
        got.pair_values(),
        vec![
            (Direction::Left, Poi::Store(StoreType::Pharmacy)),
            (Direction::Right, Poi::Store(StoreType::Cafe)),
        ]
    );
}
