//! What a run would do, and why: each instance is cached (its key is in the store, intact),
//! damaged (its entry does not match its `meta.json`: `run` moves it aside and recomputes it),
//! missing (never computed) or stale (computed before under another key — the reason names what
//! changed).
//!
//! The previous keys come from `data/runs/<pipeline>/state.json`, written after every run.

use super::spec::Pipeline;
use super::stage::{value_text, Canonical};
use super::store::{Check, Store, StoreError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What the last run recorded about one instance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub key: String,
    pub kind: String,
    pub version: u32,
    pub params: Canonical,
    pub inputs: Vec<(String, String)>,
}

/// `state.json`: instance id → record.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    pub instances: BTreeMap<String, Record>,
}

impl RunState {
    pub fn path(runs_dir: &Path, pipeline: &str) -> PathBuf {
        runs_dir.join(pipeline).join("state.json")
    }

    /// The recorded state, or empty if there is none or it is unreadable (it only explains
    /// staleness, it never decides what is cached; [`RunState::read`] says why it is unreadable).
    pub fn load(runs_dir: &Path, pipeline: &str) -> RunState {
        Self::read(runs_dir, pipeline).unwrap_or_default()
    }

    /// The recorded state (empty if there is none), or why the file that is there is none: the
    /// text names the file.
    pub fn read(runs_dir: &Path, pipeline: &str) -> Result<RunState, String> {
        let path = Self::path(runs_dir, pipeline);
        let text = match std::fs::read(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(RunState::default()),
            Err(e) => return Err(format!("{}: unreadable: {e}", path.display())),
        };
        serde_json::from_slice(&text)
            .map_err(|e| format!("{}: not a run state ({e})", path.display()))
    }

    /// Where [`super::exec::finish`] keeps an unreadable `state.json` before writing a new one.
    pub fn unreadable_path(runs_dir: &Path, pipeline: &str) -> PathBuf {
        runs_dir.join(pipeline).join("state.json.unreadable")
    }

    /// Writes the state (atomically; not at all when the file already holds it, so a run over a
    /// read-only folder that changed nothing writes nothing).
    pub fn save(&self, runs_dir: &Path, pipeline: &str) -> std::io::Result<()> {
        let path = Self::path(runs_dir, pipeline);
        let json = serde_json::to_vec_pretty(self).map_err(std::io::Error::other)?;
        if std::fs::read(&path).is_ok_and(|old| old == json) {
            return Ok(());
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        crate::fsutil::write_atomic(&path, &json)
    }
}

/// An instance's status.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "status", content = "reasons", rename_all = "snake_case")]
pub enum Status {
    Cached,
    /// The entry exists but fails the check; the reason says what is wrong.
    Damaged(String),
    Missing,
    Stale(Vec<String>),
}

impl Status {
    pub fn label(&self) -> &'static str {
        match self {
            Status::Cached => "cached",
            Status::Damaged(_) => "damaged",
            Status::Missing => "missing",
            Status::Stale(_) => "stale",
        }
    }
}

/// Why `now` differs from `before`.
fn reasons(
    before: &Record,
    kind: &str,
    version: u32,
    params: &Canonical,
    inputs: &[(String, String)],
) -> Vec<String> {
    let mut r = Vec::new();
    if before.kind != kind {
        r.push(format!("kind {} → {kind}", before.kind));
    }
    if before.version != version {
        r.push(format!("stage version {} → {version}", before.version));
    }
    for (k, v) in params {
        match before.params.get(k) {
            Some(old) if old != v => r.push(format!(
                "params.{k} {} → {}",
                value_text(old),
                value_text(v)
            )),
            None => r.push(format!("params.{k} new ({})", value_text(v))),
            _ => {}
        }
    }
    for k in before.params.keys() {
        if !params.contains_key(k) {
            r.push(format!("params.{k} removed"));
        }
    }
    let old: BTreeMap<&str, &str> = before
        .inputs
        .iter()
        .map(|(i, k)| (i.as_str(), k.as_str()))
        .collect();
    for (id, key) in inputs {
        match old.get(id.as_str()) {
            Some(k) if *k != key => r.push(format!("input {id} changed")),
            None => r.push(format!("input {id} added")),
            _ => {}
        }
    }
    for id in old.keys() {
        if !inputs.iter().any(|(i, _)| i == id) {
            r.push(format!("input {id} removed"));
        }
    }
    if r.is_empty() {
        r.push("not in the store (deleted or collected)".into());
    }
    r
}

/// The inputs of instance `i` as `(id, key)`.
pub fn input_pairs(p: &Pipeline, i: usize) -> Vec<(String, String)> {
    p.instances[i]
        .inputs
        .iter()
        .map(|&j| (p.instances[j].id.clone(), p.instances[j].key.clone()))
        .collect()
}

/// Status of every instance, in pipeline order; a stored entry is cached only if it passes
/// `check` (a damaged one would be recomputed, so calling it cached would misstate the run).
pub fn plan(p: &Pipeline, store: &Store, state: &RunState, check: Check) -> Vec<Status> {
    p.instances
        .iter()
        .enumerate()
        .map(|(i, inst)| {
            let kind = p.stages[inst.stage].kind;
            if store.entry_dir(kind.kind(), &inst.key).exists() {
                return match store.check(kind.kind(), &inst.key, check) {
                    Ok(_) => Status::Cached,
                    Err(StoreError::Corrupt { message, .. } | StoreError::Io { message, .. }) => {
                        Status::Damaged(message)
                    }
                };
            }
            match state.instances.get(&inst.id) {
                Some(before) => Status::Stale(reasons(
                    before,
                    kind.kind(),
                    kind.version(),
                    &inst.params,
                    &input_pairs(p, i),
                )),
                None => Status::Missing,
            }
        })
        .collect()
}

/// The record a run leaves for instance `i`.
pub fn record(p: &Pipeline, i: usize) -> Record {
    let inst = &p.instances[i];
    let kind = p.stages[inst.stage].kind;
    Record {
        key: inst.key.clone(),
        kind: kind.kind().to_string(),
        version: kind.version(),
        params: inst.params.clone(),
        inputs: input_pairs(p, i),
    }
}
