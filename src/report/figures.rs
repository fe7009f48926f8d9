//! The report page's figures (`report::html`): coverage maps at a few
//! heights (PNG, inline), J around the placement (one chart per parameter
//! and a map of the two most sensitive, SVG), and the search's best J
//! against the evaluations it spent (SVG). A figure that cannot be drawn
//! says so in the page instead.

use super::maps::MapInputs;
use super::plot::{Grid2, Labels, Series, heat_map_svg, line_chart_svg};
use super::robust::{Profile, TOLERANCE_RISE};
use super::sheet::ReportData;
use base64::Engine;
use std::fmt::Write;

const PROFILE_SIZE: (u32, u32) = (440, 300);
const MAP_SIZE: (u32, u32) = (620, 460);
const HISTORY_SIZE: (u32, u32) = (720, 420);
/// The profiles draw J / J(placement) up to this (higher values at it),
/// so that a steep penalty does not flatten the rest of the curve.
const PROFILE_CAP: f64 = 3.0;

/// The coverage maps, with their legend and figures.
pub fn coverage_maps(data: &ReportData, inputs: &MapInputs) -> String {
    if data.coverage_maps.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "<h2>Coverage at a few heights</h2>\n<p>Horizontal layers at the heights below which a quarter, a half and three quarters of J's weight lie, seen from above (x to the right, y up). Each cell mixes <span class=\"key\" style=\"background:#2ea043\"></span> clear, <span class=\"key\" style=\"background:#f08c14\"></span> shadowed, <span class=\"key\" style=\"background:#8e45ad\"></span> unobserved and <span class=\"key\" style=\"background:#5a5a5a\"></span> in no view by its shares; paler cells weigh less, white ones not at all.</p>\n<div class=\"maps\">\n",
    );
    for m in &data.coverage_maps {
        let png = inputs.png(m.layer);
        let image = if png.is_empty() {
            "<p>(the map could not be drawn)</p>".to_string()
        } else {
            format!(
                "<img class=\"coverage-map\" alt=\"coverage at z = {z:.3} m\" src=\"data:image/png;base64,{}\">",
                base64::engine::general_purpose::STANDARD.encode(&png),
                z = m.z_m
            )
        };
        let _ = writeln!(
            out,
            "<figure>{image}<figcaption>z = {:.3} m, {:.1} % of the weight: clear {:.1} %, shadowed {:.1} %, unobserved {:.1} %, in no view {:.1} %</figcaption></figure>",
            m.z_m,
            100.0 * m.weight_share,
            100.0 * m.clear,
            100.0 * m.shadowed,
            100.0 * m.unobserved,
            100.0 * m.unviewed
        );
    }
    out + "</div>\n"
}

/// A drawn chart, or a line that says why there is none.
fn chart(drawn: Result<String, String>) -> String {
    match drawn {
        Ok(svg) => strip_declaration(&svg),
        Err(e) => format!("<p>(no chart: {})</p>", super::html::escape(&e)),
    }
}

/// SVG text for inline use (without an XML declaration, if any).
fn strip_declaration(svg: &str) -> String {
    match svg.find("<svg") {
        Some(i) => svg[i..].to_string(),
        None => svg.to_string(),
    }
}

fn axis_label(p: &Profile) -> String {
    if p.unit.is_empty() {
        p.parameter.clone()
    } else {
        format!("{} [{}]", p.parameter, p.unit)
    }
}

fn relative(values: &[Option<f64>]) -> Vec<f64> {
    values.iter().map(|v| v.unwrap_or(f64::NAN)).collect()
}

/// J around the placement.
pub fn landscape(data: &ReportData) -> String {
    let Some(l) = &data.robustness.landscape else {
        return "<h3>J around the placement</h3>\n<p>No parameter can move, or J could not be evaluated at the placement: there is no landscape to draw.</p>\n".into();
    };
    let mut out = format!(
        "<h3>J around the placement</h3>\n<p>J relative to its value at the placement, each parameter moved alone (the others at the placement), at {}. The flat line is the 5 % rise the tolerances allow; values above {PROFILE_CAP} are drawn at {PROFILE_CAP}.</p>\n<div class=\"charts\">\n",
        super::html::escape(&l.resolution)
    );
    for p in &l.profiles {
        let (lo, hi) = (
            p.values.first().copied().unwrap_or(0.0),
            p.values.last().copied().unwrap_or(0.0),
        );
        let series = [
            Series {
                label: "J / J(placement)".into(),
                x: p.values.clone(),
                // NaN (no value) stays NaN: `f64::min` would make it 3.
                y: relative(&p.relative_j)
                    .into_iter()
                    .map(|r| if r.is_nan() { r } else { r.min(PROFILE_CAP) })
                    .collect(),
            },
            Series {
                label: "5 % rise".into(),
                x: vec![lo, hi],
                y: vec![1.0 + TOLERANCE_RISE; 2],
            },
        ];
        let labels = Labels {
            title: p.parameter.clone(),
            x: axis_label(p),
            y: "J / J(placement)".into(),
            x_unit: p.unit.clone(),
            y_unit: String::new(),
            mark_least: false,
            value: String::new(),
        };
        let _ = writeln!(
            out,
            "<figure class=\"profile\">{}</figure>",
            chart(line_chart_svg(&labels, &series, PROFILE_SIZE))
        );
    }
    out += "</div>\n";
    if let Some(m) = &l.map {
        let grid = Grid2 {
            x: m.x.values.clone(),
            y: m.y.values.clone(),
            z: relative(&m.relative_j),
        };
        let labels = Labels {
            title: format!(
                "{} and {}, the two least tolerant",
                m.x.parameter, m.y.parameter
            ),
            x: axis_label(&m.x),
            y: axis_label(&m.y),
            x_unit: m.x.unit.clone(),
            y_unit: m.y.unit.clone(),
            mark_least: true,
            value: "J / J(placement)".into(),
        };
        let _ = writeln!(
            out,
            "<figure class=\"landscape-map\">{}</figure>",
            chart(heat_map_svg(&labels, &grid, "J / J(placement)", MAP_SIZE))
        );
    }
    out
}

/// The search's best J against the evaluations it spent.
pub fn search(data: &ReportData) -> String {
    let Some(h) = &data.search else {
        return "<h2>The search</h2>\n<p>Give the report <code>--result</code> (the output of <code>cellc solve --json</code>, with its history) to show the search that found the placement.</p>\n".into();
    };
    let mut levels: Vec<usize> = h.points.iter().map(|p| p.level).collect();
    levels.sort_unstable();
    levels.dedup();
    let series: Vec<Series> = levels
        .iter()
        .map(|&level| {
            // Steps: the best J holds until the next change.
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for p in h.points.iter().filter(|p| p.level == level) {
                if let Some(&last) = y.last() {
                    x.push(p.evaluations as f64);
                    y.push(last);
                }
                x.push(p.evaluations as f64);
                y.push(p.best_j);
            }
            Series {
                label: match (levels.len(), level) {
                    (1, _) => "best J".into(),
                    (_, 0) => "best J, coarse resolution".into(),
                    _ => "best J, the scenario's resolution".into(),
                },
                x,
                y,
            }
        })
        .collect();
    let labels = Labels {
        title: "The search".into(),
        x: "evaluations".into(),
        y: "best J".into(),
        x_unit: String::new(),
        y_unit: String::new(),
        mark_least: false,
        value: String::new(),
    };
    format!(
        "<h2>The search</h2>\n<p>{} evaluations{}.</p>\n<figure class=\"history\">{}</figure>\n",
        h.evaluations,
        h.stop_reason
            .as_ref()
            .map(|r| format!(", stopped: {}", super::html::escape(&r.replace('_', " "))))
            .unwrap_or_default(),
        chart(line_chart_svg(&labels, &series, HISTORY_SIZE))
    )
}
