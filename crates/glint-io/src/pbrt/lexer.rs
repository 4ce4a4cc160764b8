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

/// Splits `src` into tokens.
pub fn tokenize(src: &str) -> Result<Vec<Token>, LexError> {
    let mut out = Vec::new();
    let mut chars = src.chars().peekable();
    let (mut line, mut col) = (1usize, 1usize);
    while let Some(&c) = chars.peek() {
        let (tl, tc) = (line, col);
        let mut bump = |chars: &mut std::iter::Peekable<std::str::Chars>| {
            let c = chars.next();
            if c == Some('\n') {
                line += 1;
                col = 1;
            } else if c.is_some() {
                col += 1;
            }
            c
        };
        match c {
            c if c.is_whitespace() => {
                bump(&mut chars);
            }
            '#' => {
                while let Some(&c) = chars.peek() {
                    if c == '\n' {
                        break;
                    }
                    bump(&mut chars);
                }
            }
            '[' => {
                bump(&mut chars);
                out.push(Token {
                    tok: Tok::Open,
                    line: tl,
                    col: tc,
                });
            }
            ']' => {
                bump(&mut chars);
                out.push(Token {
                    tok: Tok::Close,
                    line: tl,
                    col: tc,
                });
            }
            '"' => {
                bump(&mut chars);
                let mut s = String::new();
                loop {
                    match bump(&mut chars) {
                        None | Some('\n') => {
                            return Err((
                                tl,
                                tc,
                                "unterminated string: expected a closing `\"` on the same line".into(),
                            ))
                        }
                        Some('"') => break,
                        Some('\\') => match bump(&mut chars) {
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
                out.push(Token {
                    tok: Tok::Str(s),
                    line: tl,
                    col: tc,
                });
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                let mut s = String::new();
                while let Some(&c) = chars.peek() {
                    if c.is_ascii_alphanumeric() || matches!(c, '-' | '+' | '.') {
                        s.push(c);
                        bump(&mut chars);
                        if s.len() > MAX_TOKEN {
                            return Err((tl, tc, "number too long".into()));
                        }
                    } else {
                        break;
                    }
                }
                match s.parse::<f64>() {
                    Ok(x) if x.is_finite() => out.push(Token {
                        tok: Tok::Num(x),
                        line: tl,
                        col: tc,
                    }),
                    _ => return Err((tl, tc, format!("bad number `{s}`: expected a finite decimal number"))),
                }
            }
            c if c.is_alphabetic() || c == '_' => {
                let mut s = String::new();
                while let Some(&c) = chars.peek() {
                    if c.is_alphanumeric() || c == '_' {
                        s.push(c);
                        bump(&mut chars);
                        if s.len() > MAX_TOKEN {
                            return Err((tl, tc, "word too long".into()));
                        }
                    } else {
                        break;
                    }
                }
                out.push(Token {
                    tok: Tok::Word(s),
                    line: tl,
                    col: tc,
                });
            }
            c => {
                return Err((
                    tl,
                    tc,
                    format!("unexpected character {c:?}: expected a directive, a string, a number, `[` or `]`"),
                ))
            }
        }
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
