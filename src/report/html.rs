//! Output: the report as one self-contained HTML file (`cellc report
//! --out report.html`, docs/report.md). It opens from disk with no network
//! and no server. It holds the mounting sheet, the quality, tolerance and
//! safety tables, static SVG drawings of the top, front and side views
//! (obstacles, the robot's reach, the operators' zones, each sensor with
//! its field of view), and the report's data as JSON. The same input gives
//! the same bytes: no timestamps, every float printed the same way.

use super::maps::MapInputs;
use super::sheet::ReportData;
use crate::ir::{Projection, Scenario, Vec3};
use crate::lower::{Grid, Priors, SensorPose, sensor_pose};
use std::fmt::Write;

/// Width and height of each SVG view, in SVG units.
const VIEW_W: f64 = 480.0;
const VIEW_H: f64 = 360.0;
const MARGIN: f64 = 16.0;
/// How far the drawn fields of view reach at most, metres.
const FIELD_REACH_M: f64 = 1.5;
/// Cells drawn per view at most (the rest are merged by column).
const MAX_CELLS_DRAWN: usize = 40_000;

/// One of the three drawings: which world axes map to the page's x and y.
#[derive(Debug, Clone, Copy)]
struct View {
    name: &'static str,
    title: &'static str,
    /// The world axes drawn right and up.
    axes: (usize, usize),
}

const VIEWS: [View; 3] = [
    View {
        name: "top",
        title: "Top view (x right, y up)",
        axes: (0, 1),
    },
    View {
        name: "front",
        title: "Front view (x right, z up)",
        axes: (0, 2),
    },
    View {
        name: "side",
        title: "Side view (y right, z up)",
        axes: (1, 2),
    },
];

/// The report as HTML. `fields` holds the per-cell fields the viewer and
/// the coverage maps draw: the fused P_SO and P_UO (drawn where J weighs
/// the cell), each sensor's view fraction and each cell's weight in J.
pub fn report_html(
    scenario: &Scenario,
    priors: &Priors,
    fields: &MapInputs<'_>,
    s: &[f64],
    data: &ReportData,
) -> String {
    let mut out = String::new();
    let title = escape(&format!("cellc report: {}", data.scenario));
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{title}</h1>\n"
    );
    let _ = writeln!(
        out,
        "<p class=\"placement\">Placement: {}</p>",
        escape(&super::sheet::assignments(&data.placement))
    );
    let poses: Vec<Option<SensorPose>> = (0..scenario.sensors.len())
        .map(|i| sensor_pose(scenario, i, s).ok())
        .collect();
    out += VIEWER_CONTROLS;
    let grid = fields.grid;
    let scene = scene_json(scenario, grid, priors, fields, &poses);
    let _ = writeln!(
        out,
        "<script type=\"application/json\" id=\"report-scene\">{}</script>\n<script>{}</script>",
        scene.replace("</", "<\\/"),
        VIEWER_JS.replace("</", "<\\/")
    );
    out += &mounting_table(data);
    out += &quality_tables(data);
    out += &conditions_section(data);
    out += &super::figures::coverage_maps(data, fields);
    out += &robustness_section(data);
    out += &safety_table(data);
    out += &super::figures::search(data);
    out += "<h2>Views</h2>\n<div class=\"views\">\n";
    for view in VIEWS {
        out += &svg_view(scenario, grid, priors, &poses, view);
    }
    out += "</div>\n";
    let json = serde_json::to_string(data).unwrap_or_default();
    // `</` inside a script would end it: JSON escapes the slash.
    let _ = write!(
        out,
        "<script type=\"application/json\" id=\"report-data\">{}</script>\n</body>\n</html>\n",
        json.replace("</", "<\\/")
    );
    out
}

/// The viewer (docs/report.md): WebGL2, an orbit camera, instanced cubes.
const VIEWER_JS: &str = include_str!("viewer.js");

const VIEWER_CONTROLS: &str = "<h2>The cell</h2>\n<div class=\"viewer\"><div class=\"stage\"><canvas id=\"viewer\"></canvas></div>\n\
<div class=\"controls\">View: <button id=\"view-button-home\">3-D</button> <button id=\"view-button-top\">top</button> <button id=\"view-button-front\">front</button> <button id=\"view-button-side\">side</button><br>\n\
<label><input type=\"checkbox\" class=\"layer-toggle\" id=\"layer-obstacles\" checked> static obstacles</label><br>\n\
<label><input type=\"checkbox\" class=\"layer-toggle\" id=\"layer-operators\" checked> operators' zones (occupancy)</label><br>\n\
<label><input type=\"checkbox\" class=\"layer-toggle\" id=\"layer-reach\" checked> robot's reach (P_R &gt; 0)</label><br>\n\
<label><input type=\"checkbox\" class=\"layer-toggle\" id=\"layer-p_so\" checked> shadowed (P_SO)</label><br>\n\
<label><input type=\"checkbox\" class=\"layer-toggle\" id=\"layer-p_uo\"> unobserved (P_UO)</label><br>\n\
<label><input type=\"checkbox\" class=\"layer-toggle\" id=\"layer-unviewed\"> in no view</label><br>\n\
<label>threshold <input type=\"range\" id=\"threshold\" min=\"0\" max=\"1\" step=\"0.01\" value=\"0.1\"></label><br>\n\
Drag to orbit, shift-drag to pan, wheel to zoom. Red lines: the sensors' fields.</div></div>\n";

/// Voxels per layer at most; more are merged into larger cubes (the
/// maximum of their values), so that the file stays small and the page
/// interactive.
const MAX_VOXELS: usize = 60_000;

/// Whether the model treats cell `i` as a static obstacle: P_O = 1, or
/// (under the consistent model, for every cell an obstacle touches) an
/// infinite attenuation.
fn static_cell(priors: &Priors, i: usize) -> bool {
    priors.p_obstacle[i] >= 1.0 || priors.mu_obstacle.get(i).is_some_and(|m| m.is_infinite())
}

/// Occupancy above this marks an operator's zone (in the SVG views too).
const OPERATOR_MIN_P: f64 = 0.01;

/// The viewer's scene: bounds, voxel layers, obstacle boxes, sensors.
fn scene_json(
    scenario: &Scenario,
    grid: &Grid,
    priors: &Priors,
    fields: &MapInputs<'_>,
    poses: &[Option<SensorPose>],
) -> String {
    let unviewed: Vec<f64> = (0..grid.n_cells())
        .map(|c| {
            if fields.weights[c] > 0.0 {
                fields.views.iter().map(|v| 1.0 - f64::from(v[c])).product()
            } else {
                0.0
            }
        })
        .collect();
    // P_SO and P_UO where they count: in the cells J weighs.
    let weighed = |field: &[f64]| -> Vec<f64> {
        field
            .iter()
            .zip(fields.weights)
            .map(|(&p, &w)| if w > 0.0 { p } else { 0.0 })
            .collect()
    };
    let (p_so, p_uo) = (weighed(&fields.fields.p_so), weighed(&fields.fields.p_uo));
    // The static obstacles as the model sees them, and the operators'
    // zones: occupancy where no static obstacle is.
    let solid: Vec<f64> = (0..grid.n_cells())
        .map(|c| f64::from(u8::from(static_cell(priors, c))))
        .collect();
    let operators: Vec<f64> = (0..grid.n_cells())
        .map(|c| {
            let p = priors.p_obstacle[c];
            if static_cell(priors, c) || p <= OPERATOR_MIN_P {
                0.0
            } else {
                p
            }
        })
        .collect();
    let layers = [
        ("obstacles", &solid[..], [0.55, 0.55, 0.55, 0.5], false),
        ("operators", &operators[..], [0.91, 0.76, 0.18, 0.12], false),
        (
            "reach",
            &priors.p_robot[..],
            [0.23, 0.48, 0.84, 0.35],
            false,
        ),
        ("p_so", &p_so[..], [0.94, 0.55, 0.08, 0.55], true),
        ("p_uo", &p_uo[..], [0.56, 0.27, 0.68, 0.55], true),
        ("unviewed", &unviewed[..], [0.4, 0.4, 0.4, 0.35], true),
    ];
    let layers: Vec<serde_json::Value> = layers
        .iter()
        .map(|(name, values, colour, thresholded)| {
            let (cells, side_m) = voxels(grid, values);
            serde_json::json!({
                "name": name,
                "colour": colour,
                "thresholded": thresholded,
                "side_m": side_m,
                "cells": cells,
            })
        })
        .collect();
    let boxes: Vec<[Vec3; 2]> = scenario
        .obstacles
        .iter()
        .map(|o| {
            let (lo, hi) = crate::lower::shape::bounding_box(&o.shape);
            [lo, hi]
        })
        .collect();
    let sensors: Vec<serde_json::Value> = scenario
        .sensors
        .iter()
        .zip(poses)
        .filter_map(|(sensor, pose)| {
            let pose = pose.as_ref()?;
            let reach = sensor
                .range_m
                .map_or(FIELD_REACH_M, |(_, far)| far.min(FIELD_REACH_M));
            let edges: Vec<[Vec3; 2]> = field_edges(sensor, pose)
                .into_iter()
                .map(|(o, d)| [o, std::array::from_fn(|k| o[k] + reach * d[k])])
                .collect();
            Some(serde_json::json!({"name": sensor.name, "position_m": pose.position_m, "edges": edges}))
        })
        .collect();
    serde_json::json!({
        "bounds": [scenario.workcell.min_m, scenario.workcell.max_m],
        "layers": layers,
        "boxes": boxes,
        "sensors": sensors,
    })
    .to_string()
}

/// The cells of a field with a value above 1e-6, as `x, y, z, value`
/// (floats rounded to 4 decimals), merged into cubes of m x m x m cells
/// (the maximum value) when there are more than `MAX_VOXELS`; and the
/// cubes' side.
fn voxels(grid: &Grid, values: &[f64]) -> (Vec<f64>, f64) {
    let kept: Vec<usize> = (0..grid.n_cells()).filter(|&c| values[c] > 1e-6).collect();
    let merge = ((kept.len() as f64 / MAX_VOXELS as f64).cbrt().ceil() as usize).max(1);
    let mut blocks: std::collections::BTreeMap<[usize; 3], f64> = Default::default();
    for &c in &kept {
        let k = grid.coords(c).map(|x| x / merge);
        let v = blocks.entry(k).or_insert(0.0);
        *v = v.max(values[c]);
    }
    let round = |x: f64| (x * 1e4).round() / 1e4;
    let offset = (merge as f64 - 1.0) / 2.0;
    let mut out = Vec::with_capacity(4 * blocks.len());
    for (k, v) in blocks {
        for (origin, block) in grid.origin_m.iter().zip(k) {
            out.push(round(
                origin + (block as f64 * merge as f64 + offset) * grid.cell_m,
            ));
        }
        out.push(round(v));
    }
    (out, merge as f64 * grid.cell_m)
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;color:#222}\
.viewer{display:flex;gap:1em;align-items:flex-start}.stage{position:relative}\
.sensor-label{position:absolute;transform:translate(4px,-100%);font-size:12px;color:#a33;background:rgba(255,255,255,0.8);padding:0 3px;pointer-events:none;white-space:nowrap}\
#viewer{width:720px;height:480px;border:1px solid #bbb}\
table{border-collapse:collapse;margin:0.5em 0 1.5em}\
td,th{border:1px solid #bbb;padding:0.25em 0.6em;text-align:left;font-variant-numeric:tabular-nums}\
th{background:#eee}.views{display:flex;flex-wrap:wrap;gap:1em}\
figure{margin:0}svg{border:1px solid #bbb;background:#fff}\
.placement{font-size:1.1em}\
.maps,.charts{display:flex;flex-wrap:wrap;gap:1em}.maps figure{max-width:340px}\
.coverage-map{border:1px solid #bbb;image-rendering:pixelated}\
.key{display:inline-block;width:0.9em;height:0.9em;vertical-align:middle}\
@media print{body{margin:0.5cm}.viewer{display:none}.views{display:block}figure{page-break-inside:avoid}}";

fn mounting_table(data: &ReportData) -> String {
    let mut out = String::from(
        "<h2>Mounting sheet</h2>\n<p>World frame, metres. Yaw, pitch and roll: R = Rz(yaw) Ry(pitch) Rx(roll) of the frame x = optical axis, y = image left, z = image up; pitch &gt; 0 below the horizontal.</p>\n\
         <table id=\"mounting\">\n<tr><th>sensor</th><th>kind</th><th>preset</th><th>position (m)</th><th>optical axis</th><th>image up</th><th>yaw, pitch, roll (deg)</th><th>looks at (m)</th><th>parameters</th></tr>\n",
    );
    for m in &data.mounting {
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{} {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&m.sensor),
            m.kind,
            m.projection,
            escape(m.preset.as_deref().unwrap_or("")),
            triple(m.position_m, 4),
            triple(m.optical_axis, 4),
            triple(m.image_up, 4),
            triple(m.yaw_pitch_roll_deg, 1),
            m.look_at_m.map(|p| triple(p, 3)).unwrap_or_default(),
            escape(&super::sheet::assignments(&m.parameters))
        );
    }
    out + "</table>\n"
}

fn quality_tables(data: &ReportData) -> String {
    let q = &data.quality;
    let c = &data.evaluation.coverage;
    let e = &data.evaluation;
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let mut out = String::from("<h2>How good it is</h2>\n<table id=\"quality\">\n");
    for (name, value) in [
        ("J", format!("{:.6e}", q.j)),
        ("shadow term", format!("{:.6e}", e.so)),
        ("unobserved term", format!("{:.6e}", e.uo)),
        ("penalty", format!("{:.6e}", e.penalty)),
        ("clear", pct(c.clear)),
        ("shadowed", pct(c.shadowed)),
        ("unobserved", pct(c.unobserved)),
        ("in no view", pct(c.unviewed)),
        ("in view of at least one sensor", pct(q.seen_by_one)),
        ("in view of at least two sensors", pct(q.seen_by_two)),
    ] {
        let _ = writeln!(out, "<tr><th>{name}</th><td>{value}</td></tr>");
    }
    out += "</table>\n<p>Shares of the robot-weighted volume. What each sensor adds: J without it.</p>\n<table id=\"without\">\n<tr><th>sensor</th><th>J without it</th><th>what it does</th></tr>\n";
    for w in &q.without {
        let without = if w.j.is_nan() {
            "&mdash;".to_string()
        } else {
            format!("{:.6e}", w.j)
        };
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{without}</td><td>{}</td></tr>",
            escape(&w.sensor),
            escape(&w.effect())
        );
    }
    out + "</table>\n"
}

/// With operating conditions: each condition's J at the placement and its
/// share in J, and the price of robustness when the result holds it.
fn conditions_section(data: &ReportData) -> String {
    let conditions = &data.evaluation.conditions;
    if conditions.is_empty() {
        return String::new();
    }
    let total: f64 = conditions.iter().map(|c| c.weight).sum();
    let mut out = String::from(
        "<h2>Operating conditions</h2>\n<p>Each condition's J at this placement, its share of the time, and its share in the J above (the objective's combination of them). The coverage maps and the viewer show the first condition's operators.</p>\n<table id=\"conditions\">\n<tr><th>condition</th><th>share of the time</th><th>J</th><th>clear</th><th>share in J</th></tr>\n",
    );
    for c in conditions {
        let binds = if c.binds(conditions.len()) {
            " (binds)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{:.1} %</td><td>{:.6e}</td><td>{:.1} %</td><td>{:.1} %{binds}</td></tr>",
            escape(&c.name),
            100.0 * c.weight / total,
            c.j,
            100.0 * c.coverage.clear,
            100.0 * c.share
        );
    }
    out += "</table>\n";
    let Some(price) = &data.price else {
        return out
            + "<p>The price of robustness (each condition fitted alone) comes with <code>cellc report --result</code> of a <code>cellc solve --json</code> run.</p>\n";
    };
    out += "<h3>The price of robustness</h3>\n<p>Every condition's J at the placement fitted to all of them (the robust s*) and at each condition's own optimum, from the solve's result.</p>\n<table id=\"price\">\n<tr><th>placement</th><th>parameters</th>";
    for c in &price.conditions {
        let _ = write!(out, "<th>J {}</th>", escape(c));
    }
    let _ = writeln!(out, "<th>J ({})</th></tr>", escape(&price.objective));
    for p in &price.placements {
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td>",
            escape(&p.label()),
            escape(&super::sheet::assignments(&p.at))
        );
        for j in &p.j_conditions {
            let _ = write!(out, "<td>{j:.3e}</td>");
        }
        let _ = writeln!(out, "<td>{:.3e}</td></tr>", p.j);
    }
    out += "</table>\n";
    if !price.complete {
        out += "<p>The solve stopped before every condition was fitted alone.</p>\n";
    }
    out
}

fn robustness_section(data: &ReportData) -> String {
    let mut out = format!(
        "<h2>How robust it is</h2>\n<p>How far each parameter may move from the placement before J rises by 5 %: what drilling and aiming errors must stay within ({}).</p>\n<table id=\"tolerances\">\n<tr><th>parameter</th><th>value</th><th>down</th><th>up</th></tr>\n",
        escape(&data.robustness.method)
    );
    for t in &data.robustness.tolerances {
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&t.parameter),
            show(t.value, &t.unit),
            escape(&t.way(0)),
            escape(&t.way(1))
        );
    }
    out += "</table>\n";
    out + &super::figures::landscape(data)
}

fn safety_table(data: &ReportData) -> String {
    let e = &data.evaluation;
    let mut out = String::new();
    if !e.safety.is_empty() || !e.safety_unchecked.is_empty() {
        out += "<h2>Safety distances (ISO 13855)</h2>\n<table id=\"safety\">\n<tr><th>guard</th><th>S</th><th>achieved</th><th>verdict</th><th>formula</th></tr>\n";
        for f in &e.safety {
            let achieved = match f.covered {
                Some(covered) => format!(
                    "fields cover {} % of the floor within S",
                    crate::prob::standards::percent_down(covered)
                ),
                None => format!("{:.0} mm from the robot's reach", f.reach_m * 1e3),
            };
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td>{:.0} mm</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(&f.sensor),
                f.required_m * 1e3,
                achieved,
                if f.ok() { "met" } else { "NOT MET" },
                escape(&f.formula)
            );
        }
        for u in &e.safety_unchecked {
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td colspan=\"4\">not checked: {}</td></tr>",
                escape(&u.sensor),
                escape(&u.reason)
            );
        }
        out += "</table>\n";
    }
    out
}

/// One SVG drawing: the work cell's outline, the robot's reach and the
/// operators' zones as cells, the obstacles' bounding boxes, each sensor
/// with its field of view.
fn svg_view(
    scenario: &Scenario,
    grid: &Grid,
    priors: &Priors,
    poses: &[Option<SensorPose>],
    view: View,
) -> String {
    let (a, b) = view.axes;
    let lo = scenario.workcell.min_m;
    let hi = scenario.workcell.max_m;
    let scale =
        ((VIEW_W - 2.0 * MARGIN) / (hi[a] - lo[a])).min((VIEW_H - 2.0 * MARGIN) / (hi[b] - lo[b]));
    let px = |p: Vec3| {
        (
            MARGIN + (p[a] - lo[a]) * scale,
            VIEW_H - MARGIN - (p[b] - lo[b]) * scale,
        )
    };
    let mut out = format!(
        "<figure id=\"view-{}\"><figcaption>{}</figcaption>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{VIEW_W}\" height=\"{VIEW_H}\" viewBox=\"0 0 {VIEW_W} {VIEW_H}\">\n",
        view.name, view.title
    );
    let (x0, y0) = px(lo);
    let (x1, y1) = px(hi);
    let _ = writeln!(
        out,
        "<rect class=\"workcell\" x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"#444\"/>",
        x0.min(x1),
        y0.min(y1),
        (x1 - x0).abs(),
        (y1 - y0).abs()
    );
    out += "<g class=\"obstacles\" fill=\"#999\" fill-opacity=\"0.12\" stroke=\"#555\">\n";
    for o in &scenario.obstacles {
        let (blo, bhi) = crate::lower::shape::bounding_box(&o.shape);
        let (x0, y0) = px(blo);
        let (x1, y1) = px(bhi);
        let _ = writeln!(
            out,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\"><title>{}</title></rect>",
            x0.min(x1),
            y0.min(y1),
            (x1 - x0).abs().max(0.5),
            (y1 - y0).abs().max(0.5),
            escape(&o.name)
        );
    }
    out += "</g>\n";
    // Cells projected onto the page, merged by column: the robot's reach
    // (P_R > 0) and the operators' zones (occupancy outside walls).
    // A cell a static obstacle touches (its attenuation is infinite under
    // the consistent model) is the obstacle's, not an operator's.
    let static_cell = |i: usize| static_cell(priors, i);
    for (class, colour, keep) in [
        (
            "reach",
            "#3a7bd5",
            &(|i: usize| priors.p_robot[i] > 0.0) as &dyn Fn(usize) -> bool,
        ),
        ("operator", "#e8c22d", &|i: usize| {
            !static_cell(i) && priors.p_obstacle[i] > OPERATOR_MIN_P
        }),
    ] {
        let mut columns = std::collections::BTreeSet::new();
        for i in (0..grid.n_cells()).filter(|&i| keep(i)) {
            let c = grid.coords(i);
            columns.insert((c[a], c[b]));
            if columns.len() >= MAX_CELLS_DRAWN {
                break;
            }
        }
        let side = grid.cell_m * scale;
        let _ = writeln!(
            out,
            "<g class=\"{class}\" fill=\"{colour}\" fill-opacity=\"0.35\">"
        );
        for (i, j) in columns {
            let mut p = grid.origin_m;
            p[a] += i as f64 * grid.cell_m;
            p[b] += j as f64 * grid.cell_m;
            let (x, y) = px(p);
            let _ = writeln!(
                out,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{side:.1}\" height=\"{side:.1}\"/>",
                x - side / 2.0,
                y - side / 2.0
            );
        }
        out += "</g>\n";
    }
    out += "<g class=\"sensors\" stroke=\"#c0392b\" fill=\"#c0392b\">\n";
    for (sensor, pose) in scenario.sensors.iter().zip(poses) {
        let Some(pose) = pose else { continue };
        let reach = sensor
            .range_m
            .map_or(FIELD_REACH_M, |(_, far)| far.min(FIELD_REACH_M));
        let (sx, sy) = px(pose.position_m);
        let _ = writeln!(
            out,
            "<g class=\"sensor\" data-name=\"{}\">",
            escape(&sensor.name)
        );
        for (origin, dir) in field_edges(sensor, pose) {
            let end: Vec3 = std::array::from_fn(|k| origin[k] + reach * dir[k]);
            let (ox, oy) = px(origin);
            let (ex, ey) = px(end);
            let _ = writeln!(
                out,
                "<line x1=\"{ox:.1}\" y1=\"{oy:.1}\" x2=\"{ex:.1}\" y2=\"{ey:.1}\" stroke-width=\"0.8\"/>"
            );
        }
        let _ = writeln!(
            out,
            "<circle cx=\"{sx:.1}\" cy=\"{sy:.1}\" r=\"3\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" stroke=\"none\">{}</text>\n</g>",
            sx + 4.0,
            sy - 4.0,
            escape(&sensor.name)
        );
    }
    out + "</g>\n</svg></figure>\n"
}

/// The rays that outline a sensor's field: a camera's four corners, a
/// scanner's first and last beam and its axis, a curtain's first and last
/// beam.
fn field_edges(sensor: &crate::ir::Sensor, pose: &SensorPose) -> Vec<(Vec3, Vec3)> {
    let (w, h) = (f64::from(sensor.width_px), f64::from(sensor.height_px));
    let points: Vec<(f64, f64)> = match &sensor.projection {
        Projection::Pinhole => vec![(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)],
        Projection::Fan { .. } => vec![(0.0, 0.5), (w / 2.0, 0.5), (w, 0.5)],
        Projection::Parallel { .. } => vec![(0.0, 0.5), (w, 0.5)],
    };
    points
        .into_iter()
        .filter_map(|(u, v)| pose.ray(u, v))
        .collect()
}

fn triple(v: [f64; 3], digits: usize) -> String {
    let c = |x: f64| {
        if x.abs() < 0.5 * 10f64.powi(-(digits as i32)) {
            0.0
        } else {
            x
        }
    };
    format!(
        "({:.*}, {:.*}, {:.*})",
        digits,
        c(v[0]),
        digits,
        c(v[1]),
        digits,
        c(v[2])
    )
}

fn show(value: f64, unit: &str) -> String {
    escape(&super::sheet::with_unit(value, unit))
}

/// Escapes text for HTML.
pub(crate) fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
