//! What one client may cost: the connections it may open (at once and per second, in all and per
//! address), the count of sessions (in all and per address), the input rate, and the largest
//! screen drawn.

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

    /// The tokens there would be at `now` (nothing taken).
    fn tokens_at(&self, now: Instant) -> f64 {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        (self.tokens + dt * self.per_second).min(self.burst)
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

/// Which connections are let in before their SSH handshake: at most `max_open` at once in all, and
/// per address at most `per_address_open` at once and a burst of `per_address_burst` new ones, then
/// one a second. Without the per-address limits one client opening connections and never finishing
/// their handshakes would hold every handshake slot and lock the class out.
#[derive(Clone)]
pub struct Admission {
    inner: Arc<Mutex<Admitted>>,
    max_open: usize,
    per_address_open: usize,
    per_address_burst: f64,
}

/// New connections from one address per second once its burst is spent.
pub const CONNECTIONS_PER_SECOND: f64 = 1.0;

/// Addresses remembered before those whose bucket is full again and that have nothing open are
/// forgotten (bounds the map when connections come from many addresses).
const REMEMBERED_ADDRESSES: usize = 4096;

#[derive(Default)]
struct Admitted {
    open: usize,
    by_ip: HashMap<IpAddr, Address>,
    /// The map's size at which it is pruned next: doubled past what a pruning keeps, so that
    /// pruning costs amortised constant time per connection.
    prune_at: usize,
    /// Refusing every connection since the last one let in (logged once).
    refusing_all: bool,
}

struct Address {
    open: usize,
    bucket: TokenBucket,
    /// Refused since its last admitted connection (so a flood is logged once, not per connect).
    refusing: bool,
}

/// Why a connection was dropped before its handshake.
#[derive(Debug, PartialEq, Eq)]
pub enum Dropped {
    /// `n` connections open in all.
    ServerBusy(usize),
    /// `n` connections open from this address.
    AddressBusy(usize),
    /// New connections from this address come faster than the rate.
    AddressTooFast,
}

impl Dropped {
    pub fn describe(&self) -> String {
        match self {
            Dropped::ServerBusy(n) => format!("too many connections ({n} open)"),
            Dropped::AddressBusy(n) => format!("{n} connections open from its address"),
            Dropped::AddressTooFast => "new connections from its address come too fast".to_string(),
        }
    }
}

/// One admitted connection; its place is given back when dropped.
pub struct Admit {
    admission: Admission,
    ip: IpAddr,
}

impl Admission {
    /// Limits derived from the session limits: a whole class behind one address (sessions per
    /// address raised for it) may connect at once, reconnects included.
    pub fn for_sessions(max_sessions: usize, max_per_ip: usize, spare: usize) -> Admission {
        Admission {
            inner: Arc::default(),
            max_open: max_sessions + spare,
            per_address_open: max_per_ip + spare.min(4),
            per_address_burst: (2 * max_per_ip).max(8) as f64,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Admitted> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Lets a connection from `ip` in, or says why not. `Err((why, first))`: `first` is true for
    /// the first refusal of an address since it was last let in (the one worth a log line).
    pub fn admit(&self, ip: IpAddr, now: Instant) -> Result<Admit, (Dropped, bool)> {
        let mut a = self.lock();
        if a.by_ip.len() >= a.prune_at.max(REMEMBERED_ADDRESSES) {
            let burst = self.per_address_burst;
            a.by_ip
                .retain(|_, s| s.open > 0 || s.bucket.tokens_at(now) < burst);
            a.prune_at = 2 * a.by_ip.len();
        }
        if a.open >= self.max_open {
            let first = !a.refusing_all;
            a.refusing_all = true;
            return Err((Dropped::ServerBusy(a.open), first));
        }
        a.refusing_all = false;
        let s = a.by_ip.entry(ip).or_insert_with(|| Address {
            open: 0,
            bucket: TokenBucket::new(self.per_address_burst, CONNECTIONS_PER_SECOND, now),
            refusing: false,
        });
        let why = if s.open >= self.per_address_open {
            Some(Dropped::AddressBusy(s.open))
        } else if !s.bucket.take(now) {
            Some(Dropped::AddressTooFast)
        } else {
            None
        };
        if let Some(why) = why {
            let first = !s.refusing;
            s.refusing = true;
            return Err((why, first));
        }
        s.open += 1;
        s.refusing = false;
        a.open += 1;
        Ok(Admit {
            admission: self.clone(),
            ip,
        })
    }

    /// Connections open now.
    #[cfg(test)]
    pub fn open(&self) -> usize {
        self.lock().open
    }
}

impl Drop for Admit {
    fn drop(&mut self) {
        let mut a = self.admission.lock();
        a.open -= 1;
        if let Some(s) = a.by_ip.get_mut(&self.ip) {
            s.open -= 1;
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
    fn connections_are_limited_per_address_at_once_and_per_second() {
        // 2 sessions per address: 6 open per address, a burst of 8, then one a second.
        let adm = Admission::for_sessions(10, 2, 16);
        let a: IpAddr = "10.0.0.1".parse().unwrap();
        let b: IpAddr = "10.0.0.2".parse().unwrap();
        let t0 = Instant::now();
        let mut held: Vec<Admit> = (0..6).map(|_| adm.admit(a, t0).unwrap()).collect();
        assert_eq!(
            adm.admit(a, t0).err(),
            Some((Dropped::AddressBusy(6), true))
        );
        // Logged once per run of refusals.
        assert_eq!(
            adm.admit(a, t0).err(),
            Some((Dropped::AddressBusy(6), false))
        );
        // Another address is not held up by the first.
        let _b = adm.admit(b, t0).unwrap();
        // Closing some lets the address open more until its burst of 8 is spent.
        held.truncate(2);
        assert!(adm.admit(a, t0).is_ok() && adm.admit(a, t0).is_ok());
        assert_eq!(
            adm.admit(a, t0).err(),
            Some((Dropped::AddressTooFast, true))
        );
        // One more a second.
        let t1 = t0 + Duration::from_millis(1000);
        assert!(adm.admit(a, t1).is_ok());
        assert_eq!(
            adm.admit(a, t1).err(),
            Some((Dropped::AddressTooFast, true))
        );
        assert_eq!(adm.open(), 2 + 1);
    }

    #[test]
    fn connections_are_limited_in_all() {
        let adm = Admission::for_sessions(3, 60, 1);
        let t0 = Instant::now();
        let held: Vec<Admit> = (0..4u8)
            .map(|i| adm.admit(IpAddr::from([10, 0, 0, i]), t0).unwrap())
            .collect();
        assert_eq!(
            adm.admit("10.0.0.9".parse().unwrap(), t0).err(),
            Some((Dropped::ServerBusy(4), true))
        );
        drop(held);
        assert_eq!(adm.open(), 0);
        assert!(adm.admit("10.0.0.9".parse().unwrap(), t0).is_ok());
    }

    #[test]
    fn addresses_seen_once_are_forgotten_so_the_map_stays_bounded() {
        // 20,000 addresses, one new connection a millisecond, each closed at once: an address's
        // bucket is full again a second later, so about 1,000 are worth remembering at a time.
        let adm = Admission::for_sessions(60, 4, 16);
        let t0 = Instant::now();
        let mut largest = 0;
        for i in 0..20_000u32 {
            let ip = IpAddr::from(std::net::Ipv4Addr::from(0x0a00_0000 + i));
            drop(adm.admit(ip, t0 + Duration::from_millis(i as u64)).unwrap());
            largest = largest.max(adm.lock().by_ip.len());
        }
        assert!(
            largest >= REMEMBERED_ADDRESSES,
            "pruned before the threshold: {largest}"
        );
        assert!(largest <= 2 * REMEMBERED_ADDRESSES, "{largest}");
    }

    #[test]
    fn sizes_are_clamped() {
        assert_eq!(clamp_size(0, 0), (1, 1));
        assert_eq!(clamp_size(80, 24), (80, 24));
        assert_eq!(clamp_size(100_000, 100_000), (MAX_COLS, MAX_ROWS));
    }
}
