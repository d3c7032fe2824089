//! The bytes a client's terminal sends, decoded into the crossterm events the stepper's key map
//! and mouse handling read. Over SSH there is no terminal on the server side for crossterm to
//! read from, so the sequences are decoded here: keys (UTF-8 characters, control characters, CSI
//! and SS3 sequences with modifiers), SGR mouse reports, and a lone Esc.
//!
//! A sequence may arrive split over several packets: the undecoded tail is kept for the next
//! packet. An Esc with nothing after it is either the Esc key or the start of a sequence whose
//! rest is still on its way; the caller asks [`Decoder::flush`] after a short pause
//! ([`ESC_WAIT`]) to settle it as the Esc key. Bytes that make no sense are skipped, and the tail
//! kept is bounded, so garbage costs nothing but its reading.

use std::time::Duration;

use ratatui::crossterm::event::{
    Event, KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};

/// How long an Esc waits for the rest of a sequence before it counts as the Esc key (terminals
/// send a whole sequence in one write; over a slow link its parts arrive within milliseconds).
pub const ESC_WAIT: Duration = Duration::from_millis(40);

/// The longest undecoded tail kept: no key or mouse sequence is longer.
const MAX_PENDING: usize = 64;

/// The decoder's state: the bytes of an unfinished sequence.
#[derive(Default)]
pub struct Decoder {
    pending: Vec<u8>,
}

/// What decoding the start of the input found.
enum Step {
    /// An event (or nothing, for skipped bytes) and how many bytes it took.
    Done(Option<Event>, usize),
    /// The sequence is not complete yet.
    Incomplete,
}

impl Decoder {
    pub fn new() -> Decoder {
        Decoder::default()
    }

    /// Decodes `bytes` (appended to any unfinished sequence) into events.
    pub fn feed(&mut self, bytes: &[u8], out: &mut Vec<Event>) {
        self.pending.extend_from_slice(bytes);
        let mut at = 0;
        while at < self.pending.len() {
            match decode(&self.pending[at..]) {
                Step::Done(ev, n) => {
                    out.extend(ev);
                    at += n;
                }
                Step::Incomplete => break,
            }
        }
        self.pending.drain(..at);
        if self.pending.len() > MAX_PENDING {
            // No sequence is this long: it is garbage, dropped whole.
            self.pending.clear();
        }
    }

    /// Whether an unfinished sequence waits for more bytes (the caller then calls [`flush`]
    /// after [`ESC_WAIT`] if none came).
    ///
    /// [`flush`]: Decoder::flush
    pub fn waiting(&self) -> bool {
        !self.pending.is_empty()
    }

    /// No more bytes came: a lone Esc is the Esc key (Alt+key when a key follows it); any other
    /// unfinished sequence is dropped.
    pub fn flush(&mut self, out: &mut Vec<Event>) {
        if self.pending.first() == Some(&0x1b) {
            match self.pending.len() {
                1 => out.push(key(KeyCode::Esc, KeyModifiers::NONE)),
                // `ESC [` or `ESC O` cut short: Alt+[ or Alt+O.
                2 => out.push(key(
                    KeyCode::Char(self.pending[1] as char),
                    KeyModifiers::ALT,
                )),
                _ => {}
            }
        }
        self.pending.clear();
    }
}

fn key(code: KeyCode, modifiers: KeyModifiers) -> Event {
    Event::Key(KeyEvent::new(code, modifiers))
}

/// A character typed, with Shift for upper case letters as crossterm reports them.
fn char_key(c: char, extra: KeyModifiers) -> Event {
    let shift = if c.is_uppercase() {
        KeyModifiers::SHIFT
    } else {
        KeyModifiers::NONE
    };
    key(KeyCode::Char(c), shift | extra)
}

/// Decodes one event at the start of `b` (never empty).
fn decode(b: &[u8]) -> Step {
    match b[0] {
        0x1b => decode_escape(b),
        b'\r' | b'\n' => Step::Done(Some(key(KeyCode::Enter, KeyModifiers::NONE)), 1),
        b'\t' => Step::Done(Some(key(KeyCode::Tab, KeyModifiers::NONE)), 1),
        0x7f | 0x08 => Step::Done(Some(key(KeyCode::Backspace, KeyModifiers::NONE)), 1),
        0 => Step::Done(Some(key(KeyCode::Char(' '), KeyModifiers::CONTROL)), 1),
        c @ 0x01..=0x1a => Step::Done(
            Some(key(
                KeyCode::Char((c - 1 + b'a') as char),
                KeyModifiers::CONTROL,
            )),
            1,
        ),
        0x1c..=0x1f => Step::Done(None, 1),
        _ => match decode_utf8(b) {
            Some(Ok((c, n))) => Step::Done(Some(char_key(c, KeyModifiers::NONE)), n),
            Some(Err(n)) => Step::Done(None, n),
            None => Step::Incomplete,
        },
    }
}

/// The UTF-8 character at the start of `b`: `Ok((char, length))`, `Err(bytes to skip)` for an
/// invalid one, `None` when it is cut short.
fn decode_utf8(b: &[u8]) -> Option<Result<(char, usize), usize>> {
    let len = match b[0] {
        0x00..=0x7f => 1,
        0xc2..=0xdf => 2,
        0xe0..=0xef => 3,
        0xf0..=0xf4 => 4,
        _ => return Some(Err(1)),
    };
    if b.len() < len {
        // Only continuation bytes may follow; a wrong one is garbage now, not later.
        if b[1..].iter().any(|&c| c & 0xc0 != 0x80) {
            return Some(Err(1));
        }
        return None;
    }
    match std::str::from_utf8(&b[..len]) {
        Ok(s) => Some(Ok((s.chars().next().unwrap_or(' '), len))),
        Err(_) => Some(Err(1)),
    }
}

/// An escape sequence: CSI (`ESC [`), SS3 (`ESC O`), Alt+key (`ESC` key), or Esc itself when
/// another Esc follows.
fn decode_escape(b: &[u8]) -> Step {
    let Some(&second) = b.get(1) else {
        return Step::Incomplete;
    };
    match second {
        b'[' => decode_csi(b),
        b'O' => {
            let Some(&fin) = b.get(2) else {
                return Step::Incomplete;
            };
            let code = match fin {
                b'A' => KeyCode::Up,
                b'B' => KeyCode::Down,
                b'C' => KeyCode::Right,
                b'D' => KeyCode::Left,
                b'H' => KeyCode::Home,
                b'F' => KeyCode::End,
                b'P'..=b'S' => KeyCode::F(fin - b'P' + 1),
                _ => return Step::Done(None, 3),
            };
            Step::Done(Some(key(code, KeyModifiers::NONE)), 3)
        }
        0x1b => Step::Done(Some(key(KeyCode::Esc, KeyModifiers::NONE)), 1),
        _ => match decode(&b[1..]) {
            Step::Done(Some(Event::Key(mut k)), n) => {
                k.modifiers |= KeyModifiers::ALT;
                Step::Done(Some(Event::Key(k)), n + 1)
            }
            Step::Done(_, n) => Step::Done(None, n + 1),
            Step::Incomplete => Step::Incomplete,
        },
    }
}

/// `ESC [ params final`: cursor keys, Home/End, the `~` keys, Shift+Tab, SGR mouse reports.
fn decode_csi(b: &[u8]) -> Step {
    // Parameter and intermediate bytes run to the final byte (0x40..=0x7e).
    let Some(end) = b[2..].iter().position(|c| (0x40..=0x7e).contains(c)) else {
        if b[2..].iter().all(|c| (0x20..=0x3f).contains(c)) {
            return Step::Incomplete;
        }
        // A byte that cannot be in a sequence: skip the introducer, decode the rest anew.
        return Step::Done(None, 2);
    };
    let len = 2 + end + 1;
    let params = &b[2..2 + end];
    let fin = b[2 + end];
    if b[2..2 + end].iter().any(|c| !(0x20..=0x3f).contains(c)) {
        return Step::Done(None, 2);
    }
    if params.first() == Some(&b'<') && (fin == b'M' || fin == b'm') {
        return Step::Done(sgr_mouse(&params[1..], fin == b'M'), len);
    }
    let nums: Vec<u16> = std::str::from_utf8(params)
        .unwrap_or("")
        .split(';')
        .map(|p| p.parse().unwrap_or(0))
        .collect();
    // `1;5A`: the second number is 1 + the modifier bits (Shift 1, Alt 2, Ctrl 4).
    let mods = modifiers(nums.get(1).copied().unwrap_or(1));
    let code = match fin {
        b'A' => KeyCode::Up,
        b'B' => KeyCode::Down,
        b'C' => KeyCode::Right,
        b'D' => KeyCode::Left,
        b'H' => KeyCode::Home,
        b'F' => KeyCode::End,
        b'Z' => return Step::Done(Some(key(KeyCode::BackTab, KeyModifiers::SHIFT)), len),
        b'~' => match nums.first().copied().unwrap_or(0) {
            1 | 7 => KeyCode::Home,
            2 => KeyCode::Insert,
            3 => KeyCode::Delete,
            4 | 8 => KeyCode::End,
            5 => KeyCode::PageUp,
            6 => KeyCode::PageDown,
            _ => return Step::Done(None, len),
        },
        _ => return Step::Done(None, len),
    };
    Step::Done(Some(key(code, mods)), len)
}

fn modifiers(n: u16) -> KeyModifiers {
    let bits = n.saturating_sub(1);
    let mut m = KeyModifiers::NONE;
    if bits & 1 != 0 {
        m |= KeyModifiers::SHIFT;
    }
    if bits & 2 != 0 {
        m |= KeyModifiers::ALT;
    }
    if bits & 4 != 0 {
        m |= KeyModifiers::CONTROL;
    }
    m
}

/// An SGR mouse report `ESC [ < button ; column ; row M|m` (1-based cells; `m` is a release).
fn sgr_mouse(params: &[u8], press: bool) -> Option<Event> {
    let s = std::str::from_utf8(params).ok()?;
    let mut it = s.split(';').map(|p| p.parse::<u16>().ok());
    let (cb, cx, cy) = (it.next()??, it.next()??, it.next()??);
    if it.next().is_some() || cx == 0 || cy == 0 {
        return None;
    }
    let mut modifiers = KeyModifiers::NONE;
    if cb & 4 != 0 {
        modifiers |= KeyModifiers::SHIFT;
    }
    if cb & 8 != 0 {
        modifiers |= KeyModifiers::ALT;
    }
    if cb & 16 != 0 {
        modifiers |= KeyModifiers::CONTROL;
    }
    let button = match cb & 3 {
        0 => MouseButton::Left,
        1 => MouseButton::Middle,
        _ => MouseButton::Right,
    };
    let kind = if cb & 64 != 0 {
        match cb & 3 {
            0 => MouseEventKind::ScrollUp,
            1 => MouseEventKind::ScrollDown,
            2 => MouseEventKind::ScrollLeft,
            _ => MouseEventKind::ScrollRight,
        }
    } else if cb & 32 != 0 {
        if cb & 3 == 3 {
            MouseEventKind::Moved
        } else {
            MouseEventKind::Drag(button)
        }
    } else if press {
        MouseEventKind::Down(button)
    } else {
        MouseEventKind::Up(button)
    };
    Some(Event::Mouse(MouseEvent {
        kind,
        column: cx - 1,
        row: cy - 1,
        modifiers,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(chunks: &[&[u8]]) -> Vec<Event> {
        let mut d = Decoder::new();
        let mut out = Vec::new();
        for c in chunks {
            d.feed(c, &mut out);
        }
        out
    }

    fn k(code: KeyCode, m: KeyModifiers) -> Event {
        key(code, m)
    }

    #[test]
    fn plain_keys_and_control_characters() {
        let none = KeyModifiers::NONE;
        assert_eq!(
            all(&[b"aZ\r\t\x7f\x03 "]),
            vec![
                k(KeyCode::Char('a'), none),
                k(KeyCode::Char('Z'), KeyModifiers::SHIFT),
                k(KeyCode::Enter, none),
                k(KeyCode::Tab, none),
                k(KeyCode::Backspace, none),
                k(KeyCode::Char('c'), KeyModifiers::CONTROL),
                k(KeyCode::Char(' '), none),
            ]
        );
    }

    #[test]
    fn cursor_keys_with_and_without_modifiers() {
        let none = KeyModifiers::NONE;
        assert_eq!(
            all(&[b"\x1b[A\x1bOB\x1b[1;2C\x1b[1;5D\x1b[5~\x1b[6~\x1b[H\x1b[4~\x1b[Z"]),
            vec![
                k(KeyCode::Up, none),
                k(KeyCode::Down, none),
                k(KeyCode::Right, KeyModifiers::SHIFT),
                k(KeyCode::Left, KeyModifiers::CONTROL),
                k(KeyCode::PageUp, none),
                k(KeyCode::PageDown, none),
                k(KeyCode::Home, none),
                k(KeyCode::End, none),
                k(KeyCode::BackTab, KeyModifiers::SHIFT),
            ]
        );
    }

    #[test]
    fn a_sequence_split_over_packets_is_one_key() {
        // Every split point of a cursor key, a mouse report and a two-byte character.
        let whole: &[u8] = b"\x1b[1;2A\x1b[<0;10;5M\xc3\xa9";
        let expected = all(&[whole]);
        assert_eq!(expected.len(), 3);
        for cut in 1..whole.len() {
            assert_eq!(
                all(&[&whole[..cut], &whole[cut..]]),
                expected,
                "split at {cut}"
            );
        }
    }

    #[test]
    fn a_lone_esc_is_the_esc_key_once_nothing_follows() {
        let mut d = Decoder::new();
        let mut out = Vec::new();
        d.feed(b"\x1b", &mut out);
        assert!(out.is_empty() && d.waiting());
        d.flush(&mut out);
        assert_eq!(out, vec![k(KeyCode::Esc, KeyModifiers::NONE)]);
        assert!(!d.waiting());
        // Two Escs: the first is a key at once.
        out.clear();
        d.feed(b"\x1b\x1b", &mut out);
        assert_eq!(out, vec![k(KeyCode::Esc, KeyModifiers::NONE)]);
        // Esc then a letter: Alt+letter.
        out.clear();
        let mut d = Decoder::new();
        d.feed(b"\x1bq", &mut out);
        assert_eq!(out, vec![k(KeyCode::Char('q'), KeyModifiers::ALT)]);
    }

    #[test]
    fn sgr_mouse_reports() {
        let m = |kind, column, row| {
            Event::Mouse(MouseEvent {
                kind,
                column,
                row,
                modifiers: KeyModifiers::NONE,
            })
        };
        assert_eq!(
            all(&[b"\x1b[<0;10;5M\x1b[<0;10;5m\x1b[<64;1;1M\x1b[<65;2;3M\x1b[<35;4;4M"]),
            vec![
                m(MouseEventKind::Down(MouseButton::Left), 9, 4),
                m(MouseEventKind::Up(MouseButton::Left), 9, 4),
                m(MouseEventKind::ScrollUp, 0, 0),
                m(MouseEventKind::ScrollDown, 1, 2),
                m(MouseEventKind::Moved, 3, 3),
            ]
        );
    }

    #[test]
    fn garbage_is_skipped_and_what_follows_it_still_decodes() {
        let mut d = Decoder::new();
        let mut out = Vec::new();
        d.feed(b"\xff\xfe\x1b[<;;M\x1b[99999999999999~\x1b[\x01", &mut out);
        d.feed(&[0x1b, b'['].repeat(200), &mut out);
        d.feed(
            &b"\x1b["
                .iter()
                .chain(&[b'1'; 100])
                .copied()
                .collect::<Vec<_>>(),
            &mut out,
        );
        assert!(d.pending.len() <= MAX_PENDING);
        d.flush(&mut out);
        out.clear();
        d.feed(b"j", &mut out);
        assert_eq!(out, vec![k(KeyCode::Char('j'), KeyModifiers::NONE)]);
    }
}
