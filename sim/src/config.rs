//! Robot and sensor parameters: the `robot:` and `sensors:` sections of a
//! world file, every field optional with the defaults documented here.

use serde::{Deserialize, Serialize};

/// The base: footprint, limits, physics rate. Defaults follow the SIM nexus
/// mecanum base of the original (0.6 m/s, 0.25 s command timeout) except the
/// yaw limit, which is symmetric here (original-stack §7.17 capped only +yaw).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Footprint length along the heading, m.
    pub length: f64,
    /// Footprint width, m.
    pub width: f64,
    /// |vx| limit, m/s.
    pub max_vx: f64,
    /// |vy| limit, m/s.
    pub max_vy: f64,
    /// |wz| limit, rad/s (both signs).
    pub max_wz: f64,
    /// Linear acceleration limit per axis, m/s².
    pub max_accel: f64,
    /// Angular acceleration limit, rad/s².
    pub max_alpha: f64,
    /// A command older than this is stale and the base stops, s.
    pub cmd_timeout: f64,
    /// Physics steps per second.
    pub physics_rate: f64,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            length: 0.32,
            width: 0.28,
            max_vx: 0.6,
            max_vy: 0.6,
            max_wz: 1.0,
            max_accel: 2.0,
            max_alpha: 4.0,
            cmd_timeout: 0.25,
            physics_rate: 100.0,
        }
    }
}

/// A pinhole camera on the robot, looking along the robot's heading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Horizontal field of view, degrees (square pixels: the vertical one follows).
    pub hfov_deg: f64,
    /// Height of the optical centre above the floor, m.
    pub mount_height: f64,
    /// Forward offset of the optical centre from the base centre, m.
    pub mount_forward: f64,
}

impl CameraConfig {
    fn sign_default() -> Self {
        // The SIM Y3D colour stream: 960×540 (original-stack §6).
        CameraConfig {
            width: 960,
            height: 540,
            hfov_deg: 69.4,
            mount_height: 0.30,
            mount_forward: 0.0,
        }
    }

    fn object_default() -> Self {
        // The REAL RealSense colour stream: 640×480.
        CameraConfig {
            width: 640,
            height: 480,
            hfov_deg: 69.4,
            mount_height: 0.30,
            mount_forward: 0.0,
        }
    }

    /// Focal length in pixels.
    pub fn focal_px(&self) -> f64 {
        (self.width as f64 * 0.5) / (self.hfov_deg.to_radians() * 0.5).tan()
    }

    /// Vertical field of view, radians.
    pub fn vfov(&self) -> f64 {
        2.0 * ((self.height as f64 * 0.5) / self.focal_px()).atan()
    }
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig::sign_default()
    }
}

/// The local costmap synthesiser.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CostmapConfig {
    /// Frames per second.
    pub rate: f64,
    /// Metres per cell.
    pub resolution: f64,
    /// Cells along x (forward).
    pub width: u32,
    /// Cells along y (left).
    pub height: u32,
    /// The cell (col, row) whose centre is the robot; default the middle cell.
    pub robot_cell: Option<[u32; 2]>,
    /// Ray-casting range, m.
    pub range: f64,
    /// Blind zone radius, m (the original's point cloud had 0.5, §7.19; off by default).
    pub min_range: f64,
    /// Angular coverage centred on the heading, degrees (360 = all round).
    pub fov_deg: f64,
}

impl Default for CostmapConfig {
    fn default() -> Self {
        CostmapConfig {
            rate: 10.0,
            resolution: 0.1,
            width: 61,
            height: 61,
            robot_cell: None,
            range: 3.0,
            min_range: 0.0,
            fov_deg: 360.0,
        }
    }
}

/// The tag side [`TagConfig`]'s `range` and `position_sigma` are given
/// for, m (the original stack's 21 mm tags, the world's default
/// `tag_size`).
pub const REFERENCE_TAG_SIZE: f64 = 0.021;

/// The AprilTag detector (on the sign camera).
///
/// A tag's side sets how far it can be read and how well: a detector needs
/// the tag to cover enough pixels, so the maximum depth scales with
/// `size / REFERENCE_TAG_SIZE`, and the position noise (a pixel error over
/// the tag's apparent size) with its inverse. A 42 mm tag is read twice as
/// far as a 21 mm one, with half the noise at the same depth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TagConfig {
    pub rate: f64,
    /// Maximum depth for a tag of [`REFERENCE_TAG_SIZE`], m.
    pub range: f64,
    /// Minimum depth, m.
    pub min_range: f64,
    /// Largest angle between the tag normal and the line of sight, degrees.
    pub max_incidence_deg: f64,
    /// Position noise σ at 1 m depth (grows linearly with depth) for a
    /// tag of [`REFERENCE_TAG_SIZE`], m.
    pub position_sigma: f64,
    /// Relative-yaw noise σ, rad.
    pub yaw_sigma: f64,
    /// Probability a visible tag is missed in a frame (before faults).
    pub dropout: f64,
}

impl Default for TagConfig {
    fn default() -> Self {
        TagConfig {
            rate: 20.0,
            range: 2.0,
            min_range: 0.05,
            max_incidence_deg: 60.0,
            position_sigma: 0.002,
            yaw_sigma: 0.005,
            dropout: 0.0,
        }
    }
}

/// The signboard / store-icon detector (boxes on the sign camera).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SignConfig {
    pub rate: f64,
    /// Maximum distance to a board or store front, m.
    pub range: f64,
    /// Largest angle between the board normal and the line of sight, degrees.
    pub max_incidence_deg: f64,
    /// Boxes smaller than this (shorter side, px) are not detected.
    pub min_box_px: f64,
    /// Box-corner jitter σ, px.
    pub box_sigma_px: f64,
}

impl Default for SignConfig {
    fn default() -> Self {
        SignConfig {
            rate: 10.0,
            range: 2.5,
            max_incidence_deg: 70.0,
            min_box_px: 6.0,
            box_sigma_px: 0.5,
        }
    }
}

/// The item detector with depth (on the object camera).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectConfig {
    pub rate: f64,
    /// Maximum depth, m.
    pub range: f64,
    /// Minimum depth (depth cameras are blind closer), m.
    pub min_range: f64,
    /// 3-D point noise σ at 1 m depth, m.
    pub point_sigma: f64,
}

impl Default for ObjectConfig {
    fn default() -> Self {
        ObjectConfig {
            rate: 15.0,
            range: 1.5,
            min_range: 0.1,
            point_sigma: 0.002,
        }
    }
}

/// The arm: how long a grasp takes and what makes it fail.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GraspConfig {
    /// Seconds from `start_grasp` to the outcome.
    pub duration: f64,
    /// Success probability of a well aligned grasp on an uncrowded shelf.
    pub base_success: f64,
    /// Largest lateral offset (camera x) of the target that can be grasped, m.
    pub max_lateral: f64,
    /// Reach window in depth (camera z), m.
    pub min_depth: f64,
    pub max_depth: f64,
    /// Largest distance between the requested point and the object, m.
    pub max_point_error: f64,
    /// Objects closer than this to the target crowd it, m.
    pub crowd_radius: f64,
    /// Success factor lost per crowding neighbour (the paper's failure case).
    pub crowd_penalty: f64,
    /// The base may move at most this much during a grasp, m.
    pub max_base_motion: f64,
}

impl Default for GraspConfig {
    fn default() -> Self {
        GraspConfig {
            duration: 3.0,
            base_success: 0.97,
            max_lateral: 0.04,
            min_depth: 0.12,
            max_depth: 0.40,
            max_point_error: 0.06,
            crowd_radius: 0.07,
            crowd_penalty: 0.35,
            max_base_motion: 0.03,
        }
    }
}

/// All sensor settings (the `sensors:` section).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Odometry messages per second.
    pub odometry_rate: f64,
    pub costmap: CostmapConfig,
    #[serde(default = "CameraConfig::sign_default")]
    pub sign_camera: CameraConfig,
    #[serde(default = "CameraConfig::object_default")]
    pub object_camera: CameraConfig,
    pub tags: TagConfig,
    pub signs: SignConfig,
    pub objects: ObjectConfig,
    pub grasp: GraspConfig,
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            odometry_rate: 50.0,
            costmap: CostmapConfig::default(),
            sign_camera: CameraConfig::sign_default(),
            object_camera: CameraConfig::object_default(),
            tags: TagConfig::default(),
            signs: SignConfig::default(),
            objects: ObjectConfig::default(),
            grasp: GraspConfig::default(),
        }
    }
}

impl SensorConfig {
    /// Noise-free sensors (geometry tests): no jitter, no dropout.
    pub fn ideal() -> Self {
        let mut s = SensorConfig::default();
        s.tags.position_sigma = 0.0;
        s.tags.yaw_sigma = 0.0;
        s.tags.dropout = 0.0;
        s.signs.box_sigma_px = 0.0;
        s.objects.point_sigma = 0.0;
        s
    }
}
