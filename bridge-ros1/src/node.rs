//! Node start-up shared by `canopy ros1 run|sim|skill`: connecting to the
//! master, SIGINT/SIGTERM as a flag the loop polls, the node's private
//! parameters, and waiting for a usable clock.

use crate::config::RosParam;
use crate::BridgeError;
use canopy_runtime::ir::Value;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Connects to the master (`ROS_MASTER_URI`, `__master:=`) as node `name`
/// (`__name:=` overrides it); remapping arguments (`from:=to`) and
/// `_param:=value` are taken from the command line as rosrust does. Signals
/// are not captured here: see [`stop_flag`].
pub fn init(name: &str) -> Result<(), BridgeError> {
    let uri = std::env::var("ROS_MASTER_URI").unwrap_or_else(|_| "http://localhost:11311/".into());
    rosrust::try_init_with_options(name, false)
        .map_err(|e| BridgeError::Ros(format!("cannot reach the ROS master at {uri}: {e}")))
}

/// A flag set by SIGINT or SIGTERM; the node's loop polls it to halt, stop
/// the base, flush its files and exit.
pub fn stop_flag() -> Result<Arc<AtomicBool>, BridgeError> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, flag.clone())
            .map_err(|e| BridgeError::Ros(format!("cannot install a signal handler: {e}")))?;
    }
    Ok(flag)
}

/// Whether the loop should stop (a signal, or rosrust shut down).
pub fn should_stop(flag: &AtomicBool) -> bool {
    flag.load(Ordering::Relaxed) || !rosrust::is_ok()
}

/// The node's private parameters (`~name`), relative names, sorted.
pub fn private_params() -> Result<Vec<RosParam>, BridgeError> {
    let me = rosrust::name();
    let prefix = format!("{}/", me.trim_end_matches('/'));
    let names = rosrust::parameters()
        .map_err(|e| BridgeError::Ros(format!("cannot list parameters: {e}")))?;
    let mut out = Vec::new();
    for full in names {
        let Some(rel) = full.strip_prefix(&prefix) else {
            continue;
        };
        let Some(p) = rosrust::param(&full) else {
            continue;
        };
        let raw = p
            .get_raw()
            .map_err(|e| BridgeError::Ros(format!("cannot read parameter {full}: {e}")))?;
        let value = match raw {
            xml_rpc::Value::Int(i) => Value::Int(i as i64),
            xml_rpc::Value::Bool(b) => Value::Bool(b),
            xml_rpc::Value::Double(f) => Value::Float(f),
            xml_rpc::Value::String(s) => Value::Str(s),
            // Structs are namespaces: their leaves are listed on their own.
            xml_rpc::Value::Struct(_) => continue,
            other => Value::Str(format!("{other:?}")),
        };
        out.push(RosParam {
            name: rel.to_string(),
            value,
        });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// Waits until ROS time is non-zero (under `/use_sim_time`, the first
/// `/clock`), or the stop flag, or `limit` of wall time.
pub fn wait_for_clock(flag: &AtomicBool, limit: Duration) -> Result<(), BridgeError> {
    let t = Instant::now();
    while crate::contract::secs(rosrust::now()) <= 0.0 {
        if should_stop(flag) {
            return Ok(());
        }
        if t.elapsed() > limit {
            return Err(BridgeError::Ros(format!(
                "no clock after {:.0} s: /use_sim_time is true but nothing publishes /clock",
                limit.as_secs_f64()
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// Whether `/use_sim_time` is set true.
pub fn use_sim_time() -> bool {
    rosrust::param("/use_sim_time")
        .and_then(|p| p.get::<bool>().ok())
        .unwrap_or(false)
}
