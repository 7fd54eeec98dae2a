//! Writing results: whole or not at all, and never replacing what is not a file.
//!
//! A regular file or a missing path is written through a hidden temporary file in
//! the same directory and a rename, so that a reader never sees a partial file and a
//! failed run leaves the old file as it was; a write-protected file is refused, not
//! replaced. Anything else is written in place: a
//! character device (`/dev/null`), a FIFO or a socket keeps its node, and a symbolic
//! link keeps pointing where it did (its target is written, by the same rules).
//! `-` is standard output. The temporaries of unfinished writes are registered so
//! that SIGINT, SIGTERM and SIGHUP remove them ([`remove_temporaries_on_signal`]);
//! SIGPIPE too, so `acld ... | head` ends quietly as other Unix tools do instead of
//! panicking on a closed standard output.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Where the bytes for a path go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Destination {
    /// `-`: standard output.
    Stdout,
    /// A regular file or a missing path (symbolic links resolved): temporary, then rename.
    Replace(PathBuf),
    /// A character or block device, FIFO or socket (symbolic links resolved): in place.
    InPlace(PathBuf),
}

/// Symbolic links followed at most (as the kernel's `ELOOP`).
const MAX_LINKS: usize = 40;

/// Resolves `path` (following symbolic links, even dangling ones) to where a write goes.
pub fn destination(path: &Path) -> io::Result<Destination> {
    if path.as_os_str() == "-" {
        return Ok(Destination::Stdout);
    }
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Destination::Replace(p)),
            Err(e) => return Err(e),
            Ok(m) if m.file_type().is_symlink() => {
                // /dev/stdout, /dev/fd/N, /proc/self/fd/N: an open descriptor, whose
                // link may name no path (`pipe:[..]`) or a file open for appending.
                if let Some(fd) = open_descriptor(&p) {
                    return Ok(if fd == 1 {
                        Destination::Stdout
                    } else {
                        Destination::InPlace(p)
                    });
                }
                let target = std::fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            Ok(m) if m.is_file() => return Ok(Destination::Replace(p)),
            Ok(m) if m.is_dir() => {
                return Err(io::Error::other(
                    "it is a directory (give a file name inside it)",
                ))
            }
            Ok(_) => return Ok(Destination::InPlace(p)),
        }
    }
    Err(io::Error::other(format!(
        "more than {MAX_LINKS} symbolic links (a loop?)"
    )))
}

/// The descriptor number when `path` is `/proc/<this process or self>/fd/N`
/// (`/dev/fd` and `/dev/stdout` lead there): the kernel's view of an open file.
fn open_descriptor(path: &Path) -> Option<u32> {
    let fd: u32 = path.file_name()?.to_str()?.parse().ok()?;
    let dir = std::fs::canonicalize(path.parent()?).ok()?;
    let own = std::fs::canonicalize("/proc/self/fd").ok()?;
    (dir == own).then_some(fd)
}

/// An output being written; [`Output::commit`] makes it visible. Dropped without a
/// commit, it removes its temporary file (the target is untouched).
pub struct Output {
    writer: io::BufWriter<Box<dyn Write + Send>>,
    /// `(temporary, target)` when written through a rename.
    rename: Option<(PathBuf, PathBuf)>,
    slot: Option<usize>,
    committed: bool,
}

impl Output {
    /// Opens `path` for writing (see the module's rules).
    pub fn create(path: &Path) -> io::Result<Output> {
        let (sink, rename): (Box<dyn Write + Send>, _) = match destination(path)? {
            Destination::Stdout => (Box::new(io::stdout()), None),
            // Appending: a no-op on devices and FIFOs, and a descriptor open on a
            // file (`2>> log`) keeps what it holds.
            Destination::InPlace(p) => (
                Box::new(std::fs::OpenOptions::new().append(true).open(p)?),
                None,
            ),
            Destination::Replace(target) => {
                let dir = match target.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                    _ => PathBuf::from("."),
                };
                let name = target
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "out".into());
                let old = std::fs::metadata(&target).ok();
                // A rename would replace a write-protected file even where opening it
                // for writing is refused (and always for root): refuse it first.
                if old.as_ref().is_some_and(|m| m.permissions().readonly()) {
                    return Err(io::Error::new(
                        io::ErrorKind::PermissionDenied,
                        "it is read-only (make it writable, or choose another path)",
                    ));
                }
                let (file, tmp) = create_temporary(&dir, &name)?;
                // A replaced file keeps its permissions.
                if let Some(m) = old {
                    let _ = file.set_permissions(m.permissions());
                }
                (Box::new(file), Some((tmp, target)))
            }
        };
        let slot = rename.as_ref().map(|(tmp, _)| register(tmp));
        Ok(Output {
            writer: io::BufWriter::with_capacity(1 << 16, sink),
            rename,
            slot,
            committed: false,
        })
    }

    /// Flushes, syncs and renames the temporary over the target.
    pub fn commit(mut self) -> io::Result<()> {
        self.writer.flush()?;
        if let Some((tmp, target)) = &self.rename {
            // The file itself: reopen, as the writer is boxed behind `dyn Write`.
            std::fs::OpenOptions::new()
                .write(true)
                .open(tmp)?
                .sync_all()?;
            std::fs::rename(tmp, target)?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.writer.write_all(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush()
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if let Some(slot) = self.slot.take() {
            unregister(slot);
        }
        if !self.committed {
            if let Some((tmp, _)) = &self.rename {
                let _ = std::fs::remove_file(tmp);
            }
        }
    }
}

fn create_temporary(dir: &Path, name: &str) -> io::Result<(std::fs::File, PathBuf)> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static SERIAL: AtomicUsize = AtomicUsize::new(0);
    loop {
        let n = SERIAL.fetch_add(1, Ordering::Relaxed);
        let suffix = if n == 0 {
            String::new()
        } else {
            format!("-{n}")
        };
        let tmp = dir.join(format!(".{name}.tmp-{}{suffix}", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => return Ok((f, tmp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// Makes sure `dir` is a directory to write into, creating it (and its parents)
/// when missing; an existing path that is not a directory is refused as such.
pub fn create_directory(dir: &Path) -> io::Result<()> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(io::Error::other(
            "it exists and is not a directory (this --out names a directory)",
        )),
        Err(e) if e.kind() == io::ErrorKind::NotFound => std::fs::create_dir_all(dir),
        Err(e) => Err(e),
    }
}

/// Writes `contents` to `path` whole (see the module's rules).
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let mut out = Output::create(path)?;
    out.write_all(contents)?;
    out.commit()
}

// ---------------------------------------------------------------------------
// Temporaries removed on a signal
// ---------------------------------------------------------------------------

#[cfg(unix)]
mod registry {
    use std::ffi::{c_char, CString};
    use std::path::Path;
    use std::sync::atomic::{AtomicPtr, Ordering};

    /// Temporaries being written at once, at most (later ones are not registered).
    const SLOTS: usize = 64;
    static TEMPS: [AtomicPtr<c_char>; SLOTS] =
        [const { AtomicPtr::new(std::ptr::null_mut()) }; SLOTS];

    pub fn register(path: &Path) -> usize {
        use std::os::unix::ffi::OsStrExt as _;
        let Ok(c) = CString::new(path.as_os_str().as_bytes()) else {
            return usize::MAX;
        };
        // Never freed: the handler may be reading a slot as it is cleared.
        let p = c.into_raw();
        for (i, slot) in TEMPS.iter().enumerate() {
            if slot
                .compare_exchange(std::ptr::null_mut(), p, Ordering::AcqRel, Ordering::Relaxed)
                .is_ok()
            {
                return i;
            }
        }
        usize::MAX
    }

    pub fn unregister(slot: usize) {
        if let Some(s) = TEMPS.get(slot) {
            s.store(std::ptr::null_mut(), Ordering::Release);
        }
    }

    extern "C" fn on_signal(sig: libc::c_int) {
        // Async-signal-safe only: unlink, signal, raise.
        for slot in &TEMPS {
            let p = slot.load(Ordering::Acquire);
            if !p.is_null() {
                unsafe {
                    libc::unlink(p);
                }
            }
        }
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
        }
    }

    pub fn install() {
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGPIPE] {
            unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
                libc::sigemptyset(&mut action.sa_mask);
                libc::sigaction(sig, &action, std::ptr::null_mut());
            }
        }
    }
}

#[cfg(not(unix))]
mod registry {
    pub fn register(_: &std::path::Path) -> usize {
        usize::MAX
    }
    pub fn unregister(_: usize) {}
    pub fn install() {}
}

use registry::{register, unregister};

/// Installs handlers for SIGINT, SIGTERM, SIGHUP and SIGPIPE that remove the temporaries of
/// unfinished writes, then end the process as the signal would (for a program; a
/// library should not call it behind its host's back).
pub fn remove_temporaries_on_signal() {
    registry::install();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn destinations() {
        let dir = std::env::temp_dir().join(format!("acld-output-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(destination(Path::new("-")).unwrap(), Destination::Stdout);
        let f = dir.join("a.csv");
        assert_eq!(destination(&f).unwrap(), Destination::Replace(f.clone()));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("a.csv", dir.join("link")).unwrap();
            assert_eq!(
                destination(&dir.join("link")).unwrap(),
                Destination::Replace(dir.join("a.csv"))
            );
            std::os::unix::fs::symlink("loop", dir.join("loop")).unwrap();
            assert!(destination(&dir.join("loop")).is_err());
            assert_eq!(
                destination(Path::new("/dev/null")).unwrap(),
                Destination::InPlace("/dev/null".into())
            );
        }
        #[cfg(target_os = "linux")]
        {
            assert_eq!(
                destination(Path::new("/dev/stdout")).unwrap(),
                Destination::Stdout
            );
            assert_eq!(
                destination(Path::new("/proc/self/fd/1")).unwrap(),
                Destination::Stdout
            );
            assert_eq!(
                destination(Path::new("/dev/stderr")).unwrap(),
                Destination::InPlace("/proc/self/fd/2".into())
            );
        }
        assert!(destination(&dir).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A write-protected file is refused and left as it was, with no temporary
    /// beside it (a rename would replace it, for root always); a writable one is
    /// replaced and keeps its mode.
    #[cfg(unix)]
    #[test]
    fn a_read_only_file_is_refused_not_replaced() {
        use std::os::unix::fs::PermissionsExt as _;
        let dir = std::env::temp_dir().join(format!("acld-output-ro-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("kept.csv");
        std::fs::write(&f, "old\n").unwrap();
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o444)).unwrap();
        let e = write_atomic(&f, b"new\n").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::PermissionDenied, "{e}");
        assert!(e.to_string().contains("read-only"), "{e}");
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "old\n");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&f, b"new\n").unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "new\n");
        let mode = std::fs::metadata(&f).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// An output directory is created with its parents, reused when it exists, and a
    /// file in its place is refused as not a directory (and left alone).
    #[test]
    fn output_directories() {
        let dir = std::env::temp_dir().join(format!("acld-output-dir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let nested = dir.join("a").join("b");
        create_directory(&nested).unwrap();
        assert!(nested.is_dir());
        create_directory(&nested).unwrap();
        let file = dir.join("file");
        std::fs::write(&file, "x").unwrap();
        let e = create_directory(&file).unwrap_err();
        assert!(e.to_string().contains("not a directory"), "{e}");
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
