//! The 16-colour mode's writer: crossterm writes even the 16 named colours as 256-colour
//! selections (`ESC[38;5;1m` for dark red), which a terminal of 16 colours does not understand.
//! In that mode the stepper's output goes through [`Sgr16`], which rewrites such selections of
//! colours 0-15 into the original ANSI codes (`30`-`37`, `90`-`97`, and `40`-`47`, `100`-`107` for
//! backgrounds) and passes every other byte through unchanged.
//!
//! It buffers until `flush`, which ratatui calls once per frame, so an escape sequence is never
//! split between two rewrites.

use std::io::{self, Write};

/// A writer that rewrites 256-colour selections of the 16 ANSI colours on flush (see the module
/// docs); with `enabled` false it only buffers.
pub struct Sgr16<W: Write> {
    inner: W,
    enabled: bool,
    buf: Vec<u8>,
}

impl<W: Write> Sgr16<W> {
    pub fn new(inner: W, enabled: bool) -> Self {
        Sgr16 {
            inner,
            enabled,
            buf: Vec::new(),
        }
    }
}

impl<W: Write> Write for Sgr16<W> {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(data);
        Ok(data.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.enabled {
            let out = rewrite(&self.buf);
            self.inner.write_all(&out)?;
        } else {
            self.inner.write_all(&self.buf)?;
        }
        self.buf.clear();
        self.inner.flush()
    }
}

impl<W: Write> Drop for Sgr16<W> {
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

/// `bytes` with every SGR sequence (`ESC [ params m`) rewritten by [`sgr_params`].
pub fn rewrite(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == 0x1b && bytes.get(i + 1) == Some(&b'[') {
            // The parameters run to the final byte (0x40..=0x7e); only `m` is SGR.
            let start = i + 2;
            let end = bytes[start..]
                .iter()
                .position(|b| (0x40..=0x7e).contains(b))
                .map(|p| start + p);
            if let Some(end) = end {
                if bytes[end] == b'm' {
                    if let Ok(params) = std::str::from_utf8(&bytes[start..end]) {
                        out.extend_from_slice(b"\x1b[");
                        out.extend_from_slice(sgr_params(params).as_bytes());
                        out.push(b'm');
                        i = end + 1;
                        continue;
                    }
                }
                out.extend_from_slice(&bytes[i..=end]);
                i = end + 1;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    out
}

/// One SGR parameter list with `38;5;N` and `48;5;N` for `N < 16` replaced by the ANSI codes.
fn sgr_params(params: &str) -> String {
    let p: Vec<&str> = params.split(';').collect();
    let mut out: Vec<String> = Vec::with_capacity(p.len());
    let mut k = 0;
    while k < p.len() {
        if (p[k] == "38" || p[k] == "48") && p.get(k + 1) == Some(&"5") {
            if let Some(n) = p.get(k + 2).and_then(|n| n.parse::<u8>().ok()) {
                if n < 16 {
                    let fg = p[k] == "38";
                    let code = match (fg, n < 8) {
                        (true, true) => 30 + n as u16,
                        (true, false) => 90 + (n - 8) as u16,
                        (false, true) => 40 + n as u16,
                        (false, false) => 100 + (n - 8) as u16,
                    };
                    out.push(code.to_string());
                } else {
                    out.extend(p[k..k + 3].iter().map(|s| s.to_string()));
                }
                k += 3;
                continue;
            }
        }
        // A 24-bit colour's five parameters are kept whole (its components are not codes).
        if (p[k] == "38" || p[k] == "48") && p.get(k + 1) == Some(&"2") && k + 4 < p.len() {
            out.extend(p[k..k + 5].iter().map(|s| s.to_string()));
            k += 5;
            continue;
        }
        out.push(p[k].to_string());
        k += 1;
    }
    out.join(";")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rw(s: &str) -> String {
        String::from_utf8(rewrite(s.as_bytes())).unwrap()
    }

    #[test]
    fn named_colours_become_ansi_codes() {
        // Foreground and background, dark (0-7) and bright (8-15), alone and combined.
        assert_eq!(rw("\x1b[38;5;1m"), "\x1b[31m");
        assert_eq!(rw("\x1b[38;5;0m"), "\x1b[30m");
        assert_eq!(rw("\x1b[38;5;7m"), "\x1b[37m");
        assert_eq!(rw("\x1b[38;5;8m"), "\x1b[90m");
        assert_eq!(rw("\x1b[38;5;15m"), "\x1b[97m");
        assert_eq!(rw("\x1b[48;5;3m"), "\x1b[43m");
        assert_eq!(rw("\x1b[48;5;12m"), "\x1b[104m");
        assert_eq!(rw("\x1b[38;5;1;48;5;12m"), "\x1b[31;104m");
        assert_eq!(rw("\x1b[1;38;5;9;4m"), "\x1b[1;91;4m");
    }

    #[test]
    fn everything_else_passes_through() {
        for s in [
            "plain text ▀▄ é",
            "\x1b[38;5;16m",        // the 256-colour cube
            "\x1b[48;5;255m",       // the grey ramp
            "\x1b[38;2;1;5;9m",     // 24-bit: its components are not palette indices
            "\x1b[39;49m",          // defaults
            "\x1b[0m",              // reset
            "\x1b[12;5H",           // cursor position (ends in H, not m)
            "\x1b[?1049h\x1b[?25l", // private modes
            "\x1b[2J",              // clear
            "\x1b[38;5m",           // truncated parameter list
            "\x1b[",                // an unfinished sequence at the end
        ] {
            assert_eq!(rw(s), s, "{s:?}");
        }
        // Sequences among text keep the text around them.
        assert_eq!(
            rw("a\x1b[5;10Hb\x1b[38;5;2mc\x1b[0md"),
            "a\x1b[5;10Hb\x1b[32mc\x1b[0md"
        );
    }

    #[test]
    fn the_writer_rewrites_on_flush_only_when_enabled() {
        let mut on = Sgr16::new(Vec::new(), true);
        // A sequence split over two writes (as a formatter may write it) is still rewritten.
        on.write_all(b"\x1b[38;").unwrap();
        on.write_all(b"5;4mx").unwrap();
        on.flush().unwrap();
        assert_eq!(on.inner, b"\x1b[34mx");
        let mut off = Sgr16::new(Vec::new(), false);
        off.write_all(b"\x1b[38;5;4mx").unwrap();
        off.flush().unwrap();
        assert_eq!(off.inner, b"\x1b[38;5;4mx");
    }
}
