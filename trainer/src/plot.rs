//! SVG plots written next to training outputs.

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;

/// Line plot of named series over x = 1..n (epochs), log-scaled y: training losses.
pub fn loss_curves(path: &Path, title: &str, series: &[(&str, Vec<f32>)]) -> Result<()> {
    let vals = series.iter().flat_map(|s| s.1.iter().copied()).filter(|v| *v > 0.0 && v.is_finite());
    let (lo, hi) = vals.fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo <= hi { (lo * 0.8, hi * 1.25) } else { (1e-3, 1.0) };
    let root = SVGBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let n = series.iter().map(|s| s.1.len()).max().unwrap_or(0).max(2);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(1f32..n as f32, (lo..hi).log_scale())
        .map_err(|e| anyhow!("{e}"))?;
    chart.configure_mesh().x_desc("epoch").y_desc("loss").draw().map_err(|e| anyhow!("{e}"))?;
    draw_lines(
        &mut chart,
        series.iter().map(|(name, ys)| (*name, ys.iter().enumerate().map(|(x, y)| ((x + 1) as f32, y.max(lo))).collect())),
    )?;
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// Learning curves: named series of (x, y) points on linear axes (returns may be negative).
pub fn learning_curves(path: &Path, title: &str, x_desc: &str, series: &[(&str, Vec<(f32, f32)>)]) -> Result<()> {
    let pts = || series.iter().flat_map(|s| s.1.iter().copied()).filter(|p| p.0.is_finite() && p.1.is_finite());
    let (x0, x1) = pts().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (y0, y1) = pts().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let (y0, y1) = if y0 < y1 { (y0 - 0.05 * (y1 - y0), y1 + 0.05 * (y1 - y0)) } else { (y0 - 1.0, y0 + 1.0) };
    let root = SVGBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| anyhow!("{e}"))?;
    chart.configure_mesh().x_desc(x_desc).draw().map_err(|e| anyhow!("{e}"))?;
    draw_lines(&mut chart, series.iter().map(|(name, ps)| (*name, ps.clone())))?;
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

fn draw_lines<'a, DB: DrawingBackend + 'a, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    series: impl Iterator<Item = (&'a str, Vec<(f32, f32)>)>,
) -> Result<()>
where
    CT: CoordTranslate<From = (f32, f32)>,
    DB::ErrorType: 'static,
{
    let colours = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];
    for (i, (name, pts)) in series.enumerate() {
        let c = colours[i % colours.len()];
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}
