//! Stage 1: pest parse tree of one item -> spanned AST node.
//!
//! The grammar guarantees the shape of every pair this file visits, so the
//! walkers take children in order. Keywords are literals in the grammar and
//! never appear as pairs.

use super::Rule;
use super::ast::*;
use crate::diag::Diagnostic;
use crate::ir::Span;
use pest::iterators::{Pair, Pairs};
use std::cell::RefCell;

/// Turns pairs into AST nodes, offsetting spans by the item's position in
/// the file.
pub(super) struct Builder {
    pub file: u32,
    pub base: usize,
    /// Diagnostics of statements that did not parse, and their blocks.
    errors: RefCell<Vec<Diagnostic>>,
    broken: RefCell<Vec<Span>>,
    /// The item-relative range of the last statement that parsed, so that
    /// a bad statement that only continues it (`box ... rotate w 10 deg`)
    /// is parsed again together with it.
    last_good: std::cell::Cell<Option<(usize, usize)>>,
}

pub(super) type P<'i> = Pair<'i, Rule>;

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
pub(super) fn next<'i>(pairs: &mut Pairs<'i, Rule>) -> P<'i> {
    pairs.next().expect("grammar and AST builder disagree")
}

impl Builder {
    pub(super) fn new(file: u32, base: usize) -> Self {
        Builder {
            file,
            base,
            errors: RefCell::new(Vec::new()),
            broken: RefCell::new(Vec::new()),
            last_good: std::cell::Cell::new(None),
        }
    }

    /// The diagnostics of bad statements and the spans of their blocks.
    pub(super) fn finish(self) -> (Vec<Diagnostic>, Vec<Span>) {
        (self.errors.into_inner(), self.broken.into_inner())
    }

    /// Handles a child of a block: `None` (after reporting it) for a
    /// statement that did not parse, the pair otherwise.
    pub(super) fn good<'i>(&self, pair: P<'i>, entry: Rule, block: Span) -> Option<P<'i>> {
        let span = pair.as_span();
        if pair.as_rule() != Rule::bad_stmt {
            let end = span.start() + trimmed_len(pair.as_str());
            self.last_good.set(Some((span.start(), end)));
            return Some(pair);
        }
        let input = span.get_input();
        let mut error =
            super::statement_error(self.file, self.base + span.start(), pair.as_str(), entry);
        // A bad statement on the line of the one before, with no separator
        // between them, may be the rest of it: an optional clause that went
        // wrong in its middle (`rotate w`, `radius 43 in`). Parsed together,
        // the error lands where the clause went wrong.
        if let Some((start, end)) = self.last_good.get()
            && end <= span.start()
            && input[end..span.start()]
                .chars()
                .all(|c| c == ' ' || c == '\t')
        {
            let joined = super::statement_error(
                self.file,
                self.base + start,
                &input[start..span.end()],
                entry,
            );
            if joined.primary.span.start as usize >= self.base + end {
                error = joined;
            }
        }
        self.errors.borrow_mut().push(error);
        self.broken.borrow_mut().push(block);
        None
    }
    /// Reports a problem the grammar lets through (a DH row's width).
    pub(super) fn report(&self, diagnostic: Diagnostic) {
        self.errors.borrow_mut().push(diagnostic);
    }

    /// Marks a block as holding a statement that did not make it into the
    /// AST, so that its fields are not reported missing.
    pub(super) fn mark_broken(&self, block: Span) {
        self.broken.borrow_mut().push(block);
    }

    /// The pair's span, without the blanks and comments pest's implicit
    /// whitespace may leave at its end.
    pub(super) fn span(&self, pair: &P) -> Span {
        let s = pair.as_span();
        let end = s.start() + trimmed_len(pair.as_str());
        Span {
            file: self.file,
            start: (self.base + s.start()) as u32,
            end: (self.base + end) as u32,
        }
    }

    pub(super) fn text(&self, pair: &P) -> Spanned<String> {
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
            Rule::condition => Item::Condition(self.condition(inner)),
            _ => return None,
        })
    }

    pub(super) fn string(&self, pair: P) -> Spanned<String> {
        let span = self.span(&pair);
        let text = pair
            .into_inner()
            .next()
            .map(|p| p.as_str().to_string())
            .unwrap_or_default();
        Spanned { value: text, span }
    }

    pub(super) fn quantity(&self, pair: P) -> Quantity {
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

    pub(super) fn tuple(&self, pair: P) -> Tuple {
        let span = self.span(&pair);
        Tuple {
            items: pair.into_inner().map(|q| self.quantity(q)).collect(),
            span,
        }
    }

    pub(super) fn range(&self, pair: P) -> Range {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let lo = self.quantity(next(&mut inner));
        let hi = self.quantity(next(&mut inner));
        Range { lo, hi, span }
    }

    pub(super) fn axis(&self, pair: &P) -> Axis {
        match pair.as_str().trim_start_matches(['+', '-']) {
            "x" => Axis::X,
            "y" => Axis::Y,
            _ => Axis::Z,
        }
    }

    pub(super) fn rotation(&self, pair: P) -> Rotation {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let axis = self.axis(&next(&mut inner));
        let angle = self.quantity(next(&mut inner));
        Rotation { axis, angle, span }
    }

    pub(super) fn direction(&self, pair: P) -> Direction {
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

    pub(super) fn expr(&self, pair: P) -> Expr {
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

    pub(super) fn term(&self, pair: P) -> Term {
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

    pub(super) fn workcell(&self, pair: P) -> Workcell {
        let span = self.span(&pair);
        let mut name = None;
        let mut stmts = Vec::new();
        for child in pair.into_inner() {
            let Some(child) = self.good(child, Rule::workcell_stmt_entry, span) else {
                continue;
            };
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

    pub(super) fn shape(&self, pair: P) -> Shape {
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
            Rule::mesh_shape => Shape::Mesh(self.mesh_ref(parts, span)),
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

    /// The parts of `mesh "FILE" units U at (..) rotate .. voxel Q`.
    pub(super) fn mesh_ref(&self, parts: Pairs<'_, Rule>, span: Span) -> MeshRef {
        let mut parts = parts;
        let file = self.string(next(&mut parts));
        let mut mesh = MeshRef {
            file,
            units: None,
            at: None,
            rotations: Vec::new(),
            voxel: None,
            span,
        };
        for p in parts {
            match p.as_rule() {
                Rule::mesh_units => mesh.units = Some(self.text(&next(&mut p.into_inner()))),
                Rule::vec3 => mesh.at = Some(self.tuple(p)),
                Rule::rotation => mesh.rotations.push(self.rotation(p)),
                Rule::mesh_voxel => mesh.voxel = Some(self.quantity(next(&mut p.into_inner()))),
                _ => {}
            }
        }
        mesh
    }

    pub(super) fn obstacle(&self, pair: P) -> Obstacle {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let _keyword = next(&mut inner);
        let name = self.text(&next(&mut inner));
        let shapes = inner
            .filter_map(|s| self.good(s, Rule::shape_entry, span))
            .map(|s| self.shape(s))
            .collect();
        Obstacle { name, shapes, span }
    }

    pub(super) fn occupancy(&self, pair: P) -> Occupancy {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let name = self.text(&next(&mut inner));
        let stmts = inner
            .filter_map(|s| self.good(s, Rule::occupancy_stmt_entry, span))
            .map(|s| self.occupancy_stmt(s))
            .collect();
        Occupancy { name, stmts, span }
    }

    pub(super) fn condition(&self, pair: P) -> Condition {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let name = self.text(&next(&mut inner));
        let stmts = inner
            .filter_map(|s| self.good(s, Rule::condition_stmt_entry, span))
            .map(|s| {
                let s_span = self.span(&s);
                match s.as_rule() {
                    Rule::cond_weight => {
                        ConditionStmt::Weight(self.quantity(next(&mut s.into_inner())), s_span)
                    }
                    Rule::cond_robot => {
                        let mut parts = s.into_inner();
                        let name = self.text(&next(&mut parts));
                        let stmts = parts
                            .filter_map(|p| self.good(p, Rule::cond_robot_stmt_entry, s_span))
                            .map(|p| self.robot_stmt(p))
                            .collect();
                        ConditionStmt::Robot {
                            name,
                            stmts,
                            span: s_span,
                        }
                    }
                    _ => ConditionStmt::Operators(
                        s.into_inner()
                            .filter(|p| p.as_rule() == Rule::ident)
                            .map(|p| self.text(&p))
                            .collect(),
                        s_span,
                    ),
                }
            })
            .collect();
        Condition { name, stmts, span }
    }

    pub(super) fn peak(&self, pair: P) -> Quantity {
        self.quantity(next(&mut pair.into_inner()))
    }

    pub(super) fn occupancy_stmt(&self, pair: P) -> OccupancyStmt {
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
            Rule::thickness => OccupancyStmt::Thickness(self.quantity(next(&mut parts)), span),
            _ => OccupancyStmt::Height(self.range(next(&mut parts)), span),
        }
    }

    pub(super) fn param(&self, pair: P) -> Param {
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

    pub(super) fn constraint(&self, pair: P) -> Constraint {
        let span = self.span(&pair);
        // Without a trailing comment, which pest's implicit whitespace may
        // leave in the pair.
        let written = pair.as_str();
        let text = written[..trimmed_len(written)]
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
}
