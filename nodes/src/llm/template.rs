//! Chat-template tokens in replies.
//!
//! A server applies the model's chat template to the messages; when the
//! template does not fit the model (a ChatML template on Gemma, say), or the
//! model ends its turn at once, the reply is made of template tokens —
//! `<|im_end|>user`, `<end_of_turn>`, `<start_of_turn>model` — instead of an
//! answer. [`strip_template_tokens`] takes such tokens (and the role word
//! right after one) off both ends of a reply, so `2|||5<end_of_turn>` still
//! parses strictly; a reply with nothing else is classified as
//! [`super::FaultKind::TemplateTokens`] in the log.

use super::log::{Fault, FaultKind};

/// Tokens of the common chat templates (Gemma, ChatML, Llama 2/3, Phi,
/// Mistral) and the generic `<|...|>` form.
const KNOWN: [&str; 12] = [
    "<start_of_turn>",
    "<end_of_turn>",
    "<bos>",
    "<eos>",
    "<s>",
    "</s>",
    "[INST]",
    "[/INST]",
    "<<SYS>>",
    "<</SYS>>",
    "<pad>",
    "<unk>",
];

/// Role names a template writes right after a turn token.
const ROLES: [&str; 5] = ["user", "assistant", "model", "system", "tool"];

/// The length of the template token at the start of `s`, if one is there.
fn token_at(s: &str) -> Option<usize> {
    if let Some(k) = KNOWN.iter().find(|k| s.starts_with(*k)) {
        return Some(k.len());
    }
    // `<|im_end|>`, `<|eot_id|>`, `<|start_header_id|>`: short, no spaces.
    let rest = s.strip_prefix("<|")?;
    let end = rest.find("|>")?;
    let name = &rest[..end];
    (!name.is_empty()
        && name.len() <= 32
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'))
    .then_some(end + 4)
}

/// A role word (and the whitespace before it) at the start of `s`.
fn role_at(s: &str) -> Option<usize> {
    let t = s.trim_start();
    let skipped = s.len() - t.len();
    ROLES.iter().find_map(|r| {
        let after = t.strip_prefix(r)?;
        let boundary = after
            .chars()
            .next()
            .is_none_or(|c| !c.is_ascii_alphanumeric());
        boundary.then_some(skipped + r.len())
    })
}

/// What is left of `raw` once the template tokens at both ends (and the
/// role words right after them) are taken off, trimmed. Tokens inside the
/// text stay (such a reply is malformed, not an answer).
pub fn strip_template_tokens(raw: &str) -> &str {
    let mut s = raw.trim();
    // Leading: tokens, each possibly followed by a role word.
    while let Some(n) = token_at(s) {
        s = &s[n..];
        if let Some(r) = role_at(s) {
            s = &s[r..];
        }
        s = s.trim_start();
    }
    // Trailing: a role word preceded by a token, or a token.
    loop {
        let before = s.len();
        let cut = s
            .char_indices()
            .rev()
            .find(|(_, c)| !c.is_ascii_alphanumeric())
            .map(|(i, c)| i + c.len_utf8());
        if let Some(i) = cut {
            let (head, word) = s.split_at(i);
            let head_t = head.trim_end();
            if ROLES.contains(&word) && ends_with_token(head_t) {
                s = head_t;
            }
        }
        if let Some(n) = token_len_at_end(s) {
            s = s[..s.len() - n].trim_end();
        }
        if s.len() == before {
            break;
        }
    }
    s
}

fn ends_with_token(s: &str) -> bool {
    token_len_at_end(s).is_some()
}

fn token_len_at_end(s: &str) -> Option<usize> {
    if let Some(k) = KNOWN.iter().find(|k| s.ends_with(*k)) {
        return Some(k.len());
    }
    let head = s.strip_suffix("|>")?;
    let start = head.rfind("<|")?;
    let candidate = &s[start..];
    (token_at(candidate) == Some(candidate.len())).then_some(candidate.len())
}

/// The reply is not empty and is nothing but template tokens and role words.
pub fn template_only(raw: &str) -> bool {
    !raw.trim().is_empty() && strip_template_tokens(raw).is_empty()
}

/// The reply with template tokens off its ends, or the
/// [`FaultKind::TemplateTokens`] fault when it holds nothing else (what
/// decisions and orders both check first).
pub(crate) fn strip_reply(raw: &str) -> Result<&str, Fault> {
    if template_only(raw) {
        return Err(Fault::new(
            FaultKind::TemplateTokens,
            format!(
                "only chat-template tokens: {:?}",
                raw.trim().chars().take(64).collect::<String>()
            ),
        ));
    }
    Ok(strip_template_tokens(raw))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replies_of_template_tokens_only() {
        for r in [
            "<|im_end|>",
            "<|im_end|>user",
            "<|im_end|>\n<|im_start|>user\n",
            "<end_of_turn>",
            "<start_of_turn>user",
            "<end_of_turn>\n<start_of_turn>model\n<end_of_turn>",
            "</s>",
            "<|eot_id|><|start_header_id|>assistant<|end_header_id|>",
        ] {
            assert!(template_only(r), "{r:?}");
        }
        for r in [
            "",
            "   ",
            "2|||5",
            "user",
            "<b>bold</b>",
            "hello <|im_end|> world",
        ] {
            assert!(!template_only(r), "{r:?}");
        }
    }

    #[test]
    fn tokens_at_the_ends_come_off_the_answer() {
        assert_eq!(strip_template_tokens("2|||5<end_of_turn>"), "2|||5");
        assert_eq!(
            strip_template_tokens("<start_of_turn>model\n2|||5"),
            "2|||5"
        );
        assert_eq!(strip_template_tokens("1|||3<|im_end|>user"), "1|||3");
        assert_eq!(strip_template_tokens(" 2|||5 "), "2|||5");
        // Inside: left alone.
        assert_eq!(strip_template_tokens("2<|im_end|>|||5"), "2<|im_end|>|||5");
        // A role word without a token before it is text.
        assert_eq!(strip_template_tokens("2|||5 user"), "2|||5 user");
        // Multi-byte text is cut on char boundaries.
        assert_eq!(strip_template_tokens("１|||２"), "１|||２");
        assert_eq!(strip_template_tokens("é<end_of_turn>"), "é");
    }
}
