//! Hand labels of navigation strategies: drawing a labelling sample from trajectory tables, and the
//! labels CSV a researcher fills in (docs/labelling.md).
//!
//! A sample is itself a trajectory table in the classifier's input schema (episodes renumbered
//! 0…n−1) with three provenance columns (`source`, `update`, `source_episode`), so a labelled set
//! is self-contained: its episodes and its `labels.csv` are all that evaluating a classifier needs.

use super::strategy::Strategy;
use super::trajectory::{read_episodes, PoseColumns, Schema, TrajectoryError};
use crate::maze::rng::FastRng;
use crate::table::{Column, Table, TableError};
use std::collections::BTreeMap;

/// A problem with a labels file or a labelling sample.
#[derive(Debug, thiserror::Error)]
pub enum LabelsError {
    #[error("{path}: cannot read: {message}")]
    Io { path: String, message: String },
    #[error("{path}:{line}: field `{field}`: {message}")]
    Field {
        path: String,
        line: usize,
        field: &'static str,
        message: String,
    },
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    #[error(transparent)]
    Table(#[from] TableError),
}

/// One hand label.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelRow {
    pub episode: i64,
    pub strategy: Strategy,
    /// Free text; `ambiguous: X or Y` anywhere in it marks a borderline case.
    pub note: String,
}

impl LabelRow {
    /// Whether the labeller marked the label borderline. The mark may follow a description
    /// (`dips toward the S wall; ambiguous: direct or uncertain_direct`), as in batches 5–9.
    pub fn ambiguous(&self) -> bool {
        self.note.contains("ambiguous:")
    }
}

/// Labels as CSV text (the format [`parse_labels`] reads).
pub fn labels_csv(rows: &[LabelRow]) -> String {
    let mut s = format!("{LABELS_HEADER}\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{}\n",
            r.episode,
            r.strategy.label(),
            r.note.replace(',', ";")
        ));
    }
    s
}

/// Concatenates labelled samples (each an episodes table and its labels) into one, renumbering
/// episodes consecutively in order; only labelled episodes are kept.
pub fn merge(samples: &[(Table, Vec<LabelRow>)]) -> Result<(Table, Vec<LabelRow>), LabelsError> {
    let mut cols = SampleColumns::default();
    let mut rows_out = Vec::new();
    let mut next = 0i64;
    for (t, labels) in samples {
        let episode = t.i64s("episode")?;
        let steps = t.i64s("t")?;
        let (src, upd, src_ep) = (
            t.strs("source")?,
            t.u64s("update")?,
            t.i64s("source_episode")?,
        );
        for l in labels {
            let mut rows: Vec<usize> = (0..t.num_rows())
                .filter(|&r| episode[r] == l.episode)
                .collect();
            rows.sort_by_key(|&r| steps[r]);
            for &r in &rows {
                cols.push(t, r, next, &src[r], upd[r], src_ep[r])?;
            }
            if !rows.is_empty() {
                rows_out.push(LabelRow {
                    episode: next,
                    ..l.clone()
                });
                next += 1;
            }
        }
    }
    Ok((cols.table(), rows_out))
}

/// Header of a labels file.
pub const LABELS_HEADER: &str = "episode,class,note";

/// Parses labels CSV text, `episode,class[,note]` rows (a header first; blank lines and `#`
/// comments skipped); `origin` names it in errors. Every class must be one of the five (`direct`,
/// `uncertain_direct` or `indirect`, `corner_test`, `circling`, `stuck`); an empty class means "not
/// labelled yet" and the row is skipped.
pub fn parse_labels(text: &str, origin: &str) -> Result<Vec<LabelRow>, LabelsError> {
    let field = |line: usize, field: &'static str, message: String| LabelsError::Field {
        path: origin.into(),
        line,
        field,
        message,
    };
    let mut out: Vec<LabelRow> = Vec::new();
    let mut seen: BTreeMap<i64, usize> = BTreeMap::new();
    let mut header = false;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let row = raw.trim();
        if row.is_empty() || row.starts_with('#') {
            continue;
        }
        if !header {
            let cols: Vec<&str> = row.split(',').map(str::trim).collect();
            if cols.len() < 2 || cols[0] != "episode" || cols[1] != "class" {
                return Err(field(
                    line,
                    "header",
                    format!("expected `{LABELS_HEADER}`, found `{row}`"),
                ));
            }
            header = true;
            continue;
        }
        let mut cols = row.splitn(3, ',').map(str::trim);
        let ep = cols.next().unwrap_or_default();
        let class = cols.next().unwrap_or_default();
        let note = cols.next().unwrap_or_default().to_string();
        let episode: i64 = ep
            .parse()
            .map_err(|_| field(line, "episode", format!("`{ep}` is not an episode number")))?;
        if class.is_empty() {
            continue;
        }
        let strategy: Strategy = class.parse().map_err(|e| field(line, "class", e))?;
        if let Some(first) = seen.insert(episode, line) {
            return Err(field(
                line,
                "episode",
                format!("episode {episode} is labelled twice (first on line {first})"),
            ));
        }
        out.push(LabelRow {
            episode,
            strategy,
            note,
        });
    }
    if !header {
        return Err(field(1, "header", format!("expected `{LABELS_HEADER}`")));
    }
    Ok(out)
}

/// An episode to draw: (table index, update, episode, its rows).
type Drawn = (usize, u64, i64, Vec<usize>);

/// Draws `n` episodes from trajectory tables (name, table) for labelling: spread evenly over the
/// (table, update) groups, random within each, reproducible from `seed`, among the episodes `keep`
/// accepts (given its source name, update and episode). Returns the sample as one trajectory table
/// (episodes renumbered in draw order) with `source`, `update`, `source_episode`.
pub fn sample(
    tables: &[(String, Table)],
    n: usize,
    seed: u64,
    keep: &dyn Fn(&str, u64, &super::trajectory::Episode) -> bool,
) -> Result<Table, LabelsError> {
    let mut rng = FastRng::new(seed);
    // Every (table, update, episode) with that episode's rows.
    let mut groups: Vec<Vec<Drawn>> = Vec::new();
    for (ti, (name, t)) in tables.iter().enumerate() {
        let updates: Vec<u64> = match t.column("update") {
            Ok(Column::U64(v)) => v.clone(),
            _ => vec![0; t.num_rows()],
        };
        let episode = t.i64s("episode")?;
        let mut by: BTreeMap<u64, BTreeMap<i64, Vec<usize>>> = BTreeMap::new();
        for r in 0..t.num_rows() {
            by.entry(updates[r])
                .or_default()
                .entry(episode[r])
                .or_default()
                .push(r);
        }
        for (u, eps) in by {
            // Reads every episode now, so a bad table fails before anything is drawn.
            let all: Vec<usize> = eps.values().flatten().copied().collect();
            let parsed = read_episodes(t, Some(&all), Schema::Agent, name)?;
            let mut g: Vec<Drawn> = eps
                .into_iter()
                .zip(&parsed)
                .filter(|(_, ep)| keep(name, u, ep))
                .map(|((e, rows), _)| (ti, u, e, rows))
                .collect();
            for i in (1..g.len()).rev() {
                let j = rng.below(i as u32 + 1) as usize;
                g.swap(i, j);
            }
            groups.push(g);
        }
    }
    let mut picked: Vec<Drawn> = Vec::new();
    let mut order: Vec<usize> = (0..groups.len()).collect();
    while picked.len() < n && groups.iter().any(|g| !g.is_empty()) {
        for i in (1..order.len()).rev() {
            let j = rng.below(i as u32 + 1) as usize;
            order.swap(i, j);
        }
        for &g in &order {
            if picked.len() == n {
                break;
            }
            if let Some(e) = groups[g].pop() {
                picked.push(e);
            }
        }
    }
    let mut cols = SampleColumns::default();
    for (new, (ti, u, e, rows)) in picked.into_iter().enumerate() {
        let (name, t) = &tables[ti];
        let mut rows = rows;
        let steps = t.i64s("t")?;
        rows.sort_by_key(|&r| steps[r]);
        for r in rows {
            cols.push(t, r, new as i64, name, u, e)?;
        }
    }
    Ok(cols.table())
}

#[derive(Default)]
struct SampleColumns {
    poses: PoseColumns,
    source: Vec<String>,
    update: Vec<u64>,
    source_episode: Vec<i64>,
}

impl SampleColumns {
    fn push(
        &mut self,
        t: &Table,
        r: usize,
        episode: i64,
        source: &str,
        update: u64,
        source_episode: i64,
    ) -> Result<(), TableError> {
        let p = &mut self.poses;
        p.episode.push(episode);
        p.t.push(t.i64s("t")?[r]);
        p.x.push(t.f64s("x")?[r]);
        p.y.push(t.f64s("y")?[r]);
        p.heading.push(t.f64s("heading")?[r]);
        p.action.push(t.opt_i64s("action")?[r]);
        p.reward.push(t.opt_f64s("reward")?[r]);
        self.source.push(source.into());
        self.update.push(update);
        self.source_episode.push(source_episode);
        Ok(())
    }

    fn table(self) -> Table {
        self.poses
            .append_to(Table::new("labelling_sample"))
            .with("source", Column::Str(self.source))
            .with("update", Column::U64(self.update))
            .with("source_episode", Column::I64(self.source_episode))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_parse_with_errors_naming_line_and_field() {
        let ok = parse_labels("episode,class,note\n0,direct,\n# comment\n\n1,Indirect,looks lost\n2,,\n3,corner test\n4,circling,half a lap; ambiguous: circling or stuck\n", "l.csv").unwrap();
        let got: Vec<(i64, Strategy, bool)> = ok
            .iter()
            .map(|r| (r.episode, r.strategy, r.ambiguous()))
            .collect();
        assert_eq!(
            got,
            vec![
                (0, Strategy::Direct, false),
                (1, Strategy::Indirect, false),
                (3, Strategy::CornerTest, false),
                (4, Strategy::Circling, true)
            ]
        );
        assert_eq!(ok[1].note, "looks lost");
        assert_eq!(parse_labels(&labels_csv(&ok), "again").unwrap(), ok);
        let e = parse_labels("episode,class\n0,direct\n0,stuck\n", "l.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "l.csv:3: field `episode`: episode 0 is labelled twice (first on line 2)"
        );
        let e = parse_labels("episode,class\n0,wandering\n", "l.csv").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("l.csv:2: field `class`: unknown strategy `wandering`"),
            "{e}"
        );
        let e = parse_labels("ep,label\n", "l.csv").unwrap_err();
        assert!(e.to_string().starts_with("l.csv:1: field `header`"), "{e}");
        let e = parse_labels("episode,class\nx,direct\n", "l.csv").unwrap_err();
        assert!(
            e.to_string().contains("`x` is not an episode number"),
            "{e}"
        );
    }
}
