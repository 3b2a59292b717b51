//! Which executor runs a pipeline and what each stage asks of a cluster scheduler: the `executor:`
//! section of a pipeline file and the scheduler fields of a stage's `resources`. None of this goes
//! into keys: where an instance is computed does not change what it computes.

use std::collections::BTreeMap;

/// Where instances are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExecutorKind {
    /// Threads of the `run` process.
    #[default]
    Local,
    /// Slurm jobs (job arrays), on a store on a shared filesystem.
    Slurm,
}

impl std::str::FromStr for ExecutorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "local" => Ok(ExecutorKind::Local),
            "slurm" => Ok(ExecutorKind::Slurm),
            _ => Err(format!("unknown executor `{s}`: expected local or slurm")),
        }
    }
}

/// Scheduler requests of a stage; unset fields fall back to the kind's, then the executor's, then
/// the cluster's defaults.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SlurmResources {
    pub partition: Option<String>,
    pub account: Option<String>,
    /// Slurm's `--time` syntax (`MM`, `HH:MM:SS`, `D-HH:MM`, …).
    pub time: Option<String>,
    /// Slurm's `--mem` syntax (`2G`, `500M`).
    pub memory: Option<String>,
    pub cpus: Option<usize>,
    /// Instances computed one after the other by one array task (small instances share one
    /// allocation instead of paying the scheduler's start-up each).
    pub pack: Option<usize>,
}

impl SlurmResources {
    /// `self`'s fields, with `base`'s where `self` has none.
    pub fn over(&self, base: &SlurmResources) -> SlurmResources {
        SlurmResources {
            partition: self.partition.clone().or_else(|| base.partition.clone()),
            account: self.account.clone().or_else(|| base.account.clone()),
            time: self.time.clone().or_else(|| base.time.clone()),
            memory: self.memory.clone().or_else(|| base.memory.clone()),
            cpus: self.cpus.or(base.cpus),
            pack: self.pack.or(base.pack),
        }
    }
}

/// The `executor:` section.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutorSpec {
    /// What `run` uses without `--executor`.
    pub kind: ExecutorKind,
    pub slurm: SlurmSettings,
}

impl Default for ExecutorSpec {
    fn default() -> Self {
        ExecutorSpec {
            kind: ExecutorKind::Local,
            slurm: SlurmSettings::default(),
        }
    }
}

/// Settings of the Slurm executor.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmSettings {
    /// Requests of every stage.
    pub defaults: SlurmResources,
    /// Requests per stage kind.
    pub kinds: BTreeMap<String, SlurmResources>,
    /// `%limit` of every array: tasks of one array running at once.
    pub array_limit: usize,
    /// Most tasks (pending or running) this run keeps in the queue at once; further ready
    /// instances are submitted as earlier tasks leave it.
    pub max_jobs: usize,
    /// Most tasks in one array (Slurm's `MaxArraySize` is 1001 by default: indices 0–1000).
    pub array_size: usize,
    /// Seconds between two looks at the queue (one `squeue` call each).
    pub poll_seconds: f64,
    /// Shell lines every job runs before mwm-pipe (`module load …`, `source env.sh`).
    pub setup: Vec<String>,
    /// Extra `sbatch` options (`--qos=short`, `--constraint=avx2`).
    pub sbatch: Vec<String>,
}

impl Default for SlurmSettings {
    fn default() -> Self {
        SlurmSettings {
            defaults: SlurmResources::default(),
            kinds: BTreeMap::new(),
            array_limit: 100,
            max_jobs: 1000,
            array_size: 1000,
            poll_seconds: 5.0,
            setup: Vec::new(),
            sbatch: Vec::new(),
        }
    }
}

/// Whether `s` is a Slurm time limit: minutes, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM`,
/// `D-HH:MM:SS`, or `UNLIMITED`.
pub fn valid_time(s: &str) -> bool {
    let digits = |p: &str| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit());
    if s.eq_ignore_ascii_case("unlimited") || s.eq_ignore_ascii_case("infinite") {
        return true;
    }
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, s),
    };
    if days.is_some_and(|d| !digits(d)) {
        return false;
    }
    // `D-HH[:MM[:SS]]` and `MM[:SS]` / `HH:MM:SS` both have one to three fields.
    let parts: Vec<&str> = rest.split(':').collect();
    parts.len() <= 3 && parts.iter().all(|p| digits(p))
}

/// Whether `s` is a Slurm memory size: digits with an optional K, M, G or T suffix.
pub fn valid_memory(s: &str) -> bool {
    let num = s.trim_end_matches(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't']);
    !num.is_empty() && num.len() + 1 >= s.len() && num.bytes().all(|b| b.is_ascii_digit())
}

/// Whether `s` names partitions or an account (letters, digits, `_.-`, commas between names).
pub fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && s.split(',').all(|p| {
            !p.is_empty()
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_syntaxes_are_recognised() {
        for t in [
            "30",
            "30:00",
            "04:00:00",
            "2-00",
            "2-12:30",
            "1-00:00:00",
            "UNLIMITED",
        ] {
            assert!(valid_time(t), "{t}");
        }
        for t in ["", "4h", "1:2:3:4", "-1", "a-01", "1-"] {
            assert!(!valid_time(t), "{t}");
        }
        for m in ["2G", "500M", "1024", "4g"] {
            assert!(valid_memory(m), "{m}");
        }
        for m in ["", "G", "2GB", "1.5G", "-1"] {
            assert!(!valid_memory(m), "{m}");
        }
        assert!(valid_name("short,long") && valid_name("lab-01"));
        assert!(!valid_name("a b") && !valid_name("a,,b") && !valid_name(""));
    }

    #[test]
    fn stage_requests_override_kind_and_executor_defaults() {
        let base = SlurmResources {
            partition: Some("p".into()),
            cpus: Some(1),
            ..Default::default()
        };
        let kind = SlurmResources {
            cpus: Some(4),
            time: Some("10".into()),
            ..Default::default()
        };
        let stage = SlurmResources {
            time: Some("20".into()),
            ..Default::default()
        };
        let r = stage.over(&kind.over(&base));
        assert_eq!(r.partition.as_deref(), Some("p"));
        assert_eq!(r.cpus, Some(4));
        assert_eq!(r.time.as_deref(), Some("20"));
        assert_eq!(r.memory, None);
    }
}
