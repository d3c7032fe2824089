//! Benchmark of `raystep serve` (run by hand, not a test): N simulated students on loopback.
//!
//! `cargo build --release && cargo run --release -p raystep-cli --example serve_bench -- [CLIENTS] [SECONDS]`
//! (defaults 30 and 20). Starts the release binary's server (`target/release/raystep serve`) in
//! its own process, connects CLIENTS russh clients at 80x24, each drawing through a terminal
//! emulator, then:
//! 1. idle: every client connected, nobody types, for 30 s: the server's CPU time;
//! 2. busy: every client moves the cursor (`l`, `h`, in turn) every 100-300 ms (each student
//!    several keys a second, all at once), for SECONDS: the keypress-to-frame latency of each
//!    move, from the key sent to the status bar showing the new pixel, and the server's CPU time;
//! 3. follow: one instructor and CLIENTS - 1 following students; the instructor moves the cursor
//!    every 200 ms, and the latency is from the instructor's key to each student's screen showing
//!    the new pixel (the fan-out a class sees);
//! 4. the server's resident memory with no session and with CLIENTS sessions.
//!
//! The server's CPU is read from `/proc/PID/stat` (user + system), so the clients' own work in
//! this process is not counted.

use std::num::NonZeroU16;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use russh::ChannelMsg;
use russh::client;
use russh::keys::PrivateKey;
use russh::keys::PrivateKeyWithHashAlg;
use russh::keys::ssh_key::private::Ed25519Keypair;

struct Client;

impl client::Handler for Client {
    type Error = russh::Error;

    async fn check_server_key(
        &mut self,
        _key: &russh::keys::PublicKeyOrCertificate,
    ) -> Result<bool, Self::Error> {
        Ok(true)
    }
}

/// The server's CPU seconds so far (user + system).
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("server's stat");
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = &stat[stat.rfind(')').expect("stat format") + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    ticks / 100.0
}

/// The server's resident memory in KiB.
fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("server's status");
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

struct Term {
    _handle: client::Handle<Client>,
    channel: russh::Channel<client::Msg>,
    screen: vt100::Parser,
}

impl Term {
    /// Reads until the screen shows `text` (false after 30 s or when the channel closes).
    async fn until(&mut self, text: &str) -> bool {
        let deadline = tokio::time::Instant::now() + Duration::from_secs(30);
        while !self.screen.screen().contents().contains(text) {
            match tokio::time::timeout_at(deadline, self.channel.wait()).await {
                Ok(Some(ChannelMsg::Data { data })) => self.screen.process(&data),
                Ok(Some(ChannelMsg::Close)) | Ok(None) | Err(_) => return false,
                Ok(Some(_)) => {}
            }
        }
        true
    }
}

async fn open(port: u16, key: Arc<PrivateKey>) -> Term {
    let config = Arc::new(client::Config::default());
    let mut h = client::connect(config, ("127.0.0.1", port), Client)
        .await
        .expect("connect");
    let ok = h
        .authenticate_publickey("bench", PrivateKeyWithHashAlg::new(key, None))
        .await
        .expect("authenticate");
    assert!(ok.success(), "the bench key was refused");
    let channel = h.channel_open_session().await.expect("session");
    channel
        .request_pty(false, "xterm-256color", 80, 24, 0, 0, &[])
        .await
        .expect("pty");
    channel.request_shell(false).await.expect("shell");
    let n = |v| NonZeroU16::new(v).unwrap();
    Term {
        _handle: h,
        channel,
        screen: vt100::Parser::new(n(24), n(80), 0),
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let clients: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(30);
    let seconds: u64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(20);
    let exe = std::env::current_exe().expect("own path");
    let bin = exe
        .parent()
        .and_then(|p| p.parent())
        .map(|p| p.join("raystep"))
        .expect("target dir");
    let dir = std::env::temp_dir().join(format!("raystep-serve-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let key = Arc::new(PrivateKey::from(Ed25519Keypair::from_seed(&[5; 32])));
    let lead_key = Arc::new(PrivateKey::from(Ed25519Keypair::from_seed(&[6; 32])));
    std::fs::write(
        dir.join("authorized_keys"),
        key.public_key().to_openssh().unwrap() + "\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("instructor_keys"),
        lead_key.public_key().to_openssh().unwrap() + "\n",
    )
    .unwrap();
    let mut server = Command::new(&bin)
        .args(["serve", "--listen", "127.0.0.1:0", "--max-per-ip", "100"])
        .arg("--host-key")
        .arg(dir.join("host_key"))
        .arg("--authorized-keys")
        .arg(dir.join("authorized_keys"))
        .arg("--instructor-keys")
        .arg(dir.join("instructor_keys"))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
    let pid = server.id();
    let stderr = server.stderr.take().unwrap();
    let (port_tx, port_rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if let Some(rest) = line.split("listening on 127.0.0.1:").nth(1) {
                let port: u16 = rest.split_whitespace().next().unwrap().parse().unwrap();
                let _ = port_tx.send(port);
            }
        }
    });
    let port = port_rx
        .recv_timeout(Duration::from_secs(20))
        .expect("the server did not start");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let rss0 = rss_kib(pid);

    let mut terms = Vec::new();
    for _ in 0..clients {
        terms.push(open(port, key.clone()).await);
    }
    for t in &mut terms {
        assert!(t.until("? help").await, "a client was not drawn");
        assert!(t.until("rays").await, "a preview did not arrive");
    }
    let rss1 = rss_kib(pid);
    println!(
        "memory: {} KiB with no session, {} KiB with {clients}: {:.0} KiB a session",
        rss0,
        rss1,
        (rss1 as f64 - rss0 as f64) / clients as f64
    );

    let c0 = cpu_seconds(pid);
    tokio::time::sleep(Duration::from_secs(30)).await;
    let idle = cpu_seconds(pid) - c0;
    println!("idle: {clients} sessions, 30 s: server CPU {idle:.2} s");

    let c0 = cpu_seconds(pid);
    let start = Instant::now();
    let mut tasks = Vec::new();
    for (i, mut t) in terms.into_iter().enumerate() {
        tasks.push(tokio::spawn(async move {
            let mut lat = Vec::new();
            let mut rng = 0x9e3779b97f4a7c15u64 ^ (i as u64 + 1).wrapping_mul(0x2545f4914f6cdd1d);
            let mut right = true;
            let end = Instant::now() + Duration::from_secs(seconds);
            // The default cursor is the centre of the 300x225 image.
            while Instant::now() < end {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                tokio::time::sleep(Duration::from_millis(100 + rng % 200)).await;
                let (key, want) = if right {
                    (b"l", "pixel 151,112")
                } else {
                    (b"h", "pixel 150,112")
                };
                right = !right;
                let t0 = Instant::now();
                t.channel.data_bytes(key.to_vec()).await.expect("send");
                if !t.until(want).await {
                    panic!("client {i}: no frame for {want}");
                }
                lat.push(t0.elapsed().as_secs_f64() * 1000.0);
            }
            (lat, t)
        }));
    }
    let mut all = Vec::new();
    let mut terms = Vec::new();
    for task in tasks {
        let (lat, t) = task.await.expect("client task");
        all.extend(lat);
        terms.push(t);
    }
    let wall = start.elapsed().as_secs_f64();
    let busy = cpu_seconds(pid) - c0;
    all.sort_by(f64::total_cmp);
    println!(
        "busy: {clients} clients, {} cursor moves in {wall:.1} s: latency p50 {:.1} ms, p95 {:.1} ms, max {:.1} ms; server CPU {busy:.2} s ({:.0}% of one core)",
        all.len(),
        percentile(&all, 0.5),
        percentile(&all, 0.95),
        all.last().copied().unwrap_or(f64::NAN),
        100.0 * busy / wall
    );
    drop(terms);
    tokio::time::sleep(Duration::from_secs(2)).await;

    // Follow: the students start following; the instructor leads.
    let mut students = Vec::new();
    for _ in 1..clients {
        students.push(open(port, key.clone()).await);
    }
    for t in &mut students {
        assert!(t.until("following").await, "a student was not drawn");
    }
    let mut lead = open(port, lead_key.clone()).await;
    assert!(lead.until("instructor").await);
    let c0 = cpu_seconds(pid);
    let start = Instant::now();
    let mut fan = Vec::new();
    let mut right = true;
    while start.elapsed() < Duration::from_secs(seconds) {
        tokio::time::sleep(Duration::from_millis(200)).await;
        let (k, want) = if right {
            (b"l", "pixel 151,112")
        } else {
            (b"h", "pixel 150,112")
        };
        right = !right;
        let t0 = Instant::now();
        lead.channel.data_bytes(k.to_vec()).await.expect("send");
        let mut waits = Vec::new();
        for (i, mut t) in std::mem::take(&mut students).into_iter().enumerate() {
            waits.push(tokio::spawn(async move {
                if !t.until(want).await {
                    panic!("student {i}: no frame for {want}");
                }
                (t0.elapsed().as_secs_f64() * 1000.0, t)
            }));
        }
        for w in waits {
            let (ms, t) = w.await.expect("student task");
            fan.push(ms);
            students.push(t);
        }
        assert!(lead.until(want).await);
    }
    let wall = start.elapsed().as_secs_f64();
    let busy = cpu_seconds(pid) - c0;
    fan.sort_by(f64::total_cmp);
    println!(
        "follow: 1 instructor, {} students, {} frames in {wall:.1} s: instructor's key to a student's frame p50 {:.1} ms, p95 {:.1} ms, max {:.1} ms; server CPU {busy:.2} s ({:.0}% of one core)",
        clients - 1,
        fan.len(),
        percentile(&fan, 0.5),
        percentile(&fan, 0.95),
        fan.last().copied().unwrap_or(f64::NAN),
        100.0 * busy / wall
    );
    drop(students);
    drop(lead);
    tokio::time::sleep(Duration::from_secs(2)).await;
    let c0 = cpu_seconds(pid);
    tokio::time::sleep(Duration::from_secs(5)).await;
    println!(
        "after all left: server CPU {:.2} s over 5 s, {} KiB",
        cpu_seconds(pid) - c0,
        rss_kib(pid)
    );
    let _ = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status();
    let _ = server.wait();
    let _ = std::fs::remove_dir_all(&dir);
}
