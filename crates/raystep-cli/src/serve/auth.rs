//! Who the server is and who may come in: the host key (made once, kept owner-only) and the
//! OpenSSH `authorized_keys` files of students and instructors.

use std::path::Path;

use anyhow::{Context, Result, bail};
use russh::keys::ssh_key::{LineEnding, private::Ed25519Keypair};
use russh::keys::{PrivateKey, PublicKey};

/// The host key at `path`: read if the file exists, else a new Ed25519 key made and written there
/// readable by its owner only. A key file that others may read is refused: its secret is out.
pub fn host_key(path: &Path) -> Result<PrivateKey> {
    match std::fs::symlink_metadata(path) {
        Ok(_) => read_host_key(path),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let mut seed = [0u8; 32];
            getrandom::fill(&mut seed)
                .map_err(|e| anyhow::anyhow!("cannot make a host key: no randomness ({e})"))?;
            let mut key = PrivateKey::from(Ed25519Keypair::from_seed(&seed));
            key.set_comment("raystep serve host key");
            let text = key
                .to_openssh(LineEnding::LF)
                .context("cannot encode the host key")?;
            match raystep::files::create_private(path, text.as_bytes()) {
                Ok(()) => {
                    eprintln!(
                        "raystep serve: made a new host key {} ({})",
                        path.display(),
                        key.public_key().fingerprint(Default::default())
                    );
                    Ok(key)
                }
                // Another server made it at the same moment: use that one.
                Err(_) if path.exists() => read_host_key(path),
                Err(e) => Err(e.into()),
            }
        }
        Err(e) => bail!("cannot read the host key {}: {e}", path.display()),
    }
}

fn read_host_key(path: &Path) -> Result<PrivateKey> {
    let shown = path.display();
    let meta = std::fs::symlink_metadata(path)
        .with_context(|| format!("cannot read the host key {shown}"))?;
    if !meta.is_file() {
        bail!("the host key {shown} is not a regular file");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = meta.permissions().mode() & 0o777;
        if mode & 0o077 != 0 {
            bail!(
                "the host key {shown} may be read by others (mode {mode:03o}); `chmod 600 {shown}` or remove it to make a new one"
            );
        }
    }
    let text = read_text(path).with_context(|| format!("cannot read the host key {shown}"))?;
    let key = PrivateKey::from_openssh(text.trim())
        .map_err(|e| anyhow::anyhow!("the host key {shown} is not an OpenSSH private key: {e}"))?;
    if key.is_encrypted() {
        bail!("the host key {shown} is encrypted; the server needs it without a passphrase");
    }
    Ok(key)
}

/// The public keys of an OpenSSH `authorized_keys` file: one key a line, after any options
/// (`from="...",no-pty`), before any comment; blank lines and `#` lines skipped. A line that is
/// not a key is an error naming it, not a key silently left out.
pub fn authorized_keys(path: &Path) -> Result<Vec<PublicKey>> {
    let shown = path.display();
    let text =
        read_text(path).with_context(|| format!("cannot read the authorized keys {shown}"))?;
    let mut keys = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let key = parse_line(line).with_context(|| {
            format!(
                "{shown}:{}: not a public key line (expected `[options] type base64 [comment]`)",
                i + 1
            )
        })?;
        keys.push(key);
    }
    Ok(keys)
}

/// One `authorized_keys` line: the key is the first `type base64` pair of words outside quotes;
/// the options before it may hold quoted spaces.
fn parse_line(line: &str) -> Result<PublicKey> {
    let words = split_words(line);
    for pair in words.windows(2) {
        if let Ok(k) = PublicKey::from_openssh(&format!("{} {}", pair[0], pair[1])) {
            return Ok(k);
        }
    }
    bail!("no key found")
}

/// Splits on spaces and tabs outside double quotes.
fn split_words(line: &str) -> Vec<&str> {
    let mut words = Vec::new();
    let mut start = None;
    let mut quoted = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' => {
                quoted = !quoted;
                start.get_or_insert(i);
            }
            ' ' | '\t' if !quoted => {
                if let Some(s) = start.take() {
                    words.push(&line[s..i]);
                }
            }
            _ => {
                start.get_or_insert(i);
            }
        }
    }
    if let Some(s) = start {
        words.push(&line[s..]);
    }
    words
}

/// A small text file (a key, a list of keys), read as [`raystep::files::read_input`] reads inputs.
fn read_text(path: &Path) -> Result<String> {
    let bytes = raystep::files::read_input(path, 4 << 20).map_err(|e| anyhow::anyhow!(e))?;
    String::from_utf8(bytes).map_err(|_| anyhow::anyhow!("not UTF-8 text"))
}

/// Whether `key` is one of `keys` (compared by key data, not comment).
pub fn contains(keys: &[PublicKey], key: &PublicKey) -> bool {
    keys.iter().any(|k| k.key_data() == key.key_data())
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: &str = "AAAAC3NzaC1lZDI1NTE5AAAAIGmqQzM/Hk1gCN6Xx4kxwGkRBaaV3+8DoLhiVqlw4Nvo";

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("raystep-auth-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn authorized_keys_lines_with_options_and_comments() {
        let d = scratch("ak");
        let p = d.join("authorized_keys");
        let text = format!(
            "# the class\n\nssh-ed25519 {KEY} alice@laptop\n  from=\"10.0.0.1,10.0.0.2\",command=\"echo hi there\" ssh-ed25519 {KEY}\nno-pty ssh-ed25519 {KEY} bob with spaces\n"
        );
        std::fs::write(&p, text).unwrap();
        let keys = authorized_keys(&p).unwrap();
        assert_eq!(keys.len(), 3);
        let expected = PublicKey::from_openssh(&format!("ssh-ed25519 {KEY}")).unwrap();
        assert!(keys.iter().all(|k| k.key_data() == expected.key_data()));
        assert!(contains(&keys, &expected));
        std::fs::write(&p, format!("ssh-ed25519 {KEY}\nssh-ed25519 notbase64\n")).unwrap();
        let err = format!("{:#}", authorized_keys(&p).unwrap_err());
        assert!(err.contains("authorized_keys:2:"), "{err}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[cfg(unix)]
    #[test]
    fn the_host_key_is_made_once_owner_only_and_refused_when_others_may_read_it() {
        use std::os::unix::fs::PermissionsExt;
        let d = scratch("hk");
        let p = d.join("host_key");
        let made = host_key(&p).unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(made.algorithm(), russh::keys::Algorithm::Ed25519);
        // Reused, not made anew.
        let again = host_key(&p).unwrap();
        assert_eq!(again.public_key().key_data(), made.public_key().key_data());
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
        let err = format!("{:#}", host_key(&p).unwrap_err());
        assert!(err.contains("may be read by others (mode 644)"), "{err}");
        assert!(!err.contains('\n'));
        let _ = std::fs::remove_dir_all(&d);
    }
}
