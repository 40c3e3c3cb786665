//! Colour for people at a terminal only: diagnostics are painted here and
//! printed through `anstream`, which drops the colour when stderr is not a
//! terminal, when `NO_COLOR` is set, or `TERM=dumb` (and forces it with
//! `CLICOLOR_FORCE`).

use anstyle::{AnsiColor, Style};

fn styled(s: Style, text: &str) -> String {
    format!("{}{text}{}", s.render(), s.render_reset())
}

/// Paints rendered diagnostics: severities, locations, carets, help.
pub fn paint(text: &str) -> String {
    let bold = Style::new().bold();
    let red = Style::new().fg_color(Some(AnsiColor::Red.into())).bold();
    let yellow = Style::new().fg_color(Some(AnsiColor::Yellow.into())).bold();
    let blue = Style::new().fg_color(Some(AnsiColor::Blue.into())).bold();
    let green = Style::new().fg_color(Some(AnsiColor::Green.into()));
    let mut out = String::with_capacity(text.len() + 64);
    for line in text.split_inclusive('\n') {
        let (body, nl) = match line.strip_suffix('\n') {
            Some(b) => (b, "\n"),
            None => (line, ""),
        };
        let painted = if let Some(rest) = body.strip_prefix("error:") {
            format!("{}{}", styled(red, "error:"), styled(bold, rest))
        } else if let Some(rest) = body.strip_prefix("warning:") {
            format!("{}{}", styled(yellow, "warning:"), styled(bold, rest))
        } else if let Some(i) = body.find("--> ").filter(|&i| body[..i].trim().is_empty()) {
            format!("{}{}", styled(blue, &body[..i + 3]), &body[i + 3..])
        } else if let Some((gutter, rest)) = body
            .split_once(" | ")
            .filter(|(g, _)| g.trim().chars().all(|c| c.is_ascii_digit()))
        {
            let rest_painted = if rest.trim_start().starts_with('^') {
                styled(red, rest)
            } else {
                rest.to_string()
            };
            format!("{}{rest_painted}", styled(blue, &format!("{gutter} | ")))
        } else if let Some(i) = body.find("= help:") {
            format!("{}{}", &body[..i], styled(green, &body[i..]))
        } else {
            body.to_string()
        };
        out.push_str(&painted);
        out.push_str(nl);
    }
    out
}

/// Prints diagnostics (or any error text) on stderr, coloured on a terminal.
pub fn eprint_diags(text: &str) {
    anstream::eprint!("{}", paint(text));
}

/// The style of a status word in human output: upper case (this tick,
/// the run's verdict) bold, lower case (an earlier tick) plain.
fn status_style(word: &str) -> Option<Style> {
    let colour = match word.to_ascii_lowercase().as_str() {
        "success" | "succeeded" | "identical" => AnsiColor::Green,
        "failure" | "failed" | "differs" => AnsiColor::Red,
        "running" => AnsiColor::Yellow,
        "halted" | "interrupted" => AnsiColor::Magenta,
        _ => return None,
    };
    let s = Style::new().fg_color(Some(colour.into()));
    Some(if word.chars().all(|c| c.is_ascii_uppercase()) {
        s.bold()
    } else {
        s
    })
}

/// Paints the status words of human output (trace tools, the run
/// summary) and each `because: ...` reason; printed through `anstream`,
/// which drops the colour off a terminal or with `NO_COLOR`.
pub fn statuses(text: &str) -> String {
    let reason = Style::new().fg_color(Some(AnsiColor::Red.into()));
    let mut out = String::with_capacity(text.len() + text.len() / 4);
    for line in text.split_inclusive('\n') {
        let (body, because) = match line.find("because: ") {
            Some(i) => line.split_at(i),
            None => (line, ""),
        };
        let mut word = String::new();
        let flush = |word: &mut String, out: &mut String| {
            match status_style(word) {
                Some(s) => out.push_str(&styled(s, word)),
                None => out.push_str(word),
            }
            word.clear();
        };
        for c in body.chars() {
            if c.is_ascii_alphanumeric() || c == '_' {
                word.push(c);
            } else {
                flush(&mut word, &mut out);
                out.push(c);
            }
        }
        flush(&mut word, &mut out);
        if !because.is_empty() {
            let (text, nl) = match because.strip_suffix('\n') {
                Some(t) => (t, "\n"),
                None => (because, ""),
            };
            out.push_str(&styled(reason, text));
            out.push_str(nl);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::statuses;

    #[test]
    fn paints_whole_status_words_only() {
        let s = statuses("  approach  FAILURE  because: tag lost\n  success_rate success\n");
        assert!(s.contains("\u{1b}[1m\u{1b}[31mFAILURE") || s.contains("FAILURE\u{1b}[0m"));
        assert!(s.contains("success_rate "), "{s:?}");
        assert!(s.contains("because: tag lost\u{1b}[0m\n"), "{s:?}");
        assert_eq!(
            anstream::adapter::strip_str(&s).to_string(),
            "  approach  FAILURE  because: tag lost\n  success_rate success\n"
        );
    }
}
