//! Stage 2: the work cell, static obstacles and occupancy sources -> IR.

use super::Checker;
use super::codes;
use super::values::{normalise, rotation_matrix, written};
use crate::diag::Diagnostic;
use crate::ir::{self, Dimension, Span};
use crate::syntax::ast::{self, OccupancyStmt, Shape, WorkcellStmt};

impl Checker {
    pub(super) fn workcell(&mut self, w: &ast::Workcell) -> Option<ir::Workcell> {
        let mut extent: [Option<((f64, f64), Span)>; 3] = [None, None, None];
        let mut cell: Option<(Option<f64>, Span)> = None;
        let mut extent_seen = false;
        let mut ok = true;
        for stmt in &w.stmts {
            match stmt {
                WorkcellStmt::Extent { axes, .. } => {
                    extent_seen = true;
                    for (axis, range) in axes {
                        let a = super::values::axis_index(axis.value);
                        let name = ["x", "y", "z"][a];
                        match self.range(
                            range,
                            Dimension::Length,
                            &format!("the work cell's {name} extent"),
                            false,
                        ) {
                            Some(r) => {
                                let mut slot = extent[a];
                                self.once(&mut slot, r, axis.span, &format!("the {name} extent"));
                                extent[a] = slot;
                            }
                            None => ok = false,
                        }
                    }
                }
                WorkcellStmt::Cell(q, span) => {
                    let v = self.positive(q, Dimension::Length, "the cell size");
                    ok &= v.is_some();
                    self.once(&mut cell, v, *span, "the cell size");
                }
            }
        }
        let mut min_m = [0.0; 3];
        let mut max_m = [0.0; 3];
        for (a, e) in extent.iter().enumerate() {
            match e {
                Some(((lo, hi), _)) => {
                    min_m[a] = *lo;
                    max_m[a] = *hi;
                }
                None if ok => {
                    let name = ["x", "y", "z"][a];
                    let example = if extent_seen {
                        format!("{name} 0 cm .. 300 cm")
                    } else {
                        "extent x 0 cm .. 270 cm, y 0 cm .. 270 cm, z 0 cm .. 300 cm".to_string()
                    };
                    self.missing(w.span, &format!("the work cell's {name} extent"), &example);
                    ok = false;
                }
                None => {}
            }
        }
        let cell_m = match cell {
            Some((v, _)) => v,
            None => {
                self.missing(w.span, "the cell size", "cell 3 cm");
                None
            }
        };
        if !ok {
            return None;
        }
        Some(ir::Workcell {
            min_m,
            max_m,
            cell_m: cell_m?,
            span: Some(w.span),
        })
    }

    pub(super) fn obstacle(&mut self, o: &ast::Obstacle) -> Vec<ir::Obstacle> {
        if o.shapes.is_empty() {
            self.missing(
                o.span,
                &format!("the shape of `{}`", o.name.value),
                "box from (0 cm, 0 cm, 0 cm) to (10 cm, 10 cm, 10 cm)",
            );
        }
        o.shapes
            .iter()
            .filter_map(|s| self.shape(s).map(|shape| (shape, s.span())))
            .map(|(shape, span)| ir::Obstacle {
                name: o.name.value.clone(),
                shape,
                span: Some(span),
            })
            .collect()
    }

    pub(super) fn rotations(&mut self, rotations: &[ast::Rotation]) -> Option<ir::Mat3> {
        let mut list = Vec::new();
        let mut ok = true;
        for r in rotations {
            match self.value(&r.angle, Dimension::Angle, "a rotation angle") {
                Some(a) => list.push((r.axis, a)),
                None => ok = false,
            }
        }
        ok.then(|| rotation_matrix(&list))
    }

    pub(super) fn shape(&mut self, s: &Shape) -> Option<ir::Shape> {
        match s {
            Shape::Mesh(m) => self.mesh_shape(m, 0.0, None),
            Shape::BoxFromTo { from, to, span } => {
                let (a, b) = (
                    self.point(from, "a box corner"),
                    self.point(to, "a box corner"),
                );
                let (a, b) = (a?, b?);
                let mut centre_m = [0.0; 3];
                let mut half_extent_m = [0.0; 3];
                for k in 0..3 {
                    centre_m[k] = 0.5 * (a[k] + b[k]);
                    half_extent_m[k] = 0.5 * (a[k] - b[k]).abs();
                }
                if half_extent_m.iter().any(|&h| h <= 0.0) {
                    self.push(
                        Diagnostic::error(
                            codes::NON_POSITIVE,
                            "the box is flat: its corners share a coordinate",
                            *span,
                            "zero thickness",
                        )
                        .with_secondary(from.span, "one corner")
                        .with_secondary(to.span, "the opposite corner")
                        .with_help("give opposite corners that differ in x, y and z"),
                    );
                    return None;
                }
                Some(ir::Shape::Box {
                    centre_m,
                    half_extent_m,
                    rotation: ir::IDENTITY,
                })
            }
            Shape::BoxCentre {
                centre,
                size,
                rotations,
                ..
            } => {
                let c = self.point(centre, "the box centre");
                let sz = self.tuple(size, Dimension::Length, "the box size", &[3]);
                let rotation = self.rotations(rotations);
                let (c, sz, rotation) = (c?, sz?, rotation?);
                for (k, q) in size.items.iter().enumerate() {
                    if sz[k] <= 0.0 {
                        self.push(
                            Diagnostic::error(
                                codes::NON_POSITIVE,
                                "a box side must be positive",
                                q.span,
                                format!("side is {}", written(q)),
                            )
                            .with_help("write a size greater than zero"),
                        );
                        return None;
                    }
                }
                Some(ir::Shape::Box {
                    centre_m: c,
                    half_extent_m: [sz[0] / 2.0, sz[1] / 2.0, sz[2] / 2.0],
                    rotation,
                })
            }
            Shape::Cylinder {
                from,
                to,
                radius,
                span,
            } => {
                let (a, b) = (
                    self.point(from, "the cylinder's base"),
                    self.point(to, "the cylinder's top"),
                );
                let r = self.positive(radius, Dimension::Length, "the radius");
                let (a, b, radius_m) = (a?, b?, r?);
                let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let length_m = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let Some(axis) = normalise(d) else {
                    self.push(
                        Diagnostic::error(
                            codes::NON_POSITIVE,
                            "the cylinder has no length: its ends coincide",
                            *span,
                            "zero length",
                        )
                        .with_help("give two different end points"),
                    );
                    return None;
                };
                Some(ir::Shape::Cylinder {
                    base_m: a,
                    axis,
                    length_m,
                    radius_m,
                })
            }
            Shape::Sphere { centre, radius, .. } => {
                let c = self.point(centre, "the sphere's centre");
                let r = self.positive(radius, Dimension::Length, "the radius");
                Some(ir::Shape::Sphere {
                    centre_m: c?,
                    radius_m: r?,
                })
            }
            Shape::Capsule {
                from, to, radius, ..
            } => {
                let (a, b) = (
                    self.point(from, "a capsule end"),
                    self.point(to, "a capsule end"),
                );
                let r = self.positive(radius, Dimension::Length, "the radius");
                Some(ir::Shape::Capsule {
                    a_m: a?,
                    b_m: b?,
                    radius_m: r?,
                })
            }
        }
    }

    pub(super) fn occupancy(&mut self, o: &ast::Occupancy) -> Option<ir::Occupancy> {
        let mut distribution: Option<(Option<(f64, ir::Distribution)>, Span)> = None;
        let mut height: Option<(Option<(f64, f64)>, Span)> = None;
        let mut thickness: Option<(Option<f64>, Span)> = None;
        for stmt in &o.stmts {
            match stmt {
                OccupancyStmt::Height(range, span) => {
                    let r = self.range(range, Dimension::Length, "the height range", false);
                    self.once(&mut height, r, *span, "the height range");
                }
                OccupancyStmt::Thickness(q, span) => {
                    let v = self.positive(q, Dimension::Length, "the thickness");
                    self.once(&mut thickness, v, *span, "the thickness");
                }
                other => {
                    let d = self.distribution(other);
                    let span = match other {
                        OccupancyStmt::Uniform { span, .. }
                        | OccupancyStmt::Inside { span, .. }
                        | OccupancyStmt::LinearPoint { span, .. }
                        | OccupancyStmt::LinearRegion { span, .. }
                        | OccupancyStmt::Gaussian { span, .. }
                        | OccupancyStmt::Height(_, span)
                        | OccupancyStmt::Thickness(_, span) => *span,
                    };
                    self.once(&mut distribution, d, span, "the distribution");
                }
            }
        }
        if let Some((_, span)) = distribution {
            self.occupancy_spans.insert(
                o.name.value.clone(),
                (span, height.as_ref().map(|(_, span)| *span)),
            );
        }
        let Some((distribution, _)) = distribution else {
            self.missing(
                o.span,
                &format!("the distribution of `{}`", o.name.value),
                "linear peak 0.002 at (150 cm, 135 cm)",
            );
            return None;
        };
        let (peak, distribution) = distribution?;
        let height_m = match height {
            Some((h, _)) => Some(h?),
            None => None,
        };
        let (thickness_m, thickness_span) = match thickness {
            Some((t, span)) => (t?, Some(span)),
            None => (ir::DEFAULT_OCCUPANCY_THICKNESS_M, None),
        };
        Some(ir::Occupancy {
            name: o.name.value.clone(),
            peak,
            distribution,
            height_m,
            thickness_m,
            thickness_span,
            span: Some(o.span),
        })
    }

    fn distribution(&mut self, stmt: &OccupancyStmt) -> Option<(f64, ir::Distribution)> {
        match stmt {
            OccupancyStmt::Uniform { peak, .. } => Some((
                self.probability(peak, "the peak")?,
                ir::Distribution::Uniform,
            )),
            OccupancyStmt::Inside { shape, peak, .. } => {
                let p = self.probability(peak, "the peak");
                let shape = self.shape(shape);
                Some((p?, ir::Distribution::Inside { shape: shape? }))
            }
            OccupancyStmt::LinearPoint { peak, at, .. } => {
                let p = self.probability(peak, "the peak");
                let v = self.tuple(at, Dimension::Length, "the peak point", &[2, 3]);
                let (p, v) = (p?, v?);
                let axes = [true, true, v.len() == 3];
                let point = [v[0], v[1], v.get(2).copied().unwrap_or(0.0)];
                Some((
                    p,
                    ir::Distribution::Linear {
                        peak_min_m: point,
                        peak_max_m: point,
                        axes,
                    },
                ))
            }
            OccupancyStmt::LinearRegion { peak, from, to, .. } => {
                let p = self.probability(peak, "the peak");
                let a = self.tuple(
                    from,
                    Dimension::Length,
                    "a corner of the peak region",
                    &[2, 3],
                );
                let b = self.tuple(
                    to,
                    Dimension::Length,
                    "a corner of the peak region",
                    &[2, 3],
                );
                let (p, a, b) = (p?, a?, b?);
                if a.len() != b.len() {
                    self.push(
                        Diagnostic::error(
                            codes::BAD_VECTOR,
                            "the corners of the peak region have different numbers of coordinates",
                            to.span,
                            "here",
                        )
                        .with_secondary(from.span, "the other corner")
                        .with_help("give both corners as (x, y) or both as (x, y, z)"),
                    );
                    return None;
                }
                let mut lo = [0.0; 3];
                let mut hi = [0.0; 3];
                for k in 0..a.len() {
                    lo[k] = a[k].min(b[k]);
                    hi[k] = a[k].max(b[k]);
                }
                Some((
                    p,
                    ir::Distribution::Linear {
                        peak_min_m: lo,
                        peak_max_m: hi,
                        axes: [true, true, a.len() == 3],
                    },
                ))
            }
            OccupancyStmt::Gaussian {
                peak, mean, sigma, ..
            } => {
                let p = self.probability(peak, "the peak");
                let m = self.tuple(mean, Dimension::Length, "the mean", &[2, 3]);
                let s = self.tuple(sigma, Dimension::Length, "the spread", &[2, 3]);
                let (p, m, s) = (p?, m?, s?);
                if m.len() != s.len() {
                    self.push(
                        Diagnostic::error(
                            codes::BAD_VECTOR,
                            "the mean and the spread have different numbers of coordinates",
                            sigma.span,
                            "here",
                        )
                        .with_secondary(mean.span, "the mean")
                        .with_help("give both as (x, y) or both as (x, y, z)"),
                    );
                    return None;
                }
                let mut sigma_m = [None; 3];
                for (k, q) in sigma.items.iter().enumerate() {
                    if s[k] <= 0.0 {
                        self.push(
                            Diagnostic::error(
                                codes::NON_POSITIVE,
                                "a spread must be positive",
                                q.span,
                                format!("is {}", written(q)),
                            )
                            .with_help("write a standard deviation greater than zero"),
                        );
                        return None;
                    }
                    sigma_m[k] = Some(s[k]);
                }
                let mean_m = [m[0], m[1], m.get(2).copied().unwrap_or(0.0)];
                Some((p, ir::Distribution::Gaussian { mean_m, sigma_m }))
            }
            OccupancyStmt::Height(..) | OccupancyStmt::Thickness(..) => None,
        }
    }
}
