//! Classifying episodes into strategies with a chosen method, and scoring a method against hand labels
//! (5-class and spatial-vs-non-spatial accuracy, confusion matrices).

use super::labels::LabelRow;
use super::strategy::{features, Features, Label, Rules, Strategy};
use super::trajectory::Episode;

/// A confusion matrix over the five strategies: `counts[truth][predicted]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Confusion {
    pub counts: [[usize; 5]; 5],
}

impl Confusion {
    pub fn add(&mut self, truth: Strategy, predicted: Strategy) {
        self.counts[truth.index()][predicted.index()] += 1;
    }

    pub fn total(&self) -> usize {
        self.counts.iter().flatten().sum()
    }

    /// Fraction on the diagonal (NaN when empty).
    pub fn accuracy(&self) -> f64 {
        let right: usize = (0..5).map(|k| self.counts[k][k]).sum();
        right as f64 / self.total() as f64
    }

    /// Fraction whose spatial / non-spatial side is right.
    pub fn spatial_accuracy(&self) -> f64 {
        let mut right = 0;
        for (t, row) in self.counts.iter().enumerate() {
            for (p, &c) in row.iter().enumerate() {
                if Strategy::ALL[t].is_spatial() == Strategy::ALL[p].is_spatial() {
                    right += c;
                }
            }
        }
        right as f64 / self.total() as f64
    }

    /// Share of the episodes labelled `truth` that were predicted `truth` (NaN when none is
    /// labelled so).
    pub fn recall(&self, truth: Strategy) -> f64 {
        let row = &self.counts[truth.index()];
        row[truth.index()] as f64 / row.iter().sum::<usize>() as f64
    }

    /// Adds another matrix's counts (pooling folds of a cross-validation).
    pub fn merge(&mut self, other: &Confusion) {
        for (a, b) in self
            .counts
            .iter_mut()
            .flatten()
            .zip(other.counts.iter().flatten())
        {
            *a += b;
        }
    }

    /// The spatial / non-spatial 2×2 matrix: `[truth spatial?][predicted spatial?]`, index 0 = spatial.
    pub fn spatial(&self) -> [[usize; 2]; 2] {
        let mut m = [[0; 2]; 2];
        for (t, row) in self.counts.iter().enumerate() {
            for (p, &c) in row.iter().enumerate() {
                let side = |s: Strategy| usize::from(!s.is_spatial());
                m[side(Strategy::ALL[t])][side(Strategy::ALL[p])] += c;
            }
        }
        m
    }

    /// A plain-text table (rows = truth, columns = predicted).
    pub fn render(&self) -> String {
        let short = ["direct", "indirect", "corner", "circling", "stuck"];
        let mut s = format!("{:>10} |", "truth \\ →");
        for h in short {
            s.push_str(&format!(" {h:>8}"));
        }
        s.push('\n');
        for (t, row) in self.counts.iter().enumerate() {
            s.push_str(&format!("{:>10} |", short[t]));
            for c in row {
                s.push_str(&format!(" {c:>8}"));
            }
            s.push('\n');
        }
        s
    }
}

/// The rule classifier on each episode.
pub fn classify_rules(rules: &Rules, episodes: &[Episode]) -> Vec<(Features, Label)> {
    episodes
        .iter()
        .map(|ep| {
            let f = features(ep);
            (f, rules.classify(&f))
        })
        .collect()
}

/// Scores predictions against labels, matched by episode number; episodes without a label are skipped.
pub fn confusion(labels: &[LabelRow], episodes: &[Episode], predicted: &[Strategy]) -> Confusion {
    let mut c = Confusion::default();
    for (ep, &p) in episodes.iter().zip(predicted) {
        if let Some(l) = labels.iter().find(|l| l.episode == ep.episode) {
            c.add(l.strategy, p);
        }
    }
    c
}

/// Which half of the labelled set an episode belongs to: a third, chosen by a hash of where the
/// episode came from (source run, update, episode), is held out from fitting and tuning. The hash
/// keeps an episode's side fixed when episodes are added to the set.
pub fn held_out(source: &str, update: u64, source_episode: i64) -> bool {
    let h = blake3::hash(format!("{source}/{update}/{source_episode}").as_bytes());
    h.as_bytes()[0] % 3 == 0
}

/// The labelled set (data/reference/labels/): its episodes, their labels, and where each came from.
pub struct LabelledSet {
    pub episodes: Vec<Episode>,
    pub labels: Vec<Strategy>,
    pub held_out: Vec<bool>,
    pub sources: Vec<String>,
    /// Whether the labeller marked the label borderline (`ambiguous: X or Y`).
    pub ambiguous: Vec<bool>,
}

/// The labelled set shipped with mwm-pipe, built into the binary so `tool classify` works anywhere.
pub const SHIPPED_EPISODES: &[u8] = include_bytes!("../../data/reference/labels/episodes.parquet");
pub const SHIPPED_LABELS: &str = include_str!("../../data/reference/labels/labels.csv");

impl LabelledSet {
    /// Reads a labelling sample table and its labels (only labelled episodes are kept).
    pub fn from_parts(
        table: &crate::table::Table,
        labels: &[LabelRow],
        origin: &str,
    ) -> Result<LabelledSet, super::labels::LabelsError> {
        use super::trajectory::{read_episodes, Schema};
        let all = read_episodes(table, None, Schema::Agent, origin)?;
        let steps = table.i64s("t")?;
        let (ep, src, upd, src_ep) = (
            table.i64s("episode")?,
            table.strs("source")?,
            table.u64s("update")?,
            table.i64s("source_episode")?,
        );
        let mut set = LabelledSet {
            episodes: Vec::new(),
            labels: Vec::new(),
            held_out: Vec::new(),
            sources: Vec::new(),
            ambiguous: Vec::new(),
        };
        let by_episode: std::collections::HashMap<i64, &LabelRow> =
            labels.iter().map(|l| (l.episode, l)).collect();
        let start_row: std::collections::HashMap<i64, usize> = (0..table.num_rows())
            .filter(|&r| steps[r] == 0)
            .map(|r| (ep[r], r))
            .collect();
        for e in all {
            let (Some(l), Some(&r)) = (by_episode.get(&e.episode), start_row.get(&e.episode))
            else {
                continue;
            };
            set.held_out.push(held_out(&src[r], upd[r], src_ep[r]));
            set.sources.push(src[r].clone());
            set.labels.push(l.strategy);
            set.ambiguous.push(l.ambiguous());
            set.episodes.push(e);
        }
        Ok(set)
    }

    /// The shipped set.
    pub fn shipped() -> Result<LabelledSet, super::labels::LabelsError> {
        let table =
            crate::table::Table::parquet_from_bytes(SHIPPED_EPISODES, "shipped episodes.parquet")?;
        let labels = super::labels::parse_labels(SHIPPED_LABELS, "shipped labels.csv")?;
        LabelledSet::from_parts(&table, &labels, "shipped labelled set")
    }
}
