//! Learning-curve figure (the paper's Figs. 3, 6, 8): mean episode length over env steps per
//! condition, with a ±1 SD band over agents.

use super::draw::{draw_err, Glyph, InsideLegend, Swatch};
use super::FigureError;
use crate::analysis::curves::SmoothedCurves;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One condition's curves and its legend label.
pub struct Series<'a> {
    pub label: &'a str,
    pub curves: &'a SmoothedCurves,
    /// Drawn dashed (the paper's control curves).
    pub dashed: bool,
}

/// The first grid points the paper does not draw (20,000 steps at a spacing of 200).
pub const SKIP_POINTS: usize = 100;

/// Default size, pixels.
pub const SIZE: (u32, u32) = (900, 560);

/// Draws the series into `path` (`.png` or `.svg`) at `size` with tick labels of `font` pixels.
pub fn render(
    series: &[Series],
    title: &str,
    size: (u32, u32),
    font: u32,
    path: &Path,
) -> Result<(), FigureError> {
    render_file!(path, size, |root| draw(root, series, title, font))
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    series: &[Series],
    title: &str,
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_err)?;
    let x_max = series
        .iter()
        .filter_map(|s| s.curves.grid.last().copied())
        .fold(1.0f64, f64::max);
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", font * 3 / 2))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..x_max, 0.0..205.0)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc("episode length (steps)")
        .x_label_formatter(&|v| super::draw::steps_label(*v))
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .draw()
        .map_err(draw_err)?;
    for (k, s) in series.iter().enumerate() {
        let colour = super::tasks::colour(k);
        let c = s.curves;
        let from = SKIP_POINTS.min(c.grid.len());
        let upper: Vec<(f64, f64)> = (from..c.grid.len())
            .map(|i| (c.grid[i], c.mean[i] + c.std[i]))
            .collect();
        let lower: Vec<(f64, f64)> = (from..c.grid.len())
            .rev()
            .map(|i| (c.grid[i], c.mean[i] - c.std[i]))
            .collect();
        let band: Vec<(f64, f64)> = upper.into_iter().chain(lower).collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                band,
                colour.mix(0.2).filled(),
            )))
            .map_err(draw_err)?;
        let label = format!("{} (n = {})", s.label, c.per_agent.len());
        let points: Vec<(f64, f64)> = (from..c.grid.len())
            .map(|i| (c.grid[i], c.mean[i]))
            .collect();
        let legend = move |at| Glyph::new(Swatch::line(2), colour, at);
        if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(points, 8, 5, colour.stroke_width(2)))
                .map_err(draw_err)?
                .label(label)
                .legend(legend);
        } else {
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(draw_err)?
                .label(label)
                .legend(legend);
        }
    }
    InsideLegend {
        position: SeriesLabelPosition::MiddleRight,
        margin: 10,
        background: 0.85,
        border: BLACK.into(),
    }
    .draw(&mut chart, font)
}
