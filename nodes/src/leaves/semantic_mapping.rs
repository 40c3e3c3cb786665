//! `semantic_mapping` (original SM + HM): hold the base still for a window,
//! collect the signboard detections, pair each arrow with its icon
//! ([`crate::signboard::pair_window`]), merge the junction into the map
//! (the same board by its AprilTag ids, else by pose: 0.3 m / 20°), save `semantic_map.json`
//! atomically, log the visit, and write the junction name to a port.
//!
//! Only the nearest signboard counts: in each frame, arrow and icon boxes
//! smaller than `near_ratio` times the largest arrow box belong to boards
//! farther down the corridor (another junction) and are dropped.
//!
//! The AprilTags of the board in front (within `tag_range`, and no more
//! than [`BOARD_DEPTH_M`] behind the nearest tag of the frame) are the
//! junction's identity in the map (docs: `semantic_map` module, "Junction
//! identity"); the odometry pose is only the fallback when no tag was seen.
//!
//! The pickup zone's own signs (a `pickup` icon at least `zone_min_px`
//! tall that no arrow of the frame claims: a wall sign, not a board's icon)
//! in the window add a `pickup` pair for the direction they lie in
//! ([`crate::signboard::zone_sightings`]), so a robot standing in or at the
//! zone knows it even where no board signs pickup (boards inside the zone
//! point on to other places).
//!
//! Fails cleanly when nothing usable was seen (the original SIM node waited
//! forever, docs/original-stack.md O3); either way the approach cooldown starts when it ends.

use crate::domain::Poi;
use crate::env::Env;
use crate::history::EventKind;
use crate::primitives::enter_store::pixel_bearing;
use crate::primitives::{claim_base, halt_stop, odom, stop};
use crate::registry::out_port;
use crate::signboard::{pair_window, zone_sightings, PairingConfig, SignFrame};
use crate::types::STRING;
use canopy_port::{Detection, Robot, TagDetection};
use canopy_runtime::{
    leaf_params, leaf_spec, BuildError, Ctx, Leaf, LeafConfig, LeafType, OutPort, Status,
};

/// Tags this far behind the nearest tag of a frame are on another board, m
/// (the tags of one board hang in one plane).
pub const BOARD_DEPTH_M: f64 = 0.15;

leaf_params! {
    /// Parameters of `semantic_mapping`.
    pub struct SemanticMappingParams {
        /// mapping window (semantic_mapping_duration), s
        pub duration: f64 = 2.2, 0.1..=60.0;
        /// longest window while no arrow was seen, s
        pub max_duration: f64 = 3.0, 0.1..=60.0;
        /// ignore detections below this confidence
        pub min_confidence: f64 = 0.3, 0.0..=1.0;
        /// frames a direction's winning POI needs
        pub min_votes: u32 = 1, 1..=1000;
        /// share of sign frames a direction's winner needs
        pub min_share: f64 = 0.3, 0.0..=1.0;
        /// drop a pair whose icon sits farther than this from where the window's pairs put icons, in arrow box sizes (the next slot's icon is about 1.75 away)
        pub layout_tolerance: f64 = 0.75, 0.05..=1000.0;
        /// drop sign boxes smaller than this share of the tallest arrow (farther boards)
        pub near_ratio: f64 = 0.5, 0.0..=1.0;
        /// tags nearer than this key the junction (its identity in the map); 0: pose only, m
        pub tag_range: f64 = 1.0, 0.0..=10.0;
        /// least height of a pickup icon that is the zone's own sign, not a board's (pickup's confirm_min_px), px
        pub zone_min_px: f64 = 80.0, 1.0..=2000.0;
    }
}

/// The `semantic_mapping` leaf.
pub struct SemanticMappingLeaf {
    duration: f64,
    tag_range: f64,
    last_tag_seq: Option<u64>,
    /// Tag ids seen on the board in front during the window, sorted.
    tags: Vec<u32>,
    max_duration: f64,
    pairing: PairingConfig,
    near_ratio: f64,
    zone_min_px: f64,
    junction_out: OutPort<String>,
    started_at: f64,
    last_seq: Option<u64>,
    /// The window's frames are `frames[..used]`; the rest keep their
    /// buffers for the next window, so collecting a frame allocates nothing
    /// once the buffers have grown to the window's size.
    frames: Vec<SignFrame>,
    used: usize,
}

/// Frames and detections per frame the buffers are made for up front (a
/// 2.2 s window at the sign camera's 10 Hz is 22 frames of a dozen boxes).
const FRAMES_RESERVED: usize = 64;
const DETECTIONS_RESERVED: usize = 24;

impl<R: Robot + 'static> LeafType<Env<R>> for SemanticMappingLeaf {
    leaf_spec! {
        SemanticMappingParams, "semantic_mapping", "Hold still, pair signboard arrows with icons over a window, merge the junction into the map, save it and log the visit";
        out_port("junction", STRING, Some("junction"), "name of the junction mapped (junction_<n>)")
    }

    fn build(p: SemanticMappingParams, cfg: &LeafConfig) -> Result<Self, BuildError> {
        let pairing = PairingConfig {
            // Declared as f64 (the tree language has one number type).
            min_confidence: p.min_confidence as f32,
            min_votes: p.min_votes.max(1),
            min_share: p.min_share,
            layout_tolerance: p.layout_tolerance,
            ..PairingConfig::default()
        };
        Ok(SemanticMappingLeaf {
            duration: p.duration,
            tag_range: p.tag_range,
            last_tag_seq: None,
            tags: Vec::with_capacity(8),
            max_duration: p.max_duration,
            pairing,
            near_ratio: p.near_ratio,
            zone_min_px: p.zone_min_px,
            junction_out: cfg.output("junction")?,
            started_at: 0.0,
            last_seq: None,
            frames: (0..FRAMES_RESERVED)
                .map(|_| SignFrame {
                    stamp: 0.0,
                    detections: Vec::with_capacity(DETECTIONS_RESERVED),
                })
                .collect(),
            used: 0,
        })
    }
}

impl SemanticMappingLeaf {
    fn collect<R: Robot>(&mut self, env: &Env<R>) {
        if let Some(f) = env.robot.tags() {
            if self.last_tag_seq != Some(f.seq) && f.stamp >= self.started_at {
                self.last_tag_seq = Some(f.seq);
                board_tags(&f.data, self.tag_range, &mut self.tags);
            }
        }
        if let Some(f) = env.robot.sign_detections() {
            // Only frames captured inside the window, each once.
            if self.last_seq != Some(f.seq) && f.stamp >= self.started_at {
                self.last_seq = Some(f.seq);
                if self.used == self.frames.len() {
                    self.frames.push(SignFrame {
                        stamp: 0.0,
                        detections: Vec::with_capacity(DETECTIONS_RESERVED),
                    });
                }
                let frame = &mut self.frames[self.used];
                frame.stamp = f.stamp;
                nearest_board_into(&f.data, self.near_ratio, &mut frame.detections);
                self.used += 1;
            }
        }
    }

    fn finish<R: Robot>(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let now = ctx.now();
        ctx.env.mission.last_mapping_end = Some(now);
        let pairing = match pair_window(&self.frames[..self.used], &self.pairing) {
            Ok(p) => p,
            Err(e) => {
                ctx.env.record.counters.mapping_failures += 1;
                crate::env::leaf_failed(ctx, &e.to_string());
                return Status::Failure;
            }
        };
        let Some(pose) = odom(ctx.env) else {
            ctx.env.record.counters.mapping_failures += 1;
            crate::env::leaf_failed(ctx, "no odometry pose for the junction");
            return Status::Failure;
        };
        let mut pairs = pairing.pair_values();
        // The zone's own signs in view: the way they lie leads to pickup,
        // whatever the board says (docs/perception.md, "The pickup zone").
        let cam = ctx.env.robot.sign_camera();
        let zone = zone_sightings(
            &self.frames[..self.used],
            &self.pairing,
            self.zone_min_px,
            |d| pixel_bearing(&cam, d.bbox.center().0),
        );
        for z in &zone {
            if !pairs.contains(&(z.direction, Poi::Pickup)) {
                pairs.push((z.direction, Poi::Pickup));
            }
        }
        let unix = ctx.env.record.clock.run_start_unix + now;
        let (name, _kind) = ctx
            .env
            .mission
            .map
            .merge_observation_tagged(pose, &pairs, &self.tags, unix);
        ctx.env.save_map();
        let (rec_pose, rec_pairs) = match ctx.env.mission.map.get(&name) {
            Some(j) => (j.robot_pose_2d, j.poi_pairs.clone()),
            None => (pose.into(), Vec::new()),
        };
        ctx.env.record_event(
            now,
            EventKind::JunctionVisit {
                junction: name.clone(),
                pose: rec_pose,
                pairs: rec_pairs,
            },
        );
        ctx.env.record.counters.junctions_mapped += 1;
        ctx.env.mission.current_junction = Some(name.clone());
        ctx.set(&self.junction_out, name);
        Status::Success
    }
}

impl<R: Robot> Leaf<Env<R>> for SemanticMappingLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        self.started_at = ctx.now();
        self.last_seq = None;
        self.last_tag_seq = None;
        self.used = 0;
        self.tags.clear();
        self.on_running(ctx)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, Env<R>>) -> Status {
        let Some(base) = claim_base(ctx) else {
            return Status::Failure;
        };
        // The robot holds still while it reads the board.
        stop(ctx.env, &base);
        self.collect(ctx.env);
        let elapsed = ctx.now() - self.started_at;
        let seen_any = self.frames[..self.used]
            .iter()
            .any(|f| f.detections.iter().any(|d| d.class.is_direction()));
        // The window may run on to max_duration only while nothing was seen.
        if elapsed < self.duration || (!seen_any && elapsed < self.max_duration) {
            return Status::Running;
        }
        self.finish(ctx)
    }

    fn on_halted(&mut self, ctx: &mut Ctx<'_, Env<R>>) {
        halt_stop(ctx);
        self.used = 0;
    }
}

/// The sign detections of the nearest board in a frame: arrows and icons at
/// least `ratio` times as tall as the tallest arrow (all of them when no
/// arrow is seen); other classes pass.
pub fn nearest_board(dets: &[Detection], ratio: f64) -> Vec<Detection> {
    let mut out = Vec::new();
    nearest_board_into(dets, ratio, &mut out);
    out
}

/// [`nearest_board`] into `out` (cleared first; its buffer is reused).
pub fn nearest_board_into(dets: &[Detection], ratio: f64, out: &mut Vec<Detection>) {
    let h = |d: &Detection| d.bbox.y2 - d.bbox.y1;
    let tallest = dets
        .iter()
        .filter(|d| d.class.is_direction())
        .map(h)
        .fold(0.0f64, f64::max);
    out.clear();
    out.extend(
        dets.iter()
            .filter(|d| !(d.class.is_direction() || d.class.is_poi()) || h(d) >= ratio * tallest)
            .copied(),
    );
}

/// Adds the ids of the nearest board's tags in `frame` (depth at most
/// `range`, and within [`BOARD_DEPTH_M`] of the nearest) to `ids`, kept
/// sorted and unique.
pub fn board_tags(frame: &[TagDetection], range: f64, ids: &mut Vec<u32>) {
    let nearest = frame
        .iter()
        .map(|t| t.z)
        .filter(|z| z.is_finite() && *z <= range)
        .fold(f64::INFINITY, f64::min);
    for t in frame {
        if t.z <= range && t.z <= nearest + BOARD_DEPTH_M {
            if let Err(i) = ids.binary_search(&t.id) {
                ids.insert(i, t.id);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::tests::tag;
    use canopy_port::{BBox, DetClass};

    fn det(class: DetClass, h: f64) -> Detection {
        Detection {
            class,
            confidence: 0.9,
            bbox: BBox {
                x1: 0.0,
                y1: 0.0,
                x2: h * 2.0,
                y2: h,
            },
            point: None,
            track_id: None,
        }
    }

    #[test]
    fn board_tags_are_the_nearest_boards() {
        let mut ids = vec![7];
        // 31 and 30 on the board in front; 50 on a board down the corridor;
        // 60 beyond the range.
        board_tags(
            &[tag(31, 0.33), tag(50, 0.7), tag(30, 0.35), tag(60, 2.0)],
            1.0,
            &mut ids,
        );
        assert_eq!(ids, [7, 30, 31]);
        board_tags(&[tag(31, 0.3)], 1.0, &mut ids);
        assert_eq!(ids, [7, 30, 31]);
        board_tags(&[tag(60, 2.0)], 1.0, &mut ids);
        assert_eq!(ids, [7, 30, 31]);
        let mut none = Vec::new();
        board_tags(&[tag(31, 0.3)], 0.0, &mut none);
        assert!(none.is_empty(), "range 0: pose identity only");
    }

    #[test]
    fn keeps_only_the_nearest_boards_boxes() {
        let dets = [
            det(DetClass::Left, 50.0),
            det(DetClass::Pharmacy, 48.0),
            det(DetClass::Right, 7.0),
            det(DetClass::Pickup, 7.0),
            det(DetClass::Hamburger, 5.0),
        ];
        let kept: Vec<DetClass> = nearest_board(&dets, 0.5).iter().map(|d| d.class).collect();
        assert_eq!(
            kept,
            [DetClass::Left, DetClass::Pharmacy, DetClass::Hamburger]
        );
        // No arrow: nothing to compare with, everything stays.
        assert_eq!(nearest_board(&dets[3..], 0.5).len(), 2);
    }
}
