//! `canopy camera`: render what a simulated camera sees from a pose, as
//! the pixel path of `canopy run --perception onnx` does (PNG; the object
//! camera's depth as a 16-bit PNG in millimetres).
//!
//! Exit codes: 0 written, 2 bad input.

use crate::mission;
use canopy_port::Pose2D;
use canopy_sim::{Sim, SimConfig};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

const AFTER: &str = "\
Examples:
  canopy camera --pose 0,-1.2,90 --out sign.png
  canopy camera --camera object --pose -1.6,-1,0 --out items.png --depth depth.png
  canopy camera --world my.yaml --pose 1,2,180 --fault blur=2 --out blurred.png

The pose is the robot's x, y (m) and heading (degrees, counter-clockwise
from +x). Image faults (image_noise, blur, exposure, occlusion) apply.

Exit codes: 0 written, 2 bad input.";

/// Render a simulated camera image.
#[derive(Args, Debug, Clone)]
#[command(after_help = AFTER)]
pub struct Cmd {
    /// World file [default: the built-in mall].
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// Robot pose X,Y,HEADING_DEG [default: the world's start].
    #[arg(long, value_name = "X,Y,DEG", allow_hyphen_values = true)]
    pub pose: Option<String>,
    /// Which camera.
    #[arg(long, value_enum, default_value_t = Which::Sign)]
    pub camera: Which,
    /// Output PNG.
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// Also write the depth image (object camera only), 16-bit PNG, mm.
    #[arg(long, value_name = "FILE.png")]
    pub depth: Option<PathBuf>,
    /// A fault knob, NAME=VALUE (repeatable), e.g. blur=2.
    #[arg(long = "fault", value_name = "NAME=VALUE")]
    pub faults: Vec<String>,
    /// Seed of the image faults.
    #[arg(long, value_name = "N", default_value_t = 1, allow_hyphen_values = true, value_parser = crate::cli::run::parse_seed)]
    pub seed: u64,
}

/// A camera of the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Which {
    /// The signboard / store-icon camera (960x540 by default).
    Sign,
    /// The depth camera for grasp targets (640x480 by default).
    Object,
}

fn bad(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(2)
}

/// Parses `X,Y,DEG`.
pub fn parse_pose(s: &str) -> Result<Pose2D, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--pose `{s}`: expected X,Y,HEADING_DEG, e.g. 0,-1.2,90"))?;
    match v.as_slice() {
        [x, y, d] if v.iter().all(|c| c.is_finite()) => Ok(Pose2D {
            x: *x,
            y: *y,
            yaw: d.to_radians(),
        }),
        _ => Err(format!(
            "--pose `{s}`: expected three finite numbers X,Y,HEADING_DEG"
        )),
    }
}

pub fn run(cmd: Cmd) -> ExitCode {
    let world = match mission::load_world(cmd.world.as_deref()) {
        Ok(w) => w,
        Err(e) => return bad(e),
    };
    let mut settings = Vec::new();
    for f in &cmd.faults {
        match canopy_sim::parse_fault(f) {
            Ok(s) => settings.push(s),
            Err(e) => return bad(e),
        }
    }
    let faults = match mission::faults_for(&world, &settings) {
        Ok(f) => f,
        Err(e) => return bad(e),
    };
    let pose = match &cmd.pose {
        None => world.start,
        Some(p) => match parse_pose(p) {
            Ok(p) => p,
            Err(e) => return bad(e),
        },
    };
    if cmd.depth.is_some() && cmd.camera == Which::Sign {
        return bad("--depth is for --camera object (the sign camera has no depth)");
    }
    let mut cfg = SimConfig::for_world(&world).with_seed(cmd.seed);
    cfg.faults = faults;
    let mut sim = Sim::new(world, cfg);
    sim.set_pose(pose);
    let cam = match cmd.camera {
        Which::Sign => sim.config().sensors.sign_camera.clone(),
        Which::Object => sim.config().sensors.object_camera.clone(),
    };
    let frame = sim.render(&cam, cmd.camera == Which::Object);
    let Some(img) = image::RgbImage::from_raw(frame.width, frame.height, frame.rgb.clone()) else {
        return bad("the rendered frame has the wrong size");
    };
    if let Err(e) = img.save_with_format(&cmd.out, image::ImageFormat::Png) {
        return bad(format!("cannot write {}: {e}", cmd.out.display()));
    }
    if let Some(dp) = &cmd.depth {
        let mm: Vec<u16> = frame
            .depth
            .iter()
            .map(|d| (d * 1000.0).round().clamp(0.0, 65535.0) as u16)
            .collect();
        let Some(di) =
            image::ImageBuffer::<image::Luma<u16>, _>::from_raw(frame.width, frame.height, mm)
        else {
            return bad("the depth frame has the wrong size");
        };
        if let Err(e) = di.save_with_format(dp, image::ImageFormat::Png) {
            return bad(format!("cannot write {}: {e}", dp.display()));
        }
    }
    println!(
        "{}: {}x{} from ({:.3}, {:.3}, {:.1} deg)",
        cmd.out.display(),
        frame.width,
        frame.height,
        pose.x,
        pose.y,
        pose.yaw.to_degrees()
    );
    ExitCode::SUCCESS
}
