//! `report`: the paper's figures and one `index.html` from upstream tables. Each figure is its own
//! cached unit (src/report/figure.rs): a rerun redraws only the figures whose inputs or style
//! changed and says which; the summary tables the figures compute are this stage's tables.

use crate::schemas::kind;
use crate::schemas::report::{FigureIndex};
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::params::Documented;
use crate::report::figs::FIGURES;
use crate::report::figure::{
    self, Cached, Fetched, Figure, FigureCache, Loader, Origin, Sources, Style,
};
use crate::fsutil::utc_now;
use crate::report::page::{page, Provenance};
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
        /// Agents left out of the behaviour and representation figures: each entry is matrix
        /// values, `AXIS=VALUE,AXIS=VALUE`, and a rollout-collect, classify or
        /// representation-score input whose matrix cell has all of them is not drawn. The
        /// default is the paper's (§E.2): control trial 6 is out of those figures (9 control
        /// agents); `[]` keeps every agent. Learning curves, losses and cosines keep all agents.
        pub exclude: Vec<String>,
    }
}

/// The input kinds `exclude` applies to: the behaviour and representation analyses.
const EXCLUDABLE: &[&str] = &["rollout-collect", "classify", "representation-score"];

/// One `exclude` entry parsed: `aux=none,seed=6` → [("aux", "none"), ("seed", "6")].
fn exclusion(entry: &str) -> Option<Vec<(&str, &str)>> {
    entry
        .split(',')
        .map(|pair| {
            let (k, v) = pair.split_once('=')?;
            let (k, v) = (k.trim(), v.trim());
            (!k.is_empty() && !v.is_empty()).then_some((k, v))
        })
        .collect()
}

/// Whether `input` is one of the agents `exclude` leaves out.
fn excluded(input: &crate::stages::InputInstance, exclude: &[String]) -> bool {
    EXCLUDABLE.contains(&input.kind)
        && exclude.iter().filter_map(|e| exclusion(e)).any(|pairs| {
            pairs
                .iter()
                .all(|(k, v)| input.cell.iter().any(|(a, b)| a == k && b == v))
        })
}

impl Default for ReportParams {
    fn default() -> Self {
        ReportParams {
            title: "Auxiliary tasks in a 2D Morris Water Maze".into(),
            group_by: "aux".into(),
            correlate_steps: 2_400_000,
            figures: BTreeMap::new(),
            exclude: vec!["aux=none,seed=6".into()],
        }
    }
}

/// Which inputs a figure had, per kind and per group (`train: Control 3, FW 3; classify: 6`): the
/// group of a train input is its param, of another input its matrix value of that name if any.
fn drawn_from(fig: &Figure, inputs: &[&crate::stages::InputInstance], group_by: &str) -> String {
    let mut parts = Vec::new();
    for kind in fig.reads {
        let of: Vec<_> = inputs.iter().filter(|i| i.kind == *kind).collect();
        if of.is_empty() {
            continue;
        }
        let mut groups: BTreeMap<String, usize> = BTreeMap::new();
        let mut ungrouped = 0;
        for i in &of {
            let g = if i.kind == kind::TRAIN {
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

impl Kind for Report {
    type Params = ReportParams;
    const KIND: &'static str = kind::REPORT;
    /// 2: typed params. 3: strategy figures and table from classify inputs. 4: representation
    /// score tables. 5: per-figure cached units, the paper's figures, one self-contained page.
    /// 6: each figure on the page says which inputs it was drawn from. 7: `exclude` (control
    /// trial 6 out of the behaviour and representation figures, as the paper).
    const VERSION: u32 = 7;
    const ABOUT: &'static str =
        "the paper's figures and index.html from upstream tables, each figure cached on its own inputs and style";
    const PUBLISHES: bool = true;

    /// A digest of `VERSION` and every figure's id and version: a new or changed figure makes a
    /// new report entry (and only that figure is redrawn; the others come from the figure cache).
    fn code_version() -> u32 {
        let mut h = blake3::Hasher::new();
        h.update(&Self::VERSION.to_le_bytes());
        for f in FIGURES.iter() {
            h.update(f.id.as_bytes());
            h.update(&f.version.to_le_bytes());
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
        if let Some((k, bad)) = p
            .exclude
            .iter()
            .enumerate()
            .find(|(_, e)| exclusion(e).is_none())
        {
            return Err(ParamError {
                param: format!("exclude[{k}]"),
                message: format!("`{bad}` is not a list of matrix values"),
                hint: Some("AXIS=VALUE pairs joined by commas, e.g. `aux=none,seed=6`".into()),
            });
        }
        let ids: Vec<&str> = FIGURES.iter().map(|f| f.id).collect();
        if let Some(bad) = p.figures.keys().find(|k| !ids.contains(&k.as_str())) {
            return Err(ParamError {
                param: format!("figures.{bad}"),
                message: format!("`{bad}` is not a figure of the report"),
                hint: Some(format!("one of: {}", ids.join(", "))),
            });
        }
        for (id, style) in &p.figures {
            for (name, v, max) in [
                ("width", style.width, 10_000),
                ("height", style.height, 10_000),
                ("font", style.font, 500),
            ] {
                crate::params::at_most(
                    &format!("figures.{id}.{name}"),
                    u64::from(v),
                    max,
                    "pixels a figure may take",
                )?;
            }
        }
        Ok(p)
    }

    /// An instance costs about 50,000 env steps of width-16 training: the ratio of medians over a
    /// 2-core AMD EPYC's study store (12 instances: 46,995 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 50_000.0,
        })
    }

    fn outputs() -> Vec<TableDecl> {
        let mut v = vec![FigureIndex::decl()];
        v.extend(FIGURES.iter().flat_map(|f| f.tables()));
        v
    }

    fn run(
        &self,
        params: &ReportParams,
        ctx: &mut StageContext,
    ) -> Result<StageOutput, StageError> {
        let mut readable: Vec<&str> = FIGURES.iter().flat_map(|f| f.reads).copied().collect();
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
        let (left_out, inputs): (Vec<_>, Vec<_>) = ctx
            .inputs
            .iter()
            .partition(|i| excluded(i, &params.exclude));
        let loader = std::rc::Rc::new(Loader::new(inputs.clone()));
        let cache = FigureCache::new(&ctx.cache_dir);
        let origin = Origin {
            pipeline: ctx.pipeline,
            instance: ctx.instance,
            shared: &shared,
            inputs: &inputs,
        };
        let (mut redrawn, mut unchanged) = (Vec::new(), Vec::new());
        let mut drawn: Vec<(&Figure, Cached, String)> = Vec::new();
        for (k, &fig) in FIGURES.iter().enumerate() {
            ctx.progress.advance(k as u64, FIGURES.len() as u64, fig.id);
            let style = params.figures.get(fig.id).cloned().unwrap_or_default();
            let key = figure::figure_key(fig, &style, &shared, &inputs);
            let src = Sources::new(&loader, fig, &params.group_by, params.correlate_steps);
            let (cached, fetched) = cache.get(fig, &src, &style, &key, &origin).map_err(|e| {
                StageError::caused_by(format!("drawing {} ({})", fig.id, fig.title), e)
            })?;
            match fetched {
                Fetched::Cached => unchanged.push(fig.id),
                Fetched::Drawn => redrawn.push(fig.id),
                Fetched::Redrawn(damage) => {
                    ctx.progress.warn(&damage);
                    redrawn.push(fig.id);
                }
            }
            drawn.push((fig, cached, key));
        }
        let mut out = StageOutput::default();
        let mut index = FigureIndex::default();
        for (fig, c, key) in &drawn {
            index.figure.push(fig.id.to_string());
            index.title.push(fig.title.to_string());
            index.status.push(
                if c.skipped.is_some() {
                    "skipped"
                } else {
                    "drawn"
                }
                .to_string(),
            );
            index.note.push(c.skipped.clone().unwrap_or_default());
            index.key.push(key.clone());
            index.files.push(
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
        out.tables.insert(0, index.into_table());
        let prov = Provenance {
            pipeline: ctx.pipeline,
            pipeline_file: ctx.pipeline_file,
            instance: ctx.instance,
            inputs: ctx
                .inputs
                .iter()
                .map(|i| (i.id.as_str(), i.key.as_str()))
                .collect(),
            figures: drawn.iter().map(|(f, _, k)| (f.id, k.as_str())).collect(),
            date: utc_now(),
        };
        let listed: Vec<(&Figure, &Cached, String)> = drawn
            .iter()
            .map(|(f, c, _)| {
                let mut from = drawn_from(f, &inputs, &params.group_by);
                let out: Vec<&str> = left_out
                    .iter()
                    .filter(|i| f.reads.contains(&i.kind))
                    .map(|i| i.id.as_str())
                    .collect();
                if !out.is_empty() {
                    from.push_str(&format!(
                        "; left out by `exclude` ({}): {}",
                        params.exclude.join("; "),
                        out.join(", ")
                    ));
                }
                (*f, c, from)
            })
            .collect();
        out.files.push((
            "index.html".into(),
            page(&params.title, &listed, &prov).into_bytes(),
        ));
        let skipped: Vec<&str> = drawn
            .iter()
            .filter(|(_, c, _)| c.skipped.is_some())
            .map(|(f, _, _)| f.id)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::InputInstance;

    fn input(kind: &'static str, cell: &[(&str, &str)]) -> InputInstance {
        InputInstance {
            stage: kind.into(),
            kind,
            id: format!("{kind}{cell:?}"),
            cell: cell
                .iter()
                .map(|(a, v)| (a.to_string(), v.to_string()))
                .collect(),
            params: Default::default(),
            key: String::new(),
            dir: Default::default(),
        }
    }

    #[test]
    fn control_trial_6_is_left_out_of_behaviour_and_representation_only() {
        let paper = ReportParams::default().exclude;
        let trial6 = [("seed", "6"), ("batch", "1600"), ("aux", "none")];
        for kind in EXCLUDABLE {
            assert!(excluded(&input(kind, &trial6), &paper), "{kind}");
            // Another seed, another condition, or no aux axis at all (the maze variants) stays.
            for other in [
                &[("seed", "5"), ("aux", "none")][..],
                &[("seed", "6"), ("aux", "faced_wall")],
                &[("seed", "6"), ("variant", "1_wall_color")],
            ] {
                assert!(!excluded(&input(kind, other), &paper), "{kind} {other:?}");
            }
        }
        for kind in ["train", "gradient-cosine", "compare-to-biology"] {
            assert!(!excluded(&input(kind, &trial6), &paper), "{kind}");
        }
        assert!(!excluded(&input("classify", &trial6), &[]));
        // The names are real kinds (a misspelt one would silently exclude nothing).
        for kind in EXCLUDABLE {
            assert!(crate::stages::REGISTRY.find(kind).is_some(), "{kind}");
        }
    }

    #[test]
    fn an_exclude_entry_that_is_not_matrix_values_is_refused_naming_it() {
        for bad in ["seed", "seed=", "=6", "aux=none,,seed=6"] {
            let p = ReportParams {
                exclude: vec!["aux=none".into(), bad.into()],
                ..ReportParams::default()
            };
            let e = Report::normalize(p).unwrap_err();
            assert_eq!(e.param, "exclude[1]", "{bad}");
        }
        assert_eq!(
            exclusion(" aux = none , seed=6"),
            Some(vec![("aux", "none"), ("seed", "6")])
        );
    }
}
