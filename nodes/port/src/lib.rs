//! The robot port of canopy.
//!
//! Every leaf of the tree sees the robot only through [`Robot`]. The built-in
//! simulator (`canopy-sim`) and the ROS 1 bridge implement it; a primitive
//! never knows which one it runs on. Like a ROS message package, this crate
//! holds only the trait and plain data types, so implementations depend on it
//! alone and never on the leaf library.
//!
//! # Frames and units
//! - SI units throughout (metres, seconds, radians).
//! - Base frame: x forward, y left, z up; yaw counter-clockwise positive,
//!   exactly as `/cmd_vel` of the original stack (`linear.x` forward,
//!   `linear.y` left, `angular.z` CCW).
//! - Camera optical frame (AprilTags, 3-D object points): x right, y down,
//!   z forward (depth).
//! - Image pixels: origin at the top-left corner, u to the right, v down.

use serde::{Deserialize, Serialize};

/// A planar pose: position in metres and heading in radians (CCW from +x).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2D {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

/// A velocity command for a holonomic (mecanum) base, in the base frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Forward speed, m/s.
    pub vx: f64,
    /// Leftward speed, m/s.
    pub vy: f64,
    /// Counter-clockwise yaw rate, rad/s.
    pub wz: f64,
}

impl Twist {
    /// The zero command: stop.
    pub const ZERO: Twist = Twist {
        vx: 0.0,
        vy: 0.0,
        wz: 0.0,
    };

    pub const fn new(vx: f64, vy: f64, wz: f64) -> Self {
        Twist { vx, vy, wz }
    }

    pub fn is_zero(&self) -> bool {
        self.vx == 0.0 && self.vy == 0.0 && self.wz == 0.0
    }
}

/// One sensor message as the robot delivered it.
///
/// `seq` increases by one for every new message on that stream, so a leaf can
/// tell a fresh frame from the one it already used; `stamp` is the robot-clock
/// time ([`Robot::now`]) at which the data was captured.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stamped<T> {
    pub seq: u64,
    pub stamp: f64,
    pub data: T,
}

/// Occupancy values as in `nav_msgs/OccupancyGrid`.
pub mod occupancy {
    /// Free space.
    pub const FREE: i8 = 0;
    /// Certainly occupied.
    pub const OCCUPIED: i8 = 100;
    /// Not observed.
    pub const UNKNOWN: i8 = -1;
}

/// The local costmap: an occupancy grid in the robot frame, like the
/// original `/map/local_map/obstacle` (x forward, y left).
///
/// Cell `(col, row)` covers x in `[origin_x + col*res, origin_x + (col+1)*res)`
/// and y in `[origin_y + row*res, origin_y + (row+1)*res)`; `data` is row-major
/// (`data[row * width + col]`). Values follow [`occupancy`]: 0 free, 1..=100
/// cost (the original thresholds at 50), −1 unknown.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Costmap {
    pub width: u32,
    pub height: u32,
    /// Metres per cell.
    pub resolution: f64,
    /// Robot-frame x of the grid's cell (0, 0) corner.
    pub origin_x: f64,
    /// Robot-frame y of the grid's cell (0, 0) corner.
    pub origin_y: f64,
    pub data: Vec<i8>,
}

impl Costmap {
    /// The value of cell `(col, row)`, or `None` outside the grid.
    pub fn get(&self, col: i64, row: i64) -> Option<i8> {
        if col < 0 || row < 0 || col >= self.width as i64 || row >= self.height as i64 {
            return None;
        }
        self.data
            .get(row as usize * self.width as usize + col as usize)
            .copied()
    }

    /// The cell that contains robot-frame point `(x, y)`, even if outside the grid.
    pub fn cell_of(&self, x: f64, y: f64) -> (i64, i64) {
        (
            ((x - self.origin_x) / self.resolution).floor() as i64,
            ((y - self.origin_y) / self.resolution).floor() as i64,
        )
    }
}

/// One AprilTag detection, as `apriltag_ros/AprilTagDetection` gives it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TagDetection {
    pub id: u32,
    /// Camera optical frame: right, metres.
    pub x: f64,
    /// Camera optical frame: down, metres.
    pub y: f64,
    /// Camera optical frame: forward (depth), metres.
    pub z: f64,
    /// Relative yaw of the tag about the camera's vertical axis, radians;
    /// 0 when the tag faces the camera squarely (the original reads
    /// `orientation.z` as this value).
    pub yaw: f64,
    /// Side length of the tag, metres.
    pub size: f64,
}

/// The detector classes canopy uses (the paper's Table I, minus "negative").
///
/// Labels are the strings the original code expects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetClass {
    Left,
    Right,
    Straight,
    Pickup,
    Cafe,
    ConvenienceStore,
    HamburgerStore,
    Pharmacy,
    Hamburger,
    IcedCoffee,
    HotCoffee,
    Medicine,
    Apriltag,
}

impl DetClass {
    /// Every class, in a fixed order (the order of the synthetic detector's
    /// class indices).
    pub const ALL: [DetClass; 13] = [
        DetClass::Left,
        DetClass::Right,
        DetClass::Straight,
        DetClass::Pickup,
        DetClass::Cafe,
        DetClass::ConvenienceStore,
        DetClass::HamburgerStore,
        DetClass::Pharmacy,
        DetClass::Hamburger,
        DetClass::IcedCoffee,
        DetClass::HotCoffee,
        DetClass::Medicine,
        DetClass::Apriltag,
    ];

    /// The original label string (`convenience_store`, `left`, ...).
    pub fn label(self) -> &'static str {
        match self {
            DetClass::Left => "left",
            DetClass::Right => "right",
            DetClass::Straight => "straight",
            DetClass::Pickup => "pickup",
            DetClass::Cafe => "cafe",
            DetClass::ConvenienceStore => "convenience_store",
            DetClass::HamburgerStore => "hamburger_store",
            DetClass::Pharmacy => "pharmacy",
            DetClass::Hamburger => "hamburger",
            DetClass::IcedCoffee => "iced_coffee",
            DetClass::HotCoffee => "hot_coffee",
            DetClass::Medicine => "medicine",
            DetClass::Apriltag => "apriltag",
        }
    }

    /// Parses an original label string.
    pub fn from_label(s: &str) -> Option<DetClass> {
        DetClass::ALL.iter().copied().find(|c| c.label() == s)
    }

    /// An arrow (direction) class.
    pub fn is_direction(self) -> bool {
        matches!(self, DetClass::Left | DetClass::Right | DetClass::Straight)
    }

    /// A point-of-interest icon: a store type or the pickup point.
    pub fn is_poi(self) -> bool {
        matches!(
            self,
            DetClass::Pickup
                | DetClass::Cafe
                | DetClass::ConvenienceStore
                | DetClass::HamburgerStore
                | DetClass::Pharmacy
        )
    }

    /// A graspable item.
    pub fn is_item(self) -> bool {
        matches!(
            self,
            DetClass::Hamburger | DetClass::IcedCoffee | DetClass::HotCoffee | DetClass::Medicine
        )
    }
}

/// An axis-aligned box in image pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BBox {
    pub x1: f64,
    pub y1: f64,
    pub x2: f64,
    pub y2: f64,
}

impl BBox {
    pub fn center(&self) -> (f64, f64) {
        ((self.x1 + self.x2) * 0.5, (self.y1 + self.y2) * 0.5)
    }
}

/// One detector output (a YOLO box), optionally with a 3-D point from depth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    pub class: DetClass,
    pub confidence: f32,
    pub bbox: BBox,
    /// Camera optical frame point (x right, y down, z forward), metres.
    pub point: Option<[f64; 3]>,
    /// Tracker id, stable across frames for the same physical object.
    pub track_id: Option<u32>,
}

/// Intrinsics that leaves need to interpret pixel boxes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    pub width: u32,
    pub height: u32,
    /// Horizontal field of view, radians.
    pub hfov: f64,
}

/// State of the gripper/arm after a grasp request.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripperState {
    /// No request outstanding.
    Idle,
    /// The arm is executing a grasp.
    Busy,
    /// The last grasp closed on an object and stowed it.
    Succeeded,
    /// The last grasp missed or dropped the object.
    Failed,
}

/// Errors a robot implementation reports through the port.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PortError {
    /// The request is not possible in the robot's current state.
    Rejected(String),
    /// The connection to the robot (ROS master, simulator) is gone.
    Disconnected(String),
}

impl std::fmt::Display for PortError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PortError::Rejected(m) => write!(f, "request rejected: {m}"),
            PortError::Disconnected(m) => write!(f, "robot disconnected: {m}"),
        }
    }
}

impl std::error::Error for PortError {}

/// The one interface between canopy's leaves and a robot.
///
/// Readers return the latest message of each stream; a stream that never
/// delivered returns `None`. Every method is cheap and non-blocking: the
/// runtime calls them from inside a tick.
pub trait Robot {
    /// Robot-clock time, seconds (simulated time, or ROS time).
    fn now(&self) -> f64;

    /// Whether the operator's main gate (`/activate_main_controller`) is on.
    /// A robot without such a switch returns `true`.
    fn main_gate(&self) -> bool {
        true
    }

    /// Latest odometry pose in the odometry frame (drifts on a real robot).
    fn odometry(&self) -> Option<Stamped<Pose2D>>;

    /// Latest local costmap.
    fn costmap(&self) -> Option<&Stamped<Costmap>>;

    /// Latest AprilTag frame (possibly empty: nothing seen in that frame).
    fn tags(&self) -> Option<&Stamped<Vec<TagDetection>>>;

    /// Intrinsics of the signboard/store-icon camera.
    fn sign_camera(&self) -> CameraInfo;

    /// Latest detector frame of the signboard/store-icon camera.
    fn sign_detections(&self) -> Option<&Stamped<Vec<Detection>>>;

    /// Intrinsics of the depth camera used for grasp targets.
    fn object_camera(&self) -> CameraInfo;

    /// Latest detector frame of the depth camera, boxes with 3-D points.
    fn object_detections(&self) -> Option<&Stamped<Vec<Detection>>>;

    /// Commands the base. The command holds until replaced; a base stops by
    /// itself when commands go stale (its command timeout).
    fn command_velocity(&mut self, cmd: Twist);

    /// Starts a grasp of the item of `class` in front of the gripper, aimed at
    /// `point` (camera frame).
    fn start_grasp(&mut self, class: DetClass, point: [f64; 3]) -> Result<(), PortError>;

    /// The gripper's state.
    fn gripper(&self) -> GripperState;

    /// Acknowledges a finished grasp and returns the gripper to `Idle`.
    fn reset_gripper(&mut self);

    /// A new order text from the operator (`/input_order_list`), if one
    /// arrived since the last call.
    fn take_order_text(&mut self) -> Option<String> {
        None
    }
}
