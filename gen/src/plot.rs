//! SVG figures of the model: mode shapes along the body and mode frequencies over flight time.
//!
//! Drawn with plotters' SVG backend (text stays text, no fonts needed). Files are written to a
//! temporary name beside the target and renamed, so a failed run leaves no half-written figure.

use crate::inspect::{ModesReport, ModesTable};
use anyhow::{Context, Result};
use plotters::prelude::*;
use std::path::Path;

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Writes `svg` to `path` through a temporary file in the same folder.
fn write_atomically(path: &Path, svg: &str) -> Result<()> {
    let tmp = path.with_extension("svg.partial");
    std::fs::write(&tmp, svg).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo < hi {
        (lo, hi)
    } else {
        (lo - 1.0, lo + 1.0)
    }
}

/// Translation of each mode against station.
pub fn mode_shapes(report: &ModesReport, title: &str, path: &Path) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let (x0, x1) = range(
            report
                .modes
                .iter()
                .flat_map(|m| m.stations_m.iter().copied()),
        );
        let (y0, y1) = range(report.modes.iter().flat_map(|m| m.shape.iter().copied()));
        let pad = 0.1 * (y1 - y0);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: bending modes at t = {} s", report.time_s),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
        chart
            .configure_mesh()
            .x_desc("station x from the nose [m]")
            .y_desc("translation [1/sqrt(kg)]")
            .draw()?;
        for (k, m) in report.modes.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    m.stations_m.iter().copied().zip(m.shape.iter().copied()),
                    color.stroke_width(2),
                ))?
                .label(format!("mode {}: {:.3} Hz", m.index, m.freq_hz))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    write_atomically(path, &svg)
}

/// Frequency of each tracked mode against flight time.
pub fn frequencies(table: &ModesTable, title: &str, path: &Path) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let (t0, t1) = range(table.times_s.iter().copied());
        let (_, f1) = range(table.modes.iter().flat_map(|m| m.freq_hz.iter().copied()));
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: bending frequencies over flight time"),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, 0.0..(1.1 * f1))?;
        chart
            .configure_mesh()
            .x_desc("flight time [s]")
            .y_desc("frequency [Hz]")
            .draw()?;
        for (k, m) in table.modes.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    table.times_s.iter().copied().zip(m.freq_hz.iter().copied()),
                    color.stroke_width(2),
                ))?
                .label(format!("mode {}", m.index))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    write_atomically(path, &svg)
}
