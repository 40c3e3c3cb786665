//! Each episode measured against the full-knowledge bound of its world
//! (`canopy_sim::oracle`): the distance driven and the sim time as ratios
//! to the shortest route that fills the order and ends in the pickup zone,
//! and the distance as a ratio to the ahead-first bound (the same route
//! after first driving ahead to the first junction, as every shipped tree
//! must: `canopy_sim::oracle::shortest_fill_route_ahead`).
//!
//! The route depends only on the world file and the order, so it is
//! computed once per (world, order) of a sweep and shared by every seed,
//! fault setting and policy that runs there. A world the oracle cannot
//! plan on (no junction graph, an unfillable order) gives no ratio; the
//! episode itself still counts.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Mutex;

/// The bound for one world and order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// Corridor centre-line length of the oracle route, m.
    pub distance_m: f64,
    /// Its estimated mission time, s.
    pub time_s: f64,
    /// The ahead-first bound's distance, m (`None`: no junction lies
    /// straight ahead of the start).
    pub ahead_distance_m: Option<f64>,
}

/// (world file, order text); `None` world: the built-in mall.
type Key = (Option<PathBuf>, String);

/// Oracle routes by world and order.
#[derive(Default)]
pub struct OracleCache {
    routes: Mutex<HashMap<Key, Option<Bound>>>,
}

impl OracleCache {
    /// The bound for `world` and `order`, computed on first use. `None`
    /// when the world does not load, the order does not parse, or the
    /// oracle finds no route.
    pub fn bound(&self, world: Option<&PathBuf>, order: &str) -> Option<Bound> {
        let key = (world.cloned(), order.to_string());
        if let Some(b) = self.lock().get(&key) {
            return *b;
        }
        // Computed outside the lock: two workers may both compute a new
        // world's route once, which is cheaper than serialising them.
        let b = compute(world, order);
        self.lock().insert(key, b);
        b
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<Key, Option<Bound>>> {
        self.routes.lock().unwrap_or_else(|p| p.into_inner())
    }
}

fn compute(world: Option<&PathBuf>, order: &str) -> Option<Bound> {
    let w = crate::mission::load_world(world.map(PathBuf::as_path)).ok()?;
    let parsed = canopy_nodes::order::parse_order_text(order).ok()?;
    let want = crate::cli::world::oracle_order(&parsed.order);
    let r = canopy_sim::oracle::shortest_fill_route(&w, &want).ok()?;
    let ahead = canopy_sim::oracle::shortest_fill_route_ahead(&w, &want)
        .ok()
        .map(|a| a.distance_m)
        .filter(|&d| d > 0.0);
    (r.distance_m > 0.0 && r.time_s > 0.0).then_some(Bound {
        distance_m: r.distance_m,
        time_s: r.time_s,
        ahead_distance_m: ahead,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_mall_bound_is_cached() {
        let c = OracleCache::default();
        let b = c
            .bound(None, crate::mission::DEFAULT_ORDER)
            .expect("the default mall has an oracle route");
        assert!((b.distance_m - 10.25).abs() < 1e-6, "{b:?}");
        // 2.75 m north to the first junction, then 10.40 m from there.
        let ahead = b.ahead_distance_m.expect("a junction ahead of the start");
        assert!((ahead - 13.15).abs() < 1e-6, "{b:?}");
        assert_eq!(c.lock().len(), 1);
        assert_eq!(c.bound(None, crate::mission::DEFAULT_ORDER), Some(b));
        assert_eq!(c.lock().len(), 1);
        // An order the parser rejects has no bound.
        assert_eq!(c.bound(None, "??"), None);
    }
}
