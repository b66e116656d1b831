//! Quoting input in error messages: control characters (an ESC sequence, a carriage return, a
//! bell) are written as escapes, so that a hostile file cannot drive the terminal that shows the
//! error.

/// `text` with every control character written as an escape (`\n`, `\r`, `\t`, `\u{1b}`, ...);
/// everything else, including non-ASCII letters, as it is.
pub fn escape_control(text: &str) -> String {
    if !text.chars().any(char::is_control) {
        return text.to_string();
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if c.is_control() {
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
    }

    #[test]
    fn quote_cuts_and_escapes() {
        assert_eq!(quote_input("abcdef", 3), "abc…");
        assert_eq!(quote_input("ab", 3), "ab");
        assert_eq!(quote_input("\u{1b}\u{1b}", 5), "\\u{1b}\\u{1b}");
    }
}
