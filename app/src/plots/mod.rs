//! Figures drawn to PNG with plotters, with an embedded font (no system fonts needed).

pub mod loss;

use std::sync::Once;

/// Font family every figure uses; registered from bytes compiled into the binary.
pub const FONT: &str = "sans-serif";

/// Register the embedded font (Hack, from `epaint_default_fonts`) with plotters, once.
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is a fixed, valid TTF shipped inside the crate: failing here is a build problem.
        if plotters::style::register_font(
            FONT,
            plotters::style::FontStyle::Normal,
            epaint_default_fonts::HACK_REGULAR,
        )
        .is_err()
        {
            panic!("embedded plot font does not parse");
        }
    });
}
