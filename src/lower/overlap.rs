//! Stage 3 (lower): whether two solids of the IR meet, and how far apart
//! they are. Used to find the sampled robot configurations whose body runs
//! into a static obstacle (they are left out of P_R) and which links are
//! fastened to the obstacles a robot is `mounted on`; and whether a static
//! shape overlaps a cell's cube by a positive volume (`OverlapShape`), the
//! conservative rasterisation of the consistent model (docs/model.md): a
//! cell that a wall overlaps at all is a wall cell, so that a plate thinner
//! than the cells still blocks every ray through it.
//!
//! Every `ir::Shape` is convex, so the distance between two of them is the
//! distance from the origin to their Minkowski difference, which the GJK
//! algorithm (Gilbert, Johnson and Keerthi, 1988) finds from the shapes'
//! support functions alone. Spheres and capsules are handled as their core
//! (a point, a segment) grown by the radius, so that GJK only ever meets
//! polytopes and cylinders and converges in a few iterations; the radii are
//! subtracted at the end. Solids are closed: two shapes that only touch
//! (distance 0, a robot base standing on a table top) meet.

// `!(x > 0.0)` is deliberate: a NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::geom::{add, cross, dot, normalize, scale, sub};
use super::shape::{bounding_box, contains};
use crate::ir::{Shape, Vec3};

/// Shapes closer than this (metres) meet: it absorbs the rounding of GJK
/// on touching shapes and is far below any length a scenario models.
pub const CONTACT_TOLERANCE_M: f64 = 1e-9;

/// Do `a` and `b` share a point (boundary included, to
/// `CONTACT_TOLERANCE_M`)? Shapes whose bounding boxes are apart are
/// rejected without GJK.
pub fn shapes_meet(a: &Shape, b: &Shape) -> bool {
    let (a_lo, a_hi) = bounding_box(a);
    let (b_lo, b_hi) = bounding_box(b);
    // Not `!(...)`: a NaN anywhere falls through to GJK, which answers it.
    if (0..3)
        .any(|k| a_lo[k] > b_hi[k] + CONTACT_TOLERANCE_M || b_lo[k] > a_hi[k] + CONTACT_TOLERANCE_M)
    {
        return false;
    }
    match (a, b) {
        (Shape::Mesh { .. }, _) => mesh_meets(a, b),
        (_, Shape::Mesh { .. }) => mesh_meets(b, a),
        _ => distance(a, b) <= CONTACT_TOLERANCE_M,
    }
}

/// Whether the mesh `mesh` meets `other` (any shape, a mesh too): the
/// occupied blocks of the mesh's voxel solid near `other` are tested as
/// boxes, and in a block that meets it, each occupied voxel as a box
/// (GJK for a convex `other`, the same descent into `other`'s voxels for
/// a mesh).
fn mesh_meets(mesh: &Shape, other: &Shape) -> bool {
    let Shape::Mesh {
        solid,
        rotation,
        translation_m,
    } = mesh
    else {
        return false;
    };
    // `other`'s box in the mesh's frame.
    let (lo, hi) = bounding_box(other);
    let centre = scale(add(lo, hi), 0.5);
    let half = scale(sub(hi, lo), 0.5);
    let local_centre = super::geom::mat_t_vec(rotation, sub(centre, *translation_m));
    let mut reach = [0.0; 3];
    for (c, r) in reach.iter_mut().enumerate() {
        *r = (0..3).map(|a| rotation[a][c].abs() * half[a]).sum();
    }
    let slack = CONTACT_TOLERANCE_M + solid.voxel_m;
    let local_lo = std::array::from_fn(|a| local_centre[a] - reach[a] - slack);
    let local_hi = std::array::from_fn(|a| local_centre[a] + reach[a] + slack);
    let as_box = |local_centre: Vec3, half_m: f64| Shape::Box {
        centre_m: add(*translation_m, super::geom::mat_vec(rotation, local_centre)),
        half_extent_m: [half_m; 3],
        rotation: *rotation,
    };
    let voxel_half = 0.5 * solid.voxel_m;
    solid.any_block(local_lo, local_hi, |block_lo, block_hi, block| {
        let block_centre = scale(add(block_lo, block_hi), 0.5);
        let block_half = 0.5 * (block_hi[0] - block_lo[0]);
        shapes_meet(&as_box(block_centre, block_half), other)
            && solid.any_voxel_in_block(block, |voxel_centre| {
                shapes_meet(&as_box(voxel_centre, voxel_half), other)
            })
    })
}

/// The Euclidean distance between two shapes, 0 when they meet. Degenerate
/// shapes (non-finite numbers, a zero cylinder axis) give infinity: they
/// contain no point (see `shape::contains`), so they meet nothing.
pub fn distance(a: &Shape, b: &Shape) -> f64 {
    let (Some(core_a), Some(core_b)) = (Core::of(a), Core::of(b)) else {
        return f64::INFINITY;
    };
    let d = gjk_distance(&core_a, &core_b) - core_a.radius_m - core_b.radius_m;
    if d.is_nan() {
        f64::INFINITY
    } else {
        d.max(0.0)
    }
}

/// Relative shrink of the cube that turns "touches" into "does not
/// overlap": far above the contact tolerance for any cell of a millimetre
/// or more, far below any length a scenario can mean.
const TOUCH_MARGIN: f64 = 1e-5;

/// A static shape prepared once for many cube tests.
pub struct OverlapShape {
    shape: Shape,
    /// The shape's world bounding box.
    lo: Vec3,
    hi: Vec3,
}

impl OverlapShape {
    pub fn new(shape: &Shape) -> Self {
        let (lo, hi) = bounding_box(shape);
        OverlapShape {
            shape: shape.clone(),
            lo,
            hi,
        }
    }

    /// Whether the shape and the cube of half side `half_m` centred at
    /// `centre_m` share a positive volume (up to `TOUCH_MARGIN`). A cube
    /// whose centre is inside the shape always overlaps it.
    pub fn overlaps_cube(&self, centre_m: Vec3, half_m: f64) -> bool {
        let outside_box = (0..3)
            .any(|a| centre_m[a] + half_m <= self.lo[a] || centre_m[a] - half_m >= self.hi[a]);
        if outside_box {
            return false;
        }
        if contains(&self.shape, centre_m) {
            return true;
        }
        // The cube shrunk by far more than the contact tolerance: a shape
        // that only touches the cube is apart from it.
        let half = half_m * (1.0 - TOUCH_MARGIN);
        let cube = Shape::Box {
            centre_m,
            half_extent_m: [half; 3],
            rotation: crate::ir::IDENTITY,
        };
        shapes_meet(&cube, &self.shape)
    }
}

/// A shape as a convex core and a radius around it.
enum Kind {
    Point(Vec3),
    Segment(Vec3, Vec3),
    /// Centre and the three half axes (columns of the rotation, scaled).
    Box(Vec3, [Vec3; 3]),
    /// Base centre, unit axis, length, radius.
    Cylinder(Vec3, Vec3, f64, f64),
}

struct Core {
    kind: Kind,
    radius_m: f64,
}

impl Core {
    fn of(shape: &Shape) -> Option<Core> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let core = match shape {
            Shape::Sphere { centre_m, radius_m } => Core {
                kind: Kind::Point(*centre_m),
                radius_m: *radius_m,
            },
            Shape::Capsule { a_m, b_m, radius_m } => Core {
                kind: Kind::Segment(*a_m, *b_m),
                radius_m: *radius_m,
            },
            Shape::Box {
                centre_m,
                half_extent_m,
                rotation,
            } => {
                if !finite(half_extent_m) || half_extent_m.iter().any(|&h| h < 0.0) {
                    return None;
                }
                let column = |c: usize| {
                    scale(
                        [rotation[0][c], rotation[1][c], rotation[2][c]],
                        half_extent_m[c],
                    )
                };
                Core {
                    kind: Kind::Box(*centre_m, [column(0), column(1), column(2)]),
                    radius_m: 0.0,
                }
            }
            Shape::Cylinder {
                base_m,
                axis,
                length_m,
                radius_m,
            } => {
                let axis = normalize(*axis)?;
                if !(*length_m >= 0.0 && *radius_m >= 0.0) {
                    return None;
                }
                Core {
                    kind: Kind::Cylinder(*base_m, axis, *length_m, *radius_m),
                    radius_m: 0.0,
                }
            }
            // Not convex: `shapes_meet` takes meshes apart into voxels.
            Shape::Mesh { .. } => return None,
        };
        let points_finite = match &core.kind {
            Kind::Point(p) => finite(p),
            Kind::Segment(p, q) => finite(p) && finite(q),
            Kind::Box(c, axes) => finite(c) && axes.iter().all(|a| finite(a)),
            Kind::Cylinder(b, a, l, r) => finite(b) && finite(a) && l.is_finite() && r.is_finite(),
        };
        (points_finite && core.radius_m.is_finite() && core.radius_m >= 0.0).then_some(core)
    }

    /// The point of the core farthest along `d` (any of them on a tie).
    fn support(&self, d: Vec3) -> Vec3 {
        match &self.kind {
            Kind::Point(p) => *p,
            Kind::Segment(p, q) => {
                if dot(sub(*q, *p), d) > 0.0 {
                    *q
                } else {
                    *p
                }
            }
            Kind::Box(centre, axes) => axes.iter().fold(*centre, |acc, axis| {
                if dot(*axis, d) >= 0.0 {
                    add(acc, *axis)
                } else {
                    sub(acc, *axis)
                }
            }),
            Kind::Cylinder(base, axis, length, radius) => {
                let along = dot(d, *axis);
                let end = if along > 0.0 {
                    add(*base, scale(*axis, *length))
                } else {
                    *base
                };
                let radial = sub(d, scale(*axis, along));
                match normalize(radial) {
                    Some(unit) => add(end, scale(unit, *radius)),
                    None => end,
                }
            }
        }
    }

    /// Any point of the core, to start from.
    fn centre(&self) -> Vec3 {
        match &self.kind {
            Kind::Point(p) => *p,
            Kind::Segment(p, q) => scale(add(*p, *q), 0.5),
            Kind::Box(c, _) => *c,
            Kind::Cylinder(base, axis, length, _) => add(*base, scale(*axis, 0.5 * length)),
        }
    }
}

/// At most this many GJK iterations (polytopes finish in far fewer; a
/// cylinder's rim converges linearly and stops on the relative tolerance).
const MAX_ITERATIONS: usize = 96;

/// The distance between two cores (0 when they overlap).
fn gjk_distance(a: &Core, b: &Core) -> f64 {
    let support = |d: Vec3| sub(a.support(d), b.support(scale(d, -1.0)));
    // Start from the support point towards the other shape's centre: v is
    // always the point of the current simplex nearest the origin, so |v|
    // only decreases.
    let towards = sub(b.centre(), a.centre());
    let mut v = support(if dot(towards, towards) > 0.0 {
        towards
    } else {
        [1.0, 0.0, 0.0]
    });
    let mut simplex: Vec<Vec3> = Vec::with_capacity(4);
    simplex.push(v);
    let scale_m = 1.0 + dot(v, v).sqrt();
    for _ in 0..MAX_ITERATIONS {
        let vv = dot(v, v);
        if vv <= (1e-12 * scale_m).powi(2) {
            return 0.0;
        }
        let w = support(scale(v, -1.0));
        // The lower bound dot(v, w) / |v| has caught up with |v|: converged.
        if vv - dot(v, w) <= 1e-10 * vv.max(1e-300) || simplex.contains(&w) {
            return vv.sqrt();
        }
        simplex.push(w);
        match closest_to_origin(&simplex) {
            None => return 0.0,
            Some((point, kept)) => {
                simplex = kept;
                // No progress (a degenerate simplex): |v| is the answer.
                if dot(point, point) >= vv {
                    return vv.sqrt();
                }
                v = point;
            }
        }
    }
    dot(v, v).sqrt()
}

/// The point of the simplex (1 to 4 points) closest to the origin and the
/// smallest sub-simplex that holds it; `None` when a tetrahedron holds the
/// origin.
fn closest_to_origin(simplex: &[Vec3]) -> Option<(Vec3, Vec<Vec3>)> {
    match *simplex {
        [a] => Some((a, vec![a])),
        [a, b] => Some(closest_on_segment(a, b)),
        [a, b, c] => Some(closest_on_triangle(a, b, c)),
        [a, b, c, d] => closest_on_tetrahedron(a, b, c, d),
        _ => None,
    }
}

fn closest_on_segment(a: Vec3, b: Vec3) -> (Vec3, Vec<Vec3>) {
    let ab = sub(b, a);
    let t = -dot(a, ab);
    if t <= 0.0 {
        return (a, vec![a]);
    }
    let length_sq = dot(ab, ab);
    if t >= length_sq {
        return (b, vec![b]);
    }
    (add(a, scale(ab, t / length_sq)), vec![a, b])
}

/// The closest point of triangle abc to the origin, by its Voronoi regions
/// (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Vec<Vec3>) {
    let (ab, ac) = (sub(b, a), sub(c, a));
    let ap = scale(a, -1.0);
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, vec![a]);
    }
    let bp = scale(b, -1.0);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, vec![b]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (add(a, scale(ab, v)), vec![a, b]);
    }
    let cp = scale(c, -1.0);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, vec![c]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (add(a, scale(ac, w)), vec![a, c]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (add(b, scale(sub(c, b), w)), vec![b, c]);
    }
    let denom = va + vb + vc;
    if !(denom.abs() > 0.0) {
        // A degenerate (flat) triangle: its best edge.
        return [closest_on_segment(a, b), closest_on_segment(a, c)]
            .into_iter()
            .min_by(|x, y| dot(x.0, x.0).total_cmp(&dot(y.0, y.0)))
            .unwrap_or((a, vec![a]));
    }
    let (v, w) = (vb / denom, vc / denom);
    (add(a, add(scale(ab, v), scale(ac, w))), vec![a, b, c])
}

/// The closest point of tetrahedron abcd to the origin: `None` when the
/// origin is inside, else the best of the faces the origin lies outside of.
fn closest_on_tetrahedron(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> Option<(Vec3, Vec<Vec3>)> {
    // Is the origin on the other side of plane (p, q, r) from `opposite`?
    let outside = |p: Vec3, q: Vec3, r: Vec3, opposite: Vec3| -> Option<bool> {
        let n = cross(sub(q, p), sub(r, p));
        let sign_origin = -dot(p, n);
        let sign_opposite = dot(sub(opposite, p), n);
        if sign_opposite.abs() <= 1e-18 * (1.0 + dot(n, n)) {
            return None; // a flat tetrahedron
        }
        Some(sign_origin * sign_opposite < 0.0)
    };
    let faces = [(a, b, c, d), (a, c, d, b), (a, d, b, c), (b, d, c, a)];
    let mut best: Option<(Vec3, Vec<Vec3>)> = None;
    let mut any_outside = false;
    for (p, q, r, opposite) in faces {
        // A flat tetrahedron (`None`): every face is a candidate.
        if !outside(p, q, r, opposite).unwrap_or(true) {
            continue;
        }
        any_outside = true;
        let candidate = closest_on_triangle(p, q, r);
        if best
            .as_ref()
            .is_none_or(|(x, _)| dot(candidate.0, candidate.0) < dot(*x, *x))
        {
            best = Some(candidate);
        }
    }
    if any_outside { best } else { None }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::IDENTITY;

    fn sphere(c: Vec3, r: f64) -> Shape {
        Shape::Sphere {
            centre_m: c,
            radius_m: r,
        }
    }

    #[test]
    fn textbook_distances() {
        let unit_box = Shape::Box {
            centre_m: [0.0; 3],
            half_extent_m: [1.0; 3],
            rotation: IDENTITY,
        };
        assert!((distance(&unit_box, &sphere([3.0, 0.0, 0.0], 0.5)) - 1.5).abs() < 1e-9);
        // Corner region: from (1, 1, 1) to (2, 2, 2) is sqrt(3).
        let d = distance(&unit_box, &sphere([2.0, 2.0, 2.0], 0.0));
        assert!((d - 3f64.sqrt()).abs() < 1e-9, "{d}");
        // Touching faces meet.
        let next = Shape::Box {
            centre_m: [2.0, 0.5, 0.0],
            half_extent_m: [1.0; 3],
            rotation: IDENTITY,
        };
        assert!(shapes_meet(&unit_box, &next));
        let cylinder = Shape::Cylinder {
            base_m: [0.0, 0.0, 3.0],
            axis: [0.0, 0.0, 1.0],
            length_m: 1.0,
            radius_m: 0.5,
        };
        assert!((distance(&unit_box, &cylinder) - 2.0).abs() < 1e-9);
        let capsule = Shape::Capsule {
            a_m: [-5.0, 3.0, 0.0],
            b_m: [5.0, 3.0, 0.0],
            radius_m: 0.25,
        };
        assert!((distance(&unit_box, &capsule) - 1.75).abs() < 1e-9);
        assert!(!shapes_meet(&unit_box, &capsule));
    }

    #[test]
    fn degenerate_shapes_meet_nothing() {
        let bad = Shape::Cylinder {
            base_m: [0.0; 3],
            axis: [0.0; 3],
            length_m: 1.0,
            radius_m: 1.0,
        };
        assert!(!shapes_meet(&bad, &sphere([0.0; 3], 1.0)));
        assert!(!shapes_meet(
            &sphere([f64::NAN, 0.0, 0.0], 1.0),
            &sphere([0.0; 3], 1.0)
        ));
    }
}

#[cfg(test)]
mod cube_tests {
    use super::*;
    use crate::ir::IDENTITY;

    /// The brute-force answer: some point of a fine lattice strictly inside
    /// the cube lies inside the shape.
    fn sampled_overlap(shape: &Shape, centre: Vec3, half: f64, n: usize) -> bool {
        (0..n).any(|i| {
            (0..n).any(|j| {
                (0..n).any(|k| {
                    let at = |m: usize, a: usize| {
                        centre[a] - half + (m as f64 + 0.5) * 2.0 * half / n as f64
                    };
                    contains(shape, [at(i, 0), at(j, 1), at(k, 2)])
                })
            })
        })
    }

    fn shapes() -> Vec<Shape> {
        vec![
            Shape::Box {
                centre_m: [0.1, -0.05, 0.2],
                half_extent_m: [0.3, 0.01, 0.2],
                rotation: [[0.6, -0.8, 0.0], [0.8, 0.6, 0.0], [0.0, 0.0, 1.0]],
            },
            Shape::Cylinder {
                base_m: [0.0, 0.0, -0.2],
                axis: [0.3, 0.2, 1.0],
                length_m: 0.5,
                radius_m: 0.12,
            },
            Shape::Sphere {
                centre_m: [0.05, 0.0, 0.0],
                radius_m: 0.21,
            },
            Shape::Capsule {
                a_m: [-0.2, 0.1, 0.0],
                b_m: [0.25, -0.1, 0.15],
                radius_m: 0.04,
            },
        ]
    }

    #[test]
    fn overlap_matches_a_fine_sampling_and_never_misses_one() {
        let half = 0.045;
        for shape in shapes() {
            let prepared = OverlapShape::new(&shape);
            let (mut exact, mut sampled) = (0, 0);
            for i in 0..14 {
                for j in 0..14 {
                    for k in 0..14 {
                        let centre = [
                            -0.6 + 0.09 * i as f64,
                            -0.6 + 0.09 * j as f64,
                            -0.6 + 0.09 * k as f64,
                        ];
                        let hit = prepared.overlaps_cube(centre, half);
                        let seen = sampled_overlap(&shape, centre, half, 12);
                        // A sampled point inside means a true overlap.
                        assert!(hit || !seen, "{shape:?} misses the cube at {centre:?}");
                        exact += hit as usize;
                        sampled += seen as usize;
                    }
                }
            }
            // The exact test finds a few more (overlaps thinner than the
            // sampling), not many more.
            assert!(
                exact >= sampled && exact <= sampled + sampled / 5 + 8,
                "{shape:?}: {exact} {sampled}"
            );
        }
    }

    #[test]
    fn a_thin_plate_claims_the_cells_it_crosses_and_touching_is_not_overlap() {
        // A 2 cm plate between two cell centres of a 9 cm grid.
        let plate = Shape::Box {
            centre_m: [0.03, 0.0, 0.0],
            half_extent_m: [0.01, 1.0, 1.0],
            rotation: IDENTITY,
        };
        let prepared = OverlapShape::new(&plate);
        assert!(prepared.overlaps_cube([0.0, 0.0, 0.0], 0.045));
        assert!(!contains(&plate, [0.0, 0.0, 0.0]));
        assert!(!prepared.overlaps_cube([0.09, 0.0, 0.0], 0.045));
        // A face exactly on the cube's face: touching only.
        let touching = Shape::Box {
            centre_m: [0.1, 0.0, 0.0],
            half_extent_m: [0.05, 1.0, 1.0],
            rotation: IDENTITY,
        };
        assert!(!OverlapShape::new(&touching).overlaps_cube([0.0, 0.0, 0.0], 0.05));
    }
}
