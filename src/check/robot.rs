//! Stage 2: the robot (base, DH table or elementary chain, joints, links,
//! sampling) -> IR. DH rows become elementary transforms:
//! standard `Rz(theta + q) Tz(d) Tx(a) Rx(alpha)` (prismatic `Tz(d + q)`),
//! modified `Rx(alpha) Tx(a) Rz(theta + q) Tz(d)`.

use super::Checker;
use super::codes;
use super::values::axis_index;
use crate::diag::Diagnostic;
use crate::ir::{self, Axis, Dimension, Elementary, JointKind, Span};
use crate::syntax::ast::{self, DhConvention, ElementaryValue, LinkBody, RobotStmt, Sample};
use std::collections::HashMap;

/// More sampled configurations than this would make P_R slower to estimate
/// than any optimisation is worth.
pub const MAX_SAMPLES: u64 = 10_000_000;

fn ir_axis(a: ast::Axis) -> Axis {
    [Axis::X, Axis::Y, Axis::Z][axis_index(a)]
}

impl Checker {
    pub(super) fn robot(&mut self, r: &ast::Robot) -> Option<ir::Robot> {
        let mut base: Option<(Option<(ir::Vec3, ir::Mat3)>, Span)> = None;
        let mut chain: Option<(&RobotStmt, Span)> = None;
        let mut links: Option<(&Vec<ast::Link>, Span)> = None;
        let mut joints: Option<(&Vec<ast::JointDecl>, Span)> = None;
        let mut padding: Option<(Option<f64>, Span)> = None;
        let mut sample: Option<(&Sample, Span)> = None;
        for stmt in &r.stmts {
            match stmt {
                RobotStmt::Base {
                    at,
                    rotations,
                    span,
                } => {
                    let p = self.point(at, "the base position");
                    let m = self.rotations(rotations);
                    self.once(&mut base, p.zip(m), *span, "the base");
                }
                RobotStmt::Dh { span, .. } | RobotStmt::Chain { span, .. } => self.once(
                    &mut chain,
                    stmt,
                    *span,
                    "the kinematic chain (`dh` or `chain`)",
                ),
                RobotStmt::Links { links: l, span } => self.once(&mut links, l, *span, "`links`"),
                RobotStmt::Joints { joints: j, span } => {
                    self.once(&mut joints, j, *span, "`joints`")
                }
                RobotStmt::Padding(q, span) => {
                    let v = self.non_negative(q, Dimension::Length, "the padding");
                    self.once(&mut padding, v, *span, "the padding");
                }
                RobotStmt::Sample(s, span) => self.once(&mut sample, s, *span, "the sampling"),
            }
        }
        let Some((joint_decls, _)) = joints else {
            self.missing(
                r.span,
                "the joint ranges",
                "joints { q1 in -180 deg .. 180 deg }",
            );
            return None;
        };
        let decls = self.joints(joint_decls)?;
        let Some((chain, _)) = chain else {
            self.missing(
                r.span,
                "the kinematic chain",
                "dh standard { q1: 0 cm 90 deg 60 cm 0 deg }",
            );
            return None;
        };
        let frames = self.frames(chain, &decls)?;
        let bodies = match links {
            Some((l, _)) => self.links(l, frames.len())?,
            None => {
                self.missing(
                    r.span,
                    "the link geometry",
                    "links { 1: capsule radius 8 cm }",
                );
                return None;
            }
        };
        let sampling = match sample {
            Some((s, span)) => self.sampling(s, span, &decls)?,
            None => {
                self.missing(
                    r.span,
                    "the configuration sampling",
                    "sample grid 24 x 10 x 18",
                );
                return None;
            }
        };
        let (base_position_m, base_rotation) = match base {
            Some((b, _)) => b?,
            None => ([0.0; 3], ir::IDENTITY),
        };
        let padding_m = match padding {
            Some((p, _)) => p?,
            None => 0.0,
        };
        Some(ir::Robot {
            name: r.name.value.clone(),
            base_position_m,
            base_rotation,
            joints: decls.into_iter().map(|d| d.joint).collect(),
            frames,
            bodies,
            padding_m,
            sampling,
            span: Some(r.span),
        })
    }

    fn joints(&mut self, decls: &[ast::JointDecl]) -> Option<Vec<JointInfo>> {
        self.duplicates(decls.iter().map(|d| &d.name), "joint");
        let mut out = Vec::new();
        let mut ok = true;
        let mut seen = std::collections::HashSet::new();
        for d in decls {
            if !seen.insert(d.name.value.as_str()) {
                continue;
            }
            let what = format!("the range of joint `{}`", d.name.value);
            let Some((_, dim)) = self.any_value(&d.range.lo, &what) else {
                ok = false;
                continue;
            };
            let (kind, dimension) = match dim {
                Dimension::Length => (JointKind::Prismatic, Dimension::Length),
                Dimension::Angle => (JointKind::Revolute, Dimension::Angle),
                Dimension::None => {
                    self.push(
                        Diagnostic::error(codes::MISSING_UNIT, format!("{what} needs a unit"), d.range.lo.span, "an angle or a length expected")
                            .with_help(format!(
                                "a revolute joint's range is in angles (`{} deg`), a prismatic joint's in lengths (`{} cm`)",
                                super::values::short(&d.range.lo.number_text),
                                super::values::short(&d.range.lo.number_text)
                            )),
                    );
                    ok = false;
                    continue;
                }
            };
            match self.range(&d.range, dimension, &what, true) {
                Some(range) => out.push(JointInfo {
                    joint: ir::Joint {
                        name: d.name.value.clone(),
                        kind,
                        range,
                        span: Some(d.span),
                    },
                    span: d.name.span,
                }),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn frames(&mut self, chain: &RobotStmt, joints: &[JointInfo]) -> Option<Vec<Vec<Elementary>>> {
        let index: HashMap<&str, usize> = joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.joint.name.as_str(), i))
            .collect();
        let mut driven: Vec<Option<Span>> = vec![None; joints.len()];
        let mut frames = Vec::new();
        let mut ok = true;
        let drive = |this: &mut Self,
                     name: &ast::Spanned<String>,
                     driven: &mut Vec<Option<Span>>|
         -> Option<usize> {
            let Some(&j) = index.get(name.value.as_str()) else {
                // Suggest only joints that no row drives yet.
                let names: Vec<&str> = joints
                    .iter()
                    .zip(driven.iter())
                    .filter(|(_, d)| d.is_none())
                    .map(|(j, _)| j.joint.name.as_str())
                    .collect();
                this.push(
                    Diagnostic::error(
                        codes::DH_JOINT_MISMATCH,
                        format!("joint `{}` has no range in `joints`", name.value),
                        name.span,
                        "not in `joints`",
                    )
                    .with_help(match super::closest(&name.value, names) {
                        Some(c) => format!("did you mean `{c}`?"),
                        None => {
                            format!("add `{} in LOW .. HIGH` to the `joints` block", name.value)
                        }
                    }),
                );
                return None;
            };
            if let Some(first) = driven[j] {
                this.push(
                    Diagnostic::error(
                        codes::DH_JOINT_MISMATCH,
                        format!("joint `{}` drives two rows", name.value),
                        name.span,
                        "second use",
                    )
                    .with_secondary(first, "first use")
                    .with_help("each joint variable appears in exactly one row"),
                );
                return None;
            }
            driven[j] = Some(name.span);
            Some(j)
        };
        match chain {
            RobotStmt::Dh {
                convention, rows, ..
            } => {
                for row in rows {
                    let j = drive(self, &row.joint, &mut driven);
                    let a = self.value(&row.a, Dimension::Length, "the DH `a`");
                    let alpha = self.value(&row.alpha, Dimension::Angle, "the DH `alpha`");
                    let d = self.value(&row.d, Dimension::Length, "the DH `d`");
                    let theta = self.value(&row.theta, Dimension::Angle, "the DH `theta`");
                    let (Some(j), Some(a), Some(alpha), Some(d), Some(theta)) =
                        (j, a, alpha, d, theta)
                    else {
                        ok = false;
                        continue;
                    };
                    let prismatic = joints[j].joint.kind == JointKind::Prismatic;
                    let (rz, tz) = if prismatic {
                        (
                            Elementary::Rotate {
                                axis: Axis::Z,
                                rad: theta,
                            },
                            Elementary::Joint {
                                joint: j,
                                axis: Axis::Z,
                                offset: d,
                            },
                        )
                    } else {
                        (
                            Elementary::Joint {
                                joint: j,
                                axis: Axis::Z,
                                offset: theta,
                            },
                            Elementary::Translate {
                                axis: Axis::Z,
                                m: d,
                            },
                        )
                    };
                    let tx = Elementary::Translate {
                        axis: Axis::X,
                        m: a,
                    };
                    let rx = Elementary::Rotate {
                        axis: Axis::X,
                        rad: alpha,
                    };
                    let list = match convention {
                        DhConvention::Standard => vec![rz, tz, tx, rx],
                        DhConvention::Modified => vec![rx, tx, rz, tz],
                    };
                    frames.push(list.into_iter().filter(|e| !is_identity(e)).collect());
                }
            }
            RobotStmt::Chain { rows, .. } => {
                for (k, row) in rows.iter().enumerate() {
                    if row.frame.value.parse::<usize>().ok() != Some(k + 1) {
                        self.push(
                            Diagnostic::error(
                                codes::UNKNOWN_FRAME,
                                format!("chain row {} is numbered `{}`", k + 1, row.frame.value),
                                row.frame.span,
                                "out of order",
                            )
                            .with_help(format!(
                                "number the chain's rows 1, 2, 3, ... in order; this one is `{}:`",
                                k + 1
                            )),
                        );
                        ok = false;
                    }
                    let mut list = Vec::new();
                    for e in &row.transforms {
                        match self.elementary(
                            e,
                            &mut |this, name| drive(this, name, &mut driven),
                            joints,
                        ) {
                            Some(el) => list.push(el),
                            None => ok = false,
                        }
                    }
                    frames.push(list);
                }
            }
            _ => {}
        }
        for (j, info) in joints.iter().enumerate() {
            if driven[j].is_none() && ok {
                self.push(
                    Diagnostic::error(
                        codes::DH_JOINT_MISMATCH,
                        format!(
                            "joint `{}` has a range but no row in the chain",
                            info.joint.name
                        ),
                        info.span,
                        "never used by the chain",
                    )
                    .with_help("add a row for it, or remove its range"),
                );
                ok = false;
            }
        }
        ok.then_some(frames)
    }

    fn elementary(
        &mut self,
        e: &ast::Elementary,
        drive: &mut dyn FnMut(&mut Self, &ast::Spanned<String>) -> Option<usize>,
        joints: &[JointInfo],
    ) -> Option<Elementary> {
        let axis = ir_axis(e.axis);
        let dimension = if e.rotate {
            Dimension::Angle
        } else {
            Dimension::Length
        };
        match &e.value {
            ElementaryValue::Constant(q) => {
                let v = self.value(
                    q,
                    dimension,
                    if e.rotate {
                        "a rotation"
                    } else {
                        "a translation"
                    },
                )?;
                Some(if e.rotate {
                    Elementary::Rotate { axis, rad: v }
                } else {
                    Elementary::Translate { axis, m: v }
                })
            }
            ElementaryValue::Joint { name, offset } => {
                let j = drive(self, name)?;
                let kind = joints[j].joint.kind;
                if (kind == JointKind::Revolute) != e.rotate {
                    let (is, needs) = if e.rotate {
                        ("prismatic", "translate")
                    } else {
                        ("revolute", "rotate")
                    };
                    self.push(
                        Diagnostic::error(codes::DH_JOINT_MISMATCH, format!("joint `{}` is {is}, but this row moves it the other way", name.value), e.span, "here")
                            .with_secondary(joints[j].span, "its range decides its kind")
                            .with_help(format!("use `{needs} {:?} {}`, or give the joint a range in the other unit", e.axis, name.value).to_lowercase()),
                    );
                    return None;
                }
                let offset = match offset {
                    Some((sign, q)) => sign * self.value(q, dimension, "a joint offset")?,
                    None => 0.0,
                };
                Some(Elementary::Joint {
                    joint: j,
                    axis,
                    offset,
                })
            }
        }
    }

    fn links(&mut self, links: &[ast::Link], n_frames: usize) -> Option<Vec<ir::Body>> {
        let mut out = Vec::new();
        let mut ok = true;
        for link in links {
            let frame = link.frame.value.parse::<usize>().ok();
            let segment = matches!(link.body, LinkBody::Segment { .. });
            let valid = match frame {
                Some(f) if segment => (1..=n_frames).contains(&f),
                Some(f) => f <= n_frames,
                None => false,
            };
            if !valid {
                let range = if segment {
                    format!("1 to {n_frames}")
                } else {
                    format!("0 to {n_frames}")
                };
                self.push(
                    Diagnostic::error(
                        codes::UNKNOWN_FRAME,
                        format!("the chain has no link `{}`", link.frame.value),
                        link.frame.span,
                        "no such frame",
                    )
                    .with_help(if segment {
                        format!(
                            "a segment `N:` runs from frame N-1 to frame N; N goes from {range}"
                        )
                    } else {
                        format!("frames go from {range} (0 is the base)")
                    }),
                );
                ok = false;
                continue;
            }
            let f = frame.unwrap_or(0);
            let body = match &link.body {
                LinkBody::Segment { capsule, radius } => self
                    .positive(radius, Dimension::Length, "the link radius")
                    .map(|radius_m| ir::Body::Segment {
                        from_frame: f - 1,
                        to_frame: f,
                        radius_m,
                        capsule: *capsule,
                    }),
                LinkBody::Sphere { radius, centre } => {
                    let r = self.positive(radius, Dimension::Length, "the sphere radius");
                    let c = match centre {
                        Some(c) => self.point(c, "the sphere centre"),
                        None => Some([0.0; 3]),
                    };
                    r.zip(c).map(|(radius_m, centre_m)| ir::Body::Attached {
                        frame: f,
                        shape: ir::Shape::Sphere { centre_m, radius_m },
                    })
                }
                LinkBody::Box {
                    size,
                    centre,
                    rotations,
                } => {
                    let shape = ast::Shape::BoxCentre {
                        centre: centre.clone().unwrap_or_else(|| origin_tuple(size)),
                        size: size.clone(),
                        rotations: rotations.clone(),
                        span: link.span,
                    };
                    self.shape(&shape)
                        .map(|shape| ir::Body::Attached { frame: f, shape })
                }
            };
            match body {
                Some(b) => out.push(b),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn sampling(&mut self, s: &Sample, span: Span, joints: &[JointInfo]) -> Option<ir::Sampling> {
        let n = joints.len();
        match s {
            Sample::Grid(counts) => {
                let values: Vec<Option<u64>> = counts
                    .iter()
                    .map(|c| self.count(c, MAX_SAMPLES, "a grid count"))
                    .collect();
                let values: Vec<u64> = values.into_iter().collect::<Option<_>>()?;
                if values.len() != n {
                    self.push(
                        Diagnostic::error(
                            codes::SAMPLE_MISMATCH,
                            format!(
                                "the grid has {} counts but the robot has {n} joints",
                                values.len()
                            ),
                            span,
                            "one count per joint",
                        )
                        .with_help(format!(
                            "write {n} counts, for example `sample grid {}`",
                            vec!["10"; n.max(1)].join(" x ")
                        )),
                    );
                    return None;
                }
                let total = values.iter().try_fold(1u64, |acc, &v| {
                    acc.checked_mul(v).filter(|&t| t <= MAX_SAMPLES)
                });
                if total.is_none() {
                    self.push(
                        Diagnostic::error(
                            codes::SAMPLE_MISMATCH,
                            format!("the grid has more than {MAX_SAMPLES} configurations"),
                            span,
                            "too many samples",
                        )
                        .with_help("use fewer values per joint, or `sample halton N`"),
                    );
                    return None;
                }
                Some(ir::Sampling::Grid {
                    counts: values.into_iter().map(|v| v as usize).collect(),
                })
            }
            Sample::Halton(count) => Some(ir::Sampling::Halton {
                n: self.count(count, MAX_SAMPLES, "the number of samples")? as usize,
            }),
            Sample::List(configs) => {
                if configs.is_empty() {
                    self.push(
                        Diagnostic::error(codes::SAMPLE_MISMATCH, "the list of configurations is empty", span, "no configuration")
                            .with_help("give at least one configuration, one value per joint: `(0 deg, 30 deg, 45 deg)`"),
                    );
                    return None;
                }
                let mut out = Vec::new();
                let mut ok = true;
                for config in configs {
                    if config.items.len() != n {
                        self.push(
                            Diagnostic::error(
                                codes::SAMPLE_MISMATCH,
                                format!(
                                    "this configuration has {} values but the robot has {n} joints",
                                    config.items.len()
                                ),
                                config.span,
                                "one value per joint",
                            )
                            .with_help("give one value per joint, in the order of `joints`"),
                        );
                        ok = false;
                        continue;
                    }
                    let mut values = Vec::new();
                    for (q, j) in config.items.iter().zip(joints) {
                        let d = if j.joint.kind == JointKind::Revolute {
                            Dimension::Angle
                        } else {
                            Dimension::Length
                        };
                        match self.value(q, d, &format!("the value of joint `{}`", j.joint.name)) {
                            Some(v) => values.push(v),
                            None => ok = false,
                        }
                    }
                    out.push(values);
                }
                ok.then_some(ir::Sampling::List { configs: out })
            }
        }
    }
}

struct JointInfo {
    joint: ir::Joint,
    span: Span,
}

fn is_identity(e: &Elementary) -> bool {
    matches!(e, Elementary::Translate { m, .. } if *m == 0.0)
        || matches!(e, Elementary::Rotate { rad, .. } if *rad == 0.0)
}

/// `(0 m, 0 m, 0 m)` with the span of `t`, for a default box centre.
fn origin_tuple(t: &ast::Tuple) -> ast::Tuple {
    let zero = ast::Quantity {
        number: 0.0,
        number_text: "0".into(),
        unit: Some(ast::Spanned {
            value: "m".into(),
            span: t.span,
        }),
        span: t.span,
    };
    ast::Tuple {
        items: vec![zero.clone(), zero.clone(), zero],
        span: t.span,
    }
}
