//! Stage 3 (lower), shared with the on-line collision check: the exact
//! intersection of a line with each `ir::Shape`, the interval of the line's
//! parameter inside the solid. The collision check casts the sensors' rays
//! with it (docs/collide.md); the consistent model's robot prior
//! measures each cell's share inside the robot along lattice rows with it.
//!
//! Every shape of the IR but a mesh is convex, so a line meets it in one
//! closed interval (possibly a single point) or not at all; for a mesh the
//! interval is the hull of the ray proper (t >= 0), from where it first
//! enters the solid to where it last leaves it (the collision check, the
//! only caller that casts at meshes, wants the nearest and the farthest
//! point of a body on a ray, which the hull keeps; the lattice rows of
//! P_R look meshes up point by point instead). The functions here return that
//! interval on the whole line, `origin + t dir` for every real t; callers clip
//! it to `t >= 0` (the ray proper) and to the sensor range. With a unit `dir`,
//! `t` is the Euclidean distance from the origin, which is the depth of
//! docs/model.md section 3 when the origin is the focal centre.

// `!(x >= 0.0)` is meant: it is true for NaN, which degenerate shapes give.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::ir::{Mat3, Shape, Vec3};
use crate::lower::geom::{dot, mat_t_vec, normalize, scale, sub};

/// The closed parameter interval `[t_in, t_out]` of the line inside a solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub t_in: f64,
    pub t_out: f64,
}

impl Interval {
    fn intersect(self, other: Interval) -> Option<Interval> {
        let t_in = self.t_in.max(other.t_in);
        let t_out = self.t_out.min(other.t_out);
        (t_in <= t_out).then_some(Interval { t_in, t_out })
    }

    /// The part with `t >= 0`, or `None` when the solid lies wholly behind
    /// the origin.
    pub fn forward(self) -> Option<Interval> {
        (self.t_out >= 0.0).then_some(Interval {
            t_in: self.t_in.max(0.0),
            t_out: self.t_out,
        })
    }
}

/// The interval of `origin_m + t dir` inside `shape` (closed solids, the same
/// membership as `lower::shape::contains`). `dir` need not be unit length,
/// but `t` is a distance only when it is. Degenerate shapes (a zero axis, a
/// negative radius or length, non-finite numbers) give `None`.
pub fn ray_interval(shape: &Shape, origin_m: Vec3, dir: Vec3) -> Option<Interval> {
    match shape {
        Shape::Box {
            centre_m,
            half_extent_m,
            rotation,
        } => box_interval(*centre_m, *half_extent_m, rotation, origin_m, dir),
        Shape::Cylinder {
            base_m,
            axis,
            length_m,
            radius_m,
        } => cylinder_interval(*base_m, *axis, *length_m, *radius_m, origin_m, dir),
        Shape::Sphere { centre_m, radius_m } => {
            sphere_interval(*centre_m, *radius_m, origin_m, dir)
        }
        Shape::Capsule { a_m, b_m, radius_m } => {
            capsule_interval(*a_m, *b_m, *radius_m, origin_m, dir)
        }
        Shape::Mesh {
            solid,
            rotation,
            translation_m,
        } => {
            let o = mat_t_vec(rotation, sub(origin_m, *translation_m));
            let d = mat_t_vec(rotation, dir);
            // The ray proper: a concave solid also behind the origin must
            // not stretch the hull back over the origin.
            solid
                .hull_from(o, d, 0.0)
                .map(|(t_in, t_out)| Interval { t_in, t_out })
        }
    }
}

/// The interval where `a t^2 + 2 b t + c <= 0`, for `a > 0`; `None` when the
/// quadratic has no real root. The roots use the cancellation-free form
/// (`q = -(b + sign(b) sqrt(disc))`, roots `q / a` and `c / q`).
fn quadratic_interval(a: f64, b: f64, c: f64) -> Option<Interval> {
    let disc = b * b - a * c;
    if !(disc >= 0.0) {
        return None;
    }
    let root = disc.sqrt();
    let q = -(b + if b >= 0.0 { root } else { -root });
    let (t1, t2) = if q != 0.0 {
        (q / a, c / q)
    } else {
        // b = 0 and disc = 0, so c = 0: a double root at 0.
        (0.0, 0.0)
    };
    Some(Interval {
        t_in: t1.min(t2),
        t_out: t1.max(t2),
    })
}

/// The slab `lo <= p + t d <= hi` of one coordinate: all t when `d == 0` and
/// `p` is inside, none when it is outside.
fn slab_interval(p: f64, d: f64, lo: f64, hi: f64) -> Option<Interval> {
    if !(lo <= hi) {
        return None;
    }
    if d == 0.0 {
        return (lo <= p && p <= hi).then_some(Interval {
            t_in: f64::NEG_INFINITY,
            t_out: f64::INFINITY,
        });
    }
    let t1 = (lo - p) / d;
    let t2 = (hi - p) / d;
    Some(Interval {
        t_in: t1.min(t2),
        t_out: t1.max(t2),
    })
}

/// A box: the intersection of the three slabs of its own axes (the columns
/// of `rotation`), in the box's coordinates.
pub fn box_interval(
    centre_m: Vec3,
    half_extent_m: Vec3,
    rotation: &Mat3,
    origin_m: Vec3,
    dir: Vec3,
) -> Option<Interval> {
    let p = mat_t_vec(rotation, sub(origin_m, centre_m));
    let d = mat_t_vec(rotation, dir);
    let mut interval = Interval {
        t_in: f64::NEG_INFINITY,
        t_out: f64::INFINITY,
    };
    for a in 0..3 {
        let slab = slab_interval(p[a], d[a], -half_extent_m[a], half_extent_m[a])?;
        interval = interval.intersect(slab)?;
    }
    Some(interval)
}

pub fn sphere_interval(
    centre_m: Vec3,
    radius_m: f64,
    origin_m: Vec3,
    dir: Vec3,
) -> Option<Interval> {
    if !(radius_m >= 0.0) {
        return None;
    }
    let w = sub(origin_m, centre_m);
    let a = dot(dir, dir);
    if !(a > 0.0) {
        return None;
    }
    quadratic_interval(a, dot(w, dir), dot(w, w) - radius_m * radius_m)
}

/// A solid cylinder: the infinite cylinder of the axis intersected with the
/// slab `0 <= along <= length` (the two caps).
pub fn cylinder_interval(
    base_m: Vec3,
    axis: Vec3,
    length_m: f64,
    radius_m: f64,
    origin_m: Vec3,
    dir: Vec3,
) -> Option<Interval> {
    let axis = normalize(axis)?;
    if !(radius_m >= 0.0) || !(length_m >= 0.0) {
        return None;
    }
    let w = sub(origin_m, base_m);
    let along = slab_interval(dot(w, axis), dot(dir, axis), 0.0, length_m)?;
    along.intersect(infinite_cylinder_interval(w, dir, axis, radius_m)?)
}

/// The interval in which the line `origin + t dir` (with `w = origin -
/// a point of the axis`) is within `radius_m` of the infinite line through
/// that point along the unit `axis`, or `None` when it never is. Shared by
/// the cylinder and the capsule.
fn infinite_cylinder_interval(w: Vec3, dir: Vec3, axis: Vec3, radius_m: f64) -> Option<Interval> {
    let w_radial = sub(w, scale(axis, dot(w, axis)));
    let d_radial = sub(dir, scale(axis, dot(dir, axis)));
    let a = dot(d_radial, d_radial);
    let c = dot(w_radial, w_radial) - radius_m * radius_m;
    if a > 1e-300 {
        quadratic_interval(a, dot(w_radial, d_radial), c)
    } else if c <= 0.0 {
        // Parallel to the axis and within the radius: inside for every t.
        Some(Interval {
            t_in: f64::NEG_INFINITY,
            t_out: f64::INFINITY,
        })
    } else {
        None
    }
}

/// A capsule: all points within `radius_m` of the segment `a..b`. It lies
/// inside the infinite cylinder of the segment's line, so a line that misses
/// that cylinder misses the capsule (one quadratic decides the common case).
/// Otherwise each end of the cylinder interval stands if its point projects
/// onto the segment, and is replaced by the end ball's entry or exit if it
/// projects beyond an end (the ball's equator disc closes the cylinder
/// there, so the line meets that ball).
pub fn capsule_interval(
    a_m: Vec3,
    b_m: Vec3,
    radius_m: f64,
    origin_m: Vec3,
    dir: Vec3,
) -> Option<Interval> {
    if !(radius_m >= 0.0) {
        return None;
    }
    let ab = sub(b_m, a_m);
    let length_m = dot(ab, ab).sqrt();
    if !(length_m > 0.0) {
        return sphere_interval(a_m, radius_m, origin_m, dir);
    }
    let axis = scale(ab, 1.0 / length_m);
    let w = sub(origin_m, a_m);
    let (w_along, d_along) = (dot(w, axis), dot(dir, axis));
    let radial = infinite_cylinder_interval(w, dir, axis, radius_m)?;
    // Where on the axis (0 at a, length at b) the line is at parameter t.
    let along = |t: f64| {
        if t.is_infinite() {
            t * d_along.signum()
        } else {
            w_along + t * d_along
        }
    };
    let ball = |end: f64| {
        if end < 0.0 {
            sphere_interval(a_m, radius_m, origin_m, dir)
        } else {
            sphere_interval(b_m, radius_m, origin_m, dir)
        }
    };
    let (s_in, s_out) = (along(radial.t_in), along(radial.t_out));
    let inside = |s: f64| (0.0..=length_m).contains(&s);
    let t_in = if inside(s_in) {
        Some(radial.t_in)
    } else {
        ball(s_in).map(|i| i.t_in)
    };
    let t_out = if inside(s_out) {
        Some(radial.t_out)
    } else {
        ball(s_out).map(|i| i.t_out)
    };
    match (t_in, t_out) {
        (Some(t_in), Some(t_out)) if t_in <= t_out => Some(Interval { t_in, t_out }),
        // Rounding at a tangent contact: the exact hull of the three pieces.
        _ => capsule_hull(a_m, b_m, length_m, radius_m, origin_m, dir),
    }
}

/// The capsule's interval as the hull of its cylinder's and end balls'
/// intervals (it is convex): the slow, plain form.
fn capsule_hull(
    a_m: Vec3,
    b_m: Vec3,
    length_m: f64,
    radius_m: f64,
    origin_m: Vec3,
    dir: Vec3,
) -> Option<Interval> {
    let pieces = [
        sphere_interval(a_m, radius_m, origin_m, dir),
        sphere_interval(b_m, radius_m, origin_m, dir),
        cylinder_interval(a_m, sub(b_m, a_m), length_m, radius_m, origin_m, dir),
    ];
    pieces.into_iter().flatten().reduce(|x, y| Interval {
        t_in: x.t_in.min(y.t_in),
        t_out: x.t_out.max(y.t_out),
    })
}

/// A shape with its bounding sphere, for casting many rays: a ray that
/// passes farther from the sphere's centre than its radius (or lies wholly
/// behind the origin) misses the shape, which a few multiplications decide
/// before the exact interval is computed.
#[derive(Debug, Clone, PartialEq)]
pub struct Castable {
    pub shape: Shape,
    pub centre_m: Vec3,
    /// Slightly enlarged, so that rounding never culls a ray that touches.
    pub radius_m: f64,
}

impl Castable {
    pub fn new(shape: &Shape) -> Castable {
        let (centre_m, radius_m) = match shape {
            Shape::Box {
                centre_m,
                half_extent_m,
                ..
            } => (*centre_m, dot(*half_extent_m, *half_extent_m).sqrt()),
            Shape::Cylinder {
                base_m,
                axis,
                length_m,
                radius_m,
            } => {
                let unit = normalize(*axis).unwrap_or([0.0; 3]);
                let half = 0.5 * length_m;
                (
                    crate::lower::geom::add(*base_m, scale(unit, half)),
                    (half * half + radius_m * radius_m).sqrt(),
                )
            }
            Shape::Sphere { centre_m, radius_m } => (*centre_m, *radius_m),
            Shape::Capsule { a_m, b_m, radius_m } => {
                let ab = sub(*b_m, *a_m);
                (
                    crate::lower::geom::add(*a_m, scale(ab, 0.5)),
                    0.5 * dot(ab, ab).sqrt() + radius_m,
                )
            }
            Shape::Mesh { .. } => {
                let (lo, hi) = crate::lower::shape::bounding_box(shape);
                let half = scale(sub(hi, lo), 0.5);
                (crate::lower::geom::add(lo, half), dot(half, half).sqrt())
            }
        };
        let radius_m = if radius_m.is_finite() {
            radius_m * (1.0 + 1e-9) + 1e-9
        } else {
            f64::INFINITY
        };
        Castable {
            shape: shape.clone(),
            centre_m,
            radius_m,
        }
    }

    /// `ray_interval` of the shape for a unit `dir`, after the sphere test.
    #[inline]
    pub fn interval(&self, origin_m: Vec3, dir: Vec3) -> Option<Interval> {
        let w = sub(self.centre_m, origin_m);
        let along = dot(w, dir);
        // Not `!(...)`: a NaN anywhere falls through to the exact test.
        if along + self.radius_m < 0.0 || dot(w, w) - along * along > self.radius_m * self.radius_m
        {
            return None;
        }
        ray_interval(&self.shape, origin_m, dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::IDENTITY;

    #[test]
    fn an_axis_ray_through_each_shape_has_the_textbook_interval() {
        let o = [-5.0, 0.0, 0.0];
        let d = [1.0, 0.0, 0.0];
        let sphere = Shape::Sphere {
            centre_m: [0.0; 3],
            radius_m: 1.0,
        };
        assert_eq!(
            ray_interval(&sphere, o, d),
            Some(Interval {
                t_in: 4.0,
                t_out: 6.0
            })
        );
        let boxed = Shape::Box {
            centre_m: [1.0, 0.0, 0.0],
            half_extent_m: [0.5, 2.0, 2.0],
            rotation: IDENTITY,
        };
        assert_eq!(
            ray_interval(&boxed, o, d),
            Some(Interval {
                t_in: 5.5,
                t_out: 6.5
            })
        );
        let capsule = Shape::Capsule {
            a_m: [0.0; 3],
            b_m: [2.0, 0.0, 0.0],
            radius_m: 0.5,
        };
        let i = ray_interval(&capsule, o, d).unwrap();
        assert!((i.t_in - 4.5).abs() < 1e-12 && (i.t_out - 7.5).abs() < 1e-12);
        // Along a cylinder's own axis: the two caps bound it.
        let cylinder = Shape::Cylinder {
            base_m: [1.0, 0.0, 0.0],
            axis: [2.0, 0.0, 0.0],
            length_m: 1.0,
            radius_m: 0.1,
        };
        assert_eq!(
            ray_interval(&cylinder, o, d),
            Some(Interval {
                t_in: 6.0,
                t_out: 7.0
            })
        );
        // A ray that passes beside it misses.
        assert_eq!(ray_interval(&cylinder, [-5.0, 0.2, 0.0], d), None);
    }

    #[test]
    fn degenerate_shapes_and_rays_give_none_not_a_panic() {
        let o = [0.0; 3];
        let cylinder = Shape::Cylinder {
            base_m: [1.0, 0.0, 0.0],
            axis: [0.0; 3],
            length_m: 1.0,
            radius_m: 0.1,
        };
        assert_eq!(ray_interval(&cylinder, o, [1.0, 0.0, 0.0]), None);
        let sphere = Shape::Sphere {
            centre_m: [1.0, 0.0, 0.0],
            radius_m: f64::NAN,
        };
        assert_eq!(ray_interval(&sphere, o, [1.0, 0.0, 0.0]), None);
        let ball = Shape::Sphere {
            centre_m: [1.0, 0.0, 0.0],
            radius_m: 0.5,
        };
        assert_eq!(ray_interval(&ball, o, [0.0; 3]), None);
    }

    #[test]
    fn a_solid_behind_the_origin_is_not_forward() {
        let i = Interval {
            t_in: -3.0,
            t_out: -1.0,
        };
        assert_eq!(i.forward(), None);
        let inside = Interval {
            t_in: -1.0,
            t_out: 2.0,
        };
        assert_eq!(
            inside.forward(),
            Some(Interval {
                t_in: 0.0,
                t_out: 2.0
            })
        );
    }
}
