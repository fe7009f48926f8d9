//! Output stage: sweep plots (PNG and SVG) with plotters: a line chart of
//! J(s) for 1-D sweeps, several scenarios on one chart (the paper's
//! Fig. 10), and a heat map of J(s1, s2) for 2-D sweeps (Fig. 12).
//!
//! Text is drawn with DejaVu Sans, shipped in `assets/fonts` (its licence,
//! beside it, allows redistribution) and registered with plotters'
//! `ab_glyph` backend, so no system font library is needed. PNGs are
//! rendered into an RGB buffer and encoded with the `png` crate.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use std::path::Path;

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FONT: &str = "sans-serif";
const WIDTH_PX: u32 = 900;
const HEIGHT_PX: u32 = 600;

fn register_font() -> Result<(), String> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the bundled font could not be read".into())
    }
}

/// One curve: J (NaN where infeasible, left out) against the swept value.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// A grid of values, `z[i * y.len() + j]` at `(x[i], y[j])`, NaN where
/// infeasible (drawn grey).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid2 {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

/// Titles of a chart, and the units of its axes' values ("" for none).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Labels {
    pub title: String,
    pub x: String,
    pub y: String,
    pub x_unit: String,
    pub y_unit: String,
    /// Mark each series' least value (a sweep's optimum); off for charts
    /// whose values are not a cost.
    pub mark_least: bool,
    /// The name of the values in the legend ("" for J).
    pub value: String,
}

impl Labels {
    fn value_name(&self) -> &str {
        if self.value.is_empty() {
            "J"
        } else {
            &self.value
        }
    }
}

/// `v` in `unit` for a legend (`50 cm`, `0.25`): `v` is already in it.
fn with_unit(v: f64, unit: &str) -> String {
    let text = crate::units::show(v, "");
    if unit.is_empty() {
        text
    } else {
        format!("{text} {unit}")
    }
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut range: Option<(f64, f64)> = None;
    for v in values.filter(|v| v.is_finite()) {
        range = Some(match range {
            None => (v, v),
            Some((lo, hi)) => (lo.min(v), hi.max(v)),
        });
    }
    range
}

/// Widens a degenerate range so plotters can draw its axis.
fn padded((lo, hi): (f64, f64), fraction: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 {
        (lo - span * fraction, hi + span * fraction)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - d, hi + d)
    }
}

/// Tick labels that tell the ticks of `lo .. hi` apart: scientific
/// notation with as many mantissa decimals as the range needs (a nearly
/// flat J around 5.49e-4 gets `5.4912e-4`, `5.4914e-4`, ... instead of
/// `5.49e-4` on every tick), plain decimals for values near 1.
pub fn tick_format(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let magnitude = lo.abs().max(hi.abs());
    let step = ((hi - lo) / 10.0).abs();
    let plain = (0.01..1000.0).contains(&magnitude);
    let decimals = if step > 0.0 && magnitude > 0.0 {
        let ratio = if plain { 1.0 / step } else { magnitude / step };
        (ratio.log10().ceil() as i64).clamp(if plain { 0 } else { 1 }, 12) as usize
    } else {
        2
    };
    move |v: &f64| {
        if plain {
            format!("{v:.decimals$}")
        } else if *v == 0.0 {
            "0".to_string()
        } else {
            format!("{v:.decimals$e}")
        }
    }
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing the plot: {e:?}")
}

fn draw_lines<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    labels: &Labels,
    series: &[Series],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let x_range =
        finite_range(series.iter().flat_map(|s| s.x.iter().copied())).ok_or("nothing to plot")?;
    let y_range = finite_range(series.iter().flat_map(|s| s.y.iter().copied()))
        .ok_or("no feasible point to plot")?;
    let (x_lo, x_hi) = padded(x_range, 0.0);
    let (y_lo, y_hi) = padded(y_range, 0.05);
    let mut chart = ChartBuilder::on(&root)
        .caption(&labels.title, (FONT, 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(90)
        .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(&labels.x)
        .y_desc(&labels.y)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .y_label_formatter(&tick_format(y_lo, y_hi))
        .draw()
        .map_err(err)?;
    let colours = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    let grey = RGBColor(120, 120, 120);
    // Points without a value (outside the constraints, no pose) are crosses
    // on the bottom axis, with their own legend entry.
    let missing: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.x.iter().zip(&s.y))
        .filter(|(x, y)| x.is_finite() && !y.is_finite())
        .map(|(&x, _)| (x, y_lo))
        .collect();
    if !missing.is_empty() {
        chart
            .draw_series(
                missing
                    .into_iter()
                    .map(|p| Cross::new(p, 5, grey.stroke_width(2))),
            )
            .map_err(err)?
            .label("no value (outside the constraints, or no pose)")
            .legend(move |(x, y)| Cross::new((x + 10, y), 5, grey.stroke_width(2)));
    }
    for (k, s) in series.iter().enumerate() {
        let colour = colours[k % colours.len()];
        // Split at NaN so an infeasible stretch leaves a gap.
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if y.is_finite() {
                if let Some(run) = runs.last_mut() {
                    run.push((x, y));
                }
            } else if runs.last().is_some_and(|r| !r.is_empty()) {
                runs.push(Vec::new());
            }
        }
        let mut first = true;
        for run in runs.into_iter().filter(|r| !r.is_empty()) {
            let points = run.clone();
            let drawn = chart
                .draw_series(LineSeries::new(run, colour.stroke_width(2)))
                .map_err(err)?;
            if first {
                drawn.label(&s.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
                first = false;
            }
            chart
                .draw_series(
                    points
                        .into_iter()
                        .map(|p| Circle::new(p, 3, colour.filled())),
                )
                .map_err(err)?;
        }
        // The least J of the series, as the paper marks s*.
        let best =
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .min_by(|a, b| a.1.total_cmp(b.1));
        if let Some((&x, &y)) = best.filter(|_| labels.mark_least) {
            chart
                .draw_series([TriangleMarker::new((x, y), 9, colour.filled())])
                .map_err(err)?
                .label(format!(
                    "{}: least {} = {:.4e} at {}",
                    s.label,
                    labels.value_name(),
                    y,
                    with_unit(x, &labels.x_unit)
                ))
                .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, colour.filled()));
        }
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// The colour of a value on the map's scale (log10 of J when `log`).
fn scaled(v: f64, log: bool) -> f64 {
    if log { v.log10() } else { v }
}

fn draw_heat<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    labels: &Labels,
    grid: &Grid2,
    colour_label: &str,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let (nx, ny) = (grid.x.len(), grid.y.len());
    if nx == 0 || ny == 0 || grid.z.len() != nx * ny {
        return Err("the heat map's grid is empty or ragged".into());
    }
    let z_range = finite_range(grid.z.iter().copied()).ok_or("no feasible point to plot")?;
    let log = z_range.0 > 0.0 && z_range.1 / z_range.0 > 100.0;
    let (z_lo, z_hi) = (scaled(z_range.0, log), scaled(z_range.1, log));
    // A cell reaches halfway to its neighbours (as far out at the ends),
    // so that unevenly spaced values tile the plane too.
    let half = |v: &[f64], i: usize| {
        if v.len() < 2 {
            return (v[i] - 0.5, v[i] + 0.5);
        }
        let below = if i > 0 { v[i] - v[i - 1] } else { v[1] - v[0] };
        let above = if i + 1 < v.len() {
            v[i + 1] - v[i]
        } else {
            v[i] - v[i - 1]
        };
        (v[i] - below / 2.0, v[i] + above / 2.0)
    };
    let (x_lo, _) = half(&grid.x, 0);
    let (_, x_hi) = half(&grid.x, nx - 1);
    let (y_lo, _) = half(&grid.y, 0);
    let (_, y_hi) = half(&grid.y, ny - 1);
    let (map_area, bar_area) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 150);
    let mut chart = ChartBuilder::on(&map_area)
        .caption(&labels.title, (FONT, 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&labels.x)
        .y_desc(&labels.y)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(err)?;
    let colour_of = |z: f64| -> RGBColor {
        if !z.is_finite() {
            return RGBColor(170, 170, 170);
        }
        ViridisRGB::get_color_normalized(scaled(z, log), z_lo, z_hi)
    };
    let mut cells = Vec::with_capacity(nx * ny);
    for i in 0..nx {
        for j in 0..ny {
            let (x0, x1) = half(&grid.x, i);
            let (y0, y1) = half(&grid.y, j);
            let c = colour_of(grid.z[i * ny + j]);
            cells.push(Rectangle::new([(x0, y0), (x1, y1)], c.filled()));
        }
    }
    chart.draw_series(cells).map_err(err)?;
    // The least J, as the paper marks s*.
    let best = (0..nx * ny)
        .filter(|&k| grid.z[k].is_finite())
        .min_by(|&a, &b| grid.z[a].total_cmp(&grid.z[b]));
    if let Some(k) = best {
        let p = (grid.x[k / ny], grid.y[k % ny]);
        chart
            .draw_series([Cross::new(p, 8, RED.stroke_width(3))])
            .map_err(err)?
            .label(format!(
                "least {} = {:.4e} at ({}, {})",
                labels.value_name(),
                grid.z[k],
                with_unit(p.0, &labels.x_unit),
                with_unit(p.1, &labels.y_unit)
            ))
            .legend(|(x, y)| Cross::new((x + 10, y), 6, RED.stroke_width(3)));
    }
    if grid.z.iter().any(|z| !z.is_finite()) {
        let no_value = RGBColor(170, 170, 170);
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
            .map_err(err)?
            .label("no value (outside the constraints, or no pose)")
            .legend(move |(x, y)| {
                Rectangle::new([(x + 4, y - 6), (x + 16, y + 6)], no_value.filled())
            });
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    // The bar's ticks are in the colour scale (log10 J when `log`); their
    // labels are values of J either way.
    let linear = tick_format(z_range.0, z_range.1);
    let bar_labels = |v: &f64| {
        if log {
            format!("{:.2e}", 10f64.powf(*v))
        } else {
            linear(v)
        }
    };
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(50)
        .margin_bottom(60)
        .margin_right(10)
        .y_label_area_size(85)
        .build_cartesian_2d(0.0..1.0, z_lo..z_hi.max(z_lo + 1e-300))
        .map_err(err)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(colour_label.to_string() + if log { " (log scale)" } else { "" })
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .y_label_formatter(&bar_labels)
        .draw()
        .map_err(err)?;
    let steps = 100;
    bar.draw_series((0..steps).map(|k| {
        let a = z_lo + (z_hi - z_lo) * k as f64 / steps as f64;
        let b = z_lo + (z_hi - z_lo) * (k + 1) as f64 / steps as f64;
        let c = ViridisRGB::get_color_normalized((a + b) / 2.0, z_lo, z_hi);
        Rectangle::new([(0.0, a), (1.0, b)], c.filled())
    }))
    .map_err(err)?;
    root.present().map_err(err)
}

/// Renders with `draw` to `stem.svg` and `stem.png`.
fn render(
    stem: &Path,
    draw_svg: impl Fn(DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
    draw_png: impl Fn(DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
) -> Result<(), String> {
    register_font()?;
    let svg_path = stem.with_extension("svg");
    draw_svg(SVGBackend::new(&svg_path, (WIDTH_PX, HEIGHT_PX)).into_drawing_area())?;
    let mut rgb = vec![0u8; (WIDTH_PX * HEIGHT_PX * 3) as usize];
    draw_png(BitMapBackend::with_buffer(&mut rgb, (WIDTH_PX, HEIGHT_PX)).into_drawing_area())?;
    let png_path = stem.with_extension("png");
    write_png(&png_path, &rgb).map_err(|e| format!("writing {}: {e}", png_path.display()))
}

fn write_png(path: &Path, rgb: &[u8]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), WIDTH_PX, HEIGHT_PX);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())
}

/// A line chart of every series, written to `stem.png` and `stem.svg`.
pub fn line_chart(stem: &Path, labels: &Labels, series: &[Series]) -> Result<(), String> {
    render(
        stem,
        |area| draw_lines(area, labels, series),
        |area| draw_lines(area, labels, series),
    )
}

/// A heat map of `grid` with a colour bar (log10 when the values span
/// more than two decades), the least value marked by a red cross.
pub fn heat_map(
    stem: &Path,
    labels: &Labels,
    grid: &Grid2,
    colour_label: &str,
) -> Result<(), String> {
    render(
        stem,
        |area| draw_heat(area, labels, grid, colour_label),
        |area| draw_heat(area, labels, grid, colour_label),
    )
}

/// A line chart of every series as SVG text of `size` (for `cellc
/// report`'s page, which holds its charts inline).
pub fn line_chart_svg(
    labels: &Labels,
    series: &[Series],
    size: (u32, u32),
) -> Result<String, String> {
    register_font()?;
    let mut svg = String::new();
    draw_lines(
        SVGBackend::with_string(&mut svg, size).into_drawing_area(),
        labels,
        series,
    )?;
    Ok(svg)
}

/// A heat map of `grid` as SVG text of `size` (as `heat_map`).
pub fn heat_map_svg(
    labels: &Labels,
    grid: &Grid2,
    colour_label: &str,
    size: (u32, u32),
) -> Result<String, String> {
    register_font()?;
    let mut svg = String::new();
    draw_heat(
        SVGBackend::with_string(&mut svg, size).into_drawing_area(),
        labels,
        grid,
        colour_label,
    )?;
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_are_written_and_bad_input_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let labels = Labels {
            title: "J(s)".into(),
            x: "s".into(),
            y: "J".into(),
            ..Labels::default()
        };
        let series = vec![Series {
            label: "depth".into(),
            x: vec![0.0, 0.5, 1.0],
            y: vec![1e-4, f64::NAN, 3e-4],
        }];
        line_chart(&dir.path().join("line"), &labels, &series).unwrap();
        let png = std::fs::read(dir.path().join("line.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.path().join("line.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("depth"));
        let grid = Grid2 {
            x: vec![0.0, 1.0],
            y: vec![0.0, 0.5, 1.0],
            z: vec![1e-5, 1e-2, f64::NAN, 2e-5, 1e-4, 1.0],
        };
        heat_map(&dir.path().join("heat"), &labels, &grid, "J").unwrap();
        assert!(dir.path().join("heat.png").exists());
        let empty = vec![Series {
            label: "none".into(),
            x: vec![0.0],
            y: vec![f64::NAN],
        }];
        assert!(line_chart(&dir.path().join("empty"), &labels, &empty).is_err());
        let ragged = Grid2 {
            z: vec![1.0],
            ..grid
        };
        assert!(heat_map(&dir.path().join("ragged"), &labels, &ragged, "J").is_err());
    }

    /// The texts of an SVG file.
    fn texts(svg: &str) -> Vec<String> {
        svg.split("</text>")
            .filter_map(|chunk| chunk.rsplit_once('>').map(|(_, t)| t.trim().to_string()))
            .filter(|t| !t.is_empty())
            .collect()
    }

    fn svg_of(dir: &std::path::Path, name: &str) -> Vec<String> {
        texts(&std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap())
    }

    #[test]
    fn tick_labels_tell_close_values_apart() {
        for (lo, hi) in [
            (5.491e-4, 5.4911e-4),
            (1e-4, 1.3e-4),
            (0.2, 0.8),
            (-3.0, 250.0),
        ] {
            let format = tick_format(lo, hi);
            let labels: Vec<String> = (0..=10)
                .map(|k| format(&(lo + (hi - lo) * k as f64 / 10.0)))
                .collect();
            let mut distinct = labels.clone();
            distinct.dedup();
            assert_eq!(distinct.len(), 11, "{lo} .. {hi}: {labels:?}");
        }
    }

    #[test]
    fn plots_are_readable_at_the_default_scale() {
        let dir = tempfile::tempdir().unwrap();
        let labels = Labels {
            title: "J(s1, s2)".into(),
            x: "s1 [cm]".into(),
            y: "s2".into(),
            x_unit: "cm".into(),
            y_unit: String::new(),
            mark_least: true,
            value: String::new(),
        };
        // J ~ 1e-4 (`scale 1/N`), less than two decades: a linear bar whose
        // labels used to read 0.00 on every tick.
        let z: Vec<f64> = (0..12).map(|k| 1.0e-4 + 3e-6 * k as f64).collect();
        let mut with_gap = z.clone();
        with_gap[5] = f64::NAN;
        let grid = Grid2 {
            x: vec![0.0, 10.0, 20.0],
            y: vec![0.0, 0.25, 0.5, 0.75],
            z: with_gap,
        };
        heat_map(&dir.path().join("heat"), &labels, &grid, "J").unwrap();
        let text = svg_of(dir.path(), "heat");
        assert!(!text.iter().any(|t| t == "0.00"), "{text:?}");
        let bar: Vec<&String> = text.iter().filter(|t| t.ends_with("e-4")).collect();
        assert!(bar.len() >= 3, "{text:?}");
        assert!(
            text.iter()
                .any(|t| t.starts_with("least J = 1.0000e-4 at (0 cm, 0)")),
            "{text:?}"
        );
        assert!(text.iter().any(|t| t.starts_with("no value")), "{text:?}");
        // Over more decades the bar is logarithmic and labelled in J.
        let grid = Grid2 {
            z: (0..12).map(|k| 10f64.powi(-6 + k / 3)).collect(),
            ..grid
        };
        heat_map(&dir.path().join("log"), &labels, &grid, "J").unwrap();
        let text = svg_of(dir.path(), "log");
        assert!(text.iter().any(|t| t == "J (log scale)"), "{text:?}");
        assert!(text.iter().any(|t| t == "1.00e-4"), "{text:?}");
        assert!(!text.iter().any(|t| t.starts_with("no value")), "{text:?}");

        // A nearly flat curve (full resolution, union): distinct y labels,
        // the least J marked, the points without a value in the legend.
        let series = vec![Series {
            label: "depth".into(),
            x: vec![0.0, 0.25, 0.5, 0.75, 1.0],
            y: vec![5.4911e-4, 5.4910e-4, f64::NAN, 5.4912e-4, 5.4915e-4],
        }];
        let labels = Labels {
            x_unit: String::new(),
            ..labels
        };
        line_chart(&dir.path().join("flat"), &labels, &series).unwrap();
        let text = svg_of(dir.path(), "flat");
        let ticks: Vec<&String> = text
            .iter()
            .filter(|t| t.ends_with("e-4") && !t.contains(' '))
            .collect();
        let mut distinct = ticks.clone();
        distinct.sort();
        distinct.dedup();
        assert!(
            ticks.len() >= 3 && distinct.len() == ticks.len(),
            "{ticks:?}"
        );
        assert!(
            text.iter()
                .any(|t| t == "depth: least J = 5.4910e-4 at 0.25"),
            "{text:?}"
        );
        assert!(text.iter().any(|t| t.starts_with("no value")), "{text:?}");
    }
}
