//! The nesting bound every YAML or JSON text of ours passes before a parser sees it: a byte scan,
//! linear in the text, that refuses more than `MAX_NESTING` levels of collections. The YAML
//! scanner's cost grows with the square of the nesting (a `name:` of 100 000 `[` took 44 s to
//! refuse), and no mission or daemon configuration needs more than a dozen levels.
//!
//! The scan errs on the side of counting: flow `[` / `{` at the start of a token (and every one
//! inside a flow collection), each block `- ` / `? ` / `: ` indicator and each deeper indentation
//! count as a level; quoted strings and comments do not. A `[` inside a plain block scalar
//! (`name: a[b`) is text, as for the YAML parser; block scalar (`|`, `>`) lines are scanned like
//! the others, so they can only count too much, never too little.

/// The deepest nesting a mission or daemon configuration may have (collections inside one
/// another, counting both flow brackets and block indentation).
const MAX_NESTING: usize = 64;

/// A text nested deeper than `MAX_NESTING`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("nested more than {limit} levels deep at line {line}: refused before parsing (no mission or configuration needs that many)")]
pub struct TooDeep {
    /// The 1-based line where the limit was passed.
    line: usize,
    /// The limit, [`MAX_NESTING`].
    limit: usize,
}

/// Where the scan is within the text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Block context, at the start of a token: a `[`, `{` or quote here opens one.
    TokenStart,
    /// Block context, inside or after a plain scalar or a closed node: only `: ` matters.
    AfterNode,
    /// Inside flow collections (`[` / `{`), `depth` deep, inside a plain scalar or not.
    Flow { depth: usize, plain: bool },
    /// Inside a quoted scalar, with the mode to return to.
    Quoted { quote: u8, then: QuoteReturn },
}

/// Where a quoted scalar returns to when it ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum QuoteReturn {
    Block,
    Flow(usize),
}

fn blank(b: Option<&u8>) -> bool {
    matches!(b, None | Some(b' ' | b'\t' | b'\r'))
}

/// Refuses `text` when its collections nest deeper than [`MAX_NESTING`]. Linear in the text's
/// length; allocates at most [`MAX_NESTING`] + 1 indentation entries.
pub(crate) fn check_nesting(text: &str) -> Result<(), TooDeep> {
    let mut scan = Scan {
        block: Vec::new(),
        mode: Mode::TokenStart,
    };
    // The parser skips a byte order mark; so does the scan, or line 1 would read as plain text.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (index, line) in text.as_bytes().split(|&b| b == b'\n').enumerate() {
        scan.line(line).map_err(|Deeper| TooDeep {
            line: index + 1,
            limit: MAX_NESTING,
        })?;
    }
    Ok(())
}

/// The limit passed on the line being scanned.
struct Deeper;

/// What to do after a byte.
enum Next {
    /// Go on at this index.
    At(usize),
    /// The rest of the line is a comment.
    EndOfLine,
}

/// The scan's state between bytes and lines.
struct Scan {
    /// The columns of the open block nodes, increasing.
    block: Vec<usize>,
    mode: Mode,
}

impl Scan {
    /// Counts a level more (`levels` levels above the open block nodes).
    fn within(&self, levels: usize) -> Result<(), Deeper> {
        if self.block.len() + levels > MAX_NESTING {
            Err(Deeper)
        } else {
            Ok(())
        }
    }

    fn line(&mut self, line: &[u8]) -> Result<(), Deeper> {
        let mut i = 0;
        if matches!(self.mode, Mode::TokenStart | Mode::AfterNode) {
            let indent = line.iter().take_while(|&&b| b == b' ').count();
            let rest = &line[indent..];
            if rest.iter().all(|&b| blank(Some(&b))) || rest.first() == Some(&b'#') {
                return Ok(());
            }
            if rest.first() == Some(&b'%') {
                return Ok(()); // a directive
            }
            while self.block.last().is_some_and(|&c| c >= indent) {
                self.block.pop();
            }
            self.block.push(indent);
            self.within(0)?;
            self.mode = Mode::TokenStart;
            i = indent;
        }
        while i < line.len() {
            let next = match self.mode {
                Mode::Quoted { quote, then } => self.quoted(line, i, quote, then),
                Mode::Flow { depth, plain } => self.flow(line, i, depth, plain)?,
                Mode::TokenStart => self.token_start(line, i)?,
                Mode::AfterNode => self.after_node(line, i),
            };
            match next {
                Next::At(at) => i = at + 1,
                Next::EndOfLine => break,
            }
        }
        // A plain scalar or a closed node ends with its line; the next line starts afresh.
        if self.mode == Mode::AfterNode {
            self.mode = Mode::TokenStart;
        }
        Ok(())
    }

    fn quoted(&mut self, line: &[u8], i: usize, quote: u8, then: QuoteReturn) -> Next {
        let b = line[i];
        if quote == b'"' && b == b'\\' {
            return Next::At(i + 1); // the escaped byte
        }
        if b == quote {
            if quote == b'\'' && line.get(i + 1) == Some(&b'\'') {
                return Next::At(i + 1); // `''` is a quote inside
            }
            self.mode = match then {
                QuoteReturn::Block => Mode::AfterNode,
                QuoteReturn::Flow(depth) => Mode::Flow {
                    depth,
                    plain: false,
                },
            };
        }
        Next::At(i)
    }

    fn flow(&mut self, line: &[u8], i: usize, depth: usize, plain: bool) -> Result<Next, Deeper> {
        let b = line[i];
        let next = line.get(i + 1);
        let token = |depth| Mode::Flow {
            depth,
            plain: false,
        };
        match b {
            b'[' | b'{' => {
                self.within(depth + 1)?;
                self.mode = token(depth + 1);
            }
            b']' | b'}' => {
                self.mode = if depth > 1 {
                    token(depth - 1)
                } else {
                    Mode::AfterNode
                };
            }
            b',' => self.mode = token(depth),
            // A plain scalar goes on through `a:b`; `: `, `:,` and the like end it.
            b':' if !plain || blank(next) || next.is_some_and(|n| b",[]{}".contains(n)) => {
                self.mode = token(depth);
            }
            b'#' if i == 0 || blank(Some(&line[i - 1])) => return Ok(Next::EndOfLine),
            b' ' | b'\t' | b'\r' => {}
            // A quote opens a string only where a token starts (`[a'b` is plain text).
            b'"' | b'\'' if !plain => {
                self.mode = Mode::Quoted {
                    quote: b,
                    then: QuoteReturn::Flow(depth),
                };
            }
            _ => self.mode = Mode::Flow { depth, plain: true },
        }
        Ok(Next::At(i))
    }

    fn token_start(&mut self, line: &[u8], mut i: usize) -> Result<Next, Deeper> {
        let b = line[i];
        let next = line.get(i + 1);
        match b {
            b' ' | b'\t' | b'\r' | b',' | b']' | b'}' => {}
            b'#' => return Ok(Next::EndOfLine),
            b'[' | b'{' => {
                self.within(1)?;
                self.mode = Mode::Flow {
                    depth: 1,
                    plain: false,
                };
            }
            b'"' | b'\'' => {
                self.mode = Mode::Quoted {
                    quote: b,
                    then: QuoteReturn::Block,
                };
            }
            b'-' | b'?' | b':' if blank(next) => {
                self.block.push(i + 1);
                self.within(0)?;
            }
            b'-' if line[i..].starts_with(b"---") && blank(line.get(i + 3)) => i += 2,
            b'.' if line[i..].starts_with(b"...") && blank(line.get(i + 3)) => i += 2,
            b'&' | b'!' | b'*' => {
                // An anchor, tag or alias: its name, then a token may follow.
                while i + 1 < line.len() && !blank(line.get(i + 1)) {
                    i += 1;
                }
            }
            _ => self.mode = Mode::AfterNode,
        }
        Ok(Next::At(i))
    }

    fn after_node(&mut self, line: &[u8], i: usize) -> Next {
        match line[i] {
            b':' if blank(line.get(i + 1)) => self.mode = Mode::TokenStart,
            b'#' if i == 0 || blank(Some(&line[i - 1])) => return Next::EndOfLine,
            _ => {}
        }
        Next::At(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth_ok(text: &str) -> bool {
        check_nesting(text).is_ok()
    }

    #[test]
    fn flow_nesting_just_under_the_limit_passes_and_at_it_fails() {
        // The line is one level, each bracket another.
        let at = |n: usize| format!("name: {}{}\n", "[".repeat(n), "]".repeat(n));
        assert!(depth_ok(&at(MAX_NESTING - 1)));
        let e = check_nesting(&at(MAX_NESTING)).unwrap_err();
        assert_eq!(e.line, 1);
        // JSON: all flow, no block level but the line's.
        let json = |n: usize| format!("{}{}", "[".repeat(n), "]".repeat(n));
        assert!(depth_ok(&json(MAX_NESTING - 1)));
        assert!(!depth_ok(&json(MAX_NESTING)));
        assert!(!depth_ok(&"[".repeat(100_000)));
    }

    #[test]
    fn block_sequences_and_indentation_count() {
        let dashes = |n: usize| format!("{}x\n", "- ".repeat(n));
        assert!(depth_ok(&dashes(MAX_NESTING - 1)));
        assert!(!depth_ok(&dashes(MAX_NESTING)));
        let stairs = |n: usize| {
            (0..n)
                .map(|k| format!("{}k{k}:\n", " ".repeat(k)))
                .collect::<String>()
        };
        assert!(depth_ok(&stairs(MAX_NESTING)));
        assert!(!depth_ok(&stairs(MAX_NESTING + 1)));
        // Back at the left margin: the levels close.
        let twice = format!("{}{}", stairs(MAX_NESTING), stairs(MAX_NESTING));
        assert!(depth_ok(&twice));
    }

    #[test]
    fn brackets_in_strings_comments_and_plain_text_are_not_levels() {
        let many = "[".repeat(1000);
        for text in [
            format!("name: \"{many}\"\n"),
            format!("name: '{many}'\n"),
            format!("name: 'it''s {many}'\n"),
            format!("name: \"a \\\" {many}\"\n"),
            format!("# {many}\nname: x\n"),
            format!("name: x # {many}\n"),
            format!("name: a{many}\n"),
            format!("{{\"name\": \"{many}\"}}"),
            format!("[a, '{many}', \"x\"] # {many}\n"),
            format!("name: \"multi\n line {many}\n\"\n"),
        ] {
            assert!(depth_ok(&text), "{}", &text[..40.min(text.len())]);
        }
    }

    #[test]
    fn a_quote_inside_a_plain_scalar_hides_nothing() {
        let deep = "[".repeat(100);
        for text in [
            format!("[a'b, {deep}'c]\n"),
            format!("[a 'b, {deep}'c]\n"),
            format!("[a:'b, {deep}'c]\n"),
            format!("name: it's\nx: {deep}\n"),
            format!("name: &a {deep}\n"),
            format!("name: !t {deep}\n"),
            format!("--- {deep}\n"),
            format!("\u{feff}{deep}\n"),
            format!("a: x\n? {deep}\n"),
            format!("a: [1, 2] # ok\nb: {deep}\n"),
        ] {
            assert!(!depth_ok(&text), "{}", &text[..20]);
        }
    }

    #[test]
    fn the_bundled_files_pass() {
        for text in [
            include_str!("../../missions/alps-valley.yaml"),
            include_str!("../../missions/bigtujunga-200.yaml"),
            include_str!("../../missions/bigtujunga-valley.yaml"),
            include_str!("../../missions/fenced-30x30.yaml"),
            include_str!("../../missions/paper-10x10.yaml"),
            include_str!("../../missions/paper-30x30.yaml"),
            include_str!("../../missions/trap-30x30.yaml"),
            include_str!("../../config/daemon.yaml"),
        ] {
            assert_eq!(check_nesting(text), Ok(()));
        }
    }
}
