//! Stage 2: the robot (base, DH table or elementary chain, joints, links,
//! sampling) -> IR. DH rows become elementary transforms:
//! standard `Rz(theta + q) Tz(d) Tx(a) Rx(alpha)` (prismatic `Tz(d + q)`),
//! modified `Rx(alpha) Tx(a) Rz(theta + q) Tz(d)`.

use super::Checker;
use super::codes;
use super::values::axis_index;
use crate::diag::Diagnostic;
use crate::ir::{self, Axis, Dimension, Elementary, JointKind, Span};
use crate::syntax::ast::{self, DhConvention, ElementaryValue, RobotStmt, Sample};
use std::collections::HashMap;

fn ir_axis(a: ast::Axis) -> Axis {
    [Axis::X, Axis::Y, Axis::Z][axis_index(a)]
}

/// What the robot may name in `mounted on`: the obstacle items (as
/// written, so that an obstacle with an error is still a known name), the
/// occupancy items (for a clearer message) and the checked obstacles.
pub(super) struct SceneNames<'a> {
    pub obstacle_items: &'a [&'a ast::Obstacle],
    pub occupancy_items: &'a [&'a ast::Occupancy],
    pub obstacles: &'a [ir::Obstacle],
}

impl Checker {
    pub(super) fn robot(&mut self, r: &ast::Robot, scene: &SceneNames) -> Option<ir::Robot> {
        let mut base: Option<(Option<(ir::Vec3, ir::Mat3)>, Span)> = None;
        let mut chain: Option<(&RobotStmt, Span)> = None;
        let mut links: Option<(&Vec<ast::Link>, Span)> = None;
        let mut joints: Option<(&Vec<ast::JointDecl>, Span)> = None;
        let mut padding: Option<(Option<f64>, Span)> = None;
        let mut sample: Option<(&Sample, Span)> = None;
        let mut thickness: Option<(Option<f64>, Span)> = None;
        let mut mounted: Option<(Option<Vec<usize>>, Span)> = None;
        let mut packages: Vec<ast::Spanned<String>> = Vec::new();
        let mut voxel: Option<(Option<f64>, Span)> = None;
        let mut task: Option<(TaskStmt, Span)> = None;
        let mut stopping: Option<(Option<f64>, Span)> = None;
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
                RobotStmt::Thickness(q, span) => {
                    let v = self.positive(q, Dimension::Length, "the thickness");
                    self.once(&mut thickness, v, *span, "the thickness");
                }
                RobotStmt::Mounted { names, span } => {
                    let m = self.mounted_on(names, scene);
                    if mounted.is_none() {
                        self.robot_spans.mounted = names.iter().map(|n| n.span).collect();
                    }
                    self.once(&mut mounted, m, *span, "`mounted on`");
                }
                RobotStmt::Packages(dirs, _) => packages.extend(dirs.iter().cloned()),
                RobotStmt::Voxel(q, span) => {
                    let v = self.positive(q, Dimension::Length, "the voxel side");
                    self.once(&mut voxel, v, *span, "the voxel side");
                }
                RobotStmt::Task { file, share, span } => {
                    self.once(&mut task, (file, share.as_ref()), *span, "the task")
                }
                RobotStmt::Stopping(q, span) => {
                    let v = self.positive(q, Dimension::Time, "the stopping time");
                    self.once(&mut stopping, v, *span, "the stopping time");
                }
            }
        }
        self.robot_spans.name = Some(r.name.span);
        self.robot_spans.base = base.as_ref().map(|(_, span)| *span);
        self.robot_spans.joints = joints.as_ref().map(|(_, span)| *span);
        let padding_m = match padding {
            Some((p, _)) => p?,
            None => 0.0,
        };
        let voxel_m = match voxel {
            Some((v, _)) => v?,
            None => super::meshes::DEFAULT_VOXEL_M,
        };
        let (decls, frames, parents, bodies, urdf) = match &r.urdf {
            Some(file) => {
                for (what, span) in [
                    ("a `dh` or `chain` table", chain.map(|c| c.1)),
                    ("`links`", links.map(|l| l.1)),
                ] {
                    if let Some(span) = span {
                        self.push(
                            Diagnostic::error(
                                codes::NOT_APPLICABLE,
                                format!("{what} does not apply to a robot read from a URDF file"),
                                span,
                                "the URDF file gives this",
                            )
                            .with_help("remove it: the links, joints and collision geometry come from the file (narrow the joints' ranges in `joints`)"),
                        );
                    }
                }
                let robot = self.urdf_robot(file, &packages, padding_m, voxel_m)?;
                let decls = self.narrow_joints(robot.joints, joints.map(|j| j.0), file.span)?;
                self.robot_spans.links = vec![file.span; robot.bodies.len()];
                (
                    decls,
                    robot.frames,
                    robot.parents,
                    robot.bodies,
                    Some(robot.source),
                )
            }
            None => {
                if let Some(p) = packages.first() {
                    self.push(
                        Diagnostic::warning(
                            codes::NOT_APPLICABLE,
                            "`packages` applies only to a robot read from a URDF file",
                            p.span,
                            "not used",
                        )
                        .with_help("remove it, or read the robot with `robot NAME from urdf \"FILE\" { ... }`"),
                    );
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
                    Some((l, _)) => {
                        let bodies = self.links(l, frames.len(), padding_m, voxel_m)?;
                        self.robot_spans.links = l.iter().map(|link| link.span).collect();
                        bodies
                    }
                    None => {
                        self.missing(
                            r.span,
                            "the link geometry",
                            "links { 1: capsule radius 8 cm }",
                        );
                        return None;
                    }
                };
                (decls, frames, Vec::new(), bodies, None)
            }
        };
        let task = match task {
            Some(((file, share), span)) => {
                Some(self.task(file, share, sample.is_some(), span, &decls)?)
            }
            None => None,
        };
        let sampling = match sample {
            Some((s, span)) => {
                self.robot_spans.sample = Some(span);
                self.sampling(s, span, &decls)?
            }
            None if task.is_some() => {
                self.robot_spans.sample = task_span(&r.stmts);
                ir::Sampling::List {
                    configs: Vec::new(),
                }
            }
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
        let (thickness_m, thickness_span) = match thickness {
            Some((t, span)) => (t?, Some(span)),
            None => (ir::Robot::mean_body_thickness_m(&bodies, padding_m), None),
        };
        let mounted_on = match mounted {
            Some((m, _)) => m?,
            None => Vec::new(),
        };
        Some(ir::Robot {
            name: r.name.value.clone(),
            base_position_m,
            base_rotation,
            joints: decls.into_iter().map(|d| d.joint).collect(),
            frames,
            parents,
            urdf,
            task,
            bodies,
            padding_m,
            stopping_s: match stopping {
                Some((v, _)) => Some(v?),
                None => None,
            },
            sampling,
            thickness_m,
            thickness_span,
            mounted_on,
            span: Some(r.span),
        })
    }

    /// A URDF robot's joints, narrowed by the scenario's `joints` block:
    /// `NAME in LOW .. HIGH` within the file's limits, `NAME at VALUE` to
    /// hold it still.
    fn narrow_joints(
        &mut self,
        joints: Vec<ir::Joint>,
        decls: Option<&Vec<ast::JointDecl>>,
        file_span: Span,
    ) -> Option<Vec<JointInfo>> {
        let mut out: Vec<JointInfo> = joints
            .into_iter()
            .map(|joint| JointInfo {
                joint,
                span: file_span,
            })
            .collect();
        let Some(decls) = decls else {
            return Some(out);
        };
        self.duplicates(decls.iter().map(|d| &d.name), "joint");
        let mut ok = true;
        for d in decls {
            let Some(info) = out.iter_mut().find(|i| i.joint.name == d.name.value) else {
                let names: Vec<String> = out.iter().map(|i| i.joint.name.clone()).collect();
                self.push(
                    Diagnostic::error(
                        codes::UNKNOWN_NAME,
                        format!("the URDF file has no moving joint `{}`", d.name.value),
                        d.name.span,
                        "no such joint",
                    )
                    .with_help(
                        super::did_you_mean(&d.name.value, names.iter().map(String::as_str))
                            .unwrap_or_else(|| {
                                format!("the file's moving joints are: {}", names.join(", "))
                            }),
                    ),
                );
                ok = false;
                continue;
            };
            let dimension = match info.joint.kind {
                JointKind::Revolute => Dimension::Angle,
                JointKind::Prismatic => Dimension::Length,
            };
            let what = format!("the range of joint `{}`", d.name.value);
            let Some((lo, hi)) = self.range(&d.range, dimension, &what, true) else {
                ok = false;
                continue;
            };
            let (file_lo, file_hi) = info.joint.range;
            let slack = 1e-9 * (1.0 + file_hi.abs().max(file_lo.abs()));
            if lo < file_lo - slack || hi > file_hi + slack {
                let show = |v: f64| match dimension {
                    Dimension::Angle => format!("{:.6} deg", v.to_degrees()),
                    _ => format!("{:.6} m", v),
                };
                self.push(
                    Diagnostic::error(
                        codes::RANGE_ORDER,
                        format!(
                            "joint `{}` moves {} .. {} in the URDF file; the scenario's range goes beyond it",
                            d.name.value,
                            show(file_lo),
                            show(file_hi)
                        ),
                        d.range.span,
                        "outside the file's limits",
                    )
                    .with_help("a scenario narrows a URDF joint's range; it cannot widen it"),
                );
                ok = false;
                continue;
            }
            info.joint.range = (lo, hi);
            info.joint.span = Some(d.span);
            info.span = d.name.span;
        }
        ok.then_some(out)
    }
    /// The obstacles of `mounted on NAME, ...`: every shape of each named
    /// obstacle, as indices into the scenario's obstacles, in order.
    fn mounted_on(
        &mut self,
        names: &[ast::Spanned<String>],
        scene: &SceneNames,
    ) -> Option<Vec<usize>> {
        let mut indices = Vec::new();
        let mut ok = true;
        for name in names {
            if scene
                .obstacle_items
                .iter()
                .any(|o| o.name.value == name.value)
            {
                indices.extend(
                    scene
                        .obstacles
                        .iter()
                        .enumerate()
                        .filter(|(i, o)| o.name == name.value && !indices.contains(i))
                        .map(|(i, _)| i)
                        .collect::<Vec<_>>(),
                );
                continue;
            }
            ok = false;
            let occupancy = scene
                .occupancy_items
                .iter()
                .find(|o| o.name.value == name.value);
            let known = scene.obstacle_items.iter().map(|o| o.name.value.as_str());
            let help = match (occupancy, super::closest(&name.value, known)) {
                (Some(_), _) => format!(
                    "`{}` is an occupancy source, which says where the human may be; a robot stands on a static `obstacle` or `wall`",
                    name.value
                ),
                (None, Some(c)) => format!("did you mean `{c}`?"),
                (None, None) if scene.obstacle_items.is_empty() => {
                    "declare the table or plate the robot stands on as an `obstacle`, or remove `mounted on`".to_string()
                }
                (None, None) => {
                    let all: Vec<&str> = scene
                        .obstacle_items
                        .iter()
                        .map(|o| o.name.value.as_str())
                        .collect();
                    format!("the obstacles are: {}", all.join(", "))
                }
            };
            let mut d = Diagnostic::error(
                codes::UNKNOWN_NAME,
                format!(
                    "the robot is mounted on `{}`, which is not an obstacle",
                    name.value
                ),
                name.span,
                "not a static obstacle",
            )
            .with_help(help);
            if let Some(o) = occupancy {
                d = d.with_secondary(o.name.span, "an occupancy source");
            }
            self.push(d);
        }
        ok.then_some(indices)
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
                Dimension::Time => {
                    self.push(
                        Diagnostic::error(codes::WRONG_UNIT, format!("{what} is a time"), d.range.lo.span, "an angle or a length expected")
                            .with_help("a revolute joint's range is in angles (`deg`), a prismatic joint's in lengths (`cm`)"),
                    );
                    ok = false;
                    continue;
                }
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
                    .with_help(
                        super::did_you_mean(&name.value, names).unwrap_or_else(|| {
                            format!("add `{} in LOW .. HIGH` to the `joints` block", name.value)
                        }),
                    ),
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
}

/// A `task` statement's file and share.
type TaskStmt<'a> = (&'a ast::Spanned<String>, Option<&'a ast::Quantity>);

/// Where the robot's `task` statement is written.
fn task_span(stmts: &[RobotStmt]) -> Option<Span> {
    stmts.iter().find_map(|s| match s {
        RobotStmt::Task { span, .. } => Some(*span),
        _ => None,
    })
}

pub(super) struct JointInfo {
    pub joint: ir::Joint,
    pub span: Span,
}

fn is_identity(e: &Elementary) -> bool {
    matches!(e, Elementary::Translate { m, .. } if *m == 0.0)
        || matches!(e, Elementary::Rotate { rad, .. } if *rad == 0.0)
}
