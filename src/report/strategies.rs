//! Strategy-usage figures: stacked fractions of the five strategies over the analysed checkpoints,
//! one panel per condition (the paper's Figs. 5, 9, 10), and one example episode per strategy
//! (Fig. 3).

use super::draw::{draw_err, legend_row, legend_row_height, row, Swatch};
use super::FigureError;
use crate::analysis::images::{contact_sheet, trajectory_image, Image};
use crate::analysis::strategy::{shares, Strategy};
use crate::analysis::trajectory::Episode;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One condition: per checkpoint (env steps), the episodes of each strategy summed over agents.
pub struct Usage {
    pub label: String,
    pub agents: usize,
    pub checkpoints: Vec<(u64, [u64; 5])>,
}

/// Panel size, pixels.
const PANEL: (u32, u32) = (420, 320);

/// Font size of the legend below the panels.
const LEGEND_FONT: u32 = 15;

/// Draws one stacked panel per condition side by side (at most 4 per row) into `path`, the
/// strategies' legend below them (on as many lines as the width needs), each with its recall on
/// unseen agents.
pub fn render_usage(usage: &[Usage], title: &str, path: &Path) -> Result<(), FigureError> {
    let cols = usage.len().clamp(1, 4) as u32;
    let rows = usage.len().div_ceil(4).max(1) as u32;
    let legend: Vec<(String, RGBColor, Swatch)> = Strategy::ALL
        .iter()
        .map(|s| {
            let (r, g, b) = s.colour();
            (s.display_with_recall(), RGBColor(r, g, b), row::BOX)
        })
        .collect();
    let width = cols * PANEL.0;
    let legend_h = legend_row_height(width, &legend, LEGEND_FONT);
    render_file!(path, (width, rows * PANEL.1 + 40 + legend_h), |root| {
        draw_usage(root, usage, title, cols as usize, &legend, legend_h)
    })
}

fn draw_usage<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    usage: &[Usage],
    title: &str,
    cols: usize,
    legend: &[(String, RGBColor, Swatch)],
    legend_h: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_err)?;
    let (head, body) = root.split_vertically(40);
    head.draw_text(
        title,
        &("sans-serif", 22).into_font().color(&BLACK),
        (12, 8),
    )
    .map_err(draw_err)?;
    let (body, legend_area) = body.split_vertically(body.dim_in_pixel().1 - legend_h);
    let rows = usage.len().div_ceil(cols).max(1);
    let panels = body.split_evenly((rows, cols));
    for (u, area) in usage.iter().zip(panels.iter()) {
        let n = u.checkpoints.len().max(1);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{} ({} agents)", u.label, u.agents),
                ("sans-serif", 16),
            )
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..(n - 1).max(1) as f64, 0.0..1.0)
            .map_err(draw_err)?;
        let steps: Vec<u64> = u.checkpoints.iter().map(|c| c.0).collect();
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(n)
            .x_label_formatter(&|v| {
                let k = v.round() as usize;
                steps
                    .get(k)
                    .map_or_else(String::new, |&s| super::draw::steps_label(s as f64))
            })
            .y_desc("fraction of episodes")
            .x_desc("environment steps")
            .draw()
            .map_err(draw_err)?;
        let fractions: Vec<[f64; 5]> = u.checkpoints.iter().map(|(_, c)| shares(c)).collect();
        let mut below = vec![0.0f64; fractions.len()];
        for (k, s) in Strategy::ALL.iter().enumerate() {
            let above: Vec<f64> = below
                .iter()
                .zip(&fractions)
                .map(|(b, f)| b + f[k])
                .collect();
            let mut poly: Vec<(f64, f64)> = above
                .iter()
                .enumerate()
                .map(|(i, &y)| (i as f64, y))
                .collect();
            poly.extend(below.iter().enumerate().rev().map(|(i, &y)| (i as f64, y)));
            let (r, g, b) = s.colour();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    RGBColor(r, g, b).filled(),
                )))
                .map_err(draw_err)?;
            below = above;
        }
    }
    legend_row(&legend_area, legend, LEGEND_FONT)
}

/// One §G.2 image per strategy, captioned with its name and recall on unseen agents (Fig. 3).
pub fn examples_sheet(examples: &[(Strategy, Episode)]) -> Image {
    let tiles: Vec<(String, Image)> = examples
        .iter()
        .map(|(s, ep)| (s.display_with_recall(), trajectory_image(ep)))
        .collect();
    contact_sheet(&tiles, tiles.len().max(1))
}
