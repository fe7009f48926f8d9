//! Tests of the collide stage's ray-shape intersection: the interval
//! `[t_in, t_out]` of every shape against dense sampling of points along the
//! line with the lowering's membership test (`lower::shape::contains`), for
//! random shapes (rotated boxes, oblique cylinders, spheres, capsules and
//! degenerate capsules) and random rays, origins inside and outside.

use cellc::collide::raycast::{Castable, ray_interval};
use cellc::ir::{Mat3, Shape, Vec3};
use cellc::lower::shape::contains;
use proptest::prelude::*;

fn rotation(q: [f64; 4]) -> Mat3 {
    let quaternion = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[0] + 1e-3,
        q[1],
        q[2],
        q[3],
    ));
    let m = quaternion.to_rotation_matrix();
    let m = m.matrix();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn point() -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-1.0f64..1.0)
}

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        (
            point(),
            prop::array::uniform3(0.05f64..0.8),
            prop::array::uniform4(-1.0f64..1.0)
        )
            .prop_map(|(centre_m, half_extent_m, q)| Shape::Box {
                centre_m,
                half_extent_m,
                rotation: rotation(q),
            }),
        (point(), point(), 0.05f64..1.5, 0.05f64..0.6).prop_map(
            |(base_m, axis, length_m, radius_m)| {
                Shape::Cylinder {
                    base_m,
                    // A random, possibly non-unit axis (never zero here).
                    axis: [axis[0] + 1.5, axis[1], axis[2]],
                    length_m,
                    radius_m,
                }
            }
        ),
        (point(), 0.05f64..1.0)
            .prop_map(|(centre_m, radius_m)| Shape::Sphere { centre_m, radius_m }),
        (point(), point(), 0.05f64..0.6).prop_map(|(a_m, b_m, radius_m)| Shape::Capsule {
            a_m,
            b_m,
            radius_m
        }),
        (point(), 0.05f64..0.6).prop_map(|(a_m, radius_m)| Shape::Capsule {
            a_m,
            b_m: a_m,
            radius_m
        }),
    ]
}

/// A unit direction from three numbers (never zero: one coordinate is
/// shifted away from it).
fn unit(d: Vec3) -> Vec3 {
    let d = [d[0], d[1], d[2] + 0.05];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    d.map(|x| x / n)
}

/// Checks the interval against `samples` points on `t` in `[-4, 4]`: no
/// point outside the interval (beyond rounding) is inside the shape, and
/// every point well inside the interval is inside it.
fn check_against_sampling(
    shape: &Shape,
    origin_m: Vec3,
    dir: Vec3,
    samples: usize,
) -> Result<(), TestCaseError> {
    let interval = ray_interval(shape, origin_m, dir);
    let mut inside_count = 0;
    for i in 0..=samples {
        let t = -4.0 + 8.0 * i as f64 / samples as f64;
        let p = [
            origin_m[0] + t * dir[0],
            origin_m[1] + t * dir[1],
            origin_m[2] + t * dir[2],
        ];
        let inside = contains(shape, p);
        inside_count += inside as usize;
        match interval {
            None => prop_assert!(!inside, "t = {t} is inside but the ray misses: {shape:?}"),
            Some(iv) => {
                if inside {
                    prop_assert!(
                        iv.t_in - 1e-9 <= t && t <= iv.t_out + 1e-9,
                        "t = {t} inside, outside [{}, {}]: {shape:?}",
                        iv.t_in,
                        iv.t_out
                    );
                }
                if iv.t_in + 1e-7 < t && t < iv.t_out - 1e-7 {
                    prop_assert!(
                        inside,
                        "t = {t} in [{}, {}] but outside: {shape:?}",
                        iv.t_in,
                        iv.t_out
                    );
                }
            }
        }
    }
    // The interval's ends lie on the boundary: just inside them is inside.
    if let Some(iv) = interval
        && iv.t_out - iv.t_in > 1e-6
        && iv.t_in > -4.0
    {
        let t = iv.t_in + 1e-8;
        let p = [
            origin_m[0] + t * dir[0],
            origin_m[1] + t * dir[1],
            origin_m[2] + t * dir[2],
        ];
        prop_assert!(contains(shape, p));
        let t = iv.t_in - 1e-6;
        let p = [
            origin_m[0] + t * dir[0],
            origin_m[1] + t * dir[1],
            origin_m[2] + t * dir[2],
        ];
        prop_assert!(!contains(shape, p) || inside_count > 0);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn intervals_match_dense_sampling(shape in shape(), origin in prop::array::uniform3(-2.0f64..2.0), d in prop::array::uniform3(-1.0f64..1.0)) {
        check_against_sampling(&shape, origin, unit(d), 4000)?;
    }

    #[test]
    fn rays_aimed_at_the_centre_hit_and_match_sampling(shape in shape(), d in prop::array::uniform3(-1.0f64..1.0)) {
        // Aim through the shape's bounding-box centre from 2.5 m away, so the
        // hits (not only the misses) are exercised.
        let (lo, hi) = cellc::lower::shape::bounding_box(&shape);
        let centre: Vec3 = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
        let dir = unit(d);
        let origin = [centre[0] - 2.5 * dir[0], centre[1] - 2.5 * dir[1], centre[2] - 2.5 * dir[2]];
        check_against_sampling(&shape, origin, dir, 4000)?;
    }

    #[test]
    fn a_capsule_is_the_hull_of_its_cylinder_and_end_balls(a in point(), b in point(), r in 0.05f64..0.6, origin in prop::array::uniform3(-2.0f64..2.0), d in prop::array::uniform3(-1.0f64..1.0)) {
        use cellc::collide::raycast::{capsule_interval, cylinder_interval, sphere_interval};
        let dir = unit(d);
        let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let length = (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]).sqrt();
        let hull = [sphere_interval(a, r, origin, dir), sphere_interval(b, r, origin, dir), cylinder_interval(a, ab, length, r, origin, dir)]
            .into_iter()
            .flatten()
            .reduce(|x, y| cellc::collide::raycast::Interval { t_in: x.t_in.min(y.t_in), t_out: x.t_out.max(y.t_out) });
        let fast = capsule_interval(a, b, r, origin, dir);
        match (fast, hull) {
            (Some(f), Some(h)) => prop_assert!((f.t_in - h.t_in).abs() < 1e-9 && (f.t_out - h.t_out).abs() < 1e-9, "{f:?} vs {h:?}"),
            (None, None) => {}
            // A tangent ray may round either way, but only with a vanishing interval.
            (Some(i), None) | (None, Some(i)) => prop_assert!(i.t_out - i.t_in < 1e-6, "{fast:?} vs {hull:?}"),
        }
    }

    #[test]
    fn the_bounding_sphere_cull_never_changes_an_interval(shape in shape(), origin in prop::array::uniform3(-2.0f64..2.0), d in prop::array::uniform3(-1.0f64..1.0), aim in 0.0f64..1.0) {
        // Rays from random origins, half of them aimed near the shape.
        let (lo, hi) = cellc::lower::shape::bounding_box(&shape);
        let target: Vec3 = std::array::from_fn(|a| lo[a] + aim * (hi[a] - lo[a]));
        let towards = [target[0] - origin[0] + 0.1 * d[0], target[1] - origin[1] + 0.1 * d[1], target[2] - origin[2] + 0.1 * d[2]];
        let castable = Castable::new(&shape);
        for dir in [unit(d), unit(towards)] {
            let exact = ray_interval(&shape, origin, dir).and_then(|i| i.forward());
            prop_assert_eq!(castable.interval(origin, dir).and_then(|i| i.forward()), exact);
        }
    }
}

#[test]
fn rays_along_faces_and_axes_follow_the_closed_membership() {
    // A ray in the plane of a box face is inside (closed solids).
    let boxed = Shape::Box {
        centre_m: [0.0; 3],
        half_extent_m: [1.0, 1.0, 1.0],
        rotation: cellc::ir::IDENTITY,
    };
    let iv = ray_interval(&boxed, [-3.0, 1.0, 0.0], [1.0, 0.0, 0.0]).unwrap();
    assert_eq!((iv.t_in, iv.t_out), (2.0, 4.0));
    assert!(ray_interval(&boxed, [-3.0, 1.0 + 1e-9, 0.0], [1.0, 0.0, 0.0]).is_none());
    // A ray on a cylinder's axis, and one parallel to it outside.
    let cylinder = Shape::Cylinder {
        base_m: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        length_m: 2.0,
        radius_m: 0.5,
    };
    let iv = ray_interval(&cylinder, [0.2, 0.0, -1.0], [0.0, 0.0, 1.0]).unwrap();
    assert_eq!((iv.t_in, iv.t_out), (1.0, 3.0));
    assert!(ray_interval(&cylinder, [0.6, 0.0, -1.0], [0.0, 0.0, 1.0]).is_none());
    // An origin inside a sphere: the interval straddles 0.
    let sphere = Shape::Sphere {
        centre_m: [0.0; 3],
        radius_m: 1.0,
    };
    let iv = ray_interval(&sphere, [0.0; 3], [0.0, 1.0, 0.0]).unwrap();
    assert_eq!((iv.t_in, iv.t_out), (-1.0, 1.0));
}
