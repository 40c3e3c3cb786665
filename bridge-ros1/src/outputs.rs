//! The controller's outputs besides `/cmd_vel`, in the original formats so
//! the authors' visualiser and history logger keep working:
//! `/semantic_mapping_entries` (latched String, one junction object as
//! JSON), `/next_controller_action` (String `<dir>---<target>`),
//! `/semantic_map_markers` (latched MarkerArray in frame `world`) and
//! `~status` (String, JSON: active node path, last failure, counters).

// Markers are filled field by field from a default, like the message definition.
#![allow(clippy::field_reassign_with_default)]

use crate::contract::{self, topics};
use crate::msgs::{std_msgs, visualization_msgs};
use crate::robot::publisher;
use crate::BridgeError;

/// One junction as drawn in RViz.
#[derive(Clone, Debug, PartialEq)]
pub struct JunctionMarker {
    pub name: String,
    pub x: f64,
    pub y: f64,
    /// The pairs, e.g. `left --- cafe; right --- pharmacy`.
    pub label: String,
}

/// Publishers of the controller's outputs.
pub struct Outputs {
    entries: rosrust::Publisher<std_msgs::String>,
    action: rosrust::Publisher<std_msgs::String>,
    markers: rosrust::Publisher<visualization_msgs::MarkerArray>,
    status: rosrust::Publisher<std_msgs::String>,
}

impl Outputs {
    /// Advertises every output.
    pub fn advertise() -> Result<Outputs, BridgeError> {
        Ok(Outputs {
            entries: publisher(topics::SEMANTIC_ENTRIES, true)?,
            action: publisher(topics::NEXT_ACTION, false)?,
            markers: publisher(topics::MARKERS, true)?,
            status: publisher(topics::STATUS, false)?,
        })
    }

    /// One junction record (its JSON object, original format).
    pub fn semantic_entry(&self, json: &str) {
        let _ = self.entries.send(contract::string_msg(json));
    }

    /// A decision, `left---hamburger_store`.
    pub fn next_action(&self, action: &str) {
        let _ = self.action.send(contract::string_msg(action));
    }

    /// The whole map as markers (a sphere and a text per junction).
    pub fn markers(&self, junctions: &[JunctionMarker], stamp: rosrust::Time) {
        let _ = self.markers.send(marker_array(junctions, stamp));
    }

    /// The status line (JSON).
    pub fn status(&self, json: &str) {
        let _ = self.status.send(contract::string_msg(json));
    }
}

/// The MarkerArray of a map: ids 2k (sphere) and 2k+1 (text) per junction.
pub fn marker_array(
    junctions: &[JunctionMarker],
    stamp: rosrust::Time,
) -> visualization_msgs::MarkerArray {
    let mut arr = visualization_msgs::MarkerArray::default();
    for (k, j) in junctions.iter().enumerate() {
        for text in [false, true] {
            let mut m = visualization_msgs::Marker::default();
            m.header.stamp = stamp;
            m.header.frame_id = "world".into();
            m.ns = "semantic_map".into();
            m.id = (2 * k + text as usize) as i32;
            m.type_ = if text {
                visualization_msgs::Marker::TEXT_VIEW_FACING as i32
            } else {
                visualization_msgs::Marker::SPHERE as i32
            };
            m.action = visualization_msgs::Marker::ADD as i32;
            m.pose = contract::pose3d(canopy_port::Pose2D {
                x: j.x,
                y: j.y,
                yaw: 0.0,
            });
            if text {
                m.pose.position.z = 0.4;
                m.text = format!("{}: {}", j.name, j.label);
                m.scale.z = 0.12;
                m.color.r = 1.0;
                m.color.g = 1.0;
                m.color.b = 1.0;
            } else {
                m.scale.x = 0.2;
                m.scale.y = 0.2;
                m.scale.z = 0.2;
                m.color.g = 0.8;
                m.color.b = 0.2;
            }
            m.color.a = 1.0;
            arr.markers.push(m);
        }
    }
    arr
}
