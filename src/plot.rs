//! What the PNG figures of `qcar spectra` ([`crate::spectral::plot`]), the study
//! ([`crate::study::plot`]) and the diagnosis ([`crate::diagnosis::plot`]) share: the embedded
//! font, axes with their ranges and tick labels, a chart's frame and mesh, the legend, and the
//! in-memory rendering of a grid of panels to PNG bytes (plotters' bitmap backend, encoded with
//! the `png` crate, so that nothing is written before every figure is ready).
//!
//! Text uses DejaVu Sans embedded in the binary by the `dejavu` crate (Bitstream Vera / DejaVu
//! licence, permissive), drawn by plotters' `ab_glyph` rasterizer: no system font library or font
//! file is needed at build or run time.

use std::sync::OnceLock;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;

/// The family name the embedded font is registered under.
pub const FONT: &str = "sans-serif";

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` (once per process).
pub fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    ok.then_some(())
        .ok_or_else(|| "the embedded DejaVu Sans font could not be loaded".to_string())
}

/// An axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Axis {
    Linear(f64, f64),
    Log(f64, f64),
}

impl Axis {
    pub fn range(self) -> (f64, f64) {
        match self {
            Axis::Linear(a, b) | Axis::Log(a, b) => (a, b),
        }
    }

    /// Whether `v` can be drawn on the axis (inside the range; positive on a log axis).
    pub fn contains(self, v: f64) -> bool {
        let (a, b) = self.range();
        v.is_finite() && v >= a && v <= b && !(matches!(self, Axis::Log(..)) && v <= 0.0)
    }

    pub fn clamp(self, v: f64) -> f64 {
        let (a, b) = self.range();
        v.clamp(a, b)
    }

    /// Tick labels of `digits` significant digits; on a linear axis values within 1e-9 of its
    /// span from 0 (round-off) read "0".
    pub fn ticks(self, digits: usize) -> impl Fn(&f64) -> String {
        let span = match self {
            Axis::Linear(lo, hi) => (hi - lo).abs(),
            Axis::Log(..) => 0.0,
        };
        move |v: &f64| tick(*v, 1e-9 * span, digits)
    }
}

/// A log axis over the positive values, at most `decades` below the largest.
pub fn log_axis(values: impl IntoIterator<Item = f64>, decades: f64) -> Axis {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.into_iter().filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi <= 0.0 {
        return Axis::Log(0.1, 10.0);
    }
    let lo = lo.max(hi * 10f64.powf(-decades));
    if lo >= hi {
        Axis::Log(hi / 10.0, hi * 10.0)
    } else {
        Axis::Log(lo / 1.5, hi * 1.5)
    }
}

/// A linear axis over the values with a 5 % margin.
pub fn linear_axis(values: impl IntoIterator<Item = f64>) -> Axis {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo >= hi {
        let c = if lo.is_finite() { lo } else { 0.0 };
        return Axis::Linear(c - 1.0, c + 1.0);
    }
    let margin = 0.05 * (hi - lo);
    Axis::Linear(lo - margin, hi + margin)
}

/// A tick label: "0" for |v| below `zero_below`; otherwise the value rounded to `digits`
/// significant digits in its shortest form (exponent form outside 1e-3 ..< 1e5).
pub fn tick(v: f64, zero_below: f64, digits: usize) -> String {
    if v == 0.0 || v.abs() < zero_below {
        return "0".into();
    }
    let precision = digits.saturating_sub(1);
    let rounded: f64 = format!("{v:.precision$e}").parse().unwrap_or(v);
    if (1e-3..1e5).contains(&rounded.abs()) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// The sizes of a chart's frame \[px\]: caption, margin, label areas and fonts.
pub struct Frame {
    pub caption: u32,
    pub margin: u32,
    pub x_label_area: u32,
    pub y_label_area: u32,
    /// Tick labels.
    pub labels: u32,
    /// Axis descriptions.
    pub axis_desc: u32,
}

/// The axis labels of a chart: descriptions and tick-label formatters.
pub struct AxisLabels<'a> {
    pub x_desc: &'a str,
    pub y_desc: &'a str,
    pub x_ticks: &'a dyn Fn(&f64) -> String,
    pub y_ticks: &'a dyn Fn(&f64) -> String,
}

/// A chart over Cartesian coordinates `x`, `y` on a backend `DB`.
pub type Chart2d<'a, DB, X, Y> = ChartContext<'a, DB, Cartesian2d<X, Y>>;

/// A chart on `area` with its caption and mesh drawn, ready for its series.
pub fn framed_chart<'a, DB, X, Y>(
    area: &'a DrawingArea<DB, Shift>,
    frame: &Frame,
    title: &str,
    labels: &AxisLabels,
    x: X,
    y: Y,
) -> Result<Chart2d<'a, DB, X::CoordDescType, Y::CoordDescType>, String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, frame.caption))
        .margin(frame.margin)
        .x_label_area_size(frame.x_label_area)
        .y_label_area_size(frame.y_label_area)
        .build_cartesian_2d(x, y)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(labels.x_desc)
        .y_desc(labels.y_desc)
        .x_label_formatter(labels.x_ticks)
        .y_label_formatter(labels.y_ticks)
        .label_style((FONT, frame.labels))
        .axis_desc_style((FONT, frame.axis_desc))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    Ok(chart)
}

/// The legend of the labelled series, boxed, in the lower right corner if `below`, else the
/// upper right.
pub fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    font_size: u32,
    below: bool,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .label_font((FONT, font_size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(if below {
            SeriesLabelPosition::LowerRight
        } else {
            SeriesLabelPosition::UpperRight
        })
        .draw()
        .map_err(|e| e.to_string())
}

/// The legend entry of a line: a stroke 20 px long.
pub fn line_legend(color: RGBColor, width: u32) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(width))
}

/// The legend entry of the peak markers: a black ring.
pub fn marker_legend((x, y): (i32, i32)) -> Circle<(i32, i32), i32> {
    Circle::new((x + 10, y), 4, BLACK.stroke_width(2))
}

/// `items` drawn by `draw`, one a panel of `panel` pixels, in a grid of `rows` x `columns` on
/// white, as PNG bytes.
pub fn render_grid<T>(
    items: &[T],
    (rows, columns): (usize, usize),
    panel: (u32, u32),
    draw: impl Fn(&DrawingArea<BitMapBackend<'_>, Shift>, &T) -> Result<(), String>,
) -> Result<Vec<u8>, String> {
    register_font()?;
    let (width, height) = (panel.0 * columns as u32, panel.1 * rows as u32);
    let mut rgb = vec![0u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        for (area, item) in root.split_evenly((rows, columns)).iter().zip(items) {
            draw(area, item)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut png_bytes, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(&rgb).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())?;
    }
    Ok(png_bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_and_ticks() {
        assert_eq!(
            log_axis([1.0, 100.0, -3.0], 6.0),
            Axis::Log(1.0 / 1.5, 150.0)
        );
        assert_eq!(log_axis([1e-12, 1.0], 3.0), Axis::Log(1e-3 / 1.5, 1.5));
        assert_eq!(linear_axis([0.0, 10.0]), Axis::Linear(-0.5, 10.5));
        assert_eq!(linear_axis([]), Axis::Linear(-1.0, 1.0));
        assert_eq!(tick(0.30000000000000004, 1e-9, 4), "0.3");
        assert_eq!(tick(1e-20, 1e-9, 4), "0");
        assert_eq!(tick(9.999999999e-5, 0.0, 6), "1e-4");
        assert_eq!(tick(2.5e6, 0.0, 6), "2.5e6");
        assert_eq!(Axis::Linear(0.0, 400.0).ticks(6)(&-1e-17), "0");
        assert_eq!(Axis::Log(1.0, 10.0).ticks(6)(&1e-17), "1e-17");
    }
}
