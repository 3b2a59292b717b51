//! `report`: figures and an HTML index from upstream tables. For now: learning curves of every
//! `train` input (§F.1 smoothing), grouped into one series per value of a train parameter
//! (`group_by`, default `aux`), plus each run's mean episode length over its last 100k steps.

use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::analysis::curves::{smooth, EpisodeSeries, PAPER_ALPHA, PAPER_SPACING};
use crate::analysis::strategy::Strategy;
use crate::analysis::trajectory::Episode;
use crate::params::Documented;
use crate::pipeline::stage::value_text;
use crate::report::strategies::{examples_sheet, render_usage, Usage};
use crate::table::ColumnType::{Str, F64, U64};
use crate::table::{Column, Table};
use std::collections::BTreeMap;

pub struct Report;

crate::params_struct! {
    /// What the report draws.
    pub struct ReportParams {
        /// Title of the learning-curve figure and the page.
        pub title: String,
        /// The train parameter whose values form one learning-curve series each.
        pub group_by: String,
        /// Representation scores are correlated with direct-strategy use at each agent's
        /// checkpoint nearest this many env steps (§I.6: update 1500 ≈ 2.4e6 at batch 1600).
        pub correlate_steps: u64,
    }
}

impl Default for ReportParams {
    fn default() -> Self {
        ReportParams {
            title: "Learning curves".into(),
            group_by: "aux".into(),
            correlate_steps: 2_400_000,
        }
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Kind for Report {
    type Params = ReportParams;
    const KIND: &'static str = "report";
    /// 2: typed params. 3: strategy figures and table from classify inputs. 4: representation
    /// score tables from representation-score inputs.
    const VERSION: u32 = 4;
    const ABOUT: &'static str =
        "figures and index.html from upstream tables (learning curves of train inputs, strategy usage of classify inputs, grouped by `group_by`)";
    const PUBLISHES: bool = true;

    fn normalize(p: ReportParams) -> Result<ReportParams, ParamError> {
        let names: Vec<&str> = TrainParams::docs().iter().map(|d| d.name).collect();
        if !names.contains(&p.group_by.as_str()) {
            return Err(ParamError {
                param: "group_by".into(),
                message: format!("`{}` is not a train parameter", p.group_by),
                hint: Some(format!("one of: {}", names.join(", "))),
            });
        }
        Ok(p)
    }

    fn outputs() -> Vec<TableDecl> {
        vec![
            TableDecl::new(
                "final_lengths",
                &[
                    ("instance", Str),
                    ("group", Str),
                    ("final_mean_length_100k", F64),
                    ("env_steps", U64),
                ],
            ),
            TableDecl::new(
                "representation_scores",
                &[
                    ("group", Str),
                    ("agents", U64),
                    ("env_steps", U64),
                    ("spatial_mean", F64),
                    ("spatial_sd", F64),
                    ("direction_mean", F64),
                    ("direction_sd", F64),
                ],
            ),
            TableDecl::new(
                "representation_vs_direct",
                &[
                    ("score", Str),
                    ("agents", U64),
                    ("slope", F64),
                    ("intercept", F64),
                    ("r2", F64),
                ],
            ),
            TableDecl::new(
                "strategy_usage",
                &[
                    ("group", Str),
                    ("agents", U64),
                    ("env_steps", U64),
                    ("class", Str),
                    ("episodes", U64),
                    ("fraction", F64),
                ],
            ),
        ]
    }

    fn run(
        &self,
        params: &ReportParams,
        ctx: &mut StageContext,
    ) -> Result<StageOutput, StageError> {
        let group_by = &params.group_by;
        let mut groups: BTreeMap<String, Vec<EpisodeSeries>> = BTreeMap::new();
        let (mut ids, mut labels, mut finals, mut steps) = (vec![], vec![], vec![], vec![]);
        for input in ctx.inputs.iter().filter(|i| i.kind == "train") {
            let label = input
                .params
                .get(group_by)
                .map_or_else(|| "all".into(), value_text);
            let t = input.table("episodes")?;
            let err = |e: crate::table::TableError| {
                StageError::caused_by(format!("{}: episodes", input.id), e)
            };
            let s = t.u64s("env_step").map_err(err)?;
            let l = t.u32s("length").map_err(err)?;
            ids.push(input.id.clone());
            labels.push(label.clone());
            finals.push(crate::agent::run::final_mean_length(&t, 100_000).map_err(err)?);
            steps.push(s.iter().copied().max().unwrap_or(0));
            groups.entry(label).or_default().push(EpisodeSeries {
                steps: s.iter().map(|&x| x as f64).collect(),
                lengths: l.iter().map(|&x| f64::from(x)).collect(),
            });
        }
        let strategies = strategy_figures(ctx, group_by)?;
        let representation = representation_tables(ctx, group_by, params.correlate_steps)?;
        if ids.is_empty() && strategies.is_none() && representation.is_none() {
            return Err(StageError::new(
                "a report needs train, classify or representation-score instances among its inputs",
            ));
        }
        let smoothed: Vec<(String, crate::analysis::curves::SmoothedCurves)> = groups
            .iter()
            .map(|(k, v)| {
                (
                    format!("{group_by}={k}"),
                    smooth(v, PAPER_ALPHA, PAPER_SPACING),
                )
            })
            .collect();
        let series: Vec<crate::report::curves::Series> = smoothed
            .iter()
            .map(|(label, curves)| crate::report::curves::Series { label, curves })
            .collect();
        let mut files = Vec::new();
        for ext in ["png", "svg"] {
            if ids.is_empty() {
                break;
            }
            let path = ctx.work_dir.join(format!("learning_curves.{ext}"));
            crate::report::curves::render(&series, &params.title, &path)
                .map_err(|e| StageError::caused_by("drawing the learning curves", e))?;
            let bytes = std::fs::read(&path)
                .map_err(|e| StageError::caused_by(path.display().to_string(), e))?;
            files.push((format!("learning_curves.{ext}"), bytes));
        }
        let mut rows = String::new();
        for ((id, label), f) in ids.iter().zip(&labels).zip(&finals) {
            rows.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{f:.1}</td></tr>\n",
                escape(id),
                escape(label)
            ));
        }
        let mut html = format!(
            "<!doctype html>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<h1>{title}</h1>\n",
            title = escape(&params.title),
        );
        if !ids.is_empty() {
            html.push_str(&format!(
                "<img src=\"learning_curves.svg\" alt=\"learning curves\" width=\"900\">\n\
                 <h2>Mean episode length over the last 100k steps</h2>\n<table border=\"1\" cellpadding=\"4\">\n\
                 <tr><th>instance</th><th>{group}</th><th>length</th></tr>\n{rows}</table>\n",
                group = escape(group_by),
            ));
        }
        let usage_table = match strategies {
            Some(s) => {
                html.push_str(
                    "<h2>Navigation strategies over training (Figs. 5, 9, 10)</h2>\n\
                     <img src=\"strategy_usage.svg\" alt=\"strategy usage\" width=\"900\">\n\
                     <h2>One example per strategy (Fig. 3)</h2>\n\
                     <img src=\"strategy_examples.png\" alt=\"example trajectories\">\n",
                );
                files.extend(s.files);
                s.table
            }
            None => usage_rows(&[]),
        };
        let (scores_table, fit_table) = match representation {
            Some((scores, fit, section)) => {
                html.push_str(&section);
                (scores, fit)
            }
            None => representation_rows(&[], &[]),
        };
        files.push(("index.html".into(), html.into_bytes()));
        let table = Table::new("final_lengths")
            .with("instance", Column::Str(ids))
            .with("group", Column::Str(labels))
            .with("final_mean_length_100k", Column::F64(finals))
            .with("env_steps", Column::U64(steps));
        Ok(StageOutput {
            tables: vec![table, scores_table, fit_table, usage_table],
            files,
        })
    }
}

/// Per group and checkpoint: agents and their spatial and direction scores.
struct ScoreRow {
    group: String,
    env_steps: u64,
    spatial: Vec<f64>,
    direction: Vec<f64>,
}

/// `(score, agents, slope, intercept, r²)` of direct-strategy use on agent score (Figs. 13C/14C).
type Fit = (String, u64, f64, f64, f64);

fn representation_rows(rows: &[ScoreRow], fits: &[Fit]) -> (Table, Table) {
    let sd = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        if v.len() < 2 {
            f64::NAN
        } else {
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        }
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let scores = Table::new("representation_scores")
        .with(
            "group",
            Column::Str(rows.iter().map(|r| r.group.clone()).collect()),
        )
        .with(
            "agents",
            Column::U64(rows.iter().map(|r| r.spatial.len() as u64).collect()),
        )
        .with(
            "env_steps",
            Column::U64(rows.iter().map(|r| r.env_steps).collect()),
        )
        .with(
            "spatial_mean",
            Column::F64(rows.iter().map(|r| mean(&r.spatial)).collect()),
        )
        .with(
            "spatial_sd",
            Column::F64(rows.iter().map(|r| sd(&r.spatial)).collect()),
        )
        .with(
            "direction_mean",
            Column::F64(rows.iter().map(|r| mean(&r.direction)).collect()),
        )
        .with(
            "direction_sd",
            Column::F64(rows.iter().map(|r| sd(&r.direction)).collect()),
        );
    let fit = Table::new("representation_vs_direct")
        .with(
            "score",
            Column::Str(fits.iter().map(|f| f.0.clone()).collect()),
        )
        .with("agents", Column::U64(fits.iter().map(|f| f.1).collect()))
        .with("slope", Column::F64(fits.iter().map(|f| f.2).collect()))
        .with("intercept", Column::F64(fits.iter().map(|f| f.3).collect()))
        .with("r2", Column::F64(fits.iter().map(|f| f.4).collect()));
    (scores, fit)
}

/// Representation tables from representation-score inputs (None without any): agent scores per
/// group and checkpoint (mean ± SD over agents), and the least-squares fit of each agent's
/// direct-strategy share on its score at the checkpoint nearest `correlate_steps` (agents
/// without a classify input are left out of the fit), with an HTML section.
fn representation_tables(
    ctx: &StageContext,
    group_by: &str,
    correlate_steps: u64,
) -> Result<Option<(Table, Table, String)>, StageError> {
    let inputs: Vec<_> = ctx
        .inputs
        .iter()
        .filter(|i| i.kind == "representation-score")
        .collect();
    if inputs.is_empty() {
        return Ok(None);
    }
    let mut by: BTreeMap<(String, u64), (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    let (mut xs, mut xd, mut y) = (vec![], vec![], vec![]);
    for input in inputs {
        let t = input.table("agent")?;
        let err =
            |e: crate::table::TableError| StageError::caused_by(format!("{}: agent", input.id), e);
        let group = t
            .meta(&format!("param.{group_by}"))
            .unwrap_or("all")
            .to_string();
        let steps = t.u64s("env_steps").map_err(err)?;
        let spatial = t.f64s("spatial_score").map_err(err)?;
        let direction = t.f64s("direction_score").map_err(err)?;
        let direct = t.opt_f64s("direct_fraction").map_err(err)?;
        for k in 0..steps.len() {
            let e = by.entry((group.clone(), steps[k])).or_default();
            e.0.push(spatial[k]);
            e.1.push(direction[k]);
        }
        if let Some(k) = (0..steps.len()).min_by_key(|&k| steps[k].abs_diff(correlate_steps)) {
            if let Some(d) = direct[k] {
                xs.push(spatial[k]);
                xd.push(direction[k]);
                y.push(d);
            }
        }
    }
    let rows: Vec<ScoreRow> = by
        .into_iter()
        .map(|((group, env_steps), (spatial, direction))| ScoreRow {
            group,
            env_steps,
            spatial,
            direction,
        })
        .collect();
    let fits: Vec<Fit> = [("spatial_score", &xs), ("direction_score", &xd)]
        .into_iter()
        .filter_map(|(name, x)| {
            let (slope, intercept, r2) = crate::analysis::stats::linregress(x, &y)?;
            Some((name.to_string(), y.len() as u64, slope, intercept, r2))
        })
        .collect();
    let mut html = String::from(
        "<h2>Representation scores (Figs. 13-14; agent means over the 16 first-layer units)</h2>\n\
         <table border=\"1\" cellpadding=\"4\">\n<tr><th>group</th><th>env steps</th><th>agents</th>\
         <th>spatial score</th><th>direction score</th></tr>\n",
    );
    let (scores, fit) = representation_rows(&rows, &fits);
    for r in &rows {
        let n = r.spatial.len() as f64;
        html.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td></tr>\n",
            escape(&r.group),
            r.env_steps,
            r.spatial.len(),
            r.spatial.iter().sum::<f64>() / n,
            r.direction.iter().sum::<f64>() / n
        ));
    }
    html.push_str("</table>\n");
    for f in &fits {
        html.push_str(&format!(
            "<p>Direct-strategy share vs {} ({} agents, checkpoint nearest {correlate_steps} steps): R² = {:.2} (paper: {}).</p>\n",
            f.0,
            f.1,
            f.4,
            if f.0 == "spatial_score" { "0.14" } else { "0.35" }
        ));
    }
    Ok(Some((scores, fit, html)))
}

/// The strategy figures and their table, from the report's classify inputs (None without any).
struct StrategyFigures {
    table: Table,
    files: Vec<(String, Vec<u8>)>,
}

/// Per group: agents, and per update (env steps, counts per strategy) summed over agents.
type UsageByGroup = BTreeMap<String, (usize, BTreeMap<u64, (u64, [u64; 5])>)>;

fn usage_rows(usage: &[Usage]) -> Table {
    let mut c = (vec![], vec![], vec![], vec![], vec![], vec![]);
    for u in usage {
        for (steps, counts) in &u.checkpoints {
            let total = counts.iter().sum::<u64>().max(1);
            for (k, s) in Strategy::ALL.iter().enumerate() {
                c.0.push(u.label.clone());
                c.1.push(u.agents as u64);
                c.2.push(*steps);
                c.3.push(s.label().to_string());
                c.4.push(counts[k]);
                c.5.push(counts[k] as f64 / total as f64);
            }
        }
    }
    Table::new("strategy_usage")
        .with("group", Column::Str(c.0))
        .with("agents", Column::U64(c.1))
        .with("env_steps", Column::U64(c.2))
        .with("class", Column::Str(c.3))
        .with("episodes", Column::U64(c.4))
        .with("fraction", Column::F64(c.5))
}

fn strategy_figures(
    ctx: &mut StageContext,
    group_by: &str,
) -> Result<Option<StrategyFigures>, StageError> {
    let mut groups: UsageByGroup = BTreeMap::new();
    let mut best: BTreeMap<Strategy, (f64, Episode)> = BTreeMap::new();
    for input in ctx.inputs.iter().filter(|i| i.kind == "classify") {
        let fr = input.table("fractions")?;
        let err = |e: crate::table::TableError| {
            StageError::caused_by(format!("{}: fractions", input.id), e)
        };
        let group = fr
            .meta(&format!("param.{group_by}"))
            .unwrap_or("all")
            .to_string();
        let entry = groups.entry(group).or_default();
        entry.0 += 1;
        let (upd, steps, class, n) = (
            fr.u64s("update").map_err(err)?,
            fr.u64s("env_steps").map_err(err)?,
            fr.strs("class").map_err(err)?,
            fr.u64s("episodes").map_err(err)?,
        );
        for r in 0..fr.num_rows() {
            let s: Strategy = class[r]
                .parse()
                .map_err(|e: String| StageError::new(format!("{}: fractions: {e}", input.id)))?;
            let cell = entry.1.entry(upd[r]).or_insert((steps[r], [0; 5]));
            cell.1[s.index()] += n[r];
        }
        let ex = input.table("examples")?;
        let err = |e: crate::table::TableError| {
            StageError::caused_by(format!("{}: examples", input.id), e)
        };
        let (class, conf, x, y, h, ok) = (
            ex.strs("class").map_err(err)?,
            ex.f64s("confidence").map_err(err)?,
            ex.f64s("x").map_err(err)?,
            ex.f64s("y").map_err(err)?,
            ex.f64s("heading").map_err(err)?,
            ex.bools("success").map_err(err)?,
        );
        let mut r = 0;
        while r < ex.num_rows() {
            let end = (r..ex.num_rows())
                .find(|&q| class[q] != class[r])
                .unwrap_or(ex.num_rows());
            if let Ok(s) = class[r].parse::<Strategy>() {
                if best.get(&s).is_none_or(|(c, _)| conf[r] > *c) {
                    let ep = Episode {
                        episode: 0,
                        x: x[r..end].to_vec(),
                        y: y[r..end].to_vec(),
                        heading: h[r..end].to_vec(),
                        action: vec![None; end - r],
                        success: ok[r],
                    };
                    best.insert(s, (conf[r], ep));
                }
            }
            r = end;
        }
    }
    if groups.is_empty() {
        return Ok(None);
    }
    let usage: Vec<Usage> = groups
        .into_iter()
        .map(|(label, (agents, by))| Usage {
            label: format!("{group_by}={label}"),
            agents,
            checkpoints: by.into_values().collect(),
        })
        .collect();
    let mut files = Vec::new();
    for ext in ["png", "svg"] {
        let path = ctx.work_dir.join(format!("strategy_usage.{ext}"));
        render_usage(&usage, "Strategy usage over training", &path)
            .map_err(|e| StageError::caused_by("drawing the strategy usage", e))?;
        let bytes = std::fs::read(&path)
            .map_err(|e| StageError::caused_by(path.display().to_string(), e))?;
        files.push((format!("strategy_usage.{ext}"), bytes));
    }
    let examples: Vec<(Strategy, Episode)> = best.into_iter().map(|(s, (_, ep))| (s, ep)).collect();
    files.push((
        "strategy_examples.png".into(),
        examples_sheet(&examples).png(),
    ));
    Ok(Some(StrategyFigures {
        table: usage_rows(&usage),
        files,
    }))
}
