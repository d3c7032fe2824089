//! Phase 0: text to tokens, exactly as the 2014 tokenizer splits them (spec §1.1).
//!
//! * Whitespace is anything `char::is_whitespace` accepts.
//! * `// ...` runs to the end of the line; `/* ... */` does not nest. A lone `/` is an error.
//! * Words: `[A-Za-z_][A-Za-z0-9_-]*` (so `SBT-raytracer` is one word). Keywords are not decided
//!   here: the parser compares unquoted words with the keywords it expects.
//! * `"..."` is a quoted word: no escapes, no newline inside. Its text is kept as the file's bytes
//!   ([`Token::bytes`]), so a file name in Latin-1 or any other encoding names the file it names;
//!   messages show it with control characters escaped.
//! * The text is read as bytes. UTF-8 is decoded where a character matters (whitespace, messages);
//!   a byte that is not UTF-8 counts as one character (one column), is skipped in comments, kept
//!   in quoted words and is an `unexpected byte` anywhere else.
//! * Scalars start with a digit, `-` or `.` and take every following character of `0-9 - . e`.
//!   The lexeme is converted with Rust's `f64::from_str` (correctly rounded; plainly written
//!   lexemes take an exact shortcut to the same value, see `plain_number`). **Deviation from the
//!   2014 reader:** where C `atof` silently reads a prefix of a malformed lexeme (`1-2` is 1, `-`
//!   is 0), raystep reports `malformed number '1-2'`; a lexeme that overflows to infinity
//!   (`1e999`) is reported as `number '1e999' is out of range`. `+` is never part of a number,
//!   and `E` is not an exponent: `1E6` is the scalar `1` followed by the word `E6`, as in the
//!   course's tokenizer.
//! * Punctuation: `( ) { } , = ;`. Anything else is `unexpected character`.

use crate::scene::Span;

use super::error::Located;

/// What a token is. The text of words and the lexeme of scalars are in the source range
/// [`Token::start`]..[`Token::end`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// An identifier or keyword; `quoted` for `"..."` (the range excludes the quotes).
    Word {
        /// Whether it was written in quotes.
        quoted: bool,
    },
    /// A number, already converted.
    Scalar(f64),
    /// `(`.
    LParen,
    /// `)`.
    RParen,
    /// `{`.
    LBrace,
    /// `}`.
    RBrace,
    /// `,`.
    Comma,
    /// `=`.
    Equals,
    /// `;`.
    Semicolon,
    /// The end of the input.
    Eof,
}

/// One token of a scene file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Token {
    /// What it is.
    pub kind: Kind,
    /// Where it starts (line and column).
    pub span: Span,
    /// Byte range of the word text or scalar lexeme in the source.
    pub start: usize,
    /// End of that byte range (exclusive).
    pub end: usize,
}

impl Token {
    /// The word text or scalar lexeme (empty for punctuation and end of file). Unquoted words and
    /// scalars are ASCII; a quoted word that is not UTF-8 gives `""` (see [`Token::string`]).
    pub fn text<'s, S: AsRef<[u8]> + ?Sized>(&self, src: &'s S) -> &'s str {
        std::str::from_utf8(self.bytes(src)).unwrap_or("")
    }

    /// The bytes of the word text or scalar lexeme, exactly as in the file.
    pub fn bytes<'s, S: AsRef<[u8]> + ?Sized>(&self, src: &'s S) -> &'s [u8] {
        src.as_ref().get(self.start..self.end).unwrap_or_default()
    }

    /// The text as a string, bytes that are not UTF-8 replaced by U+FFFD (for names, which are
    /// only shown and compared, never used as paths).
    pub fn string<S: AsRef<[u8]> + ?Sized>(&self, src: &S) -> String {
        String::from_utf8_lossy(self.bytes(src)).into_owned()
    }

    /// True if this is the unquoted word `kw`.
    pub fn is_kw<S: AsRef<[u8]> + ?Sized>(&self, src: &S, kw: &str) -> bool {
        matches!(self.kind, Kind::Word { quoted: false }) && self.bytes(src) == kw.as_bytes()
    }

    /// How the token is named in error messages: `'('`, `'sphere'`, `"file.png"`, `end of file`.
    pub fn describe<S: AsRef<[u8]> + ?Sized>(&self, src: &S) -> String {
        match self.kind {
            Kind::Word { quoted: true } => {
                format!("string \"{}\"", clip_bytes(self.bytes(src)))
            }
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

/// A token text for a message: control characters escaped (a string in a scene must not set a
/// terminal's title or colours, nor split the message's line) and very long texts shortened (a
/// 1 MB identifier should not become a 1 MB line).
pub(crate) fn clip(s: &str) -> String {
    const MAX: usize = 60;
    let shown = if s.chars().count() <= MAX {
        s.to_string()
    } else {
        let head: String = s.chars().take(MAX).collect();
        format!("{head}...")
    };
    crate::text::printable(&shown).into_owned()
}

/// [`clip`] for bytes as the file has them: bytes that are not UTF-8 show as `\xNN`.
pub(crate) fn clip_bytes(b: &[u8]) -> String {
    match std::str::from_utf8(b) {
        Ok(s) => clip(s),
        Err(_) => {
            let shown = crate::text::printable_bytes(b);
            clip(&shown)
        }
    }
}

/// The tokenizer: a position in the source (byte offset, line and column). It is `Copy`, so a
/// caller can try a read on a copy and keep the copy only when the read succeeded (the parser's
/// fast path for big lists does that).
#[derive(Debug, Clone, Copy)]
pub struct Lexer<'s> {
    src: &'s [u8],
    /// `src` as text when it is all UTF-8 (the usual case): validated once, so that a lexeme's
    /// text is a slice, not a validation per token.
    text: Option<&'s str>,
    pos: usize,
    line: u32,
    col: u32,
}

fn err(span: Span, message: String) -> Located {
    Located { span, message }
}

fn is_word_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_word_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_' || b == b'-'
}

fn is_scalar_byte(b: u8) -> bool {
    b.is_ascii_digit() || b == b'-' || b == b'.' || b == b'e'
}

/// `10^k` for `k <= 15`: exact in `f64` (every power of ten up to 10^22 is).
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// Reads a number written plainly at the start of `text`: `-?digits[.digits]` (or `-?.digits`)
/// with at least one and at most 15 digits, no exponent. Returns its value and its length in
/// bytes, or `None` if `text` does not start so (the caller decides whether the lexeme ends there).
///
/// The value is `mantissa / 10^decimals`: both operands are exact in `f64` (below 2^53 and 10^22),
/// so the one division rounds correctly and the result is the one `f64::from_str` gives
/// (Clinger's fast path, which the standard library takes too, without its general set-up).
fn plain_number(text: &[u8]) -> Option<(f64, usize)> {
    let negative = text.first() == Some(&b'-');
    let mut i = usize::from(negative);
    let mut mantissa: u64 = 0;
    let mut digits = 0usize;
    let mut decimals = 0usize;
    let mut seen_dot = false;
    loop {
        match text.get(i) {
            Some(&b) if b.is_ascii_digit() => {
                if digits == 15 {
                    return None;
                }
                mantissa = mantissa * 10 + u64::from(b - b'0');
                digits += 1;
                decimals += usize::from(seen_dot);
            }
            Some(b'.') if !seen_dot => seen_dot = true,
            _ => break,
        }
        i += 1;
    }
    if digits == 0 {
        return None;
    }
    // `mantissa < 10^15` fits `i64`, whose conversion is one instruction; `/ 1` is exact.
    let m = mantissa as i64 as f64;
    let v = if decimals == 0 {
        m
    } else {
        m / POW10[decimals]
    };
    Some((if negative { -v } else { v }, i))
}

/// The value of a complete scalar lexeme, or `None` if `f64::from_str` rejects it.
fn scalar_value(lexeme: &str) -> Option<f64> {
    match plain_number(lexeme.as_bytes()) {
        Some((v, len)) if len == lexeme.len() => Some(v),
        _ => lexeme.parse().ok(),
    }
}

/// The character at `pos` of `src` and its length in bytes; a byte that does not start a UTF-8
/// character is `Err(byte)`, one byte long.
#[inline]
fn char_at(src: &[u8], pos: usize) -> Option<(Result<char, u8>, usize)> {
    let first = *src.get(pos)?;
    if first.is_ascii() {
        return Some((Ok(char::from(first)), 1));
    }
    Some(non_ascii_at(src, pos, first))
}

/// [`char_at`] for a byte that is not ASCII (rare: kept out of the lexer's loops).
#[inline(never)]
fn non_ascii_at(src: &[u8], pos: usize, first: u8) -> (Result<char, u8>, usize) {
    let rest = &src[pos..src.len().min(pos + 4)];
    let valid = match std::str::from_utf8(rest) {
        Ok(s) => s,
        Err(e) => std::str::from_utf8(&rest[..e.valid_up_to()]).unwrap_or_default(),
    };
    match valid.chars().next() {
        Some(c) => (Ok(c), c.len_utf8()),
        None => (Err(first), 1),
    }
}

impl<'s> Lexer<'s> {
    /// A lexer at the start of `src` (text or the raw bytes of a file).
    pub fn new<S: AsRef<[u8]> + ?Sized>(src: &'s S) -> Self {
        let src = src.as_ref();
        Lexer {
            src,
            text: std::str::from_utf8(src).ok(),
            pos: 0,
            line: 1,
            col: 1,
        }
    }

    fn peek_byte(&self) -> Option<u8> {
        self.src.get(self.pos).copied()
    }

    /// The text of `src[start..end]`, a range of ASCII bytes (a word or scalar lexeme).
    pub(crate) fn str_of(&self, start: usize, end: usize) -> &'s str {
        match self.text {
            Some(t) => t.get(start..end).unwrap_or_default(),
            None => std::str::from_utf8(self.src.get(start..end).unwrap_or_default())
                .unwrap_or_default(),
        }
    }

    /// The next character; a byte that is not UTF-8 reads as U+FFFD (see [`char_at`]).
    #[inline]
    fn peek(&self) -> Option<char> {
        char_at(self.src, self.pos).map(|(c, _)| c.unwrap_or(char::REPLACEMENT_CHARACTER))
    }

    fn peek2(&self) -> Option<char> {
        let (_, len) = char_at(self.src, self.pos)?;
        char_at(self.src, self.pos + len).map(|(c, _)| c.unwrap_or(char::REPLACEMENT_CHARACTER))
    }

    #[inline]
    fn bump(&mut self) -> Option<char> {
        let (c, len) = char_at(self.src, self.pos)?;
        let c = c.unwrap_or(char::REPLACEMENT_CHARACTER);
        self.pos += len;
        if c == '\n' {
            self.line = self.line.saturating_add(1);
            self.col = 1;
        } else {
            self.col = self.col.saturating_add(1);
        }
        Some(c)
    }

    /// Skips the ASCII bytes (none of them a newline) for which `keep` holds; returns where they
    /// started.
    fn skip_ascii_while(&mut self, keep: impl Fn(u8) -> bool) -> usize {
        let start = self.pos;
        let rest = &self.src[start..];
        let n = rest.iter().take_while(|&&b| keep(b)).count();
        self.pos += n;
        self.col = self
            .col
            .saturating_add(u32::try_from(n).unwrap_or(u32::MAX));
        start
    }

    fn span(&self) -> Span {
        Span {
            line: self.line,
            col: self.col,
        }
    }

    /// The next token; after the end of the text, [`Kind::Eof`] again and again.
    pub fn next_token(&mut self) -> Result<Token, Located> {
        // Whitespace and comments.
        loop {
            match self.peek() {
                Some(c) if c.is_whitespace() => {
                    self.bump();
                }
                Some('/') if self.peek2() == Some('/') => {
                    while let Some(c) = self.bump() {
                        if c == '\n' {
                            break;
                        }
                    }
                }
                Some('/') if self.peek2() == Some('*') => {
                    let start = self.span();
                    self.bump();
                    self.bump();
                    let mut closed = false;
                    while let Some(c) = self.bump() {
                        if c == '*' && self.peek() == Some('/') {
                            self.bump();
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
        let span = self.span();
        let start = self.pos;
        let token = |kind, end| Token {
            kind,
            span,
            start,
            end,
        };
        let Some(c) = self.peek() else {
            return Ok(token(Kind::Eof, start));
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
            self.bump();
            return Ok(token(kind, self.pos));
        }
        if is_word_start(c) {
            self.skip_ascii_while(is_word_byte);
            return Ok(token(Kind::Word { quoted: false }, self.pos));
        }
        if c == '"' {
            self.bump();
            let text_start = self.pos;
            loop {
                match self.peek() {
                    Some('"') => break,
                    Some('\n') | Some('\r') | None => {
                        return Err(err(span, "unterminated string constant".into()));
                    }
                    Some(_) => {
                        self.bump();
                    }
                }
            }
            let text_end = self.pos;
            self.bump();
            return Ok(Token {
                kind: Kind::Word { quoted: true },
                span,
                start: text_start,
                end: text_end,
            });
        }
        if c.is_ascii_digit() || c == '-' || c == '.' {
            self.skip_ascii_while(is_scalar_byte);
            let lexeme = self.str_of(start, self.pos);
            let value = scalar_value(lexeme)
                .ok_or_else(|| err(span, format!("malformed number '{}'", clip(lexeme))))?;
            if !value.is_finite() {
                return Err(err(
                    span,
                    format!("number '{}' is out of range", clip(lexeme)),
                ));
            }
            return Ok(token(Kind::Scalar(value), self.pos));
        }
        if let Some((Err(byte), _)) = char_at(self.src, self.pos) {
            return Err(err(
                span,
                format!(
                    "unexpected byte \\x{byte:02X} (the file has bytes here that are not UTF-8 text)"
                ),
            ));
        }
        // Invisible characters are shown by code point: a message quoting '' for a byte-order
        // mark or a zero-width space says nothing.
        let invisible = matches!(
            c,
            '\u{feff}' | '\u{200b}' | '\u{200c}' | '\u{200d}' | '\u{2060}'
        );
        let shown = if c.is_control() || invisible {
            c.escape_default().to_string()
        } else {
            c.to_string()
        };
        let hint = match c {
            '+' => " (numbers cannot start with '+' or use 'e+')",
            '\u{feff}' => " (a byte-order mark: save the file as UTF-8 without BOM)",
            '\u{fffd}' => " (the file has bytes here that are not UTF-8 text)",
            _ => "",
        };
        Err(err(span, format!("unexpected character '{shown}'{hint}")))
    }

    // ----- the plain-text fast path ----------------------------------------------------------
    //
    // These read the commonest spelling of a big trimesh list straight from the bytes, without
    // making tokens. Each returns `false`/`None` on anything else (a comment, an exponent, a word,
    // an error), possibly after consuming part of the text: callers run them on a copy of the
    // lexer and keep the copy only on success, so that the general path reads the same text again
    // and reports any error exactly.

    /// Skips spaces, tabs, carriage returns and newlines.
    fn skip_plain_space(&mut self) {
        while let Some(b) = self.peek_byte() {
            match b {
                b' ' | b'\t' | b'\r' => self.col = self.col.saturating_add(1),
                b'\n' => {
                    self.line = self.line.saturating_add(1);
                    self.col = 1;
                }
                _ => return,
            }
            self.pos += 1;
        }
    }

    /// Skips plain whitespace, then consumes the punctuation byte `b` if it comes next.
    pub(crate) fn eat_plain(&mut self, b: u8) -> bool {
        self.skip_plain_space();
        if self.peek_byte() == Some(b) {
            self.pos += 1;
            self.col = self.col.saturating_add(1);
            true
        } else {
            false
        }
    }

    /// Skips plain whitespace, then reads a scalar whose whole lexeme is plain (see
    /// `plain_number`).
    pub(crate) fn plain_scalar(&mut self) -> Option<f64> {
        self.skip_plain_space();
        let rest = self.src.get(self.pos..)?;
        let (v, len) = plain_number(rest)?;
        if rest.get(len).copied().is_some_and(is_scalar_byte) {
            return None; // the lexeme goes on (`1e5`, `1-2`, `1.2.3`): not plain
        }
        self.pos += len;
        self.col = self.col.saturating_add(len as u32);
        Some(v)
    }
}

/// Splits `src` into tokens; the last token is always [`Kind::Eof`]. (The parser reads tokens one
/// at a time from a [`Lexer`] instead.)
pub fn tokenize<S: AsRef<[u8]> + ?Sized>(src: &S) -> Result<Vec<Token>, Located> {
    let mut lexer = Lexer::new(src);
    let mut out = Vec::new();
    loop {
        let t = lexer.next_token()?;
        out.push(t);
        if t.kind == Kind::Eof {
            return Ok(out);
        }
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
    fn invisible_characters_are_named_by_code_point() {
        let (l, c, m) = error("\u{feff}SBT-raytracer 1.0");
        assert_eq!((l, c), (1, 1));
        assert_eq!(
            m,
            "unexpected character '\\u{feff}' (a byte-order mark: save the file as UTF-8 without BOM)"
        );
        let (_, c, m) = error("a\u{200b}b");
        assert_eq!(c, 2);
        assert_eq!(m, "unexpected character '\\u{200b}'");
        // What `load_scene` makes of bytes that are not UTF-8.
        let (_, _, m) = error("a \u{fffd}");
        assert_eq!(
            m,
            "unexpected character '\u{fffd}' (the file has bytes here that are not UTF-8 text)"
        );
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
    fn plain_numbers_are_read_as_from_str_reads_them() {
        let mut lexemes: Vec<String> = [
            "0",
            "-0",
            "0.0",
            "-0.000",
            "5.",
            "-5.",
            ".5",
            "-.5",
            "007",
            "-0.0001",
            "999999999999999",
            "9999999999999999",
            "0.999999999999999",
            "1.000000000000001",
            "123456789.012345",
            "1234567890.123456",
            ".000000000000001",
            "-49.8586",
            "0.1",
            "0.3",
            "2.675",
            "1.005",
            "8.589973e9",
            "1.2.3",
            "1-2",
            "-",
            ".",
            "1e",
            "-.",
            "..5",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let mut x = 0x2545F4914F6CDD1Du64;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let digits = (x % 17) as usize + 1;
            let mut s = String::new();
            if x & (1 << 20) != 0 {
                s.push('-');
            }
            let dot = ((x >> 24) % (digits as u64 + 2)) as usize;
            let mut y = x >> 32;
            for k in 0..digits {
                if k == dot {
                    s.push('.');
                }
                s.push(char::from(b'0' + (y % 10) as u8));
                y = y / 10 + (x >> (k % 40)) % 7;
            }
            lexemes.push(s);
        }
        for l in &lexemes {
            let expected: Option<f64> = l.parse().ok();
            let got = scalar_value(l);
            assert_eq!(
                got.map(f64::to_bits),
                expected.map(f64::to_bits),
                "lexeme {l:?}"
            );
            let mut lx = Lexer::new(l);
            if let Some(v) = lx.plain_scalar() {
                assert_eq!(
                    Some(v.to_bits()),
                    expected.map(f64::to_bits),
                    "lexeme {l:?}"
                );
                assert_eq!(lx.pos, l.len());
            }
        }
    }

    #[test]
    fn bytes_that_are_not_utf8_are_kept_in_strings_and_named_elsewhere() {
        // Latin-1 `é` (0xE9) in a quoted file name and in a comment.
        let src: &[u8] = b"// caf\xe9\n\"t\xe9.png\" x";
        let toks = tokenize(src).unwrap();
        assert_eq!(toks[0].kind, Kind::Word { quoted: true });
        assert_eq!(toks[0].bytes(src), b"t\xe9.png");
        assert_eq!(toks[0].string(src), "t\u{fffd}.png");
        assert_eq!(toks[0].describe(src), "string \"t\\xE9.png\"");
        // One byte, one column: `x` is the 10th character of line 2.
        assert_eq!((toks[1].span.line, toks[1].span.col), (2, 10));
        let e = tokenize(b"ab \xe9").unwrap_err();
        assert_eq!((e.span.line, e.span.col), (1, 4));
        assert_eq!(
            e.message,
            "unexpected byte \\xE9 (the file has bytes here that are not UTF-8 text)"
        );
        // A multi-byte character is one column, and a truncated one at the end is one byte.
        let toks = tokenize("\"\u{e9}\u{1F600}\" y".as_bytes()).unwrap();
        assert_eq!(toks[1].span.col, 6);
        assert!(tokenize(b"\"\xf0\x9f\"").is_ok());
    }

    #[test]
    fn control_characters_in_strings_are_escaped_in_messages() {
        let src = "\"\u{1b}]0;PWNED\u{7}\u{1b}[31m\"";
        let toks = tokenize(src).unwrap();
        assert_eq!(toks[0].text(src), "\u{1b}]0;PWNED\u{7}\u{1b}[31m");
        assert_eq!(
            toks[0].describe(src),
            "string \"\\u{1b}]0;PWNED\\u{7}\\u{1b}[31m\""
        );
        assert_eq!(clip("a\tb"), "a\\tb");
    }

    #[test]
    fn crlf_and_tabs() {
        let toks = tokenize("a\r\n\tb").unwrap();
        assert_eq!((toks[1].span.line, toks[1].span.col), (2, 2));
    }
}
