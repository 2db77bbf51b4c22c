//! The sweep's plots (`sweep.png`, `sweep.svg`), drawn with `plotters`: one panel per metric
//! (SR, SPL, SoftSPL), the first swept parameter on the x axis, the 95% intervals as error bars,
//! one line per combination of the other parameters' values. The text is set in `DejaVu Sans`,
//! shipped with the crate (`assets/fonts`), so that a machine without fonts draws the same
//! picture.

use std::sync::OnceLock;

use anyhow::bail;
use plotters::coord::Shift;
use plotters::prelude::*;
use rememnav_geometry::ImageBuf;

use super::stats::Interval;
use super::sweep::{SweepReport, SweepRow, axis_value, value_label};

/// The picture's size (pixels; the SVG's user units).
const SIZE: (u32, u32) = (1500, 560);
const FONT: &str = "sans-serif";
const FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Line colours (Okabe–Ito, readable with the common colour-vision deficiencies), cycled.
const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// A metric of the panels: its name and how to read it and its interval from a row.
struct Metric {
    name: &'static str,
    value: fn(&SweepRow) -> (f64, Option<Interval>),
}

const METRICS: [Metric; 3] = [
    Metric { name: "SR", value: |r| (r.row.sr, r.row.sr_ci95) },
    Metric { name: "SPL", value: |r| (r.row.spl, r.row.spl_ci95) },
    Metric { name: "SoftSPL", value: |r| (r.row.soft_spl, r.row.soft_spl_ci95) },
];

/// One line: the rows sharing the values of every parameter but the first, by x.
struct Line<'a> {
    label: String,
    rows: Vec<(f64, &'a SweepRow)>,
}

fn lines(report: &SweepReport) -> Vec<Line<'_>> {
    let mut out: Vec<Line<'_>> = Vec::new();
    for row in &report.rows {
        let Some(first) = row.values.first() else { continue };
        let label = row.values[1..]
            .iter()
            .map(|v| format!("{}={}", v.name, value_label(&v.value)))
            .collect::<Vec<_>>()
            .join(", ");
        let x = axis_value(&first.value);
        match out.iter_mut().find(|l| l.label == label) {
            Some(line) => line.rows.push((x, row)),
            None => out.push(Line { label, rows: vec![(x, row)] }),
        }
    }
    for line in &mut out {
        line.rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

fn register_font() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if !ok {
        bail!("the plots' font (DejaVu Sans) did not load");
    }
    Ok(())
}

/// Draws the report's plots and writes them as PNG and SVG.
///
/// # Errors
/// A drawing or writing failure.
pub(crate) fn write_sweep_plots(
    report: &SweepReport,
    png: &std::path::Path,
    svg: &std::path::Path,
) -> anyhow::Result<()> {
    register_font()?;
    let (w, h) = SIZE;
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        draw(&root, report).map_err(|e| anyhow::anyhow!("drawing {}: {e}", png.display()))?;
        root.present().map_err(|e| anyhow::anyhow!("drawing {}: {e}", png.display()))?;
    }
    let rgb: Vec<[u8; 3]> = pixels.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    let image = ImageBuf::from_vec(w, h, rgb)?;
    rememnav_sim::format::write_atomically(png, &crate::output::rgb_png(&image)?)?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw(&root, report).map_err(|e| anyhow::anyhow!("drawing {}: {e}", svg.display()))?;
        root.present().map_err(|e| anyhow::anyhow!("drawing {}: {e}", svg.display()))?;
    }
    rememnav_sim::format::write_atomically(svg, text.as_bytes())?;
    Ok(())
}

/// `[lo, hi]` padded by a fraction of its width (a unit around a single value).
fn padded(lo: f64, hi: f64, fraction: f64) -> (f64, f64) {
    let width = hi - lo;
    if width <= f64::EPSILON * hi.abs().max(1.0) {
        let pad = (hi.abs() * 0.1).max(0.5);
        return (lo - pad, hi + pad);
    }
    (lo - width * fraction, hi + width * fraction)
}

/// A tick label: at most six decimals, no trailing zeros (`1`, `0.05`).
fn tick(value: f64) -> String {
    let text = format!("{value:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0".to_owned() } else { text.to_owned() }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    report: &SweepReport,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let lines = lines(report);
    // The legend (the same for every panel) is laid out in rows under the title.
    let mut legend: Vec<(i32, i32, usize)> = Vec::new();
    let (mut lx, mut ly) = (24i32, 76i32);
    for (i, line) in lines.iter().enumerate().filter(|(_, l)| !l.label.is_empty()) {
        let width = 40 + 8 * i32::try_from(line.label.chars().count()).unwrap_or(200);
        if lx + width > i32::try_from(SIZE.0).unwrap_or(i32::MAX) - 24 && lx > 24 {
            (lx, ly) = (24, ly + 22);
        }
        legend.push((lx, ly, i));
        lx += width + 16;
    }
    let header = if legend.is_empty() { 78 } else { ly + 28 };
    let (top, body) = root.split_vertically(header);
    let x_name = report.params.first().map_or("", String::as_str);
    let mut title = format!("rememnav sweep of {x_name}");
    if report.params.len() > 1 {
        title = format!("{title} (lines: {})", report.params[1..].join(", "));
    }
    if !report.complete {
        title.push_str(" — incomplete");
    }
    top.draw(&Text::new(title, (24, 14), (FONT, 24).into_font().color(&BLACK)))?;
    let note = format!("{}; points: means, bars: 95% intervals", report.produced_by);
    top.draw(&Text::new(note, (24, 48), (FONT, 16).into_font().color(&RGBColor(60, 60, 60))))?;
    for &(x, y, i) in &legend {
        let colour = COLOURS[i % COLOURS.len()];
        top.draw(&PathElement::new(vec![(x, y + 8), (x + 28, y + 8)], colour.stroke_width(3)))?;
        top.draw(&Circle::new((x + 14, y + 8), 4, colour.filled()))?;
        let text = (FONT, 15).into_font().color(&BLACK);
        top.draw(&Text::new(lines[i].label.clone(), (x + 36, y), text))?;
    }
    let xs = || lines.iter().flat_map(|l| l.rows.iter().map(|(x, _)| *x));
    let (x_lo, x_hi) =
        padded(xs().fold(f64::INFINITY, f64::min), xs().fold(f64::NEG_INFINITY, f64::max), 0.06);
    // Neighbouring lines' bars are set a little apart so that they do not hide each other.
    let shift = (x_hi - x_lo) * 0.012;
    let panels = body.split_evenly((1, METRICS.len()));
    for (panel, metric) in panels.iter().zip(&METRICS) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (_, row) in lines.iter().flat_map(|l| &l.rows) {
            let (v, ci) = (metric.value)(row);
            let [a, b] = ci.unwrap_or([v, v]);
            lo = lo.min(a.min(v));
            hi = hi.max(b.max(v));
        }
        let (y_lo, y_hi) = padded(lo, hi, 0.08);
        let (y_lo, y_hi) = (y_lo.max(0.0), y_hi.min(1.0));
        let mut chart = ChartBuilder::on(panel)
            .caption(metric.name, (FONT, 22))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(58)
            .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)?;
        chart
            .configure_mesh()
            .x_desc(x_name)
            .y_desc(metric.name)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .light_line_style(TRANSPARENT)
            .bold_line_style(RGBColor(225, 225, 225))
            .x_label_formatter(&|x| tick(*x))
            .y_label_formatter(&|y| tick(*y))
            .draw()?;
        let count = lines.len();
        for (i, line) in lines.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            #[allow(clippy::cast_precision_loss, reason = "a handful of lines")]
            let dx = (i as f64 - (count as f64 - 1.0) / 2.0) * shift;
            let points: Vec<(f64, f64, [f64; 2])> = line
                .rows
                .iter()
                .map(|(x, row)| {
                    let (v, ci) = (metric.value)(row);
                    (x + dx, v, ci.unwrap_or([v, v]))
                })
                .collect();
            chart.draw_series(LineSeries::new(
                points.iter().map(|&(x, v, _)| (x, v)),
                colour.stroke_width(2),
            ))?;
            chart.draw_series(points.iter().map(|&(x, v, [a, b])| {
                ErrorBar::new_vertical(x, a, v, b, colour.stroke_width(2), 10)
            }))?;
            chart.draw_series(
                points.iter().map(|&(x, v, _)| Circle::new((x, v), 4, colour.filled())),
            )?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::sweep::CellValue;

    fn row(k: u64, tau: f64, sr: f64) -> SweepRow {
        SweepRow {
            cell: format!("k={k}__tau={tau}"),
            values: vec![
                CellValue { name: "memory_capacity".into(), value: k.into() },
                CellValue { name: "tau_theta_deg".into(), value: tau.into() },
            ],
            row: crate::eval::Row {
                episodes: 100,
                sr,
                sr_ci95: Some([sr - 0.1, sr + 0.1]),
                spl: sr / 2.0,
                spl_ci95: Some([sr / 2.0 - 0.05, sr / 2.0 + 0.05]),
                soft_spl: sr / 1.5,
                soft_spl_ci95: None,
                dtg: None,
                unreachable: 0,
            },
            errors: 0,
            complete: true,
            run_dir: String::new(),
        }
    }

    #[test]
    fn lines_group_the_rows_by_the_other_parameters_sorted_by_x() {
        let report = SweepReport {
            produced_by: "reasoner oracle".into(),
            protocol: String::new(),
            params: vec!["memory_capacity".into(), "tau_theta_deg".into()],
            complete: true,
            rows: vec![row(5, 20.0, 0.5), row(1, 20.0, 0.4), row(5, 40.0, 0.6), row(1, 40.0, 0.3)],
        };
        let lines = lines(&report);
        let labels: Vec<&str> = lines.iter().map(|l| l.label.as_str()).collect();
        assert_eq!(labels, ["tau_theta_deg=20", "tau_theta_deg=40"]);
        let xs: Vec<f64> = lines[1].rows.iter().map(|(x, _)| *x).collect();
        assert_eq!(xs, [1.0, 5.0]);
        assert_eq!(lines[1].rows[0].1.row.sr, 0.3);
    }

    #[test]
    fn plots_are_written_as_png_and_svg_with_their_text() {
        let dir = tempfile::tempdir().unwrap();
        let report = SweepReport {
            produced_by: "reasoner oracle (oracle/default), tagger oracle".into(),
            protocol: String::new(),
            params: vec!["memory_capacity".into(), "tau_theta_deg".into()],
            complete: false,
            rows: vec![row(1, 20.0, 0.4), row(5, 20.0, 0.5), row(1, 40.0, 0.3)],
        };
        let (png, svg) = (dir.path().join("s.png"), dir.path().join("s.svg"));
        write_sweep_plots(&report, &png, &svg).unwrap();
        let image = image::open(&png).unwrap().to_rgb8();
        assert_eq!(image.dimensions(), SIZE);
        // Something was drawn in every panel: not a blank page.
        let dark = image.pixels().filter(|p| p.0.iter().all(|&c| c < 100)).count();
        assert!(dark > 5_000, "{dark} dark pixels");
        let text = std::fs::read_to_string(&svg).unwrap();
        for needle in ["SoftSPL", "memory_capacity", "tau_theta_deg=40", "incomplete", "<svg"] {
            assert!(text.contains(needle), "{needle} missing from the SVG");
        }
        // A single cell (one x value) draws too.
        let one = SweepReport { rows: vec![row(1, 20.0, 0.4)], ..report };
        write_sweep_plots(&one, &png, &svg).unwrap();
    }
}
