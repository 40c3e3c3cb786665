//! Reading a scenario file into a [`Scenario`], every problem a located
//! diagnostic.

use super::*;

pub(super) fn yaml_value(file: &SourceFile, y: &Yaml, what: &str) -> Result<Value, Diagnostic> {
    if y.as_scalar().is_none() {
        return Err(canopy_diag::wrong_type(
            file,
            y,
            what,
            "a scalar (bool, number or string)",
        ));
    }
    // A tree file's literal rules: quoted is a string, else bool, number,
    // string; null is no value.
    crate::loader::scalar_value(y).ok_or_else(|| canopy_diag::wrong_type(file, y, what, "a value"))
}

pub(super) fn yaml_json(y: &Yaml) -> serde_json::Value {
    use canopy_diag::YamlKind;
    match &y.kind {
        YamlKind::Map(m) => serde_json::Value::Object(
            m.iter()
                .map(|(k, v)| (k.text.clone(), yaml_json(v)))
                .collect(),
        ),
        YamlKind::Seq(s) => serde_json::Value::Array(s.iter().map(yaml_json).collect()),
        YamlKind::Scalar(s) => {
            if s.quoted {
                serde_json::Value::String(s.raw.clone())
            } else if s.is_null() {
                serde_json::Value::Null
            } else if let Some(b) = s.as_bool() {
                serde_json::Value::Bool(b)
            } else if let Some(i) = s.as_i64() {
                serde_json::Value::from(i)
            } else if let Some(f) = s.as_f64().and_then(serde_json::Number::from_f64) {
                serde_json::Value::Number(f)
            } else {
                serde_json::Value::String(s.raw.clone())
            }
        }
    }
}

pub(super) fn status_word(
    file: &SourceFile,
    y: &Yaml,
    what: &str,
    words: &[&str],
) -> Result<&'static str, Diagnostic> {
    let Some(s) = y.as_str() else {
        return Err(canopy_diag::wrong_type(file, y, what, "a status word"));
    };
    let lower = s.to_ascii_lowercase();
    FINAL_WORDS
        .iter()
        .copied()
        .find(|w| *w == lower && words.contains(w))
        .ok_or_else(|| {
            Diagnostic::error(format!("{what}: `{s}` is not a status"))
                .at(file, y.span)
                .suggest(did_you_mean(s, words.iter().copied()))
                .note(format!("expected one of: {}", quoted_list(words)))
        })
}

pub(super) fn to_status(w: &str) -> Status {
    match w {
        "success" => Status::Success,
        "failure" => Status::Failure,
        _ => Status::Running,
    }
}

pub(super) fn spanned_str(
    file: &SourceFile,
    y: &Yaml,
    what: &str,
    diags: &mut Vec<Diagnostic>,
) -> Option<Spanned<String>> {
    match y.as_str() {
        Some(s) => Some(Spanned {
            value: s.to_string(),
            span: y.span,
        }),
        None => {
            diags.push(canopy_diag::wrong_type(file, y, what, "a string"));
            None
        }
    }
}

pub(super) fn str_list(
    file: &SourceFile,
    f: &mut Fields<'_>,
    key: &str,
    diags: &mut Vec<Diagnostic>,
) -> Vec<Spanned<String>> {
    f.opt_seq(key)
        .unwrap_or_default()
        .iter()
        .filter_map(|y| spanned_str(file, y, &format!("`{key}` entry"), diags))
        .collect()
}

/// Mapping entries as `(key, value)` pairs, reporting a non-mapping.
pub(super) fn map_entries<'a>(
    file: &SourceFile,
    y: Option<&'a Yaml>,
    what: &str,
    diags: &mut Vec<Diagnostic>,
) -> &'a [(canopy_diag::Key, Yaml)] {
    match y {
        None => &[],
        Some(y) if y.is_null() => &[],
        Some(y) => match y.as_map() {
            Some(m) => m,
            None => {
                diags.push(canopy_diag::wrong_type(file, y, what, "a mapping"));
                &[]
            }
        },
    }
}

impl Scenario {
    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, Vec<Diagnostic>> {
        let file = SourceFile::read(path)
            .map_err(|e| vec![Diagnostic::error(e.to_string()).in_file(path)])?;
        Scenario::parse(file)
    }

    /// Parses scenario text; every problem is a located diagnostic.
    pub fn parse(file: Arc<SourceFile>) -> Result<Scenario, Vec<Diagnostic>> {
        let doc = canopy_diag::yaml::parse(&file).map_err(|d| vec![d])?;
        let mut diags = Vec::new();
        let mut f = Fields::new(&file, &doc, TOP_LEVEL_KEYS).path("scenario");
        let tree = f
            .get("tree")
            .and_then(|y| spanned_str(&file, y, "`tree`", &mut diags));
        let rate_hz = f
            // A tick period above 100 s is no control rate; 1e-300 Hz made
            // the embedder step its simulator ~1e302 times per tick.
            .opt_f64_in("rate_hz", Some(MIN_RATE_HZ), Some(10_000.0))
            .unwrap_or(20.0);
        let max_ticks = f.opt_i64_in("max_ticks", Some(1), None).map(|v| v as u64);
        let max_time = f.opt_f64_in("max_time", Some(0.0), Some(1e9));
        let seed = f.opt_i64_in("seed", Some(0), None).unwrap_or(0) as u64;
        let blackboard = map_entries(&file, f.get("blackboard"), "`blackboard`", &mut diags)
            .iter()
            .filter_map(|(k, v)| {
                let what = format!("blackboard entry `{}`", k.text);
                match yaml_value(&file, v, &what) {
                    Ok(val) => Some((
                        Spanned {
                            value: k.text.clone(),
                            span: k.span,
                        },
                        val,
                    )),
                    Err(d) => {
                        diags.push(d);
                        None
                    }
                }
            })
            .collect();
        let substitute = f
            .opt_seq("substitute")
            .unwrap_or_default()
            .iter()
            .enumerate()
            .filter_map(|(i, y)| parse_substitution(&file, y, i, &mut diags))
            .collect();
        let expect = match f.get("expect") {
            Some(y) => parse_expect(&file, y, &mut diags),
            None => Expectations::default(),
        };
        diags.extend(f.finish());
        if !diags.is_empty() {
            canopy_diag::sort_dedup(&mut diags);
            return Err(diags);
        }
        Ok(Scenario {
            source: file,
            tree,
            rate_hz,
            max_ticks,
            max_time,
            seed,
            blackboard,
            substitute,
            expect,
        })
    }

    /// The file the scenario was read from.
    pub fn path(&self) -> &Path {
        &self.source.path
    }

    /// Ticks the run may take: the smaller of `max_ticks` and the ticks
    /// that fit in `max_time` (ticks at 0, 1/rate, ... up to max_time).
    pub fn tick_limit(&self) -> u64 {
        let by_time = self
            .max_time
            .map(|t| (t * self.rate_hz + 1e-9).floor() as u64 + 1);
        match (self.max_ticks, by_time) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => DEFAULT_MAX_TICKS,
        }
    }

    pub(super) fn diag(&self, span: Span, msg: impl Into<String>) -> Diagnostic {
        Diagnostic::error(msg).at(&self.source, span)
    }
}

pub(super) fn parse_substitution(
    file: &SourceFile,
    y: &Yaml,
    index: usize,
    diags: &mut Vec<Diagnostic>,
) -> Option<Substitution> {
    let here = format!("scenario > substitute[{index}]");
    let mut f = Fields::new(file, y, SUBSTITUTE_KEYS).path(here.clone());
    let m = f.req("match");
    let matcher = m.and_then(|m| {
        let mut mf = Fields::new(file, m, MATCH_KEYS).path(format!("{here} > match"));
        let path = mf.opt_str("path");
        let leaf = mf.opt_str("leaf");
        let r = match (path, leaf) {
            (Some(p), None) => Some(Matcher::Path(normalize_path(p))),
            (None, Some(l)) => Some(Matcher::Leaf(l.to_string())),
            (Some(_), Some(_)) => {
                mf.push(
                    Diagnostic::error("`match` takes either `path` or `leaf`, not both")
                        .at(file, m.span),
                );
                None
            }
            (None, None) if m.as_map().is_some() => {
                mf.push(
                    Diagnostic::error("`match` needs `path: <node path>` or `leaf: <leaf type>`")
                        .at(file, m.span),
                );
                None
            }
            (None, None) => None,
        };
        diags.extend(mf.finish());
        r
    });
    let script = match (f.get("script"), f.get("running_for")) {
        (Some(s), None) => {
            if f.get("then").is_some() {
                let then = f.get("then").map(|t| t.span).unwrap_or(y.span);
                f.push(
                    Diagnostic::error("`then` goes with `running_for`, not with `script`")
                        .at(file, then),
                );
            }
            match s.as_seq() {
                Some(items) if !items.is_empty() => {
                    let mut tape = Vec::with_capacity(items.len());
                    for it in items {
                        match status_word(file, it, "`script` entry", STATUS_WORDS) {
                            Ok(w) => tape.push(to_status(w)),
                            Err(d) => f.push(d),
                        }
                    }
                    (tape.len() == items.len()).then_some(Script::Tape(tape))
                }
                Some(_) => {
                    f.push(
                        Diagnostic::error("`script` needs at least one status").at(file, s.span),
                    );
                    None
                }
                None => {
                    f.push(canopy_diag::wrong_type(
                        file,
                        s,
                        "`script`",
                        "a list of statuses",
                    ));
                    None
                }
            }
        }
        (None, Some(_)) => {
            let ticks = f.opt_i64_in("running_for", Some(0), Some(u32::MAX as i64));
            let then = match f.get("then") {
                None => Some(Status::Success),
                Some(t) => match status_word(file, t, "`then`", &["success", "failure"]) {
                    Ok(w) => Some(to_status(w)),
                    Err(d) => {
                        f.push(d);
                        None
                    }
                },
            };
            match (ticks, then) {
                (Some(t), Some(then)) => Some(Script::RunningFor {
                    ticks: t as u32,
                    then,
                }),
                _ => None,
            }
        }
        (Some(s), Some(_)) => {
            f.push(
                Diagnostic::error("give either `script` or `running_for`, not both")
                    .at(file, s.span),
            );
            None
        }
        (None, None) => {
            f.push(
                Diagnostic::error(
                    "a substitution needs `script: [statuses...]` or `running_for: N`",
                )
                .at(file, y.head_span()),
            );
            None
        }
    };
    let mut writes = Vec::new();
    for (k, v) in map_entries(file, f.get("writes"), "`writes`", diags) {
        match yaml_value(file, v, &format!("`writes` entry `{}`", k.text)) {
            Ok(val) => writes.push((
                Spanned {
                    value: k.text.clone(),
                    span: k.span,
                },
                val,
            )),
            Err(d) => diags.push(d),
        }
    }
    diags.extend(f.finish());
    Some(Substitution {
        matcher: matcher?,
        match_span: m?.span,
        script: script?,
        writes,
    })
}

pub(super) fn parse_expect(
    file: &SourceFile,
    y: &Yaml,
    diags: &mut Vec<Diagnostic>,
) -> Expectations {
    let mut f = Fields::new(file, y, EXPECT_KEYS).path("scenario > expect");
    let status =
        f.get("status")
            .and_then(|s| match status_word(file, s, "`status`", FINAL_WORDS) {
                Ok(w) => Some(Spanned {
                    value: match w {
                        "success" => FinalStatus::Success,
                        "failure" => FinalStatus::Failure,
                        "running" => FinalStatus::Running,
                        _ => FinalStatus::Error,
                    },
                    span: s.span,
                }),
                Err(d) => {
                    diags.push(d);
                    None
                }
            });
    let reached = str_list(file, &mut f, "reached", diags);
    let not_reached = str_list(file, &mut f, "not_reached", diags);
    let halted = str_list(file, &mut f, "halted", diags);
    let not_halted = str_list(file, &mut f, "not_halted", diags);
    let mut ticks_limit = |key: &str| {
        let span = f.get(key).map(|y| y.span)?;
        f.opt_i64_in(key, Some(0), None).map(|v| Spanned {
            value: v as u64,
            span,
        })
    };
    let ticks_at_most = ticks_limit("ticks_at_most");
    let ticks_at_least = ticks_limit("ticks_at_least");
    let blackboard = map_entries(file, f.get("blackboard"), "`blackboard`", diags)
        .iter()
        .map(|(k, v)| {
            (
                Spanned {
                    value: k.text.clone(),
                    span: k.span,
                },
                yaml_json(v),
            )
        })
        .collect();
    diags.extend(f.finish());
    Expectations {
        status,
        reached,
        not_reached,
        halted,
        not_halted,
        ticks_at_most,
        ticks_at_least,
        blackboard,
    }
}
