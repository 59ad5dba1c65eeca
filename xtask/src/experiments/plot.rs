//! Drawing the report's figures (plotters): line/scatter charts, grouped
//! bars and a heat map, each written as PNG (800x500) and SVG. The summaries
//! describe the figures as data ([`Figure`]); this module only draws them.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::ExpError;
use omnimpc_testbench::experiments::report::{Chart, Figure, HeatMap, Labels, Series};

const SIZE: (u32, u32) = (800, 500);
const FONT: &str = "sans-serif";

/// The font all plot text is drawn with, shipped in the repository
/// (`data/fonts/`, licence next to it) so that rendering text needs no
/// system font library (plotters' `ab_glyph` path, pure Rust).
const FONT_FILE: &[u8] = include_bytes!("../../../data/fonts/DejaVuSans.ttf");

/// Register the shipped font as [`FONT`] with plotters (once per process;
/// later calls return the first call's result). Every drawing function
/// calls it, so text is never drawn before the font is known.
pub fn register_fonts() -> Result<(), ExpError> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, FONT_FILE).is_ok());
    if ok {
        Ok(())
    } else {
        Err("plot: data/fonts/DejaVuSans.ttf is not a valid font file".into())
    }
}

/// A qualitative palette (readable on white, distinguishable in print).
const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The `i`-th colour of the palette.
pub fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

fn err<E: std::fmt::Display>(e: E) -> ExpError {
    format!("plot: {e}").into()
}

fn range(values: impl Iterator<Item = f64>, include_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    let span = (hi - lo).max(1e-9);
    let pad = 0.06 * span;
    (lo - pad, hi + pad)
}

fn write_both(
    plot_dir: &Path,
    labels: &Labels,
    draw: impl Fn(DrawingArea<BitMapBackend, Shift>) -> Result<(), ExpError>,
    draw_svg: impl Fn(DrawingArea<SVGBackend, Shift>) -> Result<(), ExpError>,
) -> Result<(), ExpError> {
    register_fonts()?;
    std::fs::create_dir_all(plot_dir)
        .map_err(|e| format!("creating {}: {e}", plot_dir.display()))?;
    let png = plot_dir.join(format!("{}.png", labels.file));
    let svg = plot_dir.join(format!("{}.svg", labels.file));
    draw(BitMapBackend::new(&png, SIZE).into_drawing_area())?;
    draw_svg(SVGBackend::new(&svg, SIZE).into_drawing_area())?;
    Ok(())
}

/// Draw `figure` into `plot_dir` as `<file>.png` and `<file>.svg`.
pub fn render(plot_dir: &Path, figure: &Figure) -> Result<(), ExpError> {
    let labels = &figure.labels;
    match &figure.chart {
        Chart::Lines {
            series,
            include_zero,
        } => write_both(
            plot_dir,
            labels,
            |a| draw_lines(a, labels, series, *include_zero),
            |a| draw_lines(a, labels, series, *include_zero),
        ),
        Chart::Bars { categories, series } => write_both(
            plot_dir,
            labels,
            |a| draw_bars(a, labels, categories, series),
            |a| draw_bars(a, labels, categories, series),
        ),
        Chart::Heat(map) => write_both(
            plot_dir,
            labels,
            |a| draw_heat(a, labels, map),
            |a| draw_heat(a, labels, map),
        ),
    }
}

/// A chart titled `title` on `root` over `x` by `y`, its y labels `y_area` px wide.
fn chart_on<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    y_area: u32,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, ExpError>
where
    DB::ErrorType: 'static,
{
    ChartBuilder::on(root)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x, y)
        .map_err(err)
}

/// Draw the series' legend in the upper right corner and present `root`.
fn legend_and_present<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), ExpError>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// The label of the category at axis position `v` (categories stand at
/// 0, 1, ...; empty between them and outside).
fn category_label(categories: &[String], v: f64) -> String {
    let i = v.round();
    if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < categories.len() {
        categories[i as usize].clone()
    } else {
        String::new()
    }
}

fn draw_lines<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    labels: &Labels,
    series: &[Series],
    include_zero: bool,
) -> Result<(), ExpError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let (x0, x1) = range(
        series.iter().flat_map(|s| s.points.iter().map(|p| p.0)),
        false,
    );
    let (y0, y1) = range(
        series.iter().flat_map(|s| s.points.iter().map(|p| p.1)),
        include_zero,
    );
    let mut chart = chart_on(&root, &labels.title, 70, x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(&labels.x)
        .y_desc(&labels.y)
        .label_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for (k, s) in series.iter().enumerate() {
        let c = color(k);
        let width = if s.reference { 1 } else { 2 };
        let style = if s.reference {
            c.mix(0.55).stroke_width(width)
        } else {
            c.stroke_width(width)
        };
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), style))
            .map_err(err)?
            .label(s.name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        if s.markers {
            chart
                .draw_series(
                    s.points
                        .iter()
                        .map(|&(x, y)| Circle::new((x, y), 4, c.filled())),
                )
                .map_err(err)?;
        }
    }
    legend_and_present(&mut chart, &root)
}

fn draw_bars<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    labels: &Labels,
    categories: &[String],
    series: &[(String, Vec<f64>)],
) -> Result<(), ExpError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let n = categories.len().max(1);
    let (y0, y1) = range(series.iter().flat_map(|s| s.1.iter().copied()), true);
    let y1 = y1 + 0.15 * (y1 - y0); // room for the legend
    let mut chart = chart_on(&root, &labels.title, 70, -0.5..(n as f64 - 0.5), y0..y1)?;
    let cats = categories.to_vec();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&move |x: &f64| category_label(&cats, *x))
        .x_desc(&labels.x)
        .y_desc(&labels.y)
        .label_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let m = series.len().max(1);
    let width = 0.8 / m as f64;
    for (j, (name, values)) in series.iter().enumerate() {
        let c = color(j);
        chart
            .draw_series(
                values
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .map(|(i, &v)| {
                        let x = i as f64 - 0.4 + j as f64 * width;
                        Rectangle::new([(x, 0.0), (x + width * 0.92, v)], c.filled())
                    }),
            )
            .map_err(err)?
            .label(name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
    }
    legend_and_present(&mut chart, &root)
}

fn heat_color(v: f64, max: f64) -> RGBColor {
    let t = (v / max.max(1e-9)).clamp(0.0, 1.0);
    // green -> yellow -> red
    let (r, g) = if t < 0.5 {
        (2.0 * t, 1.0)
    } else {
        (1.0, 2.0 * (1.0 - t))
    };
    RGBColor((60.0 + 195.0 * r) as u8, (60.0 + 160.0 * g) as u8, 80)
}

fn draw_heat<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    labels: &Labels,
    map: &HeatMap,
) -> Result<(), ExpError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let nc = map.cols.len().max(1);
    let nr = map.rows.len().max(1);
    let x = -0.5..(nc as f64 - 0.5);
    let mut chart = chart_on(&root, &labels.title, 80, x, -0.5..(nr as f64 - 0.5))?;
    let cols = map.cols.clone();
    let rows = map.rows.clone();
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nc * 2 + 1)
        .y_labels(nr * 2 + 1)
        .x_label_formatter(&move |x: &f64| category_label(&cols, *x))
        .y_label_formatter(&move |y: &f64| category_label(&rows, *y))
        .x_desc(&labels.x)
        .y_desc(&labels.y)
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    for (r, row) in map.cells.iter().enumerate() {
        for (c, cell) in row.iter().enumerate() {
            let (x, y) = (c as f64, r as f64);
            let (fill, text) = match cell {
                None => (RGBColor(230, 230, 230), "-".to_string()),
                Some(cell) if cell.failed => (RGBColor(40, 40, 40), "FALL".to_string()),
                Some(cell) => (
                    heat_color(cell.value, map.max_value),
                    format!("{:.1}", cell.value),
                ),
            };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.48, y - 0.48), (x + 0.48, y + 0.48)],
                    fill.filled(),
                )))
                .map_err(err)?;
            let color = if matches!(cell, Some(c) if c.failed) {
                WHITE
            } else {
                BLACK
            };
            chart
                .draw_series(std::iter::once(Text::new(
                    text,
                    (x - 0.25, y + 0.1),
                    (FONT, 13).into_font().color(&color),
                )))
                .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
