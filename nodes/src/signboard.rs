//! Signboard pairing: from the detections seen during a mapping window to
//! the junction's `(direction, POI)` pairs.
//!
//! 1. **Per frame**: every arrow (left/right/straight) is paired with the
//!    nearest POI icon (store type or pickup) in pixel space, by bounding-box
//!    centre; candidate pairs are accepted greedily by distance, each arrow
//!    and each icon detection used at most once in that frame.
//! 2. **Layout check**: where a board puts an icon relative to its arrow is
//!    the same for every slot (canopy's boards: right below it), so over the
//!    window the pairs' offsets (in arrow box widths and heights) cluster at
//!    one place, their median. A pair farther than `layout_tolerance` from it
//!    is an arrow whose own icon was missed, paired with the next slot's
//!    icon (that slot's arrow missed too): it is dropped, not voted.
//! 3. **Across the window**: each frame is one vote per arrow. For each
//!    direction the POI with the most votes wins (ties: higher summed
//!    confidence, then POI order). A direction is kept when its winner has at
//!    least `min_votes` votes and `min_share` of the frames that showed any
//!    sign. A few misdetected arrows or swapped icons are thus outvoted.
//!
//! Fixes of the original (bugs 2 and 24): frames are not bucketed by integer
//! second (two frames 10 ms apart across a second boundary vote together),
//! and the same POI may legitimately sit on two arrows (two pharmacies, one
//! left and one right): votes are per direction, never exclusive across
//! directions.

use crate::domain::{Direction, Poi, StoreType};
use canopy_port::{DetClass, Detection};
use serde::Serialize;

/// One camera frame's detections.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SignFrame {
    /// Robot-clock time of the image.
    pub stamp: f64,
    pub detections: Vec<Detection>,
}

/// Tuning of the pairing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairingConfig {
    /// Detections below this confidence are ignored.
    pub min_confidence: f32,
    /// An arrow and an icon farther apart than this (pixels) are not paired.
    pub max_pair_distance_px: f64,
    /// Votes the winning POI of a direction needs.
    pub min_votes: u32,
    /// Share of the sign frames the winner of a direction needs.
    pub min_share: f64,
    /// How far (in arrow box widths across, heights up and down) a pair's
    /// icon may sit from where the window's pairs put icons relative to
    /// their arrows (their median offset); farther, it is another slot's
    /// icon taken because this arrow's own was missed. Infinite: no check.
    pub layout_tolerance: f64,
}

impl Default for PairingConfig {
    fn default() -> Self {
        PairingConfig {
            // The original SIM detector threshold.
            min_confidence: 0.3,
            max_pair_distance_px: f64::INFINITY,
            min_votes: 1,
            min_share: 0.3,
            // The neighbouring slot's icon sits about 1.75 arrow widths
            // across on canopy's boards (slot pitch 0.077 m, arrow 0.044 m),
            // in any view: both shrink alike when the board is seen at an angle.
            layout_tolerance: 0.75,
        }
    }
}

/// A direction → POI pair and how well the window supports it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairVote {
    pub direction: Direction,
    pub poi: Poi,
    /// Frames in which this direction was paired with this POI.
    pub votes: u32,
    /// Frames in which this direction was paired with any POI.
    pub direction_frames: u32,
    /// votes / frames with any sign pair.
    pub support: f64,
    /// votes / direction_frames: how consistent the icon under this arrow was.
    pub agreement: f64,
    /// Mean of min(arrow, icon) confidence over the votes.
    pub mean_confidence: f64,
}

/// The pairs of a mapping window.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Pairing {
    /// Accepted pairs, in direction order left, straight, right.
    pub pairs: Vec<PairVote>,
    /// Directions whose winner lacked support.
    pub rejected: Vec<PairVote>,
    pub frames: u32,
    /// Frames with at least one arrow–icon pair.
    pub sign_frames: u32,
}

impl Pairing {
    /// The accepted pairs as plain values.
    pub fn pair_values(&self) -> Vec<(Direction, Poi)> {
        self.pairs.iter().map(|p| (p.direction, p.poi)).collect()
    }
}

/// Nothing usable was seen.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PairingError {
    #[error("no signboard arrow with an icon was seen in {frames} frame(s)")]
    NothingSeen { frames: u32 },
    #[error("signboard pairs were seen but none had enough support ({} candidate(s) in {sign_frames} frame(s))", .rejected.len())]
    NoSupportedPair {
        sign_frames: u32,
        rejected: Vec<PairVote>,
    },
}

fn direction_of(c: DetClass) -> Option<Direction> {
    match c {
        DetClass::Left => Some(Direction::Left),
        DetClass::Straight => Some(Direction::Straight),
        DetClass::Right => Some(Direction::Right),
        _ => None,
    }
}

fn poi_of(c: DetClass) -> Option<Poi> {
    match c {
        DetClass::Pickup => Some(Poi::Pickup),
        DetClass::Cafe => Some(Poi::Store(StoreType::Cafe)),
        DetClass::ConvenienceStore => Some(Poi::Store(StoreType::ConvenienceStore)),
        DetClass::HamburgerStore => Some(Poi::Store(StoreType::HamburgerStore)),
        DetClass::Pharmacy => Some(Poi::Store(StoreType::Pharmacy)),
        _ => None,
    }
}

/// One pair of a frame: `(direction, poi, pixel distance, min confidence)`.
pub type FramePair = (Direction, Poi, f64, f32);

/// One frame's pairs ([`FramePair`]).
pub fn pair_frame(dets: &[Detection], cfg: &PairingConfig) -> Vec<FramePair> {
    pair_frame_claims(dets, cfg).0
}

/// Where a pair's icon sat relative to its arrow: (across, down) in arrow
/// box widths and heights (NaN for a degenerate arrow box).
type Offset = (f64, f64);

/// The confident detections of `dets` that `kind` names (arrows, icons),
/// with what it names them and their index in `dets`.
fn confident<'d, T>(
    dets: &'d [Detection],
    cfg: &PairingConfig,
    kind: fn(DetClass) -> Option<T>,
) -> Vec<(T, &'d Detection, usize)> {
    dets.iter()
        .enumerate()
        .filter(|(_, d)| d.confidence >= cfg.min_confidence && d.confidence.is_finite())
        .filter_map(|(k, d)| kind(d.class).map(|x| (x, d, k)))
        .collect()
}

/// [`pair_frame`], for each detection of `dets` whether a pair claimed it
/// (as its arrow or its icon), and each pair's [`Offset`].
fn pair_frame_claims(
    dets: &[Detection],
    cfg: &PairingConfig,
) -> (Vec<FramePair>, Vec<bool>, Vec<Offset>) {
    let arrows = confident(dets, cfg, direction_of);
    let icons = confident(dets, cfg, poi_of);
    let mut cands: Vec<(f64, usize, usize)> = Vec::new();
    for (ai, (_, a, _)) in arrows.iter().enumerate() {
        let (ax, ay) = a.bbox.center();
        for (ii, (_, icon, _)) in icons.iter().enumerate() {
            let (ix, iy) = icon.bbox.center();
            let d = (ax - ix).hypot(ay - iy);
            if d.is_finite() && d <= cfg.max_pair_distance_px {
                cands.push((d, ai, ii));
            }
        }
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut arrow_used = vec![false; arrows.len()];
    let mut icon_used = vec![false; icons.len()];
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    let mut claimed = vec![false; dets.len()];
    for (d, ai, ii) in cands {
        if arrow_used[ai] || icon_used[ii] {
            continue;
        }
        arrow_used[ai] = true;
        icon_used[ii] = true;
        claimed[arrows[ai].2] = true;
        claimed[icons[ii].2] = true;
        let (a, icon) = (&arrows[ai].1.bbox, &icons[ii].1.bbox);
        let conf = arrows[ai].1.confidence.min(icons[ii].1.confidence);
        out.push((arrows[ai].0, icons[ii].0, d, conf));
        let ((ax, ay), (ix, iy)) = (a.center(), icon.center());
        let per = |v: f64, size: f64| if size > 0.0 { v / size } else { f64::NAN };
        offsets.push((per(ix - ax, a.x2 - a.x1), per(iy - ay, a.y2 - a.y1)));
    }
    (out, claimed, offsets)
}

/// The median of the finite values (`None` without any).
fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some((v[n / 2 - 1] + v[n / 2]) / 2.0),
    }
}

/// Each frame's pairs that fit the window's layout (module docs, step 2).
fn pairs_in_layout(frames: &[SignFrame], cfg: &PairingConfig) -> Vec<Vec<FramePair>> {
    let placed: Vec<(Vec<FramePair>, Vec<Offset>)> = frames
        .iter()
        .map(|f| {
            let (pairs, _, offsets) = pair_frame_claims(&f.detections, cfg);
            (pairs, offsets)
        })
        .collect();
    let all = || placed.iter().flat_map(|(_, o)| o.iter());
    let layout = median(all().map(|o| o.0).collect()).zip(median(all().map(|o| o.1).collect()));
    let fits = |o: &Offset| match layout {
        // A degenerate box says nothing about the layout: keep it.
        Some((mx, my)) if o.0.is_finite() && o.1.is_finite() => {
            (o.0 - mx).abs() <= cfg.layout_tolerance && (o.1 - my).abs() <= cfg.layout_tolerance
        }
        _ => true,
    };
    placed
        .into_iter()
        .map(|(pairs, offsets)| {
            pairs
                .into_iter()
                .zip(offsets)
                .filter(|(_, o)| fits(o))
                .map(|(p, _)| p)
                .collect()
        })
        .collect()
}

/// Pairs a whole window and votes (module docs).
pub fn pair_window(frames: &[SignFrame], cfg: &PairingConfig) -> Result<Pairing, PairingError> {
    // votes[direction][poi] = (count, summed confidence)
    let mut tallies: Vec<(Direction, Poi, u32, f64)> = Vec::new();
    let mut dir_frames = [0u32; 3];
    let mut sign_frames = 0u32;
    for pairs in pairs_in_layout(frames, cfg) {
        if pairs.is_empty() {
            continue;
        }
        sign_frames += 1;
        // One vote per direction per frame, even if two arrows of one kind were seen.
        let mut seen: Vec<(Direction, Poi)> = Vec::new();
        let mut dirs_seen = [false; 3];
        for (d, p, _, conf) in pairs {
            if seen.contains(&(d, p)) {
                continue;
            }
            seen.push((d, p));
            let di = dir_index(d);
            if !dirs_seen[di] {
                dirs_seen[di] = true;
                dir_frames[di] += 1;
            }
            match tallies.iter_mut().find(|t| t.0 == d && t.1 == p) {
                Some(t) => {
                    t.2 += 1;
                    t.3 += f64::from(conf);
                }
                None => tallies.push((d, p, 1, f64::from(conf))),
            }
        }
    }
    let n_frames = u32::try_from(frames.len()).unwrap_or(u32::MAX);
    if sign_frames == 0 {
        return Err(PairingError::NothingSeen { frames: n_frames });
    }
    let mut pairs = Vec::new();
    let mut rejected = Vec::new();
    for d in Direction::ALL {
        let winner = tallies.iter().filter(|t| t.0 == d).max_by(|a, b| {
            a.2.cmp(&b.2)
                .then(a.3.total_cmp(&b.3))
                // Lower POI order wins a full tie: reverse for max_by.
                .then(b.1.cmp(&a.1))
        });
        let Some(&(_, poi, votes, conf_sum)) = winner else {
            continue;
        };
        let df = dir_frames[dir_index(d)];
        let v = PairVote {
            direction: d,
            poi,
            votes,
            direction_frames: df,
            support: f64::from(votes) / f64::from(sign_frames),
            agreement: if df > 0 {
                f64::from(votes) / f64::from(df)
            } else {
                0.0
            },
            mean_confidence: conf_sum / f64::from(votes.max(1)),
        };
        if votes >= cfg.min_votes && v.support + 1e-12 >= cfg.min_share {
            pairs.push(v);
        } else {
            rejected.push(v);
        }
    }
    if pairs.is_empty() {
        return Err(PairingError::NoSupportedPair {
            sign_frames,
            rejected,
        });
    }
    Ok(Pairing {
        pairs,
        rejected,
        frames: n_frames,
        sign_frames,
    })
}

/// The pickup zone seen in one direction during a mapping window: the
/// zone's own sign (not a board's icon) in `frames` of the window's frames.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZoneSighting {
    pub direction: Direction,
    /// Frames that showed the zone's sign in this direction.
    pub frames: u32,
    /// frames / all frames of the window.
    pub support: f64,
}

/// Whether `d` is the pickup zone's own sign rather than a board's icon: a
/// `pickup` box at least `min_px` tall (a wall sign within a few metres;
/// a board's icons are a fraction of that from the mapping standoff), with
/// enough confidence, that no arrow of the frame claims ([`pair_frame`]).
fn is_zone_sign(d: &Detection, claimed: bool, min_px: f64, cfg: &PairingConfig) -> bool {
    !claimed
        && d.class == DetClass::Pickup
        && d.confidence.is_finite()
        && d.confidence >= cfg.min_confidence
        && d.bbox.y2 - d.bbox.y1 >= min_px
}

/// Where a mapping window saw the pickup zone's own signs (docs/perception.md,
/// "The pickup zone"): for each direction, the frames showing a zone sign
/// (`is_zone_sign`) whose bearing (from the box centre and the camera's
/// field of view, `bearing_of`) falls in it by the heading rule (within ±30°
/// straight, beyond it left or right). A direction is kept when it has at
/// least `min_votes` such frames and `min_share` of all `frames`, the same
/// support a board's pair needs, so a stray false detection does not make a
/// zone. Directions in order left, straight, right.
pub fn zone_sightings(
    frames: &[SignFrame],
    cfg: &PairingConfig,
    min_px: f64,
    bearing_of: impl Fn(&Detection) -> f64,
) -> Vec<ZoneSighting> {
    let mut votes = [0u32; 3];
    for f in frames {
        let (_, claimed, _) = pair_frame_claims(&f.detections, cfg);
        let mut seen = [false; 3];
        for (d, c) in f.detections.iter().zip(claimed) {
            if is_zone_sign(d, c, min_px, cfg) {
                let dir = crate::policy::rule::heading_direction(bearing_of(d));
                seen[dir_index(dir)] = true;
            }
        }
        for (v, s) in votes.iter_mut().zip(seen) {
            *v += u32::from(s);
        }
    }
    let n = frames.len().max(1) as f64;
    Direction::ALL
        .iter()
        .zip(votes)
        .filter_map(|(&direction, frames)| {
            let support = f64::from(frames) / n;
            (frames >= cfg.min_votes.max(1) && support + 1e-12 >= cfg.min_share).then_some(
                ZoneSighting {
                    direction,
                    frames,
                    support,
                },
            )
        })
        .collect()
}

fn dir_index(d: Direction) -> usize {
    match d {
        Direction::Left => 0,
        Direction::Straight => 1,
        Direction::Right => 2,
    }
}
