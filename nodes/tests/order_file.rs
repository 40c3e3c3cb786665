//! The order file (`target_object_grasping.json`): read, validate, write.

use canopy_nodes::domain::{Item, Order};
use canopy_nodes::order::{
    order_from_json_str, order_to_json_string, read_order_file, write_order_file, OrderError,
};
use std::path::Path;

const AUTHORS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/original/target_object_grasping.json"
);

#[test]
fn reads_the_authors_file() {
    assert_eq!(read_order_file(Path::new(AUTHORS)).unwrap(), Order::EXAMPLE);
}

#[test]
fn writes_the_original_format_byte_for_byte() {
    let authors = std::fs::read_to_string(AUTHORS).unwrap();
    assert_eq!(order_to_json_string(&Order::EXAMPLE), authors.trim_end());
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("target_object_grasping.json");
    write_order_file(&p, &Order::EXAMPLE).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    // Keys in the original order.
    let pos: Vec<usize> = ["hamburger", "iced_coffee", "hot_coffee", "medicine"]
        .iter()
        .map(|k| text.find(k).unwrap())
        .collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{text}");
    assert_eq!(read_order_file(&p).unwrap(), Order::EXAMPLE);
}

#[test]
fn decrement_on_verified_grasp_floors_at_zero() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("order.json");
    let mut o = Order::EXAMPLE;
    assert!(o.decrement(Item::Medicine));
    assert!(!o.decrement(Item::Medicine));
    assert_eq!(o.medicine, 0);
    write_order_file(&p, &o).unwrap();
    assert_eq!(read_order_file(&p).unwrap().medicine, 0);
    assert_eq!(read_order_file(&p).unwrap().hamburger, 3);
}

fn err(json: &str) -> String {
    match order_from_json_str(json, Path::new("o.json")) {
        Ok(o) => panic!("{json}: accepted as {o}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn validation_names_the_key() {
    let e = err(r#"{"hamburger": 1, "pizza": 2}"#);
    assert!(e.contains("\"pizza\"") && e.contains("o.json"), "{e}");
    let e = err(r#"{"medicine": -1}"#);
    assert!(e.contains("medicine") && e.contains("negative"), "{e}");
    let e = err(r#"{"hot_coffee": 21}"#);
    assert!(
        e.contains("hot_coffee") && e.contains("more than 20"),
        "{e}"
    );
    for bad in ["2.5", "2.0", "\"3\"", "null", "true", "[1]"] {
        let e = err(&format!(r#"{{"iced_coffee": {bad}}}"#));
        assert!(
            e.contains("iced_coffee") && e.contains("not an integer"),
            "{bad}: {e}"
        );
    }
    assert!(matches!(
        order_from_json_str("[1, 2]", Path::new("o.json")),
        Err(OrderError::NotObject { .. })
    ));
}

#[test]
fn malformed_json_reports_line_and_column() {
    let e =
        order_from_json_str("{\n  \"hamburger\": 3,\n  oops\n}", Path::new("o.json")).unwrap_err();
    match e {
        OrderError::Json(j) => assert_eq!(j.line, 3),
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_keys_count_zero_and_missing_file_is_an_error() {
    let o = order_from_json_str(r#"{"hamburger": 2}"#, Path::new("o.json")).unwrap();
    assert_eq!(o.total(), 2);
    let e = read_order_file(Path::new("/nonexistent/order.json")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/order.json"), "{e}");
}
