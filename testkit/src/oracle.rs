//! A stand-in for a well-behaved model: reads canopy's junction-decision
//! prompt (the user message) as text and answers by the rules the system
//! prompt states, the way a good model would. It knows nothing of canopy's
//! types, only the prompt format, so a mission test can run `--policy llm`
//! against a server that "answers well" without a real model.
//!
//! [`mission_handler`] combines it with an order reply and an optional
//! share of bad answers, for whole-mission tests.

use crate::{RecordedRequest, Reply};

const PREF: [&str; 3] = ["straight", "left", "right"];

fn dir_code(d: &str) -> Option<u8> {
    match d {
        "left" => Some(1),
        "straight" => Some(2),
        "right" => Some(3),
        _ => None,
    }
}

fn store_code(s: &str) -> Option<u8> {
    match s {
        "convenience_store" => Some(1),
        "hamburger_store" => Some(2),
        "pharmacy" => Some(3),
        "cafe" => Some(4),
        _ => None,
    }
}

fn pref_rank(d: &str) -> usize {
    PREF.iter().position(|p| *p == d).unwrap_or(3)
}

#[derive(Default, Debug)]
struct Remaining {
    hamburger: f64,
    iced: f64,
    hot: f64,
    medicine: f64,
}

impl Remaining {
    fn total(&self) -> f64 {
        self.hamburger + self.iced + self.hot + self.medicine
    }

    fn score(&self, store: &str) -> f64 {
        match store {
            "hamburger_store" => self.hamburger,
            "cafe" => self.iced + self.hot,
            "pharmacy" => self.medicine,
            "convenience_store" => 0.5 * self.total(),
            _ => 0.0,
        }
    }
}

#[derive(Debug)]
struct Branch {
    dir: String,
    pois: Vec<(String, bool)>,
    tried: u32,
}

impl Branch {
    fn pickup_only(&self) -> bool {
        !self.pois.is_empty() && self.pois.iter().all(|(p, _)| p == "pickup")
    }

    fn has_pickup(&self) -> bool {
        self.pois.iter().any(|(p, _)| p == "pickup")
    }
}

#[derive(Debug)]
struct Pair {
    poi: String,
    go: String,
    visited: bool,
    dist: f64,
}

fn parse_remaining(line: &str) -> Option<Remaining> {
    let rest = line.strip_prefix("Remaining order: ")?;
    let mut r = Remaining::default();
    for part in rest.split(['(', ','].as_ref()).take(4) {
        let (k, v) = part.trim().split_once('=')?;
        let v: f64 = v.trim().parse().ok()?;
        match k {
            "hamburger" => r.hamburger = v,
            "iced_coffee" => r.iced = v,
            "hot_coffee" => r.hot = v,
            "medicine" => r.medicine = v,
            _ => return None,
        }
    }
    Some(r)
}

/// `  1 left: hamburger_store (code 2, visited) pickup; branch tried 2x`
fn parse_branch(line: &str) -> Option<Branch> {
    let t = line.trim();
    let (head, rest) = t.split_once(':')?;
    let dir = head.split_whitespace().nth(1)?.to_owned();
    dir_code(&dir)?;
    let (pois_txt, branch_txt) = rest.split_once(';').unwrap_or((rest, ""));
    let mut pois = Vec::new();
    let mut chars = pois_txt.trim();
    while !chars.is_empty() {
        let (name, after) = match chars.find([' ', '(']) {
            Some(i) => (&chars[..i], &chars[i..]),
            None => (chars, ""),
        };
        let mut after = after.trim_start();
        let mut visited = false;
        if after.starts_with('(') {
            let end = after.find(')')?;
            visited = after[..end].contains("visited");
            after = after[end + 1..].trim_start();
        }
        if !name.is_empty() {
            pois.push((name.to_owned(), visited));
        }
        chars = after;
    }
    let tried = branch_txt
        .trim()
        .strip_prefix("branch tried ")
        .and_then(|s| s.trim_end_matches('x').parse().ok())
        .unwrap_or(0);
    Some(Branch { dir, pois, tried })
}

/// `  junction_1 dist 1.2: left convenience_store (go straight); right pharmacy (go left, visited)`
fn parse_map_line(line: &str) -> Vec<Pair> {
    let t = line.trim();
    let Some((head, rest)) = t.split_once(':') else {
        return Vec::new();
    };
    let dist: f64 = head
        .split_whitespace()
        .nth(2)
        .and_then(|d| d.parse().ok())
        .unwrap_or(f64::INFINITY);
    rest.split(';')
        .filter_map(|p| {
            let mut w = p.split_whitespace();
            let _dir = w.next()?;
            let poi = w.next()?.to_owned();
            let paren = p.split_once('(')?.1;
            let go = paren
                .strip_prefix("go ")?
                .split([',', ')'])
                .next()?
                .trim()
                .to_owned();
            Some(Pair {
                poi,
                go,
                visited: paren.contains("visited"),
                dist,
            })
        })
        .collect()
}

/// The answer a rule-following model gives to canopy's decision prompt, or
/// `None` when `user` is not such a prompt.
pub fn decision_reply(user: &str) -> Option<String> {
    let mut lines = user.lines();
    let remaining = parse_remaining(lines.next()?)?;
    let mut branches = Vec::new();
    let mut pairs = Vec::new();
    let mut section = "";
    for line in lines {
        if line.starts_with("Available directions here") {
            section = "here";
        } else if line.starts_with("Map of other junctions") {
            section = "map";
        } else if !line.starts_with("  ") {
            section = "";
        } else if section == "here" {
            branches.push(parse_branch(line)?);
        } else if section == "map" {
            pairs.extend(parse_map_line(line));
        }
    }
    if branches.is_empty() {
        return None;
    }
    let code = |d: &str| dir_code(d).unwrap_or(2);
    let available = |d: &str| branches.iter().find(|b| b.dir == d);
    let explore = || -> String {
        let mut cands: Vec<&Branch> = branches.iter().filter(|b| !b.pickup_only()).collect();
        if cands.is_empty() {
            cands = branches.iter().collect();
        }
        cands.sort_by_key(|b| (b.tried, pref_rank(&b.dir)));
        format!("{}|||5", code(&cands[0].dir))
    };
    if remaining.total() == 0.0 {
        if let Some(b) = branches.iter().find(|b| b.has_pickup()) {
            return Some(format!("{}|||5", code(&b.dir)));
        }
        let target = pairs
            .iter()
            .filter(|p| p.poi == "pickup")
            .min_by(|a, b| a.dist.total_cmp(&b.dist));
        if let Some(p) = target {
            if available(&p.go).is_some() {
                return Some(format!("{}|||5", code(&p.go)));
            }
        }
        return Some(explore());
    }
    // (score, here, dist, pref, answer)
    let mut best: Option<(f64, bool, f64, usize, String)> = None;
    let mut consider = |c: (f64, bool, f64, usize, String)| {
        let better = match &best {
            None => true,
            Some(b) => {
                c.0 > b.0
                    || (c.0 == b.0 && c.1 && !b.1)
                    || (c.0 == b.0 && c.1 == b.1 && c.2 < b.2)
                    || (c.0 == b.0 && c.1 == b.1 && c.2 == b.2 && c.3 < b.3)
            }
        };
        if better {
            best = Some(c);
        }
    };
    for b in &branches {
        for (poi, visited) in &b.pois {
            let s = remaining.score(poi);
            if let (Some(sc), false, true) = (store_code(poi), *visited, s > 0.0) {
                consider((
                    s,
                    true,
                    0.0,
                    pref_rank(&b.dir),
                    format!("{}|||{sc}", code(&b.dir)),
                ));
            }
        }
    }
    for p in &pairs {
        let s = remaining.score(&p.poi);
        if store_code(&p.poi).is_some() && !p.visited && s > 0.0 {
            let ok = available(&p.go).is_some_and(|b| !b.pickup_only());
            let ans = if ok {
                format!("{}|||5", code(&p.go))
            } else {
                explore()
            };
            consider((s, false, p.dist, pref_rank(&p.go), ans));
        }
    }
    Some(best.map_or_else(explore, |b| b.4))
}

/// Whether a request is canopy's order request (its user message holds the
/// delimited order text).
pub fn is_order_request(req: &RecordedRequest) -> bool {
    req.message("user").is_some_and(|u| u.contains("<<<ORDER"))
}

/// Bad answers, in rotation, for servers that answer badly part of the time.
pub fn bad_reply(n: usize) -> Reply {
    match n % 6 {
        0 => Reply::content("Turn left, then enter the hamburger store."),
        1 => Reply::content("9|||9"),
        2 => Reply::EmptyChoices,
        3 => Reply::Status(503),
        4 => Reply::CloseMidResponse,
        _ => Reply::content("{\"hamburger\": 99}"),
    }
}

/// A handler for whole-mission tests: order requests get `order_json`
/// (e.g. `{"hamburger": 2, "iced_coffee": 0, "hot_coffee": 0, "medicine": 1}`),
/// decision requests the [`decision_reply`]; request `n` gets a
/// [`bad_reply`] instead when `bad(n)` holds.
pub fn mission_handler(
    order_json: String,
    bad: impl Fn(usize) -> bool + Send + Sync + 'static,
) -> impl Fn(&RecordedRequest, usize) -> Reply + Send + Sync + 'static {
    move |req, n| {
        if bad(n) {
            return bad_reply(n / 2);
        }
        if is_order_request(req) {
            return Reply::content(order_json.clone());
        }
        match req.message("user").as_deref().and_then(decision_reply) {
            Some(a) => Reply::content(a),
            None => Reply::Status(400),
        }
    }
}
