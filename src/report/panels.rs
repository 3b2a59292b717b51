//! Drawing blocks shared by the multi-panel figures (Figs. 7, 8, 15): a panel of mean ± SD curves
//! over a shared x grid, and a panel of box plots (matplotlib's convention: box = quartiles by
//! linear interpolation, whiskers to the furthest value within 1.5 IQR of the box, outliers not
//! drawn) with a significance mark above each box.

use plotters::coord::Shift;
use plotters::prelude::*;

/// One curve of a line panel: mean with a ±`sd` band over the points of `x`.
pub struct Curve<'a> {
    pub label: String,
    pub colour: RGBColor,
    pub dashed: bool,
    pub x: &'a [f64],
    pub mean: &'a [f64],
    pub sd: &'a [f64],
}

/// Axes of a line panel.
pub struct LineAxes<'a> {
    pub title: &'a str,
    pub y_desc: &'a str,
    pub y_range: (f64, f64),
    /// Where the legend sits (inside the plotting area).
    pub legend: SeriesLabelPosition,
}

fn err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

/// Tick label of a value axis spanning `span`: no decimals past 20, else one or two.
pub fn value_label(span: f64) -> impl Fn(&f64) -> String {
    let digits = if span >= 20.0 {
        0
    } else if span >= 2.0 {
        1
    } else {
        2
    };
    move |v| format!("{v:.digits$}")
}

/// Draws curves over env steps into `area` (x from 0 to the longest curve's end).
pub fn line_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    axes: &LineAxes,
    curves: &[Curve],
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let x_max = curves
        .iter()
        .filter_map(|c| c.x.last().copied())
        .fold(1.0f64, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(axes.title, ("sans-serif", font * 6 / 5))
        .margin(10)
        .margin_right(20)
        .x_label_area_size(font * 3)
        .y_label_area_size(font * 4)
        .build_cartesian_2d(0.0..x_max, axes.y_range.0..axes.y_range.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc(axes.y_desc)
        .x_labels(7)
        .x_label_formatter(&|v| crate::report::figs::plot::steps_label(*v))
        .y_label_formatter(&value_label(axes.y_range.1 - axes.y_range.0))
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    for c in curves {
        let n = c.x.len().min(c.mean.len()).min(c.sd.len());
        let band: Vec<(f64, f64)> = (0..n)
            .map(|i| (c.x[i], c.mean[i] + c.sd[i]))
            .chain((0..n).rev().map(|i| (c.x[i], c.mean[i] - c.sd[i])))
            .filter(|p| p.1.is_finite())
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                band,
                c.colour.mix(0.18).filled(),
            )))
            .map_err(err)?;
        let points: Vec<(f64, f64)> = (0..n).map(|i| (c.x[i], c.mean[i])).collect();
        let colour = c.colour;
        let dashed = c.dashed;
        let legend = move |(x, y): (i32, i32)| {
            let style = colour.stroke_width(2);
            let gap = if dashed { (7, 11) } else { (9, 9) };
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (gap.0, 0)], style)
                + PathElement::new(vec![(gap.1, 0), (18, 0)], style)
        };
        let drawn = if c.dashed {
            chart.draw_series(DashedLineSeries::new(points, 8, 5, colour.stroke_width(2)))
        } else {
            chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))
        };
        drawn.map_err(err)?.label(c.label.clone()).legend(legend);
    }
    chart
        .configure_series_labels()
        .position(axes.legend.clone())
        .margin(8)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(("sans-serif", font))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// One box of a box panel.
pub struct BoxItem {
    /// Tick label under the box.
    pub label: String,
    pub values: Vec<f64>,
    pub colour: RGBColor,
    /// Drawn hatched (the paper's control boxes).
    pub hatched: bool,
    /// Text drawn above the box (significance stars) and its colour.
    pub mark: Option<(String, RGBColor)>,
}

/// NumPy's `percentile(v, q)` with the default linear method (`v` sorted, non-empty).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let pos = q / 100.0 * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// `(whisker low, q1, median, q3, whisker high)` as matplotlib's `boxplot` (whis = 1.5).
pub fn box_stats(values: &[f64]) -> Option<[f64; 5]> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let (q1, med, q3) = (
        percentile(&v, 25.0),
        percentile(&v, 50.0),
        percentile(&v, 75.0),
    );
    let iqr = q3 - q1;
    let lo = v
        .iter()
        .copied()
        .find(|x| *x >= q1 - 1.5 * iqr)
        .unwrap_or(q1);
    let hi = v
        .iter()
        .rev()
        .copied()
        .find(|x| *x <= q3 + 1.5 * iqr)
        .unwrap_or(q3);
    Some([lo, q1, med, q3, hi])
}

/// Draws one box per item side by side into `area`, y over `y_range`.
pub fn box_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    y_range: (f64, f64),
    items: &[BoxItem],
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let n = items.len().max(1);
    let labels: Vec<String> = items.iter().map(|b| b.label.clone()).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", font * 6 / 5))
        .margin(10)
        .x_label_area_size(font * 2)
        .y_label_area_size(font * 4)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, y_range.0..y_range.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|v| {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 {
                labels.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc(y_desc)
        .y_label_formatter(&value_label(y_range.1 - y_range.0))
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    if items.iter().all(|b| b.values.is_empty()) {
        // Runs shorter than the phase (a quickstart's 1M steps has no "late" point at 2.9e6).
        let (px, py) =
            chart.backend_coord(&((n as f64 - 1.0) / 2.0, (y_range.0 + y_range.1) / 2.0));
        let style = ("sans-serif", font).into_font().color(&BLACK.mix(0.6)).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ),
        );
        let (ox, oy) = area.get_base_pixel();
        area.draw_text("no agent trained this long", &style, (px - ox, py - oy))
            .map_err(err)?;
    }
    let half = 0.3;
    for (k, b) in items.iter().enumerate() {
        let Some([lo, q1, med, q3, hi]) = box_stats(&b.values) else {
            continue;
        };
        let x = k as f64;
        let line = BLACK.stroke_width(1);
        chart
            .draw_series([
                Rectangle::new(
                    [(x - half, q1), (x + half, q3)],
                    b.colour.mix(0.55).filled(),
                ),
                Rectangle::new([(x - half, q1), (x + half, q3)], line),
            ])
            .map_err(err)?;
        if b.hatched {
            let (x0, y0) = chart.backend_coord(&(x - half, q3));
            let (x1, y1) = chart.backend_coord(&(x + half, q1));
            hatch(area, (x0, y0), (x1, y1))?;
        }
        chart
            .draw_series([
                PathElement::new(
                    vec![(x - half, med), (x + half, med)],
                    BLACK.stroke_width(2),
                ),
                PathElement::new(vec![(x, q3), (x, hi)], line),
                PathElement::new(vec![(x, q1), (x, lo)], line),
                PathElement::new(vec![(x - half / 2.0, hi), (x + half / 2.0, hi)], line),
                PathElement::new(vec![(x - half / 2.0, lo), (x + half / 2.0, lo)], line),
            ])
            .map_err(err)?;
        if let Some((text, colour)) = &b.mark {
            let (px, py) = chart.backend_coord(&(x, hi));
            let style = ("sans-serif", font * 6 / 5).into_font().color(colour).pos(
                plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Bottom,
                ),
            );
            let (ox, oy) = area.get_base_pixel();
            area.draw_text(text, &style, (px - ox, py - oy - 4))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// Diagonal hatching inside the pixel rectangle from `(x0, y0)` (top left) to `(x1, y1)`.
fn hatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x0, y0): (i32, i32),
    (x1, y1): (i32, i32),
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (ox, oy) = area.get_base_pixel();
    let (w, h) = (x1 - x0, y1 - y0);
    let style = BLACK.mix(0.6).stroke_width(1);
    let mut c = -h;
    while c < w {
        // The line (x0 + c + t, y1 − t), t ∈ [0, h], clipped to x0 ≤ x ≤ x1.
        let (t0, t1) = ((-c).max(0), h.min(w - c));
        if t0 < t1 {
            area.draw(&PathElement::new(
                vec![
                    (x0 + c + t0 - ox, y1 - t0 - oy),
                    (x0 + c + t1 - ox, y1 - t1 - oy),
                ],
                style,
            ))
            .map_err(err)?;
        }
        c += 7;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_stats_follow_numpy_percentiles_and_matplotlib_whiskers() {
        // numpy.percentile([1, 2, 3, 4, 100], [25, 50, 75]) = [2, 3, 4]; IQR 2 → whiskers 1 and 4
        // (100 is an outlier, not drawn).
        assert_eq!(
            box_stats(&[100.0, 3.0, 1.0, 4.0, 2.0]),
            Some([1.0, 2.0, 3.0, 4.0, 4.0])
        );
        // numpy.percentile([10, 20, 30, 40], 25) = 17.5.
        assert_eq!(percentile(&[10.0, 20.0, 30.0, 40.0], 25.0), 17.5);
        assert_eq!(box_stats(&[f64::NAN]), None);
    }
}
