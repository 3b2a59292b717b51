//! `report`: figures and an HTML index from upstream tables. For now: learning curves of every
//! `train` input (§F.1 smoothing), grouped into one series per value of a train parameter
//! (`group_by`, default `aux`), plus each run's mean episode length over its last 100k steps.

use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::analysis::curves::{smooth, EpisodeSeries, PAPER_ALPHA, PAPER_SPACING};
use crate::params::Documented;
use crate::pipeline::stage::value_text;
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
    }
}

impl Default for ReportParams {
    fn default() -> Self {
        ReportParams {
            title: "Learning curves".into(),
            group_by: "aux".into(),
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
    /// 2: typed params.
    const VERSION: u32 = 2;
    const ABOUT: &'static str =
        "figures and index.html from upstream tables (learning curves of train inputs, grouped by `group_by`)";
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
        vec![TableDecl::new(
            "final_lengths",
            &[
                ("instance", Str),
                ("group", Str),
                ("final_mean_length_100k", F64),
                ("env_steps", U64),
            ],
        )]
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
        if ids.is_empty() {
            return Err(StageError::new(
                "a report needs at least one train instance among its inputs",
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
        let html = format!(
            "<!doctype html>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<h1>{title}</h1>\n\
             <img src=\"learning_curves.svg\" alt=\"learning curves\" width=\"900\">\n\
             <h2>Mean episode length over the last 100k steps</h2>\n<table border=\"1\" cellpadding=\"4\">\n\
             <tr><th>instance</th><th>{group}</th><th>length</th></tr>\n{rows}</table>\n",
            title = escape(&params.title),
            group = escape(group_by),
        );
        files.push(("index.html".into(), html.into_bytes()));
        let table = Table::new("final_lengths")
            .with("instance", Column::Str(ids))
            .with("group", Column::Str(labels))
            .with("final_mean_length_100k", Column::F64(finals))
            .with("env_steps", Column::U64(steps));
        Ok(StageOutput {
            tables: vec![table],
            files,
        })
    }
}
