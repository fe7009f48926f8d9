//! Tests of `lower::overlap` (GJK on the IR's shapes) against closed forms:
//! the distance from a point to each shape, and the distance between two
//! shapes bounded above and below by the point distances of a dense sample
//! of one of them. Random shapes of every kind, rotated boxes included.

use cellc::ir::{Shape, Vec3};
use cellc::lower::overlap::{distance, shapes_meet};
use cellc::lower::shape::contains;

struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn point(&mut self, lo: f64, hi: f64) -> Vec3 {
        std::array::from_fn(|_| self.range(lo, hi))
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = self.point(-1.0, 1.0);
            let n = dot(v, v).sqrt();
            if n > 0.1 && n <= 1.0 {
                return v.map(|x| x / n);
            }
        }
    }
    fn shape(&mut self) -> Shape {
        match (self.next() * 4.0) as usize {
            0 => Shape::Sphere {
                centre_m: self.point(0.0, 1.0),
                radius_m: self.range(0.02, 0.3),
            },
            1 => Shape::Capsule {
                a_m: self.point(0.0, 1.0),
                b_m: self.point(0.0, 1.0),
                radius_m: self.range(0.02, 0.2),
            },
            2 => {
                let axis = self.unit();
                Shape::Cylinder {
                    base_m: self.point(0.0, 1.0),
                    axis,
                    length_m: self.range(0.05, 0.6),
                    radius_m: self.range(0.02, 0.25),
                }
            }
            _ => {
                // A random rotation from two random unit vectors.
                let x = self.unit();
                let helper = self.unit();
                let z = normalize(cross(x, helper));
                let y = cross(z, x);
                Shape::Box {
                    centre_m: self.point(0.0, 1.0),
                    half_extent_m: self.point(0.02, 0.3),
                    rotation: [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]],
                }
            }
        }
    }
}

fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalize(a: Vec3) -> Vec3 {
    let n = dot(a, a).sqrt();
    a.map(|x| x / n)
}

/// The distance from a point to a shape, in closed form (0 inside).
fn point_distance(shape: &Shape, p: Vec3) -> f64 {
    match shape {
        Shape::Mesh { .. } => unreachable!("the random shapes here are convex"),
        Shape::Sphere { centre_m, radius_m } => {
            let w = sub(p, *centre_m);
            (dot(w, w).sqrt() - radius_m).max(0.0)
        }
        Shape::Capsule { a_m, b_m, radius_m } => {
            let ab = sub(*b_m, *a_m);
            let t = (dot(sub(p, *a_m), ab) / dot(ab, ab)).clamp(0.0, 1.0);
            let nearest = [0, 1, 2].map(|k| a_m[k] + t * ab[k]);
            let w = sub(p, nearest);
            (dot(w, w).sqrt() - radius_m).max(0.0)
        }
        Shape::Cylinder {
            base_m,
            axis,
            length_m,
            radius_m,
        } => {
            let w = sub(p, *base_m);
            let along = dot(w, *axis);
            let radial = sub(w, axis.map(|a| a * along));
            let axial_out = if along < 0.0 {
                -along
            } else {
                (along - length_m).max(0.0)
            };
            let radial_out = (dot(radial, radial).sqrt() - radius_m).max(0.0);
            (axial_out * axial_out + radial_out * radial_out).sqrt()
        }
        Shape::Box {
            centre_m,
            half_extent_m,
            rotation,
        } => {
            let w = sub(p, *centre_m);
            let mut sum = 0.0;
            for c in 0..3 {
                let local = rotation[0][c] * w[0] + rotation[1][c] * w[1] + rotation[2][c] * w[2];
                let out = (local.abs() - half_extent_m[c]).max(0.0);
                sum += out * out;
            }
            sum.sqrt()
        }
    }
}

/// Points of a shape: its surface and inside on a lattice of about
/// `n` steps per side of its bounding box, kept when the shape contains
/// them; the spacing is returned too.
fn sample_points(shape: &Shape, n: usize) -> (Vec<Vec3>, f64) {
    let (lo, hi) = cellc::lower::shape::bounding_box(shape);
    let side = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let step = side / n as f64;
    let counts: [usize; 3] = std::array::from_fn(|k| ((hi[k] - lo[k]) / step).ceil() as usize + 1);
    let mut points = Vec::new();
    for i in 0..counts[0] {
        for j in 0..counts[1] {
            for k in 0..counts[2] {
                let p = [
                    (lo[0] + i as f64 * step).min(hi[0]),
                    (lo[1] + j as f64 * step).min(hi[1]),
                    (lo[2] + k as f64 * step).min(hi[2]),
                ];
                if contains(shape, p) {
                    points.push(p);
                }
            }
        }
    }
    (points, step)
}

#[test]
fn point_distances_match_the_closed_forms() {
    let mut rng = Random(0x1234_5678_9abc_def1);
    for case in 0..400 {
        let shape = rng.shape();
        for _ in 0..20 {
            let p = rng.point(-0.3, 1.3);
            let point = Shape::Sphere {
                centre_m: p,
                radius_m: 0.0,
            };
            let expected = point_distance(&shape, p);
            let got = distance(&shape, &point);
            assert!(
                (got - expected).abs() < 1e-7,
                "case {case}: {shape:?} to {p:?}: GJK {got}, closed form {expected}"
            );
            assert_eq!(shapes_meet(&shape, &point), expected == 0.0 || got == 0.0);
        }
    }
}

#[test]
fn shape_distances_are_bounded_by_a_dense_sample() {
    let mut rng = Random(0x0f0f_1357_2468_aceb);
    let (mut meeting, mut apart) = (0, 0);
    for case in 0..300 {
        let a = rng.shape();
        let b = rng.shape();
        let got = distance(&a, &b);
        let (points, step) = sample_points(&a, 24);
        if points.is_empty() {
            continue;
        }
        let sampled = points
            .iter()
            .map(|&p| point_distance(&b, p))
            .fold(f64::INFINITY, f64::min);
        // Every sampled point of a is at least the distance from b; the
        // nearest point of a is within half a lattice diagonal of a sample.
        assert!(
            got <= sampled + 1e-9,
            "case {case}: {a:?} {b:?}: GJK {got} above the sample's {sampled}"
        );
        assert!(
            got >= sampled - step * 3f64.sqrt(),
            "case {case}: {a:?} {b:?}: GJK {got} far below the sample's {sampled}"
        );
        assert_eq!(
            shapes_meet(&a, &b),
            got <= 1e-9,
            "case {case}: {a:?} {b:?} {got} sampled {sampled}"
        );
        if sampled == 0.0 {
            assert!(shapes_meet(&a, &b), "case {case}: a common point, not met");
        }
        if got == 0.0 {
            meeting += 1;
        } else {
            apart += 1;
        }
        // Symmetric.
        assert!(
            (distance(&b, &a) - got).abs() < 1e-7,
            "case {case}: {a:?} {b:?}: {got} against {}",
            distance(&b, &a)
        );
    }
    assert!(
        meeting > 30 && apart > 30,
        "{meeting} meeting, {apart} apart"
    );
}
