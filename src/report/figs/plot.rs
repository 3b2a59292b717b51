//! Small drawing helpers shared by the analysis figures (11–16): the paper's task markers, a
//! legend row drawn outside the plotting area, vertical whiskers, a diverging colour scale and
//! env-step tick labels.

use crate::report::tasks::Category;
use crate::report::FigureError;
use crate::table::TableError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Maps a table error of one input's table to a figure error naming both.
pub fn input_err(id: &str, table: &str) -> impl Fn(TableError) -> FigureError {
    let input = format!("{id}: {table}");
    move |e| FigureError::Input {
        input: input.clone(),
        message: e.to_string(),
    }
}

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

/// A tick label with `digits` decimals, without the sign of a negative zero.
pub fn tick(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// The paper's marker of a category at `(x, y)` in backend pixels (■ numerical, × categorical,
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
    let (x, y) = at;
    match category {
        Category::Numerical => area
            .draw(&Rectangle::new(
                [(x - size, y - size), (x + size, y + size)],
                colour.filled(),
            ))
            .map_err(draw_err),
        Category::Categorical => area
            .draw(&Cross::new((x, y), size + 1, colour.stroke_width(3)))
            .map_err(draw_err),
        Category::Reward => area
            .draw(&TriangleMarker::new((x, y), size + 2, colour.filled()))
            .map_err(draw_err),
        Category::Control => area
            .draw(&Circle::new((x, y), size, colour.filled()))
            .map_err(draw_err),
    }
}

/// One legend entry: label, colour, how it is drawn.
pub enum Key {
    /// A category marker.
    Marker(Category),
    /// A line (dashed or not).
    Line(bool),
    /// A hollow circle.
    Hollow,
}

/// Draws legend entries left to right in `area` (a strip above or below a chart), wrapping to a
/// new line when the next entry would not fit.
pub fn legend_row<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, Key)],
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (w, _) = area.dim_in_pixel();
    let style = ("sans-serif", font).into_font().color(&BLACK);
    let (mut x, mut y) = (10i32, (font as i32) / 2 + 6);
    for (label, colour, key) in entries {
        let text_w = area
            .estimate_text_size(label, &style)
            .map_or(label.len() as u32 * font / 2, |s| s.0) as i32;
        let need = 34 + text_w + 18;
        if x + need > w as i32 && x > 10 {
            x = 10;
            y += font as i32 + 10;
        }
        let c = (x + 12, y);
        match key {
            Key::Marker(cat) => marker(area, *cat, c, 5, *colour)?,
            Key::Line(dashed) => {
                if *dashed {
                    for k in 0..3 {
                        area.draw(&PathElement::new(
                            vec![(x + k * 9, y), (x + k * 9 + 5, y)],
                            colour.stroke_width(2),
                        ))
                        .map_err(draw_err)?;
                    }
                } else {
                    area.draw(&PathElement::new(
                        vec![(x, y), (x + 24, y)],
                        colour.stroke_width(2),
                    ))
                    .map_err(draw_err)?;
                }
            }
            Key::Hollow => area
                .draw(&Circle::new(c, 5, colour.stroke_width(2)))
                .map_err(draw_err)?,
        }
        area.draw(&Text::new(
            label.clone(),
            (x + 32, y),
            style.pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(draw_err)?;
        x += need;
    }
    Ok(())
}

/// A vertical whisker from `lo` to `hi` with caps, in backend pixels.
pub fn whisker<DB: DrawingBackend>(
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
    for path in [
        vec![(x, lo), (x, hi)],
        vec![(x - 4, lo), (x + 4, lo)],
        vec![(x - 4, hi), (x + 4, hi)],
    ] {
        area.draw(&PathElement::new(path, s)).map_err(draw_err)?;
    }
    Ok(())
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
    fn step_labels_and_colour_scale_ends() {
        assert_eq!(steps_label(1_601_600.0), "1.6M");
        assert_eq!(steps_label(81_600.0), "82k");
        assert_eq!(steps_label(0.0), "0");
        assert_eq!(tick(-0.0001, 2), "0.00");
        assert_eq!(tick(-0.05, 2), "-0.05");
        assert_eq!(diverging(0.0, 1.0), RGBColor(255, 255, 255));
        assert_eq!(diverging(5.0, 1.0), RGBColor(178, 24, 43));
        assert_eq!(diverging(-1.0, 1.0), RGBColor(33, 102, 172));
    }
}
