//! Figs. 1A and 2: the arena renders. They read no tables (their key is their code and style).

use crate::maze::{Pose, Variant};
use crate::report::arena::PANEL;
use crate::report::figure::{no_tables, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::FigureError;
use std::path::Path;

/// The agent's pose in both renders: lower left, facing the poster's corner.
const POSE: Pose = Pose {
    x: 90.0,
    y: 110.0,
    theta: 0.6,
};

/// Fig. 1A: the North Poster arena with the agent, its 12 sight lines, the poster and the platform.
/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG01, &FIG02];

pub const FIG01: Figure = Figure {
    id: "fig01",
    title: "Fig. 1A: the North Poster arena",
    version: 1,
    reads: &[],
    size: PANEL,
    summary: no_tables,
    drawing: fig01,
};

fn fig01(fig: &Figure, _: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
    png_and_svg(out, fig.id, |p| {
        crate::report::arena::render(Variant::NorthPoster, POSE, p)
    })?;
    Ok(Drawing::Drawn {
        caption: "The 300 × 300 arena (1 px = 0.5 units) of the North Poster variant: walls in \
                  their colour codes, the poster (yellow) on the north wall, the invisible 20 × 20 \
                  platform outlined, the agent (triangle) and its 12 sight lines over a 1 rad \
                  field of view, each drawn to the wall it hits. Panel B of the paper (the \
                  network diagram) is not a data figure and is not drawn."
            .into(),
        tables: vec![],
    })
}

/// Fig. 2: the seven variants (top: wall colours; bottom: posters).
pub const FIG02: Figure = Figure {
    id: "fig02",
    title: "Fig. 2: the seven maze variants",
    version: 1,
    reads: &[],
    size: (4 * PANEL.0, 2 * PANEL.1),
    summary: no_tables,
    drawing: fig02,
};

fn fig02(fig: &Figure, _: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
    png_and_svg(out, fig.id, |p| {
        crate::report::arena::render_grid(&Variant::ALL, 4, POSE, p)
    })?;
    Ok(Drawing::Drawn {
        caption: "Top: the wall-colour variants (4, 2 asymmetric, 2 symmetric and 1 wall \
                  colour); bottom: one poster on a uniformly coloured arena (north, east, \
                  west). Same agent pose in every panel, so the sight lines show what each \
                  variant lets the agent see."
            .into(),
        tables: vec![],
    })
}
