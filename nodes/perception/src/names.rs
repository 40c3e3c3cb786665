//! Class names: ultralytics' `names` metadata (the text of a Python dict,
//! `{0: 'person', 1: 'bicycle'}`), a labels file (one name a line, or the
//! same dict text), and their mapping onto canopy's [`DetClass`]es.

use canopy_port::DetClass;

/// Parses ultralytics' `names` text: a Python dict of int keys to quoted
/// strings (single or double quotes, backslash escapes, any spacing, an
/// optional trailing comma) or a Python list of strings. Keys must be
/// 0..n-1, each once.
pub fn parse_names(text: &str) -> Result<Vec<String>, String> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    p.ws();
    let list = match p.peek() {
        Some(b'{') => false,
        Some(b'[') => true,
        _ => return Err("expected a `{0: 'name', ...}` dict or a `['name', ...]` list".into()),
    };
    p.i += 1;
    let close = if list { b']' } else { b'}' };
    let mut pairs: Vec<(usize, String)> = Vec::new();
    loop {
        p.ws();
        if p.peek() == Some(close) {
            p.i += 1;
            break;
        }
        let key = if list {
            pairs.len()
        } else {
            let k = p.int()?;
            p.ws();
            if p.peek() != Some(b':') {
                return Err(format!("expected `:` after key {k} at byte {}", p.i));
            }
            p.i += 1;
            p.ws();
            k
        };
        let v = p.string()?;
        pairs.push((key, v));
        p.ws();
        match p.peek() {
            Some(b',') => p.i += 1,
            Some(c) if c == close => {}
            _ => {
                return Err(format!(
                    "expected `,` or `{}` at byte {}",
                    close as char, p.i
                ))
            }
        }
    }
    p.ws();
    if p.i != p.s.len() {
        return Err(format!("unexpected text after the names at byte {}", p.i));
    }
    if pairs.is_empty() {
        return Err("no class names".into());
    }
    let n = pairs.len();
    let mut out = vec![None; n];
    for (k, v) in pairs {
        if k >= n {
            return Err(format!("class index {k} out of range for {n} names"));
        }
        if out[k].is_some() {
            return Err(format!("class index {k} given twice"));
        }
        out[k] = Some(v);
    }
    Ok(out.into_iter().map(|v| v.unwrap_or_default()).collect())
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }
    fn ws(&mut self) {
        while self.peek().is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }
    fn int(&mut self) -> Result<usize, String> {
        let start = self.i;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.i += 1;
        }
        std::str::from_utf8(&self.s[start..self.i])
            .ok()
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| format!("expected a class index at byte {start}"))
    }
    fn string(&mut self) -> Result<String, String> {
        let q = match self.peek() {
            Some(q @ (b'\'' | b'"')) => q,
            _ => return Err(format!("expected a quoted name at byte {}", self.i)),
        };
        let start = self.i;
        self.i += 1;
        let mut out = Vec::new();
        loop {
            match self.peek() {
                None => return Err(format!("unterminated name starting at byte {start}")),
                Some(b'\\') => {
                    let c = self.s.get(self.i + 1).copied();
                    match c {
                        Some(b'n') => out.push(b'\n'),
                        Some(b't') => out.push(b'\t'),
                        Some(c) => out.push(c),
                        None => return Err(format!("unterminated name starting at byte {start}")),
                    }
                    self.i += 2;
                }
                Some(c) if c == q => {
                    self.i += 1;
                    break;
                }
                Some(c) => {
                    out.push(c);
                    self.i += 1;
                }
            }
        }
        String::from_utf8(out).map_err(|_| format!("name at byte {start} is not UTF-8"))
    }
}

/// Reads a labels file: one name a line (blank lines and `#` comments
/// skipped), or ultralytics' dict/list text.
pub fn parse_labels(text: &str) -> Result<Vec<String>, String> {
    let t = text.trim_start();
    if t.starts_with('{') || t.starts_with('[') {
        return parse_names(text);
    }
    let names: Vec<String> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(str::to_string)
        .collect();
    if names.is_empty() {
        return Err("no class names".into());
    }
    Ok(names)
}

/// canopy's class for a model's class name: the label itself, or the
/// paper's spelling (Table I: `Direction-Left`, `Pickup point`,
/// `Convenience store`, ...), case, spaces and hyphens ignored.
pub fn class_of(name: &str) -> Option<DetClass> {
    let norm: String = name
        .trim()
        .chars()
        .map(|c| {
            if c == ' ' || c == '-' {
                '_'
            } else {
                c.to_ascii_lowercase()
            }
        })
        .collect();
    let norm = norm.strip_prefix("direction_").unwrap_or(&norm);
    if let Some(c) = DetClass::from_label(norm) {
        return Some(c);
    }
    match norm {
        "pickup_point" => Some(DetClass::Pickup),
        "april_tag" => Some(DetClass::Apriltag),
        _ => None,
    }
}

/// The classes the shipped trees need from a detector: arrows, POI icons
/// and graspable items (AprilTags come from the tag detector).
pub fn required_classes() -> Vec<DetClass> {
    DetClass::ALL
        .iter()
        .copied()
        .filter(|c| c.is_direction() || c.is_poi() || c.is_item())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ultralytics_dict_text() {
        let n = parse_names("{0: 'person', 1: \"bi'cycle\", 2: 'it\\'s',}").unwrap();
        assert_eq!(n, vec!["person", "bi'cycle", "it's"]);
        // Keys out of order are placed by index.
        assert_eq!(parse_names("{1: 'b', 0: 'a'}").unwrap(), vec!["a", "b"]);
        assert_eq!(parse_names("['a', 'b']").unwrap(), vec!["a", "b"]);
    }

    #[test]
    fn bad_names_are_errors() {
        for bad in [
            "",
            "{0: 'a', 0: 'b'}",
            "{0: 'a', 2: 'b'}",
            "{0: a}",
            "{0: 'a'",
            "{}",
            "{0: 'a'} x",
        ] {
            assert!(parse_names(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn paper_spellings_map() {
        assert_eq!(class_of("Direction-Left"), Some(DetClass::Left));
        assert_eq!(class_of("Pickup point"), Some(DetClass::Pickup));
        assert_eq!(
            class_of("Convenience store"),
            Some(DetClass::ConvenienceStore)
        );
        assert_eq!(class_of("hot_coffee"), Some(DetClass::HotCoffee));
        assert_eq!(class_of("Negative"), None);
        assert_eq!(class_of("Cup"), None);
    }

    #[test]
    fn labels_file_lines() {
        let n = parse_labels("# classes\nleft\n\nright\n").unwrap();
        assert_eq!(n, vec!["left", "right"]);
    }
}
