//! `raystep serve`: the stepper for a whole class over SSH. Each client gets the local stepper
//! (the same `App`, `update` and view) drawn into its SSH channel; students follow the
//! instructor; the previews and trees of all sessions are computed on one shared pool.
//!
//! Pieces: [`auth`] (host key, authorized keys), [`ssh`] (the russh handler: authentication and
//! channel requests), [`session`] (one client's stepper loop), [`input`] (bytes to key and mouse
//! events), [`pool`] (the shared workers), [`limits`] (sessions, input rate, screen size).

pub mod auth;
pub mod input;
pub mod limits;
pub mod pool;
pub mod session;
pub mod ssh;

#[cfg(test)]
mod tests;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use russh::MethodKind;
use russh::server::Config;
use tokio::net::TcpListener;
use tokio::sync::watch;

use limits::Seats;
use session::{Common, Served};
use ssh::{Conn, Keys, Shared};

/// The options of `raystep serve` besides the scene.
#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Address and port to listen on (keep the default loopback address unless the class must
    /// reach this machine directly; see docs/serve.md).
    #[arg(long, default_value = "127.0.0.1:2222")]
    pub listen: SocketAddr,
    /// The server's Ed25519 host key: made at the first start (mode 0600), reused after.
    #[arg(long)]
    pub host_key: PathBuf,
    /// OpenSSH authorized_keys file of the students' public keys.
    #[arg(long, required_unless_present = "open")]
    pub authorized_keys: Option<PathBuf>,
    /// authorized_keys file of the instructors: their sessions lead, the students follow.
    #[arg(long)]
    pub instructor_keys: Option<PathBuf>,
    /// Let anyone in (as a student), with or without a key.
    #[arg(long)]
    pub open: bool,
    /// Most sessions at once.
    #[arg(long, default_value_t = 60)]
    pub max_sessions: usize,
    /// Most sessions from one address.
    #[arg(long, default_value_t = 4)]
    pub max_per_ip: usize,
    /// A session without input for this long is closed (`90s`, `30m`, `2h`).
    #[arg(long, default_value = "30m", value_parser = parse_duration)]
    pub idle_timeout: Duration,
}

/// `30m`, `90s`, `2h` (a bare number is seconds).
pub fn parse_duration(s: &str) -> Result<Duration, String> {
    let (num, unit) = s.split_at(s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len()));
    let n: u64 = num
        .parse()
        .map_err(|_| format!("'{s}' is not a duration like 90s, 30m or 2h"))?;
    let secs = match unit {
        "" | "s" => n,
        "m" => n.saturating_mul(60),
        "h" => n.saturating_mul(3600),
        _ => return Err(format!("'{s}' is not a duration like 90s, 30m or 2h")),
    };
    if secs == 0 || secs > 7 * 24 * 3600 {
        return Err(format!("'{s}' is out of range (1s to 7 days)"));
    }
    Ok(Duration::from_secs(secs))
}

/// One line on stderr (never a panic when stderr is gone).
pub fn log(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "raystep serve: {line}");
}

/// The connections (authenticated or not) beyond the session limit that may be in their
/// handshake at once.
const SPARE_CONNECTIONS: usize = 16;

/// How long a connection may take from its first byte to a running stepper.
const HANDSHAKE_DEADLINE: Duration = Duration::from_secs(60);

/// A running server, for tests and the benchmark: its address, and the switch that stops it.
pub struct Running {
    pub addr: SocketAddr,
    pub shutdown: watch::Sender<bool>,
    pub seats: Seats,
    /// The connections let in (the tests wait for closed ones to be given back).
    #[cfg(test)]
    pub admission: limits::Admission,
    /// The shared workers (the tests count their jobs).
    #[cfg(test)]
    pub pool: pool::Pool,
    pub done: tokio::task::JoinHandle<()>,
}

/// Everything the server needs, read and checked before it listens.
pub struct Prepared {
    pub served: Served,
    pub keys: Keys,
    pub host_key: russh::keys::PrivateKey,
    pub args: ServeArgs,
}

/// Reads the keys and checks the options; every problem is an error before anything listens.
pub fn prepare(served: Served, args: ServeArgs) -> Result<Prepared> {
    if args.max_sessions == 0 || args.max_per_ip == 0 {
        bail!("--max-sessions and --max-per-ip must be at least 1");
    }
    let students = match &args.authorized_keys {
        Some(p) => auth::authorized_keys(p)?,
        None => Vec::new(),
    };
    let instructors = match &args.instructor_keys {
        Some(p) => auth::authorized_keys(p)?,
        None => Vec::new(),
    };
    if !args.open && students.is_empty() && instructors.is_empty() {
        bail!("no key is authorized: the authorized keys file lists none (or pass --open)");
    }
    let host_key = auth::host_key(&args.host_key)?;
    Ok(Prepared {
        served,
        keys: Keys {
            students,
            instructors,
            open: args.open,
        },
        host_key,
        args,
    })
}

/// Starts listening; the server runs on the current tokio runtime until `shutdown` is sent.
pub async fn start(p: Prepared) -> Result<Running> {
    let Prepared {
        served,
        keys,
        host_key,
        args,
    } = p;
    let listener = TcpListener::bind(args.listen)
        .await
        .with_context(|| format!("cannot listen on {}", args.listen))?;
    let addr = listener.local_addr()?;
    let mut methods = vec![MethodKind::PublicKey];
    if keys.open {
        methods.push(MethodKind::None);
    }
    let config = Arc::new(Config {
        keys: vec![host_key],
        methods: methods.as_slice().into(),
        auth_rejection_time: Duration::from_millis(500),
        auth_rejection_time_initial: Some(Duration::ZERO),
        // The session's own idle timeout closes idle students; this only ends dead connections.
        inactivity_timeout: Some(args.idle_timeout + Duration::from_secs(60)),
        keepalive_interval: Some(Duration::from_secs(60)),
        keepalive_max: 3,
        nodelay: true,
        ..Default::default()
    });
    let world = served.world.clone();
    let pool = pool::Pool::new(world);
    let (shutdown, shutdown_rx) = watch::channel(false);
    let seats = Seats::new(args.max_sessions, args.max_per_ip);
    let shared = Arc::new(Shared {
        common: Common {
            served: Arc::new(served),
            pool: pool.clone(),
            lead: Arc::new(watch::channel(None).0),
            shutdown: shutdown_rx.clone(),
            idle_timeout: args.idle_timeout,
        },
        keys,
        seats: seats.clone(),
    });
    let admission =
        limits::Admission::for_sessions(args.max_sessions, args.max_per_ip, SPARE_CONNECTIONS);
    let done = tokio::spawn(accept_loop(
        listener,
        shared,
        config,
        shutdown_rx,
        admission.clone(),
        pool.clone(),
    ));
    Ok(Running {
        addr,
        shutdown,
        seats,
        #[cfg(test)]
        admission,
        #[cfg(test)]
        pool,
        done,
    })
}

async fn accept_loop(
    listener: TcpListener,
    shared: Arc<Shared>,
    config: Arc<Config>,
    mut shutdown: watch::Receiver<bool>,
    admission: limits::Admission,
    pool: pool::Pool,
) {
    let mut conns = tokio::task::JoinSet::new();
    loop {
        let accepted = tokio::select! {
            _ = shutdown.changed() => break,
            a = listener.accept() => a,
            // Reap finished connections as they end (the set would grow otherwise).
            Some(_) = conns.join_next(), if !conns.is_empty() => continue,
        };
        let (stream, peer) = match accepted {
            Ok(a) => a,
            Err(e) => {
                // Out of file descriptors and the like: wait a moment rather than spin.
                log(&format!("cannot accept a connection: {e}"));
                tokio::time::sleep(Duration::from_millis(100)).await;
                continue;
            }
        };
        let guard = match admission.admit(peer.ip(), std::time::Instant::now()) {
            Ok(admitted) => admitted,
            Err((why, first)) => {
                if first {
                    log(&format!(
                        "dropping connections from {}: {} ({} sessions)",
                        peer.ip(),
                        why.describe(),
                        shared.seats.count()
                    ));
                }
                continue;
            }
        };
        let _ = stream.set_nodelay(true);
        let conn = Conn::new(shared.clone(), peer);
        let started = conn.started.clone();
        let config = config.clone();
        conns.spawn(async move {
            let _guard = guard;
            let run = async {
                if let Ok(running) = russh::server::run_stream(config, stream, conn).await {
                    let _ = running.await;
                }
            };
            tokio::pin!(run);
            tokio::select! {
                _ = &mut run => return,
                _ = tokio::time::sleep(HANDSHAKE_DEADLINE) => {}
            }
            if started.load(Ordering::Relaxed) {
                run.await;
            }
        });
    }
    drop(listener);
    // The sessions saw the shutdown too: they tell their students and close. Connections still
    // open after a moment are dropped.
    let _ = tokio::time::timeout(Duration::from_secs(3), async {
        while conns.join_next().await.is_some() {}
    })
    .await;
    conns.abort_all();
    pool.close();
}

/// `raystep serve`: serves until SIGTERM or Ctrl-C.
pub fn run(served: Served, args: ServeArgs) -> Result<()> {
    if args.open {
        log("WARNING: --open lets anyone who can reach the port in, without a key");
    }
    let prepared = prepare(served, args)?;
    // crossterm drops colours when the server's NO_COLOR is set; each session decides its own
    // colour mode from its client's environment instead.
    ratatui::crossterm::style::force_color_output(true);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the server's threads")?;
    rt.block_on(async {
        let running = start(prepared).await?;
        log(&format!(
            "listening on {} (students connect with `ssh -p {} HOST`)",
            running.addr,
            running.addr.port()
        ));
        wait_for_stop().await?;
        log(&format!(
            "shutting down, {} sessions told",
            running.seats.count()
        ));
        let _ = running.shutdown.send(true);
        let _ = running.done.await;
        Ok::<_, anyhow::Error>(())
    })?;
    // The sessions have closed (or were given up on after a few seconds): nothing is waited for.
    rt.shutdown_background();
    Ok(())
}

/// Waits for SIGTERM, SIGINT (Ctrl-C) or SIGHUP.
async fn wait_for_stop() -> Result<()> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let mut term = signal(SignalKind::terminate()).context("cannot watch SIGTERM")?;
        let mut hup = signal(SignalKind::hangup()).context("cannot watch SIGHUP")?;
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
            _ = hup.recv() => {}
        }
    }
    #[cfg(not(unix))]
    tokio::signal::ctrl_c().await?;
    Ok(())
}
