//! Figures drawn with plotters. Fonts are embedded (DejaVu Sans), so figures render the same on a
//! bare machine without fontconfig or system fonts.

/// Draws into `$path` as PNG or SVG (by extension) with `$draw`, a closure over a drawing area
/// that is instantiated once per backend type.
macro_rules! render_file {
    ($path:expr, $size:expr, $draw:expr) => {{
        use plotters::prelude::{BitMapBackend, IntoDrawingArea, SVGBackend};
        let path: &std::path::Path = $path;
        let format = $crate::report::Format::from_path(path)?;
        $crate::fonts::register();
        let err = |e: String| $crate::report::FigureError::Draw {
            path: path.display().to_string(),
            message: e,
        };
        match format {
            $crate::report::Format::Png => {
                let root = BitMapBackend::new(path, $size).into_drawing_area();
                ($draw)(&root).map_err(err)?;
                root.present().map_err(|e| err(e.to_string()))
            }
            $crate::report::Format::Svg => {
                let root = SVGBackend::new(path, $size).into_drawing_area();
                ($draw)(&root).map_err(err)?;
                root.present().map_err(|e| err(e.to_string()))
            }
        }
    }};
}

pub mod arena;
pub mod curves;
pub mod draw;
pub mod figs;
pub mod figure;
pub mod page;
pub mod strategies;
pub mod tasks;

/// Error producing a figure.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("{path}: unsupported figure format (use a .png or .svg file name)")]
    Format { path: String },
    #[error("{path}: drawing failed: {message}")]
    Draw { path: String, message: String },
    #[error("{input}: {message}")]
    Input { input: String, message: String },
}

impl FigureError {
    /// An input table that could not be read.
    pub fn stage(e: crate::pipeline::stage::StageError) -> FigureError {
        FigureError::Input {
            input: "an input".into(),
            message: e.chain(),
        }
    }
}

/// Output format chosen from a file name's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
}

impl Format {
    pub fn from_path(path: &std::path::Path) -> Result<Format, FigureError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            _ => Err(FigureError::Format {
                path: path.display().to_string(),
            }),
        }
    }
}
