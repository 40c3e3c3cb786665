//! The sweep's axes as people write them on the command line
//! (`--worlds`, `--seeds`, `--orders`, `--faults`, `--shard`), parsed into
//! typed values with errors that name the flag and the offending part.

use crate::mission::DEFAULT_ORDER;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A bad sweep specification (exit code 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{flag} `{value}`: {message}")]
pub struct SpecError {
    /// The flag, e.g. `--worlds`.
    pub flag: &'static str,
    /// The part of its value that is wrong.
    pub value: String,
    pub message: String,
}

fn err(flag: &'static str, value: &str, message: impl Into<String>) -> SpecError {
    SpecError {
        flag,
        value: value.to_string(),
        message: message.into(),
    }
}

/// Where an episode's world comes from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WorldSource {
    /// The built-in mall (the paper's).
    Default,
    /// A world file.
    File { path: PathBuf },
    /// A generated grid mall; each seed generates its own mall.
    Gen { rows: usize, cols: usize },
}

impl WorldSource {
    /// The label the report groups by: `default`, the path, or `gen:RxC`.
    pub fn label(&self) -> String {
        match self {
            WorldSource::Default => "default".into(),
            WorldSource::File { path } => path.display().to_string(),
            WorldSource::Gen { rows, cols } => format!("gen:{rows}x{cols}"),
        }
    }
}

/// `--worlds SPEC`: comma-separated items, each `default`, a file, a glob
/// (`worlds/*.yaml`, must match at least one file), `gen:RxC` or a
/// generated family `gen:RxC..RxC` (both sides grow by one per step:
/// `gen:2x2..6x6` is 2x2, 3x3, 4x4, 5x5, 6x6; `gen:2x3..4x5` is 2x3, 3x4,
/// 4x5).
pub fn parse_worlds(spec: &str) -> Result<Vec<WorldSource>, SpecError> {
    const F: &str = "--worlds";
    let mut out = Vec::new();
    for item in spec.split(',').map(str::trim) {
        if item.is_empty() {
            return Err(err(
                F,
                spec,
                "an empty item (two commas, or a trailing one)",
            ));
        }
        if item == "default" || item == "builtin" || item == crate::mission::config::BUILTIN_WORLD {
            out.push(WorldSource::Default);
        } else if let Some(g) = item.strip_prefix("gen:") {
            out.extend(parse_gen(item, g)?);
        } else if item.contains(['*', '?', '[']) {
            let paths = glob::glob(item).map_err(|e| err(F, item, format!("bad glob: {e}")))?;
            let mut files: Vec<PathBuf> = paths
                .filter_map(Result::ok)
                .filter(|p| p.is_file())
                .collect();
            if files.is_empty() {
                return Err(err(F, item, "the glob matches no file"));
            }
            files.sort();
            out.extend(files.into_iter().map(|path| WorldSource::File { path }));
        } else {
            let path = PathBuf::from(item);
            if !path.is_file() {
                return Err(err(
                    F,
                    item,
                    "no such world file (world SPECs: default, FILE, GLOB, gen:RxC, gen:RxC..RxC)",
                ));
            }
            out.push(WorldSource::File { path });
        }
    }
    let mut seen = Vec::new();
    for w in &out {
        if seen.contains(w) {
            return Err(err(F, &w.label(), "named twice"));
        }
        seen.push(w.clone());
    }
    Ok(out)
}

fn parse_size(item: &str, s: &str) -> Result<(usize, usize), SpecError> {
    const F: &str = "--worlds";
    let bad = || {
        err(
            F,
            item,
            format!("`{s}` is not a grid size ROWSxCOLS (e.g. gen:4x4)"),
        )
    };
    let (r, c) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let r: usize = r.trim().parse().map_err(|_| bad())?;
    let c: usize = c.trim().parse().map_err(|_| bad())?;
    let max = canopy_sim::gen::MAX_SIDE;
    if r < 2 || c < 2 || r > max || c > max {
        return Err(err(
            F,
            item,
            format!("a generated mall has 2 to {max} rows and columns (got {r}x{c})"),
        ));
    }
    Ok((r, c))
}

fn parse_gen(item: &str, g: &str) -> Result<Vec<WorldSource>, SpecError> {
    match g.split_once("..") {
        None => {
            let (rows, cols) = parse_size(item, g)?;
            Ok(vec![WorldSource::Gen { rows, cols }])
        }
        Some((a, b)) => {
            let (r0, c0) = parse_size(item, a)?;
            let (r1, c1) = parse_size(item, b)?;
            if r1 < r0 || c1 < c0 || r1 - r0 != c1 - c0 {
                return Err(err(
                    "--worlds",
                    item,
                    "a family grows rows and columns together from the first size to the last \
                     (e.g. gen:2x2..6x6 or gen:2x3..4x5); list other sizes with commas",
                ));
            }
            Ok((0..=r1 - r0)
                .map(|k| WorldSource::Gen {
                    rows: r0 + k,
                    cols: c0 + k,
                })
                .collect())
        }
    }
}

/// `--seeds N` (seeds 1 to N) or `--seeds A..B` (A to B, inclusive).
pub fn parse_seeds(spec: &str) -> Result<Vec<u64>, SpecError> {
    const F: &str = "--seeds";
    let s = spec.trim();
    let num = |t: &str| -> Result<u64, SpecError> {
        t.trim()
            .parse::<u64>()
            .map_err(|_| err(F, spec, format!("`{t}` is not a whole number")))
    };
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (num(a)?, num(b.strip_prefix('=').unwrap_or(b))?),
        None => {
            let n = num(s)?;
            if n == 0 {
                return Err(err(F, spec, "at least one seed"));
            }
            (1, n)
        }
    };
    if b < a {
        return Err(err(F, spec, "the range ends before it starts"));
    }
    if b - a >= 1_000_000 {
        return Err(err(F, spec, "more than a million seeds"));
    }
    Ok((a..=b).collect())
}

/// One `--orders` value: `default` (the original's example order), `@FILE`
/// (one order per line; blank lines and `#` comments skipped) or the order
/// text itself. Every order is parsed here, so a bad one is bad input.
pub fn parse_orders(values: &[String]) -> Result<Vec<String>, SpecError> {
    const F: &str = "--orders";
    let mut out = Vec::new();
    for v in values {
        let v = v.trim();
        if v == "default" {
            out.push(DEFAULT_ORDER.to_string());
        } else if let Some(path) = v.strip_prefix('@') {
            let text = canopy_nodes::files::read_text(std::path::Path::new(path))
                .map_err(|e| err(F, v, format!("cannot read the order file: {e}")))?;
            let before = out.len();
            for (n, line) in text.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                check_order(&format!("{path}:{}", n + 1), line)?;
                out.push(line.to_string());
            }
            if out.len() == before {
                return Err(err(F, v, "the order file holds no order"));
            }
        } else {
            check_order(v, v)?;
            out.push(v.to_string());
        }
    }
    if out.is_empty() {
        out.push(DEFAULT_ORDER.to_string());
    }
    Ok(out)
}

fn check_order(at: &str, text: &str) -> Result<(), SpecError> {
    canopy_nodes::order::parse_order_text(text)
        .map(|_| ())
        .map_err(|e| err("--orders", at, e.to_string()))
}

/// One `--faults` value: `none`, or `NAME=VALUE[,NAME=VALUE...]` (one
/// fault setting per value; repeat the flag for several settings).
pub fn parse_faults(values: &[String]) -> Result<Vec<Vec<(String, f64)>>, SpecError> {
    let mut out = Vec::new();
    for v in values {
        let v = v.trim();
        if v == "none" || v.is_empty() {
            out.push(Vec::new());
            continue;
        }
        let mut set = Vec::new();
        for part in v.split(',') {
            let f =
                canopy_sim::parse_fault(part).map_err(|e| err("--faults", part, e.to_string()))?;
            set.push(f);
        }
        out.push(set);
    }
    if out.is_empty() {
        out.push(Vec::new());
    }
    Ok(out)
}

/// A fault setting as the report names it: `none` or `a=1,b=0.5`.
pub fn faults_label(set: &[(String, f64)]) -> String {
    if set.is_empty() {
        "none".into()
    } else {
        set.iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// `--shard I/N`: this process runs the episodes whose index is I modulo N
/// (I from 0 to N-1, as a job array's task index).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    pub fn parse(spec: &str) -> Result<Shard, SpecError> {
        const F: &str = "--shard";
        let bad = |m: &str| err(F, spec, m.to_string());
        let (i, n) = spec
            .split_once('/')
            .ok_or_else(|| bad("expected I/N, e.g. 0/4 (I counts from 0)"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a whole number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if count == 0 {
            return Err(bad("N must be at least 1"));
        }
        if index >= count {
            return Err(bad(&format!(
                "I counts from 0 to N-1 = {} (got {index})",
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }

    /// Whether episode `i` of the sweep is this shard's.
    pub fn holds(&self, i: usize) -> bool {
        i % self.count == self.index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_order_file_is_read_under_the_input_limits() {
        let e = parse_orders(&["@/dev/zero".to_string()]).unwrap_err();
        assert!(
            e.to_string().contains("`/dev/zero` is not a regular file"),
            "{e}"
        );
    }

    #[test]
    fn gen_families() {
        let w = parse_worlds("gen:2x2..4x4,default").unwrap();
        assert_eq!(w.len(), 4);
        assert_eq!(w[0].label(), "gen:2x2");
        assert_eq!(w[2].label(), "gen:4x4");
        assert_eq!(w[3], WorldSource::Default);
        assert_eq!(parse_worlds("gen:2x3..4x5").unwrap()[1].label(), "gen:3x4");
        let e = parse_worlds("gen:1x4").unwrap_err();
        assert!(e.to_string().contains("2 to 40"), "{e}");
        assert!(parse_worlds("gen:2x2..3x5").is_err());
        assert!(parse_worlds("gen:four").is_err());
        assert!(parse_worlds("mall:4x4").is_err());
        let e = parse_worlds("no/such/*.yaml").unwrap_err();
        assert!(e.to_string().contains("matches no file"), "{e}");
        assert!(parse_worlds("default,default").is_err());
    }

    #[test]
    fn seeds_and_shards() {
        assert_eq!(parse_seeds("3").unwrap(), vec![1, 2, 3]);
        assert_eq!(parse_seeds("5..7").unwrap(), vec![5, 6, 7]);
        assert!(parse_seeds("0").is_err());
        assert!(parse_seeds("7..5").is_err());
        assert!(parse_seeds("x").is_err());
        assert_eq!(Shard::parse("1/4").unwrap(), Shard { index: 1, count: 4 });
        for bad in ["4/4", "1/0", "1", "a/2", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn orders_and_faults() {
        let o = parse_orders(&["default".into(), "2 hamburgers".into()]).unwrap();
        assert_eq!(o[0], DEFAULT_ORDER);
        assert!(parse_orders(&["3 unicorns".into()]).is_err());
        let f = parse_faults(&["none".into(), "pose_noise=10,tag_dropout=0.3".into()]).unwrap();
        assert_eq!(f[0], vec![]);
        assert_eq!(faults_label(&f[1]), "pose_noise=10,tag_dropout=0.3");
        let e = parse_faults(&["pose_nois=1".into()]).unwrap_err();
        assert_eq!(e.flag, "--faults");
        assert!(parse_faults(&["tag_dropout=2".into()]).is_err());
    }
}
