//! What `plan` says a run would cost: per kind, the instances to compute times the rate at which
//! this store's earlier instances of that kind were computed (their `meta.json` start and finish
//! times are the history; nothing else is kept).
//!
//! Rates are per unit of work, which each kind defines through [`Stage::work`]: one instance for
//! most kinds, env steps per network width for `train` (a 1e7-step width-64 run is not a 3e6-step
//! width-16 one). The seconds are wall time of an instance as it ran, alongside whatever else ran
//! then, so the estimate says what the same machine under the same load would take.

use super::plan::Status;
use super::spec::Pipeline;
use super::stage::Registry;
use super::store::Meta;
use std::collections::BTreeMap;
use std::path::Path;

/// `(kind, work class)` → seconds per unit of work, the median over the stored instances.
pub type Rates = BTreeMap<(String, String), Rate>;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rate {
    pub seconds_per_unit: f64,
    /// Stored instances it was measured on.
    pub samples: usize,
}

/// The rates measured on the entries of `store` (entries whose metadata does not read are left out).
pub fn measured(store: &Path, registry: &Registry) -> Rates {
    let mut per: BTreeMap<(String, String), Vec<f64>> = BTreeMap::new();
    for kind in registry.kinds() {
        let Ok(dir) = std::fs::read_dir(store.join(kind.kind())) else {
            continue;
        };
        for entry in dir.flatten() {
            let Ok(text) = std::fs::read_to_string(entry.path().join("meta.json")) else {
                continue;
            };
            let Ok(meta) = serde_json::from_str::<Meta>(&text) else {
                continue;
            };
            let (class, units) = kind.work(&meta.params);
            let seconds = meta.finished_unix - meta.started_unix;
            if units > 0.0 && seconds.is_finite() && seconds >= 0.0 {
                per.entry((kind.kind().to_string(), class))
                    .or_default()
                    .push(seconds / units);
            }
        }
    }
    per.into_iter()
        .map(|(k, mut v)| {
            v.sort_by(f64::total_cmp);
            let m = v.len() / 2;
            let median = if v.len() % 2 == 1 {
                v[m]
            } else {
                (v[m - 1] + v[m]) / 2.0
            };
            (
                k,
                Rate {
                    seconds_per_unit: median,
                    samples: v.len(),
                },
            )
        })
        .collect()
}

/// The estimate of one kind's share of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct KindEstimate {
    pub kind: String,
    /// Instances `run` would compute.
    pub instances: usize,
    /// Seconds of those with a measured rate (of their class, else of the kind's nearest class).
    pub seconds: f64,
    /// Instances whose kind has no measured rate at all.
    pub unmeasured: usize,
    /// Seconds of the longest of them: no number of cores finishes the plan sooner.
    pub longest: f64,
}

fn rate_for(rates: &Rates, kind: &str, class: &str) -> Option<f64> {
    if let Some(r) = rates.get(&(kind.to_string(), class.to_string())) {
        return Some(r.seconds_per_unit);
    }
    // Another class of the same kind: the slowest, so an estimate errs long.
    rates
        .iter()
        .filter(|((k, _), _)| k == kind)
        .map(|(_, r)| r.seconds_per_unit)
        .max_by(f64::total_cmp)
}

/// Per instance, the seconds computing it would take: `Some(0.0)` if cached (or computed by an
/// earlier instance of the same key), `None` if its kind was never run on this store.
pub fn instance_seconds(p: &Pipeline, statuses: &[Status], rates: &Rates) -> Vec<Option<f64>> {
    let mut seen = std::collections::HashSet::new();
    p.instances
        .iter()
        .zip(statuses)
        .map(|(inst, status)| {
            let kind = p.stages[inst.stage].kind;
            if *status == Status::Cached || !seen.insert((kind.kind(), inst.key.as_str())) {
                return Some(0.0);
            }
            let (class, units) = kind.work(&inst.params);
            rate_for(rates, kind.kind(), &class).map(|r| r * units)
        })
        .collect()
}

/// Per kind (in pipeline order), what computing the instances that are not cached would take.
pub fn estimate(p: &Pipeline, statuses: &[Status], rates: &Rates) -> Vec<KindEstimate> {
    let mut out: Vec<KindEstimate> = Vec::new();
    // Two stages naming one computation run it once.
    let mut seen = std::collections::HashSet::new();
    for (inst, status) in p.instances.iter().zip(statuses) {
        if *status == Status::Cached {
            continue;
        }
        let kind = p.stages[inst.stage].kind;
        if !seen.insert((kind.kind(), inst.key.as_str())) {
            continue;
        }
        let k = match out.iter().position(|e| e.kind == kind.kind()) {
            Some(k) => k,
            None => {
                out.push(KindEstimate {
                    kind: kind.kind().to_string(),
                    instances: 0,
                    seconds: 0.0,
                    unmeasured: 0,
                    longest: 0.0,
                });
                out.len() - 1
            }
        };
        let (class, units) = kind.work(&inst.params);
        out[k].instances += 1;
        match rate_for(rates, kind.kind(), &class) {
            Some(r) => {
                out[k].seconds += r * units;
                out[k].longest = out[k].longest.max(r * units);
            }
            None => out[k].unmeasured += 1,
        }
    }
    out
}

/// `1 h 05 min`, `4 min 10 s`, `12 s`.
pub fn duration(seconds: f64) -> String {
    let s = seconds.round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_as_people_write_them() {
        assert_eq!(duration(12.4), "12 s");
        assert_eq!(duration(250.0), "4 min 10 s");
        assert_eq!(duration(3900.0), "1 h 05 min");
    }

    #[test]
    fn a_class_without_measurements_takes_the_kinds_slowest() {
        let mut rates = Rates::new();
        let r = |s| Rate {
            seconds_per_unit: s,
            samples: 1,
        };
        rates.insert(("train".into(), "width 16".into()), r(1e-5));
        rates.insert(("train".into(), "width 32".into()), r(3e-5));
        assert_eq!(rate_for(&rates, "train", "width 16"), Some(1e-5));
        assert_eq!(rate_for(&rates, "train", "width 64"), Some(3e-5));
        assert_eq!(rate_for(&rates, "report", ""), None);
    }
}
