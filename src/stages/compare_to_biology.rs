//! `compare-to-biology`: spatial vs non-spatial strategy use early and late in learning, agents
//! next to animals (§J, Fig. 16).
//!
//! Agents: the `classify` inputs (by default the paper's Faced Wall agents), their labels at the
//! checkpoints nearest `early_steps` and `late_steps`, pooled over agents and episodes. Animals:
//! a reference table of cited fractions (data/reference/biology/, which ships none: the paper
//! gives no numbers), and/or raw tracks of a round pool classified here with the circular-arena
//! classifier of `mwm-pipe tool classify --arena circle`, so real tracking data can replace
//! digitised figures. docs/biology.md.

use crate::schemas::classify::Labels;
use crate::schemas::kind;
use crate::schemas::compare_to_biology::{Fractions, Strategies};
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::analysis::animal::{classify_tracks, Pool};
use crate::analysis::biology::{
    is_spatial, read_reference, spatial_fractions, Chaining, ReferenceRow,
};
use crate::params::bad;
use crate::table::{Column, Table};
use std::collections::BTreeMap;

/// The shipped reference table (header and comments only; see its README).
const SHIPPED: &str = include_str!("../../data/reference/biology/fractions.csv");

crate::params_struct! {
    /// Which checkpoints count as early and late, and where animal data come from.
    pub struct BiologyParams {
        /// Agents' early phase: the checkpoint nearest this many env steps (§J: 80,000 →
        /// update 50 at batch 1600).
        pub early_steps: u64,
        /// Agents' late phase (§J: 1,600,000 → update 1000).
        pub late_steps: u64,
        /// Reference fractions: `shipped` (data/reference/biology/fractions.csv) or a CSV path
        /// with the same columns.
        pub reference: String,
        /// BLAKE3 of the reference file, filled in by mwm-pipe (leave unset).
        pub reference_digest: Option<String>,
        /// How the mouse's chaining counts: spatial (as the paper) or non_spatial (as the agents'
        /// circling, its analogue).
        pub chaining: String,
        /// Parquet files of raw animal tracks in a round pool: columns source, species, phase
        /// (early/late) (text), episode, t (int64), x, y (float64); classified here.
        pub tracks: Vec<String>,
        /// BLAKE3 of the track files, filled in by mwm-pipe (leave unset).
        pub tracks_digest: Option<String>,
        /// Pool centre `[x, y]` of the tracks.
        pub pool_center: Vec<f64>,
        /// Pool radius of the tracks.
        pub pool_radius: f64,
        /// Platform `[x, y, r]` of the tracks.
        pub platform: Vec<f64>,
    }
}

impl Default for BiologyParams {
    fn default() -> Self {
        BiologyParams {
            early_steps: 80_000,
            late_steps: 1_600_000,
            reference: "shipped".into(),
            reference_digest: None,
            chaining: "spatial".into(),
            tracks: Vec::new(),
            tracks_digest: None,
            pool_center: vec![0.0, 0.0],
            pool_radius: 100.0,
            platform: vec![30.0, 30.0, 8.0],
        }
    }
}

impl BiologyParams {
    fn chaining(&self) -> Chaining {
        if self.chaining == "non_spatial" {
            Chaining::NonSpatial
        } else {
            Chaining::Spatial
        }
    }

    fn pool(&self) -> Result<Pool, String> {
        let (&[cx, cy], &[px, py, pr]) = (self.pool_center.as_slice(), self.platform.as_slice())
        else {
            return Err("pool_center needs [x, y] and platform [x, y, r]".into());
        };
        Pool::new([cx, cy], self.pool_radius, [px, py], pr).map_err(|e| e.to_string())
    }

    fn reference_rows(&self) -> Result<Vec<ReferenceRow>, String> {
        if self.reference == "shipped" {
            return read_reference(
                SHIPPED,
                "data/reference/biology/fractions.csv",
                self.chaining(),
            )
            .map_err(|e| e.to_string());
        }
        let text = std::fs::read_to_string(&self.reference)
            .map_err(|e| format!("cannot read {}: {e}", self.reference))?;
        read_reference(&text, &self.reference, self.chaining()).map_err(|e| e.to_string())
    }
}

pub struct CompareToBiology;

impl Kind for CompareToBiology {
    type Params = BiologyParams;
    const KIND: &'static str = kind::COMPARE_TO_BIOLOGY;
    const VERSION: u32 = 1;
    const ABOUT: &'static str =
        "spatial vs non-spatial strategy use early and late: agents beside mice and humans (§J)";
    const INPUT_KINDS: &'static [&'static str] = &["classify"];

    fn normalize(mut p: BiologyParams) -> Result<BiologyParams, ParamError> {
        if !["spatial", "non_spatial"].contains(&p.chaining.as_str()) {
            return Err(bad(
                "chaining",
                format!("`{}` is not spatial or non_spatial", p.chaining),
                "spatial (as the paper) or non_spatial",
            ));
        }
        p.reference_rows()
            .map_err(|e| bad("reference", e, "fix the named line, or use `shipped`"))?;
        p.reference_digest = (p.reference != "shipped").then(|| digest(&[&p.reference]));
        if !p.tracks.is_empty() {
            p.pool()
                .map_err(|e| bad("pool_center", e, "the tracks' pool geometry"))?;
            for f in &p.tracks {
                if !std::path::Path::new(f).is_file() {
                    return Err(bad(
                        "tracks",
                        format!("{f} is not a file"),
                        "Parquet track tables",
                    ));
                }
            }
            let files: Vec<&String> = p.tracks.iter().collect();
            p.tracks_digest = Some(digest(&files));
        }
        Ok(p)
    }

    /// An instance costs about 200 env steps of width-16 training: the ratio of medians over a
    /// 2-core AMD EPYC's study store (1 instance: 158 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 200.0,
        })
    }

    fn outputs() -> Vec<TableDecl> {
        vec![Fractions::decl(), Strategies::decl()]
    }

    fn run(&self, p: &BiologyParams, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let chaining = p.chaining();
        let mut out = Out::default();
        // Agents: pooled labels at the checkpoints nearest the early and late steps.
        /// Per phase: episodes per class, episodes in all, the checkpoints' env steps.
        type Phase = (BTreeMap<String, u64>, u64, Vec<u64>);
        let mut agents: BTreeMap<&str, Phase> = BTreeMap::new();
        let mut aux: Option<String> = None;
        for input in ctx.inputs.iter() {
            let labels = input.read::<Labels>()?;
            if aux.is_none() {
                aux = labels.meta("param.aux").map(str::to_string);
            }
            let (steps, class) = (&labels.rows.env_steps, &labels.rows.class);
            for (phase, want) in [("early", p.early_steps), ("late", p.late_steps)] {
                let Some(&at) = steps.iter().min_by_key(|&&s| s.abs_diff(want)) else {
                    continue;
                };
                let e = agents.entry(phase).or_default();
                for (&s, c) in steps.iter().zip(class) {
                    if s == at {
                        *e.0.entry(c.clone()).or_default() += 1;
                        e.1 += 1;
                    }
                }
                e.2.push(at);
            }
        }
        let aux = aux.unwrap_or_else(|| "agents".into());
        for (phase, (counts, total, at)) in &agents {
            let mut at = at.clone();
            at.sort_unstable();
            at.dedup();
            let source = format!("agents/{aux}");
            out.add_counts(&source, "agent", phase, counts, *total, chaining);
            out.fraction(
                &source,
                "agent",
                phase,
                (at.len() == 1).then(|| at[0] as i64),
                spatial_share(counts, *total, "agent", chaining),
                Some(*total as i64),
                format!(
                    "{} agents' evaluation episodes, classify stage",
                    ctx.inputs.len()
                ),
            );
        }
        // Reference fractions.
        let rows = p.reference_rows().map_err(StageError::new)?;
        for r in &rows {
            let spatial = is_spatial(&r.species, &r.strategy, chaining) == Some(true);
            out.strategy(
                &r.source,
                &r.species,
                &r.phase,
                &r.strategy,
                r.fraction,
                spatial,
            );
        }
        for f in spatial_fractions(&rows, chaining) {
            let cite = rows
                .iter()
                .find(|r| r.source == f.source && r.phase == f.phase)
                .map(|r| format!("{}; {}", r.citation, r.how))
                .unwrap_or_default();
            out.fraction(
                &f.source,
                &f.species,
                &f.phase,
                None,
                f.spatial,
                f.n.map(|n| n as i64),
                cite,
            );
        }
        // Raw tracks, classified here.
        if !p.tracks.is_empty() {
            let pool = p
                .pool()
                .map_err(|e| StageError::new(format!("param `pool_center`: {e}")))?;
            for file in &p.tracks {
                track_fractions(file, &pool, chaining, &mut out)?;
            }
        }
        Ok(StageOutput {
            tables: out.tables(),
            files: vec![],
            ..Default::default()
        })
    }
}

/// BLAKE3 over the files' contents (unreadable files hash their error, which normalize reports).
fn digest(files: &[&String]) -> String {
    let mut h = blake3::Hasher::new();
    for f in files {
        match std::fs::read(f) {
            Ok(b) => h.update(&b),
            Err(e) => h.update(e.to_string().as_bytes()),
        };
    }
    h.finalize().to_hex().to_string()
}

fn spatial_share(counts: &BTreeMap<String, u64>, total: u64, species: &str, c: Chaining) -> f64 {
    let spatial: u64 = counts
        .iter()
        .filter(|(s, _)| is_spatial(species, s, c) == Some(true))
        .map(|(_, n)| n)
        .sum();
    spatial as f64 / total.max(1) as f64
}

/// A nullable column's values, or an error naming the first null row.
fn non_null<T: Copy>(
    v: &[Option<T>],
    name: &str,
    err: &dyn Fn(String) -> StageError,
) -> Result<Vec<T>, StageError> {
    v.iter()
        .enumerate()
        .map(|(r, x)| x.ok_or_else(|| err(format!("column `{name}` is null in row {r}"))))
        .collect()
}

/// A track file's episodes, grouped by (source, species, phase), classified and counted.
fn track_fractions(
    file: &str,
    pool: &Pool,
    chaining: Chaining,
    out: &mut Out,
) -> Result<(), StageError> {
    let t = Table::read_parquet(std::path::Path::new(file))
        .map_err(|e| StageError::caused_by(format!("param `tracks`: {file}"), e))?;
    let col_err = |m: String| StageError::new(format!("{file}: {m}"));
    let text = |name: &str| -> Result<Vec<String>, StageError> {
        match t.column(name) {
            Ok(Column::Str(v)) => Ok(v.clone()),
            _ => Err(col_err(format!(
                "column `{name}` (text) is missing or not text"
            ))),
        }
    };
    let ints = |name: &str| match t.column(name) {
        Ok(Column::I64(v)) => Ok(v.clone()),
        Ok(Column::OptI64(v)) => non_null(v, name, &col_err),
        _ => Err(col_err(format!(
            "column `{name}` (int64) is missing or not int64"
        ))),
    };
    let floats = |name: &str| match t.column(name) {
        Ok(Column::F64(v)) => Ok(v.clone()),
        Ok(Column::OptF64(v)) => non_null(v, name, &col_err),
        _ => Err(col_err(format!(
            "column `{name}` (float64) is missing or not float64"
        ))),
    };
    let (source, species, phase) = (text("source")?, text("species")?, text("phase")?);
    let (episode, tt, x, y) = (ints("episode")?, ints("t")?, floats("x")?, floats("y")?);
    let mut groups: BTreeMap<(String, String, String), Vec<usize>> = BTreeMap::new();
    for r in 0..t.num_rows() {
        if !["early", "late"].contains(&phase[r].as_str()) {
            return Err(col_err(format!(
                "row {r}: phase `{}` is not early or late",
                phase[r]
            )));
        }
        groups
            .entry((source[r].clone(), species[r].clone(), phase[r].clone()))
            .or_default()
            .push(r);
    }
    for ((src, sp, ph), rows) in groups {
        let pick = |v: &[i64]| rows.iter().map(|&r| v[r]).collect::<Vec<_>>();
        let pickf = |v: &[f64]| rows.iter().map(|&r| v[r]).collect::<Vec<_>>();
        let labels = classify_tracks(pool, &pick(&episode), &pick(&tt), &pickf(&x), &pickf(&y))
            .map_err(|e| col_err(format!("source `{src}`, phase {ph}: {e}")))?;
        let mut counts: BTreeMap<String, u64> = BTreeMap::new();
        for (_, l) in &labels {
            *counts.entry(l.strategy.name().to_string()).or_default() += 1;
        }
        let total = labels.len() as u64;
        // The classifier speaks the rodent vocabulary (Garthe et al. / Rtrack) for any species.
        out.add_counts(&src, "mouse", &ph, &counts, total, chaining);
        out.fraction(
            &src,
            &sp,
            &ph,
            None,
            spatial_share(&counts, total, "mouse", chaining),
            Some(total as i64),
            format!("{total} tracks of {file} classified (circular arena)"),
        );
    }
    Ok(())
}

#[derive(Default)]
struct Out {
    fractions: Fractions,
    strategies: Strategies,
}

impl Out {
    #[allow(clippy::too_many_arguments)]
    fn fraction(
        &mut self,
        source: &str,
        species: &str,
        phase: &str,
        env_steps: Option<i64>,
        spatial: f64,
        n: Option<i64>,
        how: String,
    ) {
        let f = &mut self.fractions;
        f.source.push(source.into());
        f.species.push(species.into());
        f.phase.push(phase.into());
        f.env_steps.push(env_steps);
        f.spatial_fraction.push(spatial);
        f.n.push(n);
        f.how.push(how);
    }

    fn strategy(
        &mut self,
        source: &str,
        species: &str,
        phase: &str,
        strategy: &str,
        fraction: f64,
        spatial: bool,
    ) {
        let s = &mut self.strategies;
        s.source.push(source.into());
        s.species.push(species.into());
        s.phase.push(phase.into());
        s.strategy.push(strategy.into());
        s.fraction.push(fraction);
        s.spatial
            .push(if spatial { "spatial" } else { "non_spatial" }.to_string());
    }

    fn add_counts(
        &mut self,
        source: &str,
        vocabulary: &str,
        phase: &str,
        counts: &BTreeMap<String, u64>,
        total: u64,
        c: Chaining,
    ) {
        for (strategy, n) in counts {
            let spatial = is_spatial(vocabulary, strategy, c) == Some(true);
            let share = *n as f64 / total.max(1) as f64;
            self.strategy(source, vocabulary, phase, strategy, share, spatial);
        }
    }

    fn tables(self) -> Vec<Table> {
        vec![self.fractions.into_table(), self.strategies.into_table()]
    }
}
