//! Animal-track strategies in a lab's own words: vocabularies (Gehring et al. 2015's, Garthe et al.
//! 2009's / Rtrack's, or whatever a labels file uses) with their spatial / non-spatial mapping, hand
//! labels of whole tracks (one or more tags each), a decision list in Gehring's vocabulary whose
//! thresholds are tuned on labelled tracks, a random forest fitted on a lab's own labels, and
//! leave-animals-out scores (accuracy, per-class recall, Cohen's κ) of either.
//!
//! A track may carry several tags (Gehring et al. label every strategy seen in a trial: `TT IC`).
//! The strategy level is scored on single-tag tracks; the spatial level on tracks whose tags all
//! lie on one side. Both classifiers are fitted the same way: every tag of a one-sided track is
//! one training row for the forest (a `TT IC` track teaches both words); the rules are tuned to
//! the sum of the two accuracies. `docs/animal_tracks.md` has the measured numbers.

use super::animal::{AnimalStrategy, TrackFeatures};
use super::forest::{Forest, ForestError, ForestParams};

/// Number of numeric features of a track ([`TrackFeatures::values`]).
pub const N_FEATURES: usize = TrackFeatures::NAMES.len();

/// One track's features as numbers.
pub type Row = [f64; N_FEATURES];

/// One strategy of a vocabulary.
#[derive(Debug, Clone, PartialEq)]
pub struct Class {
    /// How labels files write it (`DF`, `thigmotaxis`); matched case-insensitively.
    pub code: String,
    /// The long name, also accepted in labels files (`direct_finding`); the code in a lab's own
    /// vocabulary.
    pub name: String,
    /// Spatial (goal-directed) or not; `None` when no mapping was given.
    pub spatial: Option<bool>,
}

/// The words a set of labels is written in.
#[derive(Debug, Clone, PartialEq)]
pub struct Vocabulary {
    /// `gehring`, `garthe`, or `own` for a labels file's own words.
    pub name: String,
    pub classes: Vec<Class>,
}

fn class(code: &str, name: &str, spatial: bool) -> Class {
    Class {
        code: code.into(),
        name: name.into(),
        spatial: Some(spatial),
    }
}

/// Lower case, spaces and `-` as `_`: how tags and names are compared.
fn normalise(s: &str) -> String {
    s.trim().to_lowercase().replace([' ', '-'], "_")
}

impl Vocabulary {
    /// The shipped vocabularies' names (`rtrack` is accepted for `garthe`).
    pub const SHIPPED: [&'static str; 2] = ["gehring", "garthe"];

    /// Gehring, Luksys, Sandi & Vasilaki 2015 (Sci Rep 5:14562), whole-track tags: thigmotaxis,
    /// incursion and scanning non-spatial; scanning target, self orienting and direct finding
    /// spatial (goal-directed), as that study groups them.
    pub fn gehring() -> Vocabulary {
        Vocabulary {
            name: "gehring".into(),
            classes: vec![
                class("TT", "thigmotaxis", false),
                class("IC", "incursion", false),
                class("SC", "scanning", false),
                class("ST", "scanning_target", true),
                class("SO", "self_orienting", true),
                class("DF", "direct_finding", true),
            ],
        }
    }

    /// Garthe et al. 2009 / Rtrack, as [`AnimalStrategy`] names them (without `unknown`).
    pub fn garthe() -> Vocabulary {
        Vocabulary {
            name: "garthe".into(),
            classes: AnimalStrategy::ALL
                .iter()
                .filter(|s| **s != AnimalStrategy::Unknown)
                .map(|s| class(s.name(), s.name(), s.is_spatial()))
                .collect(),
        }
    }

    /// A shipped vocabulary by name.
    pub fn shipped(name: &str) -> Option<Vocabulary> {
        match normalise(name).as_str() {
            "gehring" => Some(Vocabulary::gehring()),
            "garthe" | "rtrack" => Some(Vocabulary::garthe()),
            _ => None,
        }
    }

    /// The class a tag names (its code or its long name, any case), if any.
    pub fn index(&self, tag: &str) -> Option<usize> {
        let t = normalise(tag);
        self.classes
            .iter()
            .position(|c| normalise(&c.code) == t || normalise(&c.name) == t)
    }

    /// Whether every class is mapped onto spatial or non-spatial.
    pub fn has_mapping(&self) -> bool {
        self.classes.iter().all(|c| c.spatial.is_some())
    }

    /// The classes' codes.
    pub fn codes(&self) -> Vec<String> {
        self.classes.iter().map(|c| c.code.clone()).collect()
    }

    /// The paper's class (docs/animal_tracks.md) of class `k` of a shipped vocabulary: Garthe's
    /// words as [`AnimalStrategy::paper_class`]; Gehring's direct finding `direct`, scanning target
    /// and self orienting `uncertain_direct` (to the platform after a detour or a search), and the
    /// non-spatial thigmotaxis, incursion and scanning `circling`. `None` in a file's own words.
    pub fn paper_class(&self, k: usize) -> Option<&'static str> {
        let code = self.classes.get(k)?.code.as_str();
        match self.name.as_str() {
            "gehring" => Some(match code {
                "DF" => "direct",
                "ST" | "SO" => "uncertain_direct",
                _ => "circling",
            }),
            "garthe" => AnimalStrategy::ALL
                .iter()
                .find(|s| s.name() == code)
                .map(|s| s.paper_class()),
            _ => None,
        }
    }

    /// The same vocabulary with `spatial` the spatial classes and every other one non-spatial.
    /// Fails naming a listed word that is none of the classes.
    pub fn with_spatial(mut self, spatial: &[String]) -> Result<Vocabulary, String> {
        let mut is = vec![false; self.classes.len()];
        for s in spatial {
            let k = self.index(s).ok_or_else(|| {
                format!(
                    "`{s}` is not a class of the {} vocabulary ({})",
                    self.name,
                    self.codes().join(", ")
                )
            })?;
            is[k] = true;
        }
        for (c, s) in self.classes.iter_mut().zip(is) {
            c.spatial = Some(s);
        }
        Ok(self)
    }
}

/// The Gehring word nearest to each Garthe / Rtrack strategy, for comparing the Garthe rules' calls
/// with Gehring labels word for word (`None`: no counterpart). Random path and chaining go to
/// incursion (unstructured swims away from the wall), circling to scanning, directed and focal
/// search to scanning target, corrected search (a wrong start, then straight in) to self orienting.
pub fn garthe_in_gehring(s: AnimalStrategy) -> Option<&'static str> {
    match s {
        AnimalStrategy::Thigmotaxis => Some("TT"),
        AnimalStrategy::RandomPath | AnimalStrategy::Chaining => Some("IC"),
        AnimalStrategy::Scanning | AnimalStrategy::Circling => Some("SC"),
        AnimalStrategy::DirectedSearch | AnimalStrategy::FocalSearch => Some("ST"),
        AnimalStrategy::CorrectedSearch => Some("SO"),
        AnimalStrategy::DirectPath => Some("DF"),
        AnimalStrategy::Immobile | AnimalStrategy::Unknown => None,
    }
}

/// The hand label of one track.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackLabel {
    /// The labels file's line (1 = its first line).
    pub line: usize,
    pub episode: i64,
    /// Classes of the vocabulary, distinct, in the file's order.
    pub tags: Vec<usize>,
    /// The animal, when the file names one.
    pub animal: Option<String>,
}

impl TrackLabel {
    /// The class of a single-tag track.
    pub fn single(&self) -> Option<usize> {
        match self.tags.as_slice() {
            [k] => Some(*k),
            _ => None,
        }
    }

    /// The side (spatial or not) of a track whose tags all lie on one side; `None` for a mixed
    /// track or a vocabulary without a mapping.
    pub fn side(&self, vocabulary: &Vocabulary) -> Option<bool> {
        let mut sides = self.tags.iter().map(|&k| vocabulary.classes[k].spatial);
        let first = sides.next()??;
        sides.all(|s| s == Some(first)).then_some(first)
    }
}

/// A labels file read against a vocabulary.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackLabels {
    pub vocabulary: Vocabulary,
    pub rows: Vec<TrackLabel>,
    /// The column the tags were read from.
    pub tag_column: String,
    /// The column the animals were read from, if any.
    pub animal_column: Option<String>,
}

/// A labels file that cannot be used; names the file, and the line and column at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackLabelsError {
    #[error("{origin}: {message}")]
    File { origin: String, message: String },
    #[error("{origin}: line {line}, column `{column}`: {message}")]
    Field {
        origin: String,
        line: usize,
        column: String,
        message: String,
    },
}

/// The tag column looked for when none is named, in this order.
pub const TAG_COLUMNS: [&str; 4] = ["labels", "label", "class", "strategy"];
/// The animal column looked for when none is named, in this order.
pub const ANIMAL_COLUMNS: [&str; 6] = ["animal", "rat", "mouse", "subject", "id", "rat_id"];

/// How to read a labels file.
#[derive(Debug, Clone, Default)]
pub struct LabelsSpec {
    /// The tag column; default the first of [`TAG_COLUMNS`] the header has.
    pub tag_column: Option<String>,
    /// The animal column; default the first of [`ANIMAL_COLUMNS`] the header has (none is fine).
    pub animal_column: Option<String>,
    /// A shipped vocabulary every tag must belong to; `None`: the file's own words.
    pub vocabulary: Option<Vocabulary>,
    /// The spatial classes, overriding the vocabulary's mapping (required for a spatial level in
    /// a file's own words).
    pub spatial: Option<Vec<String>>,
}

/// Reads a labels CSV: a header, then one row per track with an `episode` (integer) and a tag
/// column of tags separated by spaces or `;` (an empty cell: not labelled, skipped); `#` lines and
/// blank lines are skipped, fields may be double-quoted. A tag outside a given vocabulary, a
/// repeated episode, a row of the wrong width or an episode that is not an integer is refused,
/// naming the line and column.
pub fn parse_track_labels(
    text: &str,
    origin: &str,
    spec: &LabelsSpec,
) -> Result<TrackLabels, TrackLabelsError> {
    let file = |message: String| TrackLabelsError::File {
        origin: origin.into(),
        message,
    };
    let field = |line: usize, column: &str, message: String| TrackLabelsError::Field {
        origin: origin.into(),
        line,
        column: column.into(),
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines
        .next()
        .ok_or_else(|| file("empty: expected a header with `episode` and a tag column".into()))?;
    let header: Vec<String> = super::biology::fields(header)
        .map_err(|m| field(header_line, "header", m))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let find = |name: &str| header.iter().position(|h| normalise(h) == normalise(name));
    let episode_col = find("episode").ok_or_else(|| {
        file(format!(
            "no `episode` column (header: {})",
            header.join(",")
        ))
    })?;
    let tag_col = match &spec.tag_column {
        Some(c) => find(c).ok_or_else(|| {
            file(format!(
                "no tag column `{c}` (header: {})",
                header.join(",")
            ))
        })?,
        None => TAG_COLUMNS.iter().find_map(|c| find(c)).ok_or_else(|| {
            file(format!(
                "no tag column: expected one of {} (or name it), header: {}",
                TAG_COLUMNS.join(", "),
                header.join(",")
            ))
        })?,
    };
    let animal_col = match &spec.animal_column {
        Some(c) => Some(find(c).ok_or_else(|| {
            file(format!(
                "no animal column `{c}` (header: {})",
                header.join(",")
            ))
        })?),
        None => ANIMAL_COLUMNS.iter().find_map(|c| find(c)),
    };
    let tag_name = header[tag_col].clone();
    let mut own: Vec<String> = Vec::new();
    let mut raw: Vec<(usize, i64, Vec<String>, Option<String>)> = Vec::new();
    let mut seen = std::collections::BTreeMap::new();
    for (line, text) in lines {
        let f = super::biology::fields(text).map_err(|m| field(line, "row", m))?;
        if f.len() != header.len() {
            return Err(field(
                line,
                "row",
                format!("{} fields, the header has {}", f.len(), header.len()),
            ));
        }
        let ep = f[episode_col].trim();
        let episode: i64 = ep.parse().map_err(|_| {
            field(
                line,
                &header[episode_col],
                format!("`{ep}` is not an episode number"),
            )
        })?;
        let tags: Vec<String> = f[tag_col]
            .split(|c: char| c.is_whitespace() || c == ';')
            .filter(|t| !t.is_empty())
            .map(str::to_string)
            .collect();
        if tags.is_empty() {
            continue;
        }
        if let Some(first) = seen.insert(episode, line) {
            return Err(field(
                line,
                &header[episode_col],
                format!("episode {episode} is labelled twice (first on line {first})"),
            ));
        }
        let animal = match animal_col {
            Some(c) => {
                let a = f[c].trim();
                if a.is_empty() {
                    return Err(field(
                        line,
                        &header[c],
                        "no animal given (every labelled track needs one)".into(),
                    ));
                }
                Some(a.to_string())
            }
            None => None,
        };
        for t in &tags {
            if !own.iter().any(|o| normalise(o) == normalise(t)) {
                own.push(t.clone());
            }
        }
        raw.push((line, episode, tags, animal));
    }
    let vocabulary = match &spec.vocabulary {
        Some(v) => v.clone(),
        None => Vocabulary {
            name: "own".into(),
            classes: own
                .iter()
                .map(|t| Class {
                    code: t.clone(),
                    name: t.clone(),
                    spatial: None,
                })
                .collect(),
        },
    };
    let vocabulary = match &spec.spatial {
        Some(s) => vocabulary
            .with_spatial(s)
            .map_err(|m| file(format!("spatial classes: {m}")))?,
        None => vocabulary,
    };
    let mut rows = Vec::with_capacity(raw.len());
    for (line, episode, tags, animal) in raw {
        let mut idx: Vec<usize> = Vec::new();
        for t in &tags {
            let k = vocabulary.index(t).ok_or_else(|| {
                field(
                    line,
                    &tag_name,
                    format!(
                        "`{t}` is not a class of the {} vocabulary ({})",
                        vocabulary.name,
                        vocabulary.codes().join(", ")
                    ),
                )
            })?;
            if !idx.contains(&k) {
                idx.push(k);
            }
        }
        rows.push(TrackLabel {
            line,
            episode,
            tags: idx,
            animal,
        });
    }
    if rows.is_empty() {
        return Err(file(format!("no labelled track (column `{tag_name}`)")));
    }
    Ok(TrackLabels {
        vocabulary,
        rows,
        tag_column: tag_name,
        animal_column: animal_col.map(|c| header[c].clone()),
    })
}

/// A confusion matrix over named classes: `counts[truth][predicted]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    pub classes: Vec<String>,
    pub counts: Vec<Vec<usize>>,
}

impl Matrix {
    pub fn new(classes: Vec<String>) -> Matrix {
        let n = classes.len();
        Matrix {
            classes,
            counts: vec![vec![0; n]; n],
        }
    }

    pub fn add(&mut self, truth: usize, predicted: usize) {
        self.counts[truth][predicted] += 1;
    }

    pub fn total(&self) -> usize {
        self.counts.iter().flatten().sum()
    }

    /// Fraction on the diagonal (NaN when empty).
    pub fn accuracy(&self) -> f64 {
        let right: usize = (0..self.classes.len()).map(|k| self.counts[k][k]).sum();
        right as f64 / self.total() as f64
    }

    /// Cohen's κ: (p_o − p_e) / (1 − p_e), p_e from the row and column totals (NaN when empty or
    /// when chance agreement is certain).
    pub fn kappa(&self) -> f64 {
        let n = self.total() as f64;
        let k = self.classes.len();
        let po = self.accuracy();
        let pe: f64 = (0..k)
            .map(|c| {
                let row: usize = self.counts[c].iter().sum();
                let col: usize = self.counts.iter().map(|r| r[c]).sum();
                row as f64 * col as f64 / (n * n)
            })
            .sum();
        if pe >= 1.0 {
            f64::NAN
        } else {
            (po - pe) / (1.0 - pe)
        }
    }

    /// (right, labelled) of class `k`.
    pub fn recall(&self, k: usize) -> (usize, usize) {
        (self.counts[k][k], self.counts[k].iter().sum())
    }

    /// A plain-text table (rows = truth, columns = predicted, each row with its recall); a column
    /// for every class labelled or predicted, a row for every class labelled.
    pub fn render(&self) -> String {
        let k = self.classes.len();
        let used: Vec<usize> = (0..k)
            .filter(|&c| {
                self.counts[c].iter().sum::<usize>()
                    + self.counts.iter().map(|r| r[c]).sum::<usize>()
                    > 0
            })
            .collect();
        let w = used
            .iter()
            .map(|&c| self.classes[c].len())
            .max()
            .unwrap_or(0)
            .max(6);
        let corner = "truth \\ →";
        let lw = w.max(corner.chars().count());
        let mut s = format!("  {corner:>lw$} |");
        for &c in &used {
            s.push_str(&format!(" {:>w$}", self.classes[c]));
        }
        s.push_str(&format!(" | {:>8}\n", "recall"));
        for &t in used.iter().filter(|&&t| self.recall(t).1 > 0) {
            s.push_str(&format!("  {:>lw$} |", self.classes[t]));
            for &p in &used {
                s.push_str(&format!(" {:>w$}", self.counts[t][p]));
            }
            let (r, n) = self.recall(t);
            s.push_str(&format!(
                " | {r}/{n} ({:.1} %)\n",
                100.0 * r as f64 / n as f64
            ));
        }
        s
    }
}

/// Scores of one classifier's calls against hand labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Scores {
    /// Single-tag tracks: the vocabulary's classes, plus `none` (calls outside the vocabulary).
    pub strategy: Matrix,
    /// One-sided tracks: spatial, non-spatial, plus `none`; `None` without a mapping.
    pub spatial: Option<Matrix>,
}

/// Scores calls (`predicted[k]` for `labels[k]`: a class of `vocabulary`, or `None` for a call
/// outside it) at the strategy level (single-tag tracks) and, with a mapping, the spatial level
/// (one-sided tracks).
pub fn score(
    labels: &[TrackLabel],
    predicted: &[Option<usize>],
    vocabulary: &Vocabulary,
) -> Scores {
    let n = vocabulary.classes.len();
    let mut classes = vocabulary.codes();
    classes.push("none".into());
    let mut strategy = Matrix::new(classes);
    let mut spatial = vocabulary
        .has_mapping()
        .then(|| Matrix::new(vec!["spatial".into(), "non-spatial".into(), "none".into()]));
    for (l, p) in labels.iter().zip(predicted) {
        if let Some(t) = l.single() {
            strategy.add(t, p.unwrap_or(n));
        }
        if let (Some(m), Some(side)) = (spatial.as_mut(), l.side(vocabulary)) {
            let called = match p {
                Some(k) => usize::from(vocabulary.classes[*k].spatial != Some(true)),
                None => 2,
            };
            m.add(usize::from(!side), called);
        }
    }
    Scores { strategy, spatial }
}

/// Which side of a threshold a condition wants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    AtLeast,
    AtMost,
}

/// One condition of a calibrated rule: a feature (by its name in [`TrackFeatures::NAMES`]) at least
/// or at most a threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condition {
    pub feature: &'static str,
    pub bound: Bound,
    pub threshold: f64,
}

impl Condition {
    fn holds(&self, row: &Row) -> bool {
        let v = row[feature_index(self.feature)];
        match self.bound {
            Bound::AtLeast => v >= self.threshold,
            Bound::AtMost => v <= self.threshold,
        }
    }
}

/// The position of a feature name in [`TrackFeatures::NAMES`].
///
/// # Panics
/// On a name that is not a feature (the rule lists below are the only callers, and a test checks
/// every name they use).
fn feature_index(name: &str) -> usize {
    TrackFeatures::NAMES
        .iter()
        .position(|n| *n == name)
        .unwrap_or_else(|| panic!("`{name}` is not a track feature"))
}

/// A decision list over track features whose thresholds can be tuned on labelled tracks: the first
/// rule whose conditions all hold names the class; `otherwise` if none does.
#[derive(Debug, Clone, PartialEq)]
pub struct RuleList {
    /// (class code, conditions), tried in order.
    pub rules: Vec<(&'static str, Vec<Condition>)>,
    /// The class of a track no rule accepts.
    pub otherwise: &'static str,
}

fn at_least(feature: &'static str, threshold: f64) -> Condition {
    Condition {
        feature,
        bound: Bound::AtLeast,
        threshold,
    }
}

fn at_most(feature: &'static str, threshold: f64) -> Condition {
    Condition {
        feature,
        bound: Bound::AtMost,
        threshold,
    }
}

impl RuleList {
    /// Gehring's vocabulary as a decision list, with thresholds reasoned from the words' meanings
    /// before any labelled track was looked at: the starting point of [`RuleList::tune`].
    ///
    /// 1. DF: reached the platform on a near-straight course (efficiency ≥ 0.7, ≥ 80 % of the time
    ///    in the ±20° goal corridor, as the Garthe rules' direct path).
    /// 2. SO: reached it after a short swim (≤ 3 R of path) whose final approach is straight
    ///    (approach efficiency ≥ 0.7): one orienting loop, then to the goal.
    /// 3. ST: stays near the platform (mean distance ≤ 0.5 R), reached or not.
    /// 4. TT: ≥ 65 % of the time in the wall zone (Garthe's thigmotaxis).
    /// 5. SC: a compact central search (mean distance to the centre ≤ 0.6 R, coverage ≤ 0.5).
    /// 6. IC otherwise: excursions from the wall into the pool.
    pub fn gehring_start() -> RuleList {
        RuleList {
            rules: vec![
                (
                    "DF",
                    vec![
                        at_least("success", 0.5),
                        at_least("path_efficiency", 0.7),
                        at_least("corridor_fraction", 0.8),
                    ],
                ),
                (
                    "SO",
                    vec![
                        at_least("success", 0.5),
                        at_most("path_length", 3.0),
                        at_least("approach_efficiency", 0.7),
                    ],
                ),
                ("ST", vec![at_most("mean_dist_platform", 0.5)]),
                ("TT", vec![at_least("wall_fraction", 0.65)]),
                (
                    "SC",
                    vec![at_most("mean_dist_center", 0.6), at_most("coverage", 0.5)],
                ),
            ],
            otherwise: "IC",
        }
    }

    /// The shipped Gehring rules, their thresholds chosen by leave-one-rat-out cross-validation on
    /// the 444 labelled tracks of Gehring et al.'s sets 1 and 2 (37 rats; platform counted within
    /// 9 cm): each fold tunes [`RuleList::gehring_start`] ([`RuleList::tune`]) on 36 rats, and each
    /// threshold here is the median over the 37 folds ([`RuleList::median`]), rounded to 3
    /// decimals. The self-orienting rule's approach efficiency came out 0, a condition every track
    /// meets, and is left out. The leave-rats-out accuracy of this procedure is in
    /// docs/animal_tracks.md; on those 444 tracks these thresholds are not a test.
    pub fn gehring() -> RuleList {
        RuleList {
            rules: vec![
                (
                    "DF",
                    vec![
                        at_least("success", 0.5),
                        at_least("path_efficiency", 0.448),
                        at_least("corridor_fraction", 0.431),
                    ],
                ),
                (
                    "SO",
                    vec![at_least("success", 0.5), at_most("path_length", 5.879)],
                ),
                ("ST", vec![at_most("mean_dist_platform", 0.637)]),
                ("TT", vec![at_least("wall_fraction", 0.727)]),
                (
                    "SC",
                    vec![
                        at_most("mean_dist_center", 0.643),
                        at_most("coverage", 0.700),
                    ],
                ),
            ],
            otherwise: "IC",
        }
    }

    /// The class (an index into `vocabulary`) of a track, or `None` if the list names a class the
    /// vocabulary lacks.
    pub fn classify(&self, row: &Row, vocabulary: &Vocabulary) -> Option<usize> {
        let code = self
            .rules
            .iter()
            .find(|(_, conditions)| conditions.iter().all(|c| c.holds(row)))
            .map_or(self.otherwise, |(code, _)| code);
        vocabulary.index(code)
    }

    /// Every threshold the median of that threshold over `lists` (lists of the same rules and
    /// conditions, such as each cross-validation fold's [`RuleList::tune`] from one start): the
    /// thresholds chosen by the folds rather than by one fit on every track. `None` for no lists
    /// or lists of different shapes.
    pub fn median(lists: &[RuleList]) -> Option<RuleList> {
        let first = lists.first()?;
        let same_shape = |l: &RuleList| {
            l.otherwise == first.otherwise
                && l.rules.len() == first.rules.len()
                && l.rules.iter().zip(&first.rules).all(|((a, ca), (b, cb))| {
                    a == b
                        && ca.len() == cb.len()
                        && ca
                            .iter()
                            .zip(cb)
                            .all(|(x, y)| x.feature == y.feature && x.bound == y.bound)
                })
        };
        if !lists.iter().all(same_shape) {
            return None;
        }
        let mut out = first.clone();
        for (r, (_, conditions)) in out.rules.iter_mut().enumerate() {
            for (c, condition) in conditions.iter_mut().enumerate() {
                let mut v: Vec<f64> = lists.iter().map(|l| l.rules[r].1[c].threshold).collect();
                v.sort_by(f64::total_cmp);
                let m = v.len() / 2;
                condition.threshold = if v.len() % 2 == 1 {
                    v[m]
                } else {
                    (v[m - 1] + v[m]) / 2.0
                };
            }
        }
        Some(out)
    }

    /// The classes this list can name, all of which must be in `vocabulary` to tune or apply it.
    pub fn codes(&self) -> Vec<&'static str> {
        let mut c: Vec<&'static str> = self.rules.iter().map(|(k, _)| *k).collect();
        c.push(self.otherwise);
        c
    }

    /// Coordinate descent on the thresholds, one at a time, each set to the value (among 49
    /// quantiles of its feature over `rows`, and its current value) that maximises the accuracy on
    /// single-tag tracks plus the spatial accuracy on one-sided tracks (each over its own tracks);
    /// a threshold moves only for a strictly better score; at most 6 passes over all thresholds.
    pub fn tune(&self, rows: &[Row], labels: &[TrackLabel], vocabulary: &Vocabulary) -> RuleList {
        let singles = labels
            .iter()
            .filter(|l| l.single().is_some())
            .count()
            .max(1) as f64;
        let sided = labels
            .iter()
            .filter(|l| l.side(vocabulary).is_some())
            .count()
            .max(1) as f64;
        let objective = |list: &RuleList| -> f64 {
            let (mut right, mut side_right) = (0usize, 0usize);
            for (row, l) in rows.iter().zip(labels) {
                let p = list.classify(row, vocabulary);
                if let Some(t) = l.single() {
                    right += usize::from(p == Some(t));
                }
                if let (Some(side), Some(k)) = (l.side(vocabulary), p) {
                    side_right += usize::from(vocabulary.classes[k].spatial == Some(side));
                }
            }
            right as f64 / singles + side_right as f64 / sided
        };
        let mut best = self.clone();
        let mut best_score = objective(&best);
        for _ in 0..6 {
            let mut moved = false;
            for r in 0..best.rules.len() {
                for c in 0..best.rules[r].1.len() {
                    let feature = feature_index(best.rules[r].1[c].feature);
                    let mut values: Vec<f64> = rows.iter().map(|row| row[feature]).collect();
                    values.sort_by(f64::total_cmp);
                    let candidates = (1..50).map(|q| {
                        values[((values.len() - 1) as f64 * q as f64 / 50.0).round() as usize]
                    });
                    for v in candidates {
                        let mut trial = best.clone();
                        trial.rules[r].1[c].threshold = v;
                        let s = objective(&trial);
                        if s > best_score {
                            best = trial;
                            best_score = s;
                            moved = true;
                        }
                    }
                }
            }
            if !moved {
                break;
            }
        }
        best
    }
}

impl std::fmt::Display for RuleList {
    /// `DF if success ≥ 0.500, path_efficiency ≥ 0.448; …; else IC`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (code, conditions) in &self.rules {
            let c: Vec<String> = conditions
                .iter()
                .map(|c| {
                    let op = match c.bound {
                        Bound::AtLeast => "≥",
                        Bound::AtMost => "≤",
                    };
                    format!("{} {op} {:.3}", c.feature, c.threshold)
                })
                .collect();
            write!(f, "{code} if {}; ", c.join(", "))?;
        }
        write!(f, "else {}", self.otherwise)
    }
}

/// A random forest fitted on hand-labelled tracks in any vocabulary.
pub struct TrackForest {
    forest: Forest,
}

impl TrackForest {
    /// Fits on the tracks `rows` labelled `labels` over `n_classes` classes: every tag of a track
    /// is one training row (a `TT IC` track counts as a thigmotaxis and as an incursion example),
    /// except the tracks whose tags mix spatial and non-spatial classes under `vocabulary`'s
    /// mapping, which are left out.
    pub fn fit(
        rows: &[Row],
        labels: &[TrackLabel],
        vocabulary: &Vocabulary,
        params: &ForestParams,
    ) -> Result<TrackForest, ForestError> {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for (row, l) in rows.iter().zip(labels) {
            if vocabulary.has_mapping() && l.side(vocabulary).is_none() {
                continue;
            }
            for &t in &l.tags {
                x.push(row.to_vec());
                y.push(t);
            }
        }
        Ok(TrackForest {
            forest: Forest::fit(&x, &y, vocabulary.classes.len(), params)?,
        })
    }

    /// The most probable class of every track and its probability.
    pub fn predict(&self, rows: &[Row]) -> Vec<(usize, f64)> {
        let x: Vec<Vec<f64>> = rows.iter().map(|r| r.to_vec()).collect();
        self.forest
            .predict_proba_many(&x)
            .iter()
            .map(|p| {
                let best = (0..p.len()).fold(0, |b, k| if p[k] > p[b] { k } else { b });
                (best, p[best])
            })
            .collect()
    }
}

/// How a leave-animals-out cross-validation calls the held-out tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Learner {
    /// [`TrackForest`] fitted on the other animals' tracks.
    Forest,
    /// [`RuleList::gehring_start`] tuned on the other animals' tracks.
    GehringRules,
}

/// Why a cross-validation cannot run.
#[derive(Debug, thiserror::Error)]
pub enum CrossValidationError {
    #[error("leave-animals-out needs an animal for every labelled track (a column such as {})", ANIMAL_COLUMNS.join(", "))]
    NoAnimals,
    #[error("leave-animals-out needs at least 2 animals, the labels name {0}")]
    OneAnimal(usize),
    #[error("the Gehring rules name {0}, which the {1} vocabulary lacks")]
    Vocabulary(String, String),
    #[error(transparent)]
    Forest(#[from] ForestError),
}

/// What a leave-animals-out cross-validation gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Folds {
    /// The call of every track (`None`: a class outside the vocabulary), in the order of the
    /// labels, each by the model of the fold that held its animal out.
    pub calls: Vec<Option<usize>>,
    /// [`Learner::GehringRules`]: each fold's tuned list, one per animal held out (animals sorted
    /// by name); empty for the forest.
    pub rules: Vec<RuleList>,
}

/// Leave-one-animal-out: for each animal (sorted by name), `learner` fitted on every other
/// animal's tracks calls that animal's. Folds run on up to `threads` threads; the result does
/// not depend on how many.
pub fn leave_animals_out(
    rows: &[Row],
    labels: &[TrackLabel],
    vocabulary: &Vocabulary,
    learner: Learner,
    params: &ForestParams,
    threads: usize,
) -> Result<Folds, CrossValidationError> {
    let animals: Vec<&str> = labels
        .iter()
        .map(|l| l.animal.as_deref().ok_or(CrossValidationError::NoAnimals))
        .collect::<Result<_, _>>()?;
    let mut distinct: Vec<&str> = animals.clone();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() < 2 {
        return Err(CrossValidationError::OneAnimal(distinct.len()));
    }
    if learner == Learner::GehringRules {
        if let Some(c) = RuleList::gehring_start()
            .codes()
            .into_iter()
            .find(|c| vocabulary.index(c).is_none())
        {
            return Err(CrossValidationError::Vocabulary(
                c.to_string(),
                vocabulary.name.clone(),
            ));
        }
    }
    type FoldResult = Result<(Vec<(usize, Option<usize>)>, Option<RuleList>), ForestError>;
    let fold = |animal: &str| -> FoldResult {
        let (mut fit_rows, mut fit_labels) = (Vec::new(), Vec::new());
        let mut held = Vec::new();
        for (k, a) in animals.iter().enumerate() {
            if *a == animal {
                held.push(k);
            } else {
                fit_rows.push(rows[k]);
                fit_labels.push(labels[k].clone());
            }
        }
        let held_rows: Vec<Row> = held.iter().map(|&k| rows[k]).collect();
        let (calls, rules): (Vec<Option<usize>>, _) = match learner {
            Learner::Forest => (
                TrackForest::fit(&fit_rows, &fit_labels, vocabulary, params)?
                    .predict(&held_rows)
                    .into_iter()
                    .map(|(c, _)| Some(c))
                    .collect(),
                None,
            ),
            Learner::GehringRules => {
                let rules = RuleList::gehring_start().tune(&fit_rows, &fit_labels, vocabulary);
                (
                    held_rows
                        .iter()
                        .map(|r| rules.classify(r, vocabulary))
                        .collect(),
                    Some(rules),
                )
            }
        };
        Ok((held.into_iter().zip(calls).collect(), rules))
    };
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<(usize, FoldResult)> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads.clamp(1, distinct.len()))
            .map(|_| {
                s.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let j = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(animal) = distinct.get(j) else {
                            break mine;
                        };
                        mine.push((j, fold(animal)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut calls = vec![None; labels.len()];
    let mut rules: Vec<(usize, RuleList)> = Vec::new();
    for (j, r) in results {
        let (held, list) = r?;
        for (k, c) in held {
            calls[k] = c;
        }
        rules.extend(list.map(|l| (j, l)));
    }
    rules.sort_by_key(|(j, _)| *j);
    Ok(Folds {
        calls,
        rules: rules.into_iter().map(|(_, l)| l).collect(),
    })
}
