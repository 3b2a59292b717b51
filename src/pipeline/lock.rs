//! Per-key locks that also hold on shared filesystems.
//!
//! A lock is two things taken in order: a `flock` on `.<key>.lock` (fast, released by the kernel
//! when the process dies, exact between processes of one host) and an owner file `.<key>.owner`
//! created atomically with `link(2)` (atomic on NFS too, unlike `flock`, whose meaning over NFS
//! depends on the server and mount options). The owner file records host, pid and when it was
//! taken; its holder touches it every [`LockTiming::heartbeat`]. A waiter breaks it when its owner
//! is a dead process of the same host, or when the file has not changed for
//! [`LockTiming::stale_after`] as measured by the waiter's own clock, so clock skew between hosts
//! does not matter. Both executors take the same lock, so a local run and Slurm jobs on one store
//! exclude each other.

use crate::fsutil::{hostname, pid_alive};
use std::fs::{File, OpenOptions};
use std::io::ErrorKind;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime};

/// How often an owner proves it is alive, and how long a silent owner is trusted.
#[derive(Debug, Clone, Copy)]
pub struct LockTiming {
    pub heartbeat: Duration,
    pub stale_after: Duration,
    /// How often a waiter looks at the owner file again.
    pub poll: Duration,
}

impl Default for LockTiming {
    fn default() -> Self {
        LockTiming {
            heartbeat: Duration::from_secs(10),
            stale_after: Duration::from_secs(60),
            poll: Duration::from_millis(500),
        }
    }
}

impl LockTiming {
    /// The defaults, with `MWM_PIPE_LOCK_STALE_SECONDS` (heartbeat a sixth of it) if set: a site
    /// whose filesystem stalls for minutes raises it; the tests lower it.
    pub fn from_env() -> Result<LockTiming, String> {
        let mut t = LockTiming::default();
        if let Ok(v) = std::env::var("MWM_PIPE_LOCK_STALE_SECONDS") {
            let s: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|s: &f64| s.is_finite() && *s >= 0.1)
                .ok_or_else(|| {
                    format!("MWM_PIPE_LOCK_STALE_SECONDS={v}: expected seconds (at least 0.1)")
                })?;
            t.stale_after = Duration::from_secs_f64(s);
            t.heartbeat = Duration::from_secs_f64(s / 6.0);
            t.poll = t.poll.min(Duration::from_secs_f64(s / 4.0));
        }
        Ok(t)
    }
}

/// The owner file's content: `host pid unix-seconds nonce`, one line.
fn owner_line(host: &str, nonce: u64) -> String {
    let now = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("{host} {} {now} {nonce:016x}\n", std::process::id())
}

/// `(host, pid)` of an owner line.
fn parse_owner(text: &str) -> Option<(&str, u32)> {
    let mut it = text.split_whitespace();
    let host = it.next()?;
    let pid = it.next()?.parse().ok()?;
    Some((host, pid))
}

fn io(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

/// A held lock: both parts are released on drop (the flock also on process death).
#[derive(Debug)]
pub struct KeyLock {
    _flock: Option<File>,
    owner: PathBuf,
    line: String,
    stop: Option<mpsc::Sender<()>>,
    heart: Option<std::thread::JoinHandle<()>>,
    /// A signal removes the owner file too (the kernel releases the flock).
    _registered: crate::interrupt::Registered,
}

impl Drop for KeyLock {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(h) = self.heart.take() {
            let _ = h.join();
        }
        // Remove the owner file only if it is still ours (a waiter may have judged us stale).
        if std::fs::read_to_string(&self.owner).is_ok_and(|t| t == self.line) {
            let _ = std::fs::remove_file(&self.owner);
        }
    }
}

/// What a `flock` attempt got.
enum Flock {
    /// Held, or `None` where the filesystem has no flock (some NFS mounts answer ENOLCK): the
    /// owner file alone then excludes.
    Taken(Option<File>),
    /// Another open file holds it.
    Busy,
}

/// Tries `flock` on `path` without waiting.
fn try_flock(path: &Path) -> Result<Flock, String> {
    let file = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .map_err(|e| io(path, e))?;
    loop {
        // SAFETY: flock on a file descriptor this function owns; no memory is shared with the call.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc == 0 {
            return Ok(Flock::Taken(Some(file)));
        }
        let err = std::io::Error::last_os_error();
        match err.raw_os_error() {
            Some(libc::EINTR) => continue,
            Some(libc::EWOULDBLOCK) => return Ok(Flock::Busy),
            Some(libc::ENOLCK | libc::EOPNOTSUPP) => return Ok(Flock::Taken(None)),
            _ => return Err(io(path, err)),
        }
    }
}

/// Who holds a lock, from its owner file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    pub host: String,
    pub pid: u32,
    /// Seconds since it took the lock (by this host's clock; none if the file has no time).
    pub for_seconds: Option<u64>,
    /// A process of this host that is stopped (SIGSTOP, Ctrl-Z): it holds the lock until it is
    /// continued or ends.
    pub stopped: bool,
}

impl std::fmt::Display for Holder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "pid {} on host {}", self.pid, self.host)?;
        if let Some(s) = self.for_seconds {
            write!(f, " (since {s} s ago)")?;
        }
        if self.stopped {
            write!(
                f,
                ", which is stopped: `kill -CONT {0}` resumes it, or ending it frees the lock",
                self.pid
            )?;
        }
        Ok(())
    }
}

/// Whether process `pid` of this host is stopped (state `T` or `t` in /proc/PID/stat).
fn stopped(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rfind(')')
                .and_then(|k| s[k + 1..].split_whitespace().next().map(str::to_string))
        })
        .is_some_and(|state| state == "T" || state == "t")
}

/// The holder the owner file `owner` names, if it names one.
fn holder(owner: &Path) -> Option<Holder> {
    let text = std::fs::read_to_string(owner).ok()?;
    let (host, pid) = parse_owner(&text)?;
    let taken: Option<u64> = text.split_whitespace().nth(2).and_then(|t| t.parse().ok());
    let now = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    Some(Holder {
        host: host.to_string(),
        pid,
        for_seconds: taken.map(|t| now.saturating_sub(t)),
        stopped: host == hostname() && stopped(pid),
    })
}

/// What a waiter has seen of a held lock's owner file across attempts: the silence that makes an
/// owner of another host stale is measured from here.
#[derive(Debug, Default)]
pub struct Waiting {
    seen: Option<(String, Option<SystemTime>, Instant)>,
}

/// What [`try_lock`] got.
#[derive(Debug)]
pub enum Attempt {
    Taken(KeyLock),
    /// Someone holds it (named by its owner file, when there is one yet).
    Held(Option<Holder>),
}

/// Takes the lock `<dir>/.<key>.lock` + `<dir>/.<key>.owner`, waiting for a live holder.
pub fn lock(dir: &Path, key: &str, timing: LockTiming) -> Result<KeyLock, String> {
    let mut waiting = Waiting::default();
    loop {
        match try_lock(dir, key, timing, &mut waiting)? {
            Attempt::Taken(l) => return Ok(l),
            Attempt::Held(_) => std::thread::sleep(timing.poll),
        }
    }
}

/// Takes the lock if it is free (or its owner is dead or stale, which it breaks); else says who
/// holds it, without waiting. `waiting` carries what earlier attempts on this key saw.
pub fn try_lock(
    dir: &Path,
    key: &str,
    timing: LockTiming,
    waiting: &mut Waiting,
) -> Result<Attempt, String> {
    static NONCE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let owner = dir.join(format!(".{key}.owner"));
    let flock = match try_flock(&dir.join(format!(".{key}.lock")))? {
        Flock::Taken(f) => f,
        Flock::Busy => return Ok(Attempt::Held(holder(&owner))),
    };
    let host = hostname();
    let n = NONCE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let clock = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let nonce = (u64::from(std::process::id()) << 32) ^ (n << 30) ^ u64::from(clock);
    let line = owner_line(&host, nonce);
    let tmp = dir.join(format!(".{key}.owner.{host}.{}.{n}", std::process::id()));
    let registered_tmp = crate::interrupt::register(tmp.clone());
    let taken = std::fs::write(&tmp, &line)
        .map_err(|e| io(&tmp, e))
        .and_then(|()| acquire(&tmp, &owner, &host, timing, waiting));
    let _ = std::fs::remove_file(&tmp);
    drop(registered_tmp);
    if !taken? {
        return Ok(Attempt::Held(holder(&owner)));
    }
    let registered = crate::interrupt::register_owner(owner.clone(), line.clone());
    let (stop, rx) = mpsc::channel::<()>();
    let beat_path = owner.clone();
    let beat_line = line.clone();
    let heart = std::thread::Builder::new()
        .name("lock-heartbeat".into())
        .spawn(move || heartbeat(&beat_path, &beat_line, timing.heartbeat, &rx))
        .map_err(|e| io(&owner, e))?;
    Ok(Attempt::Taken(KeyLock {
        _flock: flock,
        owner,
        line,
        stop: Some(stop),
        heart: Some(heart),
        _registered: registered,
    }))
}

/// Touches the owner file until told to stop (or until it is no longer ours).
fn heartbeat(path: &Path, line: &str, every: Duration, stop: &mpsc::Receiver<()>) {
    while let Err(mpsc::RecvTimeoutError::Timeout) = stop.recv_timeout(every) {
        if !std::fs::read_to_string(path).is_ok_and(|t| t == line) {
            return;
        }
        if let Ok(f) = File::options().append(true).open(path) {
            let _ = f.set_modified(SystemTime::now());
        }
    }
}

/// Links `tmp` to `owner` if `owner` is free, dead or stale; false if a live owner holds it.
fn acquire(
    tmp: &Path,
    owner: &Path,
    host: &str,
    timing: LockTiming,
    waiting: &mut Waiting,
) -> Result<bool, String> {
    // What the waiter last saw, and since when (its own monotonic clock).
    let seen = &mut waiting.seen;
    loop {
        match std::fs::hard_link(tmp, owner) {
            Ok(()) => return Ok(true),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => {}
            // NFS may report an error for a link that was made (a lost reply): the link count says.
            Err(e) => {
                if std::fs::metadata(tmp)
                    .is_ok_and(|m| std::os::unix::fs::MetadataExt::nlink(&m) == 2)
                {
                    return Ok(true);
                }
                return Err(io(owner, e));
            }
        }
        let Ok(text) = std::fs::read_to_string(owner) else {
            continue; // released between the link and the read
        };
        let mtime = std::fs::metadata(owner)
            .ok()
            .and_then(|m| m.modified().ok());
        let dead_here = parse_owner(&text).is_some_and(|(h, pid)| h == host && !pid_alive(pid));
        let silent = match &*seen {
            Some((t, m, since)) if *t == text && *m == mtime => {
                since.elapsed() >= timing.stale_after
            }
            _ => {
                *seen = Some((text.clone(), mtime, Instant::now()));
                false
            }
        };
        if dead_here || silent {
            break_stale(owner, &text);
            *seen = None;
            continue;
        }
        return Ok(false);
    }
}

/// Removes the owner file `owner` if its holder is a process of this host that no longer exists
/// (as a waiter would break it; `Store::sweep` uses it for keys nobody waits on). Returns whether
/// it did.
pub fn clear_dead_owner(owner: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(owner) else {
        return false;
    };
    let dead = parse_owner(&text).is_some_and(|(h, pid)| h == hostname() && !pid_alive(pid));
    if dead {
        break_stale(owner, &text);
    }
    dead && !owner.exists()
}

/// Moves a stale owner file aside (rename is atomic: of several breakers one moves it), and puts it
/// back if what was moved turns out to be a fresh lock someone took meanwhile.
fn break_stale(owner: &Path, stale: &str) {
    static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut aside = owner.as_os_str().to_owned();
    aside.push(format!(".stale.{}.{}.{n}", hostname(), std::process::id()));
    let aside = PathBuf::from(aside);
    if std::fs::rename(owner, &aside).is_err() {
        return;
    }
    if std::fs::read_to_string(&aside).is_ok_and(|t| t != stale) {
        let _ = std::fs::hard_link(&aside, owner);
    }
    let _ = std::fs::remove_file(&aside);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timing(stale_ms: u64) -> LockTiming {
        LockTiming {
            heartbeat: Duration::from_millis(50),
            stale_after: Duration::from_millis(stale_ms),
            poll: Duration::from_millis(20),
        }
    }

    /// Takes the lock on another thread; the receiver hears when it is held.
    fn take_elsewhere(
        dir: &Path,
        t: LockTiming,
    ) -> (mpsc::Receiver<()>, std::thread::JoinHandle<()>) {
        let (tx, rx) = mpsc::channel();
        let d = dir.to_path_buf();
        let h = std::thread::spawn(move || {
            let l = lock(&d, "k", t).unwrap();
            tx.send(()).unwrap();
            drop(l);
        });
        (rx, h)
    }

    #[test]
    fn a_held_lock_excludes_past_the_stale_timeout_and_is_released_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let held = lock(dir.path(), "k", timing(1000)).unwrap();
        let owner = dir.path().join(".k.owner");
        assert!(std::fs::read_to_string(&owner)
            .unwrap()
            .starts_with(&hostname()));
        // The flock alone would exclude a thread of this process; drop the owner file's flock
        // twin by taking the lock from a waiter that only sees the owner file.
        std::fs::remove_file(dir.path().join(".k.lock")).unwrap();
        let (rx, waiter) = take_elsewhere(dir.path(), timing(1000));
        // Three stale timeouts: the heartbeat keeps the waiter out all along.
        assert!(rx.recv_timeout(Duration::from_secs(3)).is_err());
        drop(held);
        rx.recv_timeout(Duration::from_secs(30)).unwrap();
        waiter.join().unwrap();
        assert!(!owner.exists());
    }

    #[test]
    fn an_owner_file_of_a_dead_process_is_broken_without_waiting() {
        let dir = tempfile::tempdir().unwrap();
        let owner = dir.path().join(".k.owner");
        // pid 2147483632 does not exist on this host; a silent owner would be trusted for an hour.
        std::fs::write(&owner, format!("{} 2147483632 0 0\n", hostname())).unwrap();
        let (rx, waiter) = take_elsewhere(dir.path(), timing(3_600_000));
        rx.recv_timeout(Duration::from_secs(30)).unwrap();
        waiter.join().unwrap();
        assert!(!owner.exists());
    }

    #[test]
    fn a_silent_owner_of_another_host_is_broken_after_the_timeout() {
        let dir = tempfile::tempdir().unwrap();
        let owner = dir.path().join(".k.owner");
        std::fs::write(&owner, "other-host 1 0 0\n").unwrap();
        let (rx, waiter) = take_elsewhere(dir.path(), timing(300));
        rx.recv_timeout(Duration::from_secs(30)).unwrap();
        waiter.join().unwrap();
        assert!(!owner.exists());
    }
}
