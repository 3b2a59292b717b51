//! `report`: the paper's figures and one `index.html` from upstream tables. Each figure is its own
//! cached unit (src/report/figure.rs): a rerun redraws only the figures whose inputs or style
//! changed and says which; the summary tables the figures compute are this stage's tables.

use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::params::Documented;
use crate::report::figs::FIGURES;
use crate::report::figure::{self, Cached, Figure, Sources, Style};
use crate::report::page::{page, utc_now, Provenance};
use crate::table::Column;
use crate::table::ColumnType::Str;
use std::collections::BTreeMap;

pub struct Report;

crate::params_struct! {
    /// What the report draws.
    pub struct ReportParams {
        /// Title of the page.
        pub title: String,
        /// The train parameter whose values form one series each.
        pub group_by: String,
        /// Representation scores are correlated with direct-strategy use at each agent's
        /// checkpoint nearest this many env steps (§I.6: update 1500 ≈ 2.4e6 at batch 1600).
        pub correlate_steps: u64,
        /// Per-figure style, by figure id (`fig08: {width: 1400, font: 18}`); changing one
        /// redraws that figure only.
        pub figures: BTreeMap<String, Style>,
    }
}

impl Default for ReportParams {
    fn default() -> Self {
        ReportParams {
            title: "Auxiliary tasks in a 2D Morris Water Maze".into(),
            group_by: "aux".into(),
            correlate_steps: 2_400_000,
            figures: BTreeMap::new(),
        }
    }
}

/// Which inputs a figure had, per kind and per group (`train: Control 3, FW 3; classify: 6`): the
/// group of a train input is its param, of another input its matrix value of that name if any.
fn drawn_from(fig: &dyn Figure, inputs: &[crate::stages::InputInstance], group_by: &str) -> String {
    let mut parts = Vec::new();
    for kind in fig.reads() {
        let of: Vec<_> = inputs.iter().filter(|i| i.kind == *kind).collect();
        if of.is_empty() {
            continue;
        }
        let mut groups: BTreeMap<String, usize> = BTreeMap::new();
        let mut ungrouped = 0;
        for i in &of {
            let g = if i.kind == "train" {
                i.params
                    .get(group_by)
                    .map(crate::pipeline::stage::value_text)
            } else {
                i.cell
                    .iter()
                    .find(|(a, _)| a == group_by)
                    .map(|(_, v)| v.clone())
            };
            match g {
                Some(g) => {
                    *groups
                        .entry(crate::report::tasks::series_label(group_by, &g))
                        .or_default() += 1
                }
                None => ungrouped += 1,
            }
        }
        let mut text: Vec<String> = groups.iter().map(|(g, n)| format!("{g} {n}")).collect();
        if ungrouped > 0 {
            text.push(format!("{ungrouped} instances"));
        }
        parts.push(format!("{kind}: {}", text.join(", ")));
    }
    if parts.is_empty() {
        "no inputs".into()
    } else {
        parts.join("; ")
    }
}

/// The figures' tables are this kind's tables, plus the index of figures.
fn figure_index_decl() -> TableDecl {
    TableDecl::new(
        "figures",
        &[
            ("figure", Str),
            ("title", Str),
            ("status", Str),
            ("note", Str),
            ("key", Str),
            ("files", Str),
        ],
    )
}

impl Kind for Report {
    type Params = ReportParams;
    const KIND: &'static str = "report";
    /// 2: typed params. 3: strategy figures and table from classify inputs. 4: representation
    /// score tables. 5: per-figure cached units, the paper's figures, one self-contained page.
    /// 6: each figure on the page says which inputs it was drawn from.
    const VERSION: u32 = 6;
    const ABOUT: &'static str =
        "the paper's figures and index.html from upstream tables, each figure cached on its own inputs and style";
    const PUBLISHES: bool = true;

    /// A digest of `VERSION` and every figure's id and version: a new or changed figure makes a
    /// new report entry (and only that figure is redrawn; the others come from the figure cache).
    fn code_version() -> u32 {
        let mut h = blake3::Hasher::new();
        h.update(&Self::VERSION.to_le_bytes());
        for f in FIGURES {
            h.update(f.id().as_bytes());
            h.update(&f.version().to_le_bytes());
        }
        let b = h.finalize();
        u32::from_le_bytes([
            b.as_bytes()[0],
            b.as_bytes()[1],
            b.as_bytes()[2],
            b.as_bytes()[3],
        ])
    }

    fn normalize(p: ReportParams) -> Result<ReportParams, ParamError> {
        let names: Vec<&str> = TrainParams::docs().iter().map(|d| d.name).collect();
        if !names.contains(&p.group_by.as_str()) {
            return Err(ParamError {
                param: "group_by".into(),
                message: format!("`{}` is not a train parameter", p.group_by),
                hint: Some(format!("one of: {}", names.join(", "))),
            });
        }
        let ids: Vec<&str> = FIGURES.iter().map(|f| f.id()).collect();
        if let Some(bad) = p.figures.keys().find(|k| !ids.contains(&k.as_str())) {
            return Err(ParamError {
                param: format!("figures.{bad}"),
                message: format!("`{bad}` is not a figure of the report"),
                hint: Some(format!("one of: {}", ids.join(", "))),
            });
        }
        Ok(p)
    }

    fn outputs() -> Vec<TableDecl> {
        let mut v = vec![figure_index_decl()];
        v.extend(FIGURES.iter().flat_map(|f| f.tables()));
        v
    }

    fn run(
        &self,
        params: &ReportParams,
        ctx: &mut StageContext,
    ) -> Result<StageOutput, StageError> {
        let mut readable: Vec<&str> = FIGURES.iter().flat_map(|f| f.reads()).copied().collect();
        readable.sort_unstable();
        readable.dedup();
        if !ctx.inputs.iter().any(|i| readable.contains(&i.kind)) {
            return Err(StageError::new(format!(
                "a report needs inputs of a kind its figures read ({}); its inputs are of kinds: {}",
                readable.join(", "),
                ctx.inputs
                    .iter()
                    .map(|i| i.kind)
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        let shared = serde_json::json!({
            "group_by": params.group_by,
            "correlate_steps": params.correlate_steps,
        });
        let inputs: Vec<_> = ctx.inputs.iter().collect();
        let (mut redrawn, mut unchanged) = (Vec::new(), Vec::new());
        let mut drawn: Vec<(&dyn Figure, Cached, String)> = Vec::new();
        for (k, &fig) in FIGURES.iter().enumerate() {
            ctx.progress
                .advance(k as u64, FIGURES.len() as u64, fig.id());
            let style = params.figures.get(fig.id()).cloned().unwrap_or_default();
            let key = figure::figure_key(fig, &style, &shared, &inputs);
            let entry = figure::cache_entry(&ctx.cache_dir, &key);
            let cached = match figure::load(&entry, &fig.tables()) {
                Some(c) => {
                    unchanged.push(fig.id());
                    c
                }
                None => {
                    let src = Sources {
                        inputs: inputs
                            .iter()
                            .copied()
                            .filter(|i| fig.reads().contains(&i.kind))
                            .collect(),
                        group_by: &params.group_by,
                        correlate_steps: params.correlate_steps,
                    };
                    redrawn.push(fig.id());
                    figure::draw_into(fig, &src, &style, &entry).map_err(|e| {
                        StageError::caused_by(format!("drawing {} ({})", fig.id(), fig.title()), e)
                    })?
                }
            };
            drawn.push((fig, cached, key));
        }
        let mut out = StageOutput::default();
        let mut index = (vec![], vec![], vec![], vec![], vec![], vec![]);
        for (fig, c, key) in &drawn {
            index.0.push(fig.id().to_string());
            index.1.push(fig.title().to_string());
            index.2.push(
                if c.skipped.is_some() {
                    "skipped"
                } else {
                    "drawn"
                }
                .to_string(),
            );
            index.3.push(c.skipped.clone().unwrap_or_default());
            index.4.push(key.clone());
            index.5.push(
                c.files
                    .iter()
                    .map(|(n, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(","),
            );
            for decl in fig.tables() {
                out.tables.push(
                    c.tables
                        .iter()
                        .find(|t| t.name == decl.name)
                        .cloned()
                        .unwrap_or_else(|| figure::empty_table(&decl)),
                );
            }
            out.files.extend(c.files.iter().cloned());
        }
        out.tables.insert(
            0,
            crate::table::Table::new("figures")
                .with("figure", Column::Str(index.0))
                .with("title", Column::Str(index.1))
                .with("status", Column::Str(index.2))
                .with("note", Column::Str(index.3))
                .with("key", Column::Str(index.4))
                .with("files", Column::Str(index.5)),
        );
        let prov = Provenance {
            pipeline: ctx.pipeline,
            pipeline_file: ctx.pipeline_file,
            instance: ctx.instance,
            inputs: ctx
                .inputs
                .iter()
                .map(|i| (i.id.as_str(), i.key.as_str()))
                .collect(),
            figures: drawn.iter().map(|(f, _, k)| (f.id(), k.as_str())).collect(),
            date: utc_now(),
        };
        let listed: Vec<(&dyn Figure, &Cached, String)> = drawn
            .iter()
            .map(|(f, c, _)| (*f, c, drawn_from(*f, ctx.inputs, &params.group_by)))
            .collect();
        out.files.push((
            "index.html".into(),
            page(&params.title, &listed, &prov).into_bytes(),
        ));
        let skipped: Vec<&str> = drawn
            .iter()
            .filter(|(_, c, _)| c.skipped.is_some())
            .map(|(f, _, _)| f.id())
            .collect();
        let now: Vec<&str> = redrawn
            .into_iter()
            .filter(|id| !skipped.contains(id))
            .collect();
        let kept = unchanged.iter().filter(|id| !skipped.contains(id)).count();
        let mut note = format!(
            "redrew {}; {kept} unchanged",
            if now.is_empty() {
                "nothing".to_string()
            } else {
                now.join(", ")
            }
        );
        if !skipped.is_empty() {
            note.push_str(&format!(
                "; {} skipped for want of data ({})",
                skipped.len(),
                skipped.join(", ")
            ));
        }
        out.notes.push(note);
        Ok(out)
    }
}
