//! Figs. 1A and 2: the arena renders. They read no tables (their key is their code and style).

use crate::maze::{Pose, Variant};
use crate::report::figure::{png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::FigureError;
use std::path::Path;

/// The agent's pose in both renders: lower left, facing the poster's corner.
const POSE: Pose = Pose {
    x: 90.0,
    y: 110.0,
    theta: 0.6,
};

/// Fig. 1A: the North Poster arena with the agent, its 12 sight lines, the poster and the platform.
pub struct Fig01;

impl Figure for Fig01 {
    fn id(&self) -> &'static str {
        "fig01"
    }
    fn title(&self) -> &'static str {
        "Fig. 1A: the North Poster arena"
    }
    fn version(&self) -> u32 {
        1
    }
    fn reads(&self) -> &'static [&'static str] {
        &[]
    }
    fn size(&self) -> (u32, u32) {
        crate::report::arena::PANEL
    }
    fn draw(&self, _: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
        png_and_svg(out, self.id(), |p| {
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
}

/// Fig. 2: the seven variants (top: wall colours; bottom: posters).
pub struct Fig02;

impl Figure for Fig02 {
    fn id(&self) -> &'static str {
        "fig02"
    }
    fn title(&self) -> &'static str {
        "Fig. 2: the seven maze variants"
    }
    fn version(&self) -> u32 {
        1
    }
    fn reads(&self) -> &'static [&'static str] {
        &[]
    }
    fn size(&self) -> (u32, u32) {
        let (w, h) = crate::report::arena::PANEL;
        (4 * w, 2 * h)
    }
    fn draw(&self, _: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
        use Variant::*;
        let order = [
            FourWallColours,
            TwoAsymmetricWallColours,
            TwoSymmetricWallColours,
            OneWallColour,
            NorthPoster,
            EastPoster,
            WestPoster,
        ];
        png_and_svg(out, self.id(), |p| {
            crate::report::arena::render_grid(&order, 4, POSE, p)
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
}
