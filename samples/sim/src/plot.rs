//! The figures, as SVG through plotters: Figure 7's two scaling panels and
//! Figure 8's pair of heat maps. Plotting only; the numbers come from
//! [`crate::experiments`].

use std::path::Path;

use plotters::prelude::*;

use crate::runner::SimError;
use crate::soccer::{FIELD_HALF_LENGTH, FIELD_HALF_WIDTH, GOAL_HALF_WIDTH};

fn error(e: impl std::fmt::Display) -> SimError {
    SimError(format!("cannot draw the figure: {e}"))
}

/// A colour for a success rate: dark red (0) through yellow to dark blue (1).
fn heat(rate: f64) -> RGBColor {
    let stops = [
        (165.0, 0.0, 38.0),
        (254.0, 224.0, 144.0),
        (49.0, 54.0, 149.0),
    ];
    let x = rate.clamp(0.0, 1.0) * 2.0;
    let i = (x.floor() as usize).min(1);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// One heat map: cells of `size` metres centred at each point, coloured by
/// success rate; the goal; crosses at `marks`.
#[derive(Debug)]
pub struct HeatMap<'a> {
    pub title: &'a str,
    pub cells: &'a [(f64, f64, f64)],
    pub marks: &'a [(f64, f64)],
}

pub fn heat_maps(path: &Path, size: f64, maps: &[HeatMap<'_>]) -> Result<(), SimError> {
    let root = SVGBackend::new(path, (560 * maps.len() as u32, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(error)?;
    let panels = root.split_evenly((1, maps.len()));
    for (panel, map) in panels.iter().zip(maps) {
        let mean = map.cells.iter().map(|c| c.2).sum::<f64>() / map.cells.len().max(1) as f64;
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{} (mean {:.0}%)", map.title, 100.0 * mean),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(
                -FIELD_HALF_LENGTH..FIELD_HALF_LENGTH + 0.2,
                -FIELD_HALF_WIDTH..FIELD_HALF_WIDTH,
            )
            .map_err(error)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("ball x (m)")
            .y_desc("ball y (m)")
            .draw()
            .map_err(error)?;
        let half = size / 2.0;
        chart
            .draw_series(map.cells.iter().map(|&(x, y, rate)| {
                Rectangle::new(
                    [(x - half, y - half), (x + half, y + half)],
                    heat(rate).filled(),
                )
            }))
            .map_err(error)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [
                    (FIELD_HALF_LENGTH, -GOAL_HALF_WIDTH),
                    (FIELD_HALF_LENGTH + 0.15, GOAL_HALF_WIDTH),
                ],
                GREEN.filled(),
            )))
            .map_err(error)?;
        chart
            .draw_series(std::iter::once(Circle::new((0.0, 0.0), 6, BLACK.filled())))
            .map_err(error)?;
        chart
            .draw_series(
                map.marks
                    .iter()
                    .map(|&(x, y)| Cross::new((x, y), 8, ShapeStyle::from(&BLACK).stroke_width(3))),
            )
            .map_err(error)?;
    }
    root.present().map_err(error)
}

/// One panel of Figure 7: every trial as a dot, the mean as a line and its
/// 99 % confidence interval as a band.
#[derive(Debug)]
pub struct Scaling<'a> {
    pub title: &'a str,
    pub y_label: &'a str,
    /// (number of corrections, value) for every trial.
    pub points: &'a [(f64, f64)],
    /// (number of corrections, mean, lower, upper).
    pub mean: &'a [(f64, f64, f64, f64)],
}

pub fn scaling(path: &Path, panels: &[Scaling<'_>]) -> Result<(), SimError> {
    let root = SVGBackend::new(path, (520 * panels.len() as u32, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(error)?;
    let areas = root.split_evenly((1, panels.len()));
    for (area, panel) in areas.iter().zip(panels) {
        let x_max = panel.points.iter().map(|p| p.0).fold(1.0, f64::max) + 1.0;
        let y_max = panel
            .points
            .iter()
            .map(|p| p.1)
            .chain(panel.mean.iter().map(|m| m.3))
            .fold(0.0, f64::max)
            * 1.1;
        let y_max = if y_max > 0.0 { y_max } else { 1.0 };
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(error)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc("number of corrections")
            .y_desc(panel.y_label)
            .draw()
            .map_err(error)?;
        let mut band: Vec<(f64, f64)> = panel.mean.iter().map(|m| (m.0, m.3)).collect();
        band.extend(panel.mean.iter().rev().map(|m| (m.0, m.2)));
        chart
            .draw_series(std::iter::once(Polygon::new(
                band,
                RGBColor(200, 200, 200).mix(0.6),
            )))
            .map_err(error)?;
        chart
            .draw_series(
                panel
                    .points
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), 2, BLUE.mix(0.25).filled())),
            )
            .map_err(error)?;
        chart
            .draw_series(LineSeries::new(
                panel.mean.iter().map(|m| (m.0, m.1)),
                ShapeStyle::from(&BLACK).stroke_width(2),
            ))
            .map_err(error)?;
    }
    root.present().map_err(error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_both_kinds_of_figure() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let cells = [(0.5, 0.5, 0.25), (1.5, 0.5, 1.0)];
        let heat = dir.path().join("heat.svg");
        heat_maps(
            &heat,
            1.0,
            &[HeatMap {
                title: "baseline",
                cells: &cells,
                marks: &[(1.0, 1.0)],
            }],
        )
        .expect("draws a heat map");
        let points = [(1.0, 0.5), (2.0, 0.7)];
        let mean = [(1.0, 0.5, 0.4, 0.6), (2.0, 0.7, 0.6, 0.8)];
        let lines = dir.path().join("lines.svg");
        scaling(
            &lines,
            &[Scaling {
                title: "success",
                y_label: "rate",
                points: &points,
                mean: &mean,
            }],
        )
        .expect("draws a scaling plot");
        for path in [heat, lines] {
            let svg = std::fs::read_to_string(path).expect("reads back");
            assert!(svg.starts_with("<svg"), "{svg}");
        }
    }
}
