//! Whole missions with `--policy graph`: the default mall (fresh, and
//! resumed from a previous run's semantic and topological maps), generated
//! malls, and the fault levels of the fault tests.

mod common;

use canopy::mission::{run_mission, MissionConfig, PolicyChoice, RunOptions, Summary};
use canopy_nodes::topo_map::TopoMap;
use common::generated_world;
use std::path::{Path, PathBuf};

fn shipped(rel: &str) -> PathBuf {
    common::repo().join(rel)
}

fn config(seed: u64, policy: PolicyChoice) -> MissionConfig {
    MissionConfig {
        tree: shipped("trees/shopping_mission.yaml"),
        seed,
        policy,
        ..MissionConfig::default()
    }
}

fn run(cfg: MissionConfig, out: Option<&Path>) -> Summary {
    let opts = RunOptions {
        out: out.map(Path::to_path_buf),
        ..RunOptions::default()
    };
    common::mission(cfg, opts)
}

fn assert_delivered(s: &Summary, what: &str) {
    assert!(
        s.success,
        "{what}: {} (collected {:?} of {:?}, failures {:?})",
        s.reason, s.collected, s.order, s.failures
    );
    assert!(s.in_pickup_zone, "{what}");
}

/// A large order on the default mall: at the convenience store on the SW
/// block's south face the grasp's shelf scan reaches the shelf's east end,
/// from where cafe_blue's hot coffee is in view up the corridor, 1.6 m
/// away. The grasp chased it and clipped the block's corner (one collision
/// in every seed); items beyond `grasp.max_range` are another store's.
#[test]
fn the_grasp_does_not_chase_another_stores_items_across_a_corridor() {
    for seed in [1, 2] {
        let s = run(
            MissionConfig {
                order: "3 hamburgers, 3 iced coffees, 4 hot coffees and 2 medicines".into(),
                ..config(seed, PolicyChoice::Graph)
            },
            None,
        );
        assert_delivered(&s, &format!("seed {seed}"));
        assert_eq!(s.collisions, 0, "seed {seed}");
    }
}

#[test]
fn graph_fills_the_default_order_on_the_default_mall_no_longer_than_rule() {
    let dir = tempfile::tempdir().unwrap();
    for seed in [1, 2] {
        let out = dir.path().join(format!("graph{seed}"));
        let g = run(config(seed, PolicyChoice::Graph), Some(&out));
        assert_delivered(&g, &format!("graph seed {seed}"));
        assert_eq!(g.policy, "graph");
        let r = run(config(seed, PolicyChoice::Rule), None);
        // The graph policy passes the convenience store at the south-west
        // corner, which would leave a hot coffee wanted (a cafe supplies
        // both): 3 stores instead of the rule policy's 4, and shorter
        // (the visit saved outweighs the deferral's extra corridor).
        assert_eq!(g.stores_entered, 3, "graph seed {seed}");
        assert!(
            g.distance_m <= r.distance_m - 1.0 && g.sim_time_s <= r.sim_time_s - 10.0,
            "seed {seed}: graph {:.1} m / {:.1} s, rule {:.1} m / {:.1} s",
            g.distance_m,
            g.sim_time_s,
            r.distance_m,
            r.sim_time_s
        );
        // The topological map beside the semantic map: loadable, every
        // mapped junction a node, driven edges between them.
        let topo = TopoMap::load(&out.join("topo_map.json")).unwrap();
        assert_eq!(topo.nodes.len(), g.map_junctions);
        assert!(topo.edges.len() >= 4, "{:?}", topo.edges);
        assert!(topo
            .edges
            .iter()
            .all(|e| e.distance_m > 0.5 && e.time_s.is_some()));
    }
}

#[test]
fn graph_resumes_from_a_previous_runs_maps() {
    let dir = tempfile::tempdir().unwrap();
    let first = dir.path().join("first");
    let a = run(config(3, PolicyChoice::Graph), Some(&first));
    assert_delivered(&a, "first run");
    let b = run(
        MissionConfig {
            map: Some(first.join("semantic_map.json")),
            ..config(3, PolicyChoice::Graph)
        },
        Some(&dir.path().join("second")),
    );
    assert_delivered(&b, "resumed run");
    // The resumed mission starts from the first one's maps but not from
    // its store visits (`TopoMap::for_new_mission`): it must not drive
    // more (it did, 30.7 m against 27.0 m, while it took the first run's
    // entries for its own).
    assert!(
        b.distance_m <= a.distance_m * 1.05,
        "resumed {:.1} m vs first {:.1} m",
        b.distance_m,
        a.distance_m
    );
    // A broken topological map beside the semantic map is bad input.
    let broken = dir.path().join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::copy(
        first.join("semantic_map.json"),
        broken.join("semantic_map.json"),
    )
    .unwrap();
    std::fs::write(broken.join("topo_map.json"), "{\"version\": 1,").unwrap();
    let e = run_mission(
        MissionConfig {
            map: Some(broken.join("semantic_map.json")),
            ..config(3, PolicyChoice::Graph)
        },
        RunOptions::default(),
    )
    .expect_err("a broken topo map must not start a mission");
    assert!(e.to_string().contains("topo_map.json"), "{e}");
}

#[test]
fn graph_succeeds_on_generated_malls() {
    let dir = tempfile::tempdir().unwrap();
    for (rows, cols, seed) in [(2, 3, 1), (3, 3, 1), (4, 4, 2), (5, 5, 3)] {
        let world = generated_world(dir.path(), rows, cols, seed);
        let s = run(
            MissionConfig {
                world: Some(world),
                ..config(1, PolicyChoice::Graph)
            },
            None,
        );
        assert_delivered(&s, &format!("graph on {rows}x{cols} seed {seed}"));
    }
}

/// Generated 6 x 2 mall, seed 2: the two convenience stores are emptied of
/// hot coffee early, and the cafe lies behind a `pickup` branch. Each
/// convenience store, seen again from a new approach heading, was a fresh
/// goal, so the policy re-entered them until the time bound (the last
/// hot coffee missing); a store whose shelf was looked over is now the
/// last resort, after the `pickup` branches.
#[test]
fn graph_does_not_loop_over_stores_whose_shelves_it_looked_over() {
    let dir = tempfile::tempdir().unwrap();
    let world = generated_world(dir.path(), 6, 2, 2);
    let s = run(
        MissionConfig {
            world: Some(world),
            ..config(2, PolicyChoice::Graph)
        },
        None,
    );
    assert_delivered(&s, "graph on 6x2 seed 2");
}

#[test]
fn graph_succeeds_under_odometry_drift_and_swapped_arrows() {
    for (seed, faults) in [
        (1, vec![("odom_drift".to_string(), 0.05)]),
        (2, vec![("detection_swap".to_string(), 0.05)]),
    ] {
        let s = run(
            MissionConfig {
                faults: faults.clone(),
                ..config(seed, PolicyChoice::Graph)
            },
            None,
        );
        assert_delivered(&s, &format!("graph, seed {seed}, {faults:?}"));
    }
}

/// A model that answers with the planner's suggestion whenever the prompt
/// carries one (else the testkit's well-behaved model).
#[test]
fn an_llm_given_the_graph_suggestion_can_follow_it_and_the_log_says_so() {
    use canopy_testkit::{oracle::mission_handler, ChatServer, Reply};
    let order_json = r#"{"hamburger": 2, "iced_coffee": 0, "hot_coffee": 0, "medicine": 1}"#;
    let fallback = mission_handler(order_json.to_string(), |_| false);
    let server = ChatServer::with_handler(move |req, n| {
        let user = req.message("user").unwrap_or_default();
        let code = user
            .lines()
            .find_map(|l| l.strip_prefix("Planner suggestion"))
            .and_then(|l| l.split_once("): "))
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .map(str::to_string);
        match code {
            Some(c) => Reply::content(c),
            None => fallback(req, n),
        }
    });
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("llm");
    let s = run(
        MissionConfig {
            order: "bring two hamburgers and one emergency medicine".into(),
            llm_url: Some(server.base_url()),
            llm_model: Some("scripted".into()),
            ..config(4, PolicyChoice::Llm)
        },
        Some(&out),
    );
    assert_delivered(&s, "llm following the planner");
    let log = std::fs::read_to_string(out.join("llm_log.jsonl")).unwrap();
    let decisions: Vec<serde_json::Value> = log
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["purpose"] == "decision")
        .collect();
    assert!(!decisions.is_empty());
    for d in &decisions {
        assert!(d["suggestion"].is_string(), "{d}");
        assert_eq!(d["followed_suggestion"], true, "{d}");
    }
}
