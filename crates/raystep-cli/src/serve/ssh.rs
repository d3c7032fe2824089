//! The SSH side of a connection: who gets in (public keys from the `authorized_keys` files, or
//! anyone with `--open`), what they may ask for (one session channel with a pty and a shell;
//! no commands, no subsystems, no forwarding), and the hand-over of its bytes and window size to
//! the session.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use russh::keys::PublicKey;
use russh::server::{
    Auth, ChannelOpenHandle, Handler, Msg, PublicKeyOffer, Session, VerifiedPublicKey,
};
use russh::{Channel, ChannelId, Pty};
use tokio::sync::{mpsc, watch};

use super::auth::contains;
use super::limits::{Seats, clamp_size};
use super::log;
use super::session::{self, Common, Input, Role, Setup};

/// Who may come in.
pub struct Keys {
    pub students: Vec<PublicKey>,
    pub instructors: Vec<PublicKey>,
    /// Anyone may (as a student, unless the key is an instructor's).
    pub open: bool,
}

impl Keys {
    fn role(&self, key: &PublicKey) -> Option<Role> {
        if contains(&self.instructors, key) {
            Some(Role::Instructor)
        } else if self.open || contains(&self.students, key) {
            Some(Role::Student)
        } else {
            None
        }
    }
}

/// What every connection shares.
pub struct Shared {
    pub common: Common,
    pub keys: Keys,
    pub seats: Seats,
}

/// Input packets a session holds before more are dropped (each up to a packet, 32 KB): the SSH
/// connection is never held up by a session that is busy.
const INPUT_QUEUE: usize = 64;

/// Environment variables taken from the client (the colour mode reads them), and their bounds.
const ENV_KEPT: &[&str] = &["TERM", "COLORTERM", "NO_COLOR"];
const ENV_MAX_VALUE: usize = 64;

/// One connection.
pub struct Conn {
    shared: Arc<Shared>,
    peer: SocketAddr,
    user: String,
    role: Option<Role>,
    /// A key was offered or tried that is not let in.
    refused_key: bool,
    channel: Option<ChannelId>,
    pty: bool,
    size: (u16, u16),
    env: HashMap<String, String>,
    input: Option<mpsc::Sender<Input>>,
    resize: Option<watch::Sender<(u16, u16)>>,
    /// Set once the shell started: the connection's handshake deadline no longer applies.
    pub started: Arc<AtomicBool>,
}

impl Conn {
    pub fn new(shared: Arc<Shared>, peer: SocketAddr) -> Conn {
        Conn {
            shared,
            peer,
            user: String::new(),
            role: None,
            refused_key: false,
            channel: None,
            pty: false,
            size: (80, 24),
            env: HashMap::new(),
            input: None,
            resize: None,
            started: Arc::default(),
        }
    }

    fn who(&self) -> String {
        format!("{}@{}", printable(&self.user), self.peer)
    }

    /// Tells the client why, and closes the channel.
    fn refuse(&self, channel: ChannelId, session: &mut Session, why: &str) {
        let _ = session.data(channel, format!("{why}\r\n").into_bytes());
        let _ = session.exit_status_request(channel, 1);
        let _ = session.eof(channel);
        let _ = session.close(channel);
    }
}

/// A user name as logged: control characters and overlong names cannot drive the log.
fn printable(s: &str) -> String {
    let s: String = s.chars().take(32).collect();
    raystep::text::printable(&s).into_owned()
}

impl Handler for Conn {
    type Error = anyhow::Error;

    async fn auth_none(&mut self, user: &str) -> Result<Auth, Self::Error> {
        self.user = user.to_string();
        if self.shared.keys.open {
            self.role = Some(Role::Student);
            return Ok(Auth::Accept);
        }
        Ok(Auth::reject())
    }

    async fn auth_publickey_offered(
        &mut self,
        user: &str,
        offer: PublicKeyOffer<'_>,
    ) -> Result<Auth, Self::Error> {
        self.user = user.to_string();
        if self.shared.keys.role(offer.public_key).is_some() {
            Ok(Auth::Accept)
        } else {
            self.refused_key = true;
            Ok(Auth::reject())
        }
    }

    async fn auth_publickey(
        &mut self,
        user: &str,
        key: VerifiedPublicKey<'_>,
    ) -> Result<Auth, Self::Error> {
        self.user = user.to_string();
        match self.shared.keys.role(key.public_key) {
            Some(role) => {
                self.role = Some(role);
                Ok(Auth::Accept)
            }
            None => {
                self.refused_key = true;
                Ok(Auth::reject())
            }
        }
    }

    async fn channel_open_session(
        &mut self,
        channel: Channel<Msg>,
        reply: ChannelOpenHandle,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if self.channel.is_some() || self.role.is_none() {
            // One stepper a connection.
            reply
                .reject(russh::ChannelOpenFailure::AdministrativelyProhibited)
                .await;
            return Ok(());
        }
        self.channel = Some(channel.id());
        reply.accept().await;
        Ok(())
    }

    async fn pty_request(
        &mut self,
        channel: ChannelId,
        term: &str,
        col_width: u32,
        row_height: u32,
        _pix_width: u32,
        _pix_height: u32,
        _modes: &[(Pty, u32)],
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) != self.channel || self.input.is_some() {
            session.channel_failure(channel)?;
            return Ok(());
        }
        self.pty = true;
        self.size = clamp_size(col_width, row_height);
        if term.len() <= ENV_MAX_VALUE {
            self.env.insert("TERM".into(), term.to_string());
        }
        session.channel_success(channel)?;
        Ok(())
    }

    async fn env_request(
        &mut self,
        channel: ChannelId,
        name: &str,
        value: &str,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) == self.channel
            && self.input.is_none()
            && ENV_KEPT.contains(&name)
            && value.len() <= ENV_MAX_VALUE
        {
            self.env.insert(name.to_string(), value.to_string());
            session.channel_success(channel)?;
        } else {
            session.channel_failure(channel)?;
        }
        Ok(())
    }

    async fn shell_request(
        &mut self,
        channel: ChannelId,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        let (Some(role), true) = (self.role, Some(channel) == self.channel) else {
            session.channel_failure(channel)?;
            return Ok(());
        };
        if self.input.is_some() {
            session.channel_failure(channel)?;
            return Ok(());
        }
        session.channel_success(channel)?;
        if !self.pty {
            log(&format!(
                "refused {}: no terminal, {} sessions",
                self.who(),
                self.shared.seats.count()
            ));
            self.refuse(
                channel,
                session,
                "raystep serve needs a terminal: connect with `ssh -t` (and no command).",
            );
            return Ok(());
        }
        let seat = match self.shared.seats.take(self.peer.ip()) {
            Ok(seat) => seat,
            Err(refusal) => {
                log(&format!(
                    "refused {}: {refusal:?}, {} sessions",
                    self.who(),
                    self.shared.seats.count()
                ));
                self.refuse(channel, session, &refusal.message());
                return Ok(());
            }
        };
        self.started.store(true, Ordering::Relaxed);
        let (tx, rx) = mpsc::channel(INPUT_QUEUE);
        let (resize, size) = watch::channel(self.size);
        self.input = Some(tx);
        self.resize = Some(resize);
        let setup = Setup {
            role,
            env: std::mem::take(&mut self.env),
            input: rx,
            size,
            handle: session.handle(),
            channel,
        };
        let common = self.shared.common.clone();
        let shared = self.shared.clone();
        let who = self.who();
        log(&format!(
            "connect {who} ({}), {} sessions",
            role.name(),
            shared.seats.count()
        ));
        tokio::spawn(async move {
            let end = session::run(common, setup).await;
            drop(seat);
            log(&format!(
                "disconnect {who} ({}), {} sessions",
                end.name(),
                shared.seats.count()
            ));
        });
        Ok(())
    }

    async fn exec_request(
        &mut self,
        channel: ChannelId,
        _data: &[u8],
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        session.channel_success(channel)?;
        log(&format!("refused {}: a command was asked for", self.who()));
        self.refuse(
            channel,
            session,
            "raystep serve runs no commands: connect with plain `ssh -p PORT HOST`.",
        );
        Ok(())
    }

    async fn subsystem_request(
        &mut self,
        channel: ChannelId,
        _name: &str,
        session: &mut Session,
    ) -> Result<(), Self::Error> {
        session.channel_failure(channel)?;
        Ok(())
    }

    async fn data(
        &mut self,
        channel: ChannelId,
        data: &[u8],
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) == self.channel {
            if let Some(tx) = &self.input {
                // A full queue: the session is busy; the excess is dropped, the connection
                // goes on.
                let _ = tx.try_send(Input::Data(data.to_vec()));
            }
        }
        Ok(())
    }

    async fn window_change_request(
        &mut self,
        channel: ChannelId,
        col_width: u32,
        row_height: u32,
        _pix_width: u32,
        _pix_height: u32,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) == self.channel {
            self.size = clamp_size(col_width, row_height);
            if let Some(r) = &self.resize {
                let _ = r.send(self.size);
            }
        }
        Ok(())
    }

    async fn channel_eof(
        &mut self,
        channel: ChannelId,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) == self.channel {
            self.input = None;
        }
        Ok(())
    }

    async fn channel_close(
        &mut self,
        channel: ChannelId,
        _session: &mut Session,
    ) -> Result<(), Self::Error> {
        if Some(channel) == self.channel {
            self.input = None;
            self.resize = None;
        }
        Ok(())
    }
}

impl Drop for Conn {
    fn drop(&mut self) {
        if self.role.is_none() && self.refused_key {
            log(&format!(
                "refused {}: no authorized key, {} sessions",
                self.who(),
                self.shared.seats.count()
            ));
        }
    }
}
