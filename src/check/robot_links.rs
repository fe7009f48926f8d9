//! Stage 2: a robot's link geometry and configuration sampling -> IR.

use super::robot::JointInfo;
use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{self, Dimension, JointKind, Span};
use crate::syntax::ast::{self, LinkBody, Sample};

/// More sampled configurations than this would make P_R slower to estimate
/// than any optimisation is worth.
pub const MAX_SAMPLES: u64 = 10_000_000;

impl Checker {
    pub(super) fn links(
        &mut self,
        links: &[ast::Link],
        n_frames: usize,
        padding_m: f64,
        voxel_m: f64,
    ) -> Option<Vec<ir::Body>> {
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
                LinkBody::Mesh(m) => self
                    .mesh_shape(m, padding_m, Some(voxel_m))
                    .map(|shape| ir::Body::Attached { frame: f, shape }),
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

    pub(super) fn sampling(
        &mut self,
        s: &Sample,
        span: Span,
        joints: &[JointInfo],
    ) -> Option<ir::Sampling> {
        let n = joints.len();
        let counted = |k: usize, what: &str| format!("{k} {what}{}", if k == 1 { "" } else { "s" });
        if n == 0 && !matches!(s, Sample::Halton(_)) {
            // One count or value per joint means nothing to write here.
            self.push(
                Diagnostic::error(
                    codes::SAMPLE_MISMATCH,
                    "the robot declares no joints, so its configurations have nothing to sample",
                    span,
                    "a sampling of no joints",
                )
                .with_help(
                    "declare the joints that move it in `joints { q1 in -180 deg .. 180 deg }`; a robot that never moves is an obstacle: `obstacle NAME { ... }`",
                ),
            );
            return None;
        }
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
                                "the grid has {} but the robot has {}",
                                counted(values.len(), "count"),
                                counted(n, "joint")
                            ),
                            span,
                            "one count per joint",
                        )
                        .with_help(format!(
                            "write {}, one per joint, for example `sample grid {}`",
                            counted(n, "count"),
                            vec!["10"; n].join(" x ")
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
                                    "this configuration has {} but the robot has {}",
                                    counted(config.items.len(), "value"),
                                    counted(n, "joint")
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
