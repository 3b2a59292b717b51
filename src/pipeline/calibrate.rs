//! The calibration cache: seconds per unit of work that kinds measured on this machine
//! ([`super::stage::Calibration::Measured`]), kept in `data/calibration.json` per CPU so `plan`
//! measures each class once. Not a store entry: no key, no hashes; deleting it (or
//! `plan --recalibrate`) only makes the next `plan` measure again.
//!
//! A CPU is its model string, logical cores and SIMD features ([`cpu_key`]); a measurement also
//! records the build it timed (the git revision), so a faster trainer is measured anew.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Bumped when the file's layout changes; a file of another version is measured anew.
const FORMAT: u32 = 1;

/// The revision of the code whose speed a measurement is.
const BUILD: &str = env!("MWM_GIT_REV");

#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("reading {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{} is not a calibration file ({source}); it is measured anew", path.display())]
    Parse {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// One measurement.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Measurement {
    pub seconds_per_unit: f64,
    /// What ran (`PPO updates at width 16`).
    pub what: String,
    /// The git revision timed.
    pub build: String,
    /// When (Unix seconds).
    pub measured_unix: f64,
}

#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
struct File {
    format: u32,
    /// CPU key → `kind/class` → measurement.
    cpus: BTreeMap<String, BTreeMap<String, Measurement>>,
}

/// The cache as read from its file, for this CPU.
#[derive(Debug)]
pub struct Cache {
    path: PathBuf,
    cpu: String,
    file: File,
    changed: bool,
}

/// This machine as the cache names it: the CPU model and logical cores (as the benches print
/// them) and the SIMD features the kernels choose by.
pub fn cpu_key() -> String {
    format!(
        "{}; {}",
        crate::machine::cpu_description(),
        crate::machine::cpu_features()
    )
}

fn entry(kind: &str, class: &str) -> String {
    format!("{kind}/{class}")
}

impl Cache {
    /// The cache at `path` for CPU `cpu`: empty if there is no file; an unreadable or foreign file
    /// gives an empty cache and the error (to warn about; saving replaces the file).
    pub fn load(path: &Path, cpu: &str) -> (Cache, Option<CacheError>) {
        let mut cache = Cache {
            path: path.to_path_buf(),
            cpu: cpu.to_string(),
            file: File {
                format: FORMAT,
                ..File::default()
            },
            changed: false,
        };
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return (cache, None),
            Err(source) => {
                let path = path.to_path_buf();
                return (cache, Some(CacheError::Read { path, source }));
            }
        };
        match serde_json::from_str::<File>(&text) {
            Ok(file) if file.format == FORMAT => cache.file = file,
            Ok(_) => {}
            Err(source) => {
                let path = path.to_path_buf();
                return (cache, Some(CacheError::Parse { path, source }));
            }
        }
        (cache, None)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn cpu(&self) -> &str {
        &self.cpu
    }

    /// This CPU's measurement of `(kind, class)` by this build, if any.
    pub fn get(&self, kind: &str, class: &str) -> Option<&Measurement> {
        self.file
            .cpus
            .get(&self.cpu)?
            .get(&entry(kind, class))
            .filter(|m| m.build == BUILD)
    }

    /// Records a measurement made now by this build.
    pub fn put(&mut self, kind: &str, class: &str, seconds_per_unit: f64, what: &str) {
        let measured_unix = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        self.file.cpus.entry(self.cpu.clone()).or_default().insert(
            entry(kind, class),
            Measurement {
                seconds_per_unit,
                what: what.to_string(),
                build: BUILD.to_string(),
                measured_unix,
            },
        );
        self.changed = true;
    }

    /// Forgets this CPU's measurements (`plan --recalibrate`).
    pub fn clear(&mut self) {
        if self.file.cpus.remove(&self.cpu).is_some() {
            self.changed = true;
        }
    }

    /// Writes the file if anything was measured: to a temporary beside it, then renamed over it.
    pub fn save(&mut self) -> Result<(), CacheError> {
        if !self.changed {
            return Ok(());
        }
        let write = |path: &Path| -> std::io::Result<()> {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)?;
            }
            let name = path.file_name().map_or_else(
                || "calibration.json".into(),
                |n| n.to_string_lossy().into_owned(),
            );
            let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
            let text = serde_json::to_string_pretty(&self.file).map_err(std::io::Error::other)?;
            std::fs::write(&tmp, text + "\n")
                .and_then(|()| std::fs::rename(&tmp, path))
                .inspect_err(|_| {
                    let _ = std::fs::remove_file(&tmp);
                })
        };
        write(&self.path).map_err(|source| CacheError::Write {
            path: self.path.clone(),
            source,
        })?;
        self.changed = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measurements_are_kept_per_cpu_and_build() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("data/calibration.json");
        let (mut cache, err) = Cache::load(&path, "CPU A; avx2 fma");
        assert!(err.is_none());
        assert_eq!(cache.get("train", "width 16"), None);
        cache.put("train", "width 16", 2e-5, "PPO updates at width 16");
        cache.save().unwrap();

        let (same, _) = Cache::load(&path, "CPU A; avx2 fma");
        let m = same.get("train", "width 16").unwrap();
        assert_eq!(m.seconds_per_unit, 2e-5);
        assert_eq!(m.build, BUILD);
        assert_eq!(same.get("train", "width 64"), None);
        // Another CPU, or the same model without the same features, has measured nothing.
        let (other, _) = Cache::load(&path, "CPU A; no avx2");
        assert_eq!(other.get("train", "width 16"), None);

        // Another CPU's measurements stay when this one's are added; no temporary is left.
        let (mut b, _) = Cache::load(&path, "CPU B; avx2");
        b.put("train", "width 16", 5e-5, "PPO updates at width 16");
        b.save().unwrap();
        let (a, _) = Cache::load(&path, "CPU A; avx2 fma");
        assert_eq!(a.get("train", "width 16").unwrap().seconds_per_unit, 2e-5);
        let names: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["calibration.json"]);

        // A measurement of another build is measured anew.
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace(&format!("\"build\": \"{BUILD}\""), "\"build\": \"older\"");
        std::fs::write(&path, text).unwrap();
        let (a, _) = Cache::load(&path, "CPU A; avx2 fma");
        assert_eq!(a.get("train", "width 16"), None);
    }

    #[test]
    fn a_damaged_file_is_an_empty_cache_and_a_warning() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("calibration.json");
        std::fs::write(&path, "{ not json").unwrap();
        let (mut cache, err) = Cache::load(&path, "CPU A");
        assert!(matches!(err, Some(CacheError::Parse { .. })), "{err:?}");
        assert_eq!(cache.get("train", "width 16"), None);
        cache.put("train", "width 16", 1e-5, "x");
        cache.save().unwrap();
        let (again, err) = Cache::load(&path, "CPU A");
        assert!(err.is_none());
        assert!(again.get("train", "width 16").is_some());
    }

    #[test]
    fn the_cpu_key_names_model_and_features() {
        let key = cpu_key();
        assert!(key.starts_with(&crate::machine::cpu_description()), "{key}");
        assert!(key.ends_with(&crate::machine::cpu_features()), "{key}");
    }
}
