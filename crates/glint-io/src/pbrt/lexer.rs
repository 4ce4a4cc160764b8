//! The pbrt tokenizer: strings, numbers, bare words (directive names, `true`/`false`) and
//! brackets, each with its 1-based line and column (in characters). `#` starts a comment
//! that runs to the end of the line.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    Str(String),
    Num(f64),
    Word(String),
    Open,
    Close,
}

impl fmt::Display for Tok {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Tok::Str(s) => write!(f, "the string {s:?}"),
            Tok::Num(x) => write!(f, "the number {x}"),
            Tok::Word(w) => write!(f, "`{w}`"),
            Tok::Open => write!(f, "`[`"),
            Tok::Close => write!(f, "`]`"),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    pub tok: Tok,
    pub line: usize,
    pub col: usize,
}

/// A tokenizer error: (line, column, message).
pub type LexError = (usize, usize, String);

/// The longest string or word token, in bytes.
const MAX_TOKEN: usize = 1 << 16;

/// The characters still to read, with the line and column of the next one.
struct Cursor<'a> {
    chars: std::iter::Peekable<std::str::Chars<'a>>,
    line: usize,
    col: usize,
}

impl Cursor<'_> {
    fn peek(&mut self) -> Option<char> {
        self.chars.peek().copied()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.chars.next();
        if c == Some('\n') {
            self.line += 1;
            self.col = 1;
        } else if c.is_some() {
            self.col += 1;
        }
        c
    }

    /// The characters while `keep` holds them, at most [`MAX_TOKEN`] bytes (else `too_long`).
    fn take_while(
        &mut self,
        keep: impl Fn(char) -> bool,
        too_long: &str,
        at: (usize, usize),
    ) -> Result<String, LexError> {
        let mut s = String::new();
        while let Some(c) = self.peek() {
            if !keep(c) {
                break;
            }
            s.push(c);
            self.bump();
            if s.len() > MAX_TOKEN {
                return Err((at.0, at.1, too_long.into()));
            }
        }
        Ok(s)
    }

    /// A quoted string, the opening `"` already read; `(tl, tc)` is where it began.
    fn string(&mut self, tl: usize, tc: usize) -> Result<String, LexError> {
        let mut s = String::new();
        loop {
            match self.bump() {
                None | Some('\n') => {
                    return Err((
                        tl,
                        tc,
                        "unterminated string: expected a closing `\"` on the same line".into(),
                    ))
                }
                Some('"') => return Ok(s),
                Some('\\') => match self.bump() {
                    Some('n') => s.push('\n'),
                    Some('t') => s.push('\t'),
                    Some('b') => s.push('\u{8}'),
                    Some('f') => s.push('\u{c}'),
                    Some('r') => s.push('\r'),
                    Some(c @ ('\\' | '"' | '\'')) => s.push(c),
                    Some(c) => s.push(c),
                    None => {
                        return Err((tl, tc, "unterminated string: expected a closing `\"`".into()));
                    }
                },
                Some(c) => s.push(c),
            }
            if s.len() > MAX_TOKEN {
                return Err((tl, tc, format!("string longer than {MAX_TOKEN} bytes")));
            }
        }
    }
}

/// Splits `src` into tokens.
pub fn tokenize(src: &str) -> Result<Vec<Token>, LexError> {
    let mut out = Vec::new();
    let mut cur = Cursor {
        chars: src.chars().peekable(),
        line: 1,
        col: 1,
    };
    while let Some(c) = cur.peek() {
        let (tl, tc) = (cur.line, cur.col);
        let tok = match c {
            c if c.is_whitespace() => {
                cur.bump();
                continue;
            }
            '#' => {
                while cur.peek().is_some_and(|c| c != '\n') {
                    cur.bump();
                }
                continue;
            }
            '[' => {
                cur.bump();
                Tok::Open
            }
            ']' => {
                cur.bump();
                Tok::Close
            }
            '"' => {
                cur.bump();
                Tok::Str(cur.string(tl, tc)?)
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                let s = cur.take_while(
                    |c| c.is_ascii_alphanumeric() || matches!(c, '-' | '+' | '.'),
                    "number too long",
                    (tl, tc),
                )?;
                match s.parse::<f64>() {
                    Ok(x) if x.is_finite() => Tok::Num(x),
                    _ => return Err((tl, tc, format!("bad number `{s}`: expected a finite decimal number"))),
                }
            }
            c if c.is_alphabetic() || c == '_' => {
                Tok::Word(cur.take_while(|c| c.is_alphanumeric() || c == '_', "word too long", (tl, tc))?)
            }
            c => {
                return Err((
                    tl,
                    tc,
                    format!("unexpected character {c:?}: expected a directive, a string, a number, `[` or `]`"),
                ))
            }
        };
        out.push(Token { tok, line: tl, col: tc });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_and_kinds() {
        let t = tokenize("Shape \"sphere\" # c\n  \"float radius\" [ 2.5e0 -1 ]").unwrap();
        assert_eq!(
            t[0],
            Token {
                tok: Tok::Word("Shape".into()),
                line: 1,
                col: 1
            }
        );
        assert_eq!(t[1].col, 7);
        assert_eq!((t[2].line, t[2].col), (2, 3));
        assert_eq!(t[3].tok, Tok::Open);
        assert_eq!(t[4].tok, Tok::Num(2.5));
        assert_eq!(t[5].tok, Tok::Num(-1.0));
        assert_eq!(t[6].tok, Tok::Close);
    }

    #[test]
    fn errors() {
        assert_eq!(tokenize("a\n  \"open").unwrap_err().0, 2);
        assert_eq!(tokenize("a\n  \"open").unwrap_err().1, 3);
        assert!(tokenize("1.2.3").is_err());
        assert!(tokenize("@").is_err());
    }
}
