//! Field checks a loader needs, with uniform messages: unknown key (with
//! "did you mean"), missing key, wrong type, out of range.
//!
//! ```
//! use canopy_diag::{SourceFile, yaml, Fields};
//! let file = SourceFile::new("w.yaml", "robot: { max_speed: 9.0, radus: 0.2 }\n");
//! let doc = yaml::parse(&file).unwrap();
//! let robot = doc.get("robot").unwrap();
//! let mut f = Fields::new(&file, robot, &["max_speed", "radius"]).path("world > robot");
//! let speed = f.f64_in("max_speed", Some(0.0), Some(2.0));
//! let radius = f.opt_f64("radius").unwrap_or(0.25);
//! let diags = f.finish();
//! assert_eq!(speed, None);
//! assert_eq!(radius, 0.25);
//! assert_eq!(diags.len(), 2); // out of range, unknown key `radus` (did you mean `radius`?)
//! ```

use crate::diagnostic::Diagnostic;
use crate::source::SourceFile;
use crate::suggest::did_you_mean;
use crate::yaml::{Key, Yaml};
use std::fmt::Display;

/// `unknown key `k`` at the key, with a suggestion from `allowed`.
pub fn unknown_key(file: &SourceFile, key: &Key, allowed: &[&str], what: &str) -> Diagnostic {
    let d = Diagnostic::error(format!("unknown {what} `{}`", key.text))
        .at(file, key.span)
        .code("unknown-key");
    let d = d.suggest(did_you_mean(&key.text, allowed.iter().copied()));
    if allowed.is_empty() {
        d.note(format!("no {what}s are accepted here"))
    } else {
        d.note(format!("expected one of: {}", quoted_list(allowed)))
    }
}

/// `missing key `k`` at the mapping.
pub fn missing_key(file: &SourceFile, map: &Yaml, key: &str, what: &str) -> Diagnostic {
    Diagnostic::error(format!("missing {what} `{key}`"))
        .at(file, map.head_span())
        .code("missing-key")
}

/// `expected X, found Y` at the node; `what` names the value (`parameter
/// `speed``, `children`, ...).
pub fn wrong_type(file: &SourceFile, node: &Yaml, what: &str, expected: &str) -> Diagnostic {
    Diagnostic::error(format!(
        "{what}: expected {expected}, found {}",
        found_text(node)
    ))
    .at(file, node.head_span())
    .code("wrong-type")
}

/// `value V is out of range` with the admissible bounds.
pub fn out_of_range<T: Display>(
    file: &SourceFile,
    node: &Yaml,
    what: &str,
    value: T,
    min: Option<T>,
    max: Option<T>,
) -> Diagnostic {
    let range = match (min, max) {
        (Some(a), Some(b)) => format!("between {a} and {b}"),
        (Some(a), None) => format!("at least {a}"),
        (None, Some(b)) => format!("at most {b}"),
        (None, None) => "in range".to_string(),
    };
    Diagnostic::error(format!("{what}: {value} is out of range (must be {range})"))
        .at(file, node.span)
        .code("out-of-range")
}

/// `a string (`abc`)`, `a list`, ... for messages.
pub fn found_text(node: &Yaml) -> String {
    match node.scalar_text() {
        Some(t) if !node.is_null() => format!("{} `{t}`", node.describe()),
        _ => node.describe().to_string(),
    }
}

/// `` `a`, `b`, `c` `` for notes.
pub fn quoted_list<S: AsRef<str>>(items: &[S]) -> String {
    items
        .iter()
        .map(|s| format!("`{}`", s.as_ref()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Typed access to the fields of one mapping, collecting diagnostics.
///
/// Construction reports a non-mapping node and every key not in `allowed`;
/// each getter reports a missing (required getters), ill-typed or
/// out-of-range value and returns `None` for it. Call [`Fields::finish`] for
/// the diagnostics, in file order.
pub struct Fields<'a> {
    file: &'a SourceFile,
    node: &'a Yaml,
    path: Option<String>,
    diags: Vec<Diagnostic>,
    is_map: bool,
}

impl<'a> Fields<'a> {
    pub fn new(file: &'a SourceFile, node: &'a Yaml, allowed: &[&str]) -> Fields<'a> {
        let mut diags = Vec::new();
        let is_map = match node.as_map() {
            Some(m) => {
                for (k, _) in m {
                    if !allowed.contains(&k.text.as_str()) {
                        diags.push(unknown_key(file, k, allowed, "key"));
                    }
                }
                true
            }
            None => {
                diags.push(wrong_type(file, node, "value", "a mapping"));
                false
            }
        };
        Fields {
            file,
            node,
            path: None,
            diags,
            is_map,
        }
    }

    /// Sets the node path shown on every diagnostic.
    pub fn path(mut self, path: impl Into<String>) -> Self {
        self.path = Some(path.into());
        self
    }

    /// The raw value under `key`, if present.
    pub fn get(&self, key: &str) -> Option<&'a Yaml> {
        self.node.get(key)
    }

    /// Adds a diagnostic of the caller's own.
    pub fn push(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// The value under `key`, reporting it missing.
    pub fn req(&mut self, key: &str) -> Option<&'a Yaml> {
        let v = self.node.get(key);
        if v.is_none() && self.is_map {
            self.diags
                .push(missing_key(self.file, self.node, key, "key"));
        }
        v
    }

    fn typed<T>(
        &mut self,
        key: &str,
        required: bool,
        expected: &str,
        conv: impl Fn(&Yaml) -> Option<T>,
    ) -> Option<T> {
        let v = if required {
            self.req(key)?
        } else {
            self.get(key)?
        };
        let r = conv(v);
        if r.is_none() {
            let what = format!("`{key}`");
            self.diags.push(wrong_type(self.file, v, &what, expected));
        }
        r
    }

    pub fn f64(&mut self, key: &str) -> Option<f64> {
        self.typed(key, true, "a number", Yaml::as_f64)
    }

    pub fn opt_f64(&mut self, key: &str) -> Option<f64> {
        self.typed(key, false, "a number", Yaml::as_f64)
    }

    pub fn i64(&mut self, key: &str) -> Option<i64> {
        self.typed(key, true, "an integer", Yaml::as_i64)
    }

    pub fn opt_i64(&mut self, key: &str) -> Option<i64> {
        self.typed(key, false, "an integer", Yaml::as_i64)
    }

    pub fn bool(&mut self, key: &str) -> Option<bool> {
        self.typed(key, true, "a boolean", Yaml::as_bool)
    }

    pub fn opt_bool(&mut self, key: &str) -> Option<bool> {
        self.typed(key, false, "a boolean", Yaml::as_bool)
    }

    pub fn str(&mut self, key: &str) -> Option<&'a str> {
        let v = self.req(key)?;
        self.check_str(key, v)
    }

    pub fn opt_str(&mut self, key: &str) -> Option<&'a str> {
        let v = self.get(key)?;
        self.check_str(key, v)
    }

    fn check_str(&mut self, key: &str, v: &'a Yaml) -> Option<&'a str> {
        let r = v.as_str();
        if r.is_none() {
            self.diags
                .push(wrong_type(self.file, v, &format!("`{key}`"), "a string"));
        }
        r
    }

    /// A required list.
    pub fn seq(&mut self, key: &str) -> Option<&'a [Yaml]> {
        let v = self.req(key)?;
        self.check_seq(key, v)
    }

    pub fn opt_seq(&mut self, key: &str) -> Option<&'a [Yaml]> {
        let v = self.get(key)?;
        self.check_seq(key, v)
    }

    fn check_seq(&mut self, key: &str, v: &'a Yaml) -> Option<&'a [Yaml]> {
        let r = v.as_seq();
        if r.is_none() {
            self.diags
                .push(wrong_type(self.file, v, &format!("`{key}`"), "a list"));
        }
        r
    }

    /// A required number within `[min, max]` (either bound optional).
    pub fn f64_in(&mut self, key: &str, min: Option<f64>, max: Option<f64>) -> Option<f64> {
        let v = self.f64(key)?;
        self.range_f64(key, v, min, max)
    }

    pub fn opt_f64_in(&mut self, key: &str, min: Option<f64>, max: Option<f64>) -> Option<f64> {
        let v = self.opt_f64(key)?;
        self.range_f64(key, v, min, max)
    }

    fn range_f64(&mut self, key: &str, v: f64, min: Option<f64>, max: Option<f64>) -> Option<f64> {
        let bad = v.is_nan() || min.is_some_and(|m| v < m) || max.is_some_and(|m| v > m);
        if bad {
            let node = self.node.get(key).unwrap_or(self.node);
            self.diags.push(out_of_range(
                self.file,
                node,
                &format!("`{key}`"),
                v,
                min,
                max,
            ));
            return None;
        }
        Some(v)
    }

    /// A required integer within `[min, max]`.
    pub fn i64_in(&mut self, key: &str, min: Option<i64>, max: Option<i64>) -> Option<i64> {
        let v = self.i64(key)?;
        self.range_i64(key, v, min, max)
    }

    pub fn opt_i64_in(&mut self, key: &str, min: Option<i64>, max: Option<i64>) -> Option<i64> {
        let v = self.opt_i64(key)?;
        self.range_i64(key, v, min, max)
    }

    fn range_i64(&mut self, key: &str, v: i64, min: Option<i64>, max: Option<i64>) -> Option<i64> {
        if min.is_some_and(|m| v < m) || max.is_some_and(|m| v > m) {
            let node = self.node.get(key).unwrap_or(self.node);
            self.diags.push(out_of_range(
                self.file,
                node,
                &format!("`{key}`"),
                v,
                min,
                max,
            ));
            return None;
        }
        Some(v)
    }

    /// A required string out of `choices`.
    pub fn choice(&mut self, key: &str, choices: &[&str]) -> Option<&'a str> {
        let v = self.str(key)?;
        self.check_choice(key, v, choices)
    }

    pub fn opt_choice(&mut self, key: &str, choices: &[&str]) -> Option<&'a str> {
        let v = self.opt_str(key)?;
        self.check_choice(key, v, choices)
    }

    fn check_choice(&mut self, key: &str, v: &'a str, choices: &[&str]) -> Option<&'a str> {
        if choices.contains(&v) {
            return Some(v);
        }
        let node = self.node.get(key).unwrap_or(self.node);
        self.diags.push(
            Diagnostic::error(format!("`{key}`: `{v}` is not one of the accepted values"))
                .at(self.file, node.span)
                .suggest(did_you_mean(v, choices.iter().copied()))
                .note(format!("expected one of: {}", quoted_list(choices))),
        );
        None
    }

    /// The diagnostics, in file order, each with the node path when set.
    pub fn finish(self) -> Vec<Diagnostic> {
        let path = self.path;
        let mut diags: Vec<Diagnostic> = self
            .diags
            .into_iter()
            .map(|d| match (&path, &d.node_path) {
                (Some(p), None) => d.node(p.clone()),
                _ => d,
            })
            .collect();
        diags.sort_by_key(|d| (d.line, d.col));
        diags
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::yaml;

    #[test]
    fn field_checks() {
        let file = SourceFile::new(
            "w.yaml",
            "a: { n: 3, x: \"s\", m: 1.5, c: blu, extra: 1 }\n",
        );
        let doc = yaml::parse(&file).unwrap();
        let mut f =
            Fields::new(&file, doc.get("a").unwrap(), &["n", "x", "m", "c", "q"]).path("root > a");
        assert_eq!(f.i64_in("n", Some(0), Some(10)), Some(3));
        assert_eq!(f.f64("x"), None);
        assert_eq!(f.i64("m"), None);
        assert_eq!(f.choice("c", &["red", "blue"]), None);
        assert_eq!(f.opt_bool("q"), None);
        assert_eq!(f.str("q"), None);
        let d = f.finish();
        let msgs: Vec<_> = d.iter().map(|d| d.message.as_str()).collect();
        assert_eq!(
            msgs,
            [
                "missing key `q`",
                "`x`: expected a number, found a string `s`",
                "`m`: expected an integer, found a number `1.5`",
                "`c`: `blu` is not one of the accepted values",
                "unknown key `extra`",
            ]
        );
        assert_eq!(d[3].help.as_deref(), Some("did you mean `blue`?"));
        assert!(d.iter().all(|d| d.node_path.as_deref() == Some("root > a")));
        assert_eq!(d[1].col, 15);
    }
}
