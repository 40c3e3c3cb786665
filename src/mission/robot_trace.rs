//! The robot's state on every trace line (the `robot` object of a tick):
//! what a collision hunt or a picture of the run needs without re-running.
//!
//! ```text
//! "robot":{"odom":[x,y,yaw],"truth":[x,y,yaw],"cmd":[vx,vy,wz],"cmd_by":42,
//!          "collisions":0,"contact":false,"det":{"tags":1,"signs":2,"objects":0},
//!          "carried":[0,0,0,0],"taken":[3,7]}
//! ```
//!
//! Recorded at the end of the tick, before the simulator steps: the poses
//! are those at the tick's time `t`; `cmd` is the twist in force for the
//! next period and `cmd_by` the node id of the leaf that sent it (the last
//! to claim the base). `odom` is the robot's belief (absent before the
//! first odometry message), `truth` the simulator's ground truth,
//! `collisions` the count so far, `det` the detections in each sensor's
//! latest frame (on the pixel path only frames a leaf has read: the others
//! are never rendered, and their key is left out), `carried` the items in the basket (the order file's item
//! order), `taken` the world's object ids no longer on a shelf. Numbers are
//! rounded to 0.1 mm / 0.1 mrad so lines stay short; they are still a pure
//! function of the run, so traces stay byte-identical.

use super::SimEnv;
use canopy_port::Robot;
use canopy_runtime::exec::{TickInfo, TickProbe};
use serde_json::{json, Value};

/// The exclusive channel the motion leaves claim (see canopy-nodes).
const BASE: &str = canopy_nodes::primitives::BASE.0;

fn r4(v: f64) -> f64 {
    if v.is_finite() {
        // `+ 0.0` turns a rounded −0 into 0, so lines never read `-0.0`.
        (v * 1e4).round() / 1e4 + 0.0
    } else {
        0.0
    }
}

fn pose(p: canopy_port::Pose2D) -> Value {
    json!([r4(p.x), r4(p.y), r4(p.yaw)])
}

/// The tick probe `canopy run` installs on a traced mission.
pub fn probe() -> TickProbe<SimEnv> {
    Box::new(|env: &SimEnv, info: &TickInfo<'_>| Some(state(env, info)))
}

fn state(env: &SimEnv, info: &TickInfo<'_>) -> Value {
    let sim = &env.robot;
    let truth = sim.ground_truth();
    let (cmd, _) = sim.last_command();
    let count = |n: Option<usize>| n.unwrap_or(0);
    let mut m = serde_json::Map::new();
    if let Some(o) = sim.odometry() {
        m.insert("odom".into(), pose(o.data));
    }
    m.insert("truth".into(), pose(truth.pose));
    m.insert("cmd".into(), json!([r4(cmd.vx), r4(cmd.vy), r4(cmd.wz)]));
    m.insert("cmd_by".into(), json!(info.commander(BASE)));
    m.insert("collisions".into(), json!(truth.collisions));
    m.insert("contact".into(), json!(truth.in_contact));
    let mut det = serde_json::Map::new();
    det.insert(
        "tags".into(),
        json!(count(sim.tags().map(|f| f.data.len()))),
    );
    // On the pixel path a frame no leaf has read is not rendered for the
    // trace (rendering every frame would cost the whole pixel path); its
    // count is left out.
    if !sim.frame_pending(false) {
        det.insert(
            "signs".into(),
            json!(count(sim.sign_detections().map(|f| f.data.len()))),
        );
    }
    if !sim.frame_pending(true) {
        det.insert(
            "objects".into(),
            json!(count(sim.object_detections().map(|f| f.data.len()))),
        );
    }
    m.insert("det".into(), Value::Object(det));
    m.insert("carried".into(), json!(truth.carried));
    let left = sim.objects();
    if left.len() < sim.world().objects.len() {
        let taken: Vec<u32> = sim
            .world()
            .objects
            .iter()
            .map(|o| o.id)
            .filter(|id| !left.iter().any(|l| l.id == *id))
            .collect();
        m.insert("taken".into(), json!(taken));
    }
    Value::Object(m)
}

/// Renders a tick's `robot` object for `canopy trace show`; `nodes` names
/// the commanding leaf. Keys this version does not know are printed as
/// JSON, so a newer trace still shows everything.
pub fn render(robot: &Value, nodes: &[canopy_runtime::trace::NodeInfo]) -> String {
    use std::fmt::Write;
    let Some(m) = robot.as_object() else {
        return format!("robot: {robot}\n");
    };
    let tri = |k: &str| -> Option<[f64; 3]> {
        let a = m.get(k)?.as_array()?;
        let f = |i: usize| a.get(i).and_then(Value::as_f64);
        Some([f(0)?, f(1)?, f(2)?])
    };
    let pose = |p: [f64; 3]| {
        format!(
            "({:.3}, {:.3}) m, heading {:.1}°",
            p[0],
            p[1],
            p[2].to_degrees()
        )
    };
    let mut out = String::from("robot:\n");
    let mut known = vec!["odom", "truth", "cmd", "cmd_by"];
    if let Some(t) = tri("truth") {
        let _ = writeln!(out, "  truth       {}", pose(t));
    }
    match (tri("odom"), tri("truth")) {
        (Some(o), Some(t)) => {
            let drift = ((o[0] - t[0]).powi(2) + (o[1] - t[1]).powi(2)).sqrt();
            let _ = writeln!(out, "  odometry    {}  (drift {drift:.3} m)", pose(o));
        }
        (Some(o), None) => {
            let _ = writeln!(out, "  odometry    {}", pose(o));
        }
        (None, _) => out.push_str("  odometry    (no message yet)\n"),
    }
    if let Some(c) = tri("cmd") {
        let by = match m.get("cmd_by").and_then(Value::as_u64) {
            Some(id) => match nodes.get(id as usize) {
                Some(n) => format!("by {} (node {id}, {})", n.label(), n.path),
                None => format!("by node {id}"),
            },
            None => "(no leaf has commanded the base)".into(),
        };
        let _ = writeln!(
            out,
            "  command     vx {:.3} m/s, vy {:.3} m/s, wz {:.3} rad/s  {by}",
            c[0], c[1], c[2]
        );
    }
    if let Some(n) = m.get("collisions").and_then(Value::as_u64) {
        known.extend(["collisions", "contact"]);
        let contact = m.get("contact").and_then(Value::as_bool).unwrap_or(false);
        let _ = writeln!(
            out,
            "  collisions  {n} so far{}",
            if contact { ", IN CONTACT now" } else { "" }
        );
    }
    if let Some(d) = m.get("det").and_then(Value::as_object) {
        known.push("det");
        let parts: Vec<String> = d.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let _ = writeln!(
            out,
            "  detections  {} (latest frame per sensor)",
            parts.join(", ")
        );
    }
    if let Some(c) = m.get("carried").and_then(Value::as_array) {
        known.push("carried");
        let parts: Vec<String> = canopy_sim::world::ITEMS
            .iter()
            .zip(c)
            .filter(|(_, n)| n.as_u64().unwrap_or(0) > 0)
            .map(|(item, n)| format!("{n} {}", item.label()))
            .collect();
        let text = if parts.is_empty() {
            "nothing".to_string()
        } else {
            parts.join(", ")
        };
        let _ = writeln!(out, "  carried     {text}");
    }
    if let Some(t) = m.get("taken") {
        known.push("taken");
        let _ = writeln!(out, "  taken       objects {t}");
    }
    for (k, v) in m {
        if !known.contains(&k.as_str()) {
            let _ = writeln!(out, "  {k:<11} {v}");
        }
    }
    out
}
