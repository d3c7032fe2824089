//! Text for messages and dumps: scene strings, file names and numbers made safe to print.
//!
//! Whatever a scene file or a file name contains reaches terminals and one-line formats (error
//! messages, the `raytree v1` header). Control characters there could set a terminal's title
//! or colours, or split a line in two, so [`printable`] writes them as Rust escapes (`\u{1b}`,
//! `\n`), the spelling the lexer already uses for a stray control character. Other characters,
//! accented letters included, are kept. Bytes that are not UTF-8 are shown as `\xNN`.

use std::borrow::Cow;
use std::path::Path;

/// `s` with every control character (C0, DEL and C1) escaped as `char::escape_default` spells it;
/// borrowed when there is none.
pub fn printable(s: &str) -> Cow<'_, str> {
    if !s.chars().any(char::is_control) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    push_printable(&mut out, s);
    Cow::Owned(out)
}

fn push_printable(out: &mut String, s: &str) {
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
}

/// Bytes as [`printable`] text: UTF-8 runs as text (control characters escaped), every other
/// byte as `\xNN` (a Latin-1 `é` in a file name shows as `\xE9`).
pub fn printable_bytes(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len());
    for chunk in bytes.utf8_chunks() {
        push_printable(&mut out, chunk.valid());
        for b in chunk.invalid() {
            out.push_str(&format!("\\x{b:02X}"));
        }
    }
    out
}

/// A path for a message: its bytes as [`printable_bytes`] shows them (on Unix a path is bytes,
/// not necessarily UTF-8).
pub fn printable_path(path: &Path) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        printable_bytes(path.as_os_str().as_bytes())
    }
    #[cfg(not(unix))]
    {
        printable(&path.to_string_lossy()).into_owned()
    }
}

/// A number for a message: as Rust prints it, or in scientific notation when that is long
/// (`1e300`, not a 301-digit integer; `1e-300`, not three hundred zeros).
pub fn number(x: f64) -> String {
    let plain = x.to_string();
    if plain.len() > 16 {
        format!("{x:e}")
    } else {
        plain
    }
}

/// Makes a library's message fit ours: one line, lowercase start (unless it starts with an
/// acronym such as "PNG"), no trailing full stop.
pub(crate) fn tidy(message: &str) -> String {
    let one_line = message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    let trimmed = one_line.trim_end_matches('.');
    let mut chars = trimmed.chars();
    match (chars.next(), chars.next()) {
        (Some(first), second) if !second.is_some_and(char::is_uppercase) => first
            .to_lowercase()
            .chain(trimmed[first.len_utf8()..].chars())
            .collect(),
        _ => trimmed.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        // A terminal title sequence and a colour change, as a scene could hide in a string.
        assert_eq!(
            printable("\u{1b}]0;PWNED\u{7}\u{1b}[31m"),
            "\\u{1b}]0;PWNED\\u{7}\\u{1b}[31m"
        );
        assert_eq!(printable("a\nb\tc\rd"), "a\\nb\\tc\\rd");
        // DEL and a C1 control (CSI as one code point) are controls too.
        assert_eq!(printable("x\u{7f}\u{9b}y"), "x\\u{7f}\\u{9b}y");
        // Printable text, accents and backslashes are untouched and not copied.
        assert!(matches!(
            printable("tête\\n.png"),
            Cow::Borrowed("tête\\n.png")
        ));
    }

    #[test]
    fn bytes_that_are_not_utf8_show_as_hex() {
        assert_eq!(printable_bytes(b"t\xe9.png"), "t\\xE9.png");
        assert_eq!(printable_bytes("té\u{1b}".as_bytes()), "té\\u{1b}");
        assert_eq!(printable_bytes(b"\xff\xfe"), "\\xFF\\xFE");
        assert_eq!(printable_bytes(b""), "");
    }

    #[cfg(unix)]
    #[test]
    fn paths_are_shown_by_their_bytes() {
        use std::os::unix::ffi::OsStrExt;
        let p = Path::new(std::ffi::OsStr::from_bytes(b"dir/t\xe9\n.png"));
        assert_eq!(printable_path(p), "dir/t\\xE9\\n.png");
    }

    #[test]
    fn tidy_makes_one_lowercase_line() {
        assert_eq!(tidy("Invalid PNG signature."), "invalid PNG signature");
        assert_eq!(tidy("PNG is broken"), "PNG is broken");
        assert_eq!(
            tidy("No such file or directory (os error 2)"),
            "no such file or directory (os error 2)"
        );
        assert_eq!(
            tidy("First line.\n  Second line.\n"),
            "first line.; Second line"
        );
        assert_eq!(tidy(""), "");
    }

    #[test]
    fn numbers_stay_short() {
        assert_eq!(number(1e300), "1e300");
        assert_eq!(number(-1e300), "-1e300");
        assert_eq!(number(1e-300), "1e-300");
        assert_eq!(number(3.0), "3");
        assert_eq!(number(2.5), "2.5");
        assert_eq!(number(123456789.0), "123456789");
        // 0.1 + 0.2 prints 17 significant digits in either notation.
        assert_eq!(number(0.1 + 0.2), "3.0000000000000004e-1");
    }
}
