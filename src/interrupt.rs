//! Interruption: SIGINT and SIGTERM (and SIGHUP unless it was ignored, as `nohup` does) end the
//! process within moments and leave nothing half-written.
//!
//! Every result is written under a temporary name and renamed when complete, so a dead process
//! never leaves a partial result under a real name; what it can leave is its temporaries and its
//! lock owner files. Writers register those here ([`register`]); on a signal a dedicated thread
//! removes every registered one and exits with 128 + the signal number. Renames run under the
//! registry's lock ([`Registered::finish`]), so a temporary is never removed while it is being
//! renamed into place, and none is renamed after the removal started.
//!
//! The handlers are installed explicitly rather than relying on the default action: a process
//! started in the background of a script without job control inherits SIGINT *ignored*, and a
//! study started that way could otherwise not be stopped with Ctrl-C's signal.

use std::path::PathBuf;
use std::sync::Mutex;

/// Something this process created that must not outlive it.
#[derive(Debug)]
enum Temp {
    /// A temporary file or folder (removed whole).
    Path(PathBuf),
    /// A lock owner file, removed only while it still holds this process's line (a waiter may
    /// have judged the lock stale and taken it).
    Owner { path: PathBuf, line: String },
}

static TEMPS: Mutex<Vec<(u64, Temp)>> = Mutex::new(Vec::new());
static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn temps() -> std::sync::MutexGuard<'static, Vec<(u64, Temp)>> {
    // A writer that panicked while holding the lock left the list consistent (push / retain).
    TEMPS
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A registration; dropping it forgets the path (the caller renamed or removed it).
#[derive(Debug)]
#[must_use = "dropping the registration at once forgets the temporary"]
pub struct Registered {
    id: u64,
}

fn add(t: Temp) -> Registered {
    let id = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    temps().push((id, t));
    Registered { id }
}

/// Registers a temporary file or folder to be removed if a signal ends the process.
pub fn register(path: PathBuf) -> Registered {
    add(Temp::Path(path))
}

/// Registers a lock owner file holding `line`.
pub fn register_owner(path: PathBuf, line: String) -> Registered {
    add(Temp::Owner { path, line })
}

impl Registered {
    /// Runs `rename` (moving the temporary to its real name) where no signal can remove the
    /// temporary meanwhile, then forgets it.
    pub fn finish<T>(self, rename: impl FnOnce() -> T) -> T {
        let mut list = temps();
        let out = rename();
        list.retain(|(id, _)| *id != self.id);
        drop(list);
        std::mem::forget(self);
        out
    }
}

impl Drop for Registered {
    fn drop(&mut self) {
        temps().retain(|(id, _)| *id != self.id);
    }
}

/// Whether this process's work resumes when the command is run again (`run`, `exec`, `report`
/// store what they computed): the message a signal prints says so only then.
static RESUMES: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Marks this process's command as one that a second run resumes.
pub fn resumable() {
    RESUMES.store(true, std::sync::atomic::Ordering::SeqCst);
}

/// Removes what is registered and ends the process (runs on the signal thread, never returns).
fn stop(signal: libc::c_int) -> ! {
    let list = temps();
    for (_, t) in list.iter() {
        match t {
            Temp::Path(p) if p.is_dir() => {
                let _ = std::fs::remove_dir_all(p);
            }
            Temp::Path(p) => {
                let _ = std::fs::remove_file(p);
            }
            Temp::Owner { path, line } => {
                if std::fs::read_to_string(path).is_ok_and(|t| t == *line) {
                    let _ = std::fs::remove_file(path);
                }
            }
        }
    }
    let name = match signal {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "SIGHUP",
    };
    let msg = if RESUMES.load(std::sync::atomic::Ordering::SeqCst) {
        format!(
            "mwm-pipe: stopped by {name}: stored results are complete, nothing is half-written; \
             running the same command again resumes\n"
        )
    } else {
        format!("mwm-pipe: stopped by {name}: nothing is half-written\n")
    };
    // SAFETY: write(2) of a buffer this function owns, then _exit(2): no destructor or atexit
    // handler runs while other threads still work; the kernel releases every flock.
    unsafe {
        libc::write(2, msg.as_ptr().cast(), msg.len());
        libc::_exit(128 + signal)
    }
}

extern "C" fn wake(_: libc::c_int) {}

/// Installs the handlers; call first thing in `main`, before any thread exists (threads inherit
/// the signal mask that routes the signals to the signal thread). Child processes start with the
/// default mask and handlers (the standard library resets both).
pub fn install() -> std::io::Result<()> {
    // SAFETY: sigset/sigaction calls on values this function owns, before other threads exist.
    let set = unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for s in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            let mut old: libc::sigaction = std::mem::zeroed();
            libc::sigaction(s, std::ptr::null(), &mut old);
            if s == libc::SIGHUP && old.sa_sigaction == libc::SIG_IGN {
                continue; // `nohup`: the user asked to survive the terminal's end
            }
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = wake as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            if libc::sigaction(s, &sa, std::ptr::null_mut()) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::sigaddset(&mut set, s);
        }
        let rc = libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        if rc != 0 {
            return Err(std::io::Error::from_raw_os_error(rc));
        }
        set
    };
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || loop {
            let mut sig: libc::c_int = 0;
            // SAFETY: sigwait on a set this closure owns, writing into a local.
            if unsafe { libc::sigwait(&set, &mut sig) } == 0 {
                stop(sig);
            }
        })?;
    Ok(())
}
