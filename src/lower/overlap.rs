//! Stage 3 (lower): does a static shape overlap a cell's cube by a positive
//! volume? The conservative rasterisation of the consistent model
//! (docs/model.md): a cell that a wall overlaps at all is a wall cell, so
//! that a plate thinner than the cells still blocks every ray through it.
//!
//! The exact test of two convex solids is parry's (`parry3d-f64`: the
//! separating-axis test for boxes, GJK for the other shapes); this file
//! only builds parry's shapes from `ir::Shape` and leaves touching out: the
//! cube is shrunk by a few parts in a billion of its side, so a wall whose
//! face lies exactly on a cell face does not claim the cell beyond it.

use super::shape::{bounding_box, contains};
use crate::ir::{Shape, Vec3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::intersection_test;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, Shape as ParryShape};

/// Relative shrink of the cube that turns "touches" into "does not
/// overlap" (far below any length a scenario can mean, far above rounding).
const TOUCH_MARGIN: f64 = 1e-9;

/// A static shape prepared once for many cube tests.
pub struct OverlapShape {
    shape: Shape,
    pose: Pose,
    solid: Box<dyn ParryShape>,
    /// The shape's world bounding box.
    lo: Vec3,
    hi: Vec3,
}

impl OverlapShape {
    pub fn new(shape: &Shape) -> Self {
        let (lo, hi) = bounding_box(shape);
        let (pose, solid) = parry_solid(shape);
        OverlapShape {
            shape: shape.clone(),
            pose,
            solid,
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
        let half = half_m * (1.0 - TOUCH_MARGIN);
        let cube = Cuboid::new(Vector::new(half, half, half));
        let cube_pose = Pose::from_translation(Vector::new(centre_m[0], centre_m[1], centre_m[2]));
        // Every pair of these convex shapes is supported by parry's
        // dispatcher; an unsupported pair would fall back to the centre test.
        intersection_test(&cube_pose, &cube, &self.pose, self.solid.as_ref())
            .map(|hit| hit.intersecting)
            .unwrap_or(false)
    }
}

fn vector(v: Vec3) -> Vector {
    Vector::new(v[0], v[1], v[2])
}

/// The parry solid of a shape and its pose in the world.
fn parry_solid(shape: &Shape) -> (Pose, Box<dyn ParryShape>) {
    match shape {
        Shape::Box {
            centre_m,
            half_extent_m,
            rotation,
        } => {
            // The columns of `rotation` are the box's axes in the world.
            let column = |c: usize| Vector::new(rotation[0][c], rotation[1][c], rotation[2][c]);
            let matrix = parry3d_f64::math::Matrix::from_cols(column(0), column(1), column(2));
            let pose = Pose::from_parts(vector(*centre_m), Rotation::from_mat3(&matrix));
            (pose, Box::new(Cuboid::new(vector(*half_extent_m))))
        }
        Shape::Cylinder {
            base_m,
            axis,
            length_m,
            radius_m,
        } => {
            // parry's cylinder stands on its own y axis, centred.
            let unit = vector(*axis).normalize_or(Vector::Z);
            let centre = vector(*base_m) + unit * (0.5 * length_m);
            let pose = Pose::from_parts(centre, Rotation::from_rotation_arc(Vector::Y, unit));
            (pose, Box::new(Cylinder::new(0.5 * length_m, *radius_m)))
        }
        Shape::Sphere { centre_m, radius_m } => (
            Pose::from_translation(vector(*centre_m)),
            Box::new(Ball::new(*radius_m)),
        ),
        Shape::Capsule { a_m, b_m, radius_m } => (
            Pose::IDENTITY,
            Box::new(Capsule::new(vector(*a_m), vector(*b_m), *radius_m)),
        ),
    }
}

#[cfg(test)]
mod tests {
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
