//! Stage 1: pest parse tree of one item -> spanned AST node.
//!
//! The grammar guarantees the shape of every pair this file visits, so the
//! walkers take children in order. Keywords are literals in the grammar and
//! never appear as pairs.

use super::Rule;
use super::ast::*;
use crate::ir::Span;
use pest::iterators::{Pair, Pairs};

/// Turns pairs into AST nodes, offsetting spans by the item's position in
/// the file.
pub(super) struct Builder {
    pub file: u32,
    pub base: usize,
}

type P<'i> = Pair<'i, Rule>;

/// The length of `text` without trailing blanks and trailing `#` comments.
fn trimmed_len(text: &str) -> usize {
    let mut t = text;
    loop {
        let trimmed = t.trim_end();
        let line_start = trimmed.rfind('\n').map_or(0, |i| i + 1);
        let line = &trimmed[line_start..];
        match line.find('#') {
            Some(hash) if !line[..hash].contains('"') => t = &trimmed[..line_start + hash],
            _ => return trimmed.len(),
        }
    }
}

/// The next child; the grammar guarantees it exists. A missing child is a
/// disagreement between grammar and builder, caught by the tests.
fn next<'i>(pairs: &mut Pairs<'i, Rule>) -> P<'i> {
    pairs.next().expect("grammar and AST builder disagree")
}

impl Builder {
    /// The pair's span, without the blanks and comments pest's implicit
    /// whitespace may leave at its end.
    fn span(&self, pair: &P) -> Span {
        let s = pair.as_span();
        let end = s.start() + trimmed_len(pair.as_str());
        Span {
            file: self.file,
            start: (self.base + s.start()) as u32,
            end: (self.base + end) as u32,
        }
    }

    fn text(&self, pair: &P) -> Spanned<String> {
        Spanned {
            value: pair.as_str().to_string(),
            span: self.span(pair),
        }
    }

    pub fn item(&self, pair: P) -> Option<Item> {
        let inner = pair.into_inner().find(|p| p.as_rule() != Rule::EOI)?;
        Some(match inner.as_rule() {
            Rule::use_item => {
                let string = next(&mut inner.into_inner());
                Item::Use(self.string(string))
            }
            Rule::workcell => Item::Workcell(self.workcell(inner)),
            Rule::obstacle => Item::Obstacle(self.obstacle(inner)),
            Rule::occupancy => Item::Occupancy(self.occupancy(inner)),
            Rule::robot => Item::Robot(self.robot(inner)),
            Rule::param => Item::Param(self.param(inner)),
            Rule::constraint => Item::Constraint(self.constraint(inner)),
            Rule::sensor => Item::Sensor(self.sensor(inner)),
            Rule::objective => Item::Objective(self.objective(inner)),
            Rule::solver => Item::Solver(self.solver(inner)),
            _ => return None,
        })
    }

    fn string(&self, pair: P) -> Spanned<String> {
        let span = self.span(&pair);
        let text = pair
            .into_inner()
            .next()
            .map(|p| p.as_str().to_string())
            .unwrap_or_default();
        Spanned { value: text, span }
    }

    fn quantity(&self, pair: P) -> Quantity {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let number_pair = next(&mut inner);
        let number_text = number_pair.as_str().to_string();
        // The grammar only admits decimal literals, which always parse (huge
        // ones to infinity).
        let number = number_text.parse::<f64>().unwrap_or(f64::NAN);
        let unit = inner.next().map(|u| self.text(&u));
        Quantity {
            number,
            number_text,
            unit,
            span,
        }
    }

    fn tuple(&self, pair: P) -> Tuple {
        let span = self.span(&pair);
        Tuple {
            items: pair.into_inner().map(|q| self.quantity(q)).collect(),
            span,
        }
    }

    fn range(&self, pair: P) -> Range {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let lo = self.quantity(next(&mut inner));
        let hi = self.quantity(next(&mut inner));
        Range { lo, hi, span }
    }

    fn axis(&self, pair: &P) -> Axis {
        match pair.as_str().trim_start_matches(['+', '-']) {
            "x" => Axis::X,
            "y" => Axis::Y,
            _ => Axis::Z,
        }
    }

    fn rotation(&self, pair: P) -> Rotation {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let axis = self.axis(&next(&mut inner));
        let angle = self.quantity(next(&mut inner));
        Rotation { axis, angle, span }
    }

    fn direction(&self, pair: P) -> Direction {
        let inner = next(&mut pair.into_inner());
        match inner.as_rule() {
            Rule::signed_axis => Direction::Axis {
                negative: inner.as_str().starts_with('-'),
                axis: self.axis(&inner),
                span: self.span(&inner),
            },
            _ => Direction::Vector(self.tuple(inner)),
        }
    }

    fn expr(&self, pair: P) -> Expr {
        let span = self.span(&pair);
        let mut terms = Vec::new();
        let mut sign = 1.0;
        for child in pair.into_inner() {
            match child.as_rule() {
                Rule::sign => sign = if child.as_str() == "-" { -1.0 } else { 1.0 },
                _ => {
                    terms.push((sign, self.term(child)));
                    sign = 1.0;
                }
            }
        }
        Expr { terms, span }
    }

    fn term(&self, pair: P) -> Term {
        let inner = next(&mut pair.into_inner());
        match inner.as_rule() {
            Rule::term_coef => {
                let mut parts = inner.into_inner();
                let coef_pair = next(&mut parts);
                let coef_text = coef_pair.as_str().to_string();
                let coef = Quantity {
                    number: coef_text.parse().unwrap_or(f64::NAN),
                    number_text: coef_text,
                    unit: None,
                    span: self.span(&coef_pair),
                };
                Term::Scaled {
                    coef,
                    name: self.text(&next(&mut parts)),
                }
            }
            Rule::uquantity => Term::Constant(self.quantity(inner)),
            _ => Term::Param(self.text(&inner)),
        }
    }

    fn workcell(&self, pair: P) -> Workcell {
        let span = self.span(&pair);
        let mut name = None;
        let mut stmts = Vec::new();
        for child in pair.into_inner() {
            let child_span = self.span(&child);
            match child.as_rule() {
                Rule::string => name = Some(self.string(child)),
                Rule::extent => {
                    let axes = child
                        .into_inner()
                        .map(|axis_range| {
                            let mut parts = axis_range.into_inner();
                            let axis_pair = next(&mut parts);
                            let axis = Spanned {
                                value: self.axis(&axis_pair),
                                span: self.span(&axis_pair),
                            };
                            (axis, self.range(next(&mut parts)))
                        })
                        .collect();
                    stmts.push(WorkcellStmt::Extent {
                        axes,
                        span: child_span,
                    });
                }
                Rule::cell_size => stmts.push(WorkcellStmt::Cell(
                    self.quantity(next(&mut child.into_inner())),
                    child_span,
                )),
                _ => {}
            }
        }
        Workcell { name, stmts, span }
    }

    fn shape(&self, pair: P) -> Shape {
        let inner = next(&mut pair.into_inner());
        let span = self.span(&inner);
        let rule = inner.as_rule();
        let mut parts = inner.into_inner();
        match rule {
            Rule::box_from => {
                let from = self.tuple(next(&mut parts));
                let to = self.tuple(next(&mut parts));
                Shape::BoxFromTo { from, to, span }
            }
            Rule::box_centre => {
                let centre = self.tuple(next(&mut parts));
                let size = self.tuple(next(&mut parts));
                let rotations = parts.map(|r| self.rotation(r)).collect();
                Shape::BoxCentre {
                    centre,
                    size,
                    rotations,
                    span,
                }
            }
            Rule::sphere => {
                let centre = self.tuple(next(&mut parts));
                let radius = self.quantity(next(&mut parts));
                Shape::Sphere {
                    centre,
                    radius,
                    span,
                }
            }
            _ => {
                let from = self.tuple(next(&mut parts));
                let to = self.tuple(next(&mut parts));
                let radius = self.quantity(next(&mut parts));
                if rule == Rule::cylinder {
                    Shape::Cylinder {
                        from,
                        to,
                        radius,
                        span,
                    }
                } else {
                    Shape::Capsule {
                        from,
                        to,
                        radius,
                        span,
                    }
                }
            }
        }
    }

    fn obstacle(&self, pair: P) -> Obstacle {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let _keyword = next(&mut inner);
        let name = self.text(&next(&mut inner));
        let shapes = inner.map(|s| self.shape(s)).collect();
        Obstacle { name, shapes, span }
    }

    fn occupancy(&self, pair: P) -> Occupancy {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let name = self.text(&next(&mut inner));
        let stmts = inner.map(|s| self.occupancy_stmt(s)).collect();
        Occupancy { name, stmts, span }
    }

    fn peak(&self, pair: P) -> Quantity {
        self.quantity(next(&mut pair.into_inner()))
    }

    fn occupancy_stmt(&self, pair: P) -> OccupancyStmt {
        let span = self.span(&pair);
        let rule = pair.as_rule();
        let mut parts = pair.into_inner();
        match rule {
            Rule::dist_uniform => OccupancyStmt::Uniform {
                peak: self.peak(next(&mut parts)),
                span,
            },
            Rule::dist_inside => {
                let shape = self.shape(next(&mut parts));
                OccupancyStmt::Inside {
                    shape,
                    peak: self.peak(next(&mut parts)),
                    span,
                }
            }
            Rule::dist_linear => {
                let peak = self.peak(next(&mut parts));
                let region = next(&mut parts);
                let region_rule = region.as_rule();
                let mut tuples = region.into_inner();
                let first = self.tuple(next(&mut tuples));
                if region_rule == Rule::linear_point {
                    OccupancyStmt::LinearPoint {
                        peak,
                        at: first,
                        span,
                    }
                } else {
                    OccupancyStmt::LinearRegion {
                        peak,
                        from: first,
                        to: self.tuple(next(&mut tuples)),
                        span,
                    }
                }
            }
            Rule::dist_gaussian => {
                let peak = self.peak(next(&mut parts));
                let mean = self.tuple(next(&mut parts));
                let sigma = self.tuple(next(&mut parts));
                OccupancyStmt::Gaussian {
                    peak,
                    mean,
                    sigma,
                    span,
                }
            }
            _ => OccupancyStmt::Height(self.range(next(&mut parts)), span),
        }
    }

    fn robot(&self, pair: P) -> Robot {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let name = self.text(&next(&mut inner));
        let stmts = inner.map(|s| self.robot_stmt(s)).collect();
        Robot { name, stmts, span }
    }

    fn robot_stmt(&self, pair: P) -> RobotStmt {
        let span = self.span(&pair);
        let rule = pair.as_rule();
        let mut parts = pair.into_inner();
        match rule {
            Rule::base => {
                let at = self.tuple(next(&mut parts));
                RobotStmt::Base {
                    at,
                    rotations: parts.map(|r| self.rotation(r)).collect(),
                    span,
                }
            }
            Rule::dh => {
                let convention = match next(&mut parts).as_str() {
                    "modified" => DhConvention::Modified,
                    _ => DhConvention::Standard,
                };
                let rows = parts.map(|r| self.dh_row(r)).collect();
                RobotStmt::Dh {
                    convention,
                    rows,
                    span,
                }
            }
            Rule::chain => RobotStmt::Chain {
                rows: parts.map(|r| self.chain_row(r)).collect(),
                span,
            },
            Rule::links => RobotStmt::Links {
                links: parts.map(|l| self.link(l)).collect(),
                span,
            },
            Rule::joints => RobotStmt::Joints {
                joints: parts
                    .map(|j| {
                        let joint_span = self.span(&j);
                        let mut jp = j.into_inner();
                        let name = self.text(&next(&mut jp));
                        JointDecl {
                            name,
                            range: self.range(next(&mut jp)),
                            span: joint_span,
                        }
                    })
                    .collect(),
                span,
            },
            Rule::padding => RobotStmt::Padding(self.quantity(next(&mut parts)), span),
            _ => {
                let kind = next(&mut parts);
                let kind_rule = kind.as_rule();
                let mut values = kind.into_inner();
                let sample = match kind_rule {
                    Rule::sample_grid => Sample::Grid(values.map(|v| self.text(&v)).collect()),
                    Rule::sample_halton => Sample::Halton(self.text(&next(&mut values))),
                    _ => Sample::List(values.map(|c| self.tuple(c)).collect()),
                };
                RobotStmt::Sample(sample, span)
            }
        }
    }

    fn dh_row(&self, pair: P) -> DhRow {
        let span = self.span(&pair);
        let mut parts = pair.into_inner();
        let joint = self.text(&next(&mut parts));
        let a = self.quantity(next(&mut parts));
        let alpha = self.quantity(next(&mut parts));
        let d = self.quantity(next(&mut parts));
        let theta = self.quantity(next(&mut parts));
        DhRow {
            joint,
            a,
            alpha,
            d,
            theta,
            span,
        }
    }

    fn chain_row(&self, pair: P) -> ChainRow {
        let span = self.span(&pair);
        let mut parts = pair.into_inner();
        let frame = self.text(&next(&mut parts));
        let transforms = parts
            .map(|e| {
                let e_span = self.span(&e);
                let mut ep = e.into_inner();
                let rotate = next(&mut ep).as_str() == "rotate";
                let axis = self.axis(&next(&mut ep));
                let value_pair = next(&mut ep);
                let value = if value_pair.as_rule() == Rule::joint_ref {
                    let mut jp = value_pair.into_inner();
                    let name = self.text(&next(&mut jp));
                    let offset = jp.next().map(|sign| {
                        let s = if sign.as_str() == "-" { -1.0 } else { 1.0 };
                        (s, self.quantity(next(&mut jp)))
                    });
                    ElementaryValue::Joint { name, offset }
                } else {
                    ElementaryValue::Constant(self.quantity(value_pair))
                };
                Elementary {
                    rotate,
                    axis,
                    value,
                    span: e_span,
                }
            })
            .collect();
        ChainRow {
            frame,
            transforms,
            span,
        }
    }

    fn link(&self, pair: P) -> Link {
        let span = self.span(&pair);
        let mut parts = pair.into_inner();
        let frame = self.text(&next(&mut parts));
        let body_pair = next(&mut next(&mut parts).into_inner());
        let rule = body_pair.as_rule();
        let mut bp = body_pair.into_inner();
        let body = match rule {
            Rule::link_segment => {
                let capsule = next(&mut bp).as_str() == "capsule";
                LinkBody::Segment {
                    capsule,
                    radius: self.quantity(next(&mut bp)),
                }
            }
            Rule::link_sphere => {
                let radius = self.quantity(next(&mut bp));
                LinkBody::Sphere {
                    radius,
                    centre: bp.next().map(|c| self.tuple(c)),
                }
            }
            _ => {
                let size = self.tuple(next(&mut bp));
                let mut centre = None;
                let mut rotations = Vec::new();
                for p in bp {
                    if p.as_rule() == Rule::vec3 {
                        centre = Some(self.tuple(p));
                    } else {
                        rotations.push(self.rotation(p));
                    }
                }
                LinkBody::Box {
                    size,
                    centre,
                    rotations,
                }
            }
        };
        Link { frame, body, span }
    }

    fn param(&self, pair: P) -> Param {
        let span = self.span(&pair);
        let mut parts = pair.into_inner();
        let name = self.text(&next(&mut parts));
        let range = self.range(next(&mut parts));
        let start = parts.next().map(|q| self.quantity(q));
        Param {
            name,
            range,
            start,
            span,
        }
    }

    fn constraint(&self, pair: P) -> Constraint {
        let span = self.span(&pair);
        let text = pair
            .as_str()
            .trim_start_matches("constraint")
            .trim()
            .to_string();
        let mut parts = pair.into_inner();
        let lhs = self.expr(next(&mut parts));
        let cmp = match next(&mut parts).as_str() {
            "<=" => Comparison::LessEq,
            ">=" => Comparison::GreaterEq,
            _ => Comparison::Equal,
        };
        let rhs = self.expr(next(&mut parts));
        Constraint {
            lhs,
            cmp,
            rhs,
            text,
            span,
        }
    }

    fn sensor(&self, pair: P) -> Sensor {
        let span = self.span(&pair);
        let mut parts = pair.into_inner();
        let name = self.text(&next(&mut parts));
        let kind_pair = next(&mut parts);
        let kind = Spanned {
            value: if kind_pair.as_str() == "depth" {
                SensorKind::Depth
            } else {
                SensorKind::Presence
            },
            span: self.span(&kind_pair),
        };
        let stmts = parts.map(|s| self.sensor_stmt(s)).collect();
        Sensor {
            name,
            kind,
            stmts,
            span,
        }
    }

    fn sensor_stmt(&self, pair: P) -> SensorStmt {
        let span = self.span(&pair);
        let rule = pair.as_rule();
        let mut parts = pair.into_inner();
        match rule {
            Rule::preset => SensorStmt::Preset(self.text(&next(&mut parts)), span),
            Rule::image => {
                let width = self.text(&next(&mut parts));
                let height = self.text(&next(&mut parts));
                SensorStmt::Image {
                    width,
                    height,
                    span,
                }
            }
            Rule::fov => {
                let h = self.quantity(next(&mut parts));
                let v = self.quantity(next(&mut parts));
                SensorStmt::Fov { h, v, span }
            }
            Rule::sensor_range => SensorStmt::Range(self.range(next(&mut parts)), span),
            Rule::resolution => SensorStmt::Resolution(self.quantity(next(&mut parts)), span),
            Rule::slice => SensorStmt::Slice(self.quantity(next(&mut parts)), span),
            Rule::subrays => SensorStmt::Subrays(self.text(&next(&mut parts)), span),
            Rule::mount => SensorStmt::Mount(self.mount(next(&mut parts)), span),
            _ => SensorStmt::Look(self.look(next(&mut parts)), span),
        }
    }

    fn mount(&self, pair: P) -> Mount {
        let rule = pair.as_rule();
        let mut parts = pair.into_inner();
        match rule {
            Rule::mount_circle => {
                let centre = self.tuple(next(&mut parts));
                let radius = self.quantity(next(&mut parts));
                let normal = self.direction(next(&mut parts));
                let mut start = None;
                let mut angles = Vec::new();
                let mut at = None;
                for p in parts {
                    match p.as_rule() {
                        Rule::direction => start = Some(self.direction(p)),
                        Rule::quantity => angles.push(self.quantity(p)),
                        _ => at = Some(self.expr(p)),
                    }
                }
                let span_angles = if angles.len() == 2 {
                    let to = angles.pop();
                    angles.pop().zip(to)
                } else {
                    None
                };
                let at = at.expect("grammar and AST builder disagree");
                Mount::Circle {
                    centre,
                    radius,
                    normal,
                    start,
                    span_angles,
                    at,
                }
            }
            Rule::mount_point => {
                let x = self.expr(next(&mut parts));
                let y = self.expr(next(&mut parts));
                let z = self.expr(next(&mut parts));
                Mount::Point([x, y, z])
            }
            _ => {
                let origin = self.tuple(next(&mut parts));
                let u = self.direction(next(&mut parts));
                let v = self.direction(next(&mut parts));
                let a = self.expr(next(&mut parts));
                let b = self.expr(next(&mut parts));
                Mount::Rectangle { origin, u, v, a, b }
            }
        }
    }

    fn look(&self, pair: P) -> Look {
        let rule = pair.as_rule();
        let mut parts = pair.into_inner();
        match rule {
            Rule::look_at => {
                let target = self.tuple(next(&mut parts));
                Look::At {
                    target,
                    up: parts.next().map(|d| self.direction(d)),
                }
            }
            Rule::look_along => {
                let dir = self.direction(next(&mut parts));
                Look::Along {
                    dir,
                    up: parts.next().map(|d| self.direction(d)),
                }
            }
            _ => {
                let pan = self.expr(next(&mut parts));
                Look::PanTilt {
                    pan,
                    tilt: self.expr(next(&mut parts)),
                }
            }
        }
    }

    fn objective(&self, pair: P) -> Objective {
        let span = self.span(&pair);
        let stmts = pair
            .into_inner()
            .map(|s| {
                let s_span = self.span(&s);
                let rule = s.as_rule();
                let mut parts = s.into_inner();
                match rule {
                    Rule::obj_k => ObjectiveStmt::K(self.quantity(next(&mut parts)), s_span),
                    Rule::obj_eps => ObjectiveStmt::Eps(self.quantity(next(&mut parts)), s_span),
                    Rule::obj_scale => ObjectiveStmt::Scale {
                        by_n: next(&mut parts).as_str() == "1/N",
                        span: s_span,
                    },
                    Rule::obj_separation => {
                        let distance = self.quantity(next(&mut parts));
                        ObjectiveStmt::Separation {
                            distance,
                            weight: parts.next().map(|w| self.quantity(w)),
                            span: s_span,
                        }
                    }
                    _ => ObjectiveStmt::Aggregate {
                        mean: next(&mut parts).as_str() == "mean",
                        span: s_span,
                    },
                }
            })
            .collect();
        Objective { stmts, span }
    }

    fn solver(&self, pair: P) -> Solver {
        let span = self.span(&pair);
        let stmts = pair
            .into_inner()
            .map(|s| {
                let s_span = self.span(&s);
                let rule = s.as_rule();
                let mut parts = s.into_inner();
                match rule {
                    Rule::mesh_tolerance => {
                        SolverStmt::MeshTolerance(self.quantity(next(&mut parts)), s_span)
                    }
                    _ => SolverStmt::Evaluations(self.text(&next(&mut parts)), s_span),
                }
            })
            .collect();
        Solver { stmts, span }
    }
}
