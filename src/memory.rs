//! Memory an instance will need, checked before it starts: an allocation the machine cannot
//! serve aborts the whole process (Rust's allocator gives no error to recover from), which would
//! take every other running instance and the run's summary with it. A kind whose memory grows with
//! its params estimates it up front (`PpoConfig::memory_bytes`) and reserves it here; the
//! reservations of this process's running instances count against what the machine has.

use std::sync::atomic::{AtomicU64, Ordering};

/// Bytes reserved by this process's running instances.
static RESERVED: AtomicU64 = AtomicU64::new(0);

/// Memory this process may still take: `MemAvailable` of /proc/meminfo, or the cgroup's limit
/// less its use when that is lower; `None` where neither can be read (not Linux).
pub fn available() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find_map(|l| l.strip_prefix("MemAvailable:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .map(|kib| kib.saturating_mul(1024))
    });
    let read = |p: &str| {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|t| t.trim().parse::<u64>().ok())
    };
    let cgroup = match (
        read("/sys/fs/cgroup/memory.max"),
        read("/sys/fs/cgroup/memory.current"),
    ) {
        (Some(max), Some(used)) => Some(max.saturating_sub(used)),
        _ => None,
    };
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Memory held for one running instance, given back when dropped.
#[derive(Debug)]
pub struct Reservation(u64);

impl Drop for Reservation {
    fn drop(&mut self) {
        RESERVED.fetch_sub(self.0, Ordering::SeqCst);
    }
}

/// Why an instance cannot start: it needs more memory than is free.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "needs ≈ {} of memory and {} {}available",
    gib(*.needed),
    gib(*.available),
    if *.reserved > 0 { format!("(after the {} that running instances of this process reserved) are ", gib(*.reserved)) } else { "are ".to_string() }
)]
pub struct TooLarge {
    pub needed: u64,
    pub available: u64,
    pub reserved: u64,
}

/// `bytes` in GiB for messages (MiB below 1 GiB).
pub fn gib(bytes: u64) -> String {
    let b = bytes as f64;
    if b < (1u64 << 30) as f64 {
        format!("{:.0} MiB", b / (1u64 << 20) as f64)
    } else {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    }
}

/// Reserves `needed` bytes if the machine has them beside what this process's running instances
/// reserved (no limit where the machine's memory cannot be read).
pub fn reserve(needed: u64) -> Result<Reservation, TooLarge> {
    let Some(free) = available() else {
        RESERVED.fetch_add(needed, Ordering::SeqCst);
        return Ok(Reservation(needed));
    };
    let mut reserved = RESERVED.load(Ordering::SeqCst);
    loop {
        if needed > free.saturating_sub(reserved) {
            return Err(TooLarge {
                needed,
                available: free,
                reserved,
            });
        }
        match RESERVED.compare_exchange(
            reserved,
            reserved + needed,
            Ordering::SeqCst,
            Ordering::SeqCst,
        ) {
            Ok(_) => return Ok(Reservation(needed)),
            Err(now) => reserved = now,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reservation_beyond_the_machine_is_refused_and_a_small_one_given_back() {
        if available().is_none() {
            return;
        }
        let e = reserve(u64::MAX / 2).unwrap_err();
        assert!(e.to_string().starts_with("needs ≈ "), "{e}");
        drop(reserve(1 << 20).unwrap());
        assert_eq!(gib(3 << 30), "3.0 GiB");
        assert_eq!(gib(5 << 20), "5 MiB");
    }
}
