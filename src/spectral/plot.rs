//! The PNG figures of `qcar spectra`, rendered in memory by the shared [`crate::plot`] so that
//! nothing is written before every figure is ready.
//!
//! Figures: `psd.png` (input and output PSDs, log scale, one panel each), `coherence.png`,
//! `transfer.png` (|H1| and |H2|, log scale, peaks marked), `phase.png` (H1, degrees) and
//! `xcorr.png` (normalized cross-correlation against lag). Undefined values are gaps.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::report::Analysis;
use super::SpectraError;
use crate::plot::{
    draw_legend, framed_chart, line_legend, linear_axis, log_axis, marker_legend, render_grid,
    Axis, AxisLabels, Frame,
};

const WIDTH: u32 = 1000;
const PANEL_HEIGHT: u32 = 450;
const FRAME: Frame = Frame {
    caption: 18,
    margin: 12,
    x_label_area: 45,
    y_label_area: 80,
    labels: 14,
    axis_desc: 15,
};
/// Significant digits of the tick labels.
const TICK_DIGITS: usize = 6;
/// A log axis spans at most this many decades below its largest value.
const LOG_DECADES: f64 = 12.0;

/// One line of a panel; `None` points are gaps.
struct Series {
    label: String,
    color: RGBColor,
    points: Vec<Option<(f64, f64)>>,
}

/// One chart.
struct Panel {
    title: String,
    x_desc: String,
    y_desc: String,
    x: (f64, f64),
    y: Axis,
    series: Vec<Series>,
    markers: Vec<(f64, f64)>,
    /// The legend in the lower right corner (else upper right).
    legend_below: bool,
}

/// Every figure as (file name, PNG bytes).
pub fn figures(
    a: &Analysis,
    input: &str,
    output: &str,
) -> Result<Vec<(String, Vec<u8>)>, SpectraError> {
    crate::plot::register_font().map_err(SpectraError::Output)?;
    let f = &a.spectra.frequency_hz;
    let f_max = f.last().copied().unwrap_or(1.0).max(f64::MIN_POSITIVE);
    let freq = (0.0, f_max);
    let subtitle = format!(
        "nperseg {}, overlap {}, {} averages, {} Hz",
        a.settings.nperseg, a.settings.overlap, a.spectra.averages, a.rate_hz
    );
    let pair = |values: &[Option<f64>]| -> Vec<Option<(f64, f64)>> {
        f.iter()
            .zip(values)
            .map(|(&f, v)| v.map(|v| (f, v)))
            .collect()
    };
    let some = |values: &[f64]| values.iter().map(|&v| Some(v)).collect::<Vec<_>>();
    let psd_panel = |name: &str, values: &[f64], color: RGBColor| Panel {
        title: format!("PSD of {name} ({subtitle})"),
        x_desc: "frequency [Hz]".into(),
        y_desc: format!("G [{}/Hz]", squared(&unit_of(name))),
        x: freq,
        y: log_axis(values.iter().copied(), LOG_DECADES),
        series: vec![Series {
            label: name.to_string(),
            color,
            points: pair(&some(values)),
        }],
        markers: vec![],
        legend_below: false,
    };
    let h_range = log_axis(
        a.h1_magnitude
            .iter()
            .chain(&a.h2_magnitude)
            .flatten()
            .copied(),
        LOG_DECADES,
    );
    let lags = &a.xcorr.lag_s;
    let lag_range = (
        lags.first().copied().unwrap_or(-1.0),
        lags.last().copied().unwrap_or(1.0),
    );
    let lag_range = if lag_range.0 < lag_range.1 {
        lag_range
    } else {
        (-1.0, 1.0)
    };
    let phase_range = linear_axis(a.h1_phase_deg.iter().flatten().copied());
    let figures = vec![
        (
            "psd.png",
            vec![
                psd_panel(input, &a.spectra.gxx, BLUE),
                psd_panel(output, &a.spectra.gyy, RED),
            ],
        ),
        (
            "coherence.png",
            vec![Panel {
                title: format!("Ordinary coherence {input} → {output} ({subtitle})"),
                x_desc: "frequency [Hz]".into(),
                y_desc: "γ² [-]".into(),
                x: freq,
                y: Axis::Linear(0.0, 1.05),
                series: vec![Series {
                    label: "γ²".into(),
                    color: BLUE,
                    points: pair(&a.coherence),
                }],
                markers: vec![],
                legend_below: false,
            }],
        ),
        (
            "transfer.png",
            vec![Panel {
                title: format!("Transfer function {input} → {output} ({subtitle})"),
                x_desc: "frequency [Hz]".into(),
                y_desc: format!(
                    "|H| [{} / {}]",
                    grouped(&unit_of(output)),
                    grouped(&unit_of(input))
                ),
                x: freq,
                y: h_range,
                series: vec![
                    Series {
                        label: "|H1| = |Gxy| / Gxx".into(),
                        color: BLUE,
                        points: pair(&a.h1_magnitude),
                    },
                    Series {
                        label: "|H2| = Gyy / |Gxy|".into(),
                        color: RED,
                        points: pair(&a.h2_magnitude),
                    },
                ],
                markers: a
                    .peaks
                    .iter()
                    .map(|p| (p.frequency_hz, p.magnitude))
                    .collect(),
                legend_below: true,
            }],
        ),
        (
            "phase.png",
            vec![Panel {
                title: format!("Phase of H1, {input} → {output} ({subtitle})"),
                x_desc: "frequency [Hz]".into(),
                y_desc: "phase [deg]".into(),
                x: freq,
                y: phase_range,
                series: vec![Series {
                    label: "∠H1 (unwrapped)".into(),
                    color: BLUE,
                    points: pair(&a.h1_phase_deg),
                }],
                markers: vec![],
                legend_below: false,
            }],
        ),
        (
            "xcorr.png",
            vec![Panel {
                title: format!(
                    "Normalized cross-correlation {input} → {output} (positive lag: {output} follows)"
                ),
                x_desc: "lag [s]".into(),
                y_desc: "r [-]".into(),
                x: lag_range,
                y: Axis::Linear(-1.05, 1.05),
                series: vec![Series {
                    label: "r(τ)".into(),
                    color: BLUE,
                    points: lags
                        .iter()
                        .zip(&a.xcorr.r)
                        .map(|(&t, r)| r.map(|r| (t, r)))
                        .collect(),
                }],
                markers: vec![],
                legend_below: false,
            }],
        ),
    ];
    figures
        .into_iter()
        .map(|(name, panels)| {
            render_png(&panels)
                .map(|png| (name.to_string(), png))
                .map_err(|e| SpectraError::Output(format!("rendering {name}: {e}")))
        })
        .collect()
}

/// The SI unit of a column of the project's time series (model.md, diagnosis.md), else a
/// placeholder naming the column.
fn unit_of(column: &str) -> String {
    let unit = match column {
        "road_height" | "body_pos" | "wheel_pos" | "susp_travel" | "tire_compression" => "m",
        "road_velocity" | "body_vel" | "wheel_vel" => "m/s",
        "body_accel" | "wheel_accel" => "m/s²",
        "actuator_force" | "spring_force" | "damper_force" | "tire_force" | "susp_force" => "N",
        _ => return format!("{column} unit"),
    };
    unit.to_string()
}

/// `unit`, parenthesized where it is compound.
fn grouped(unit: &str) -> String {
    if unit.contains(['/', ' ']) {
        format!("({unit})")
    } else {
        unit.to_string()
    }
}

/// `unit` squared.
fn squared(unit: &str) -> String {
    format!("{}²", grouped(unit))
}

/// Panels stacked vertically into one image, encoded as PNG.
fn render_png(panels: &[Panel]) -> Result<Vec<u8>, String> {
    let grid = (panels.len(), 1);
    render_grid(
        panels,
        grid,
        (WIDTH, PANEL_HEIGHT),
        |area, panel| match panel.y {
            Axis::Linear(lo, hi) => draw_panel(area, panel, lo..hi),
            Axis::Log(lo, hi) => draw_panel(area, panel, (lo..hi).log_scale()),
        },
    )
}

/// One chart with its lines, legend and peak markers.
fn draw_panel<DB, Y>(area: &DrawingArea<DB, Shift>, panel: &Panel, y: Y) -> Result<(), String>
where
    DB: DrawingBackend,
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let x_ticks = Axis::Linear(panel.x.0, panel.x.1).ticks(TICK_DIGITS);
    let y_ticks = panel.y.ticks(TICK_DIGITS);
    let labels = AxisLabels {
        x_desc: &panel.x_desc,
        y_desc: &panel.y_desc,
        x_ticks: &x_ticks,
        y_ticks: &y_ticks,
    };
    let x = panel.x.0..panel.x.1;
    let mut chart = framed_chart(area, &FRAME, &panel.title, &labels, x, y)?;
    for series in &panel.series {
        let style = ShapeStyle::from(&series.color).stroke_width(2);
        let mut first = true;
        for run in series.points.split(Option::is_none) {
            let points: Vec<(f64, f64)> = run.iter().flatten().copied().collect();
            if points.is_empty() {
                continue;
            }
            let drawn = chart
                .draw_series(LineSeries::new(points, style))
                .map_err(e)?;
            if first {
                drawn
                    .label(series.label.as_str())
                    .legend(line_legend(series.color, 2));
                first = false;
            }
        }
    }
    if !panel.markers.is_empty() {
        chart
            .draw_series(
                panel
                    .markers
                    .iter()
                    .map(|&p| Circle::new(p, 5, BLACK.stroke_width(2))),
            )
            .map_err(e)?
            .label("peaks")
            .legend(marker_legend);
    }
    draw_legend(&mut chart, FRAME.labels, panel.legend_below)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectral::report::analyse;
    use crate::spectral::testutil::{biquad, white_noise};
    use crate::spectral::WelchSettings;

    #[test]
    fn renders_every_figure_as_png() {
        let x = white_noise(20_000, 41);
        let y = biquad([0.1, 0.0, 0.0], [-1.8, 0.9], &x);
        let a = analyse(&x, &y, 100.0, WelchSettings::default(), 2.0).unwrap();
        let figs = figures(&a, "road_height", "body_accel").unwrap();
        let names: Vec<&str> = figs.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "psd.png",
                "coherence.png",
                "transfer.png",
                "phase.png",
                "xcorr.png"
            ]
        );
        for (name, png) in &figs {
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
            assert!(png.len() > 10_000, "{name}: {} bytes", png.len());
        }
    }

    #[test]
    fn tick_labels_are_short() {
        let tick = |v: f64, span: f64| Axis::Linear(0.0, span).ticks(TICK_DIGITS)(&v);
        assert_eq!(tick(9.999999999e-5, 0.0), "1e-4");
        assert_eq!(tick(200.0, 400.0), "200");
        assert_eq!(tick(-1e-17, 400.0), "0");
        assert_eq!(tick(0.25, 1.0), "0.25");
        assert_eq!(tick(2.5e6, 0.0), "2.5e6");
    }

    #[test]
    fn known_columns_have_units() {
        assert_eq!(squared(&unit_of("body_accel")), "(m/s²)²");
        assert_eq!(squared(&unit_of("road_height")), "m²");
        assert_eq!(squared(&unit_of("x")), "(x unit)²");
    }
}
