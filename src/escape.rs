//! Quoting input wherever it is printed (error messages, summaries, log lines): control characters
//! (an ESC sequence, a carriage return, a bell, NUL) and the invisible characters that reorder or
//! hide text (bidirectional overrides such as U+202E, zero-width marks) are written as escapes, so
//! that a hostile file cannot drive the terminal that shows it or make it read as something else.

/// Whether `c` is written as an escape: a control character, or a format character that changes
/// how the text around it is shown (bidirectional embeddings, overrides and isolates, directional
/// marks, zero-width characters, line and paragraph separators, the byte-order mark).
fn needs_escape(c: char) -> bool {
    c.is_control()
        || matches!(
            c,
            '\u{061c}'
                | '\u{200b}'..='\u{200f}'
                | '\u{2028}'..='\u{202e}'
                | '\u{2060}'..='\u{2069}'
                | '\u{feff}'
        )
}

/// `text` with every control or text-reordering character written as an escape (`\n`, `\r`,
/// `\t`, `\u{1b}`, `\u{202e}`, ...); everything else, including non-ASCII letters, as it is.
pub fn escape_control(text: &str) -> String {
    escape_except(text, None)
}

/// [`escape_control`] for text of several lines: its line breaks (`\n`) stay as they are.
pub fn escape_lines(text: &str) -> String {
    escape_except(text, Some('\n'))
}

fn escape_except(text: &str, keep: Option<char>) -> String {
    let escaped = |c: char| needs_escape(c) && Some(c) != keep;
    if !text.chars().any(escaped) {
        return text.to_string();
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if escaped(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// At most `max_chars` characters of `text` (an ellipsis marks a cut), escaped by [`escape_control`].
pub fn quote_input(text: &str, max_chars: usize) -> String {
    let mut cut: String = text.chars().take(max_chars).collect();
    if text.chars().nth(max_chars).is_some() {
        cut.push('…');
    }
    escape_control(&cut)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_become_escapes() {
        assert_eq!(escape_control("a\u{1b}[2Jb"), "a\\u{1b}[2Jb");
        assert_eq!(escape_control("x\r\ny\u{7}"), "x\\r\\ny\\u{7}");
        assert_eq!(escape_control("Zürich 47°"), "Zürich 47°");
        assert_eq!(escape_control("\u{9b}31m"), "\\u{9b}31m");
        assert_eq!(escape_control("a\0b"), "a\\u{0}b");
    }

    #[test]
    fn reordering_and_invisible_characters_become_escapes() {
        assert_eq!(escape_control("x\u{202e}gpj.exe"), "x\\u{202e}gpj.exe");
        for c in [
            '\u{061c}', '\u{200b}', '\u{200f}', '\u{2028}', '\u{2066}', '\u{2069}', '\u{feff}',
        ] {
            assert!(escape_control(&c.to_string()).starts_with("\\u{"), "{c:?}");
        }
        // Next to them, visible punctuation stays.
        assert_eq!(escape_control("\u{2027}\u{2070}"), "\u{2027}\u{2070}");
    }

    #[test]
    fn escape_lines_keeps_line_breaks_only() {
        assert_eq!(escape_lines("a\u{1b}\nb\r\n"), "a\\u{1b}\nb\\r\n");
    }

    #[test]
    fn quote_cuts_and_escapes() {
        assert_eq!(quote_input("abcdef", 3), "abc…");
        assert_eq!(quote_input("ab", 3), "ab");
        assert_eq!(quote_input("\u{1b}\u{1b}", 5), "\\u{1b}\\u{1b}");
    }
}
