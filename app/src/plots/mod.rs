//! Figures drawn to PNG with plotters, with an embedded font (no system fonts needed).
//!
//! - [`loss`]: training / validation loss per epoch (one run or several);
//! - [`boxplot`]: the thesis' horizontal box plots;
//! - [`trajectories`]: joint trajectories of net and expert per joint (Fig. 4.8);
//! - [`paths`]: gripper paths in top and side view (Fig. 4.41).

pub mod boxplot;
pub mod loss;
pub mod paths;
pub mod trajectories;

use anyhow::{Context, Result};
use std::path::Path;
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

/// Run `draw` on a temporary PNG next to `path` and rename it into place, so that a failed
/// draw leaves no partial image.
pub fn write_png_atomically(path: &Path, draw: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    register_font();
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp = dir.join(format!("{}.png", craneplan::io::temporary_name(name)));
    let result = draw(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).with_context(|| format!("cannot replace {}", path.display()))
    });
    if result.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    result.with_context(|| format!("writing {}", path.display()))
}
