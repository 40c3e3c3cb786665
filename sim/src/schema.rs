//! JSON Schema (draft-07) of a world file, generated from the file-format
//! types themselves (`schemars` reads their serde attributes: unknown keys,
//! defaults, renames), with the class names and fault ranges taken from
//! the same tables the validator uses, so the schema cannot drift from
//! what `canopy check` accepts.
//!
//! The schema checks shape: keys, types, class names, fault ranges. What
//! needs the whole world (a store's entrance reachable, walls not
//! overlapping, an arrow's POI existing, tags unique) only the validator
//! knows: `canopy check` stays the authority (docs/world-format.md).

use crate::faults::FAULTS;
use crate::validate::{is_store_type, labels};
use crate::world::{Heading, WorldFile};
use canopy_port::DetClass;
use schemars::gen::{SchemaGenerator, SchemaSettings};
use schemars::schema::Schema;
use schemars::JsonSchema;
use serde_json::{json, Value};

/// The `$id` of the world schema.
pub const WORLD_SCHEMA_ID: &str = "urn:canopy:world";

fn from_json(v: Value) -> Schema {
    // Every literal below is a valid schema; `true` (anything) would only
    // weaken the check, never reject a world.
    serde_json::from_value(v).unwrap_or(Schema::Bool(true))
}

fn one_of_words(words: Vec<&str>, description: &str) -> Schema {
    from_json(json!({ "type": "string", "enum": words, "description": description }))
}

impl JsonSchema for Heading {
    fn schema_name() -> String {
        "Heading".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        from_json(json!({
            "description": "A compass letter (N = +y, E = +x, S, W) or degrees counter-clockwise from +x.",
            "if": { "type": "string" },
            "then": { "enum": ["N", "E", "S", "W"] },
            "else": { "type": "number" },
        }))
    }
}

pub(crate) fn junction_kind(_: &mut SchemaGenerator) -> Schema {
    one_of_words(vec!["L", "T", "X", "end"], "Informational shape.")
}

pub(crate) fn direction(_: &mut SchemaGenerator) -> Schema {
    one_of_words(
        labels(DetClass::is_direction),
        "The arrow's direction, as read facing the board.",
    )
}

pub(crate) fn poi(_: &mut SchemaGenerator) -> Schema {
    one_of_words(labels(DetClass::is_poi), "The POI icon under the arrow.")
}

pub(crate) fn store_type(_: &mut SchemaGenerator) -> Schema {
    one_of_words(labels(is_store_type), "The store type.")
}

pub(crate) fn item(_: &mut SchemaGenerator) -> Schema {
    one_of_words(labels(DetClass::is_item), "The item.")
}

pub(crate) fn inventory(_: &mut SchemaGenerator) -> Schema {
    from_json(json!({
        "description": "Items on the shelf: `{ hamburger: 2, ... }`.",
        "type": "object",
        "propertyNames": { "enum": labels(DetClass::is_item) },
        "additionalProperties": { "type": "integer", "minimum": 0 },
    }))
}

/// The JSON Schema of a world file.
pub fn world_schema() -> Value {
    let root = SchemaSettings::draft07()
        .into_generator()
        .into_root_schema_for::<WorldFile>();
    let mut v = serde_json::to_value(root).unwrap_or(Value::Bool(true));
    // The fault ranges `FaultSpec::check` enforces (the one table).
    if let Some(props) = v
        .pointer_mut("/definitions/Faults/properties")
        .and_then(Value::as_object_mut)
    {
        for f in FAULTS {
            if let Some(p) = props.get_mut(f.name).and_then(Value::as_object_mut) {
                p.insert("minimum".into(), json!(0.0));
                p.insert("maximum".into(), json!(f.range.max()));
            }
        }
    }
    if let Some(o) = v.as_object_mut() {
        o.insert("$id".into(), json!(WORLD_SCHEMA_ID));
        o.insert("title".into(), json!("canopy world file"));
        o.insert(
            "description".into(),
            json!("A simulated mall for canopy's built-in simulator (docs/world-format.md)."),
        );
    }
    v
}

/// [`world_schema`] pretty-printed with a trailing newline: what
/// `canopy schema --kind world` prints and `sim/worlds/world.schema.json`
/// holds.
pub fn world_schema_text() -> String {
    let mut s = serde_json::to_string_pretty(&world_schema()).unwrap_or_default();
    s.push('\n');
    s
}
