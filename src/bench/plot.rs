//! The Pareto plot of the accuracy benchmark: error against time, log-log, one colour per
//! scene, each scene's Pareto front joined by a line.

use super::accuracy::Report;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Why the plot was not drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{}: nothing to plot", .0.display())]
    Empty(PathBuf),
    #[error("drawing {}: {source}", path.display())]
    Draw {
        path: PathBuf,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

fn draw_error(path: &Path, e: impl std::error::Error + Send + Sync + 'static) -> PlotError {
    PlotError::Draw {
        path: path.to_path_buf(),
        source: Box::new(e),
    }
}

/// The font the plot's text uses: the one egui ships, so no system font is needed.
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // A malformed built-in font would only lose the labels; drawing reports that.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// Smallest error drawn: the log axis cannot show 0.
const ERROR_FLOOR: f64 = 1e-5;

pub fn pareto_png(report: &Report, path: &Path) -> Result<(), PlotError> {
    register_font();
    let err = |e| draw_error(path, e);
    let points: Vec<_> = report
        .rows
        .iter()
        .filter(|r| r.setting != "reference")
        .map(|r| (r.timing.best_ms(), r.error.dssim.max(ERROR_FLOOR)))
        .collect();
    if points.is_empty() {
        return Err(PlotError::Empty(path.to_path_buf()));
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in &points {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let root = BitMapBackend::new(path, (1100, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let caption = format!(
        "Error vs frame time, {}x{} ({})",
        report.options.width,
        report.options.height,
        report.timing_source()
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(
            (x0 * 0.7..x1 * 1.4).log_scale(),
            (y0 * 0.6..y1 * 1.6).log_scale(),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time per frame (ms)")
        .y_desc("error: 1 - SSIM against the reference")
        .label_style(("sans-serif", 16))
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v| {
            if *v >= 1.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.2}")
            }
        })
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(err)?;
    // Matplotlib's tab10: a colour for each scene (the benchmark has eight).
    let colours = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(188, 189, 34),
        RGBColor(127, 127, 127),
    ];
    for (i, bench) in report.scenes.iter().enumerate() {
        let colour = colours[i % colours.len()];
        let rows: Vec<_> = report
            .rows
            .iter()
            .filter(|r| r.scene == bench.name && r.setting != "reference")
            .collect();
        chart
            .draw_series(rows.iter().map(|r| {
                Circle::new(
                    (r.timing.best_ms(), r.error.dssim.max(ERROR_FLOOR)),
                    5,
                    colour.filled(),
                )
            }))
            .map_err(err)?
            // The scene's name only: its description heads its table beside the plot.
            .label(bench.name)
            .legend(move |(x, y)| Circle::new((x, y), 5, colour.filled()));
        chart
            .draw_series(rows.iter().map(|r| {
                Text::new(
                    r.setting.clone(),
                    (r.timing.best_ms(), r.error.dssim.max(ERROR_FLOOR)),
                    ("sans-serif", 13).into_font().color(&colour),
                )
            }))
            .map_err(err)?;
        let front: Vec<_> = report
            .pareto(bench.name)
            .iter()
            .map(|r| (r.timing.best_ms(), r.error.dssim.max(ERROR_FLOOR)))
            .collect();
        chart
            .draw_series(LineSeries::new(front, colour.stroke_width(2)))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
