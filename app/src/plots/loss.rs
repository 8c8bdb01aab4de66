//! Training and validation loss per epoch, log y axis.

use anyhow::{Context, Result, anyhow};
use craneplan::learning::EpochStats;
use plotters::prelude::*;
use std::path::Path;

/// Draw the loss curves of `history` into the PNG `path` (written through a temporary
/// file and a rename, so a failed draw leaves no partial image). `title` heads the figure.
pub fn draw_png(path: &Path, history: &[EpochStats], title: &str) -> Result<()> {
    super::register_font();
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp = dir.join(format!(".{}.tmp-{}.png", name.to_string_lossy(), std::process::id()));
    let result = draw(&tmp, history, title).and_then(|()| {
        std::fs::rename(&tmp, path).with_context(|| format!("cannot replace {}", path.display()))
    });
    if result.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    result.with_context(|| format!("writing {}", path.display()))
}

fn draw(path: &Path, history: &[EpochStats], title: &str) -> Result<()> {
    let floor = 1e-12;
    let losses = history.iter().flat_map(|s| [s.train_loss, s.val_loss]).map(|v| v.max(floor));
    let (lo, hi) = losses.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if history.is_empty() || !lo.is_finite() {
        return Err(anyhow!("no finite losses to plot"));
    }
    let (lo, hi) = (lo / 1.5, hi * 1.5);
    let last_epoch = history.last().map_or(1, |s| s.epoch).max(2) as f64;

    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the loss plot: {e}");
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (super::FONT, 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(1.0..last_epoch, (lo..hi).log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("epoch")
        .y_desc("MSE of standardised targets")
        .axis_desc_style((super::FONT, 16))
        .label_style((super::FONT, 13))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()
        .map_err(e)?;
    type Series = (&'static str, RGBColor, fn(&EpochStats) -> f64);
    let series: [Series; 2] = [
        ("train", RGBColor(31, 119, 180), |s| s.train_loss),
        ("validation", RGBColor(214, 39, 40), |s| s.val_loss),
    ];
    for (label, color, value) in series {
        let points = history.iter().map(|s| (s.epoch as f64, value(s).max(floor)));
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)).point_size(3))
            .map_err(e)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((super::FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
