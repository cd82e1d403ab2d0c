//! The PNG figures of `qcar spectra`, rendered in memory (plotters' bitmap backend, encoded with
//! the `png` crate) so that nothing is written before every figure is ready.
//!
//! Text uses DejaVu Sans embedded in the binary by the `dejavu` crate (Bitstream Vera / DejaVu
//! licence, permissive), drawn by plotters' `ab_glyph` rasterizer: no system font library or font
//! file is needed at build or run time.
//!
//! Figures: `psd.png` (input and output PSDs, log scale, one panel each), `coherence.png`,
//! `transfer.png` (|H1| and |H2|, log scale, peaks marked), `phase.png` (H1, degrees) and
//! `xcorr.png` (normalized cross-correlation against lag). Undefined values are gaps.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::report::Analysis;
use super::SpectraError;

const WIDTH: u32 = 1000;
const PANEL_HEIGHT: u32 = 450;
const FONT: &str = "sans-serif";

/// The y axis of a panel.
#[derive(Clone, Copy)]
enum Scale {
    Linear(f64, f64),
    Log(f64, f64),
}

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
    y: Scale,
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
    register_font()?;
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
        y: log_range(values.iter().map(|&v| Some(v))),
        series: vec![Series {
            label: name.to_string(),
            color,
            points: pair(&some(values)),
        }],
        markers: vec![],
        legend_below: false,
    };
    let h_range = log_range(a.h1_magnitude.iter().chain(&a.h2_magnitude).copied());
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
    let phase_range = linear_range(a.h1_phase_deg.iter().copied());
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
                y: Scale::Linear(0.0, 1.05),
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
                y: Scale::Linear(-1.05, 1.05),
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

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` (once per process).
fn register_font() -> Result<(), SpectraError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(SpectraError::Output(
            "the embedded DejaVu Sans font could not be loaded".into(),
        ))
    }
}

/// A log axis over the positive finite values, at most 12 decades below the largest.
fn log_range(values: impl Iterator<Item = Option<f64>>) -> Scale {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.flatten().filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi <= 0.0 {
        return Scale::Log(0.1, 10.0);
    }
    let lo = lo.max(hi * 1e-12);
    if lo >= hi {
        Scale::Log(hi / 10.0, hi * 10.0)
    } else {
        Scale::Log(lo / 1.5, hi * 1.5)
    }
}

/// A linear axis over the finite values with a 5 % margin.
fn linear_range(values: impl Iterator<Item = Option<f64>>) -> Scale {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.flatten().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo >= hi {
        let c = if lo.is_finite() { lo } else { 0.0 };
        return Scale::Linear(c - 1.0, c + 1.0);
    }
    let margin = 0.05 * (hi - lo);
    Scale::Linear(lo - margin, hi + margin)
}

/// A tick label: values within 1e-9 of the axis span from 0 are "0"; otherwise the value
/// rounded to 6 significant digits in its shortest form (exponent form outside 1e-3 ..< 1e5).
fn tick(v: f64, span: f64) -> String {
    if v == 0.0 || v.abs() < 1e-9 * span {
        return "0".into();
    }
    let rounded: f64 = format!("{v:.5e}").parse().unwrap_or(v);
    if (1e-3..1e5).contains(&rounded.abs()) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// Panels stacked vertically into one RGB image, encoded as PNG.
fn render_png(panels: &[Panel]) -> Result<Vec<u8>, String> {
    let height = PANEL_HEIGHT * panels.len() as u32;
    let mut rgb = vec![0u8; (WIDTH * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
            match panel.y {
                Scale::Linear(lo, hi) => draw_panel(area, panel, lo..hi)?,
                Scale::Log(lo, hi) => draw_panel(area, panel, (lo..hi).log_scale())?,
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut png_bytes, WIDTH, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(&rgb).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())?;
    }
    Ok(png_bytes)
}

/// One chart with its lines, legend and peak markers.
fn draw_panel<DB, Y>(area: &DrawingArea<DB, Shift>, panel: &Panel, y: Y) -> Result<(), String>
where
    DB: DrawingBackend,
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let x_span = (panel.x.1 - panel.x.0).abs();
    let y_span = match panel.y {
        Scale::Linear(lo, hi) => (hi - lo).abs(),
        Scale::Log(..) => 0.0,
    };
    let x_ticks = move |v: &f64| tick(*v, x_span);
    let y_ticks = move |v: &f64| tick(*v, y_span);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(panel.x.0..panel.x.1, y)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_desc.as_str())
        .y_desc(panel.y_desc.as_str())
        .x_label_formatter(&x_ticks)
        .y_label_formatter(&y_ticks)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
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
                let color = series.color;
                drawn.label(series.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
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
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(if panel.legend_below {
            SeriesLabelPosition::LowerRight
        } else {
            SeriesLabelPosition::UpperRight
        })
        .draw()
        .map_err(e)?;
    Ok(())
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
