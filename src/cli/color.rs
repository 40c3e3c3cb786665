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
