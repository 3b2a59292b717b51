//! Fig. 16: spatial vs non-spatial strategy use early and late in learning, for mice, humans and
//! RL agents (§J), from compare-to-biology inputs' `fractions`.

use crate::schemas::kind;
use crate::schemas::report::{BiologyFractions};
use crate::analysis::biology::{in_bar_order, PhaseFraction, Subject};
use crate::pipeline::stage::TableDecl;
use crate::report::draw::{self, legend_row, row, Zero};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::colour;
use crate::report::FigureError;
use crate::schemas::compare_to_biology::Fractions;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG16];

/// 4: re-pinned when the guard pipeline's classify outputs changed with the 40-feature forest (the
/// drawing is 3's).
pub const FIG16: Figure = Figure {
    id: "fig16",
    title: "Fig. 16: spatial strategy use early and late — mice, humans, RL agents",
    version: 4,
    reads: &[kind::COMPARE_TO_BIOLOGY],
    size: (1260, 520),
    summary: fig16_tables,
    drawing: fig16,
};

/// The three panels: whose fractions and the heading.
const PANELS: [(Subject, &str); 3] = [
    (Subject::Mice, "Mice (Overall et al. 2020)"),
    (Subject::Humans, "Humans (Schoenfeld et al. 2017)"),
    (Subject::Agents, "RL agents"),
];

/// Every compare-to-biology input's fractions, in bar order.
fn bars(src: &Sources) -> Result<Vec<PhaseFraction>, FigureError> {
    let mut v = Vec::new();
    for t in src.tables::<Fractions>()? {
        let f = &t.rows;
        for r in 0..f.source.len() {
            v.push(PhaseFraction {
                source: f.source[r].clone(),
                species: f.species[r].clone(),
                phase: f.phase[r].clone(),
                spatial: f.spatial_fraction[r],
                n: f.n[r],
                env_steps: f.env_steps[r],
            });
        }
    }
    Ok(in_bar_order(v))
}

fn fig16_tables() -> Vec<TableDecl> {
    vec![BiologyFractions::decl()]
}

fn fig16(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let bars = bars(src)?;
    if bars.is_empty() {
        return Ok(Drawing::Skipped(
            "the report has no compare-to-biology inputs (or they hold no fractions)".into(),
        ));
    }
    let size = style.size(fig.size);
    png_and_svg(out, fig.id, |p| {
        render_file!(p, size, |root| draw_fig16(root, &bars, style))
    })?;
    let table = BiologyFractions {
        source: bars.iter().map(|b| b.source.clone()).collect(),
        species: bars.iter().map(|b| b.species.clone()).collect(),
        phase: bars.iter().map(|b| b.phase.clone()).collect(),
        env_steps: bars.iter().map(|b| b.env_steps).collect(),
        spatial_fraction: bars.iter().map(|b| b.spatial).collect(),
        n: bars.iter().map(|b| b.n).collect(),
    }
    .into_table();
    let missing: Vec<&str> = PANELS
        .iter()
        .filter(|(who, _)| !bars.iter().any(|b| Subject::of(&b.species) == Some(*who)))
        .map(|(_, heading)| *heading)
        .collect();
    let mut ours = String::new();
    for b in bars
        .iter()
        .filter(|b| Subject::of(&b.species) == Some(Subject::Agents))
    {
        ours.push_str(&format!(
            "{} {}: {:.0} % spatial{}; ",
            escape(&b.source),
            escape(&b.phase),
            100.0 * b.spatial,
            b.env_steps
                .map_or_else(String::new, |s| format!(" at {s} steps"))
        ));
    }
    let caption = format!(
        "Share of spatial strategies early and late in learning (§J). RL agents: those of \
         the compare-to-biology input (the paper's: Faced Wall, North Poster, batch 1600), \
         early and late = their checkpoints nearest the stage's early and late steps \
         (default 80,000 and 1,600,000, §E.1); spatial = direct + uncertain direct + corner test, non-spatial = stuck + \
         circling, over the agents' 100 evaluation episodes each. Ours: {ours}the paper \
         (§K.9, 10 agents) states only that spatial use rises early → late in mice, humans \
         and FW agents. {}\n{}",
        if missing.is_empty() {
            String::new()
        } else {
            format!(
                "No values for: {} — the shipped biology reference has none (the paper gives \
                 no numbers; they would have to be digitised from Overall et al. 2020 Fig. 1d \
                 and Schoenfeld et al. 2017 Fig. 5, see data/reference/biology/README.md), so \
                 those panels are empty.",
                missing.join("; ")
            )
        },
        html_table(&table, 3)
    );
    Ok(Drawing::Drawn {
        caption,
        tables: vec![table],
    })
}

fn draw_fig16<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    bars: &[PhaseFraction],
    style: &Style,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let font = style.font(1.0);
    root.fill(&WHITE).map_err(draw::draw_err)?;
    let (head, body) = root.split_vertically(font * 2 + 12);
    head.draw(&Text::new(
        "Spatial vs non-spatial strategies, early and late in learning",
        (12, 8),
        ("sans-serif", style.font(1.4)).into_font().color(&BLACK),
    ))
    .map_err(draw::draw_err)?;
    let (legend, body) = body.split_vertically(font * 2 + 8);
    let (spatial, other) = (colour(0), RGBColor(190, 190, 190));
    legend_row(
        &legend,
        &[
            ("spatial".into(), spatial, row::line(false)),
            ("non-spatial".into(), other, row::line(false)),
        ],
        font,
    )?;
    let panels = body.split_evenly((1, PANELS.len()));
    for (area, (who, heading)) in panels.iter().zip(PANELS.iter()) {
        let mine: Vec<&PhaseFraction> = bars
            .iter()
            .filter(|b| Subject::of(&b.species) == Some(*who))
            .collect();
        let n = mine.len().max(2);
        let mut chart = ChartBuilder::on(area)
            .caption(*heading, ("sans-serif", style.font(1.15)))
            .margin(14)
            .x_label_area_size(font * 3)
            .y_label_area_size(font * 4)
            .build_cartesian_2d(-0.6..(n as f64 - 0.4), 0.0..1.0)
            .map_err(draw::draw_err)?;
        let labels: Vec<String> = mine
            .iter()
            .map(|b| {
                let many = mine.iter().any(|o| o.source != b.source);
                let phase = match b.env_steps {
                    Some(s) => format!("{} ({} steps)", b.phase, draw::steps_label(s as f64)),
                    None => b.phase.clone(),
                };
                if many {
                    format!("{} {phase}", b.source)
                } else {
                    phase
                }
            })
            .collect();
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|v| {
                let r = v.round();
                if (v - r).abs() < 1e-6 && r >= 0.0 {
                    labels.get(r as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|v| draw::tick(*v, 1, Zero::Unsigned))
            .y_desc("fraction of episodes / trials")
            .label_style(("sans-serif", font))
            .axis_desc_style(("sans-serif", font))
            .draw()
            .map_err(draw::draw_err)?;
        if mine.is_empty() {
            let (w, h) = area.dim_in_pixel();
            for (j, line) in ["no values shipped", "(the paper states none)"]
                .iter()
                .enumerate()
            {
                area.draw(&Text::new(
                    line.to_string(),
                    (
                        w as i32 / 2 + 20,
                        h as i32 / 2 - 10 + j as i32 * (font as i32 + 6),
                    ),
                    ("sans-serif", font)
                        .into_font()
                        .color(&RGBColor(110, 110, 110))
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                ))
                .map_err(draw::draw_err)?;
            }
            continue;
        }
        for (j, b) in mine.iter().enumerate() {
            let x = j as f64;
            let s = b.spatial.clamp(0.0, 1.0);
            chart
                .draw_series([
                    Rectangle::new([(x - 0.3, 0.0), (x + 0.3, s)], spatial.filled()),
                    Rectangle::new([(x - 0.3, s), (x + 0.3, 1.0)], other.filled()),
                ])
                .map_err(draw::draw_err)?;
            let at = chart.backend_coord(&(x, s));
            let inside = s > 0.12;
            root.draw(&Text::new(
                format!("{:.0} %", 100.0 * s),
                (at.0, if inside { at.1 + 6 } else { at.1 - 6 }),
                ("sans-serif", font)
                    .into_font()
                    .color(if inside { &WHITE } else { &BLACK })
                    .pos(Pos::new(
                        HPos::Center,
                        if inside { VPos::Top } else { VPos::Bottom },
                    )),
            ))
            .map_err(draw::draw_err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::stage::InputInstance;
    use crate::table::{Column, Table};

    #[test]
    fn agent_fractions_are_drawn_and_missing_species_are_named() {
        let dir = tempfile::tempdir().expect("tempdir");
        let t = Table::new("fractions")
            .with("source", Column::Str(vec!["agents/faced_wall".into(); 2]))
            .with("species", Column::Str(vec!["agent".into(); 2]))
            .with("phase", Column::Str(vec!["late".into(), "early".into()]))
            .with(
                "env_steps",
                Column::OptI64(vec![Some(1_601_600), Some(81_600)]),
            )
            .with("spatial_fraction", Column::F64(vec![0.9, 0.1]))
            .with("n", Column::OptI64(vec![Some(300), Some(300)]))
            .with("how", Column::Str(vec![String::new(); 2]));
        let folder = dir.path().join("bio");
        std::fs::create_dir_all(&folder).expect("folder");
        t.write_parquet(&folder.join("fractions.parquet"))
            .expect("write");
        let input = InputInstance {
            stage: "biology".into(),
            kind: kind::COMPARE_TO_BIOLOGY,
            id: "biology".into(),
            cell: vec![],
            params: Default::default(),
            key: "k".into(),
            dir: folder,
        };
        let inputs = [input];
        let src = Sources::standalone(&inputs, &FIG16, "aux", 2_400_000);
        let Drawing::Drawn { caption, tables } = FIG16
            .draw(&src, &Style::default(), dir.path())
            .expect("draw")
        else {
            panic!("fig16 skipped")
        };
        // Early sorted before late.
        assert_eq!(
            tables[0].strs("phase").expect("phase"),
            &vec!["early", "late"]
        );
        assert!(
            caption.contains("Mice") && caption.contains("Humans"),
            "{caption}"
        );
        assert!(dir.path().join("fig16.png").is_file());
        let none = Sources::standalone(&[], &FIG16, "aux", 0);
        assert!(matches!(
            FIG16.draw(&none, &Style::default(), dir.path()),
            Ok(Drawing::Skipped(_))
        ));
    }
}
