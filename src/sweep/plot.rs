//! The error-against-time plot of a sweep (plotters, log-log), written as a PNG.
//!
//! Text needs a font. plotters' usual font path (font-kit) links fontconfig and freetype,
//! which a build machine may lack, so text goes through its pure-Rust `ab_glyph` renderer
//! with a TrueType font read at run time: `MANYLIGHT_FONT` if set (`none` disables text),
//! else the first of [`FONT_PATHS`] that exists (Debian: `fonts-dejavu-core`). Without a
//! font the plot is still drawn — curves, markers, grid — but has no text, and
//! [`error_vs_time_png`] says so; the CSV next to it carries the numbers.

use crate::film::{stage_rgb8_png, FilmError};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// Fonts tried in order when `MANYLIGHT_FONT` is unset.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/Library/Fonts/Arial.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Registers a font as plotters' `sans-serif` once per process; whether one is available.
fn font_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let candidates: Vec<String> = match std::env::var("MANYLIGHT_FONT") {
            Ok(v) if v == "none" || v.is_empty() => vec![],
            Ok(v) => vec![v],
            Err(_) => FONT_PATHS.iter().map(|s| s.to_string()).collect(),
        };
        for path in candidates {
            if let Ok(bytes) = std::fs::read(&path) {
                // plotters keeps fonts for the whole process; leaking one file is the price.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// One method's curve: `(time in s, error, Pareto-optimal, knob value label)` per run.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, bool, String)>,
}

const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Plot size in pixels.
pub const SIZE: (u32, u32) = (960, 640);

/// Draws `series` on log-log axes (x: time in seconds, y: `y_label`), each curve in
/// the given order with a marker per run, Pareto-optimal runs ringed in black, each marker labelled
/// with its knob value. Points with error ≤ 0 (the reference itself) cannot sit on a log
/// axis: they are drawn as a dashed vertical line at their time. Stages the PNG in `out`;
/// returns whether text (title, axes, legend) could be drawn (see the module docs).
pub fn error_vs_time_png(
    out: &mut crate::output::Outputs,
    path: &Path,
    title: &str,
    y_label: &str,
    series: &[Series],
) -> Result<bool, FilmError> {
    error_vs_time_png_with(
        out,
        path,
        title,
        "solver time",
        y_label,
        series,
        SeriesLabelPosition::LowerLeft,
    )
}

/// [`error_vs_time_png`] with another x-axis description (seconds, log scale) and legend
/// corner.
pub fn error_vs_time_png_with(
    out: &mut crate::output::Outputs,
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    legend: SeriesLabelPosition,
) -> Result<bool, FilmError> {
    let text = font_available();
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let labels = (x_label, y_label);
    draw(&mut buf, title, labels, series, text, legend).map_err(|e| FilmError::Invalid {
        path: path.to_path_buf(),
        reason: format!("cannot draw the plot: {e}"),
    })?;
    stage_rgb8_png(out, path, w as usize, h as usize, buf)?;
    Ok(text)
}

/// `[lo, hi]` padded by a factor on each side, for a log axis; a default for no data.
fn log_range(values: impl Iterator<Item = f64>, default: (f64, f64)) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        default
    } else {
        (lo / 1.6, hi * 1.6)
    }
}

/// A tick label: `0.005`, `0.1`, `2`, `10`, `1e-5`.
fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e4).contains(&a) {
        return format!("{v:.0e}");
    }
    // Three significant digits, trailing zeros dropped.
    let digits = (2 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn draw(
    buf: &mut [u8],
    title: &str,
    (x_label, y_label): (&str, &str),
    series: &[Series],
    text: bool,
    legend: SeriesLabelPosition,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(buf, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let all = || series.iter().flat_map(|s| s.points.iter());
    let (x0, x1) = log_range(all().map(|p| p.0), (0.1, 10.0));
    let (y0, y1) = log_range(all().map(|p| p.1), (1e-4, 1.0));

    let mut builder = ChartBuilder::on(&root);
    builder.margin(20);
    if text {
        builder
            .caption(title, ("sans-serif", 22))
            .x_label_area_size(50)
            .y_label_area_size(80);
    }
    let mut chart = builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    let mut mesh = chart.configure_mesh();
    if text {
        // Few tick labels (plotters' log axis otherwise labels every 1..9 × 10^k, and
        // 9 and 10 overlap), printed compactly.
        mesh.x_desc(format!("{x_label} (s, log scale)"))
            .y_desc(format!("{y_label} (log scale)"))
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17));
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw()?;

    for (i, s) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        // In the caller's order (a sweep's knob order: least to most accurate).
        let (on_axis, zero): (Vec<_>, Vec<_>) = s.points.iter().partition(|p| p.1 > 0.0);
        let line = chart.draw_series(LineSeries::new(
            on_axis.iter().map(|p| (p.0, p.1)),
            colour.stroke_width(2),
        ))?;
        if text {
            line.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2))
            });
        }
        chart.draw_series(
            on_axis
                .iter()
                .map(|p| Circle::new((p.0, p.1), 5, colour.filled())),
        )?;
        chart.draw_series(
            on_axis
                .iter()
                .filter(|p| p.2)
                .map(|p| Circle::new((p.0, p.1), 9, BLACK.stroke_width(2))),
        )?;
        if text {
            chart.draw_series(on_axis.iter().map(|p| {
                EmptyElement::at((p.0, p.1))
                    + Text::new(p.3.clone(), (8, -18), ("sans-serif", 13).into_font())
            }))?;
        }
        for p in zero {
            chart.draw_series(DashedLineSeries::new(
                [(p.0, y0), (p.0, y1)],
                8,
                5,
                colour.stroke_width(2),
            ))?;
            if text {
                chart.draw_series(std::iter::once(
                    EmptyElement::at((p.0, y1))
                        + Text::new(
                            format!("{} at {}: the reference (error 0)", s.label, p.3),
                            (-260, 8),
                            ("sans-serif", 13).into_font(),
                        ),
                ))?;
            }
        }
    }
    if text {
        // A legend entry for the Pareto ring.
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label("Pareto-optimal (no run is both faster and more accurate)")
            .legend(|(x, y)| Circle::new((x + 12, y), 7, BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(legend)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn tick_labels_are_compact() {
        assert_eq!(tick(0.005), "0.005");
        assert_eq!(tick(0.1), "0.1");
        assert_eq!(tick(2.0), "2");
        assert_eq!(tick(10.0), "10");
        assert_eq!(tick(0.0123), "0.0123");
        assert_eq!(tick(1e-5), "1e-5");
    }
}
