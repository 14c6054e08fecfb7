//! SVG figures of the model: mode shapes along the body and mode frequencies over flight time.
//!
//! Drawn with plotters' SVG backend (text stays text, no fonts needed). Files are written to a
//! temporary name beside the target and renamed, so a failed run leaves no half-written figure.

use crate::inspect::{ModesReport, ModesTable};
use anyhow::{Context, Result};
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// One labelled curve.
struct Curve {
    label: String,
    points: Vec<(f64, f64)>,
}

/// Axis titles of a figure.
struct Axes<'a> {
    caption: String,
    x: &'a str,
    y: &'a str,
}

/// Smallest range holding every finite value (widened when they are all equal).
fn range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo < hi { lo..hi } else { (lo - 1.0)..(lo + 1.0) }
}

/// Draws the curves and writes the figure to `path` through a temporary file.
fn line_chart(path: &Path, axes: &Axes, x: Range<f64>, y: Range<f64>, curves: &[Curve]) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&axes.caption, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x, y)?;
        chart.configure_mesh().x_desc(axes.x).y_desc(axes.y).draw()?;
        for (k, curve) in curves.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            chart
                .draw_series(LineSeries::new(curve.points.iter().copied(), color.stroke_width(2)))?
                .label(&curve.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    plant_sim::log::write_atomically(path, svg.as_bytes()).with_context(|| format!("cannot write {}", path.display()))
}

/// Translation of each mode against station.
pub fn mode_shapes(report: &ModesReport, title: &str, path: &Path) -> Result<()> {
    let curves: Vec<Curve> = report
        .modes
        .iter()
        .map(|m| Curve {
            label: format!("mode {}: {:.3} Hz", m.index, m.freq_hz),
            points: m.stations_m.iter().copied().zip(m.shape.iter().copied()).collect(),
        })
        .collect();
    let x = range(curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)));
    let y = range(curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)));
    let pad = 0.1 * (y.end - y.start);
    let axes = Axes {
        caption: format!("{title}: bending modes at t = {} s", report.time_s),
        x: "station x from the nose [m]",
        y: "translation [1/sqrt(kg)]",
    };
    line_chart(path, &axes, x, (y.start - pad)..(y.end + pad), &curves)
}

/// Frequency of each tracked mode against flight time.
pub fn frequencies(table: &ModesTable, title: &str, path: &Path) -> Result<()> {
    let curves: Vec<Curve> = table
        .modes
        .iter()
        .map(|m| Curve {
            label: format!("mode {}", m.index),
            points: table.times_s.iter().copied().zip(m.freq_hz.iter().copied()).collect(),
        })
        .collect();
    let x = range(table.times_s.iter().copied());
    let top = range(curves.iter().flat_map(|c| c.points.iter().map(|p| p.1))).end;
    let axes = Axes {
        caption: format!("{title}: bending frequencies over flight time"),
        x: "flight time [s]",
        y: "frequency [Hz]",
    };
    line_chart(path, &axes, x, 0.0..(1.1 * top), &curves)
}
