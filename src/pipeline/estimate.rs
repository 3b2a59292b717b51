//! What `plan` says a run would cost, and what `run`'s ETA says is left.
//!
//! Each kind says how much work an instance is, through [`Stage::work`]: a class and a number of
//! units (one instance for most kinds; for `train`, env steps per network width). An instance's
//! seconds are its units times the seconds per unit of its class ([`Rate`]), found in this order
//! ([`Source`]):
//!
//! 1. this store's history: the median over the stored instances of the class (their `meta.json`
//!    start and finish times; wall time as they ran, alongside whatever ran with them);
//! 2. another class of the kind on this store, scaled by the ratio of the two classes'
//!    calibrations on this CPU (a width-64 agent from this store's width-16 ones);
//! 3. the kind's calibration ([`Stage::calibrate`]): its real code timed now on a small sample
//!    (cached per CPU, src/pipeline/calibrate.rs), or a documented ratio to another kind's
//!    default class, whose rate is found the same way.
//!
//! A class none of them covers is counted apart, never as 0 s. During a run, [`Eta`] blends in
//! the wall seconds per unit of the instances the run itself finished.

use super::calibrate::Cache;
use super::plan::Status;
use super::spec::Pipeline;
use super::stage::{Calibration, Canonical, Registry, Stage};
use super::store::Meta;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// A class's history on the store.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    /// The median over the stored instances.
    pub seconds_per_unit: f64,
    /// Stored instances it was measured on.
    pub samples: usize,
    /// The params of one of them (what calibrating the class runs on).
    pub params: Canonical,
}

/// `(kind, work class)` → this store's history of it.
pub type Histories = BTreeMap<(String, String), History>;

/// The histories of the entries of `store` (entries whose metadata does not read are left out).
pub fn measured(store: &Path, registry: &Registry) -> Histories {
    let mut per: BTreeMap<(String, String), (Vec<f64>, Canonical)> = BTreeMap::new();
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
                    .or_insert_with(|| (Vec::new(), meta.params.clone()))
                    .0
                    .push(seconds / units);
            }
        }
    }
    per.into_iter()
        .map(|(k, (mut v, params))| {
            v.sort_by(f64::total_cmp);
            let m = v.len() / 2;
            let median = if v.len() % 2 == 1 {
                v[m]
            } else {
                (v[m - 1] + v[m]) / 2.0
            };
            (
                k,
                History {
                    seconds_per_unit: median,
                    samples: v.len(),
                    params,
                },
            )
        })
        .collect()
}

/// Where a class's seconds per unit come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// This store's instances of the class.
    Store { samples: usize },
    /// This store's instances of another class of the kind, times `factor`: the ratio of the two
    /// classes' calibrations on this CPU.
    OtherClass {
        class: String,
        samples: usize,
        factor: f64,
    },
    /// The kind's real code timed on this CPU (`cached`: by an earlier `plan` or `run`).
    Calibrated { what: String, cached: bool },
    /// `units` units of `kind`'s class `class` (a ratio documented at the kind), whose rate came
    /// from `of`.
    Relative {
        kind: String,
        class: String,
        units: f64,
        of: Box<Source>,
    },
}

impl Source {
    /// For `plan`'s lines: `measured on this store (12 instances)`, `calibrated on this CPU …`.
    pub fn describe(&self) -> String {
        match self {
            Source::Store { samples } => format!("measured on this store ({samples} {})", plural(*samples, "instance")),
            Source::OtherClass {
                class,
                samples,
                factor,
            } => format!(
                "from {class} on this store ({samples} {}) × {factor:.2}, the ratio calibrated on this CPU",
                plural(*samples, "instance")
            ),
            Source::Calibrated { what, cached } => format!(
                "calibrated on this CPU ({what}{})",
                if *cached { "; cached" } else { "; just now" }
            ),
            Source::Relative {
                kind,
                class,
                units,
                of,
            } => {
                let class = if class.is_empty() {
                    String::new()
                } else {
                    format!(" ({class})")
                };
                let of = match of.as_ref() {
                    Source::Store { .. } => "measured on this store",
                    Source::OtherClass { .. } => "from another class on this store",
                    Source::Calibrated { .. } => "calibrated on this CPU",
                    Source::Relative { .. } => "a ratio",
                };
                format!(
                    "≈ {} units of {kind}{class} each (a ratio measured once; {kind} {of})",
                    thousands(*units)
                )
            }
        }
    }

    /// One word for JSON: store, other_class, calibrated, relative.
    pub fn label(&self) -> &'static str {
        match self {
            Source::Store { .. } => "store",
            Source::OtherClass { .. } => "other_class",
            Source::Calibrated { .. } => "calibrated",
            Source::Relative { .. } => "relative",
        }
    }
}

fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        word.to_string()
    } else {
        format!("{word}s")
    }
}

/// `3400.0` → "3,400" (whole numbers with thousands separators; the plan's units and the
/// benches' speeds).
pub fn thousands(x: f64) -> String {
    let digits = format!("{:.0}", x.abs());
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// Seconds per unit of work of a class, and where they come from.
#[derive(Debug, Clone, PartialEq)]
pub struct Rate {
    pub seconds_per_unit: f64,
    pub source: Source,
}

/// What a kind's calibration gave for a class (memoised per `(kind, class)`).
#[derive(Debug, Clone)]
enum Calibrated {
    Measured {
        seconds_per_unit: f64,
        what: String,
        cached: bool,
    },
    Relative {
        kind: &'static str,
        units: f64,
    },
    Unknown,
}

/// Finds the rates of classes: history first, calibrations when there is none (see the module
/// docs). Measurements it makes go into `cache` (the caller saves it).
pub struct Rater<'a> {
    history: Histories,
    cache: &'a mut Cache,
    registry: Registry,
    calibrated: HashMap<(String, String), Calibrated>,
    rates: HashMap<(String, String), Option<Rate>>,
    /// Calibrations that failed, as `kind: what went wrong` (their classes are not estimated).
    pub failures: Vec<String>,
    /// Classes timed by this rater (not found in the cache).
    pub measured_now: usize,
}

impl<'a> Rater<'a> {
    pub fn new(history: Histories, cache: &'a mut Cache, registry: Registry) -> Rater<'a> {
        Rater {
            history,
            cache,
            registry,
            calibrated: HashMap::new(),
            rates: HashMap::new(),
            failures: Vec::new(),
            measured_now: 0,
        }
    }

    fn calibration(&mut self, kind: &dyn Stage, class: &str, params: &Canonical) -> Calibrated {
        let key = (kind.kind().to_string(), class.to_string());
        if let Some(c) = self.calibrated.get(&key) {
            return c.clone();
        }
        let c = if let Some(m) = self.cache.get(kind.kind(), class) {
            Calibrated::Measured {
                seconds_per_unit: m.seconds_per_unit,
                what: m.what.clone(),
                cached: true,
            }
        } else {
            match kind.calibrate(params) {
                Ok(Calibration::Measured {
                    seconds_per_unit,
                    what,
                }) if seconds_per_unit.is_finite() && seconds_per_unit > 0.0 => {
                    self.cache.put(kind.kind(), class, seconds_per_unit, &what);
                    self.measured_now += 1;
                    Calibrated::Measured {
                        seconds_per_unit,
                        what,
                        cached: false,
                    }
                }
                Ok(Calibration::Measured {
                    seconds_per_unit, ..
                }) => {
                    self.failures.push(format!(
                        "{}: calibration gave {seconds_per_unit} s per unit",
                        kind.kind()
                    ));
                    Calibrated::Unknown
                }
                Ok(Calibration::Relative { kind, units }) => Calibrated::Relative { kind, units },
                Ok(Calibration::Unknown) => Calibrated::Unknown,
                Err(e) => {
                    self.failures.push(format!(
                        "{}: calibration failed: {}",
                        kind.kind(),
                        e.chain()
                    ));
                    Calibrated::Unknown
                }
            }
        };
        self.calibrated.insert(key, c.clone());
        c
    }

    /// The rate of the class of an instance of `kind` with `params`; `None` if nothing covers it.
    pub fn rate(&mut self, kind: &dyn Stage, params: &Canonical) -> Option<Rate> {
        self.rate_of(kind, params, true)
    }

    fn rate_of(&mut self, kind: &dyn Stage, params: &Canonical, relative: bool) -> Option<Rate> {
        let (class, _) = kind.work(params);
        let key = (kind.kind().to_string(), class.clone());
        if let Some(r) = self.rates.get(&key) {
            return r.clone();
        }
        let rate = self.find(kind, &class, params, relative);
        self.rates.insert(key, rate.clone());
        rate
    }

    fn find(
        &mut self,
        kind: &dyn Stage,
        class: &str,
        params: &Canonical,
        relative: bool,
    ) -> Option<Rate> {
        let name = kind.kind();
        if let Some(h) = self.history.get(&(name.to_string(), class.to_string())) {
            return Some(Rate {
                seconds_per_unit: h.seconds_per_unit,
                source: Source::Store { samples: h.samples },
            });
        }
        match self.calibration(kind, class, params) {
            Calibrated::Measured {
                seconds_per_unit,
                what,
                cached,
            } => {
                // The kind's best-measured other class on this store, scaled by the calibrations.
                let other = self
                    .history
                    .iter()
                    .filter(|((k, _), _)| k == name)
                    .max_by_key(|(_, h)| h.samples)
                    .map(|((_, c), h)| (c.clone(), h.clone()));
                if let Some((other_class, h)) = other {
                    if let Calibrated::Measured {
                        seconds_per_unit: theirs,
                        ..
                    } = self.calibration(kind, &other_class, &h.params)
                    {
                        let factor = seconds_per_unit / theirs;
                        return Some(Rate {
                            seconds_per_unit: h.seconds_per_unit * factor,
                            source: Source::OtherClass {
                                class: other_class,
                                samples: h.samples,
                                factor,
                            },
                        });
                    }
                }
                Some(Rate {
                    seconds_per_unit,
                    source: Source::Calibrated { what, cached },
                })
            }
            // One step of ratios at most: a ratio to a kind that is itself a ratio says nothing.
            Calibrated::Relative { kind: to, units } if relative && to != name => {
                let target = self.registry.find(to)?;
                let defaults = target.resolve(&[]).ok()?;
                let (to_class, _) = target.work(&defaults);
                let r = self.rate_of(target, &defaults, false)?;
                Some(Rate {
                    seconds_per_unit: r.seconds_per_unit * units,
                    source: Source::Relative {
                        kind: to.to_string(),
                        class: to_class,
                        units,
                        of: Box::new(r.source),
                    },
                })
            }
            Calibrated::Relative { .. } | Calibrated::Unknown => None,
        }
    }
}

/// The estimate of one kind's share of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct KindEstimate {
    pub kind: String,
    /// Instances `run` would compute.
    pub instances: usize,
    /// Seconds of those with a rate.
    pub seconds: f64,
    /// Instances of classes nothing estimates (no history, no calibration).
    pub unestimated: usize,
    /// Seconds of the longest of them: no number of cores finishes the plan sooner.
    pub longest: f64,
    /// Per class estimated, where its rate came from (in the order first met).
    pub sources: Vec<(String, Source)>,
}

/// An instance `run` would compute (or finds cached), as the ETA counts it.
#[derive(Debug, Clone, PartialEq)]
pub struct Pending {
    pub id: String,
    pub kind: String,
    pub class: String,
    pub units: f64,
    /// Seconds per unit before the run; `None` if nothing estimates the class.
    pub rate: Option<f64>,
}

/// Per instance, its work and rate: zero units if cached (or computed by an earlier instance of
/// the same key).
pub fn pending(p: &Pipeline, statuses: &[Status], rater: &mut Rater) -> Vec<Pending> {
    let mut seen = std::collections::HashSet::new();
    p.instances
        .iter()
        .zip(statuses)
        .map(|(inst, status)| {
            let kind = p.stages[inst.stage].kind;
            let (class, units) = kind.work(&inst.params);
            let todo = *status != Status::Cached && seen.insert((kind.kind(), inst.key.as_str()));
            Pending {
                id: inst.id.clone(),
                kind: kind.kind().to_string(),
                class,
                units: if todo { units } else { 0.0 },
                rate: if todo {
                    rater.rate(kind, &inst.params).map(|r| r.seconds_per_unit)
                } else {
                    Some(0.0)
                },
            }
        })
        .collect()
}

/// Per kind (in pipeline order), what computing the instances that are not cached would take.
pub fn estimate(p: &Pipeline, statuses: &[Status], rater: &mut Rater) -> Vec<KindEstimate> {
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
                    unestimated: 0,
                    longest: 0.0,
                    sources: Vec::new(),
                });
                out.len() - 1
            }
        };
        let (class, units) = kind.work(&inst.params);
        let e = &mut out[k];
        e.instances += 1;
        match rater.rate(kind, &inst.params) {
            Some(r) => {
                let s = r.seconds_per_unit * units;
                e.seconds += s;
                e.longest = e.longest.max(s);
                if !e.sources.iter().any(|(c, _)| *c == class) {
                    e.sources.push((class, r.source));
                }
            }
            None => e.unestimated += 1,
        }
    }
    out
}

/// How much a class's rate before the run counts against each instance the run finished of it:
/// after one, the run's own weighs four times as much (what this run sees of the machine's load
/// beats a calibration or an older history).
const PRIOR_WEIGHT: f64 = 0.25;

/// Wall seconds and units of the instances of one class a run finished.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Observed {
    seconds: f64,
    units: f64,
    count: f64,
}

/// `run`'s estimate of what is left: the rates before the run blended with the wall seconds per
/// unit of the instances the run itself finishes, so a changed load shows.
#[derive(Debug, Clone, Default)]
pub struct Eta {
    left: HashMap<String, Pending>,
    observed: HashMap<(String, String), Observed>,
    /// Seconds taken and seconds expected before the run, over finished instances that had a
    /// rate: how much slower (or faster) this run goes than the rates said.
    taken: f64,
    expected: f64,
    finished_with_rate: f64,
}

impl Eta {
    pub fn new(pending: Vec<Pending>) -> Eta {
        Eta {
            left: pending.into_iter().map(|p| (p.id.clone(), p)).collect(),
            ..Eta::default()
        }
    }

    /// Instance `id` is done; `seconds` is its wall time if the run computed it.
    pub fn finished(&mut self, id: &str, seconds: Option<f64>) {
        let Some(p) = self.left.remove(id) else {
            return;
        };
        let Some(s) = seconds.filter(|s| s.is_finite() && *s >= 0.0) else {
            return;
        };
        if p.units <= 0.0 {
            return;
        }
        let o = self.observed.entry((p.kind, p.class)).or_default();
        o.seconds += s;
        o.units += p.units;
        o.count += 1.0;
        if let Some(r) = p.rate {
            self.taken += s;
            self.expected += r * p.units;
            self.finished_with_rate += 1.0;
        }
    }

    /// The seconds per unit of `p`'s class as the run has seen it so far.
    fn rate(&self, p: &Pending) -> Option<f64> {
        let seen = self.observed.get(&(p.kind.clone(), p.class.clone()));
        match (seen, p.rate) {
            (Some(o), Some(prior)) => Some(
                (PRIOR_WEIGHT * prior + o.count * o.seconds / o.units) / (PRIOR_WEIGHT + o.count),
            ),
            (Some(o), None) => Some(o.seconds / o.units),
            (None, Some(prior)) => Some(prior * self.load()),
            (None, None) => None,
        }
    }

    /// Taken ÷ expected over the finished instances, blended towards 1 as the rates are.
    fn load(&self) -> f64 {
        if self.expected > 0.0 {
            let n = self.finished_with_rate;
            (PRIOR_WEIGHT + n * self.taken / self.expected) / (PRIOR_WEIGHT + n)
        } else {
            1.0
        }
    }

    /// Seconds of instance time left, the longest instance left, and the instances nothing
    /// estimates.
    pub fn left(&self) -> (f64, f64, usize) {
        let mut total = 0.0;
        let mut longest: f64 = 0.0;
        let mut unknown = 0;
        for p in self.left.values() {
            match self.rate(p) {
                Some(r) => {
                    total += r * p.units;
                    longest = longest.max(r * p.units);
                }
                None => unknown += 1,
            }
        }
        (total, longest, unknown)
    }
}

/// `1 h 05 min`, `4 min 10 s`, `12 s`.
/// Work that rounds to no second is `< 1 s`, never `0 s`.
pub fn duration(seconds: f64) -> String {
    if seconds > 0.0 && seconds < 0.5 {
        return "< 1 s".to_string();
    }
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
    use crate::pipeline::stage::{Kind, StageContext, StageError, StageOutput, TableDecl};
    use std::sync::atomic::{AtomicUsize, Ordering};

    crate::params_struct! {
        /// A fake network.
        #[derive(Default)]
        pub struct NetParams {
            /// Its width.
            pub width: u64,
            /// Its steps.
            pub steps: u64,
        }
    }

    crate::params_struct! {
        /// Nothing.
        #[derive(Default)]
        pub struct NoParams {}
    }

    static NET_CALIBRATIONS: AtomicUsize = AtomicUsize::new(0);

    /// Costs `width^1.5` µs per step on the fake CPU; width 0 fails to calibrate.
    struct Net;

    impl Kind for Net {
        type Params = NetParams;
        const KIND: &'static str = "net";
        const VERSION: u32 = 1;
        const ABOUT: &'static str = "test";

        fn work(p: &NetParams) -> (String, f64) {
            (format!("width {}", p.width), p.steps as f64)
        }

        fn calibrate(p: &NetParams) -> Result<Calibration, StageError> {
            NET_CALIBRATIONS.fetch_add(1, Ordering::SeqCst);
            if p.width == 0 {
                return Err(StageError::new("no width"));
            }
            Ok(Calibration::Measured {
                seconds_per_unit: 1e-6 * (p.width as f64).powf(1.5),
                what: format!("fake updates at width {}", p.width),
            })
        }

        fn outputs() -> Vec<TableDecl> {
            vec![]
        }

        fn run(&self, _: &NetParams, _: &mut StageContext) -> Result<StageOutput, StageError> {
            Ok(StageOutput::default())
        }
    }

    /// An instance costs 1,000 steps of a default (width 0) `net`.
    struct Tally;

    impl Kind for Tally {
        type Params = NoParams;
        const KIND: &'static str = "tally";
        const VERSION: u32 = 1;
        const ABOUT: &'static str = "test";

        fn calibrate(_: &NoParams) -> Result<Calibration, StageError> {
            Ok(Calibration::Relative {
                kind: "net",
                units: 1000.0,
            })
        }

        fn outputs() -> Vec<TableDecl> {
            vec![]
        }

        fn run(&self, _: &NoParams, _: &mut StageContext) -> Result<StageOutput, StageError> {
            Ok(StageOutput::default())
        }
    }

    /// No calibration.
    struct Mystery;

    impl Kind for Mystery {
        type Params = NoParams;
        const KIND: &'static str = "mystery";
        const VERSION: u32 = 1;
        const ABOUT: &'static str = "test";

        fn outputs() -> Vec<TableDecl> {
            vec![]
        }

        fn run(&self, _: &NoParams, _: &mut StageContext) -> Result<StageOutput, StageError> {
            Ok(StageOutput::default())
        }
    }

    const FAKES: Registry = Registry::new(&[&Net, &Tally, &Mystery]);

    fn net(width: u64) -> Canonical {
        Stage::resolve(
            &Net,
            &[
                (
                    "width".into(),
                    crate::params::ParamValue::Scalar(crate::yaml::Scalar::Int(width as i64)),
                ),
                (
                    "steps".into(),
                    crate::params::ParamValue::Scalar(crate::yaml::Scalar::Int(1000)),
                ),
            ],
        )
        .unwrap()
    }

    fn history(width: u64, seconds_per_unit: f64) -> Histories {
        let mut h = Histories::new();
        h.insert(
            ("net".into(), format!("width {width}")),
            History {
                seconds_per_unit,
                samples: 3,
                params: net(width),
            },
        );
        h
    }

    fn cache() -> (tempfile::TempDir, Cache) {
        let dir = tempfile::tempdir().unwrap();
        let (cache, _) = Cache::load(&dir.path().join("calibration.json"), "fake CPU");
        (dir, cache)
    }

    #[test]
    fn an_empty_store_is_estimated_from_calibrations_measured_once() {
        let (_dir, mut cache) = cache();
        let before = NET_CALIBRATIONS.load(Ordering::SeqCst);
        let mut rater = Rater::new(Histories::new(), &mut cache, FAKES);
        let r = rater.rate(&Net, &net(16)).unwrap();
        assert!((r.seconds_per_unit - 64e-6).abs() < 1e-12);
        assert!(
            matches!(r.source, Source::Calibrated { cached: false, .. }),
            "{r:?}"
        );
        assert!(r
            .source
            .describe()
            .starts_with("calibrated on this CPU (fake updates at width 16"));
        // The same class again is the same rate, not a second measurement.
        assert_eq!(rater.rate(&Net, &net(16)), Some(r));
        assert_eq!(rater.measured_now, 1);
        // A later rater finds it in the cache.
        let mut again = Rater::new(Histories::new(), &mut cache, FAKES);
        let r = again.rate(&Net, &net(16)).unwrap();
        assert!(
            matches!(r.source, Source::Calibrated { cached: true, .. }),
            "{r:?}"
        );
        assert_eq!(again.measured_now, 0);
        assert!(NET_CALIBRATIONS.load(Ordering::SeqCst) > before);
    }

    #[test]
    fn history_wins_and_another_width_is_scaled_by_the_calibrations() {
        let (_dir, mut cache) = cache();
        // The store ran width 16 at three times the calibrated cost (a loaded machine).
        let mut rater = Rater::new(history(16, 192e-6), &mut cache, FAKES);
        let r = rater.rate(&Net, &net(16)).unwrap();
        assert_eq!(r.source, Source::Store { samples: 3 });
        assert_eq!(r.seconds_per_unit, 192e-6);
        // Width 64 costs 8 times width 16 on this CPU: so 8 times the store's rate.
        let r = rater.rate(&Net, &net(64)).unwrap();
        let Source::OtherClass { class, factor, .. } = &r.source else {
            panic!("{r:?}");
        };
        assert_eq!(class, "width 16");
        assert!((factor - 8.0).abs() < 1e-9, "{factor}");
        assert!((r.seconds_per_unit - 8.0 * 192e-6).abs() < 1e-12);
    }

    #[test]
    fn ratios_follow_their_kind_and_nothing_is_never_zero() {
        let (_dir, mut cache) = cache();
        let tally = Stage::resolve(&Tally, &[]).unwrap();
        // The default net (width 0) fails to calibrate: the ratio has nothing to go by.
        let mut rater = Rater::new(Histories::new(), &mut cache, FAKES);
        assert_eq!(rater.rate(&Tally, &tally), None);
        assert_eq!(rater.failures, ["net: calibration failed: no width"]);
        // With the default net's history on the store, a tally is 1,000 of its steps.
        let mut rater = Rater::new(history(0, 2e-6), &mut cache, FAKES);
        let r = rater.rate(&Tally, &tally).unwrap();
        assert!((r.seconds_per_unit - 2e-3).abs() < 1e-12);
        assert!(
            matches!(r.source, Source::Relative { ref kind, units, .. } if kind == "net" && units == 1000.0)
        );
        // A kind without calibration or history has no rate.
        let mystery = Stage::resolve(&Mystery, &[]).unwrap();
        assert_eq!(rater.rate(&Mystery, &mystery), None);
    }

    fn item(id: &str, class: &str, units: f64, rate: Option<f64>) -> Pending {
        Pending {
            id: id.into(),
            kind: "net".into(),
            class: class.into(),
            units,
            rate,
        }
    }

    #[test]
    fn the_eta_blends_in_what_the_run_finished() {
        let mut eta = Eta::new(vec![
            item("a", "width 16", 100.0, Some(1.0)),
            item("b", "width 16", 100.0, Some(1.0)),
            item("c", "width 64", 10.0, Some(10.0)),
            item("d", "new", 5.0, None),
        ]);
        assert_eq!(eta.left(), (300.0, 100.0, 1));
        // `a` took twice its estimate: width 16 now goes at (0.25 × 1 + 2) / 1.25, and the load
        // (the same ×1.8) shows on width 64 too.
        eta.finished("a", Some(200.0));
        let (total, longest, unknown) = eta.left();
        assert!((total - (180.0 + 180.0)).abs() < 1e-9, "{total}");
        assert!(
            (longest - 180.0).abs() < 1e-9 && unknown == 1,
            "{longest} {unknown}"
        );
        // A class without a rate gets the run's own once one of it finished.
        let mut eta = Eta::new(vec![
            item("d", "new", 5.0, None),
            item("e", "new", 10.0, None),
        ]);
        assert_eq!(eta.left(), (0.0, 0.0, 2));
        eta.finished("d", Some(10.0));
        assert_eq!(eta.left(), (20.0, 20.0, 0));
        // Cached and failed instances leave the count without a rate of their own.
        eta.finished("e", None);
        assert_eq!(eta.left(), (0.0, 0.0, 0));
    }

    #[test]
    fn durations_read_as_people_write_them() {
        assert_eq!(duration(12.4), "12 s");
        assert_eq!(duration(250.0), "4 min 10 s");
        assert_eq!(duration(3900.0), "1 h 05 min");
        assert_eq!(duration(0.2), "< 1 s");
        assert_eq!(duration(0.0), "0 s");
    }
}
