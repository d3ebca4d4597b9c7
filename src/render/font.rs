//! The one font of our pictures: DejaVu Sans, compiled in from the `dejavu` crate (Bitstream
//! Vera licence, free to embed), registered with plotters' ab_glyph text renderer. No system
//! font is ever looked up, so pictures come out the same on a bare CI machine.

use plotters::style::{register_font, FontStyle};
use std::sync::OnceLock;

/// The family name plotters knows our font by.
pub const FAMILY: &str = "sans-serif";

/// Registers the font once per process; `false` if the embedded font would not parse (then text
/// is left out of the pictures, which are still written).
pub fn ensure() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| {
        register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    })
}
