//! Horizontal box plots in the thesis' style (Figs. 4.6, 4.11–4.14, 4.19, 4.37): one row
//! per group, the median as a vertical line, the box from the first to the third
//! quartile, whiskers to the furthest values within 1.5·IQR, outliers as ×.

use anyhow::{Result, anyhow};
use craneplan::eval::BoxStats;
use plotters::prelude::*;
use std::path::Path;

/// One row of a box plot: its label and values (non-finite values are left out).
#[derive(Clone, Debug)]
pub struct Group {
    pub label: String,
    pub values: Vec<f64>,
}

impl Group {
    pub fn new(label: impl Into<String>, values: Vec<f64>) -> Self {
        Group { label: label.into(), values }
    }
}

/// Draw `groups` as horizontal box plots into the PNG `path` (atomically). `x_label`
/// names the values' axis (with unit). Groups without values get an empty row saying so.
pub fn draw_png(path: &Path, title: &str, x_label: &str, groups: &[Group]) -> Result<()> {
    super::write_png_atomically(path, |tmp| draw(tmp, title, x_label, groups))
}

fn draw(path: &Path, title: &str, x_label: &str, groups: &[Group]) -> Result<()> {
    let stats: Vec<Option<BoxStats>> = groups.iter().map(|g| BoxStats::of(&g.values)).collect();
    let (lo, hi) = stats
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), b| (lo.min(b.min), hi.max(b.max)));
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.05).max(1e-9);
    let (x0, x1) = (lo - pad, hi + pad);
    let rows = groups.len().max(1);
    let height = 110 + 56 * rows as u32;
    let root = BitMapBackend::new(path, (900, height)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the box plot: {e}");
    root.fill(&WHITE).map_err(e)?;
    let labels: Vec<String> = groups.iter().map(|g| g.label.clone()).collect();
    let label_width = labels.iter().map(|l| l.chars().count()).max().unwrap_or(4) as u32 * 9 + 24;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (super::FONT, 20))
        .margin(14)
        .x_label_area_size(46)
        .y_label_area_size(label_width.clamp(60, 320))
        .build_cartesian_2d(x0..x1, -0.5..(rows as f64 - 0.5))
        .map_err(e)?;
    let n_rows = groups.len();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_desc(x_label)
        .axis_desc_style((super::FONT, 15))
        .label_style((super::FONT, 13))
        .y_labels(rows)
        .y_label_formatter(&|y| {
            let i = y.round();
            // Row 0 at the top, as a table reads.
            if (y - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n_rows {
                labels[n_rows - 1 - i as usize].clone()
            } else {
                String::new()
            }
        })
        .x_label_formatter(&|x| format_tick(*x))
        .draw()
        .map_err(e)?;
    let black = BLACK.stroke_width(1);
    for (i, (g, b)) in groups.iter().zip(&stats).enumerate() {
        let y = (n_rows - 1 - i) as f64;
        let Some(b) = b else {
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("no values ({})", g.label),
                    (x0 + pad, y),
                    (super::FONT, 13).into_font(),
                )))
                .map_err(e)?;
            continue;
        };
        let h = 0.28;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(b.q1, y - h), (b.q3, y + h)],
                RGBColor(180, 200, 225).filled(),
            )))
            .map_err(e)?;
        let lines = [
            vec![(b.q1, y - h), (b.q3, y - h), (b.q3, y + h), (b.q1, y + h), (b.q1, y - h)],
            vec![(b.median, y - h), (b.median, y + h)],
            vec![(b.whisker_low, y), (b.q1, y)],
            vec![(b.q3, y), (b.whisker_high, y)],
            vec![(b.whisker_low, y - h / 2.0), (b.whisker_low, y + h / 2.0)],
            vec![(b.whisker_high, y - h / 2.0), (b.whisker_high, y + h / 2.0)],
        ];
        for (k, l) in lines.into_iter().enumerate() {
            let style = if k == 1 { RGBColor(200, 30, 30).stroke_width(3) } else { black };
            chart.draw_series(std::iter::once(PathElement::new(l, style))).map_err(e)?;
        }
        chart.draw_series(b.outliers.iter().map(|&x| Cross::new((x, y), 5, black))).map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("n = {}, median {}", b.n, format_tick(b.median)),
                (b.q3.max(b.median), y + 0.5),
                (super::FONT, 12).into_font(),
            )))
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Axis numbers with a sensible number of digits for the value's size.
pub fn format_tick(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.1e}")
    } else if a >= 100.0 {
        format!("{x:.0}")
    } else if a >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}
