//! The PNG figures of the diagnosis report, rendered in memory (plotters' bitmap backend, encoded
//! with `png`), text in the embedded DejaVu Sans as in `spectral::plot`.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plot::{draw_legend, framed_chart, line_legend, render_grid, tick, AxisLabels, Frame};

const WIDTH: u32 = 1000;
const PANEL_HEIGHT: u32 = 420;
const FRAME: Frame = Frame {
    caption: 17,
    margin: 12,
    x_label_area: 42,
    y_label_area: 80,
    labels: 13,
    axis_desc: 14,
};

/// One line (or dots) of a panel.
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    pub dots: bool,
}

/// One chart: lines over a linear x axis, linear or log y axis, shaded x spans.
pub struct Panel {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub log_y: bool,
    pub series: Vec<Series>,
    pub spans: Vec<(f64, f64)>,
}

pub const COLORS: [RGBColor; 4] = [
    RGBColor(0, 0, 0),
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
];

/// Confidence bounds and other secondary lines.
pub const LIGHT_GREY: RGBColor = RGBColor(175, 175, 175);

fn ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in &panel.series {
        for &(x, y) in &s.points {
            if !(x.is_finite() && y.is_finite()) || (panel.log_y && y <= 0.0) {
                continue;
            }
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 >= x1 {
        (x0, x1) = (0.0, 1.0);
    }
    if y0 >= y1 {
        (y0, y1) = if panel.log_y {
            (0.1, 10.0)
        } else {
            (-1.0, 1.0)
        };
    }
    if panel.log_y {
        let y0 = y0.max(y1 * 1e-8);
        ((x0, x1), (y0 / 1.5, y1 * 1.5))
    } else {
        let m = 0.05 * (y1 - y0);
        ((x0, x1), (y0 - m, y1 + m))
    }
}

/// Panels stacked vertically, as PNG bytes.
pub fn render_png(panels: &[Panel]) -> Result<Vec<u8>, String> {
    let grid = (panels.len(), 1);
    render_grid(panels, grid, (WIDTH, PANEL_HEIGHT), |area, panel| {
        let (x, (y0, y1)) = ranges(panel);
        if panel.log_y {
            draw(area, panel, x, (y0..y1).log_scale(), (y0, y1))
        } else {
            draw(area, panel, x, y0..y1, (y0, y1))
        }
    })
}

fn draw<DB, Y>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x: (f64, f64),
    y: Y,
    y_bounds: (f64, f64),
) -> Result<(), String>
where
    DB: DrawingBackend,
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let ticks = |v: &f64| tick(*v, 1e-12, 4);
    let labels = AxisLabels {
        x_desc: &panel.x_desc,
        y_desc: &panel.y_desc,
        x_ticks: &ticks,
        y_ticks: &ticks,
    };
    let mut chart = framed_chart(area, &FRAME, &panel.title, &labels, x.0..x.1, y)?;
    for &(a, b) in &panel.spans {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a.max(x.0), y_bounds.0), (b.min(x.1), y_bounds.1)],
                RGBColor(255, 200, 120).mix(0.35).filled(),
            )))
            .map_err(e)?;
    }
    for s in &panel.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!panel.log_y || *y > 0.0))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let color = s.color;
        if s.dots {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 2, color.filled())))
                .map_err(e)?
                .label(s.label.as_str())
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
        } else {
            let drawn = chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(e)?;
            // An unlabelled series (the second line of a pair) stays out of the legend.
            if !s.label.is_empty() {
                drawn.label(s.label.as_str()).legend(line_legend(color, 2));
            }
        }
    }
    draw_legend(&mut chart, FRAME.labels, false)
}
