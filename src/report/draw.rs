//! The report's one drawing module: error mapping, tick labels, legend swatches (one glyph type for
//! legends inside a chart and legend rows outside it), whiskers, the line panel of mean ± SD curves
//! and the box panel (matplotlib's convention: box = quartiles by linear interpolation, whiskers to
//! the furthest value within 1.5 IQR of the box, outliers not drawn), markers and a diverging
//! colour scale. Where figures draw differently (a tick label that keeps "-0", a legend's place and
//! frame), the difference is an explicit argument, so each figure's pixels stay what its version
//! pins (tests/figure_guard.rs).

use crate::analysis::stats::box_stats;
use crate::report::tasks::Category;
use plotters::coord::Shift;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{BackendCoord, DrawingErrorKind};
use std::ops::{Add, Sub};

/// Plotters' drawing errors as text.
pub fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

/// `1.6M`, `242k`, `0`: env steps for tick labels.
pub fn steps_label(steps: f64) -> String {
    if steps.abs() >= 1e6 {
        format!("{:.1}M", steps / 1e6)
    } else if steps.abs() >= 1e3 {
        format!("{:.0}k", steps / 1e3)
    } else {
        format!("{steps:.0}")
    }
}

/// How a tick label writes a value that rounds to zero from below.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Zero {
    /// `-0.00`, as Rust formats it (the line and box panels of Figs. 7, 8 and 15).
    Signed,
    /// `0.00` (the analysis figures 11–16).
    Unsigned,
}

/// A tick label with `digits` decimals.
pub fn tick(v: f64, digits: usize, zero: Zero) -> String {
    let s = format!("{v:.digits$}");
    if zero == Zero::Unsigned
        && s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Decimals of the tick labels of a value axis spanning `span`: none past 20, else one or two.
pub fn span_digits(span: f64) -> usize {
    if span >= 20.0 {
        0
    } else if span >= 2.0 {
        1
    } else {
        2
    }
}

/// How a legend entry (or a marker on a chart) is drawn, relative to its anchor point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Swatch {
    /// The paper's marker of a category (■ numerical, × categorical, ▲ reward, ● control) of
    /// half-size `size`, centred `dx` pixels right of the anchor.
    Marker {
        category: Category,
        size: i32,
        dx: i32,
    },
    /// A horizontal line `length` pixels long from the anchor, `width` thick; with `dash`
    /// `(on, period)` drawn as `on`-pixel dashes every `period` pixels.
    Line {
        length: i32,
        width: u32,
        dash: Option<(i32, i32)>,
    },
    /// A circle of radius `r` centred `dx` pixels right of the anchor, filled or outlined (2 px).
    Circle { dx: i32, r: i32, filled: bool },
    /// A filled square of half-side `half` centred `dx` pixels right of the anchor: the colour of
    /// a filled area (Fig. 5's stacked strategies).
    Box { dx: i32, half: i32 },
}

impl Swatch {
    /// The marker of `category` centred on the anchor.
    pub fn marker(category: Category, size: i32) -> Swatch {
        Swatch::Marker {
            category,
            size,
            dx: 0,
        }
    }

    /// A solid line of `width` over the 18 pixels plotters leaves for a series legend's swatch.
    pub fn line(width: u32) -> Swatch {
        Swatch::Line {
            length: 18,
            width,
            dash: None,
        }
    }
}

/// A [`Swatch`] in one colour at one point: a plotters element, so the same glyph serves series
/// legends (`.legend(|at| Glyph::new(swatch, colour, at))`), legend rows and chart markers.
pub struct Glyph {
    swatch: Swatch,
    colour: RGBColor,
    at: BackendCoord,
}

impl Glyph {
    pub fn new(swatch: Swatch, colour: RGBColor, at: BackendCoord) -> Glyph {
        Glyph { swatch, colour, at }
    }
}

impl<'a> PointCollection<'a, BackendCoord> for &'a Glyph {
    type Point = &'a BackendCoord;
    type IntoIter = std::iter::Once<&'a BackendCoord>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<DB: DrawingBackend> Drawable<DB> for Glyph {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut pos: I,
        backend: &mut DB,
        parent: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = pos.next() else {
            return Ok(());
        };
        let colour = self.colour;
        match self.swatch {
            Swatch::Marker { category, size, dx } => {
                let (x, y) = (x + dx, y);
                match category {
                    Category::Numerical => {
                        let corners = [(x - size, y - size), (x + size, y + size)];
                        Rectangle::new(corners, colour.filled()).draw(
                            corners.into_iter(),
                            backend,
                            parent,
                        )
                    }
                    Category::Categorical => Cross::new((x, y), size + 1, colour.stroke_width(3))
                        .draw(std::iter::once((x, y)), backend, parent),
                    Category::Reward => TriangleMarker::new((x, y), size + 2, colour.filled())
                        .draw(std::iter::once((x, y)), backend, parent),
                    Category::Control => Circle::new((x, y), size, colour.filled()).draw(
                        std::iter::once((x, y)),
                        backend,
                        parent,
                    ),
                }
            }
            Swatch::Line {
                length,
                width,
                dash,
            } => {
                let (on, period) = dash.unwrap_or((length, length));
                let mut from = 0;
                while from < length {
                    let path = vec![(x + from, y), (x + (from + on).min(length), y)];
                    PathElement::new(path.clone(), colour.stroke_width(width)).draw(
                        path.into_iter(),
                        backend,
                        parent,
                    )?;
                    from += period;
                }
                Ok(())
            }
            Swatch::Circle { dx, r, filled } => {
                let style = if filled {
                    colour.filled()
                } else {
                    colour.stroke_width(2)
                };
                Circle::new((x + dx, y), r, style).draw(
                    std::iter::once((x + dx, y)),
                    backend,
                    parent,
                )
            }
            Swatch::Box { dx, half } => {
                let corners = [(x + dx - half, y - half), (x + dx + half, y + half)];
                Rectangle::new(corners, colour.filled()).draw(corners.into_iter(), backend, parent)
            }
        }
    }
}

/// A legend inside a chart's plotting area (plotters' series labels): where it sits and its frame.
pub struct InsideLegend {
    pub position: SeriesLabelPosition,
    /// Pixels between the legend and the plotting area's edge.
    pub margin: u32,
    /// Opacity of its white background.
    pub background: f64,
    pub border: ShapeStyle,
}

impl InsideLegend {
    /// The line and box panels' legend (Figs. 7, 8, 15): at `position`, a light grey frame.
    pub fn panel(position: SeriesLabelPosition) -> InsideLegend {
        InsideLegend {
            position,
            margin: 8,
            background: 0.85,
            border: BLACK.mix(0.5).into(),
        }
    }

    /// Draws the legend of the series labelled on `chart`.
    pub fn draw<'a, DB, CT>(
        &self,
        chart: &mut ChartContext<'a, DB, CT>,
        font: u32,
    ) -> Result<(), String>
    where
        DB: DrawingBackend + 'a,
        DB::ErrorType: 'static,
        CT: CoordTranslate,
    {
        chart
            .configure_series_labels()
            .position(self.position.clone())
            .margin(self.margin)
            .background_style(WHITE.mix(self.background))
            .border_style(self.border)
            .label_font(("sans-serif", font))
            .draw()
            .map_err(draw_err)
    }
}

/// Draws legend entries left to right in `area` (a strip above or below a chart), wrapping to a
/// new line when the next entry would not fit. Each swatch is anchored at the entry's left end.
pub fn legend_row<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, Swatch)],
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (w, _) = area.dim_in_pixel();
    let style = ("sans-serif", font).into_font().color(&BLACK);
    for ((label, colour, swatch), (x, y)) in entries.iter().zip(legend_row_layout(w, entries, font))
    {
        area.draw(&Glyph::new(*swatch, *colour, (x, y)))
            .map_err(draw_err)?;
        area.draw(&Text::new(
            label.clone(),
            (x + 32, y),
            style.pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}

/// Where [`legend_row`] anchors each entry in a strip `width` pixels wide: left to right, a new
/// line of `font` + 10 pixels when the next entry would not fit. Labels are measured with the
/// font's own layout, which is what every backend's text estimate is.
fn legend_row_layout(
    width: u32,
    entries: &[(String, RGBColor, Swatch)],
    font: u32,
) -> Vec<(i32, i32)> {
    let face = ("sans-serif", font).into_font();
    let (mut x, mut y) = (10i32, (font as i32) / 2 + 6);
    let mut at = Vec::with_capacity(entries.len());
    for (label, _, _) in entries {
        let text_w = face
            .layout_box(label)
            .map_or(label.len() as u32 * font / 2, |((x0, _), (x1, _))| {
                (x1 - x0) as u32
            }) as i32;
        let need = 34 + text_w + 18;
        if x + need > width as i32 && x > 10 {
            x = 10;
            y += font as i32 + 10;
        }
        at.push((x, y));
        x += need;
    }
    at
}

/// The height of a strip `width` pixels wide that holds [`legend_row`]'s `entries`: 5 pixels
/// more than its lines of `font` + 10 (so a figure sizes its legend before drawing it).
pub fn legend_row_height(width: u32, entries: &[(String, RGBColor, Swatch)], font: u32) -> u32 {
    let lines = legend_row_layout(width, entries, font)
        .iter()
        .map(|a| a.1)
        .collect::<std::collections::BTreeSet<_>>()
        .len()
        .max(1) as u32;
    lines * (font + 10) + 5
}

/// A legend row's swatches: a category marker, a line (dashed or not), a hollow circle.
pub mod row {
    use super::{Category, Swatch};

    pub fn marker(category: Category) -> Swatch {
        Swatch::Marker {
            category,
            size: 5,
            dx: 12,
        }
    }

    pub fn line(dashed: bool) -> Swatch {
        if dashed {
            Swatch::Line {
                length: 23,
                width: 2,
                dash: Some((5, 9)),
            }
        } else {
            Swatch::Line {
                length: 24,
                width: 2,
                dash: None,
            }
        }
    }

    pub const HOLLOW: Swatch = Swatch::Circle {
        dx: 12,
        r: 5,
        filled: false,
    };

    /// A 16-pixel filled square: the colour of a filled area.
    pub const BOX: Swatch = Swatch::Box { dx: 12, half: 8 };
}

/// The two strokes of a whisker at `x` from `from` to `to`: the stem, and a cap of half-width
/// `cap` across `to`. In any coordinates (a chart's values or pixels).
pub fn whisker<T: Copy + Add<Output = T> + Sub<Output = T>>(
    x: T,
    from: T,
    to: T,
    cap: T,
) -> [Vec<(T, T)>; 2] {
    [vec![(x, from), (x, to)], vec![(x - cap, to), (x + cap, to)]]
}

/// An error bar from `lo` to `hi` at `x` with 4-pixel caps at both ends, in backend pixels.
pub fn error_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x: i32,
    lo: i32,
    hi: i32,
    colour: RGBColor,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let s = colour.stroke_width(2);
    let [stem, top] = whisker(x, lo, hi, 4);
    let [_, bottom] = whisker(x, hi, lo, 4);
    for path in [stem, bottom, top] {
        area.draw(&PathElement::new(path, s)).map_err(draw_err)?;
    }
    Ok(())
}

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
    let digits = span_digits(axes.y_range.1 - axes.y_range.0);
    let mut chart = ChartBuilder::on(area)
        .caption(axes.title, ("sans-serif", font * 6 / 5))
        .margin(10)
        .margin_right(20)
        .x_label_area_size(font * 3)
        .y_label_area_size(font * 4)
        .build_cartesian_2d(0.0..x_max, axes.y_range.0..axes.y_range.1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc(axes.y_desc)
        .x_labels(7)
        .x_label_formatter(&|v| steps_label(*v))
        .y_label_formatter(&|v| tick(*v, digits, Zero::Signed))
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(draw_err)?;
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
            .map_err(draw_err)?;
        let points: Vec<(f64, f64)> = (0..n).map(|i| (c.x[i], c.mean[i])).collect();
        let colour = c.colour;
        let swatch = Swatch::Line {
            length: 18,
            width: 2,
            dash: Some(if c.dashed { (7, 11) } else { (9, 9) }),
        };
        let legend = move |at| Glyph::new(swatch, colour, at);
        let drawn = if c.dashed {
            chart.draw_series(DashedLineSeries::new(points, 8, 5, colour.stroke_width(2)))
        } else {
            chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))
        };
        drawn
            .map_err(draw_err)?
            .label(c.label.clone())
            .legend(legend);
    }
    InsideLegend::panel(axes.legend.clone()).draw(&mut chart, font)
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
    let digits = span_digits(y_range.1 - y_range.0);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", font * 6 / 5))
        .margin(10)
        .x_label_area_size(font * 2)
        .y_label_area_size(font * 4)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, y_range.0..y_range.1)
        .map_err(draw_err)?;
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
        .y_label_formatter(&|v| tick(*v, digits, Zero::Signed))
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(draw_err)?;
    if items.iter().all(|b| b.values.is_empty()) {
        // Runs shorter than the phase (a quickstart's 1M steps has no "late" point at 2.9e6).
        let (px, py) =
            chart.backend_coord(&((n as f64 - 1.0) / 2.0, (y_range.0 + y_range.1) / 2.0));
        let style = ("sans-serif", font)
            .into_font()
            .color(&BLACK.mix(0.6))
            .pos(Pos::new(HPos::Center, VPos::Center));
        let (ox, oy) = area.get_base_pixel();
        area.draw_text("no agent trained this long", &style, (px - ox, py - oy))
            .map_err(draw_err)?;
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
            .map_err(draw_err)?;
        if b.hatched {
            let (x0, y0) = chart.backend_coord(&(x - half, q3));
            let (x1, y1) = chart.backend_coord(&(x + half, q1));
            hatch(area, (x0, y0), (x1, y1))?;
        }
        let [upper, upper_cap] = whisker(x, q3, hi, half / 2.0);
        let [lower, lower_cap] = whisker(x, q1, lo, half / 2.0);
        chart
            .draw_series([
                PathElement::new(
                    vec![(x - half, med), (x + half, med)],
                    BLACK.stroke_width(2),
                ),
                PathElement::new(upper, line),
                PathElement::new(lower, line),
                PathElement::new(upper_cap, line),
                PathElement::new(lower_cap, line),
            ])
            .map_err(draw_err)?;
        if let Some((text, colour)) = &b.mark {
            let (px, py) = chart.backend_coord(&(x, hi));
            let style = ("sans-serif", font * 6 / 5)
                .into_font()
                .color(colour)
                .pos(Pos::new(HPos::Center, VPos::Bottom));
            let (ox, oy) = area.get_base_pixel();
            area.draw_text(text, &style, (px - ox, py - oy - 4))
                .map_err(draw_err)?;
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
            .map_err(draw_err)?;
        }
        c += 7;
    }
    Ok(())
}

/// The paper's marker of a category at `at` in backend pixels (■ numerical, × categorical,
/// ▲ reward, ● control).
pub fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    category: Category,
    at: (i32, i32),
    size: i32,
    colour: RGBColor,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    area.draw(&Glyph::new(Swatch::marker(category, size), colour, at))
        .map_err(draw_err)
}

/// Blue (−1) – white (0) – red (+1) colour of `v / scale`.
pub fn diverging(v: f64, scale: f64) -> RGBColor {
    let t = if scale > 0.0 {
        (v / scale).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let (blue, red) = ((33.0, 102.0, 172.0), (178.0, 24.0, 43.0));
    let end = if t < 0.0 { blue } else { red };
    let a = t.abs();
    let mix = |c: f64| (255.0 * (1.0 - a) + c * a).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}

/// A horizontal colour bar from −scale to +scale in `area` with its three tick labels.
pub fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scale: f64,
    label: &str,
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (w, _) = area.dim_in_pixel();
    let (x0, x1, y0, y1) = ((w as i32) / 4, (w as i32) * 3 / 4, 6, 6 + font as i32);
    let steps = 100;
    for k in 0..steps {
        let xa = x0 + (x1 - x0) * k / steps;
        let xb = x0 + (x1 - x0) * (k + 1) / steps;
        let v = -scale + 2.0 * scale * (f64::from(k) + 0.5) / f64::from(steps);
        area.draw(&Rectangle::new(
            [(xa, y0), (xb, y1)],
            diverging(v, scale).filled(),
        ))
        .map_err(draw_err)?;
    }
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))
        .map_err(draw_err)?;
    let style = ("sans-serif", font).into_font().color(&BLACK);
    for (x, text) in [
        (x0, format!("{:.2}", -scale)),
        ((x0 + x1) / 2, "0".to_string()),
        (x1, format!("{scale:.2}")),
    ] {
        area.draw(&Text::new(
            text,
            (x, y1 + 4),
            style.pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(draw_err)?;
    }
    area.draw(&Text::new(
        label.to_string(),
        (x1 + 16, (y0 + y1) / 2),
        style.pos(Pos::new(HPos::Left, VPos::Center)),
    ))
    .map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_and_value_tick_labels() {
        assert_eq!(steps_label(1_601_600.0), "1.6M");
        assert_eq!(steps_label(81_600.0), "82k");
        assert_eq!(steps_label(0.0), "0");
        assert_eq!(tick(-0.0001, 2, Zero::Unsigned), "0.00");
        assert_eq!(tick(-0.0001, 2, Zero::Signed), "-0.00");
        assert_eq!(tick(-0.05, 2, Zero::Unsigned), "-0.05");
        assert_eq!(tick(-0.4, 0, Zero::Unsigned), "0");
        assert_eq!(tick(12.25, 1, Zero::Signed), "12.2");
        assert_eq!(
            [25.0, 20.0, 19.9, 2.0, 1.9].map(span_digits),
            [0, 0, 1, 1, 2]
        );
    }

    #[test]
    fn colour_scale_ends() {
        assert_eq!(diverging(0.0, 1.0), RGBColor(255, 255, 255));
        assert_eq!(diverging(5.0, 1.0), RGBColor(178, 24, 43));
        assert_eq!(diverging(-1.0, 1.0), RGBColor(33, 102, 172));
        assert_eq!(diverging(0.7, 0.0), RGBColor(255, 255, 255));
    }

    #[test]
    fn whisker_strokes_run_from_the_box_to_a_centred_cap() {
        assert_eq!(
            whisker(2.0, 1.0, 3.0, 0.5),
            [vec![(2.0, 1.0), (2.0, 3.0)], vec![(1.5, 3.0), (2.5, 3.0)]]
        );
        assert_eq!(
            whisker(10, 40, 20, 4),
            [vec![(10, 40), (10, 20)], vec![(6, 20), (14, 20)]]
        );
    }

    /// The pixels a glyph covers on a white 40 × 20 canvas.
    fn inked(swatch: Swatch) -> Vec<(u32, u32)> {
        let (w, h) = (40u32, 20u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.draw(&Glyph::new(swatch, BLACK, (4, 10))).unwrap();
            root.present().unwrap();
        }
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| buf[((y * w + x) * 3) as usize] < 128)
            .collect()
    }

    #[test]
    fn line_swatches_ink_their_dashes_and_markers_sit_right_of_the_anchor() {
        let columns = |swatch| -> std::collections::BTreeSet<u32> {
            inked(swatch).iter().map(|p| p.0).collect()
        };
        // Dashes of 5 pixels every 9 from x = 4 (plotters inks a segment's first 5 columns).
        assert_eq!(
            columns(row::line(true)),
            (4..9).chain(13..18).chain(22..27).collect()
        );
        assert_eq!(columns(row::line(false)), (4..28).collect());
        // A line panel's solid swatch is two abutting halves: one unbroken 18-pixel line.
        let halves = Swatch::Line {
            length: 18,
            width: 2,
            dash: Some((9, 9)),
        };
        assert_eq!(columns(halves), columns(Swatch::line(2)));
        // A legend row's marker is centred 12 pixels right of the anchor (x = 4 + 12).
        let square = columns(row::marker(Category::Numerical));
        let (lo, hi) = (*square.first().unwrap(), *square.last().unwrap());
        assert!(hi - lo >= 9 && (lo + hi).abs_diff(32) <= 1, "{square:?}");
    }
}
