//! Phase 0: text to tokens, exactly as the 2014 tokenizer splits them (spec §1.1).
//!
//! * Whitespace is anything `char::is_whitespace` accepts.
//! * `// ...` runs to the end of the line; `/* ... */` does not nest. A lone `/` is an error.
//! * Words: `[A-Za-z_][A-Za-z0-9_-]*` (so `SBT-raytracer` is one word). Keywords are not decided
//!   here: the parser compares unquoted words with the keywords it expects.
//! * `"..."` is a quoted word: no escapes, no newline inside.
//! * Scalars start with a digit, `-` or `.` and take every following character of `0-9 - . e`.
//!   The lexeme is converted with Rust's `f64::from_str`. **Deviation from the 2014 reader:**
//!   where C `atof` silently reads a prefix of a malformed lexeme (`1-2` is 1, `-` is 0), raystep
//!   reports `malformed number '1-2'`; a lexeme that overflows to infinity (`1e999`) is reported as
//!   `number '1e999' is out of range`. `+` is never part of a number, and `E` is not an exponent:
//!   `1E6` is the scalar `1` followed by the word `E6`, as in the course's tokenizer.
//! * Punctuation: `( ) { } , = ;`. Anything else is `unexpected character`.

use crate::scene::Span;

use super::Located;

/// What a token is. The text of words and the lexeme of scalars are in the source range
/// [`Token::start`]..[`Token::end`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// An identifier or keyword; `quoted` for `"..."` (the range excludes the quotes).
    Word {
        quoted: bool,
    },
    Scalar(f64),
    LParen,
    RParen,
    LBrace,
    RBrace,
    Comma,
    Equals,
    Semicolon,
    Eof,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Token {
    pub kind: Kind,
    pub span: Span,
    /// Byte range of the word text or scalar lexeme in the source.
    pub start: usize,
    pub end: usize,
}

impl Token {
    /// The word text or scalar lexeme (empty for punctuation and end of file).
    pub fn text<'s>(&self, src: &'s str) -> &'s str {
        src.get(self.start..self.end).unwrap_or("")
    }

    /// True if this is the unquoted word `kw`.
    pub fn is_kw(&self, src: &str, kw: &str) -> bool {
        matches!(self.kind, Kind::Word { quoted: false }) && self.text(src) == kw
    }

    /// How the token is named in error messages: `'('`, `'sphere'`, `"file.png"`, `end of file`.
    pub fn describe(&self, src: &str) -> String {
        match self.kind {
            Kind::Word { quoted: true } => format!("string \"{}\"", clip(self.text(src))),
            Kind::Word { quoted: false } | Kind::Scalar(_) => format!("'{}'", clip(self.text(src))),
            Kind::LParen => "'('".into(),
            Kind::RParen => "')'".into(),
            Kind::LBrace => "'{'".into(),
            Kind::RBrace => "'}'".into(),
            Kind::Comma => "','".into(),
            Kind::Equals => "'='".into(),
            Kind::Semicolon => "';'".into(),
            Kind::Eof => "end of file".into(),
        }
    }
}

/// Shortens very long token texts in messages (a 1 MB identifier should not become a 1 MB line).
pub(crate) fn clip(s: &str) -> String {
    const MAX: usize = 60;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        let head: String = s.chars().take(MAX).collect();
        format!("{head}...")
    }
}

struct Cursor<'s> {
    src: &'s str,
    pos: usize,
    line: u32,
    col: u32,
}

impl Cursor<'_> {
    fn peek(&self) -> Option<char> {
        self.src[self.pos..].chars().next()
    }

    fn peek2(&self) -> Option<char> {
        let mut it = self.src[self.pos..].chars();
        it.next();
        it.next()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.pos += c.len_utf8();
        if c == '\n' {
            self.line = self.line.saturating_add(1);
            self.col = 1;
        } else {
            self.col = self.col.saturating_add(1);
        }
        Some(c)
    }

    fn span(&self) -> Span {
        Span {
            line: self.line,
            col: self.col,
        }
    }
}

fn err(span: Span, message: String) -> Located {
    Located { span, message }
}

fn is_word_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_word_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-'
}

fn is_scalar_char(c: char) -> bool {
    c.is_ascii_digit() || c == '-' || c == '.' || c == 'e'
}

/// Splits `src` into tokens; the last token is always [`Kind::Eof`].
pub fn tokenize(src: &str) -> Result<Vec<Token>, Located> {
    let mut cur = Cursor {
        src,
        pos: 0,
        line: 1,
        col: 1,
    };
    let mut out = Vec::new();
    loop {
        // Whitespace and comments.
        loop {
            match cur.peek() {
                Some(c) if c.is_whitespace() => {
                    cur.bump();
                }
                Some('/') if cur.peek2() == Some('/') => {
                    while let Some(c) = cur.bump() {
                        if c == '\n' {
                            break;
                        }
                    }
                }
                Some('/') if cur.peek2() == Some('*') => {
                    let start = cur.span();
                    cur.bump();
                    cur.bump();
                    let mut closed = false;
                    while let Some(c) = cur.bump() {
                        if c == '*' && cur.peek() == Some('/') {
                            cur.bump();
                            closed = true;
                            break;
                        }
                    }
                    if !closed {
                        return Err(err(start, "unterminated comment '/*'".into()));
                    }
                }
                _ => break,
            }
        }
        let span = cur.span();
        let start = cur.pos;
        let Some(c) = cur.peek() else {
            out.push(Token {
                kind: Kind::Eof,
                span,
                start,
                end: start,
            });
            return Ok(out);
        };
        let punct = match c {
            '(' => Some(Kind::LParen),
            ')' => Some(Kind::RParen),
            '{' => Some(Kind::LBrace),
            '}' => Some(Kind::RBrace),
            ',' => Some(Kind::Comma),
            '=' => Some(Kind::Equals),
            ';' => Some(Kind::Semicolon),
            _ => None,
        };
        if let Some(kind) = punct {
            cur.bump();
            out.push(Token {
                kind,
                span,
                start,
                end: cur.pos,
            });
            continue;
        }
        if is_word_start(c) {
            while cur.peek().is_some_and(is_word_char) {
                cur.bump();
            }
            out.push(Token {
                kind: Kind::Word { quoted: false },
                span,
                start,
                end: cur.pos,
            });
            continue;
        }
        if c == '"' {
            cur.bump();
            let text_start = cur.pos;
            loop {
                match cur.peek() {
                    Some('"') => break,
                    Some('\n') | Some('\r') | None => {
                        return Err(err(span, "unterminated string constant".into()));
                    }
                    Some(_) => {
                        cur.bump();
                    }
                }
            }
            let text_end = cur.pos;
            cur.bump();
            out.push(Token {
                kind: Kind::Word { quoted: true },
                span,
                start: text_start,
                end: text_end,
            });
            continue;
        }
        if c.is_ascii_digit() || c == '-' || c == '.' {
            while cur.peek().is_some_and(is_scalar_char) {
                cur.bump();
            }
            let lexeme = &src[start..cur.pos];
            let value: f64 = lexeme
                .parse()
                .map_err(|_| err(span, format!("malformed number '{}'", clip(lexeme))))?;
            if !value.is_finite() {
                return Err(err(
                    span,
                    format!("number '{}' is out of range", clip(lexeme)),
                ));
            }
            out.push(Token {
                kind: Kind::Scalar(value),
                span,
                start,
                end: cur.pos,
            });
            continue;
        }
        let shown = if c.is_control() {
            c.escape_default().to_string()
        } else {
            c.to_string()
        };
        let hint = if c == '+' {
            " (numbers cannot start with '+' or use 'e+')"
        } else {
            ""
        };
        return Err(err(span, format!("unexpected character '{shown}'{hint}")));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(src: &str) -> Vec<Kind> {
        tokenize(src).unwrap().into_iter().map(|t| t.kind).collect()
    }

    fn error(src: &str) -> (u32, u32, String) {
        let e = tokenize(src).unwrap_err();
        (e.span.line, e.span.col, e.message)
    }

    fn scalar(src: &str) -> f64 {
        match tokenize(src).unwrap()[0].kind {
            Kind::Scalar(v) => v,
            k => panic!("not a scalar: {k:?}"),
        }
    }

    #[test]
    fn punctuation_words_and_positions() {
        let src = "SBT-raytracer 1.0\n  sphere { a_b-c = ( ) , ; }";
        let toks = tokenize(src).unwrap();
        assert_eq!(toks[0].text(src), "SBT-raytracer");
        assert_eq!(toks[0].kind, Kind::Word { quoted: false });
        assert_eq!(toks[1].kind, Kind::Scalar(1.0));
        assert_eq!((toks[1].span.line, toks[1].span.col), (1, 15));
        assert_eq!(toks[2].text(src), "sphere");
        assert_eq!((toks[2].span.line, toks[2].span.col), (2, 3));
        assert_eq!(toks[4].text(src), "a_b-c");
        let rest: Vec<Kind> = toks[5..].iter().map(|t| t.kind).collect();
        assert_eq!(
            rest,
            vec![
                Kind::Equals,
                Kind::LParen,
                Kind::RParen,
                Kind::Comma,
                Kind::Semicolon,
                Kind::RBrace,
                Kind::Eof
            ]
        );
    }

    #[test]
    fn comments_of_both_kinds_are_skipped() {
        let src = "a // line comment ( {\n/* block\n * ( } */ b/**/c";
        let toks = tokenize(src).unwrap();
        let texts: Vec<&str> = toks.iter().map(|t| t.text(src)).collect();
        assert_eq!(texts, vec!["a", "b", "c", ""]);
        assert_eq!((toks[1].span.line, toks[1].span.col), (3, 11));
    }

    #[test]
    fn block_comments_do_not_nest() {
        // After the first `*/`, the text ` x */` remains: `x`, then `*` is an unexpected character.
        let (l, c, m) = error("/* /* */ x */");
        assert_eq!((l, c), (1, 12));
        assert!(m.contains("unexpected character '*'"), "{m}");
    }

    #[test]
    fn unterminated_comment_and_string_report_their_start() {
        let (l, c, m) = error("a\n  /* never closed\n\n");
        assert_eq!((l, c), (2, 3));
        assert_eq!(m, "unterminated comment '/*'");
        let (l, c, m) = error("x = \"abc\ndef\"");
        assert_eq!((l, c), (1, 5));
        assert_eq!(m, "unterminated string constant");
        let (l, c, _) = error("  \"abc");
        assert_eq!((l, c), (1, 3));
    }

    #[test]
    fn lone_slash_and_other_characters_are_errors() {
        let (l, c, m) = error("a / b");
        assert_eq!((l, c), (1, 3));
        assert_eq!(m, "unexpected character '/'");
        let (_, c, m) = error("ab#");
        assert_eq!(c, 3);
        assert_eq!(m, "unexpected character '#'");
        let (_, c, m) = error("(é)");
        assert_eq!(c, 2); // columns count characters
        assert!(m.contains('é'));
    }

    #[test]
    fn quoted_strings_are_words_without_escapes() {
        let src = r#""sphere" "a\b" """#;
        let toks = tokenize(src).unwrap();
        assert_eq!(toks[0].kind, Kind::Word { quoted: true });
        assert_eq!(toks[0].text(src), "sphere");
        assert!(!toks[0].is_kw(src, "sphere"));
        assert_eq!(toks[1].text(src), r"a\b");
        assert_eq!(toks[2].text(src), "");
        assert_eq!(toks[2].describe(src), "string \"\"");
    }

    #[test]
    fn scalar_forms() {
        assert_eq!(scalar(".5"), 0.5);
        assert_eq!(scalar("-.25"), -0.25);
        assert_eq!(scalar("3."), 3.0);
        assert_eq!(scalar("1e-5"), 1e-5);
        assert_eq!(scalar("2.5e-009"), 2.5e-9);
        assert_eq!(scalar("-0"), 0.0);
        assert_eq!(scalar("007"), 7.0);
        assert_eq!(scalar("1e3"), 1000.0);
    }

    #[test]
    fn scalar_takes_every_char_of_its_set() {
        // `1,2` splits at the comma but `1-2` is one (malformed) lexeme.
        assert_eq!(
            kinds("1,2"),
            vec![Kind::Scalar(1.0), Kind::Comma, Kind::Scalar(2.0), Kind::Eof]
        );
        let (l, c, m) = error("(0, 1-2)");
        assert_eq!((l, c), (1, 5));
        assert_eq!(m, "malformed number '1-2'");
        assert_eq!(error("-").2, "malformed number '-'");
        assert_eq!(error(".").2, "malformed number '.'");
        assert_eq!(error("1e").2, "malformed number '1e'");
        assert_eq!(error("1.2.3").2, "malformed number '1.2.3'");
        // A number running into a word: `1ee` is all scalar chars.
        assert_eq!(error("1ee").2, "malformed number '1ee'");
    }

    #[test]
    fn plus_is_rejected_and_uppercase_e_is_not_an_exponent() {
        let (_, c, m) = error("+1");
        assert_eq!(c, 1);
        assert!(m.starts_with("unexpected character '+'"), "{m}");
        // `1e+5`: the scalar lexeme is `1e`, which is malformed, before `+` is even seen.
        assert_eq!(error("1e+5").2, "malformed number '1e'");
        let src = "1E6";
        let toks = tokenize(src).unwrap();
        assert_eq!(toks[0].kind, Kind::Scalar(1.0));
        assert_eq!(toks[1].kind, Kind::Word { quoted: false });
        assert_eq!(toks[1].text(src), "E6");
        assert_eq!(toks[1].span.col, 2);
    }

    #[test]
    fn huge_exponents_are_out_of_range() {
        let (l, c, m) = error("\n  1e999");
        assert_eq!((l, c), (2, 3));
        assert_eq!(m, "number '1e999' is out of range");
        assert_eq!(scalar("1e-999"), 0.0); // underflow to zero is harmless
    }

    #[test]
    fn crlf_and_tabs() {
        let toks = tokenize("a\r\n\tb").unwrap();
        assert_eq!((toks[1].span.line, toks[1].span.col), (2, 2));
    }
}
