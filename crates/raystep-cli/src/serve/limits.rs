//! What one client may cost: the count of sessions (in all and per address), the input rate, and
//! the largest screen drawn.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The largest pty drawn: a larger window is drawn at this size (in its top left corner). It
/// bounds a frame's bytes and the preview's pixels.
pub const MAX_COLS: u16 = 320;
pub const MAX_ROWS: u16 = 120;

/// Input events a session may send in a burst, and per second after that: far above typing or a
/// held-down key (30 a second) and a mouse dragged across the screen; a client that sends more
/// (a paste of a file, a flood) loses the excess instead of keeping the server busy.
pub const INPUT_BURST: f64 = 200.0;
pub const INPUT_PER_SECOND: f64 = 100.0;

/// A token bucket: `take` succeeds while tokens are left; they come back at a steady rate up to
/// the burst size. Time is passed in, so it is tested without sleeping.
pub struct TokenBucket {
    tokens: f64,
    burst: f64,
    per_second: f64,
    last: Instant,
}

impl TokenBucket {
    pub fn new(burst: f64, per_second: f64, now: Instant) -> TokenBucket {
        TokenBucket {
            tokens: burst,
            burst,
            per_second,
            last: now,
        }
    }

    pub fn take(&mut self, now: Instant) -> bool {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = now;
        self.tokens = (self.tokens + dt * self.per_second).min(self.burst);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// Why a session was refused.
#[derive(Debug, PartialEq, Eq)]
pub enum Refusal {
    Full(usize),
    PerAddress(usize),
}

impl Refusal {
    /// The line the refused client sees.
    pub fn message(&self) -> String {
        match self {
            Refusal::Full(n) => {
                format!("raystep: the server is full ({n} sessions); try again later")
            }
            Refusal::PerAddress(n) => format!(
                "raystep: too many sessions from your address ({n}); close one and try again"
            ),
        }
    }
}

/// The live sessions, in all and per client address. A [`Seat`] holds one place until dropped.
#[derive(Clone)]
pub struct Seats {
    inner: Arc<Mutex<SeatCount>>,
    max: usize,
    per_ip: usize,
}

#[derive(Default)]
struct SeatCount {
    total: usize,
    by_ip: HashMap<IpAddr, usize>,
}

/// One place taken; given back when dropped.
pub struct Seat {
    seats: Seats,
    ip: IpAddr,
}

impl Seats {
    pub fn new(max: usize, per_ip: usize) -> Seats {
        Seats {
            inner: Arc::default(),
            max,
            per_ip,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, SeatCount> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Takes a place for a session from `ip`, or says why there is none.
    pub fn take(&self, ip: IpAddr) -> Result<Seat, Refusal> {
        let mut c = self.lock();
        if c.total >= self.max {
            return Err(Refusal::Full(self.max));
        }
        let mine = c.by_ip.entry(ip).or_insert(0);
        if *mine >= self.per_ip {
            return Err(Refusal::PerAddress(self.per_ip));
        }
        *mine += 1;
        c.total += 1;
        Ok(Seat {
            seats: self.clone(),
            ip,
        })
    }

    /// Sessions live now.
    pub fn count(&self) -> usize {
        self.lock().total
    }
}

impl Drop for Seat {
    fn drop(&mut self) {
        let mut c = self.seats.lock();
        c.total -= 1;
        if let Some(n) = c.by_ip.get_mut(&self.ip) {
            *n -= 1;
            if *n == 0 {
                c.by_ip.remove(&self.ip);
            }
        }
    }
}

/// A pty size as drawn: at least 1x1, at most [`MAX_COLS`] x [`MAX_ROWS`].
pub fn clamp_size(cols: u32, rows: u32) -> (u16, u16) {
    (
        cols.clamp(1, MAX_COLS as u32) as u16,
        rows.clamp(1, MAX_ROWS as u32) as u16,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn the_bucket_allows_a_burst_then_the_steady_rate() {
        let t0 = Instant::now();
        let mut b = TokenBucket::new(3.0, 2.0, t0);
        assert!(b.take(t0) && b.take(t0) && b.take(t0));
        assert!(!b.take(t0));
        // Half a second at 2 a second: one more.
        let t1 = t0 + Duration::from_millis(500);
        assert!(b.take(t1));
        assert!(!b.take(t1));
        // A long pause refills only up to the burst.
        let t2 = t1 + Duration::from_secs(60);
        assert_eq!((0..10).filter(|_| b.take(t2)).count(), 3);
    }

    #[test]
    fn seats_are_counted_in_all_and_per_address_and_given_back() {
        let seats = Seats::new(3, 2);
        let a: IpAddr = "127.0.0.1".parse().unwrap();
        let b: IpAddr = "127.0.0.2".parse().unwrap();
        let s1 = seats.take(a).unwrap();
        let _s2 = seats.take(a).unwrap();
        assert_eq!(seats.take(a).err(), Some(Refusal::PerAddress(2)));
        let _s3 = seats.take(b).unwrap();
        assert_eq!(seats.take(b).err(), Some(Refusal::Full(3)));
        assert_eq!(seats.count(), 3);
        drop(s1);
        assert_eq!(seats.count(), 2);
        assert!(seats.take(a).is_ok());
    }

    #[test]
    fn sizes_are_clamped() {
        assert_eq!(clamp_size(0, 0), (1, 1));
        assert_eq!(clamp_size(80, 24), (80, 24));
        assert_eq!(clamp_size(100_000, 100_000), (MAX_COLS, MAX_ROWS));
    }
}
