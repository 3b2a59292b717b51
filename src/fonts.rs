//! The fonts every picture draws its text with: DejaVu Sans, embedded, so that figures and label
//! sheets render the same on a bare machine without fontconfig or system fonts.

use plotters::style::FontStyle;
use std::sync::Once;

static FONTS: Once = Once::new();

/// Registers the embedded fonts under the family names the figures use (`sans-serif`).
pub fn register() {
    FONTS.call_once(|| {
        for (style, bytes) in [
            (FontStyle::Normal, dejavu::sans::regular()),
            (FontStyle::Bold, dejavu::sans::bold()),
            (FontStyle::Italic, dejavu::sans::oblique()),
            (FontStyle::Oblique, dejavu::sans::oblique()),
        ] {
            // The bytes are a valid TrueType font shipped by the `dejavu` crate; a failure here would
            // only drop text from figures, so it is not worth aborting for.
            let _ = plotters::style::register_font("sans-serif", style, bytes);
        }
    });
}
