//! Figs. 13 and 14: spatial and direction representations of the first actor layer, from
//! representation-score inputs. A: six example maps (the highest-scoring unit of each condition at
//! an early and a late checkpoint); B: agent scores per condition and checkpoint (mean ± SD over
//! agents), one panel per task category (■ numerical, × categorical, ▲ reward, each beside the
//! control) when the groups are auxiliary-task conditions; C: the fit of late direct-strategy use on
//! agent score (§I.6, R²). Within a panel no two groups share a colour and a marker: colours count
//! within a category, markers tell the categories apart.

use crate::schemas::kind;
use crate::schemas::report::{
    RepresentationAgents, RepresentationScores, RepresentationVsDirect,
};
use crate::analysis::agent_scores::{
    by_condition, correlated, direct_fits, nearest, pick_examples, unit_map, unit_scores,
    AgentSeries, CheckpointScores, Correlated, DirectFit, MapRows, Representation, UnitScore,
    UnitSeries,
};
use crate::analysis::representation::{angle, resultant_arrow, ANGLES, CELLS};
use crate::pipeline::stage::{InputInstance, TableDecl};
use crate::report::draw::{self, colour_bar, diverging, legend_row, row, steps_label, Swatch};
use crate::report::figure::{escape, png_and_svg, Drawing, Figure, Loaded, Sources, Style};
use crate::report::tasks::{colour, condition, series_label, Category};
use crate::report::FigureError;
use crate::schemas::representation_score::{AgentScores, Maps, Scores};
use crate::table::Table;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::path::Path;

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG13, &FIG14];

pub const FIG13: Figure = Figure {
    id: "fig13",
    title: "Fig. 13: spatial representations",
    // 5: `representation_agents`, every agent's scores per checkpoint.
    version: 5,
    reads: &[kind::REPRESENTATION_SCORE],
    size: (1800, 1000),
    summary: fig13_tables,
    drawing: fig13,
};
pub const FIG14: Figure = Figure {
    id: "fig14",
    title: "Fig. 14: direction representations",
    version: 3,
    reads: &[kind::REPRESENTATION_SCORE],
    size: (1800, 1000),
    summary: fig14_tables,
    drawing: fig14,
};

crate::table_schema! {
    /// Fig. 13A's example units.
    struct SpatialExamples = "spatial_examples" {
        group: String,
        /// The representation-score input's id.
        agent: String,
        env_steps: u64,
        unit: i64,
        score: f64,
    }
}

crate::table_schema! {
    /// Fig. 14A's example units (columns as [`SpatialExamples`]).
    struct DirectionExamples = "direction_examples" {
        group: String,
        agent: String,
        env_steps: u64,
        unit: i64,
        score: f64,
    }
}

/// The `representation_scores` and `representation_vs_direct` tables.
fn tables_of(rows: &[CheckpointScores], fits: &[DirectFit]) -> (RepresentationScores, RepresentationVsDirect) {
    let mut scores = RepresentationScores::default();
    for r in rows {
        let (sm, ss) = r.mean_sd(Representation::Spatial);
        let (dm, ds) = r.mean_sd(Representation::Direction);
        scores.group.push(r.group.clone());
        scores.agents.push(r.spatial.len() as u64);
        scores.env_steps.push(r.env_steps);
        scores.spatial_mean.push(sm);
        scores.spatial_sd.push(ss);
        scores.direction_mean.push(dm);
        scores.direction_sd.push(ds);
    }
    let mut fit = RepresentationVsDirect::default();
    for f in fits {
        fit.score.push(f.score.column().to_string());
        fit.agents.push(f.agents);
        fit.slope.push(f.slope);
        fit.intercept.push(f.intercept);
        fit.r2.push(f.r2);
    }
    (scores, fit)
}

/// Early example maps come from the checkpoint nearest this many env steps (the paper's early
/// examples are at 1e5 and 2e5); late ones from the one nearest the report's `correlate_steps`.
const EARLY_STEPS: u64 = 100_000;

/// How a figure names and shows its representation.
trait Shown {
    /// The `kind` of its maps.
    fn kind(self) -> &'static str;
    /// The column of its scores.
    fn column(self) -> &'static str;
    fn symbol(self) -> &'static str;
    /// Map cells: 30 × 30 grid points or 100 angles.
    fn cells(self) -> usize;
    /// §K.7: the paper's agent score of a condition at ≈2.4e6 steps.
    fn paper(self, name: &str) -> Option<f64>;
    /// §I.6: the paper's R² of direct use on the score.
    fn paper_r2(self) -> f64;
}

impl Shown for Representation {
    fn kind(self) -> &'static str {
        match self {
            Representation::Spatial => "spatial",
            Representation::Direction => "direction",
        }
    }
    fn column(self) -> &'static str {
        match self {
            Representation::Spatial => "spatial_score",
            Representation::Direction => "direction_score",
        }
    }
    fn symbol(self) -> &'static str {
        match self {
            Representation::Spatial => "S",
            Representation::Direction => "R",
        }
    }
    fn cells(self) -> usize {
        match self {
            Representation::Spatial => CELLS,
            Representation::Direction => ANGLES,
        }
    }
    fn paper(self, name: &str) -> Option<f64> {
        let (s, d) = match name {
            "Control" => (0.425, 0.39),
            "AD (E)" => (0.51, 0.53),
            "AD (N)" => (0.49, 0.48),
            "AD (N/E)" => (0.50, 0.51),
            "GD" => (0.49, 0.445),
            "TP" => (0.47, 0.45),
            "LR (E)" => (0.515, 0.56),
            "LR (N)" => (0.51, 0.50),
            "LR (N/E)" => (0.51, 0.59),
            "QP" => (0.56, 0.50),
            "FW" => (0.51, 0.54),
            "RD" => (0.485, 0.41),
            "RE" => (0.487, 0.43),
            "FW+QP" => (0.56, 0.54),
            _ => return None,
        };
        Some(if self == Representation::Spatial { s } else { d })
    }
    fn paper_r2(self) -> f64 {
        match self {
            Representation::Spatial => 0.14,
            Representation::Direction => 0.35,
        }
    }
}

/// One representation-score input.
struct Agent<'a> {
    input: &'a InputInstance,
    group: String,
    seed: String,
    scores: Loaded<'a, AgentScores>,
    units: Loaded<'a, Scores>,
}

impl Agent<'_> {
    fn series(&self) -> AgentSeries<'_> {
        let s = &self.scores.rows;
        AgentSeries {
            group: &self.group,
            env_steps: &s.env_steps,
            spatial: &s.spatial_score,
            direction: &s.direction_score,
            direct: &s.direct_fraction,
        }
    }

    fn units(&self, score: Representation) -> UnitSeries<'_> {
        let u = &self.units.rows;
        UnitSeries {
            env_steps: &u.env_steps,
            unit: &u.unit,
            score: match score {
                Representation::Spatial => &u.spatial_score,
                Representation::Direction => &u.direction_score,
            },
        }
    }
}

/// One series of the figure.
struct Group {
    /// The `group_by` value.
    key: String,
    label: String,
    colour: RGBColor,
    /// The task category (always control when the groups are not auxiliary-task conditions).
    category: Category,
}

/// What both figures draw from.
struct Collected<'a> {
    agents: Vec<Agent<'a>>,
    /// Groups in page order (the paper's for `aux`).
    groups: Vec<Group>,
    rows: Vec<CheckpointScores>,
    /// The agents with a direct-strategy share at the checkpoint nearest `correlate_steps`.
    correlated: Vec<Correlated>,
    fits: Vec<DirectFit>,
    /// How the maps were made, from the inputs' metadata (`representation.*`), for the caption.
    method: Method,
}

/// The map options the inputs were scored with (their first table's metadata; a stage version-1
/// entry, which had no kernel choice, reads as the exponential kernel and one combining).
struct Method {
    kernel: String,
    combine: String,
    direction_combine: String,
}

impl Method {
    fn of(t: &Loaded<AgentScores>) -> Method {
        let combine = t
            .meta("representation.combine")
            .unwrap_or("average")
            .to_string();
        Method {
            kernel: t
                .meta("representation.spatial_kernel")
                .unwrap_or("exponential σ=20")
                .to_string(),
            direction_combine: t
                .meta("representation.direction_combine")
                .unwrap_or(&combine)
                .to_string(),
            combine,
        }
    }

    fn sets(combine: &str) -> &'static str {
        if combine == "pooled" {
            "rim and random start sets pooled"
        } else {
            "rim and random start sets averaged"
        }
    }
}

fn collect<'a>(src: &Sources<'a>) -> Result<Option<Collected<'a>>, FigureError> {
    let scores = src.tables::<AgentScores>()?;
    let units = src.tables::<Scores>()?;
    let Some(method) = scores.first().map(Method::of) else {
        return Ok(None);
    };
    let agents: Vec<Agent<'a>> = scores
        .into_iter()
        .zip(units)
        .map(|(scores, units)| Agent {
            input: scores.input,
            group: src.group(&scores),
            seed: scores.train_param("seed").unwrap_or_default(),
            scores,
            units,
        })
        .collect();
    let series: Vec<AgentSeries> = agents.iter().map(Agent::series).collect();
    let rows = by_condition(&series);
    if rows.is_empty() {
        return Ok(None);
    }
    let correlated = correlated(&series, src.correlate_steps);
    let fits = direct_fits(&correlated);
    let mut names: Vec<String> = agents.iter().map(|a| a.group.clone()).collect();
    names.sort();
    names.dedup();
    if src.group_by == "aux" {
        names.sort_by_key(|g| condition(g));
    }
    Ok(Some(Collected {
        groups: assign_groups(names, src.group_by == "aux", src.group_by),
        agents,
        rows,
        correlated,
        fits,
        method,
    }))
}

/// Labels, categories and colours of the groups, in page order. Conditions: the control blue,
/// each category's tasks the next colours in order, counted within the category (a category has
/// at most five tasks, so no colour repeats within one). Other groupings: one colour each in order.
fn assign_groups(names: Vec<String>, conditions: bool, group_by: &str) -> Vec<Group> {
    let mut next: BTreeMap<Category, usize> = BTreeMap::new();
    let mut plain = 0;
    names
        .into_iter()
        .map(|key| {
            let category = if conditions {
                condition(&key).category
            } else {
                Category::Control
            };
            let k = if !conditions {
                plain += 1;
                plain - 1
            } else if category == Category::Control {
                0
            } else {
                let n = next.entry(category).or_insert(0);
                *n += 1;
                *n
            };
            Group {
                label: series_label(group_by, &key),
                key,
                colour: colour(k),
                category,
            }
        })
        .collect()
}

/// The groups of each panel B: per task category present, the control and that category's tasks;
/// a single panel of every group when there is at most one category (or no conditions).
fn panels(groups: &[Group]) -> Vec<(Option<Category>, Vec<&Group>)> {
    let mut cats: Vec<Category> = groups
        .iter()
        .map(|g| g.category)
        .filter(|c| *c != Category::Control)
        .collect();
    cats.sort();
    cats.dedup();
    if cats.len() <= 1 {
        return vec![(cats.first().copied(), groups.iter().collect())];
    }
    cats.into_iter()
        .map(|cat| {
            let mine = groups
                .iter()
                .filter(|g| g.category == Category::Control || g.category == cat)
                .collect();
            (Some(cat), mine)
        })
        .collect()
}

/// The chart type of panels B and C.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A category's marker at each data point: ■ numerical, × categorical, ▲ reward, ● control.
fn draw_markers<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    points: &[(f64, f64)],
    category: Category,
    size: i32,
    colour: RGBColor,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let at = points.iter().map(|&p| EmptyElement::at(p));
    match category {
        Category::Numerical => chart
            .draw_series(
                at.map(|e| e + Rectangle::new([(-size, -size), (size, size)], colour.filled())),
            )
            .map(|_| ()),
        Category::Categorical => chart
            .draw_series(at.map(|e| e + Cross::new((0, 0), size + 1, colour.stroke_width(3))))
            .map(|_| ()),
        Category::Reward => chart
            .draw_series(at.map(|e| e + TriangleMarker::new((0, 0), size + 2, colour.filled())))
            .map(|_| ()),
        Category::Control => chart
            .draw_series(at.map(|e| e + Circle::new((0, 0), size, colour.filled())))
            .map(|_| ()),
    }
    .map_err(draw::draw_err)
}

/// One drawn example map.
struct Example {
    pick: UnitScore,
    label: String,
    seed: String,
    values: Vec<f64>,
}

/// The example units and their maps (only the picked agents' maps are read).
fn examples(
    c: &Collected,
    score: Representation,
    src: &Sources,
) -> Result<Vec<Example>, FigureError> {
    let per_agent: Vec<UnitSeries> = c.agents.iter().map(|a| a.units(score)).collect();
    let units = unit_scores(&per_agent);
    let group_of: Vec<String> = c.agents.iter().map(|a| a.group.clone()).collect();
    let groups: Vec<String> = c.groups.iter().map(|g| g.key.clone()).collect();
    let picks = pick_examples(&units, &group_of, &groups, EARLY_STEPS, src.correlate_steps);
    let mut out = Vec::new();
    for pick in picks {
        let a = &c.agents[pick.agent];
        let maps = src.table_of::<Maps>(a.input)?;
        let m = &maps.rows;
        let rows = MapRows {
            env_steps: &m.env_steps,
            unit: &m.unit,
            kind: &m.kind,
            cell: &m.cell,
            value: &m.value,
        };
        let values = unit_map(rows, pick.env_steps, pick.unit, score.kind(), score.cells());
        let label = c
            .groups
            .iter()
            .find(|g| g.key == a.group)
            .map_or_else(|| a.group.clone(), |g| g.label.clone());
        out.push(Example {
            pick,
            label,
            seed: a.seed.clone(),
            values,
        });
    }
    Ok(out)
}

/// The `spatial_examples` or `direction_examples` table.
fn examples_table(c: &Collected, ex: &[Example], score: Representation) -> Table {
    let mut t = SpatialExamples::default();
    for e in ex {
        let a = &c.agents[e.pick.agent];
        t.group.push(a.group.clone());
        t.agent.push(a.input.id.clone());
        t.env_steps.push(e.pick.env_steps);
        t.unit.push(e.pick.unit);
        t.score.push(e.pick.score);
    }
    match score {
        Representation::Spatial => t.into_table(),
        Representation::Direction => DirectionExamples {
            group: t.group,
            agent: t.agent,
            env_steps: t.env_steps,
            unit: t.unit,
            score: t.score,
        }
        .into_table(),
    }
}

/// The page text shared by both figures: the fit and each group's late score beside the paper's.
fn comparison(c: &Collected, score: Representation, src: &Sources) -> String {
    let mut h = String::from("<ul>\n");
    for Group { key: g, label, .. } in &c.groups {
        if let Some(r) = nearest(&c.rows, g, src.correlate_steps) {
            let v = r.of(score);
            let (m, sd) = r.mean_sd(score);
            h.push_str(&format!(
                "<li>{}: {} = {:.3} ± {:.3} at {} steps ({} agent{}; paper ≈ {})</li>\n",
                escape(label),
                score.symbol(),
                m,
                sd,
                r.env_steps,
                v.len(),
                if v.len() == 1 { "" } else { "s" },
                score
                    .paper(label)
                    .map_or_else(|| "–".to_string(), |p| format!("{p:.3}"))
            ));
        }
    }
    h.push_str("</ul>\n");
    match c.fits.iter().find(|f| f.score == score) {
        Some(f) => h.push_str(&format!(
            "<p>C: direct-strategy share vs {} ({} agents, checkpoint nearest {} steps): \
             R² = {:.2}, slope {:.2} (paper: R² = {:.2}, 129 agents).</p>\n",
            score.column(),
            f.agents,
            src.correlate_steps,
            f.r2,
            f.slope,
            score.paper_r2()
        )),
        None => h.push_str(
            "<p>C: no fit (fewer than two agents with a classify input at that checkpoint).</p>\n",
        ),
    }
    h
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Collected,
    ex: &[Example],
    score: Representation,
    src: &Sources,
    style: &Style,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let font = style.font(1.0);
    root.fill(&WHITE).map_err(draw::draw_err)?;
    let (_, h) = root.dim_in_pixel();
    let title = match score {
        Representation::Spatial => "Spatial representations of the first actor layer (actor0, 16 units)",
        Representation::Direction => "Direction representations of the first actor layer (actor0, 16 units)",
    };
    let (head, body) = root.split_vertically(font * 2 + 12);
    head.draw(&Text::new(
        title,
        (12, 8),
        ("sans-serif", style.font(1.4)).into_font().color(&BLACK),
    ))
    .map_err(draw::draw_err)?;
    let (maps, rest) = body.split_vertically(h * 36 / 100);
    draw_maps(&maps, ex, score, font)?;
    let (legend, charts) = rest.split_vertically(font * 2 + 10);
    let mut entries: Vec<(String, RGBColor, Swatch)> = c
        .groups
        .iter()
        .map(|g| {
            let n = c.agents.iter().filter(|a| a.group == g.key).count();
            let key = match g.category {
                Category::Control => row::line(g.label == "Control"),
                cat => row::marker(cat),
            };
            (format!("{} (n = {n})", g.label), g.colour, key)
        })
        .collect();
    entries.push((
        "paper at 2.4M steps (§K.7)".to_string(),
        RGBColor(90, 90, 90),
        row::HOLLOW,
    ));
    legend_row(&legend, &entries, font)?;
    let panels = panels(&c.groups);
    let columns = charts.split_evenly((1, panels.len() + 1));
    for (area, (category, groups)) in columns.iter().zip(&panels) {
        draw_over_steps(area, c, groups, *category, score, src, font)?;
    }
    match columns.last() {
        Some(area) => draw_vs_direct(area, c, score, src, font),
        None => Ok(()),
    }
}

/// A: the example maps side by side, each titled with its condition, checkpoint and score.
fn draw_maps<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    ex: &[Example],
    score: Representation,
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let scale = ex
        .iter()
        .flat_map(|e| e.values.iter())
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let (cells, bar) = area.split_vertically(area.dim_in_pixel().1 - (font * 3 + 12));
    let what = match score {
        Representation::Spatial => "activation (mean-subtracted)",
        Representation::Direction => "smoothed activation weight",
    };
    colour_bar(&bar, scale, what, font)?;
    if ex.is_empty() {
        return Ok(());
    }
    let panels = cells.split_evenly((1, 6));
    let text = ("sans-serif", font).into_font().color(&BLACK);
    let bold = ("sans-serif", font)
        .into_font()
        .style(FontStyle::Bold)
        .color(&BLACK);
    for (k, (e, p)) in ex.iter().zip(&panels).enumerate() {
        let (w, h) = p.dim_in_pixel();
        let (w, h) = (w as i32, h as i32);
        let line = font as i32 + 4;
        p.draw(&Text::new(
            format!(
                "{}{}: {}, {} steps",
                if k == 0 { "A " } else { "" },
                ["i", "ii", "iii", "iv", "v", "vi"][k],
                e.label,
                steps_label(e.pick.env_steps as f64)
            ),
            (w / 2, 2),
            bold.pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(draw::draw_err)?;
        p.draw(&Text::new(
            format!(
                "{} = {:.3} (seed {}, unit {})",
                score.symbol(),
                e.pick.score,
                e.seed,
                e.pick.unit
            ),
            (w / 2, 2 + line),
            text.pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(draw::draw_err)?;
        let top = 2 * line + 8;
        let side = (w - 24).min(h - top - 4).max(10);
        let (x0, y0) = ((w - side) / 2, top);
        match score {
            Representation::Spatial => {
                for (i, v) in e.values.iter().enumerate() {
                    let (ix, iy) = ((i % 30) as i32, (i / 30) as i32);
                    // North (y = 300) up.
                    let (xa, xb) = (x0 + side * ix / 30, x0 + side * (ix + 1) / 30);
                    let (ya, yb) = (y0 + side * (29 - iy) / 30, y0 + side * (30 - iy) / 30);
                    let fill = if v.is_finite() {
                        diverging(*v, scale)
                    } else {
                        RGBColor(200, 200, 200)
                    };
                    p.draw(&Rectangle::new([(xa, ya), (xb, yb)], fill.filled()))
                        .map_err(draw::draw_err)?;
                }
                p.draw(&Rectangle::new(
                    [(x0, y0), (x0 + side, y0 + side)],
                    BLACK.stroke_width(1),
                ))
                .map_err(draw::draw_err)?;
            }
            Representation::Direction => {
                let (cx, cy) = (x0 + side / 2, y0 + side / 2);
                let r = f64::from(side / 2 - 8);
                for (i, v) in e.values.iter().enumerate() {
                    let phi = angle(i);
                    let at = (
                        cx + (r * phi.cos()).round() as i32,
                        cy - (r * phi.sin()).round() as i32,
                    );
                    let fill = if v.is_finite() {
                        diverging(*v, scale)
                    } else {
                        RGBColor(200, 200, 200)
                    };
                    p.draw(&Circle::new(at, 5, fill.filled()))
                        .map_err(draw::draw_err)?;
                    p.draw(&Circle::new(at, 5, RGBColor(160, 160, 160).stroke_width(1)))
                        .map_err(draw::draw_err)?;
                }
                for (positive, col) in [
                    (true, RGBColor(178, 24, 43)),
                    (false, RGBColor(33, 102, 172)),
                ] {
                    let (len, a) = resultant_arrow(&e.values, positive);
                    let l = len * (r - 10.0);
                    let tip = (
                        cx + (l * a.cos()).round() as i32,
                        cy - (l * a.sin()).round() as i32,
                    );
                    p.draw(&PathElement::new(vec![(cx, cy), tip], col.stroke_width(3)))
                        .map_err(draw::draw_err)?;
                    for d in [2.6f64, -2.6] {
                        let b = (
                            tip.0 + (9.0 * (a + d).cos()).round() as i32,
                            tip.1 - (9.0 * (a + d).sin()).round() as i32,
                        );
                        p.draw(&PathElement::new(vec![tip, b], col.stroke_width(3)))
                            .map_err(draw::draw_err)?;
                    }
                }
                p.draw(&Circle::new((cx, cy), 2, BLACK.filled()))
                    .map_err(draw::draw_err)?;
            }
        }
    }
    Ok(())
}

/// B: the agent score of each group over env steps, mean ± SD over agents, and the paper's late
/// values as hollow circles.
fn draw_over_steps<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &Collected,
    groups: &[&Group],
    category: Option<Category>,
    score: Representation,
    src: &Sources,
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let pick = |r: &CheckpointScores| r.mean_sd(score);
    // One y range for every panel, so that panels compare.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for r in &c.rows {
        let (m, s) = pick(r);
        let s = if s.is_finite() { s } else { 0.0 };
        lo = lo.min(m - s);
        hi = hi.max(m + s);
    }
    for Group { label, .. } in &c.groups {
        if let Some(p) = score.paper(label) {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(0.01);
    let x_max = c.rows.iter().map(|r| r.env_steps).max().unwrap_or(1) as f64 * 1.04;
    let mut chart = ChartBuilder::on(area)
        .caption(
            match category {
                Some(cat) => format!("B: {} {} tasks vs control", cat.marker(), cat.label()),
                None => format!("B: agent {} score over training (mean ± SD)", score.kind()),
            },
            ("sans-serif", font * 6 / 5),
        )
        .margin(12)
        .x_label_area_size(font * 3)
        .y_label_area_size(font * 4)
        .build_cartesian_2d(0.0..x_max.max(1.0), (lo - pad)..(hi + pad))
        .map_err(draw::draw_err)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .x_labels(7)
        .x_label_formatter(&|v| steps_label(*v))
        .x_desc("environment steps")
        .y_desc(match score {
            Representation::Spatial => "spatial score S",
            Representation::Direction => "direction score (mean resultant length)",
        })
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .draw()
        .map_err(draw::draw_err)?;
    for &&Group {
        key: ref g,
        ref label,
        colour: col,
        category: cat,
    } in groups
    {
        let pts: Vec<(f64, f64, f64)> = c
            .rows
            .iter()
            .filter(|r| &r.group == g)
            .map(|r| {
                let (m, s) = pick(r);
                (r.env_steps as f64, m, if s.is_finite() { s } else { 0.0 })
            })
            .collect();
        let band: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (p.0, p.1 + p.2))
            .chain(pts.iter().rev().map(|p| (p.0, p.1 - p.2)))
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(band, col.mix(0.15).filled())))
            .map_err(draw::draw_err)?;
        let line: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
        if label == "Control" {
            chart
                .draw_series(DashedLineSeries::new(
                    line.clone(),
                    8,
                    5,
                    col.stroke_width(2),
                ))
                .map_err(draw::draw_err)?;
        } else {
            chart
                .draw_series(LineSeries::new(line.clone(), col.stroke_width(2)))
                .map_err(draw::draw_err)?;
        }
        draw_markers(&mut chart, &line, cat, 4, col)?;
        if let Some(p) = score.paper(label) {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (src.correlate_steps as f64, p),
                    6,
                    col.stroke_width(2),
                )))
                .map_err(draw::draw_err)?;
        }
    }
    Ok(())
}

/// C: each agent's direct-strategy share against its score at the correlated checkpoint, and the
/// least-squares line.
fn draw_vs_direct<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &Collected,
    score: Representation,
    src: &Sources,
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let pts: Vec<(f64, f64, &Group)> = c
        .correlated
        .iter()
        .filter_map(|p| {
            let a = &c.agents[p.agent];
            let group = c.groups.iter().find(|g| g.key == a.group)?;
            Some((p.of(score), p.direct, group))
        })
        .collect();
    let fit = c.fits.iter().find(|f| f.score == score);
    let (mut x0, mut x1) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    let pad = ((x1 - x0) * 0.1).max(0.01);
    let (x0, x1) = (x0 - pad, x1 + pad);
    let r2 = fit.map_or_else(|| "no fit".to_string(), |f| format!("R² = {:.2}", f.r2));
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "C: direct use at ≈{} steps ({r2}; paper {:.2})",
                steps_label(src.correlate_steps as f64),
                score.paper_r2()
            ),
            ("sans-serif", font * 6 / 5),
        )
        .margin(12)
        .x_label_area_size(font * 3)
        .y_label_area_size(font * 4)
        .build_cartesian_2d(x0..x1, 0.0..1.02)
        .map_err(draw::draw_err)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .x_desc(match score {
            Representation::Spatial => "agent spatial score S",
            Representation::Direction => "agent direction score",
        })
        .y_desc("share of direct episodes")
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .draw()
        .map_err(draw::draw_err)?;
    if let Some(f) = fit {
        chart
            .draw_series(LineSeries::new(
                [x0, x1].map(|x| (x, f.slope * x + f.intercept)),
                BLACK.stroke_width(2),
            ))
            .map_err(draw::draw_err)?;
    }
    for g in &c.groups {
        let mine: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| p.2.key == g.key)
            .map(|p| (p.0, p.1))
            .collect();
        draw_markers(&mut chart, &mine, g.category, 6, g.colour)?;
    }
    Ok(())
}

/// Draws Fig. 13 or 14 and returns the page text shared by both, what it drew from and its
/// examples table.
fn draw_figure<'a>(
    fig: &Figure,
    score: Representation,
    src: &Sources<'a>,
    style: &Style,
    out: &Path,
) -> Result<Option<(String, Collected<'a>, Table)>, FigureError> {
    let Some(c) = collect(src)? else {
        return Ok(None);
    };
    let ex = examples(&c, score, src)?;
    let size = style.size(fig.size);
    png_and_svg(out, fig.id, |p| {
        render_file!(p, size, |root| draw(root, &c, &ex, score, src, style))
    })?;
    let picked = format!(
        "A: per condition, the highest-scoring unit ({}) over its agents' 16 units at the \
         checkpoint nearest {EARLY_STEPS} steps and at the one nearest {} steps (late only when \
         there are more than three conditions); colour scale shared by the six maps.",
        score.symbol(),
        src.correlate_steps
    );
    let examples = examples_table(&c, &ex, score);
    let text = format!("{picked}</p>\n{}", comparison(&c, score, src));
    Ok(Some((text, c, examples)))
}

fn fig13_tables() -> Vec<TableDecl> {
    vec![
        RepresentationScores::decl(),
        RepresentationVsDirect::decl(),
        SpatialExamples::decl(),
        RepresentationAgents::decl(),
    ]
}

/// Every agent's scores and direct share per checkpoint (`representation_agents`).
fn agents_table(c: &Collected) -> RepresentationAgents {
    let mut t = RepresentationAgents::default();
    for a in &c.agents {
        let s = &a.scores.rows;
        for k in 0..s.env_steps.len() {
            t.group.push(a.group.clone());
            t.agent.push(a.input.id.clone());
            t.env_steps.push(s.env_steps[k]);
            t.spatial_score.push(s.spatial_score[k]);
            t.direction_score.push(s.direction_score[k]);
            t.direct.push(s.direct_fraction.get(k).copied().flatten());
        }
    }
    t
}

fn fig13(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let Some((text, c, examples)) = draw_figure(fig, Representation::Spatial, src, style, out)?
    else {
        return Ok(Drawing::Skipped(
            "the report has no representation-score inputs".into(),
        ));
    };
    let mut html = format!(
        "<p>Spatial activation maps of first-actor-layer units (§I.2: {} kernel on the \
         30 × 30 grid, {}, mean subtracted; north up) and the spatial score S (§I.3). The \
         paper's examples (Fig. 13A): 0.525, 0.385, 0.418 early, 0.548, 0.691, 0.466 late. ",
        escape(&c.method.kernel),
        Method::sets(&c.method.combine)
    );
    html.push_str(&text.replace(
        "<ul>",
        "<p>B: agent S (mean over the 16 units) per condition, mean ± SD over agents, \
         control dashed, one panel per task category; hollow circles: the paper's values at \
         ≈2.4e6 (§K.7, 10 agents; categorical > numerical > control, stable after ≈1e6; \
         docs/representation.md compares the map kernels against them). At the late \
         checkpoint:</p>\n<ul>",
    ));
    html.push_str(
        "<p>Agent means over the 16 first-layer units.</p>\n<table class=\"summary\">\n\
         <tr><th>group</th><th>env steps</th><th>agents</th><th>spatial score</th>\
         <th>direction score</th></tr>\n",
    );
    let (scores, fit) = tables_of(&c.rows, &c.fits);
    for r in 0..scores.group.len() {
        html.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td></tr>\n",
            escape(&scores.group[r]),
            scores.env_steps[r],
            scores.agents[r],
            scores.spatial_mean[r],
            scores.direction_mean[r]
        ));
    }
    html.push_str("</table>\n");
    Ok(Drawing::Drawn {
        caption: html,
        tables: vec![
            scores.into_table(),
            fit.into_table(),
            examples,
            agents_table(&c).into_table(),
        ],
    })
}

fn fig14_tables() -> Vec<TableDecl> {
    vec![DirectionExamples::decl()]
}

fn fig14(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let Some((text, c, examples)) =
        draw_figure(fig, Representation::Direction, src, style, out)?
    else {
        return Ok(Drawing::Skipped(
            "the report has no representation-score inputs".into(),
        ));
    };
    let mut html = format!(
        "<p>Direction maps of first-actor-layer units (§I.4: mean-subtracted activations \
         sorted by heading, Gaussian-smoothed over 3 samples, read at 100 angles, {}): one \
         dot per angle on a circle (east = right, north = up), coloured by value; red/blue \
         arrows: resultants of the positive/negative values, pointing where they \
         concentrate, length = R⁺/R⁻; R = (R⁺ + R⁻)/2 (§I.5). ",
        Method::sets(&c.method.direction_combine)
    );
    html.push_str(&text.replace(
        "<ul>",
        "<p>B: agent direction score per condition, mean ± SD over agents, control dashed, \
         one panel per task category; hollow circles: the paper's values at ≈2.4e6 (§K.7, 10 agents; every non-reward \
         task above control, heading tasks best). At the late checkpoint:</p>\n<ul>",
    ));
    Ok(Drawing::Drawn {
        caption: html,
        tables: vec![examples],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_condition_gets_a_colour_and_marker_of_its_own_in_every_panel() {
        let all = [
            "none",
            "goal_distance",
            "angle_distance_e",
            "angle_distance_n",
            "angle_distance_e+angle_distance_n",
            "terminal_prediction",
            "left_right_e",
            "left_right_n",
            "left_right_e+left_right_n",
            "faced_wall",
            "quadrant_position",
            "faced_wall+quadrant_position",
            "distance_reward",
            "explore_bonus",
        ];
        let mut names: Vec<String> = all.map(String::from).to_vec();
        names.sort_by_key(|g| condition(g));
        let groups = assign_groups(names, true, "aux");
        let looks = |gs: &[&Group]| {
            let mut v: Vec<(RGBColor, Category)> =
                gs.iter().map(|g| (g.colour, g.category)).collect();
            let n = v.len();
            v.sort_by_key(|(c, k)| (c.0, c.1, c.2, *k));
            v.dedup();
            (n, v.len())
        };
        // Panel C has every group.
        let (n, distinct) = looks(&groups.iter().collect::<Vec<_>>());
        assert_eq!((n, distinct), (14, 14));
        // Panels B: one per category, each with the control.
        let p = panels(&groups);
        let cats: Vec<Option<Category>> = p.iter().map(|(c, _)| *c).collect();
        assert_eq!(
            cats,
            [Category::Numerical, Category::Categorical, Category::Reward].map(Some)
        );
        for (cat, gs) in &p {
            let (n, distinct) = looks(gs);
            assert_eq!(n, distinct, "{cat:?}");
            // Colours alone differ within a panel, so lines (no markers) are told apart too.
            let mut colours: Vec<_> = gs
                .iter()
                .map(|g| (g.colour.0, g.colour.1, g.colour.2))
                .collect();
            colours.sort_unstable();
            colours.dedup();
            assert_eq!(colours.len(), gs.len(), "{cat:?}");
            assert_eq!(gs[0].label, "Control");
        }
        assert_eq!(p.iter().map(|(_, g)| g.len()).sum::<usize>(), 3 + 13);
        // One category (or none): a single panel of everything.
        let two = assign_groups(vec!["none".into(), "faced_wall".into()], true, "aux");
        assert_eq!(panels(&two).len(), 1);
        let batches = assign_groups(vec!["1600".into(), "3200".into()], false, "batch_size");
        assert!(batches.iter().all(|g| g.category == Category::Control));
        assert_ne!(batches[0].colour, batches[1].colour);
    }

    fn representation_input(dir: &Path, id: &str, aux: &str, scores: [f64; 2]) -> InputInstance {
        let folder = dir.join(id);
        std::fs::create_dir_all(&folder).expect("folder");
        let steps = [81_600u64, 2_401_600];
        let agent = AgentScores {
            update: vec![0, 1],
            env_steps: steps.to_vec(),
            spatial_score: scores.to_vec(),
            direction_score: scores.to_vec(),
            spatial_info: vec![0.0; 2],
            mvl: vec![0.0; 2],
            direct_fraction: vec![None, Some(scores[1])],
        }
        .into_table()
        .with_meta("param.aux", aux)
        .with_meta("param.seed", "0");
        agent
            .write_parquet(&folder.join("agent.parquet"))
            .expect("agent");
        let units = Scores {
            update: vec![0, 0, 1, 1],
            env_steps: vec![steps[0], steps[0], steps[1], steps[1]],
            unit: vec![0, 1, 0, 1],
            spatial_score: vec![0.1, 0.2, 0.4, 0.3],
            direction_score: vec![0.3, 0.2, 0.1, 0.4],
            spatial_info: vec![0.0; 4],
            mvl: vec![0.0; 4],
        }
        .into_table();
        units
            .write_parquet(&folder.join("scores.parquet"))
            .expect("scores");
        let mut maps = Maps::default();
        for (update, &st) in steps.iter().enumerate() {
            for unit in 0..2 {
                for (kind, n) in [("spatial", CELLS), ("direction", ANGLES)] {
                    for cell in 0..n {
                        maps.update.push(update as u64);
                        maps.env_steps.push(st);
                        maps.unit.push(unit);
                        maps.kind.push(kind.to_string());
                        maps.cell.push(cell as i64);
                        maps.value.push((cell as f64 / 50.0).sin());
                    }
                }
            }
        }
        maps.into_table()
            .write_parquet(&folder.join("maps.parquet"))
            .expect("maps");
        InputInstance {
            stage: "representation".into(),
            kind: kind::REPRESENTATION_SCORE,
            id: id.into(),
            cell: vec![],
            params: Default::default(),
            key: id.into(),
            dir: folder,
        }
    }

    #[test]
    fn figures_draw_examples_and_keep_the_score_tables() {
        let dir = tempfile::tempdir().expect("tempdir");
        let inputs = [
            representation_input(dir.path(), "a", "none", [0.4, 0.5]),
            representation_input(dir.path(), "b", "faced_wall", [0.45, 0.6]),
            representation_input(dir.path(), "c", "faced_wall", [0.5, 0.8]),
        ];
        let src = Sources::standalone(&inputs, &FIG13, "aux", 2_400_000);
        let Drawing::Drawn { tables, caption } = FIG13
            .draw(&src, &Style::default(), dir.path())
            .expect("fig13")
        else {
            panic!("fig13 skipped")
        };
        // Each table as its figure declares it.
        let decls: Vec<_> = FIG13.tables();
        for (t, d) in tables.iter().zip(&decls) {
            let columns: Vec<&str> = t.columns.iter().map(|(n, _)| n.as_str()).collect();
            let declared: Vec<&str> = d.columns.iter().map(|(n, _)| *n).collect();
            assert_eq!((t.name.as_str(), columns), (d.name, declared));
        }
        // Groups by condition then checkpoint; the late faced-wall agents score 0.6 and 0.8.
        let scores = &tables[0];
        assert_eq!(
            scores.strs("group").expect("group"),
            &["faced_wall", "faced_wall", "none", "none"].map(String::from)
        );
        assert_eq!(scores.u64s("agents").expect("agents"), &vec![2, 2, 1, 1]);
        let late = scores.f64s("spatial_mean").expect("mean")[1];
        assert!((late - 0.7).abs() < 1e-12);
        assert!(caption.contains("<td>faced_wall</td><td>2401600</td><td>2</td><td>0.700</td>"));
        let names: Vec<&str> = tables.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "representation_scores",
                "representation_vs_direct",
                "spatial_examples",
                "representation_agents"
            ]
        );
        // Control first (paper order); its best early unit is unit 1, late unit 0.
        let ex = &tables[2];
        assert_eq!(ex.strs("group").expect("group")[..2], ["none", "none"]);
        assert_eq!(ex.i64s("unit").expect("unit")[..2], [1, 0]);
        assert_eq!(ex.num_rows(), 4);
        let fit = &tables[1];
        assert_eq!(fit.u64s("agents").expect("agents"), &vec![3, 3]);
        let src = Sources::standalone(&inputs, &FIG14, "aux", 2_400_000);
        let Drawing::Drawn { tables, .. } = FIG14
            .draw(&src, &Style::default(), dir.path())
            .expect("fig14")
        else {
            panic!("fig14 skipped")
        };
        // Control's best direction unit: 0 early (0.3), 1 late (0.4).
        assert_eq!(tables.len(), 1);
        assert_eq!(tables[0].name, "direction_examples");
        assert_eq!(tables[0].i64s("unit").expect("unit")[..2], [0, 1]);
        assert!(dir.path().join("fig13.png").is_file() && dir.path().join("fig14.svg").is_file());
        let none = Sources::standalone(&[], &FIG14, "aux", 0);
        assert!(matches!(
            FIG14.draw(&none, &Style::default(), dir.path()),
            Ok(Drawing::Skipped(_))
        ));
    }
}
