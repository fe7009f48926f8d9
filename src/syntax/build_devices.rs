//! Stage 1: pest parse tree -> AST for the robot, sensor, objective and
//! solver items (the rest of the builder is in `build.rs`).

use super::Rule;
use super::ast::*;
use super::build::{Builder, P, next};
use crate::ir::Span;

impl Builder {
    pub(super) fn robot(&self, pair: P) -> Robot {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let name = self.text(&next(&mut inner));
        let mut rest: Vec<P> = inner.collect();
        let urdf = if rest
            .first()
            .is_some_and(|p| p.as_rule() == Rule::robot_source)
        {
            let source = rest.remove(0);
            Some(self.string(next(&mut source.into_inner())))
        } else {
            None
        };
        let stmts = rest
            .into_iter()
            .filter_map(|s| self.good(s, Rule::robot_stmt_entry, span))
            .filter(|s| s.as_rule() != Rule::dh || self.dh_rows_ok(s, span))
            .map(|s| self.robot_stmt(s))
            .collect();
        Robot {
            name,
            urdf,
            stmts,
            span,
        }
    }

    /// Reports every DH row that does not have four values; false (and the
    /// robot's block marked broken, so that its chain is not also reported
    /// missing) when there is one.
    fn dh_rows_ok(&self, dh: &P, block: Span) -> bool {
        let mut ok = true;
        for row in dh
            .clone()
            .into_inner()
            .filter(|p| p.as_rule() == Rule::dh_row)
        {
            let values = row.clone().into_inner().skip(1).count();
            if values == 4 {
                continue;
            }
            let joint = row
                .clone()
                .into_inner()
                .next()
                .map(|p| p.as_str().to_string())
                .unwrap_or_default();
            let missing = ["a", "alpha", "d", "theta"][values.min(4)..].join(", ");
            let (message, label) = if values < 4 {
                (
                    format!("the DH row of `{joint}` has {values} of its four values"),
                    format!("{missing} missing"),
                )
            } else {
                (
                    format!("the DH row of `{joint}` has {values} values, not four"),
                    "too many values".to_string(),
                )
            };
            self.report(
                crate::diag::Diagnostic::error(
                    super::PARSE_ERROR,
                    message,
                    self.span(&row),
                    label,
                )
                .with_help(format!(
                    "write a, alpha, d and theta on the row, for example `{joint}: 0 cm 90 deg 60 cm 0 deg`"
                )),
            );
            ok = false;
        }
        if !ok {
            self.mark_broken(block);
        }
        ok
    }

    pub(super) fn robot_stmt(&self, pair: P) -> RobotStmt {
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
                        let value = next(&mut jp);
                        if value.as_rule() == Rule::joint_pin {
                            let at_span = self.span(&value);
                            let q = self.quantity(next(&mut value.into_inner()));
                            JointDecl {
                                name,
                                range: Range {
                                    lo: q.clone(),
                                    hi: q,
                                    span: at_span,
                                },
                                pinned: true,
                                span: joint_span,
                            }
                        } else {
                            JointDecl {
                                name,
                                range: self.range(value),
                                pinned: false,
                                span: joint_span,
                            }
                        }
                    })
                    .collect(),
                span,
            },
            Rule::padding => RobotStmt::Padding(self.quantity(next(&mut parts)), span),
            Rule::thickness => RobotStmt::Thickness(self.quantity(next(&mut parts)), span),
            Rule::mounted => RobotStmt::Mounted {
                names: parts.map(|name| self.text(&name)).collect(),
                span,
            },
            Rule::packages => RobotStmt::Packages(parts.map(|p| self.string(p)).collect(), span),
            Rule::voxel => RobotStmt::Voxel(self.quantity(next(&mut parts)), span),
            Rule::stopping => RobotStmt::Stopping(self.quantity(next(&mut parts)), span),
            Rule::task => RobotStmt::Task {
                file: self.string(next(&mut parts)),
                share: parts.next().map(|q| self.quantity(q)),
                span,
            },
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
            Rule::link_mesh => LinkBody::Mesh(self.mesh_ref(bp, span)),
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

    pub(super) fn sensor(&self, pair: P) -> Sensor {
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
        let stmts = parts
            .filter_map(|s| self.good(s, Rule::sensor_stmt_entry, span))
            .map(|s| self.sensor_stmt(s))
            .collect();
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
            Rule::resolution => {
                let q = self.quantity(next(&mut parts));
                // The percentage's number, without the `%`.
                let growth = parts.next().map(|p| {
                    let mut text = self.text(&p);
                    text.value = text.value.trim_end_matches('%').trim().to_string();
                    text
                });
                SensorStmt::Resolution(q, growth, span)
            }
            Rule::scan => {
                let (mut range, mut step, mut beam, mut planes) = (None, None, None, None);
                for p in parts {
                    match p.as_rule() {
                        Rule::scan_step => step = Some(self.quantity(next(&mut p.into_inner()))),
                        Rule::beam_size => beam = Some(self.quantity(next(&mut p.into_inner()))),
                        Rule::scan_planes => {
                            planes = Some(p.into_inner().map(|q| self.quantity(q)).collect())
                        }
                        _ => range = Some(self.quantity(p)),
                    }
                }
                SensorStmt::Scan {
                    range,
                    step,
                    beam,
                    planes,
                    span,
                }
            }
            Rule::beams => {
                let (mut length, mut spacing, mut beam) = (None, None, None);
                for p in parts {
                    match p.as_rule() {
                        Rule::beam_spacing => {
                            spacing = Some(self.quantity(next(&mut p.into_inner())))
                        }
                        Rule::beam_size => beam = Some(self.quantity(next(&mut p.into_inner()))),
                        _ => length = Some(self.quantity(p)),
                    }
                }
                SensorStmt::Beams {
                    length,
                    spacing,
                    beam,
                    span,
                }
            }
            Rule::response => SensorStmt::Response(self.quantity(next(&mut parts)), span),
            Rule::detects => SensorStmt::Detects(self.quantity(next(&mut parts)), span),
            Rule::slice => SensorStmt::Slice(self.quantity(next(&mut parts)), span),
            Rule::subrays => SensorStmt::Subrays(self.text(&next(&mut parts)), span),
            Rule::mount => SensorStmt::Mount(self.mount(next(&mut parts)), span),
            _ => SensorStmt::Look(self.look(next(&mut parts)), span),
        }
    }

    /// `(EXPR, EXPR, EXPR)`.
    fn moving_point(&self, pair: P) -> [Expr; 3] {
        let mut coords = pair.into_inner();
        let x = self.expr(next(&mut coords));
        let y = self.expr(next(&mut coords));
        let z = self.expr(next(&mut coords));
        [x, y, z]
    }

    fn mount(&self, pair: P) -> Mount {
        let rule = pair.as_rule();
        let mut parts = pair.into_inner();
        match rule {
            Rule::mount_circle => {
                let centre = next(&mut parts);
                let centre = if centre.as_rule() == Rule::moving_point {
                    Centre::Moving(self.moving_point(centre))
                } else {
                    Centre::Fixed(self.tuple(centre))
                };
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
                let target = next(&mut parts);
                if target.as_rule() == Rule::moving_point {
                    return Look::AtMoving {
                        target: self.moving_point(target),
                        up: parts.next().map(|d| self.direction(d)),
                    };
                }
                Look::At {
                    target: self.tuple(target),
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
                let tilt = self.expr(next(&mut parts));
                Look::PanTilt {
                    pan,
                    tilt,
                    roll: parts.next().map(|r| self.expr(r)),
                }
            }
        }
    }

    pub(super) fn objective(&self, pair: P) -> Objective {
        let span = self.span(&pair);
        let stmts = pair
            .into_inner()
            .filter_map(|s| self.good(s, Rule::objective_stmt_entry, span))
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
                    Rule::obj_safety => ObjectiveStmt::Safety {
                        constrain: next(&mut parts).as_str() == "constrain",
                        weight: parts.next().map(|w| self.quantity(w)),
                        span: s_span,
                    },
                    Rule::obj_conditions => ObjectiveStmt::Conditions {
                        how: self.text(&next(&mut parts)),
                        level: parts.next().map(|q| self.quantity(q)),
                        span: s_span,
                    },
                    Rule::obj_model => ObjectiveStmt::Model {
                        paper: next(&mut parts).as_str() == "paper",
                        span: s_span,
                    },
                    _ => ObjectiveStmt::Aggregate {
                        mean: next(&mut parts).as_str() == "mean",
                        span: s_span,
                    },
                }
            })
            .collect();
        Objective { stmts, span }
    }

    pub(super) fn solver(&self, pair: P) -> Solver {
        let span = self.span(&pair);
        let stmts = pair
            .into_inner()
            .filter_map(|s| self.good(s, Rule::solver_stmt_entry, span))
            .map(|s| {
                let s_span = self.span(&s);
                let rule = s.as_rule();
                let mut parts = s.into_inner();
                match rule {
                    Rule::mesh_tolerance => {
                        SolverStmt::MeshTolerance(self.quantity(next(&mut parts)), s_span)
                    }
                    Rule::solver_global => SolverStmt::Global(self.text(&next(&mut parts)), s_span),
                    Rule::solver_samples => {
                        SolverStmt::Samples(self.text(&next(&mut parts)), s_span)
                    }
                    Rule::solver_starts => SolverStmt::Starts(self.text(&next(&mut parts)), s_span),
                    Rule::solver_coarse => SolverStmt::Coarse(self.text(&next(&mut parts)), s_span),
                    _ => SolverStmt::Evaluations(self.text(&next(&mut parts)), s_span),
                }
            })
            .collect();
        Solver { stmts, span }
    }
}
