//! Gripper paths in top view (x–y) and side view (y–z, looking along the truck), network
//! black and expert gray, with the truck and the obstacles (thesis Figs. 4.7, 4.21, 4.41).

use anyhow::{Result, anyhow};
use craneplan::scene::{ObstacleShape, Scene};
use nalgebra::Vector3;
use plotters::prelude::*;
use std::path::Path;

/// One example: the scene and the gripper points of net and expert (world, m).
#[derive(Clone, Debug)]
pub struct PathExample {
    pub scene: Scene,
    pub net: Vec<Vector3<f64>>,
    pub expert: Vec<Vector3<f64>>,
}

/// Draw top and side view side by side into the PNG `path` (atomically). Obstacles of the
/// first example's scene are drawn (examples of one scenario kind differ only in wall
/// height or tree positions; every example's obstacles are outlined).
pub fn draw_png(path: &Path, title: &str, examples: &[PathExample]) -> Result<()> {
    super::write_png_atomically(path, |tmp| draw(tmp, title, examples))
}

fn draw(path: &Path, title: &str, examples: &[PathExample]) -> Result<()> {
    if examples.is_empty() {
        return Err(anyhow!("no gripper paths to plot"));
    }
    let root = BitMapBackend::new(path, (1300, 660)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the gripper paths: {e}");
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, (super::FONT, 20)).map_err(e)?;
    let (left, right) = root.split_horizontally(680);
    // (axis a, axis b, panel, label a, label b, x range, y range)
    let views = [
        (0usize, 1usize, &left, "x [m]", "y [m]", (-3.0, 9.0), (-3.0, 8.0)),
        (1, 2, &right, "y [m]", "z [m]", (-3.0, 8.0), (0.0, 7.0)),
    ];
    let gray = RGBColor(150, 150, 150);
    for (a, b, panel, la, lb, xr, yr) in views {
        let mut chart = ChartBuilder::on(panel)
            .margin(12)
            .margin_bottom(40)
            .caption(if a == 0 { "top view" } else { "side view (along the truck)" }, (super::FONT, 16))
            .x_label_area_size(36)
            .y_label_area_size(46)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .x_desc(la)
            .y_desc(lb)
            .axis_desc_style((super::FONT, 14))
            .label_style((super::FONT, 12))
            .draw()
            .map_err(e)?;
        for (k, ex) in examples.iter().enumerate() {
            for o in &ex.scene.obstacles {
                let (lo, hi) = o.aabb();
                if !(lo.iter().chain(hi.iter()).all(|v| v.is_finite())) {
                    continue; // the ground
                }
                let truck = o.kind == craneplan::scene::ObstacleKind::Truck;
                if truck && k > 0 {
                    continue;
                }
                let color = if truck { RGBColor(70, 110, 200) } else { RGBColor(40, 150, 60) };
                let style = color.mix(if truck { 0.25 } else { 0.18 }).filled();
                match (o.shape, a) {
                    (ObstacleShape::Cylinder { radius, .. }, 0) => {
                        let c = o.pose.translation.vector;
                        let circle: Vec<(f64, f64)> = (0..=48)
                            .map(|i| {
                                let t = i as f64 / 48.0 * std::f64::consts::TAU;
                                (c.x + radius * t.cos(), c.y + radius * t.sin())
                            })
                            .collect();
                        chart.draw_series(std::iter::once(Polygon::new(circle.clone(), style))).map_err(e)?;
                        chart.draw_series(std::iter::once(PathElement::new(circle, color))).map_err(e)?;
                    }
                    _ => {
                        let r = [(lo[a], lo[b]), (hi[a], hi[b])];
                        chart.draw_series(std::iter::once(Rectangle::new(r, style))).map_err(e)?;
                        chart
                            .draw_series(std::iter::once(Rectangle::new(r, color.stroke_width(1))))
                            .map_err(e)?;
                    }
                }
            }
        }
        for ex in examples {
            for (pts, color, w) in [(&ex.expert, gray, 3), (&ex.net, BLACK, 2)] {
                let line = pts.iter().map(|p| (p[a], p[b]));
                chart.draw_series(LineSeries::new(line, color.stroke_width(w))).map_err(e)?;
            }
            if let Some(g) = ex.expert.last() {
                chart.draw_series(std::iter::once(Circle::new((g[a], g[b]), 5, RED.filled()))).map_err(e)?;
            }
        }
        if let Some(s) = examples[0].expert.first() {
            chart.draw_series(std::iter::once(Circle::new((s[a], s[b]), 5, BLUE.filled()))).map_err(e)?;
        }
    }
    let font = (super::FONT, 14).into_font();
    let items = [("network", BLACK), ("expert", gray), ("goal", RED), ("start", BLUE)];
    let y = left.dim_in_pixel().1 as i32 - 16;
    for (k, (label, color)) in items.into_iter().enumerate() {
        let x = 80 + 130 * k as i32;
        left.draw(&PathElement::new(vec![(x, y), (x + 30, y)], color.stroke_width(3))).map_err(e)?;
        left.draw(&Text::new(label, (x + 36, y - 8), font.clone())).map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}
