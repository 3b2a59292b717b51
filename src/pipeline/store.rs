//! The content-addressed store: `data/store/<kind>/<key>/` holds an instance's Parquet tables, other
//! files and `meta.json` (with every file's BLAKE3). An entry is written under a temporary name and
//! renamed when complete, so it exists whole or not at all; reads verify the hashes, so a truncated
//! or edited table is detected. One lock per key ([`super::lock`]: a `flock` plus an owner file
//! that holds on shared filesystems) serialises concurrent runs and Slurm jobs; a killed run never
//! leaves a lock to clean up by hand.

pub use super::lock::KeyLock;
use super::stage::{Canonical, StageOutput};
use crate::fsutil::{self, now_unix};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::path::{Path, PathBuf};

/// A file recorded in an entry's metadata.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileRecord {
    pub name: String,
    pub bytes: u64,
    pub blake3: String,
    /// Row count for tables.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows: Option<u64>,
}

/// `meta.json` of a store entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    pub key: String,
    pub kind: String,
    pub version: u32,
    pub pipeline: String,
    pub instance: String,
    pub params: Canonical,
    /// `(instance id, key)` of each input, in order.
    pub inputs: Vec<(String, String)>,
    pub crate_version: String,
    pub git: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    pub started_unix: f64,
    pub finished_unix: f64,
    pub tables: Vec<FileRecord>,
    pub files: Vec<FileRecord>,
}

impl Meta {
    /// The metadata of an entry whose computation started at `started_unix` and ends now, with
    /// what every entry records of the build that made it (crate version, git revision), and no
    /// provenance yet: callers fill in pipeline, instance, params, inputs and seed by struct
    /// update, so stage entries and the report's figure entries record the build one way.
    /// [`Store::commit`] records the files.
    pub fn new(key: &str, kind: &str, version: u32, started_unix: f64) -> Meta {
        Meta {
            key: key.to_string(),
            kind: kind.to_string(),
            version,
            pipeline: String::new(),
            instance: String::new(),
            params: Canonical::new(),
            inputs: Vec::new(),
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            git: env!("MWM_GIT_REV").to_string(),
            seed: None,
            started_unix,
            finished_unix: now_unix(),
            tables: Vec::new(),
            files: Vec::new(),
        }
    }
}

/// Problems with the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    /// What happens to it is the caller's to say: `run` moves it aside and recomputes it.
    #[error("store entry {path} is damaged: {message}")]
    Corrupt { path: String, message: String },
}

fn io(path: &Path, e: impl std::fmt::Display) -> StoreError {
    StoreError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// How thoroughly an entry is compared with its `meta.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Check {
    /// `meta.json` reads and names this entry, and every file it records exists with its recorded
    /// size: one `stat` per file, cheap enough for every `plan`. A same-size edit passes.
    Sizes,
    /// Also every file's BLAKE3, reading every byte: what `run` does before using an entry.
    Hashes,
}

/// Something in the store that is not part of an intact entry.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Finding {
    /// An entry (`<kind>/<key>/`) whose files do not match its `meta.json`, or whose `meta.json`
    /// is missing or unreadable: `run` moves it to `.trash/` and recomputes it.
    Damaged { path: PathBuf, why: String },
    /// A file or folder that belongs to no entry (nor to the engine's own `.`-named bookkeeping):
    /// nothing reads it, and nothing but a person removes it.
    Stray { path: PathBuf, why: String },
}

impl Finding {
    pub fn path(&self) -> &Path {
        match self {
            Finding::Damaged { path, .. } | Finding::Stray { path, .. } => path,
        }
    }
}

impl std::fmt::Display for Finding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Finding::Damaged { path, why } => write!(f, "damaged {}: {why}", path.display()),
            Finding::Stray { path, why } => write!(f, "stray   {}: {why}", path.display()),
        }
    }
}

/// What [`Store::audit`] found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Audit {
    /// Entry folders examined (intact or damaged).
    pub entries: usize,
    pub findings: Vec<Finding>,
}

/// Whether `name` has the shape of a key (32 lowercase hex digits, [`super::key::instance_key`]).
fn is_key(name: &str) -> bool {
    name.len() == 32 && name.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
}

/// The store under a data folder.
#[derive(Debug, Clone)]
pub struct Store {
    pub root: PathBuf,
}

fn hash_file(path: &Path) -> Result<(u64, String), StoreError> {
    let bytes = std::fs::read(path).map_err(|e| io(path, e))?;
    Ok((
        bytes.len() as u64,
        blake3::hash(&bytes).to_hex().to_string(),
    ))
}

/// What is wrong with one recorded file, if anything.
fn file_problem(path: &Path, f: &FileRecord, check: Check) -> Option<String> {
    let bytes = match std::fs::metadata(path) {
        Ok(m) if m.is_file() => m.len(),
        Ok(_) => return Some("is not a file".into()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Some("is missing".into()),
        Err(e) => return Some(format!("is unreadable: {e}")),
    };
    if bytes != f.bytes {
        return Some(format!("has {bytes} bytes, meta.json records {}", f.bytes));
    }
    if check == Check::Hashes {
        match hash_file(path) {
            Ok((_, hash)) if hash != f.blake3 => {
                return Some("does not match its recorded BLAKE3 hash".into())
            }
            Ok(_) => {}
            Err(e) => return Some(format!("is unreadable: {e}")),
        }
    }
    None
}

/// A folder's children as `(name, path, is a folder)`, sorted, without the engine's `.`-named
/// ones; an unreadable folder lists nothing (its entry's own check reports it).
fn listing(dir: &Path) -> Vec<(String, PathBuf, bool)> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<(String, PathBuf, bool)> = rd
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                e.path(),
                e.path().is_dir(),
            )
        })
        .filter(|(name, _, _)| !name.starts_with('.'))
        .collect();
    out.sort();
    out
}

/// The pid of the process of `host` that made the temporary `name`, if `name` is one:
/// `.tmp-<key>-<host>-<pid>` (an entry being written; `.tmp-<key>-<pid>` from versions before the
/// host was recorded counts as this host's), `.<key>.owner[.stale].<host>.<pid>.<n>` (a lock
/// owner file being linked or broken) and `.<file>.<host>.<pid>.<n>.tmp`
/// ([`fsutil::temp_name`]).
fn temp_owner(name: &str, host: &str) -> Option<u32> {
    let body = name.strip_prefix('.')?;
    if let Some(rest) = body.strip_prefix("tmp-") {
        let (key, rest) = rest.split_at_checked(32)?;
        let rest = rest.strip_prefix('-').filter(|_| is_key(key))?;
        return match rest.rsplit_once('-') {
            Some((h, pid)) if h == host => pid.parse().ok(),
            Some(_) => None,
            None => rest.parse().ok(),
        };
    }
    let (rest, tmp_file) = match body.strip_suffix(".tmp") {
        Some(r) => (r, true),
        None => (body, false),
    };
    let mut it = rest.rsplitn(3, '.');
    let (_n, pid, before) = (
        it.next()?.parse::<u64>().ok()?,
        it.next()?.parse::<u32>().ok()?,
        it.next()?,
    );
    let made_here = before.strip_suffix(host)?.strip_suffix('.')?;
    let is_owner_temp = made_here
        .strip_suffix(".owner")
        .or_else(|| made_here.strip_suffix(".owner.stale"))
        .is_some_and(is_key);
    (tmp_file || is_owner_temp).then_some(pid)
}

/// [`Store::sweep`] of one folder (also used on `data/runs/<pipeline>/`, whose manifests are
/// written atomically).
pub fn sweep_dir(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let host = fsutil::hostname();
    let mut removed = Vec::new();
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let owner_of = name
            .strip_prefix('.')
            .and_then(|n| n.strip_suffix(".owner"))
            .is_some_and(is_key);
        if owner_of {
            if super::lock::clear_dead_owner(&e.path()) {
                removed.push(e.path());
            }
            continue;
        }
        let Some(pid) = temp_owner(&name, &host) else {
            continue;
        };
        if fsutil::pid_alive(pid) {
            continue;
        }
        let path = e.path();
        let gone = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        if gone.is_ok() {
            removed.push(path);
        }
    }
    removed.sort();
    removed
}

/// A temporary folder in which an entry's files are made before [`Store::commit`] stores them
/// (the report draws a figure into one: its drawing code writes files, not bytes). It is removed
/// when dropped, by [`crate::interrupt`] when a signal ends the process, and, when a SIGKILL
/// leaves it, by [`Store::sweep`]: its name carries host and pid as [`fsutil::temp_name`]'s.
#[derive(Debug)]
pub struct Scratch {
    path: PathBuf,
    _registered: crate::interrupt::Registered,
}

impl Scratch {
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

impl Store {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Store { root: root.into() }
    }

    pub fn entry_dir(&self, kind: &str, key: &str) -> PathBuf {
        self.root.join(kind).join(key)
    }

    /// A folder for resumable work of an instance; it survives a killed run.
    pub fn work_dir(&self, kind: &str, key: &str) -> PathBuf {
        self.root.join(kind).join(format!(".work-{key}"))
    }

    /// Caches a kind keeps below the instance level (see `StageContext::cache_dir`).
    pub fn cache_dir(&self, kind: &str) -> PathBuf {
        self.root.join(kind).join(".cache")
    }

    /// Whether a complete entry exists (cheap: `meta.json` is present).
    pub fn exists(&self, kind: &str, key: &str) -> bool {
        self.entry_dir(kind, key).join("meta.json").is_file()
    }

    /// Reads an entry's metadata and verifies every file against its recorded hash.
    pub fn verify(&self, kind: &str, key: &str) -> Result<Meta, StoreError> {
        self.check(kind, key, Check::Hashes)
    }

    /// Reads an entry's metadata and compares every recorded file with it as `check` says; the
    /// error names every file that differs, not only the first.
    pub fn check(&self, kind: &str, key: &str, check: Check) -> Result<Meta, StoreError> {
        let dir = self.entry_dir(kind, key);
        let corrupt = |message: String| StoreError::Corrupt {
            path: dir.display().to_string(),
            message,
        };
        if dir.exists() && !dir.is_dir() {
            return Err(corrupt("a file where the entry's folder should be".into()));
        }
        let meta_path = dir.join("meta.json");
        let text = std::fs::read(&meta_path).map_err(|e| {
            corrupt(if e.kind() == std::io::ErrorKind::NotFound {
                "meta.json is missing (not a complete entry)".into()
            } else {
                format!("meta.json is unreadable: {e}")
            })
        })?;
        let meta: Meta = serde_json::from_slice(&text)
            .map_err(|e| corrupt(format!("meta.json is not an entry's metadata: {e}")))?;
        if meta.key != key {
            return Err(corrupt(format!("meta.json records key {}", meta.key)));
        }
        if meta.kind != kind {
            return Err(corrupt(format!("meta.json records kind {}", meta.kind)));
        }
        let mut wrong = Vec::new();
        for f in meta.tables.iter().chain(&meta.files) {
            if let Some(why) = file_problem(&dir.join(&f.name), f, check) {
                wrong.push(format!("{} {why}", f.name));
            }
        }
        if wrong.is_empty() {
            Ok(meta)
        } else {
            Err(corrupt(wrong.join("; ")))
        }
    }

    /// Everything wrong with one entry: damage as [`Store::check`] finds it, plus files and
    /// folders in it that its `meta.json` does not record (stray: `run` ignores them).
    pub fn inspect(&self, kind: &str, key: &str, check: Check) -> Vec<Finding> {
        let dir = self.entry_dir(kind, key);
        let meta = match self.check(kind, key, check) {
            Ok(meta) => meta,
            Err(StoreError::Corrupt { message, .. } | StoreError::Io { message, .. }) => {
                return vec![Finding::Damaged {
                    path: dir,
                    why: message,
                }]
            }
        };
        let recorded: std::collections::BTreeSet<&str> = meta
            .tables
            .iter()
            .chain(&meta.files)
            .map(|f| f.name.as_str())
            .chain(std::iter::once("meta.json"))
            .collect();
        let mut out = Vec::new();
        for (name, path, is_dir) in listing(&dir) {
            if !recorded.contains(name.as_str()) {
                out.push(Finding::Stray {
                    path,
                    why: format!(
                        "a {} in the entry that its meta.json does not record",
                        if is_dir { "folder" } else { "file" }
                    ),
                });
            }
        }
        out
    }

    /// Every entry checked as `check` says, and everything in the store that is no entry. Names
    /// starting with `.` are the engine's (`.trash/`, locks, `.work-*`, `.tmp-*`, `.cache`) and
    /// are left out; a folder of a kind not in `kinds` is stray as a whole. Changes nothing.
    pub fn audit(&self, kinds: &[&str], check: Check) -> Result<Audit, StoreError> {
        let mut audit = Audit::default();
        if !self.root.exists() {
            return Ok(audit);
        }
        if !self.root.is_dir() {
            return Err(io(&self.root, "not a folder"));
        }
        for (kind, kind_path, is_dir) in listing(&self.root) {
            if !is_dir {
                audit.findings.push(Finding::Stray {
                    path: kind_path,
                    why: "a file where the store keeps one folder per stage kind".into(),
                });
                continue;
            }
            if !kinds.contains(&kind.as_str()) {
                audit.findings.push(Finding::Stray {
                    path: kind_path,
                    why: format!("`{kind}` is not a stage kind of this build"),
                });
                continue;
            }
            for (key, path, _) in listing(&kind_path) {
                if is_key(&key) {
                    audit.findings.extend(self.inspect(&kind, &key, check));
                    audit.entries += 1;
                } else {
                    audit.findings.push(Finding::Stray {
                        path,
                        why: "not an entry (an entry's folder is named by its 32-hex-digit key)"
                            .into(),
                    });
                }
            }
        }
        Ok(audit)
    }

    /// The folder of `kind`'s locks (made if missing) and the lock timing of this process.
    fn lock_dir(&self, kind: &str) -> Result<(PathBuf, super::lock::LockTiming), StoreError> {
        let dir = self.root.join(kind);
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        let timing = super::lock::LockTiming::from_env().map_err(|message| StoreError::Io {
            path: dir.display().to_string(),
            message,
        })?;
        Ok((dir, timing))
    }

    /// Takes the lock of `key`, waiting for another process, thread or host that holds it.
    pub fn lock(&self, kind: &str, key: &str) -> Result<KeyLock, StoreError> {
        let (dir, timing) = self.lock_dir(kind)?;
        super::lock::lock(&dir, key, timing).map_err(|message| StoreError::Io {
            path: dir.display().to_string(),
            message: format!("cannot take the lock of {key}: {message}"),
        })
    }

    /// Takes the lock of `key` if no one else holds it; else who does (see
    /// [`super::lock::try_lock`]). `waiting` carries what earlier attempts saw.
    pub fn try_lock(
        &self,
        kind: &str,
        key: &str,
        waiting: &mut super::lock::Waiting,
    ) -> Result<super::lock::Attempt, StoreError> {
        let (dir, timing) = self.lock_dir(kind)?;
        super::lock::try_lock(&dir, key, timing, waiting).map_err(|message| StoreError::Io {
            path: dir.display().to_string(),
            message: format!("cannot take the lock of {key}: {message}"),
        })
    }

    /// Moves a damaged or superseded entry out of the way (kept under `.trash/` for inspection).
    pub fn retire(&self, kind: &str, key: &str) -> Result<Option<PathBuf>, StoreError> {
        let dir = self.entry_dir(kind, key);
        if !dir.exists() {
            return Ok(None);
        }
        let trash = self.root.join(".trash");
        std::fs::create_dir_all(&trash).map_err(|e| io(&trash, e))?;
        static RETIRED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = RETIRED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let stamp = (now_unix() * 1e6) as u64;
        let dest = trash.join(format!("{kind}-{key}-{stamp}-{}-{n}", std::process::id()));
        std::fs::rename(&dir, &dest).map_err(|e| io(&dir, e))?;
        Ok(Some(dest))
    }

    /// An empty [`Scratch`] folder beside the entries of `kind`, for making the files of `key`.
    pub fn scratch(&self, kind: &str, key: &str) -> Result<Scratch, StoreError> {
        let path = fsutil::temp_name(&self.root.join(kind).join(key));
        let registered = crate::interrupt::register(path.clone());
        let scratch = Scratch {
            path,
            _registered: registered,
        };
        // A leftover of an earlier process that had this pid, which no sweep judged dead.
        let _ = std::fs::remove_dir_all(&scratch.path);
        std::fs::create_dir_all(&scratch.path).map_err(|e| io(&scratch.path, e))?;
        Ok(scratch)
    }

    /// Writes an instance's output as a complete entry (temporary folder, then rename). On
    /// failure (a full disk) the temporary folder is removed again, and so it is when a signal
    /// ends the process ([`crate::interrupt`]); one a SIGKILL leaves, [`Store::sweep`] removes.
    pub fn commit(&self, meta: Meta, output: &StageOutput) -> Result<Meta, StoreError> {
        let kind_dir = self.root.join(&meta.kind);
        std::fs::create_dir_all(&kind_dir).map_err(|e| io(&kind_dir, e))?;
        let tmp = kind_dir.join(format!(
            ".tmp-{}-{}-{}",
            meta.key,
            fsutil::hostname(),
            std::process::id()
        ));
        let guard = crate::interrupt::register(tmp.clone());
        let done = self.commit_via(&tmp, meta, output, guard);
        if done.is_err() && tmp.exists() {
            let _ = std::fs::remove_dir_all(&tmp);
        }
        done
    }

    fn commit_via(
        &self,
        tmp: &Path,
        mut meta: Meta,
        output: &StageOutput,
        guard: crate::interrupt::Registered,
    ) -> Result<Meta, StoreError> {
        if tmp.exists() {
            std::fs::remove_dir_all(tmp).map_err(|e| io(tmp, e))?;
        }
        std::fs::create_dir_all(tmp).map_err(|e| io(tmp, e))?;
        meta.tables.clear();
        meta.files.clear();
        for t in &output.tables {
            let name = format!("{}.parquet", t.name);
            let path = tmp.join(&name);
            t.write_parquet(&path).map_err(|e| match e {
                // Its message names the path already.
                crate::table::TableError::Io { path, message } => StoreError::Io { path, message },
                e => io(&path, e),
            })?;
            let (bytes, blake3) = hash_file(&path)?;
            meta.tables.push(FileRecord {
                name,
                bytes,
                blake3,
                rows: Some(t.num_rows() as u64),
            });
        }
        for (name, data) in &output.files {
            let path = tmp.join(name);
            fsutil::write_atomic(&path, data).map_err(|e| io(&path, e))?;
            meta.files.push(FileRecord {
                name: name.clone(),
                bytes: data.len() as u64,
                blake3: blake3::hash(data).to_hex().to_string(),
                rows: None,
            });
        }
        let json = serde_json::to_vec_pretty(&meta).map_err(|e| io(tmp, e))?;
        let meta_path = tmp.join("meta.json");
        fsutil::write_atomic(&meta_path, &json).map_err(|e| io(&meta_path, e))?;
        let dest = self.entry_dir(&meta.kind, &meta.key);
        if dest.exists() {
            self.retire(&meta.kind, &meta.key)?;
        }
        guard.finish(|| std::fs::rename(tmp, &dest).map_err(|e| io(&dest, e)))?;
        if let Ok(dir) = File::open(self.root.join(&meta.kind)) {
            let _ = dir.sync_all();
        }
        Ok(meta)
    }

    /// Removes the temporaries that processes of this host which no longer exist left in the
    /// store (a SIGKILL, a power cut): `.tmp-*` entry folders, lock owner files and their
    /// temporaries, `.tmp` files of atomic writes and [`Scratch`] folders, in the store's folder,
    /// every kind's folder and its `.cache`. Each folder in a `.cache` is swept as a store of its
    /// own, to any depth: the report's figure cache `report/.cache/figures/` is one, with a
    /// "kind" folder per figure. A live process's own are never touched, nor another host's (its
    /// pids mean nothing here), nor `.work-*` folders (resumable work). Returns what it removed;
    /// what it cannot remove (a read-only store) it leaves.
    pub fn sweep(&self) -> Vec<PathBuf> {
        let mut removed = sweep_dir(&self.root);
        for (_, kind_dir, is_dir) in listing(&self.root) {
            if is_dir {
                removed.extend(sweep_dir(&kind_dir));
                let cache = kind_dir.join(".cache");
                removed.extend(sweep_dir(&cache));
                for (_, sub, is_dir) in listing(&cache) {
                    if is_dir {
                        removed.extend(Store::new(sub).sweep());
                    }
                }
            }
        }
        removed
    }

    /// Every entry as `(kind, key)`: a folder named by a 32-hex-digit key (not a symlink) in the
    /// folder of one of `kinds`. Anything else in the store is no entry ([`Store::audit`] calls
    /// it stray), so what removes entries never touches it.
    pub fn entries(&self, kinds: &[&str]) -> Result<Vec<(String, String)>, StoreError> {
        let mut out = Vec::new();
        for kind in kinds {
            let dir = self.root.join(kind);
            let Ok(listed) = std::fs::read_dir(&dir) else {
                continue;
            };
            for e in listed {
                let e = e.map_err(|e| io(&dir, e))?;
                let key = e.file_name().to_string_lossy().into_owned();
                if is_key(&key) && e.file_type().is_ok_and(|t| t.is_dir()) {
                    out.push((kind.to_string(), key));
                }
            }
        }
        out.sort();
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::temp_owner;

    const KEY: &str = "0123456789abcdef0123456789abcdef";

    #[test]
    fn temporaries_are_told_by_name_with_their_host_and_pid() {
        let h = "node-1.example.org";
        for (name, pid) in [
            (format!(".tmp-{KEY}-{h}-42"), Some(42)),
            (format!(".tmp-{KEY}-42"), Some(42)),
            (format!(".tmp-{KEY}-other-7"), None),
            (format!(".{KEY}.owner.{h}.42.0"), Some(42)),
            (format!(".{KEY}.owner.stale.{h}.42.3"), Some(42)),
            (format!(".{KEY}.owner.other.42.0"), None),
            (format!(".train.parquet.{h}.42.9.tmp"), Some(42)),
            (".train.parquet.other.42.9.tmp".to_string(), None),
            (format!(".work-{KEY}"), None),
            (format!(".{KEY}.lock"), None),
            (format!(".{KEY}.owner"), None),
            (format!(".tmp-nothex-{h}-42"), None),
            (KEY.to_string(), None),
        ] {
            assert_eq!(temp_owner(&name, h), pid, "{name}");
        }
    }
}
