//! Checks of a declaration's text before it is tokenized (the `.mech` file door): brackets nested too
//! deeply, and, when the tokenizer refuses the text, where and why (a string, comment or bracket left
//! open, a bracket closed by another kind, a character that begins no token) instead of the
//! tokenizer's "cannot parse string into token stream".

/// A position in the text (1-based line and column, in characters) and what is wrong there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TextError {
    /// Line (1-based).
    pub line: usize,
    /// Column (1-based, in characters).
    pub column: usize,
    /// The message.
    pub message: String,
}

/// The characters of a text with their positions.
struct Scanner<'a> {
    chars: std::iter::Peekable<std::str::Chars<'a>>,
    line: usize,
    column: usize,
}

impl Scanner<'_> {
    fn new(text: &str) -> Scanner<'_> {
        Scanner { chars: text.chars().peekable(), line: 1, column: 0 }
    }

    /// The next character and its position.
    fn next(&mut self) -> Option<(char, usize, usize)> {
        let c = self.chars.next()?;
        if c == '\n' {
            self.line += 1;
            self.column = 0;
        } else {
            self.column += 1;
        }
        Some((c, self.line, if c == '\n' { 0 } else { self.column }))
    }

    fn peek(&mut self) -> Option<char> {
        self.chars.peek().copied()
    }

    /// Skips a string after its opening `"`; false when it is never closed.
    fn string(&mut self) -> bool {
        while let Some((c, ..)) = self.next() {
            match c {
                '\\' => {
                    self.next();
                }
                '"' => return true,
                _ => {}
            }
        }
        false
    }

    /// Skips a line comment after its `//`.
    fn line_comment(&mut self) {
        while let Some((c, ..)) = self.next() {
            if c == '\n' {
                return;
            }
        }
    }

    /// Skips a block comment after its `/*` (they nest); false when it is never closed.
    fn block_comment(&mut self) -> bool {
        let mut depth = 1;
        while let Some((c, ..)) = self.next() {
            match (c, self.peek()) {
                ('*', Some('/')) => {
                    self.next();
                    depth -= 1;
                    if depth == 0 {
                        return true;
                    }
                }
                ('/', Some('*')) => {
                    self.next();
                    depth += 1;
                }
                _ => {}
            }
        }
        false
    }
}

/// The position where brackets nest more deeply than `limit`, if they do (strings and comments are
/// skipped): checked before tokenizing, so no stage recurses over a pathological nesting.
pub fn too_deep(text: &str, limit: usize) -> Option<(usize, usize)> {
    let mut s = Scanner::new(text);
    let mut depth = 0usize;
    while let Some((c, line, column)) = s.next() {
        match c {
            '"' => {
                s.string();
            }
            '/' if s.peek() == Some('/') => s.line_comment(),
            '(' | '[' | '{' => {
                depth += 1;
                if depth > limit {
                    return Some((line, column));
                }
            }
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    None
}

fn closer(open: char) -> char {
    match open {
        '(' => ')',
        '[' => ']',
        _ => '}',
    }
}

/// Why the tokenizer refuses `text`, and where: the first string or block comment left open, bracket
/// closed by another kind or by none, bracket left open, or character that begins no token. `None`
/// when none of these is found.
pub fn lex_error(text: &str) -> Option<TextError> {
    let at = |line: usize, column: usize, message: String| Some(TextError { line, column, message });
    let mut s = Scanner::new(text);
    let mut open: Vec<(char, usize, usize)> = Vec::new();
    while let Some((c, line, column)) = s.next() {
        match c {
            '"' if !s.string() => {
                return at(line, column, "unterminated string: the `\"` here is never closed".into());
            }
            '/' if s.peek() == Some('/') => s.line_comment(),
            '/' if s.peek() == Some('*') => {
                s.next();
                if !s.block_comment() {
                    return at(line, column, "unterminated comment: the `/*` here is never closed by `*/`".into());
                }
            }
            '\'' => {
                // A character literal (`'a'`) or a lifetime (`'a`): neither is part of the language,
                // but neither stops the tokenizer.
                if s.next().is_some_and(|(c, ..)| c == '\\') {
                    s.next();
                }
                if s.peek() == Some('\'') {
                    s.next();
                }
            }
            '(' | '[' | '{' => open.push((c, line, column)),
            ')' | ']' | '}' => match open.pop() {
                None => return at(line, column, format!("`{c}` closes no bracket: none is open here")),
                Some((o, ..)) if closer(o) == c => {}
                Some((o, l, col)) => {
                    let mixed = matches!((o, c), ('(', ']') | ('[', ')'));
                    let hint = if mixed {
                        " (a range is `(lo, hi)`, bounds excluded, or `[lo, hi]`, included: a mixed one cannot be written)"
                    } else {
                        ""
                    };
                    return at(line, column, format!("`{c}` does not close the `{o}` opened at {l}:{col}{hint}"));
                }
            },
            c if c.is_control() && !c.is_whitespace() => {
                return at(line, column, format!("unexpected character `{}`: it begins no token", c.escape_debug()));
            }
            '`' => return at(line, column, "unexpected character `` ` ``: it begins no token".into()),
            '\\' => return at(line, column, "unexpected character `\\`: it begins no token".into()),
            c if !c.is_ascii() && !c.is_alphanumeric() && !c.is_whitespace() => {
                return at(line, column, format!("unexpected character `{c}`: it begins no token"));
            }
            _ => {}
        }
    }
    open.pop().and_then(|(o, line, column)| at(line, column, format!("`{o}` is never closed by `{}`", closer(o))))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(text: &str) -> (usize, usize, String) {
        let e = lex_error(text).expect("an error");
        (e.line, e.column, e.message)
    }

    #[test]
    fn each_lexical_mistake_is_found_where_it_is() {
        assert_eq!(lex_error("kinetic = (1/2)*m*[x];\n// (\n/* ( */ \"(\""), None);
        let (line, column, message) = error("a = (0, 1];");
        assert_eq!((line, column), (1, 10));
        assert!(message.starts_with("`]` does not close the `(` opened at 1:5 (a range is"), "{message}");
        assert_eq!(error("a = x);"), (1, 6, "`)` closes no bracket: none is open here".into()));
        assert_eq!(error("a = (x;\nb = 2;"), (1, 5, "`(` is never closed by `)`".into()));
        assert_eq!(error("a = 1;\nb: \"m = 2;"), (2, 4, "unterminated string: the `\"` here is never closed".into()));
        assert_eq!(error("a = 1; /* x"), (1, 8, "unterminated comment: the `/*` here is never closed by `*/`".into()));
        assert_eq!(error("a = 1 \\ 2;"), (1, 7, "unexpected character `\\`: it begins no token".into()));
        assert_eq!(error("a = 1°;"), (1, 6, "unexpected character `°`: it begins no token".into()));
        assert_eq!(too_deep("((((x))))", 3), Some((1, 4)));
        assert_eq!(too_deep("\"((((\" // ((((\n(x)", 3), None);
    }
}
