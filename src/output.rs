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
            Ok(m) if m.is_file() => {
                refuse_input(&m)?;
                return Ok(Destination::Replace(p));
            }
            Ok(m) if m.is_dir() => {
                return Err(io::Error::other(
                    "it is a directory (give a file name inside it)",
                ))
            }
            Ok(m) => {
                refuse_input(&m)?;
                return Ok(Destination::InPlace(p));
            }
        }
    }
    Err(io::Error::other(format!(
        "more than {MAX_LINKS} symbolic links (a loop?)"
    )))
}

// ---------------------------------------------------------------------------
// The run's inputs: never an output
// ---------------------------------------------------------------------------

/// The files this run reads, by identity (device and inode), with what they are.
static INPUTS: std::sync::Mutex<Vec<(u64, u64, String)>> = std::sync::Mutex::new(Vec::new());

/// Notes that this run reads `path` (`what`, e.g. "the scenario file s.toml"):
/// from now on [`destination`] refuses it, under any name (a symbolic or hard link
/// included), so that no output replaces an input.
pub fn note_input(path: &Path, what: &str) {
    if let Some(id) = std::fs::metadata(path).ok().as_ref().and_then(identity) {
        let mut inputs = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
        if !inputs.iter().any(|(d, i, _)| (*d, *i) == id) {
            inputs.push((id.0, id.1, what.to_string()));
        }
    }
}

#[cfg(unix)]
fn identity(m: &std::fs::Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt as _;
    Some((m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn identity(_: &std::fs::Metadata) -> Option<(u64, u64)> {
    None
}

/// An error when the file of `m` is one of the run's inputs.
fn refuse_input(m: &std::fs::Metadata) -> io::Result<()> {
    let Some(id) = identity(m) else {
        return Ok(());
    };
    let inputs = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
    match inputs.iter().find(|(d, i, _)| (*d, *i) == id) {
        Some((_, _, what)) => Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!("it is {what}, which this run reads (choose another path)"),
        )),
        None => Ok(()),
    }
}

/// Whether two output paths lead to one file (symbolic links and `.` / `..`
/// resolved; standard output is one file), so that a run writing both would
/// leave only the last.
pub fn same_destination(a: &Path, b: &Path) -> bool {
    fn key(p: &Path) -> Option<PathBuf> {
        match destination(p).ok()? {
            Destination::Stdout => Some(PathBuf::from("-")),
            Destination::Replace(p) | Destination::InPlace(p) => {
                let dir = match p.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                    _ => PathBuf::from("."),
                };
                Some(std::fs::canonicalize(dir).ok()?.join(p.file_name()?))
            }
        }
    }
    let hard_linked = match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => identity(&x).is_some() && identity(&x) == identity(&y),
        _ => false,
    };
    hard_linked
        || match (key(a), key(b)) {
            (Some(x), Some(y)) => x == y,
            _ => false,
        }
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
// A directory of results, staged and moved into place whole
// ---------------------------------------------------------------------------

/// The prefix of a run's staging directory inside its output directory (then its
/// process id); while its files are being moved into place it is renamed to
/// [`MOVING`].
const STAGING: &str = ".acld-run-";
const MOVING: &str = ".acld-moving-";

/// A run writing many files into an output directory (`reproduce`, `study`,
/// `control --out DIR`, `sensitivity --out DIR`): it writes them into a hidden
/// staging directory inside the output directory ([`StagedDir::path`]), and
/// [`StagedDir::commit`] moves them into place once the run is whole. Until then the
/// output directory's files are as they were: a failure, a panic or SIGINT, SIGTERM
/// or SIGHUP removes the staging directory (and the output directory when this run
/// created it and it is left empty).
///
/// Inside rather than beside: each move is a rename on one filesystem, even when the
/// output directory is a mount point or a symbolic link to another disk, and the
/// directory's other files (the user's own, the scenario) are never touched. The
/// cost is room for one more copy of the run's files until the move (no copy is
/// made: the move is one rename per file).
///
/// A half-moved state: the signals wait for the move to end (it is renames, a few
/// milliseconds), and any check that can fail (a read-only file, a directory or an
/// input in a file's place) is made on every file before the first is moved. What
/// is left, a rename failing halfway or the process killed (SIGKILL, power loss)
/// while moving, is reported: the error says how many files were moved and where
/// the rest is, and the next run into the directory finds the `.acld-moving-PID`
/// directory and says that the directory held a mix of two runs.
pub struct StagedDir {
    out: PathBuf,
    staging: PathBuf,
    created_out: bool,
    /// Kept on disk (a move cut off halfway: it holds the files not moved).
    keep: bool,
    /// What was found and cleared at the start (an earlier run's leftovers).
    notes: Vec<String>,
}

impl StagedDir {
    /// Makes `out` a directory (created with its parents when missing) and the
    /// staging directory inside it. Refused when another live acld process is
    /// writing into `out`; the leftovers of a dead one are removed (see
    /// [`StagedDir::notes`]).
    pub fn begin(out: &Path) -> io::Result<StagedDir> {
        let created_out = !out.exists() && std::fs::symlink_metadata(out).is_err();
        create_directory(out)?;
        let mut notes = Vec::new();
        for entry in std::fs::read_dir(out)? {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let (moving, pid) = match (name.strip_prefix(STAGING), name.strip_prefix(MOVING)) {
                (Some(pid), _) => (false, pid.parse::<u32>().ok()),
                (_, Some(pid)) => (true, pid.parse::<u32>().ok()),
                _ => continue,
            };
            let Some(pid) = pid else { continue };
            if pid != std::process::id() && process_alive(pid) {
                return Err(io::Error::other(format!(
                    "another acld run (process {pid}) is writing into it (wait for it, or remove {} if there is no such run)",
                    entry.path().display()
                )));
            }
            if moving {
                notes.push(format!(
                    "warning: an earlier run into {} was cut off while moving its files into place: the directory held a mix of that run's files and older ones; this run replaces its own",
                    out.display()
                ));
            }
            std::fs::remove_dir_all(entry.path())?;
        }
        let staging = out.join(format!("{STAGING}{}", std::process::id()));
        if let Err(e) = std::fs::create_dir(&staging) {
            if created_out {
                let _ = std::fs::remove_dir(out);
            }
            return Err(e);
        }
        let created = created_out.then(|| out.to_path_buf());
        stage(&staging, created.as_deref());
        Ok(StagedDir {
            out: out.to_path_buf(),
            staging,
            created_out,
            keep: false,
            notes,
        })
    }

    /// Where the run writes its files (give this as its output directory).
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// What [`StagedDir::begin`] found and cleared, to tell the user.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Every file in the staging directory (its subdirectories' too, hidden
    /// temporaries left out), sorted: for a run that writes only there.
    pub fn staged_files(&self) -> io::Result<Vec<PathBuf>> {
        let mut files = Vec::new();
        let mut dirs = vec![self.staging.clone()];
        while let Some(d) = dirs.pop() {
            for entry in std::fs::read_dir(&d)? {
                let entry = entry?;
                let t = entry.file_type()?;
                if t.is_dir() {
                    dirs.push(entry.path());
                } else if !entry.file_name().to_string_lossy().starts_with('.') {
                    files.push(entry.path());
                }
            }
        }
        files.sort();
        Ok(files)
    }

    /// `path` as it will be (or is) in the output directory: a path inside the
    /// staging directory with it replaced by the output directory.
    pub fn final_path(&self, path: &Path) -> PathBuf {
        path.strip_prefix(&self.staging)
            .map(|rel| self.out.join(rel))
            .unwrap_or_else(|_| path.to_path_buf())
    }

    /// `text` (an error message) with the staging directory's paths shown as they
    /// will be in the output directory.
    pub fn final_text(&self, text: &str) -> String {
        text.replace(
            &self.staging.display().to_string(),
            &self.out.display().to_string(),
        )
    }

    /// Moves `files` (paths inside [`StagedDir::path`], as the run wrote them) into
    /// the output directory, each replacing its namesake there, and returns their
    /// final paths. Every file's place is checked first; an error then moves nothing.
    pub fn commit(mut self, files: &[PathBuf]) -> io::Result<Vec<PathBuf>> {
        let mut rels: Vec<PathBuf> = Vec::with_capacity(files.len());
        for f in files {
            let rel = f.strip_prefix(&self.staging).map_err(|_| {
                io::Error::other(format!("{} is not in the staging directory", f.display()))
            })?;
            if !rels.iter().any(|r| r == rel) {
                rels.push(rel.to_path_buf());
            }
        }
        let nothing = |dest: &Path, e: &dyn std::fmt::Display| {
            io::Error::other(format!(
                "{}: {e}; nothing was moved into {}: its files are as they were",
                dest.display(),
                self.out.display()
            ))
        };
        // Every check that can fail, before the first move.
        let mut plan = Vec::with_capacity(rels.len());
        for rel in &rels {
            let dest = self.out.join(rel);
            let mut dir = self.out.clone();
            for part in rel.parent().into_iter().flat_map(|p| p.components()) {
                dir.push(part);
                if let Ok(m) = std::fs::metadata(&dir) {
                    if !m.is_dir() {
                        return Err(nothing(&dir, &"it exists and is not a directory"));
                    }
                }
            }
            let how = destination(&dest).map_err(|e| nothing(&dest, &e))?;
            if let Destination::Replace(p) = &how {
                if let Ok(m) = std::fs::metadata(p) {
                    if m.permissions().readonly() {
                        return Err(nothing(
                            &dest,
                            &"it is read-only (make it writable, or choose another directory)",
                        ));
                    }
                }
            }
            plan.push((rel, dest, how));
        }
        let _moving = commit_lock();
        let moving = self.out.join(format!("{MOVING}{}", std::process::id()));
        std::fs::rename(&self.staging, &moving).map_err(|e| nothing(&self.staging, &e))?;
        restage(&self.staging, &moving);
        self.staging = moving;
        let n = plan.len();
        let mut finals = Vec::with_capacity(n);
        for (i, (rel, dest, how)) in plan.into_iter().enumerate() {
            let src = self.staging.join(rel);
            let moved = (|| -> io::Result<()> {
                if let Some(parent) = dest.parent() {
                    std::fs::create_dir_all(parent)?;
                }
                match how {
                    // A plain file or a new name: the rename, keeping the old mode.
                    Destination::Replace(p) if p == dest => {
                        if let Ok(m) = std::fs::metadata(&dest) {
                            let _ = std::fs::set_permissions(&src, m.permissions());
                        }
                        std::fs::rename(&src, &dest)
                    }
                    // A symbolic link, a device, a FIFO: written by the rules of `Output`.
                    _ => {
                        let bytes = std::fs::read(&src)?;
                        write_atomic(&dest, &bytes)
                    }
                }
            })();
            if let Err(e) = moved {
                self.keep = true;
                return Err(io::Error::other(format!(
                    "{}: {e}, after {i} of the run's {n} files were moved into {}: it holds a mix of this run's files and older ones; the other {} are left in {}",
                    dest.display(),
                    self.out.display(),
                    n - i,
                    self.staging.display()
                )));
            }
            finals.push(dest);
        }
        Ok(finals)
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        let _moving = commit_lock();
        unstage(&self.staging);
        if !self.keep {
            let _ = std::fs::remove_dir_all(&self.staging);
            if self.created_out {
                // Only when empty: a run that fails leaves no directory it made.
                let _ = std::fs::remove_dir(&self.out);
            }
        }
    }
}

/// Whether process `pid` exists (a signal 0 reaches it, or it is another user's).
#[cfg(unix)]
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    unsafe { libc::kill(pid, 0) == 0 || *libc::__errno_location() == libc::EPERM }
}

#[cfg(not(unix))]
fn process_alive(_: u32) -> bool {
    false
}

/// The staging directories of this process, each with the output directory it
/// created (if any), removed on a signal.
static STAGED: std::sync::Mutex<Vec<(PathBuf, Option<PathBuf>)>> =
    std::sync::Mutex::new(Vec::new());

/// Held while files are moved into place: a signal's clean-up waits for it.
static COMMITTING: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn commit_lock() -> std::sync::MutexGuard<'static, ()> {
    COMMITTING.lock().unwrap_or_else(|e| e.into_inner())
}

fn staged() -> std::sync::MutexGuard<'static, Vec<(PathBuf, Option<PathBuf>)>> {
    STAGED.lock().unwrap_or_else(|e| e.into_inner())
}

fn stage(dir: &Path, created_out: Option<&Path>) {
    staged().push((dir.to_path_buf(), created_out.map(Path::to_path_buf)));
}

fn restage(old: &Path, new: &Path) {
    for (d, _) in staged().iter_mut() {
        if d == old {
            *d = new.to_path_buf();
        }
    }
}

fn unstage(dir: &Path) {
    staged().retain(|(d, _)| d != dir);
}

/// Removes this process's staging directories (a signal's clean-up, after any move
/// in progress has ended).
fn remove_staged() {
    let _moving = commit_lock();
    for (dir, created_out) in staged().drain(..) {
        // The run may still be writing into it: a few tries.
        for _ in 0..5 {
            if std::fs::remove_dir_all(&dir).is_ok() || !dir.exists() {
                break;
            }
        }
        if let Some(out) = created_out {
            let _ = std::fs::remove_dir(out);
        }
    }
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

    fn unlink_temporaries() {
        for slot in &TEMPS {
            let p = slot.load(Ordering::Acquire);
            if !p.is_null() {
                unsafe {
                    libc::unlink(p);
                }
            }
        }
    }

    /// SIGINT, SIGTERM and SIGHUP are blocked in every thread (the ones started
    /// later inherit the mask) and taken by one thread with `sigwait`, which may do
    /// what a handler may not: wait for a move into place to end, remove a staging
    /// directory. SIGPIPE (sent to the writing thread) keeps a handler.
    pub fn install() {
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(libc::SIGPIPE, &action, std::ptr::null_mut());
        }
        let mut set: libc::sigset_t = unsafe { std::mem::zeroed() };
        unsafe {
            libc::sigemptyset(&mut set);
            for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
                libc::sigaddset(&mut set, sig);
            }
        }
        // Blocked first: the thread inherits the mask, as `sigwait` requires.
        unsafe {
            libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        }
        let waiter = std::thread::Builder::new()
            .name("acld-signals".into())
            .spawn(move || loop {
                let mut sig: libc::c_int = 0;
                if unsafe { libc::sigwait(&set, &mut sig) } != 0 {
                    continue;
                }
                unlink_temporaries();
                super::remove_staged();
                unlink_temporaries();
                // End as the signal would: its default action, in this thread.
                unsafe {
                    libc::signal(sig, libc::SIG_DFL);
                    let mut one: libc::sigset_t = std::mem::zeroed();
                    libc::sigemptyset(&mut one);
                    libc::sigaddset(&mut one, sig);
                    libc::pthread_sigmask(libc::SIG_UNBLOCK, &one, std::ptr::null_mut());
                    libc::raise(sig);
                }
                std::process::exit(128 + sig);
            });
        // Without the thread, the handler (temporaries only) rather than no clean-up.
        if waiter.is_err() {
            unsafe {
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
            }
            for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
                unsafe {
                    let mut action: libc::sigaction = std::mem::zeroed();
                    action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
                    libc::sigemptyset(&mut action.sa_mask);
                    libc::sigaction(sig, &action, std::ptr::null_mut());
                }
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

/// Makes SIGINT, SIGTERM, SIGHUP and SIGPIPE remove the temporaries of unfinished
/// writes and the staging directories of unfinished runs ([`StagedDir`]), then end
/// the process as the signal would. For a program, called first in `main` (before
/// any thread starts: threads inherit the blocked signals); a library should not call
/// it behind its host's back.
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
