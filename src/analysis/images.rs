//! Trajectory images exactly as the paper's classifier saw them (§G.2), and contact sheets of many
//! of them for looking and labelling.
//!
//! A 224×224 RGB image of the arena [0,300]² (y up) on black: each pose a filled triangle with its tip
//! at the position and base vertices `p − 10·(cos(θ∓0.3), sin(θ∓0.3))`, coloured (1, q, q) with
//! q = max(0, 1 − 0.1·s), s = how many consecutive steps the position has not changed (white while
//! moving, redder the longer the agent stays put); then the start redrawn green at size 18 and, on
//! success, the end redrawn cyan at size 18. Pixels are filled where their centre lies inside a
//! triangle (matplotlib antialiases the edges; the shapes are the same).

use super::trajectory::Episode;
use crate::maze::geometry::{ARENA_SIZE, GOAL_CORNER, GOAL_FAR_CORNER};

/// Side of a §G.2 image, pixels.
pub const IMAGE_SIZE: usize = 224;

/// An RGB image, rows top to bottom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Image {
    pub fn new(width: usize, height: usize, fill: [u8; 3]) -> Image {
        Image {
            width,
            height,
            rgb: fill.repeat(width * height),
        }
    }

    pub fn pixel(&self, col: usize, row: usize) -> [u8; 3] {
        let i = 3 * (row * self.width + col);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The pixel showing arena point (x, y) of a §G.2 image.
    pub fn arena_pixel(&self, x: f64, y: f64) -> [u8; 3] {
        let s = self.width as f64 / ARENA_SIZE;
        let col = ((x * s) as usize).min(self.width - 1);
        let row = (((ARENA_SIZE - y) * s) as usize).min(self.height - 1);
        self.pixel(col, row)
    }

    /// Fills the triangle `v` (pixel coordinates) where pixel centres fall inside it.
    fn fill_triangle(&mut self, v: [[f64; 2]; 3], colour: [u8; 3]) {
        let lo = |k: usize| v.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        let hi = |k: usize| v.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
        let clamp = |z: f64, n: usize| (z.max(0.0) as usize).min(n);
        let (c0, c1) = (
            clamp(lo(0).floor(), self.width),
            clamp(hi(0).ceil(), self.width),
        );
        let (r0, r1) = (
            clamp(lo(1).floor(), self.height),
            clamp(hi(1).ceil(), self.height),
        );
        let edge = |a: [f64; 2], b: [f64; 2], p: [f64; 2]| {
            (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        };
        for row in r0..r1 {
            for col in c0..c1 {
                let p = [col as f64 + 0.5, row as f64 + 0.5];
                let (e0, e1, e2) = (
                    edge(v[0], v[1], p),
                    edge(v[1], v[2], p),
                    edge(v[2], v[0], p),
                );
                let inside =
                    (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) || (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0);
                if inside {
                    let i = 3 * (row * self.width + col);
                    self.rgb[i..i + 3].copy_from_slice(&colour);
                }
            }
        }
    }

    /// Copies `other` with its top-left corner at (`col`, `row`), clipped.
    fn blit(&mut self, other: &Image, col: usize, row: usize) {
        for r in 0..other.height.min(self.height.saturating_sub(row)) {
            let w = other.width.min(self.width.saturating_sub(col));
            let src = 3 * r * other.width;
            let dst = 3 * ((row + r) * self.width + col);
            self.rgb[dst..dst + 3 * w].copy_from_slice(&other.rgb[src..src + 3 * w]);
        }
    }

    /// PNG bytes.
    pub fn png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Encoding into memory only fails on inconsistent sizes, which `Image` rules out.
        if let Ok(mut w) = enc.write_header() {
            let _ = w.write_image_data(&self.rgb);
        }
        out
    }
}

/// The triangle of a pose, `size` units long, in the pixel coordinates of an `n`-pixel image.
fn triangle(x: f64, y: f64, theta: f64, size: f64, n: usize) -> [[f64; 2]; 3] {
    let s = n as f64 / ARENA_SIZE;
    let px = |ax: f64, ay: f64| [ax * s, (ARENA_SIZE - ay) * s];
    let base = |d: f64| {
        let a = theta + d;
        px(x - size * a.cos(), y - size * a.sin())
    };
    [px(x, y), base(-0.3), base(0.3)]
}

/// The §G.2 image of an episode.
pub fn trajectory_image(ep: &Episode) -> Image {
    let n = IMAGE_SIZE;
    let mut img = Image::new(n, n, [0, 0, 0]);
    let mut still = 0u32;
    for k in 0..ep.x.len() {
        if k > 0 {
            if ep.x[k] == ep.x[k - 1] && ep.y[k] == ep.y[k - 1] {
                still += 1;
            } else {
                still = 0;
            }
        }
        let q = (1.0 - 0.1 * f64::from(still)).max(0.0);
        let g = (q * 255.0).round() as u8;
        img.fill_triangle(
            triangle(ep.x[k], ep.y[k], ep.heading[k], 10.0, n),
            [255, g, g],
        );
    }
    if let (Some(&x), Some(&y), Some(&h)) = (ep.x.first(), ep.y.first(), ep.heading.first()) {
        img.fill_triangle(triangle(x, y, h, 18.0, n), [0, 255, 0]);
    }
    if ep.success {
        if let (Some(&x), Some(&y), Some(&h)) = (ep.x.last(), ep.y.last(), ep.heading.last()) {
            img.fill_triangle(triangle(x, y, h, 18.0, n), [0, 255, 255]);
        }
    }
    img
}

/// Pixels of a caption band under each tile of a contact sheet.
const CAPTION: usize = 18;
/// Gap between tiles, pixels.
const GAP: usize = 6;

/// A grid of images, `columns` wide, each captioned, on a grey background, with the goal outlined in
/// each tile (as the paper's example figures draw it) so a labeller sees where the platform is.
pub fn contact_sheet(tiles: &[(String, Image)], columns: usize) -> Image {
    let columns = columns.max(1);
    let rows = tiles.len().div_ceil(columns).max(1);
    let tw = tiles.first().map_or(IMAGE_SIZE, |(_, i)| i.width);
    let th = tiles.first().map_or(IMAGE_SIZE, |(_, i)| i.height);
    let width = columns * (tw + GAP) + GAP;
    let height = rows * (th + CAPTION + GAP) + GAP;
    let mut sheet = Image::new(width, height, [60, 60, 60]);
    for (k, (_, img)) in tiles.iter().enumerate() {
        let (c, r) = (k % columns, k / columns);
        let (col, row) = (GAP + c * (tw + GAP), GAP + r * (th + CAPTION + GAP));
        let mut tile = img.clone();
        outline_goal(&mut tile);
        sheet.blit(&tile, col, row);
    }
    draw_captions(&mut sheet, tiles, columns, (tw, th));
    sheet
}

/// Outlines the goal square [240,260]×[60,80] in grey.
fn outline_goal(img: &mut Image) {
    let s = img.width as f64 / ARENA_SIZE;
    let ([x0, y0], [x1, y1]) = (GOAL_CORNER, GOAL_FAR_CORNER);
    let (c0, c1) = ((x0 * s) as usize, (x1 * s) as usize);
    let (r0, r1) = (
        ((ARENA_SIZE - y1) * s) as usize,
        ((ARENA_SIZE - y0) * s) as usize,
    );
    let grey = [110, 110, 110];
    for c in c0..=c1.min(img.width - 1) {
        for r in [r0, r1.min(img.height - 1)] {
            let i = 3 * (r * img.width + c);
            if img.rgb[i..i + 3] == [0, 0, 0] {
                img.rgb[i..i + 3].copy_from_slice(&grey);
            }
        }
    }
    for r in r0..=r1.min(img.height - 1) {
        for c in [c0, c1.min(img.width - 1)] {
            let i = 3 * (r * img.width + c);
            if img.rgb[i..i + 3] == [0, 0, 0] {
                img.rgb[i..i + 3].copy_from_slice(&grey);
            }
        }
    }
}

fn draw_captions(
    sheet: &mut Image,
    tiles: &[(String, Image)],
    columns: usize,
    tile: (usize, usize),
) {
    use plotters::prelude::*;
    crate::fonts::register();
    let (w, h) = (sheet.width as u32, sheet.height as u32);
    let root = BitMapBackend::with_buffer(&mut sheet.rgb, (w, h)).into_drawing_area();
    let style = ("sans-serif", 14).into_font().color(&WHITE);
    for (k, (caption, _)) in tiles.iter().enumerate() {
        let (c, r) = (k % columns, k / columns);
        let x = GAP + c * (tile.0 + GAP);
        let y = GAP + r * (tile.1 + CAPTION + GAP) + tile.1 + 2;
        // Text is a convenience for the labeller; a font failure leaves the tile uncaptioned.
        let _ = root.draw_text(caption, &style, (x as i32, y as i32));
    }
    let _ = root.present();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(x: Vec<f64>, y: Vec<f64>, heading: Vec<f64>, success: bool) -> Episode {
        let n = x.len();
        Episode {
            episode: 0,
            x,
            y,
            heading,
            action: vec![None; n],
            success,
        }
    }

    #[test]
    fn poses_are_triangles_pointing_along_the_heading_with_the_section_g2_colours() {
        // Start at (50, 150) facing east, move to (150, 150), stay there 4 steps, end at (250, 150).
        let ep = episode(
            vec![50.0, 150.0, 150.0, 150.0, 150.0, 150.0, 250.0],
            vec![150.0; 7],
            vec![0.0; 7],
            true,
        );
        let img = trajectory_image(&ep);
        assert_eq!(
            (img.width, img.height, img.rgb.len()),
            (224, 224, 224 * 224 * 3)
        );
        // Green start (size 18 reaches 18 units behind the tip), cyan end.
        assert_eq!(img.arena_pixel(40.0, 150.0), [0, 255, 0]);
        assert_eq!(img.arena_pixel(240.0, 150.0), [0, 255, 255]);
        // The middle pose was drawn 5 times, last after 4 stationary steps: q = 0.6 → (255, 153, 153).
        assert_eq!(img.arena_pixel(145.0, 150.0), [255, 153, 153]);
        // The triangle lies behind its tip: nothing ahead of the position, nothing far off-axis.
        assert_eq!(img.arena_pixel(156.0, 150.0), [0, 0, 0]);
        assert_eq!(img.arena_pixel(145.0, 160.0), [0, 0, 0]);
        // Background black; a failed episode gets no cyan end.
        assert_eq!(img.arena_pixel(150.0, 30.0), [0, 0, 0]);
        let failed = trajectory_image(&episode(
            ep.x.clone(),
            ep.y.clone(),
            ep.heading.clone(),
            false,
        ));
        assert_eq!(failed.arena_pixel(244.0, 150.0), [255, 255, 255]);
    }

    #[test]
    fn headings_rotate_the_triangle_and_y_points_up() {
        // Facing north at (150, 100): the body lies south of the tip, i.e. lower in the image.
        let img = trajectory_image(&episode(
            vec![150.0],
            vec![100.0],
            vec![std::f64::consts::FRAC_PI_2],
            false,
        ));
        assert_eq!(img.arena_pixel(150.0, 90.0), [0, 255, 0]);
        assert_eq!(img.arena_pixel(150.0, 110.0), [0, 0, 0]);
        assert_eq!(img.arena_pixel(140.0, 100.0), [0, 0, 0]);
    }

    #[test]
    fn contact_sheets_tile_images_and_encode_as_png() {
        let img = trajectory_image(&episode(vec![100.0], vec![100.0], vec![0.0], false));
        let tiles: Vec<(String, Image)> =
            (0..5).map(|k| (format!("ep {k}"), img.clone())).collect();
        let sheet = contact_sheet(&tiles, 3);
        assert_eq!(sheet.width, 3 * (224 + GAP) + GAP);
        assert_eq!(sheet.height, 2 * (224 + CAPTION + GAP) + GAP);
        // The fifth tile (row 1, column 1) holds the image.
        let (col, row) = (GAP + 224 + GAP, GAP + 224 + CAPTION + GAP);
        assert_eq!(sheet.pixel(col + 70, row + 149), img.pixel(70, 149));
        let png = sheet.png();
        assert_eq!(&png[1..4], b"PNG");
        let decoder = png::Decoder::new(std::io::Cursor::new(png));
        let reader = decoder.read_info().unwrap();
        assert_eq!(reader.info().width as usize, sheet.width);
    }
}
