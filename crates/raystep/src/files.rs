//! The files raystep reads and writes, and the rules every one of them follows.
//!
//! **Outputs** (render PNGs, difference images, exported ray trees, cost charts, benchmark
//! inputs) all go through [`write_atomic`]:
//!
//! * **Atomic.** The content goes to a temporary file `.<name>.tmp-<pid>-<n>` beside the target
//!   (same directory, so same file system), is flushed to disk (`fsync`), and is renamed onto
//!   the target only when complete. On any failure the temporary file is removed and an existing
//!   target is left as it was; the new file keeps an existing target's permissions.
//! * **Never through a link.** An output whose last component is a symbolic link is refused, and
//!   the message names the link's target: renaming would replace the link itself, and writing
//!   through it would replace a file the user did not name. Directories, FIFOs, devices and
//!   sockets are refused too. The path is checked again just before the rename.
//! * **Never over an input.** [`find_input`] finds, among a command's inputs, one that is the same
//!   file as the output however it is spelled (device and inode).
//! * **Standard output** is named `-` or `/dev/stdout` ([`Output::Stdout`]); the image is then
//!   streamed there rather than renamed over the `/dev/stdout` link. It must not be a terminal.
//! * **Signals.** After [`remove_temp_files_on_signals`], SIGTERM, SIGINT, SIGHUP and SIGQUIT
//!   remove the temporary files in progress before the process ends by the signal.
//! * **Secrets** (a server's private key) go through [`create_private`]: the same temporary file,
//!   created readable by its owner only, then linked into place only if nothing is there yet.
//!
//! **Inputs** read whole (scene files, images to compare) go through [`open_input`]: regular
//! files only (opening a FIFO can block forever and reading a device may never end), opened
//! without blocking, at most [`MAX_INPUT_BYTES`], and read with that bound even if the file grows.

use std::ffi::{OsStr, OsString};
use std::fs::{self, File};
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};

use crate::text::{printable_path, tidy};

/// The largest scene file or image file read (1 GiB).
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// A file that cannot be read or written. Messages are one line naming the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FileError {
    /// A file could not be read.
    #[error("cannot read '{}': {reason}", printable_path(path))]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A file could not be written.
    #[error("cannot write '{}': {reason}", printable_path(path))]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

fn write_error(path: &Path, reason: String) -> FileError {
    FileError::Write {
        path: path.to_path_buf(),
        reason,
    }
}

fn io_reason(e: &io::Error) -> String {
    tidy(&e.to_string())
}

// ----- outputs ---------------------------------------------------------------------------------

/// Where a command's output goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Output {
    /// `-` or `/dev/stdout`: streamed to standard output.
    Stdout,
    /// A file, written with [`write_atomic`].
    File(PathBuf),
}

impl Output {
    /// The output a command-line argument names: `-` and `/dev/stdout` are standard output
    /// (write `./-` for a file named `-`), anything else a file.
    pub fn from_arg(arg: &Path) -> Output {
        if arg == Path::new("-") || arg == Path::new("/dev/stdout") {
            Output::Stdout
        } else {
            Output::File(arg.to_path_buf())
        }
    }

    /// Checks, before any work is done, that the output can be written: [`check_output`] for a
    /// file; for standard output, that it is not a terminal (a PNG there is garbage on screen).
    pub fn check(&self) -> Result<(), FileError> {
        match self {
            Output::File(p) => check_output(p),
            Output::Stdout => {
                use std::io::IsTerminal;
                if io::stdout().is_terminal() {
                    return Err(write_error(
                        Path::new("-"),
                        "standard output is a terminal; redirect it to a file or a pipe".into(),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// Checks that [`write_atomic`] can put a file at `path`, before any work is done: `path` names
/// a file in an existing directory that takes new files (tried with an empty temporary file,
/// removed at once), and is not a symbolic link, directory, FIFO, device or socket.
pub fn check_output(path: &Path) -> Result<(), FileError> {
    let (dir, name) = output_parts(path)?;
    drop(TempFile::create(&dir, &name, path, Access::AsBefore)?);
    Ok(())
}

/// The first of `inputs` that is the same file as `output` (same device and inode, so any
/// spelling of the path, a hard link or a symbolic link to it), if any.
pub fn find_input<'a>(output: &Path, inputs: &'a [PathBuf]) -> Option<&'a Path> {
    inputs
        .iter()
        .find(|i| same_file(output, i))
        .map(PathBuf::as_path)
}

/// Whether `a` and `b` are the same existing file (symbolic links followed).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (fs::metadata(a), fs::metadata(b)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (fs::canonicalize(a), fs::canonicalize(b)) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        }
    }
}

/// The directory and file name of an output `path`, once the checks of [`check_output`] other
/// than the trial file pass.
fn output_parts(path: &Path) -> Result<(PathBuf, OsString), FileError> {
    let fail = |reason: String| write_error(path, reason);
    let Some(file_name) = path.file_name() else {
        return Err(fail("path does not name a file".to_string()));
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(fail(format!(
                "'{}' is not a directory",
                printable_path(dir)
            )));
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Err(fail(format!(
                "directory '{}' does not exist",
                printable_path(dir)
            )));
        }
        Err(e) => {
            return Err(fail(format!(
                "cannot access directory '{}': {}",
                printable_path(dir),
                io_reason(&e)
            )));
        }
    }
    target_problem(path).map_or(Ok(()), |r| Err(fail(r)))?;
    Ok((dir.to_path_buf(), file_name.to_os_string()))
}

/// Why an existing `path` must not be replaced (a link, or not a regular file); `None` when it
/// is a regular file or does not exist.
fn target_problem(path: &Path) -> Option<String> {
    match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            let to = fs::read_link(path).map_or_else(|_| "?".into(), |t| printable_path(&t));
            Some(format!(
                "it is a symbolic link (to '{to}'); raystep never writes through a link: name the file itself"
            ))
        }
        Ok(m) if !m.is_file() => Some(format!(
            "'{}' exists and is not a regular file ({})",
            printable_path(path),
            kind_name(&m.file_type())
        )),
        Ok(_) => None,
        Err(e) if e.kind() == io::ErrorKind::NotFound => None,
        Err(e) => Some(format!("cannot access it: {}", io_reason(&e))),
    }
}

/// What kind of file a non-regular file is, for messages.
fn kind_name(t: &fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "a special file"
    }
}

/// Writes a file at `path` without ever exposing a partial file, never through a link and never
/// over something that is not a regular file (see the module documentation). `fill` writes the
/// content; its error becomes the message.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> Result<(), String>,
) -> Result<(), FileError> {
    let fail = |reason: String| write_error(path, reason);
    let (dir, name) = output_parts(path)?;
    let tmp = TempFile::create(&dir, &name, path, Access::AsBefore)?;
    {
        let mut out = BufWriter::new(tmp.file());
        fill(&mut out).map_err(fail)?;
        out.flush().map_err(|e| fail(io_reason(&e)))?;
    }
    tmp.commit(path, &dir).map_err(fail)
}

/// [`write_atomic`] of the bytes `bytes`.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    write_atomic(path, |w| w.write_all(bytes).map_err(|e| io_reason(&e)))
}

/// Creates the new file `path` with the content `bytes`, readable and writable by its owner only
/// (mode 0600 on Unix, from the moment it exists), for secrets such as a private key. Atomic like
/// [`write_atomic`], but it never replaces anything: the complete temporary file is hard-linked
/// to `path`, which fails if anything (a file, a link, even a dangling one) is already there, and
/// the temporary name is removed. Two processes racing to create the file: one wins, the other
/// gets an error and the winner's file stays.
pub fn create_private(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let fail = |reason: String| write_error(path, reason);
    let (dir, name) = output_parts(path)?;
    let tmp = TempFile::create(&dir, &name, path, Access::OwnerOnly)?;
    tmp.file()
        .write_all(bytes)
        .map_err(|e| fail(io_reason(&e)))?;
    tmp.link_new(path, &dir).map_err(fail)
}

/// Who may read a temporary file's content.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Access {
    /// As the file it replaces (the process's default for a new file).
    AsBefore,
    /// Its owner only, from its creation on.
    OwnerOnly,
}

/// `.<file name>.tmp-<pid>-<counter>`: hidden, unique within this process and across processes.
fn temp_name(file_name: &OsStr) -> OsString {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut name = OsString::from(".");
    name.push(file_name);
    name.push(format!(".tmp-{}-{n}", std::process::id()));
    name
}

/// The temporary files that exist now. Creating one, renaming one onto its target and removing
/// one each happen with this lock held, so that the signal thread, which takes the lock and keeps
/// it until the process ends, sees every file that exists and no new one appears after it.
static TEMP_FILES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temp_files() -> MutexGuard<'static, Vec<PathBuf>> {
    TEMP_FILES.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A registered temporary file; removed when dropped unless [`TempFile::commit`] renamed it.
struct TempFile {
    path: PathBuf,
    file: Option<File>,
}

impl TempFile {
    /// Creates a new temporary file for the output `target` in `dir`. `create_new`: a file that
    /// is not ours is never clobbered (or later removed).
    fn create(
        dir: &Path,
        name: &OsStr,
        target: &Path,
        access: Access,
    ) -> Result<TempFile, FileError> {
        let path = dir.join(temp_name(name));
        let mut registry = temp_files();
        let mut opts = fs::OpenOptions::new();
        opts.write(true).create_new(true);
        #[cfg(unix)]
        if access == Access::OwnerOnly {
            use std::os::unix::fs::OpenOptionsExt;
            opts.mode(0o600);
        }
        let file = opts.open(&path).map_err(|e| {
            write_error(
                target,
                format!(
                    "cannot create a file in '{}': {}",
                    printable_path(dir),
                    io_reason(&e)
                ),
            )
        })?;
        registry.push(path.clone());
        drop(registry);
        // The new file replaces the old one: keep who may read it.
        if access == Access::AsBefore
            && let Ok(m) = fs::symlink_metadata(target)
            && m.is_file()
        {
            let _ = file.set_permissions(m.permissions());
        }
        Ok(TempFile {
            path,
            file: Some(file),
        })
    }

    fn file(&self) -> &File {
        self.file.as_ref().expect("open until committed")
    }

    /// Flushes the file to disk and renames it onto `target` (in `dir`), which is checked again
    /// first: it must still be absent or a regular file.
    fn commit(mut self, target: &Path, dir: &Path) -> Result<(), String> {
        if let Some(file) = self.file.take() {
            file.sync_all().map_err(|e| io_reason(&e))?;
        }
        {
            let mut registry = temp_files();
            if let Some(problem) = target_problem(target) {
                return Err(problem);
            }
            fs::rename(&self.path, target)
                .map_err(|e| format!("cannot replace the file: {}", io_reason(&e)))?;
            registry.retain(|p| p != &self.path);
        }
        self.path = PathBuf::new();
        // The rename itself reaches the disk with the directory. Best effort: some file systems
        // cannot sync a directory, and the file is in place either way.
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

impl TempFile {
    /// Flushes the file to disk and gives it the name `target` (in `dir`) if nothing has that
    /// name: a hard link, which never replaces (nor follows) anything there; then the temporary
    /// name is removed.
    fn link_new(mut self, target: &Path, dir: &Path) -> Result<(), String> {
        if let Some(file) = self.file.take() {
            file.sync_all().map_err(|e| io_reason(&e))?;
        }
        fs::hard_link(&self.path, target).map_err(|e| {
            if e.kind() == io::ErrorKind::AlreadyExists {
                "it exists already (raystep does not replace it)".to_string()
            } else {
                format!("cannot create the file: {}", io_reason(&e))
            }
        })?;
        // Drop removes the temporary name; the content stays under `target`.
        drop(self);
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if self.path.as_os_str().is_empty() {
            return;
        }
        self.file = None;
        let mut registry = temp_files();
        let _ = fs::remove_file(&self.path);
        registry.retain(|p| p != &self.path);
    }
}

/// From now on, SIGTERM, SIGINT, SIGHUP and SIGQUIT remove the temporary files of the writes in
/// progress, then end the process as the signal's default action does (so the exit status says
/// which signal). For commands without a signal handling of their own; the terminal stepper has
/// its own. Calling it again does nothing.
///
/// The signal handler itself only wakes a thread (signal-hook's self-pipe): the files are removed
/// in that thread, in ordinary code, with the lock on the list of temporary files held until the
/// process ends, so no write can create or rename a file in between.
#[cfg(unix)]
pub fn remove_temp_files_on_signals() -> io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
    static INSTALLED: Mutex<bool> = Mutex::new(false);
    let mut installed = INSTALLED.lock().unwrap_or_else(PoisonError::into_inner);
    if *installed {
        return Ok(());
    }
    // A signal the process was started ignoring stays ignored: `nohup` (SIGHUP) and background
    // jobs of scripts (SIGINT, SIGQUIT) rely on that.
    let ignored = ignored_signals();
    let wanted: Vec<i32> = [SIGTERM, SIGINT, SIGHUP, SIGQUIT]
        .into_iter()
        .filter(|&s| !(1..=64).contains(&s) || ignored & (1u64 << (s - 1)) == 0)
        .collect();
    let mut signals = signal_hook::iterator::Signals::new(wanted)?;
    std::thread::Builder::new()
        .name("raystep-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                for f in SIGNAL_CLEANUPS
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .iter()
                {
                    f();
                }
                let registry = temp_files();
                for p in registry.iter() {
                    let _ = fs::remove_file(p);
                }
                let _ = signal_hook::low_level::emulate_default_handler(sig);
                // Not reached for these signals; should the default action not end the process,
                // end it with the shell's status for a signal.
                std::process::exit(128 + sig);
            }
        })?;
    *installed = true;
    Ok(())
}

/// What else [`remove_temp_files_on_signals`]'s handler does first, in ordinary code.
static SIGNAL_CLEANUPS: Mutex<Vec<fn()>> = Mutex::new(Vec::new());

/// Adds `f` to what a signal handled by [`remove_temp_files_on_signals`] does before the
/// temporary files are removed and the process ends (`raystep grade` ends the student's programs
/// it started).
pub fn run_on_signals(f: fn()) {
    SIGNAL_CLEANUPS
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .push(f);
}

/// The signals this process ignores, as a mask (bit `n - 1` for signal `n`), from the `SigIgn`
/// line of `/proc/self/status` (Linux; reading it needs no `unsafe`, unlike `sigaction`). 0 where
/// that file cannot be read.
#[cfg(unix)]
fn ignored_signals() -> u64 {
    fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|status| {
            let line = status.lines().find(|l| l.starts_with("SigIgn:"))?;
            u64::from_str_radix(line["SigIgn:".len()..].trim(), 16).ok()
        })
        .unwrap_or(0)
}

// ----- inputs ----------------------------------------------------------------------------------

/// Opens `path` for reading if it is a regular file (symbolic links followed) of at most
/// `max_bytes` bytes, else says why. The type is checked before opening (opening some devices
/// has effects) and again on the open file, which is opened without blocking, so that a file
/// replaced by a FIFO in between cannot hang the open.
pub fn open_input(path: &Path, max_bytes: u64) -> Result<File, String> {
    let m = fs::metadata(path).map_err(|e| e.to_string())?;
    check_input_kind(&m, max_bytes)?;
    let mut opts = fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NONBLOCK);
    }
    let file = opts.open(path).map_err(|e| e.to_string())?;
    let m = file.metadata().map_err(|e| e.to_string())?;
    check_input_kind(&m, max_bytes)?;
    Ok(file)
}

fn check_input_kind(m: &fs::Metadata, max_bytes: u64) -> Result<(), String> {
    if m.is_dir() {
        return Err("is a directory".into());
    }
    if !m.is_file() {
        return Err(format!(
            "not a regular file ({})",
            kind_name(&m.file_type())
        ));
    }
    if m.len() > max_bytes {
        return Err(format!(
            "the file is too large ({} bytes; at most {max_bytes})",
            m.len()
        ));
    }
    Ok(())
}

/// The content of the regular file `path` ([`open_input`]), read with the bound `max_bytes` even
/// if the file grows while it is read.
pub fn read_input(path: &Path, max_bytes: u64) -> Result<Vec<u8>, String> {
    let file = open_input(path, max_bytes)?;
    let size = file.metadata().map_or(0, |m| m.len());
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > max_bytes {
        return Err(format!(
            "the file is too large (more than {max_bytes} bytes)"
        ));
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory, removed when dropped.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(test: &str) -> Scratch {
            static N: AtomicU64 = AtomicU64::new(0);
            let dir = std::env::temp_dir().join(format!(
                "raystep-files-{test}-{}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            let _ = fs::remove_dir_all(&dir);
            fs::create_dir_all(&dir).unwrap();
            Scratch(dir)
        }

        fn path(&self, name: &str) -> PathBuf {
            self.0.join(name)
        }

        fn entries(&self) -> Vec<String> {
            let mut names: Vec<String> = fs::read_dir(&self.0)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            names.sort();
            names
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn temp_names_are_hidden_and_unique() {
        let a = temp_name(OsStr::new("out.png"));
        let b = temp_name(OsStr::new("out.png"));
        assert_ne!(a, b);
        let a = a.to_str().unwrap();
        let prefix = format!(".out.png.tmp-{}-", std::process::id());
        assert!(a.starts_with(&prefix), "{a}");
        assert!(a[prefix.len()..].parse::<u64>().is_ok(), "{a}");
    }

    #[test]
    fn dash_and_dev_stdout_are_standard_output() {
        assert_eq!(Output::from_arg(Path::new("-")), Output::Stdout);
        assert_eq!(Output::from_arg(Path::new("/dev/stdout")), Output::Stdout);
        assert_eq!(Output::from_arg(Path::new("/dev//stdout")), Output::Stdout);
        assert_eq!(
            Output::from_arg(Path::new("./-")),
            Output::File(PathBuf::from("./-"))
        );
        assert_eq!(
            Output::from_arg(Path::new("out.png")),
            Output::File(PathBuf::from("out.png"))
        );
    }

    #[test]
    fn text_is_written_whole_and_replaces_the_old_file() {
        let d = Scratch::new("text");
        let p = d.path("tree.txt");
        write_bytes_atomic(&p, b"first").unwrap();
        write_bytes_atomic(&p, b"second, longer").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second, longer");
        assert_eq!(d.entries(), vec!["tree.txt"]);
    }

    #[test]
    fn a_failing_fill_leaves_the_old_file_and_no_temp_file() {
        let d = Scratch::new("fillfail");
        let p = d.path("out.txt");
        fs::write(&p, b"old").unwrap();
        let err = write_atomic(&p, |w| {
            w.write_all(b"half").unwrap();
            Err("the encoder gave up".into())
        })
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            format!("cannot write '{}': the encoder gave up", p.display())
        );
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(d.entries(), vec!["out.txt"]);
        let registry = temp_files();
        assert!(
            !registry.iter().any(|t| t.starts_with(&d.0)),
            "{registry:?}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn the_new_file_keeps_the_old_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let d = Scratch::new("perms");
        let p = d.path("private.txt");
        fs::write(&p, b"old").unwrap();
        fs::set_permissions(&p, fs::Permissions::from_mode(0o600)).unwrap();
        write_bytes_atomic(&p, b"new").unwrap();
        assert_eq!(
            fs::metadata(&p).unwrap().permissions().mode() & 0o777,
            0o600
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_is_neither_followed_nor_replaced() {
        let d = Scratch::new("symlink");
        let target = d.path("victim.txt");
        fs::write(&target, b"precious").unwrap();
        let link = d.path("out.txt");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        for err in [
            check_output(&link).unwrap_err(),
            write_bytes_atomic(&link, b"dump").unwrap_err(),
        ] {
            let msg = err.to_string();
            assert!(msg.contains("is a symbolic link (to '"), "{msg}");
            assert!(msg.contains("victim.txt"), "{msg}");
        }
        assert_eq!(fs::read(&target).unwrap(), b"precious");
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        // A dangling link too: renaming over it would replace the link.
        let dangling = d.path("dangling.txt");
        std::os::unix::fs::symlink(d.path("nowhere"), &dangling).unwrap();
        assert!(write_bytes_atomic(&dangling, b"x").is_err());
        assert!(
            fs::symlink_metadata(&dangling)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert!(!d.path("nowhere").exists());
        assert_eq!(d.entries(), vec!["dangling.txt", "out.txt", "victim.txt"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_link_appearing_during_the_write_is_not_replaced() {
        let d = Scratch::new("race");
        let p = d.path("out.txt");
        let victim = d.path("victim.txt");
        fs::write(&victim, b"precious").unwrap();
        let err = write_atomic(&p, |w| {
            // The checks before the write passed; now someone puts a link there.
            std::os::unix::fs::symlink(&victim, &p).unwrap();
            w.write_all(b"dump").map_err(|e| e.to_string())
        })
        .unwrap_err();
        assert!(err.to_string().contains("symbolic link"), "{err}");
        assert!(fs::symlink_metadata(&p).unwrap().file_type().is_symlink());
        assert_eq!(fs::read(&victim).unwrap(), b"precious");
        assert_eq!(d.entries(), vec!["out.txt", "victim.txt"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_private_file_is_owner_only_and_never_replaces_anything() {
        use std::os::unix::fs::PermissionsExt;
        let d = Scratch::new("private");
        let p = d.path("host_key");
        create_private(&p, b"secret").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"secret");
        let mode = fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "{mode:o}");
        assert_eq!(d.entries(), vec!["host_key"]);
        // An existing file is kept as it was.
        let err = create_private(&p, b"other").unwrap_err().to_string();
        assert!(err.contains("exists already"), "{err}");
        assert_eq!(fs::read(&p).unwrap(), b"secret");
        // A link, even a dangling one, is neither followed nor replaced.
        let link = d.path("linked_key");
        std::os::unix::fs::symlink(d.path("elsewhere"), &link).unwrap();
        assert!(create_private(&link, b"secret").is_err());
        assert!(!d.path("elsewhere").exists());
        assert_eq!(d.entries(), vec!["host_key", "linked_key"]);
    }

    #[test]
    fn the_same_file_is_found_however_spelled() {
        let d = Scratch::new("same");
        let a = d.path("a.png");
        fs::write(&a, b"a").unwrap();
        fs::create_dir(d.path("sub")).unwrap();
        let inputs = vec![d.path("scene.ray"), a.clone()];
        fs::write(&inputs[0], b"s").unwrap();
        let spelled = d.path("sub").join("..").join(".").join("a.png");
        assert_eq!(find_input(&spelled, &inputs), Some(a.as_path()));
        assert_eq!(find_input(&d.path("b.png"), &inputs), None);
        #[cfg(unix)]
        {
            let hard = d.path("hard.png");
            fs::hard_link(&a, &hard).unwrap();
            assert_eq!(find_input(&hard, &inputs), Some(a.as_path()));
        }
    }

    #[cfg(unix)]
    #[test]
    fn inputs_must_be_small_regular_files() {
        let d = Scratch::new("inputs");
        assert_eq!(
            read_input(Path::new("/dev/zero"), MAX_INPUT_BYTES).unwrap_err(),
            "not a regular file (a character device)"
        );
        assert_eq!(
            read_input(&d.0, MAX_INPUT_BYTES).unwrap_err(),
            "is a directory"
        );
        let fifo = d.path("fifo");
        assert!(
            std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        // Returns at once: a FIFO is never opened.
        assert_eq!(
            read_input(&fifo, MAX_INPUT_BYTES).unwrap_err(),
            "not a regular file (a FIFO)"
        );
        let f = d.path("big");
        fs::write(&f, b"0123456789").unwrap();
        assert_eq!(
            read_input(&f, 9).unwrap_err(),
            "the file is too large (10 bytes; at most 9)"
        );
        assert_eq!(read_input(&f, 10).unwrap(), b"0123456789");
        assert!(
            read_input(&d.path("none"), 10)
                .unwrap_err()
                .contains("No such file")
        );
    }
}
