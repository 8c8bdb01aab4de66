//! Joint trajectories of the network (black) and its expert (gray), one panel per joint,
//! as thesis Figs. 4.8, 4.16, 4.22: angles in degrees, the telescope q4 in metres.

use anyhow::{Result, anyhow};
use craneplan::planners::Trajectory;
use plotters::prelude::*;
use std::path::Path;

/// One example: net and expert trajectory of the same problem.
#[derive(Clone, Copy, Debug)]
pub struct Example<'a> {
    pub net: &'a Trajectory,
    pub expert: &'a Trajectory,
}

use craneplan::model::Q_NAMES as NAMES;

/// Value of joint `j` as plotted: degrees, q4 in metres.
fn shown(j: usize, v: f64) -> f64 {
    if j == 3 { v } else { v.to_degrees() }
}

/// Draw the examples into the PNG `path` (atomically): a 4 × 2 grid of joint panels.
pub fn draw_png(path: &Path, title: &str, examples: &[Example]) -> Result<()> {
    super::write_png_atomically(path, |tmp| draw(tmp, title, examples))
}

fn draw(path: &Path, title: &str, examples: &[Example]) -> Result<()> {
    if examples.is_empty() {
        return Err(anyhow!("no example trajectories to plot"));
    }
    let root = BitMapBackend::new(path, (1100, 1100)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the joint trajectories: {e}");
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, (super::FONT, 20)).map_err(e)?;
    let panels = root.split_evenly((4, 2));
    let t_max =
        examples.iter().flat_map(|x| [x.net.duration(), x.expert.duration()]).fold(0.0f64, f64::max).max(0.1);
    let gray = RGBColor(150, 150, 150);
    for (j, panel) in panels.iter().enumerate().take(7) {
        let values = examples.iter().flat_map(|x| x.net.q.iter().chain(&x.expert.q)).map(|q| shown(j, q[j]));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let pad = ((hi - lo) * 0.08).max(if j == 3 { 0.05 } else { 1.0 });
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .x_label_area_size(34)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))
            .map_err(e)?;
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .x_desc("t [s]")
            .y_desc(if j == 3 { format!("{} [m]", NAMES[j]) } else { format!("{} [°]", NAMES[j]) })
            .axis_desc_style((super::FONT, 14))
            .label_style((super::FONT, 12))
            .x_labels(6)
            .y_labels(5)
            .draw()
            .map_err(e)?;
        for x in examples {
            for (traj, color, width) in [(x.expert, gray, 3), (x.net, BLACK, 2)] {
                let pts = traj.times().into_iter().zip(&traj.q).map(|(t, q)| (t, shown(j, q[j])));
                chart.draw_series(LineSeries::new(pts, color.stroke_width(width))).map_err(e)?;
            }
        }
    }
    // Legend in the eighth cell.
    let legend = &panels[7];
    let font = (super::FONT, 16).into_font();
    for (k, (label, color)) in
        [("network", BLACK), ("expert", RGBColor(150, 150, 150))].into_iter().enumerate()
    {
        let y = 60 + 36 * k as i32;
        legend.draw(&PathElement::new(vec![(60, y), (120, y)], color.stroke_width(3))).map_err(e)?;
        legend.draw(&Text::new(label, (135, y - 9), font.clone())).map_err(e)?;
    }
    legend
        .draw(&Text::new(format!("{} example problem(s)", examples.len()), (60, 150), font.clone()))
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
