//! The arena figure (the paper's Fig. 1A / Fig. 2): walls in their colours, the poster, the invisible
//! platform outlined, the agent as a triangle and its 12 sight lines.

use super::draw::draw_err;
use super::FigureError;
use crate::maze::arena::{poster_segment, Colour, Side, POSTER_THICKNESS};
use crate::maze::geometry::{GOAL_CORNER, GOAL_SIDE, MAX_LEN, NUM_RAYS};
use crate::maze::{EnvConfig, MazeEnv, Pose, Variant};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Pixels per arena unit.
const SCALE: u32 = 2;
/// Height of the title band, pixels.
const TITLE: u32 = 36;
/// Size of one arena panel, pixels.
pub const PANEL: (u32, u32) = (300 * SCALE, 300 * SCALE + TITLE);

/// Draws `variant` with the agent at `pose` into `path` (`.png` or `.svg`).
pub fn render(variant: Variant, pose: Pose, path: &Path) -> Result<(), FigureError> {
    render_file!(path, PANEL, |root| draw(root, variant, pose))
}

/// Draws the variants side by side, `cols` per row, each with the agent at `pose` (Fig. 2).
pub fn render_grid(
    variants: &[Variant],
    cols: usize,
    pose: Pose,
    path: &Path,
) -> Result<(), FigureError> {
    let rows = variants.len().div_ceil(cols.max(1)).max(1);
    let size = (PANEL.0 * cols as u32, PANEL.1 * rows as u32);
    render_file!(path, size, |root: &DrawingArea<_, Shift>| {
        root.fill(&BLACK).map_err(|e| e.to_string())?;
        for (v, area) in variants.iter().zip(root.split_evenly((rows, cols))) {
            draw(&area, *v, pose)?;
        }
        Ok::<(), String>(())
    })
}

fn rgb(c: Colour) -> RGBColor {
    let (r, g, b) = c.rgb();
    RGBColor(r, g, b)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    variant: Variant,
    pose: Pose,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&BLACK).map_err(draw_err)?;
    let (title, arena) = root.split_vertically(TITLE);
    title
        .titled(
            variant.paper_name(),
            ("sans-serif", 24).into_font().color(&WHITE),
        )
        .map_err(draw_err)?;
    // Arena units → pixels, y pointing up.
    let px = |x: f64, y: f64| {
        (
            (x * f64::from(SCALE)).round() as i32,
            ((300.0 - y) * f64::from(SCALE)).round() as i32,
        )
    };
    let rect = |x0: f64, y0: f64, x1: f64, y1: f64| [px(x0, y1), px(x1, y0)];

    let layout = variant.layout();
    let wall_boxes = [
        (Side::East, rect(299.0, 0.0, 300.0, 300.0)),
        (Side::North, rect(0.0, 299.0, 300.0, 300.0)),
        (Side::West, rect(0.0, 0.0, 1.0, 300.0)),
        (Side::South, rect(0.0, 0.0, 300.0, 1.0)),
    ];
    // Walls are one unit thick; draw them three pixels wide so they stay visible.
    for (side, r) in wall_boxes {
        let colour = rgb(layout.walls.colour_of(side));
        let grow = match side {
            Side::East => [(-4, 0), (0, 0)],
            Side::North => [(0, 0), (0, 4)],
            Side::West => [(0, 0), (4, 0)],
            Side::South => [(0, -4), (0, 0)],
        };
        let r = [
            (r[0].0 + grow[0].0, r[0].1 + grow[0].1),
            (r[1].0 + grow[1].0, r[1].1 + grow[1].1),
        ];
        arena
            .draw(&Rectangle::new(r, colour.filled()))
            .map_err(draw_err)?;
    }
    if let Some(side) = layout.poster {
        let s = poster_segment(side);
        let t = POSTER_THICKNESS;
        // Drawn 3 units deep (2 are real) so it shows in front of the widened wall line.
        let t = t + 1.0;
        let r = match side {
            Side::East => rect(300.0 - t, s.y3, 300.0, s.y4),
            Side::West => rect(0.0, s.y3, t, s.y4),
            Side::North => rect(s.x3, 300.0 - t, s.x4, 300.0),
            Side::South => rect(s.x3, 0.0, s.x4, t),
        };
        arena
            .draw(&Rectangle::new(r, rgb(Colour::Yellow).filled()))
            .map_err(draw_err)?;
    }
    let [gx, gy] = GOAL_CORNER;
    let goal = rect(gx, gy, gx + GOAL_SIDE, gy + GOAL_SIDE);
    arena
        .draw(&Rectangle::new(
            goal,
            rgb(Colour::Invisible).stroke_width(2),
        ))
        .map_err(draw_err)?;

    let mut env = MazeEnv::new(EnvConfig::new(layout), 0);
    env.start_episode(pose);
    let obs = env.observation();
    let offsets = env.config().revision.ray_offsets();
    for (i, offset) in offsets.iter().enumerate().take(NUM_RAYS) {
        let d = obs[NUM_RAYS + i] * MAX_LEN;
        let phi = pose.theta + offset;
        let end = px(pose.x + d * phi.cos(), pose.y + d * phi.sin());
        arena
            .draw(&PathElement::new(
                vec![px(pose.x, pose.y), end],
                WHITE.stroke_width(1),
            ))
            .map_err(draw_err)?;
    }
    let size = 10.0;
    let tip = px(pose.x, pose.y);
    let base = |delta: f64| {
        let a = pose.theta + delta;
        px(pose.x - size * a.cos(), pose.y - size * a.sin())
    };
    arena
        .draw(&Polygon::new(
            vec![tip, base(-0.3), base(0.3)],
            rgb(Colour::Yellow).filled(),
        ))
        .map_err(draw_err)?;
    Ok(())
}
