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

/// Significant digits [`significant`] prints by default: as many as C's `%g`, enough to tell
/// apart the quantities the lessons compare, few enough to read at 80 columns.
pub const SIGNIFICANT_DIGITS: usize = 6;

/// `x` rounded to `digits` significant digits (at least 1), trailing zeros dropped, in scientific
/// notation when its decimal exponent is below -4 or at least `digits` (the rule of C's `%g`):
/// `0.5`, `123.457`, `1e-16`, `1.5e8`. A tiny number such as a self-hit's `t` therefore reads as
/// itself instead of `0.000000`. Zero of either sign prints `0`; NaN and infinities print
/// `nan`, `inf`, `-inf`.
pub fn significant(x: f64, digits: usize) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let digits = digits.max(1);
    // The exponent after rounding: 9.9999996 rounds to 1.00000e1, so it prints as 10.
    let sci = format!("{x:.*e}", digits - 1);
    let (mantissa, exp) = sci
        .split_once('e')
        .expect("`{:e}` always writes an exponent");
    let exp: i32 = exp.parse().expect("`{:e}` writes a decimal exponent");
    if exp < -4 || exp >= digits as i32 {
        format!("{}e{exp}", trim_zeros(mantissa))
    } else {
        let decimals = (digits as i32 - 1 - exp) as usize;
        trim_zeros(&format!("{x:.decimals$}")).to_string()
    }
}

/// `1.500` → `1.5`, `2.000` → `2`; an integer is left alone.
fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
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

    #[test]
    fn significant_digits_follow_the_rule_of_percent_g() {
        // Expected strings written by hand from C's printf("%g") (checked with python3's
        // "%g" % x), with Rust's exponent spelling (no `+`, no padding).
        let six = |x| significant(x, SIGNIFICANT_DIGITS);
        assert_eq!(six(1e-16), "1e-16");
        assert_eq!(six(1.234e-16), "1.234e-16");
        assert_eq!(six(-2.5e-7), "-2.5e-7");
        assert_eq!(six(0.0001), "0.0001");
        assert_eq!(six(0.00012345678), "0.000123457");
        assert_eq!(six(0.5), "0.5");
        assert_eq!(six(1.0), "1");
        assert_eq!(six(-3.0), "-3");
        assert_eq!(six(123.456789), "123.457");
        assert_eq!(six(999999.0), "999999");
        assert_eq!(six(1234567.0), "1.23457e6");
        assert_eq!(six(1.5e8), "1.5e8");
        // Rounding carries into the exponent: 9.9999996 has six significant digits 10.0000.
        assert_eq!(six(9.9999996), "10");
        assert_eq!(six(0.000099999996), "0.0001");
        assert_eq!(six(99999.96), "100000");
        assert_eq!(six(999999.6), "1e6");
        assert_eq!(six(0.0), "0");
        assert_eq!(six(-0.0), "0");
        assert_eq!(six(f64::NAN), "nan");
        assert_eq!(six(f64::NEG_INFINITY), "-inf");
        assert_eq!(significant(std::f64::consts::PI, 3), "3.14");
        assert_eq!(significant(std::f64::consts::PI, 0), "3");
        assert_eq!(significant(1.0 / 3.0, 17), "0.33333333333333331");
    }
}
