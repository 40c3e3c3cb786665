//! Writing a world spec back as YAML, points in flow style.

use super::file::WorldFile;

/// Serialises a world spec as YAML. Serialising plain data cannot fail;
/// an error would be a bug in the types, reported in the text.
pub fn to_yaml(spec: &WorldFile) -> String {
    match serde_yaml::to_string(spec) {
        Ok(s) => compact_points(&s),
        Err(e) => format!("# cannot serialise world: {e}\n"),
    }
}

/// Rewrites serde_yaml's block sequences of two or three plain numbers
/// (`pos:\n  - 1.0\n  - 2.0`) as flow sequences (`pos: [1.0, 2.0]`), the
/// way people write points.
fn compact_points(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if line.trim_end().ends_with(':') && !line.trim_start().starts_with('#') {
            let indent = line.len() - line.trim_start().len();
            // serde_yaml indents a nested sequence at the key's level, or
            // two deeper when the key itself follows a `- `.
            let mut items = Vec::new();
            let mut j = i + 1;
            let mut item_indent = None;
            while j < lines.len() {
                let l = lines[j];
                let ind = l.len() - l.trim_start().len();
                let Some(v) = l.trim_start().strip_prefix("- ") else {
                    break;
                };
                if ind < indent || item_indent.is_some_and(|k| k != ind) {
                    break;
                }
                if v.parse::<f64>().is_err() {
                    items.clear();
                    break;
                }
                item_indent = Some(ind);
                items.push(v.trim());
                j += 1;
            }
            let next_is_item = lines.get(j).is_some_and(|l| {
                let ind = l.len() - l.trim_start().len();
                Some(ind) == item_indent && l.trim_start().starts_with("- ")
            });
            if (2..=3).contains(&items.len()) && !next_is_item {
                out.push_str(line.trim_end());
                out.push_str(" [");
                out.push_str(&items.join(", "));
                out.push_str("]\n");
                i = j;
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
        i += 1;
    }
    out
}
