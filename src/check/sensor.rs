//! Stage 2: sensors (intrinsics, presets, mounts, orientation) -> IR.

use super::presets::{PRESETS, preset};
use super::values::{cross, dot, normalise, written};
use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{self, Dimension, Span, Vec3};
use crate::syntax::ast::{self, Look, Mount, SensorKind, SensorStmt};
use std::f64::consts::PI;

/// Image sides above this are refused (no real sensor has them, and the
/// memory estimate would overflow long before).
pub const MAX_IMAGE_SIDE: u64 = 16384;
pub const MAX_SUBRAYS: u64 = 16;

/// The default start direction of a circle mount with this unit normal:
/// +-z -> +x, +-x -> +y, +-y -> +z, otherwise normal x (0, 0, 1) (or
/// normal x (1, 0, 0) when the normal is vertical).
pub fn default_start_dir(normal: Vec3) -> Vec3 {
    let axis = |v: Vec3| {
        normal
            .iter()
            .zip(v)
            .all(|(a, b)| (a.abs() - b).abs() < 1e-12)
    };
    if axis([0.0, 0.0, 1.0]) {
        [1.0, 0.0, 0.0]
    } else if axis([1.0, 0.0, 0.0]) {
        [0.0, 1.0, 0.0]
    } else if axis([0.0, 1.0, 0.0]) {
        [0.0, 0.0, 1.0]
    } else {
        normalise(cross(normal, [0.0, 0.0, 1.0]))
            .or_else(|| normalise(cross(normal, [1.0, 0.0, 0.0])))
            .unwrap_or([1.0, 0.0, 0.0])
    }
}

impl Checker {
    pub(super) fn sensor(
        &mut self,
        s: &ast::Sensor,
        cell_m: f64,
        model: ir::Model,
    ) -> Option<ir::Sensor> {
        let kind = s.kind.value;
        let mut preset_slot: Option<(&ast::Spanned<String>, Span)> = None;
        let mut image: Option<(Option<(u32, u32)>, Span)> = None;
        let mut fov: Option<(Option<(f64, f64)>, Span)> = None;
        let mut range: Option<(Option<(f64, f64)>, Span)> = None;
        let mut resolution: Option<(Option<f64>, Span)> = None;
        let mut slice: Option<(Option<f64>, Span)> = None;
        let mut subrays: Option<(Option<u32>, Span)> = None;
        let mut mount: Option<(Option<ir::Mount>, Span)> = None;
        let mut look: Option<(Option<ir::Orientation>, Span)> = None;
        for stmt in &s.stmts {
            match stmt {
                SensorStmt::Preset(name, span) => {
                    self.once(&mut preset_slot, name, *span, "the preset")
                }
                SensorStmt::Image {
                    width,
                    height,
                    span,
                } => {
                    let w = self.count(width, MAX_IMAGE_SIDE, "the image width");
                    let h = self.count(height, MAX_IMAGE_SIDE, "the image height");
                    self.once(
                        &mut image,
                        w.zip(h).map(|(w, h)| (w as u32, h as u32)),
                        *span,
                        "the image size",
                    );
                }
                SensorStmt::Fov { h, v, span } => {
                    let fh = self.fov(h, "the horizontal field of view");
                    let fv = self.fov(v, "the vertical field of view");
                    self.once(&mut fov, fh.zip(fv), *span, "the field of view");
                }
                SensorStmt::Range(r, span) => {
                    let v = self.range(r, Dimension::Length, "the range", false);
                    let v = v.filter(|_| {
                        self.non_negative(&r.lo, Dimension::Length, "the minimum range")
                            .is_some()
                    });
                    self.once(&mut range, v, *span, "the range");
                }
                SensorStmt::Resolution(q, span) => {
                    if kind == SensorKind::Presence {
                        self.not_applicable(
                            *span,
                            "a presence sensor has no depth resolution",
                            "use `slice 3 cm` to set the width of its depth slices",
                        );
                        continue;
                    }
                    let v = self.positive(q, Dimension::Length, "the depth resolution");
                    self.once(&mut resolution, v, *span, "the depth resolution");
                }
                SensorStmt::Slice(q, span) => {
                    if kind == SensorKind::Depth {
                        self.not_applicable(
                            *span,
                            "a depth sensor's slices are as wide as its resolution",
                            "write `resolution 2 cm` instead",
                        );
                        continue;
                    }
                    let v = self.positive(q, Dimension::Length, "the slice width");
                    self.once(&mut slice, v, *span, "the slice width");
                }
                SensorStmt::Subrays(n, span) => {
                    let v = self.count(n, MAX_SUBRAYS, "the number of sub-rays per pixel side");
                    self.once(&mut subrays, v.map(|v| v as u32), *span, "the sub-rays");
                }
                SensorStmt::Mount(m, span) => {
                    let v = self.mount(m);
                    self.once(&mut mount, v, *span, "the mount");
                }
                SensorStmt::Look(l, span) => {
                    let v = self.look(l);
                    self.once(&mut look, v, *span, "the orientation");
                }
            }
        }
        let mut preset_name = None;
        let mut from_preset = None;
        if let Some((name, _)) = preset_slot {
            match preset(&name.value) {
                Some(p) => {
                    preset_name = Some(p.name.to_string());
                    from_preset = Some(p);
                }
                None => {
                    let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
                    let help = match super::closest(&name.value, names.iter().copied()) {
                        Some(c) => format!("did you mean `{c}`?"),
                        None => format!("the presets are {}", names.join(", ")),
                    };
                    self.push(
                        Diagnostic::error(
                            codes::UNKNOWN_NAME,
                            format!("no sensor preset `{}`", name.value),
                            name.span,
                            "unknown preset",
                        )
                        .with_help(help),
                    );
                    return None;
                }
            }
        }
        let name = &s.name.value;
        let (width_px, height_px) = match (image, from_preset) {
            (Some((v, _)), _) => v?,
            (None, Some(p)) => (p.width_px, p.height_px),
            (None, None) => {
                self.missing(
                    s.span,
                    &format!("the image size of `{name}`"),
                    "image 640 x 480 px",
                );
                return None;
            }
        };
        let (fov_h_rad, fov_v_rad) = match (fov, from_preset) {
            (Some((v, _)), _) => v?,
            (None, Some(p)) => (p.fov_h_deg.to_radians(), p.fov_v_deg.to_radians()),
            (None, None) => {
                self.missing(
                    s.span,
                    &format!("the field of view of `{name}`"),
                    "fov 57 deg x 43 deg",
                );
                return None;
            }
        };
        let range_m = match (range, from_preset) {
            (Some((v, _)), _) => Some(v?),
            (None, Some(p)) => Some(p.range_m),
            (None, None) if kind == SensorKind::Depth => {
                self.missing(
                    s.span,
                    &format!("the range of depth sensor `{name}`"),
                    "range 40 cm .. 450 cm",
                );
                return None;
            }
            (None, None) => None,
        };
        let resolution_m = match (kind, resolution) {
            (SensorKind::Depth, Some((v, span))) => {
                let v = v?;
                let (lo, hi) = range_m.unwrap_or((0.0, f64::INFINITY));
                if v > hi - lo {
                    let mut d = Diagnostic::error(
                        codes::RESOLUTION_TOO_LARGE,
                        "the depth resolution is larger than the whole range",
                        span,
                        "resolution",
                    )
                    .with_help("a depth slice must fit in the range: use a finer resolution or a longer range");
                    if let Some((_, range_span)) = range {
                        d = d.with_secondary(range_span, "the range");
                    }
                    self.push(d);
                    return None;
                }
                Some(v)
            }
            (SensorKind::Depth, None) => {
                let extra = if from_preset.is_some() {
                    " (presets do not give one: it varies with distance)"
                } else {
                    ""
                };
                self.missing(
                    s.span,
                    &format!("the depth resolution of `{name}`{extra}"),
                    "resolution 2 cm",
                );
                return None;
            }
            (SensorKind::Presence, _) => None,
        };
        let slice_declared = slice.is_some();
        let slice_m = match (kind, slice) {
            (SensorKind::Depth, _) => resolution_m.unwrap_or(cell_m),
            (SensorKind::Presence, Some((v, _))) => v?,
            (SensorKind::Presence, None) => ir::default_presence_slice_m(model, cell_m),
        };
        let subrays = match subrays {
            Some((v, _)) => v?,
            None => 1,
        };
        let Some((mount, mount_span)) = mount else {
            self.missing(
                s.span,
                &format!("the mount of `{name}`"),
                "mount circle centre (135 cm, 135 cm, 150 cm) radius 170 cm normal z at s",
            );
            return None;
        };
        let Some((orientation, look_span)) = look else {
            self.missing(
                s.span,
                &format!("the orientation of `{name}`"),
                "look at (135 cm, 135 cm, 90 cm)",
            );
            return None;
        };
        self.sensor_spans.insert(
            name.clone(),
            super::SensorSpans {
                mount: mount_span,
                look: look_span,
                // A preset's range is written where the preset is named.
                range: range
                    .map(|(_, span)| span)
                    .or(preset_slot.map(|(_, span)| span)),
            },
        );
        Some(ir::Sensor {
            name: name.clone(),
            kind: match kind {
                SensorKind::Depth => ir::SensorKind::Depth,
                SensorKind::Presence => ir::SensorKind::Presence,
            },
            width_px,
            height_px,
            fov_h_rad,
            fov_v_rad,
            range_m,
            resolution_m,
            slice_m,
            slice_declared,
            subrays,
            mount: mount?,
            orientation: orientation?,
            preset: preset_name,
            span: Some(s.name.span),
        })
    }

    fn not_applicable(&mut self, span: Span, message: &str, help: &str) {
        self.push(
            Diagnostic::error(
                codes::NOT_APPLICABLE,
                message,
                span,
                "not for this kind of sensor",
            )
            .with_help(help),
        );
    }

    fn fov(&mut self, q: &ast::Quantity, what: &str) -> Option<f64> {
        let v = self.positive(q, Dimension::Angle, what)?;
        if v < PI - 1e-12 {
            return Some(v);
        }
        self.push(
            Diagnostic::error(codes::FOV_RANGE, format!("{what} must be below 180 degrees"), q.span, format!("{} is too wide for a pinhole camera", written(q)))
                .with_help("a pinhole model covers less than a half space; use several sensors for wider views"),
        );
        None
    }

    fn mount(&mut self, m: &Mount) -> Option<ir::Mount> {
        match m {
            Mount::Circle {
                centre,
                radius,
                normal,
                start,
                span_angles,
                at,
            } => {
                let c = self.point(centre, "the circle centre");
                let r = self.positive(radius, Dimension::Length, "the circle radius");
                let n = self.direction(normal, "the circle normal");
                let st = start
                    .as_ref()
                    .map(|d| self.direction(d, "the start direction"));
                let angles = span_angles.as_ref().map(|(from, to)| {
                    let a = self.value(from, Dimension::Angle, "the start angle");
                    let b = self.value(to, Dimension::Angle, "the end angle");
                    (a.zip(b), from, to)
                });
                let at = self.affine(at, Dimension::None, "the position on the circle");
                let (c, r, n, at) = (c?, r?, n?, at?);
                let start_dir = match (st, start) {
                    (Some(d), Some(start_ast)) => {
                        let d = d?;
                        // Keep the component in the circle's plane.
                        let k = dot(d, n);
                        match normalise([d[0] - k * n[0], d[1] - k * n[1], d[2] - k * n[2]]) {
                            Some(u) => u,
                            None => {
                                self.push(
                                    Diagnostic::error(
                                        codes::BAD_VECTOR,
                                        "the start direction is parallel to the normal",
                                        start_ast.span(),
                                        "parallel",
                                    )
                                    .with_secondary(normal.span(), "the normal")
                                    .with_help(
                                        "the start direction must lie in the circle's plane",
                                    ),
                                );
                                return None;
                            }
                        }
                    }
                    _ => default_start_dir(n),
                };
                let (from_rad, to_rad) = match angles {
                    Some((v, from, to)) => {
                        let (a, b) = v?;
                        if a == b {
                            self.push(
                                Diagnostic::error(codes::RANGE_ORDER, "the arc has no length: it starts where it ends", to.span, "same angle")
                                    .with_secondary(from.span, "start")
                                    .with_help("give two different angles, for example `from 0 deg to 180 deg`"),
                            );
                            return None;
                        }
                        (a, b)
                    }
                    None => (0.0, 2.0 * PI),
                };
                Some(ir::Mount::Circle {
                    centre_m: c,
                    radius_m: r,
                    normal: n,
                    start_dir,
                    from_rad,
                    to_rad,
                    at,
                })
            }
            Mount::Point(coords) => {
                let names = ["x", "y", "z"];
                let v: Vec<Option<ir::Affine>> = coords
                    .iter()
                    .zip(names)
                    .map(|(e, n)| self.affine(e, Dimension::Length, &format!("the {n} coordinate")))
                    .collect();
                let v: Vec<ir::Affine> = v.into_iter().collect::<Option<_>>()?;
                let [x, y, z]: [ir::Affine; 3] = v.try_into().ok()?;
                Some(ir::Mount::Point { coords: [x, y, z] })
            }
            Mount::Rectangle { origin, u, v, a, b } => {
                let o = self.point(origin, "the rectangle origin");
                let du = self.direction(u, "the first direction");
                let dv = self.direction(v, "the second direction");
                let ea = self.affine(a, Dimension::Length, "the first coordinate");
                let eb = self.affine(b, Dimension::Length, "the second coordinate");
                let (o, du, dv, ea, eb) = (o?, du?, dv?, ea?, eb?);
                if normalise(cross(du, dv)).is_none() {
                    self.push(
                        Diagnostic::error(codes::BAD_VECTOR, "the rectangle's two directions are parallel", v.span(), "parallel")
                            .with_secondary(u.span(), "the first direction")
                            .with_help("give two directions that span the wall's plane, for example `along y and z`"),
                    );
                    return None;
                }
                Some(ir::Mount::Rectangle {
                    origin_m: o,
                    u: du,
                    v: dv,
                    a: ea,
                    b: eb,
                })
            }
        }
    }

    fn look(&mut self, l: &Look) -> Option<ir::Orientation> {
        let up = |this: &mut Self, up: &Option<ast::Direction>| match up {
            Some(d) => this.direction(d, "the up direction"),
            None => Some([0.0, 0.0, 1.0]),
        };
        match l {
            Look::At { target, up: u } => {
                let t = self.point(target, "the target");
                let u = up(self, u);
                Some(ir::Orientation::LookAt {
                    target_m: t?,
                    up: u?,
                })
            }
            Look::AtMoving { target, up: u } => {
                let coords: Vec<Option<ir::Affine>> = target
                    .iter()
                    .map(|e| self.affine(e, Dimension::Length, "a coordinate of the target"))
                    .collect();
                let u = up(self, u);
                let [Some(x), Some(y), Some(z)] =
                    [coords[0].clone(), coords[1].clone(), coords[2].clone()]
                else {
                    return None;
                };
                Some(ir::Orientation::LookAtMoving {
                    target: [x, y, z],
                    up: u?,
                })
            }
            Look::Along { dir, up: u } => {
                let d = self.direction(dir, "the optical axis");
                let u = up(self, u);
                Some(ir::Orientation::Direction { dir: d?, up: u? })
            }
            Look::PanTilt { pan, tilt, roll } => {
                let p = self.affine(pan, Dimension::Angle, "the pan angle");
                let t = self.affine(tilt, Dimension::Angle, "the tilt angle");
                let r = match roll {
                    Some(roll) => self.affine(roll, Dimension::Angle, "the roll angle"),
                    None => Some(ir::Affine::constant(0.0)),
                };
                Some(ir::Orientation::PanTilt {
                    pan: p?,
                    tilt: t?,
                    roll: r?,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_start_directions() {
        assert_eq!(default_start_dir([0.0, 0.0, 1.0]), [1.0, 0.0, 0.0]);
        assert_eq!(default_start_dir([0.0, 0.0, -1.0]), [1.0, 0.0, 0.0]);
        assert_eq!(default_start_dir([-1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]);
        assert_eq!(default_start_dir([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        let n = normalise([1.0, 1.0, 0.0]).unwrap();
        let u = default_start_dir(n);
        assert!(dot(u, n).abs() < 1e-12);
        assert!((dot(u, u) - 1.0).abs() < 1e-12);
    }
}
