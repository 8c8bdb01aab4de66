//! Training and validation loss per epoch, log y axis: one run, or several runs of a
//! sweep in one figure (validation solid, training thin, a colour per run).

use anyhow::{Context, Result, anyhow};
use craneplan::learning::EpochStats;
use plotters::prelude::*;
use std::path::Path;

/// Draw the loss curves of `history` into the PNG `path` (written through a temporary
/// file and a rename, so a failed draw leaves no partial image). `title` heads the figure.
pub fn draw_png(path: &Path, history: &[EpochStats], title: &str) -> Result<()> {
    super::write_png_atomically(path, |tmp| draw(tmp, &[("train / validation", history)], title, true))
}

/// Several runs in one figure (a sweep): per run its validation loss (solid) and training
/// loss (thin), labelled `label`.
pub fn draw_runs_png(path: &Path, runs: &[(&str, &[EpochStats])], title: &str) -> Result<()> {
    super::write_png_atomically(path, |tmp| draw(tmp, runs, title, false))
}

/// Read a loss CSV written by `craneplan train` (`epoch,train_loss,val_loss`).
pub fn read_csv(path: &Path) -> Result<Vec<EpochStats>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = || anyhow!("{} line {}: expected epoch,train_loss,val_loss", path.display(), i + 1);
        if f.len() != 3 {
            return Err(bad());
        }
        let epoch: usize = f[0].trim().parse().map_err(|_| bad())?;
        let train: f64 = f[1].trim().parse().map_err(|_| bad())?;
        let val: f64 = f[2].trim().parse().map_err(|_| bad())?;
        out.push(EpochStats { epoch, epochs: 0, train_loss: train, val_loss: val, seconds: 0.0 });
    }
    let last = out.len();
    for s in &mut out {
        s.epochs = last;
    }
    Ok(out)
}

/// Tick values for a log axis over `[lo, hi]`: 1, 2 and 5 times the powers of ten inside
/// it, every integer multiple where those are fewer than three (a range within a decade,
/// where plotters' own log ticks, the powers of ten, leave the axis bare).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let ticks = |mantissas: &[f64]| -> Vec<f64> {
        let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        (first..=last)
            .flat_map(|d| mantissas.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|v| (lo..=hi).contains(v))
            .collect()
    };
    let coarse = ticks(&[1.0, 2.0, 5.0]);
    if coarse.len() >= 3 { coarse } else { ticks(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]) }
}

/// A colour per run (matplotlib's tab10), cycling.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// `single`: one run, train and validation in two colours with a legend of those; else
/// one colour per run, validation solid, training thin.
fn draw(path: &Path, runs: &[(&str, &[EpochStats])], title: &str, single: bool) -> Result<()> {
    let floor = 1e-12;
    let losses = runs.iter().flat_map(|(_, h)| h.iter()).flat_map(|s| [s.train_loss, s.val_loss]);
    let (lo, hi) = losses
        .filter(|v| v.is_finite())
        .map(|v| v.max(floor))
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if runs.iter().all(|(_, h)| h.is_empty()) || !lo.is_finite() {
        return Err(anyhow!("no finite losses to plot"));
    }
    let (lo, hi) = (lo / 1.5, hi * 1.5);
    let last_epoch =
        runs.iter().filter_map(|(_, h)| h.last()).map(|s| s.epoch).max().unwrap_or(1).max(2) as f64;

    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the loss plot: {e}");
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (super::FONT, 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(1.0..last_epoch, (lo..hi).log_scale().with_key_points(log_ticks(lo, hi)))
        .map_err(e)?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .x_desc("epoch")
        .y_desc("MSE of standardised targets")
        .axis_desc_style((super::FONT, 16))
        .label_style((super::FONT, 13))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| super::boxplot::format_tick(*y))
        .draw()
        .map_err(e)?;
    type Series = (&'static str, fn(&EpochStats) -> f64);
    let series: [Series; 2] = [("train", |s| s.train_loss), ("validation", |s| s.val_loss)];
    for (r, (label, history)) in runs.iter().enumerate() {
        for (k, (which, value)) in series.iter().enumerate() {
            let (color, width) = if single {
                ([RGBColor(31, 119, 180), RGBColor(214, 39, 40)][k], 2)
            } else {
                (PALETTE[r % PALETTE.len()], if k == 1 { 2 } else { 1 })
            };
            let points = history.iter().map(|s| (s.epoch as f64, value(s).max(floor)));
            let drawn = chart
                .draw_series(LineSeries::new(points, color.stroke_width(width)).point_size(if single {
                    3
                } else {
                    0
                }))
                .map_err(e)?;
            let name = if single {
                which.to_string()
            } else if k == 1 {
                label.to_string()
            } else {
                continue;
            };
            drawn
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2)));
        }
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

#[cfg(test)]
mod tests {
    use super::log_ticks;

    /// A range within a decade gets its integer multiples; a wide one 1-2-5 ticks; all
    /// inside the range.
    #[test]
    fn log_ticks_label_narrow_and_wide_ranges() {
        let narrow = log_ticks(0.13, 0.45);
        assert_eq!(narrow.len(), 3, "{narrow:?}");
        for (t, want) in narrow.iter().zip([0.2, 0.3, 0.4]) {
            assert!((t - want).abs() < 1e-12, "{narrow:?}");
        }
        let wide = log_ticks(1.5e-3, 3.0);
        let want = [2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2, 0.5, 1.0, 2.0];
        assert_eq!(wide.len(), want.len(), "{wide:?}");
        for (t, w) in wide.iter().zip(want) {
            assert!((t / w - 1.0).abs() < 1e-12, "{wide:?}");
        }
    }
}
