//! Loading: YAML text to a validated world, every problem a located
//! diagnostic (or, for specs built in code, a [`SpecError`]).

use super::file::WorldFile;
use super::model::World;
use canopy_diag::{did_you_mean, Diagnostic, SourceFile, Span, Yaml};
use std::path::Path;

/// Loads and validates a world file. Every problem found is returned as a
/// located diagnostic (`file:line:col`, node path, did-you-mean).
pub fn load_file(path: impl AsRef<Path>) -> Result<World, Vec<Diagnostic>> {
    let path = path.as_ref();
    let file =
        SourceFile::read(path).map_err(|e| vec![Diagnostic::error(e.to_string()).in_file(path)])?;
    load_source(&file)
}

/// Validates a world file without keeping the world (`canopy check`).
pub fn check_file(path: impl AsRef<Path>) -> Result<(), Vec<Diagnostic>> {
    load_file(path).map(|_| ())
}

/// Loads a world from text; `name` is the path shown in diagnostics.
pub fn load_str(name: &str, text: &str) -> Result<World, Vec<Diagnostic>> {
    let file = SourceFile::new(name, text);
    load_source(&file)
}

/// Loads a world from a source file.
pub fn load_source(file: &SourceFile) -> Result<World, Vec<Diagnostic>> {
    let doc = canopy_diag::yaml::parse(file).map_err(|d| vec![d])?;
    let spec: WorldFile = match serde_yaml::from_str(&file.text) {
        Ok(s) => s,
        Err(e) => return Err(vec![serde_diagnostic(file, &doc, &e)]),
    };
    match crate::validate::build(spec) {
        Ok(w) => Ok(w),
        Err(issues) => {
            let mut diags: Vec<Diagnostic> = issues
                .into_iter()
                .map(|i| i.into_diagnostic(file, &doc))
                .collect();
            canopy_diag::sort_dedup(&mut diags);
            canopy_diag::cap_per_file(&mut diags);
            Err(diags)
        }
    }
}

/// One problem of a spec built in code: the node path (`stores[3].entrance`)
/// and the message. Shown as `path: message`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct SpecProblem {
    pub path: String,
    pub message: String,
}

/// Every problem [`from_spec`] found, in the order the validator checks
/// the sections. Shown as the problems joined by `; `.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", join(.problems))]
pub struct SpecError {
    pub problems: Vec<SpecProblem>,
}

fn join(problems: &[SpecProblem]) -> String {
    let texts: Vec<String> = problems.iter().map(ToString::to_string).collect();
    texts.join("; ")
}

impl SpecError {
    /// Each problem as `path: message`, one per line of a CLI's output.
    pub fn messages(&self) -> Vec<String> {
        self.problems.iter().map(ToString::to_string).collect()
    }
}

/// Builds a world straight from a spec (the generator), every problem
/// with its node path.
pub fn from_spec(spec: WorldFile) -> Result<World, SpecError> {
    crate::validate::build(spec).map_err(|is| SpecError {
        problems: is
            .into_iter()
            .map(|i| SpecProblem {
                path: i.path_text(),
                message: i.message,
            })
            .collect(),
    })
}

/// Turns a serde_yaml error into a diagnostic: the path becomes the node
/// path, `unknown field`/`unknown variant` get a did-you-mean.
fn serde_diagnostic(file: &SourceFile, doc: &Yaml, e: &serde_yaml::Error) -> Diagnostic {
    let mut msg = e.to_string();
    if let Some(i) = msg.find(" at line ") {
        msg.truncate(i);
    }
    // serde_yaml prefixes the path: `stores[0].entrance: invalid type ...`.
    let mut node = None;
    if let Some((p, rest)) = msg.split_once(": ") {
        if !p.is_empty() && !p.contains(' ') && !p.contains('`') {
            node = Some(p.to_string());
            msg = rest.to_string();
        }
    }
    // Rust type names mean little to someone editing a world file.
    for (rust, plain) in [
        ("expected f64", "expected a number"),
        ("expected u32", "expected a whole number >= 0"),
        ("expected u64", "expected a whole number >= 0"),
        ("expected a string", "expected a name (a string)"),
    ] {
        if msg.ends_with(rust) {
            msg = format!("{}{plain}", &msg[..msg.len() - rust.len()]);
        }
    }
    let mut d = Diagnostic::error(msg.clone());
    let offset = e.location().map(|l| l.index()).unwrap_or(0);
    let mut span = Span::point(offset.min(file.text.len()));
    // Unknown keys: point at the key itself and suggest the closest one.
    if let Some(field) = between(&msg, "unknown field `", "`") {
        let expected = expected_list(&msg);
        d = d.suggest(did_you_mean(&field, expected.iter().map(String::as_str)));
        if let Some(s) = find_key_span(doc, node.as_deref(), &field) {
            span = s;
        }
    } else if let Some(var) = between(&msg, "unknown variant `", "`") {
        let expected = expected_list(&msg);
        d = d.suggest(did_you_mean(&var, expected.iter().map(String::as_str)));
    } else if let Some(field) = between(&msg, "missing field `", "`") {
        let target = match node.as_deref() {
            Some(p) => find_node(doc, p),
            None => Some(doc),
        };
        if let Some(s) = target {
            span = s.head_span();
        }
        let example = match field.as_str() {
            "start" => Some("start: { pos: [x, y], heading: N }"),
            "arena" | "pickup" => Some("{ min: [x, y], max: [x, y] }"),
            "name" => Some("name: my_world"),
            _ => None,
        };
        if let Some(e) = example {
            d = d.help(format!("add `{field}`, e.g. `{e}`"));
        }
    }
    d = d.at(file, span);
    if let Some(n) = node {
        d = d.node(n);
    }
    d
}

fn between(s: &str, a: &str, b: &str) -> Option<String> {
    let i = s.find(a)? + a.len();
    let j = s[i..].find(b)? + i;
    Some(s[i..j].to_string())
}

/// The names in "expected one of `a`, `b`" or "expected `a`".
fn expected_list(msg: &str) -> Vec<String> {
    let Some(i) = msg.find("expected") else {
        return Vec::new();
    };
    msg[i..]
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// Resolves a serde-style path (`stores[0].shelf`) to a node.
pub(crate) fn find_node<'a>(doc: &'a Yaml, path: &str) -> Option<&'a Yaml> {
    let mut cur = doc;
    for part in path.split('.') {
        let (key, idxs) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            cur = cur.get(key)?;
        }
        for idx in idxs.split('[').filter(|s| !s.is_empty()) {
            let n: usize = idx.trim_end_matches(']').parse().ok()?;
            cur = cur.as_seq()?.get(n)?;
        }
    }
    Some(cur)
}

fn find_key_span(doc: &Yaml, node: Option<&str>, key: &str) -> Option<Span> {
    let map = match node {
        Some(p) => find_node(doc, p)?,
        None => doc,
    };
    map.entry(key).map(|(k, _)| k.span)
}
