//! Editor tooling, language server: what a position means (declarations, hover text, outline, completion) from the AST and the checked IR.

use crate::check::Checked;
use crate::ir::{Dimension, Span};
use crate::syntax::{self, ast};
use crate::units;

/// A declared name: where it is written and what it names.
#[derive(Debug, Clone, PartialEq)]
pub struct Declaration {
    pub name: String,
    /// "sensor", "parameter", "robot", "joint", "obstacle", "occupancy".
    pub kind: &'static str,
    /// Index into `Checked::sources` (0 is the edited file).
    pub file: u32,
    pub name_span: Span,
    pub item_span: Span,
}

/// Every declaration of every file of the check (the edited file first).
pub fn declarations(checked: &Checked) -> Vec<Declaration> {
    let mut out = Vec::new();
    for (index, source) in checked.sources.files.iter().enumerate() {
        let (file, _) = syntax::parse(index as u32, &source.text);
        for item in &file.items {
            declarations_of(item, index as u32, &mut out);
        }
    }
    out
}

fn declarations_of(item: &ast::Item, file: u32, out: &mut Vec<Declaration>) {
    let mut add = |name: &ast::Spanned<String>, kind, item_span| {
        out.push(Declaration {
            name: name.value.clone(),
            kind,
            file,
            name_span: name.span,
            item_span,
        })
    };
    match item {
        ast::Item::Obstacle(o) => add(&o.name, "obstacle", o.span),
        ast::Item::Occupancy(o) => add(&o.name, "occupancy", o.span),
        ast::Item::Param(p) => add(&p.name, "parameter", p.span),
        ast::Item::Sensor(s) => add(&s.name, "sensor", s.span),
        ast::Item::Robot(r) => {
            add(&r.name, "robot", r.span);
            for stmt in &r.stmts {
                if let ast::RobotStmt::Joints { joints, .. } = stmt {
                    for joint in joints {
                        add(&joint.name, "joint", joint.span);
                    }
                }
            }
        }
        _ => {}
    }
}

/// The name-like word (`[A-Za-z0-9_]+`) around a byte offset, with its range.
pub fn word_at(text: &str, offset: usize) -> Option<(usize, usize)> {
    let bytes = text.as_bytes();
    let is_word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let offset = offset.min(bytes.len());
    let mut start = offset;
    while start > 0 && is_word(bytes[start - 1]) {
        start -= 1;
    }
    let mut end = offset;
    while end < bytes.len() && is_word(bytes[end]) {
        end += 1;
    }
    (start < end).then_some((start, end))
}

/// A quantity `170 cm`, `-0.5`, `90deg`, `1e-3 m` around a byte offset:
/// (start, end, number, unit).
pub fn quantity_at(text: &str, offset: usize) -> Option<(usize, usize, f64, Option<&str>)> {
    let line_start = text[..offset.min(text.len())]
        .rfind('\n')
        .map_or(0, |i| i + 1);
    let line_end = text[line_start..]
        .find('\n')
        .map_or(text.len(), |i| line_start + i);
    let line = &text[line_start..line_end];
    let bytes = line.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'#' {
            return None;
        }
        let starts_number = (bytes[i].is_ascii_digit()
            || (bytes[i] == b'.'
                && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)
                && (i == 0 || bytes[i - 1] != b'.')))
            && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_'));
        if !starts_number {
            i += 1;
            continue;
        }
        let signed = i > 0 && (bytes[i - 1] == b'-' || bytes[i - 1] == b'+');
        let number_start = if signed { i - 1 } else { i };
        let mut e = i;
        let mut seen_dot = false;
        while e < bytes.len() && (bytes[e].is_ascii_digit() || bytes[e] == b'.') {
            // `0..1` is two numbers and a range.
            if bytes[e] == b'.' && (seen_dot || bytes.get(e + 1) == Some(&b'.')) {
                break;
            }
            seen_dot |= bytes[e] == b'.';
            e += 1;
        }
        if e < bytes.len() && (bytes[e] == b'e' || bytes[e] == b'E') {
            let mut f = e + 1;
            if f < bytes.len() && (bytes[f] == b'+' || bytes[f] == b'-') {
                f += 1;
            }
            if f < bytes.len() && bytes[f].is_ascii_digit() {
                while f < bytes.len() && bytes[f].is_ascii_digit() {
                    f += 1;
                }
                e = f;
            }
        }
        let number_end = e;
        let mut u = e;
        while u < bytes.len() && (bytes[u] == b' ' || bytes[u] == b'\t') {
            u += 1;
        }
        let mut unit_end = u;
        while unit_end < bytes.len() && bytes[unit_end].is_ascii_alphabetic() {
            unit_end += 1;
        }
        let unit = line.get(u..unit_end).filter(|w| units::unit(w).is_some());
        let end = if unit.is_some() { unit_end } else { number_end };
        let at = offset - line_start;
        if (number_start..=end).contains(&at) {
            let Ok(number) = line[number_start..number_end].parse::<f64>() else {
                return None;
            };
            return Some((line_start + number_start, line_start + end, number, unit));
        }
        i = end.max(i + 1);
    }
    None
}

/// Markdown for a quantity: its value in SI units.
pub fn quantity_hover(number: f64, unit: Option<&str>) -> String {
    match unit.and_then(units::unit) {
        Some(u) => {
            let si = number * u.to_si;
            let name = match u.dimension {
                Dimension::Length => "length",
                Dimension::Angle => "angle",
                Dimension::Time => "time",
                Dimension::None => "number",
            };
            let si_unit = units::si_symbol(u.dimension);
            format!("{name}: `{number} {}` = `{si} {si_unit}`", u.name)
        }
        None => format!(
            "pure number `{number}` (no unit; a length or angle here needs one: {})",
            units::UNITS
                .iter()
                .map(|u| u.name)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The string literal (`"..."` on one line) around a byte offset: its
/// text's range, without the quotes.
pub fn string_at(text: &str, offset: usize) -> Option<(usize, usize)> {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line = &text[line_start..line_end];
    // The quotes before the offset pair up from the line's start (a `#`
    // outside quotes starts a comment).
    let mut open: Option<usize> = None;
    for (i, c) in line.char_indices() {
        match (c, open) {
            ('#', None) => return None,
            ('"', None) => open = Some(i),
            ('"', Some(start)) => {
                let (a, b) = (line_start + start + 1, line_start + i);
                if a <= offset && offset <= b {
                    return Some((a, b));
                }
                open = None;
            }
            _ => {}
        }
    }
    None
}

/// Markdown for a robot: where it was read from, and its joints with their
/// ranges (and a URDF file's own limits).
pub fn robot_hover(robot: &crate::ir::Robot) -> String {
    let mut out = format!("**robot** `{}`", robot.name);
    let show = |kind: crate::ir::JointKind, v: f64| match kind {
        crate::ir::JointKind::Revolute => {
            format!("{} deg", crate::check::format_number(v.to_degrees()))
        }
        crate::ir::JointKind::Prismatic => format!("{} cm", crate::check::format_number(v * 100.0)),
    };
    if let Some(u) = &robot.urdf {
        out.push_str(&format!(
            " from `{}` (robot `{}` in the file): {} links, {} collision bodies",
            u.path,
            u.robot_name,
            u.links.len(),
            robot.bodies.len()
        ));
        if !u.meshes.is_empty() {
            out.push_str(&format!(", {} meshes", u.meshes.len()));
        }
        out.push_str(
            "\n\n| joint | kind | range here | the file's limits |\n| --- | --- | --- | --- |\n",
        );
        for j in &u.joints {
            let moving = robot.joints.iter().find(|x| x.name == j.name);
            let here = match (moving, &j.mimic) {
                (_, Some(m)) => format!("follows `{m}`"),
                (Some(x), None) => {
                    format!("{} .. {}", show(x.kind, x.range.0), show(x.kind, x.range.1))
                }
                (None, None) => String::new(),
            };
            let kind = if j.kind == "prismatic" {
                crate::ir::JointKind::Prismatic
            } else {
                crate::ir::JointKind::Revolute
            };
            let limits = j
                .limits
                .map(|(lo, hi)| format!("{} .. {}", show(kind, lo), show(kind, hi)))
                .unwrap_or_default();
            out.push_str(&format!(
                "| `{}` | {} | {here} | {limits} |\n",
                j.name, j.kind
            ));
        }
    } else {
        out.push_str("\n\n| joint | kind | range |\n| --- | --- | --- |\n");
        for j in &robot.joints {
            let kind = match j.kind {
                crate::ir::JointKind::Revolute => "revolute",
                crate::ir::JointKind::Prismatic => "prismatic",
            };
            out.push_str(&format!(
                "| `{}` | {kind} | {} .. {} |\n",
                j.name,
                show(j.kind, j.range.0),
                show(j.kind, j.range.1)
            ));
        }
    }
    let b = robot.base_position_m;
    out.push_str(&format!(
        "\nbase at ({}, {}, {}) m",
        crate::check::format_number(b[0]),
        crate::check::format_number(b[1]),
        crate::check::format_number(b[2])
    ));
    if let Some(t) = &robot.task {
        out.push_str(&format!(
            "; task `{}`: {} configurations over {} s, {}% of the time",
            t.path,
            t.configs.len(),
            crate::check::format_number(t.duration_s),
            crate::check::format_number(t.share * 100.0)
        ));
    }
    out
}

/// Markdown for a declared name: its kind and, when the scenario checks
/// cleanly, its resolved values in SI units (the IR as JSON, whose field
/// names carry the units; a robot as a table of its joints).
pub fn name_hover(declaration: &Declaration, checked: &Checked) -> String {
    let name = &declaration.name;
    if declaration.kind == "robot"
        && let Some(robot) = checked
            .scenario
            .as_ref()
            .and_then(|s| s.robots.iter().find(|r| &r.name == name))
    {
        return robot_hover(robot);
    }
    let mut out = format!("**{}** `{name}`", declaration.kind);
    let resolved: Option<serde_json::Value> =
        checked
            .scenario
            .as_ref()
            .and_then(|s| match declaration.kind {
                "sensor" => s.sensors.iter().find(|x| &x.name == name).map(to_json),
                "parameter" => s.params.iter().find(|x| &x.name == name).map(to_json),
                "robot" => s.robots.iter().find(|r| &r.name == name).map(to_json),
                "joint" => s
                    .robots
                    .iter()
                    .find_map(|r| r.joints.iter().find(|j| &j.name == name))
                    .map(to_json),
                "occupancy" => s.occupancy.iter().find(|x| &x.name == name).map(to_json),
                "obstacle" => {
                    let shapes: Vec<serde_json::Value> = s
                        .obstacles
                        .iter()
                        .filter(|x| &x.name == name)
                        .map(to_json)
                        .collect();
                    (!shapes.is_empty()).then_some(serde_json::Value::Array(shapes))
                }
                _ => None,
            });
    if let Some(param) = checked
        .scenario
        .as_ref()
        .and_then(|s| s.params.iter().find(|p| &p.name == name))
        .filter(|_| declaration.kind == "parameter")
    {
        let unit = match units::si_symbol(param.dimension) {
            "" => String::new(),
            symbol => format!(" {symbol}"),
        };
        out.push_str(&format!(
            " in [{}{unit}, {}{unit}], start {}{unit}",
            param.lower, param.upper, param.start
        ));
    }
    match resolved {
        Some(value) => {
            let pretty = serde_json::to_string_pretty(&value).unwrap_or_default();
            out.push_str(&format!(
                "\n\nResolved, in SI units:\n```json\n{pretty}\n```"
            ));
        }
        None if checked.scenario.is_none() => {
            out.push_str("\n\n(resolved values appear when the scenario has no errors)")
        }
        None => {}
    }
    out
}

fn to_json<T: serde::Serialize>(value: &T) -> serde_json::Value {
    serde_json::to_value(value).unwrap_or(serde_json::Value::Null)
}

/// The statement keywords of the grammar, for completion.
pub const STATEMENT_KEYWORDS: &[&str] = &[
    "extent",
    "cell",
    "box",
    "from",
    "to",
    "centre",
    "size",
    "rotate",
    "cylinder",
    "sphere",
    "capsule",
    "radius",
    "peak",
    "at",
    "height",
    "uniform",
    "inside",
    "linear",
    "gaussian",
    "mean",
    "sigma",
    "base",
    "dh",
    "standard",
    "modified",
    "chain",
    "translate",
    "links",
    "joints",
    "padding",
    "sample",
    "mounted",
    "on",
    "urdf",
    "packages",
    "voxel",
    "task",
    "share",
    "units",
    "grid",
    "halton",
    "list",
    "in",
    "start",
    "image",
    "fov",
    "range",
    "resolution",
    "slice",
    "subrays",
    "mount",
    "circle",
    "arc",
    "normal",
    "point",
    "rectangle",
    "origin",
    "along",
    "and",
    "look",
    "up",
    "pan",
    "tilt",
    "roll",
    "scan",
    "step",
    "beam",
    "planes",
    "beams",
    "spacing",
    "response",
    "detects",
    "stopping",
    "safety",
    "warn",
    "constrain",
    "conditions",
    "operators",
    "worst",
    "cvar",
    "none",
    "preset",
    "k",
    "eps",
    "scale",
    "separation",
    "weight",
    "aggregate",
    "mesh",
    "tolerance",
    "evaluations",
    "global",
    "samples",
    "starts",
    "coarse",
    "auto",
    "on",
    "off",
    "depth",
    "presence",
    "union",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_quantities_with_and_without_blanks() {
        let text = "param a in -10 cm..2.5m start 0\nfov 57deg x 1e-1 rad # 3 cm";
        let at = |needle: &str| text.find(needle).unwrap();
        let q = quantity_at(text, at("10 cm")).unwrap();
        assert_eq!((&text[q.0..q.1], q.2, q.3), ("-10 cm", -10.0, Some("cm")));
        let q = quantity_at(text, at("2.5m") + 3).unwrap();
        assert_eq!((&text[q.0..q.1], q.2, q.3), ("2.5m", 2.5, Some("m")));
        let q = quantity_at(text, at("0\n")).unwrap();
        assert_eq!((q.2, q.3), (0.0, None));
        let q = quantity_at(text, at("1e-1")).unwrap();
        assert_eq!((&text[q.0..q.1], q.2), ("1e-1 rad", 0.1));
        assert!(quantity_at(text, at("param")).is_none());
        assert!(quantity_at(text, at("3 cm")).is_none(), "inside a comment");
    }

    #[test]
    fn quantity_hover_converts_to_si() {
        assert_eq!(
            quantity_hover(170.0, Some("cm")),
            "length: `170 cm` = `1.7 m`"
        );
        assert!(quantity_hover(180.0, Some("deg")).contains(&format!("{}", std::f64::consts::PI)));
    }

    #[test]
    fn words_around_an_offset() {
        assert_eq!(word_at("at s_d }", 4), Some((3, 6)));
        assert_eq!(word_at("at s_d }", 6), Some((3, 6)));
        assert_eq!(word_at("a { }", 3), None);
    }
}
