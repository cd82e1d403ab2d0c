//! A small chart description and its PNG rendering (the shared [`crate::plot`]): panels in a
//! grid, each with linear or log axes, solid or dashed lines, shaded bands (±1 sigma), markers
//! and a legend. Points outside a panel's range, and non-positive values on a log axis, are
//! gaps, so nothing is drawn over the margins; bands are clipped to the range.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plot::{draw_legend, framed_chart, marker_legend, render_grid, AxisLabels, Frame, FONT};
pub use crate::plot::{linear_axis, log_axis, Axis};

const FRAME: Frame = Frame {
    caption: 17,
    margin: 10,
    x_label_area: 42,
    y_label_area: 72,
    labels: 13,
    axis_desc: 14,
};
/// Significant digits of the tick labels.
const TICK_DIGITS: usize = 4;

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stroke {
    Solid,
    Dashed,
}

/// One line; `None` points are gaps.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    pub label: Option<String>,
    pub color: RGBColor,
    pub stroke: Stroke,
    pub width: u32,
    pub points: Vec<Option<(f64, f64)>>,
}

impl Line {
    /// A line from defined points.
    pub fn new(label: &str, color: RGBColor, points: Vec<Option<(f64, f64)>>) -> Self {
        Self {
            label: (!label.is_empty()).then(|| label.to_string()),
            color,
            stroke: Stroke::Solid,
            width: 2,
            points,
        }
    }

    pub fn dashed(mut self) -> Self {
        self.stroke = Stroke::Dashed;
        self
    }

    pub fn width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }
}

/// A shaded band between two curves: (x, lower, upper).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    pub label: Option<String>,
    pub color: RGBColor,
    pub points: Vec<(f64, f64, f64)>,
}

/// One chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x: Axis,
    pub y: Axis,
    pub lines: Vec<Line>,
    pub bands: Vec<Band>,
    /// Circles at (x, y), with their legend label.
    pub markers: Vec<(f64, f64)>,
    pub marker_label: Option<String>,
    /// A note drawn in the upper left corner (e.g. a failed run).
    pub note: Option<String>,
    /// Legend in the lower right (else upper right).
    pub legend_below: bool,
}

impl Chart {
    pub fn new(title: impl Into<String>, x_label: &str, y_label: &str, x: Axis, y: Axis) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x,
            y,
            lines: Vec::new(),
            bands: Vec::new(),
            markers: Vec::new(),
            marker_label: None,
            note: None,
            legend_below: false,
        }
    }
}

/// The charts in a grid of `columns`, each panel `panel` pixels, as PNG bytes.
pub fn render(charts: &[Chart], columns: usize, panel: (u32, u32)) -> Result<Vec<u8>, String> {
    let columns = columns.max(1);
    let rows = charts.len().div_ceil(columns).max(1);
    render_grid(charts, (rows, columns), panel, |area, chart| {
        let (x0, x1) = chart.x.range();
        let (y0, y1) = chart.y.range();
        match (chart.x, chart.y) {
            (Axis::Linear(..), Axis::Linear(..)) => draw(area, chart, x0..x1, y0..y1),
            (Axis::Linear(..), Axis::Log(..)) => draw(area, chart, x0..x1, (y0..y1).log_scale()),
            (Axis::Log(..), Axis::Linear(..)) => draw(area, chart, (x0..x1).log_scale(), y0..y1),
            (Axis::Log(..), Axis::Log(..)) => {
                draw(area, chart, (x0..x1).log_scale(), (y0..y1).log_scale())
            }
        }
    })
}

/// Splits a line into runs of points inside both axes.
fn visible_runs(line: &Line, x: Axis, y: Axis) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut current = Vec::new();
    for p in &line.points {
        match p {
            Some((px, py)) if x.contains(*px) && y.contains(*py) => current.push((*px, *py)),
            _ => {
                if !current.is_empty() {
                    runs.push(std::mem::take(&mut current));
                }
            }
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

fn draw<DB, X, Y>(area: &DrawingArea<DB, Shift>, chart: &Chart, x: X, y: Y) -> Result<(), String>
where
    DB: DrawingBackend,
    X: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    X::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (x_ticks, y_ticks) = (chart.x.ticks(TICK_DIGITS), chart.y.ticks(TICK_DIGITS));
    let labels = AxisLabels {
        x_desc: &chart.x_label,
        y_desc: &chart.y_label,
        x_ticks: &x_ticks,
        y_ticks: &y_ticks,
    };
    let mut ctx = framed_chart(area, &FRAME, &chart.title, &labels, x, y)?;
    for band in &chart.bands {
        let pts: Vec<(f64, f64, f64)> = band
            .points
            .iter()
            .filter(|(px, lo, hi)| chart.x.contains(*px) && lo.is_finite() && hi.is_finite())
            .map(|&(px, lo, hi)| {
                let floor = chart.y.range().0;
                let lo = if matches!(chart.y, Axis::Log(..)) && lo <= 0.0 {
                    floor
                } else {
                    chart.y.clamp(lo)
                };
                (px, lo, chart.y.clamp(hi))
            })
            .collect();
        if pts.len() < 2 {
            continue;
        }
        let mut polygon: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.2)).collect();
        polygon.extend(pts.iter().rev().map(|p| (p.0, p.1)));
        let color = band.color;
        let drawn = ctx
            .draw_series(std::iter::once(Polygon::new(
                polygon,
                color.mix(0.25).filled(),
            )))
            .map_err(e)?;
        if let Some(label) = &band.label {
            drawn.label(label.as_str()).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], color.mix(0.25).filled())
            });
        }
    }
    for line in &chart.lines {
        let style = ShapeStyle::from(&line.color).stroke_width(line.width);
        let mut labelled = false;
        for run in visible_runs(line, chart.x, chart.y) {
            let drawn = match line.stroke {
                Stroke::Solid => ctx.draw_series(LineSeries::new(run, style)).map_err(e)?,
                Stroke::Dashed => ctx
                    .draw_series(DashedLineSeries::new(run, 8, 5, style))
                    .map_err(e)?,
            };
            if let (false, Some(label)) = (labelled, &line.label) {
                let (color, width, dashed) =
                    (line.color, line.width, line.stroke == Stroke::Dashed);
                drawn.label(label.as_str()).legend(move |(x, y)| {
                    let style = color.stroke_width(width);
                    // Dashed: two dashes; solid: one stroke.
                    let (a, b) = if dashed {
                        ((x, x + 7), (x + 12, x + 20))
                    } else {
                        ((x, x + 10), (x + 10, x + 20))
                    };
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(a.0 - x, 0), (a.1 - x, 0)], style)
                        + PathElement::new(vec![(b.0 - x, 0), (b.1 - x, 0)], style)
                });
                labelled = true;
            }
        }
    }
    let markers: Vec<(f64, f64)> = chart
        .markers
        .iter()
        .copied()
        .filter(|(mx, my)| chart.x.contains(*mx) && chart.y.contains(*my))
        .collect();
    if !markers.is_empty() {
        let drawn = ctx
            .draw_series(
                markers
                    .into_iter()
                    .map(|p| Circle::new(p, 5, BLACK.stroke_width(2))),
            )
            .map_err(e)?;
        if let Some(label) = &chart.marker_label {
            drawn.label(label.as_str()).legend(marker_legend);
        }
    }
    let labelled = chart.lines.iter().any(|l| l.label.is_some())
        || chart.bands.iter().any(|b| b.label.is_some())
        || (chart.marker_label.is_some() && !chart.markers.is_empty());
    if labelled {
        draw_legend(&mut ctx, FRAME.labels, chart.legend_below)?;
    }
    if let Some(note) = &chart.note {
        let plot = ctx.plotting_area();
        let (px, py) = plot.get_pixel_range();
        let at = (px.start + 12, py.start + 10);
        area.draw_text(
            note,
            &TextStyle::from((FONT, 15).into_font()).color(&RGBColor(170, 0, 0)),
            (
                at.0 - area.get_base_pixel().0,
                at.1 - area.get_base_pixel().1,
            ),
        )
        .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_grid_with_every_kind_of_element() {
        let pts: Vec<Option<(f64, f64)>> = (1..100)
            .map(|k| Some((k as f64 * 0.5, 1.0 / k as f64)))
            .collect();
        let mut c = Chart::new(
            "t",
            "f [Hz]",
            "|H| [-]",
            Axis::Log(0.5, 50.0),
            log_axis(pts.iter().flatten().map(|p| p.1), 6.0),
        );
        c.lines.push(Line::new("a", BLUE, pts.clone()));
        c.lines.push(Line::new("b", RED, pts.clone()).dashed());
        c.bands.push(Band {
            label: Some("±1σ".into()),
            color: BLUE,
            points: pts
                .iter()
                .flatten()
                .map(|p| (p.0, p.1 * 0.5, p.1 * 2.0))
                .collect(),
        });
        c.markers.push((2.0, 0.25));
        c.marker_label = Some("peaks".into());
        c.note = Some("run failed".into());
        let mut d = Chart::new(
            "u",
            "t [s]",
            "x [m]",
            Axis::Linear(0.0, 10.0),
            Axis::Linear(-1.0, 1.0),
        );
        // Points outside the range and undefined points are gaps, not errors.
        d.lines.push(Line::new(
            "",
            GREEN,
            vec![
                Some((1.0, 0.0)),
                None,
                Some((2.0, 5.0)),
                Some((3.0, 0.5)),
                Some((4.0, -0.5)),
            ],
        ));
        let png = render(&[c, d], 2, (600, 400)).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
}
