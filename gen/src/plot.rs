//! SVG figures: line charts (a linear or logarithmic x axis, solid and dashed curves, target
//! lines), the mode shapes and frequencies of `gen modes --plot`, and the report's plots as
//! files (`figures`).
//!
//! Drawn with plotters' SVG backend (text stays text, no fonts needed). Files are written to a
//! temporary name beside the target and renamed, so a failed run leaves no half-written figure.

use crate::inspect::{ModesReport, ModesTable};
use anyhow::{Context, Result};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// One curve: broken where a value is not finite.
#[derive(Debug, Clone, Default)]
pub struct Curve {
    /// In the legend when given.
    pub label: Option<String>,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
    /// Index into the palette.
    pub color: usize,
}

/// A line chart.
#[derive(Debug, Clone, Default)]
pub struct Figure {
    pub caption: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    /// Axis ranges (default: the curves' extent).
    pub x_range: Option<Range<f64>>,
    pub y_range: Option<Range<f64>>,
    /// Horizontal target lines, dotted red.
    pub targets: Vec<f64>,
    /// Shaded regions (x range, y range), light red: an exclusion zone.
    pub zones: Vec<(Range<f64>, Range<f64>)>,
    /// Marked points, a red cross each: the critical point.
    pub marks: Vec<(f64, f64)>,
    pub curves: Vec<Curve>,
}

/// Smallest range holding every finite value (widened when they are all equal).
fn range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo < hi {
        lo..hi
    } else if lo.is_finite() {
        (lo - 1.0)..(lo + 1.0)
    } else {
        0.0..1.0
    }
}

impl Figure {
    /// A figure of `curves` against flight time.
    pub fn against_time(caption: String, y_label: &str, curves: Vec<Curve>) -> Self {
        Self { caption, x_label: "flight time [s]".into(), y_label: y_label.into(), curves, ..Self::default() }
    }

    /// Writes the figure to `path` (900 x 480 px) through a temporary file.
    pub fn write(&self, path: &Path) -> Result<()> {
        let positive = |v: &f64| !self.log_x || *v > 0.0;
        let x = self.x_range.clone().unwrap_or_else(|| {
            range(self.curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)).filter(|v| positive(v)))
        });
        let y = self.y_range.clone().unwrap_or_else(|| {
            let r = range(
                self.curves
                    .iter()
                    .flat_map(|c| c.points.iter().filter(|p| positive(&p.0)).map(|p| p.1))
                    .chain(self.targets.iter().copied()),
            );
            let pad = 0.05 * (r.end - r.start);
            (r.start - pad)..(r.end + pad)
        });
        let mut svg = String::new();
        if self.log_x {
            self.draw(&mut svg, x.log_scale(), y)?;
        } else {
            self.draw(&mut svg, x, y)?;
        }
        plant_sim::log::write_atomically(path, svg.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))
    }

    fn draw<X>(&self, svg: &mut String, x: X, y: Range<f64>) -> Result<()>
    where
        X: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
    {
        let root = SVGBackend::with_string(svg, (900, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.caption, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x, y.clone())?;
        chart.configure_mesh().x_desc(&self.x_label).y_desc(&self.y_label).draw()?;
        let (x_lo, x_hi) = {
            let r = chart.x_range();
            (r.start, r.end)
        };
        let red = RGBColor(179, 38, 30);
        for (zx, zy) in &self.zones {
            chart.draw_series([Rectangle::new([(zx.start, zy.start), (zx.end, zy.end)], red.mix(0.12).filled())])?;
        }
        for &(mx, my) in &self.marks {
            chart.draw_series([Cross::new((mx, my), 6, red.stroke_width(2))])?;
        }
        for &target in &self.targets {
            chart.draw_series(DashedLineSeries::new([(x_lo, target), (x_hi, target)], 4, 4, red.stroke_width(1)))?;
        }
        let mut labelled = false;
        for curve in &self.curves {
            let color = COLORS[curve.color % COLORS.len()];
            let style = color.stroke_width(2);
            // Pieces between points that cannot be drawn: non-finite, a non-positive x on a log
            // axis, outside a range the figure fixes.
            let inside = |p: &(f64, f64)| {
                p.1.is_finite()
                    && p.0.is_finite()
                    && (!self.log_x || p.0 > 0.0)
                    && self.y_range.as_ref().is_none_or(|r| r.contains(&p.1))
                    && self.x_range.as_ref().is_none_or(|r| r.contains(&p.0))
            };
            let pieces: Vec<Vec<(f64, f64)>> =
                curve.points.split(|p| !inside(p)).filter(|piece| piece.len() > 1).map(<[_]>::to_vec).collect();
            for (k, piece) in pieces.into_iter().enumerate() {
                let drawn = if curve.dashed {
                    chart.draw_series(DashedLineSeries::new(piece, 6, 4, style))?
                } else {
                    chart.draw_series(LineSeries::new(piece, style))?
                };
                if let (0, Some(label)) = (k, &curve.label) {
                    labelled = true;
                    drawn.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                }
            }
        }
        if labelled {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
        Ok(())
    }
}

/// Translation of each mode against station.
pub fn mode_shapes(report: &ModesReport, title: &str, path: &Path) -> Result<()> {
    Figure {
        caption: format!("{title}: bending modes at t = {} s", report.time_s),
        x_label: "station x from the nose [m]".into(),
        y_label: "translation [1/sqrt(kg)]".into(),
        curves: report
            .modes
            .iter()
            .enumerate()
            .map(|(k, m)| Curve {
                label: Some(format!("mode {}: {:.3} Hz", m.index, m.freq_hz)),
                points: m.stations_m.iter().copied().zip(m.shape.iter().copied()).collect(),
                color: k,
                ..Curve::default()
            })
            .collect(),
        ..Figure::default()
    }
    .write(path)
}

/// Frequency of each tracked mode against flight time.
pub fn frequencies(table: &ModesTable, title: &str, path: &Path) -> Result<()> {
    let top = range(table.modes.iter().flat_map(|m| m.freq_hz.iter().copied())).end;
    let curves = table
        .modes
        .iter()
        .enumerate()
        .map(|(k, m)| Curve {
            label: Some(format!("mode {}", m.index)),
            points: table.times_s.iter().copied().zip(m.freq_hz.iter().copied()).collect(),
            color: k,
            ..Curve::default()
        })
        .collect();
    let caption = format!("{title}: bending frequencies over flight time");
    Figure { y_range: Some(0.0..(1.1 * top)), ..Figure::against_time(caption, "frequency [Hz]", curves) }.write(path)
}
