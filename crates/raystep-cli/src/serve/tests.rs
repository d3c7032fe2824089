//! The real server on a free loopback port, driven by russh clients whose output goes through a
//! terminal emulator (vt100): what is asserted is the screen a student would see.

use std::num::NonZeroU16;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use russh::client;
use russh::keys::PrivateKey;
use russh::keys::PrivateKeyWithHashAlg;
use russh::keys::ssh_key::private::Ed25519Keypair;
use russh::{ChannelMsg, Disconnect};
use tokio::time::{Instant, timeout};

use super::session::Served;
use super::{Running, ServeArgs, prepare, start};

/// The longest any wait in these tests lasts (the machine is shared and may be slow).
const WAIT: Duration = Duration::from_secs(30);

fn key(seed: u8) -> PrivateKey {
    PrivateKey::from(Ed25519Keypair::from_seed(&[seed; 32]))
}

fn student() -> PrivateKey {
    key(1)
}

fn instructor() -> PrivateKey {
    key(2)
}

struct TestServer {
    running: Running,
    dir: PathBuf,
}

impl Drop for TestServer {
    fn drop(&mut self) {
        let _ = self.running.shutdown.send(true);
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A server on 127.0.0.1 and a free port, serving the built-in scene, with the student and
/// instructor keys above in its authorized_keys files.
async fn server(name: &str, max_sessions: usize, max_per_ip: usize) -> TestServer {
    server_idle(name, max_sessions, max_per_ip, Duration::from_secs(600)).await
}

async fn server_idle(
    name: &str,
    max_sessions: usize,
    max_per_ip: usize,
    idle_timeout: Duration,
) -> TestServer {
    let dir = std::env::temp_dir().join(format!("raystep-serve-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let line = |k: PrivateKey| k.public_key().to_openssh().unwrap() + " test\n";
    std::fs::write(dir.join("students"), line(student())).unwrap();
    std::fs::write(dir.join("instructors"), line(instructor())).unwrap();
    let world = raystep::world::World::new(crate::cli::load("@whitted").unwrap());
    let served = Served {
        scene_label: world.scene.name.clone(),
        width: 120,
        opts: Default::default(),
        pixel: None,
        world: Arc::new(world),
        lesson: None,
    };
    let args = ServeArgs {
        listen: "127.0.0.1:0".parse().unwrap(),
        host_key: dir.join("host_key"),
        authorized_keys: Some(dir.join("students")),
        instructor_keys: Some(dir.join("instructors")),
        open: false,
        max_sessions,
        max_per_ip,
        idle_timeout,
    };
    let running = start(prepare(served, args).unwrap()).await.unwrap();
    TestServer { running, dir }
}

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

/// Connects and authenticates with `key`: the handle, or `None` when the key is refused.
async fn login(server: &TestServer, key: PrivateKey) -> Option<client::Handle<Client>> {
    let config = Arc::new(client::Config::default());
    let mut h = client::connect(config, server.running.addr, Client)
        .await
        .unwrap();
    let auth = h
        .authenticate_publickey("student", PrivateKeyWithHashAlg::new(Arc::new(key), None))
        .await
        .unwrap();
    auth.success().then_some(h)
}

/// A client's terminal: the channel and the screen its output draws.
struct Term {
    handle: client::Handle<Client>,
    channel: russh::Channel<client::Msg>,
    screen: vt100::Parser,
    closed: bool,
}

fn nz(n: u16) -> NonZeroU16 {
    NonZeroU16::new(n).unwrap()
}

impl Term {
    async fn open(server: &TestServer, key: PrivateKey, cols: u16, rows: u16) -> Term {
        let handle = login(server, key).await.expect("the key is let in");
        let channel = handle.channel_open_session().await.unwrap();
        channel
            .request_pty(false, "xterm-256color", cols as u32, rows as u32, 0, 0, &[])
            .await
            .unwrap();
        channel.request_shell(false).await.unwrap();
        Term {
            handle,
            channel,
            screen: vt100::Parser::new(nz(rows), nz(cols), 0),
            closed: false,
        }
    }

    /// Reads output until `done` holds for the screen (true), or the channel closes or `WAIT`
    /// passes (false).
    async fn until(&mut self, done: impl Fn(&vt100::Screen) -> bool) -> bool {
        let deadline = Instant::now() + WAIT;
        while !done(self.screen.screen()) {
            if self.closed {
                return false;
            }
            match tokio::time::timeout_at(deadline, self.channel.wait()).await {
                Ok(Some(ChannelMsg::Data { data })) => self.screen.process(&data),
                Ok(Some(ChannelMsg::Close | ChannelMsg::Eof)) | Ok(None) => self.closed = true,
                Ok(Some(_)) => {}
                Err(_) => return false,
            }
        }
        true
    }

    /// Everything the channel sends until it closes (bounded by `WAIT`).
    async fn rest(&mut self) -> String {
        let mut out = Vec::new();
        let deadline = Instant::now() + WAIT;
        while !self.closed {
            match tokio::time::timeout_at(deadline, self.channel.wait()).await {
                Ok(Some(ChannelMsg::Data { data })) => {
                    self.screen.process(&data);
                    out.extend_from_slice(&data);
                }
                Ok(Some(ChannelMsg::Close)) | Ok(None) | Err(_) => self.closed = true,
                Ok(Some(_)) => {}
            }
        }
        String::from_utf8_lossy(&out).into_owned()
    }

    async fn send(&self, bytes: &[u8]) {
        self.channel.data_bytes(bytes.to_vec()).await.unwrap();
    }

    async fn disconnect(self) {
        let _ = self
            .handle
            .disconnect(Disconnect::ByApplication, "bye", "en")
            .await;
    }
}

fn rows(s: &vt100::Screen) -> Vec<String> {
    let (_, cols) = s.size();
    s.rows(0, cols.get()).collect()
}

/// The stepper is drawn at `cols x rows`: the hint bar on the last row, the status bar above
/// it, the top border's corners at the first and last columns.
fn drawn_at(s: &vt100::Screen, cols: usize, rows_n: usize) -> bool {
    let r = rows(s);
    r.len() == rows_n
        && r[rows_n - 1].starts_with("? help")
        && r[rows_n - 2].contains("pixel ")
        && r[0].starts_with('┌')
        && r[0].chars().count() == cols
        && r[0].ends_with('┐')
}

/// Polls `f` until it holds or `WAIT` passes.
async fn eventually(f: impl Fn() -> bool) -> bool {
    let deadline = Instant::now() + WAIT;
    while Instant::now() < deadline {
        if f() {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    f()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_authorized_key_gets_a_frame_of_its_pty_size() {
    let s = server("frame", 10, 4).await;
    let mut t = Term::open(&s, student(), 80, 24).await;
    assert!(
        t.until(|sc| drawn_at(sc, 80, 24)).await,
        "{}",
        t.screen.screen().contents()
    );
    assert!(t.screen.screen().alternate_screen());
    // Another size, another frame.
    let mut t2 = Term::open(&s, student(), 100, 30).await;
    assert!(t2.until(|sc| drawn_at(sc, 100, 30)).await);
    assert_eq!(s.running.seats.count(), 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_key_is_refused() {
    let s = server("unknown", 10, 4).await;
    assert!(login(&s, key(99)).await.is_none());
    assert!(login(&s, student()).await.is_some());
    assert!(login(&s, instructor()).await.is_some());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_window_change_redraws_at_the_new_size() {
    let s = server("resize", 10, 4).await;
    let mut t = Term::open(&s, student(), 80, 24).await;
    assert!(t.until(|sc| drawn_at(sc, 80, 24)).await);
    t.channel.window_change(120, 40, 0, 0).await.unwrap();
    t.screen.set_size(nz(40), nz(120));
    assert!(
        t.until(|sc| drawn_at(sc, 120, 40)).await,
        "{}",
        t.screen.screen().contents()
    );
    // The wide layout shows the diagram pane beside the node pane.
    assert!(t.screen.screen().contents().contains("Diagram"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn follow_mode_carries_the_instructors_pixel_pick_to_a_student() {
    let s = server("follow", 10, 4).await;
    let mut pupil = Term::open(&s, student(), 80, 24).await;
    assert!(pupil.until(|sc| drawn_at(sc, 80, 24)).await);
    let mut teacher = Term::open(&s, instructor(), 80, 24).await;
    assert!(teacher.until(|sc| drawn_at(sc, 80, 24)).await);
    // The default cursor is the centre, 60,45 of 120x90: three right, two down, trace, and
    // step to the second node.
    teacher.send(b"lllkjjj\r").await;
    assert!(
        teacher
            .until(|sc| sc.contents().contains("Ray tree of 63,47"))
            .await
    );
    teacher.send(b"n").await;
    assert!(teacher.until(|sc| sc.contents().contains("step 2/")).await);
    assert!(
        pupil
            .until(|sc| sc.contents().contains("Ray tree of 63,47")
                && sc.contents().contains("step 2/"))
            .await,
        "{}",
        pupil.screen.screen().contents()
    );
    // The student's tree was the instructor's, traced once.
    assert_eq!(s.running.pool.done().1, 1);
    // `f`: free; the instructor's next pick no longer moves the student.
    pupil.send(b"f").await;
    assert!(
        pupil
            .until(|sc| sc.contents().contains("free · f: follow"))
            .await
    );
    teacher.send(b"hhhhh\r").await;
    assert!(
        teacher
            .until(|sc| sc.contents().contains("Ray tree of 58,47"))
            .await
    );
    tokio::time::sleep(Duration::from_millis(300)).await;
    let _ = timeout(Duration::from_millis(300), pupil.until(|_| false)).await;
    assert!(
        pupil
            .screen
            .screen()
            .contents()
            .contains("Ray tree of 63,47")
    );
    // `f` again: following, and at once where the instructor is.
    pupil.send(b"f").await;
    assert!(
        pupil
            .until(|sc| sc.contents().contains("Ray tree of 58,47"))
            .await
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn thirty_clients_connect_and_all_draw() {
    let s = server("thirty", 60, 60).await;
    let mut terms = Vec::new();
    for _ in 0..30 {
        terms.push(Term::open(&s, student(), 80, 24).await);
    }
    let drawn = futures_all(terms.iter_mut().map(|t| t.until(|sc| drawn_at(sc, 80, 24)))).await;
    assert_eq!(drawn.iter().filter(|d| **d).count(), 30);
    assert_eq!(s.running.seats.count(), 30);
    // One preview render served them all (same size, same options).
    assert_eq!(s.running.pool.done().0, 1);
}

/// Awaits all the futures (concurrently, on this task).
async fn futures_all<F: std::future::Future>(fs: impl Iterator<Item = F>) -> Vec<F::Output> {
    let fs: Vec<_> = fs.map(Box::pin).collect();
    let mut out = Vec::new();
    // Each `until` is bounded by `WAIT`; polled in turn, they make progress together because
    // the server writes to all channels concurrently and the client buffers what it receives.
    for f in fs {
        out.push(f.await);
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_after_authentication_does_not_crash_the_server() {
    let s = server("garbage", 10, 4).await;
    let mut t = Term::open(&s, student(), 80, 24).await;
    assert!(t.until(|sc| drawn_at(sc, 80, 24)).await);
    // Random bytes (a fixed xorshift sequence), escape sequences cut short and overlong,
    // invalid UTF-8, mouse reports off the screen; `q`, Esc and Ctrl-C are left out so that
    // the session stays.
    let mut x = 0x9e3779b97f4a7c15u64;
    let mut junk = Vec::new();
    for _ in 0..20_000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let b = (x >> 24) as u8;
        if !matches!(b, b'q' | 0x1b | 0x03) {
            junk.push(b);
        }
    }
    junk.extend_from_slice(b"\x1b[<0;9999;9999M\x1b[<64;0;0M\x1b[99999999999;1H\x1b[");
    junk.extend(std::iter::repeat_n(b'9', 500));
    for chunk in junk.chunks(777) {
        t.send(chunk).await;
    }
    // Still drawing: the help overlay opens.
    t.send(b"\x1b\x1b?").await;
    assert!(
        t.until(|sc| sc.contents().contains("Keys")).await,
        "{}",
        t.screen.screen().contents()
    );
    // And a new client still gets in.
    let mut t2 = Term::open(&s, student(), 80, 24).await;
    assert!(t2.until(|sc| drawn_at(sc, 80, 24)).await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_disconnect_frees_its_session() {
    let s = server("disconnect", 10, 4).await;
    let mut t = Term::open(&s, student(), 80, 24).await;
    assert!(t.until(|sc| drawn_at(sc, 80, 24)).await);
    assert_eq!(s.running.seats.count(), 1);
    assert_eq!(s.running.pool.sessions(), 1);
    t.disconnect().await;
    let seats = s.running.seats.clone();
    let pool = s.running.pool.clone();
    assert!(eventually(|| seats.count() == 0 && pool.sessions() == 0).await);
    // `q` ends a session too, and restores the client's terminal.
    let mut t = Term::open(&s, student(), 80, 24).await;
    assert!(t.until(|sc| drawn_at(sc, 80, 24)).await);
    t.send(b"q").await;
    t.rest().await;
    assert!(!t.screen.screen().alternate_screen());
    assert!(eventually(|| seats.count() == 0 && pool.sessions() == 0).await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sessions_over_the_limits_and_without_a_pty_are_refused_with_a_message() {
    let s = server("limits", 3, 2).await;
    let mut a = Term::open(&s, student(), 80, 24).await;
    let mut b = Term::open(&s, student(), 80, 24).await;
    assert!(a.until(|sc| drawn_at(sc, 80, 24)).await);
    assert!(b.until(|sc| drawn_at(sc, 80, 24)).await);
    let mut c = Term::open(&s, student(), 80, 24).await;
    let said = c.rest().await;
    assert!(
        said.contains("too many sessions from your address (2)"),
        "{said}"
    );
    // No pty: a line and the channel closed.
    let h = login(&s, student()).await.unwrap();
    let mut ch = h.channel_open_session().await.unwrap();
    ch.request_shell(false).await.unwrap();
    let mut said = Vec::new();
    while let Ok(Some(msg)) = timeout(WAIT, ch.wait()).await {
        match msg {
            ChannelMsg::Data { data } => said.extend_from_slice(&data),
            ChannelMsg::Close => break,
            _ => {}
        }
    }
    let said = String::from_utf8_lossy(&said);
    assert!(said.contains("needs a terminal"), "{said}");
    // A command: refused too (one channel a connection: a new one).
    let h = login(&s, student()).await.unwrap();
    let mut ch = h.channel_open_session().await.unwrap();
    ch.exec(false, "cat /etc/passwd").await.unwrap();
    let mut said = Vec::new();
    while let Ok(Some(msg)) = timeout(WAIT, ch.wait()).await {
        match msg {
            ChannelMsg::Data { data } => said.extend_from_slice(&data),
            ChannelMsg::Close => break,
            _ => {}
        }
    }
    let said = String::from_utf8_lossy(&said);
    assert!(said.contains("runs no commands"), "{said}");
    assert_eq!(s.running.seats.count(), 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_student_cannot_export_and_shutdown_tells_the_students() {
    let s = server("readonly", 10, 4).await;
    let mut t = Term::open(&s, student(), 80, 24).await;
    assert!(t.until(|sc| drawn_at(sc, 80, 24)).await);
    t.send(b"\re").await;
    assert!(t.until(|sc| sc.contents().contains("export is off")).await);
    let before: Vec<_> = std::fs::read_dir(".")
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert!(
        !before
            .iter()
            .any(|n| n.to_string_lossy().starts_with("raystep-whitted"))
    );
    let _ = s.running.shutdown.send(true);
    let said = t.rest().await;
    assert!(said.contains("the server is shutting down"), "{said}");
    assert!(!t.screen.screen().alternate_screen());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idle_session_is_closed_with_a_message() {
    let s = server_idle("idle", 10, 4, Duration::from_secs(1)).await;
    let mut t = Term::open(&s, student(), 80, 24).await;
    assert!(t.until(|sc| drawn_at(sc, 80, 24)).await);
    let start = Instant::now();
    let said = t.rest().await;
    assert!(said.contains("idle too long"), "{said}");
    assert!(start.elapsed() < Duration::from_secs(10));
    let seats = s.running.seats.clone();
    assert!(eventually(|| seats.count() == 0).await);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_address_cannot_hold_every_handshake_slot() {
    use tokio::io::AsyncReadExt;
    use tokio::net::TcpStream;
    // The server speaks first (its version line): an admitted connection reads it, a dropped one
    // reads the end of the stream.
    async fn first_bytes(c: &mut TcpStream) -> Vec<u8> {
        let mut buf = [0u8; 8];
        let n = timeout(WAIT, c.read(&mut buf)).await.unwrap().unwrap_or(0);
        buf[..n].to_vec()
    }
    // 2 sessions per address: 6 connections may be open from it at once.
    let s = server("flood", 60, 2).await;
    let mut held = Vec::new();
    for _ in 0..6 {
        let mut c = TcpStream::connect(s.running.addr).await.unwrap();
        assert!(first_bytes(&mut c).await.starts_with(b"SSH-"));
        held.push(c);
    }
    let mut refused = TcpStream::connect(s.running.addr).await.unwrap();
    assert_eq!(first_bytes(&mut refused).await, b"");
    // Closing one makes room again (the burst of 8 new connections is not spent yet).
    held.pop();
    let mut again = None;
    for _ in 0..50 {
        let mut c = TcpStream::connect(s.running.addr).await.unwrap();
        if first_bytes(&mut c).await.starts_with(b"SSH-") {
            again = Some(c);
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(again.is_some(), "a closed connection gives its place back");
    // Once they are closed (and the server has seen it), a session from the same address is
    // drawn as usual.
    drop(held);
    drop(again);
    assert!(eventually(|| s.running.admission.open() == 0).await);
    let mut t = Term::open(&s, student(), 80, 24).await;
    assert!(t.until(|sc| drawn_at(sc, 80, 24)).await);
}
