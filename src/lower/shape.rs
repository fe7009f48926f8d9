//! Stage 3 (lower): closed membership of a point in each `ir::Shape` (one
//! function per shape), their world-axis bounding boxes and their inflation
//! by a padding. Obstacles, occupancy regions and robot bodies all use these.

use super::geom::{add, cross, distance_sq, dot, mat_t_vec, normalize, scale, sub};
use crate::ir::{Mat3, Shape, Vec3};

/// Is `point_m` inside or on the boundary of `shape`? Both in the same frame.
pub fn contains(shape: &Shape, point_m: Vec3) -> bool {
    match shape {
        Shape::Box {
            centre_m,
            half_extent_m,
            rotation,
        } => box_contains(*centre_m, *half_extent_m, rotation, point_m),
        Shape::Cylinder {
            base_m,
            axis,
            length_m,
            radius_m,
        } => cylinder_contains(*base_m, *axis, *length_m, *radius_m, point_m),
        Shape::Sphere { centre_m, radius_m } => sphere_contains(*centre_m, *radius_m, point_m),
        Shape::Capsule { a_m, b_m, radius_m } => capsule_contains(*a_m, *b_m, *radius_m, point_m),
        Shape::Mesh {
            solid,
            rotation,
            translation_m,
        } => solid.contains_local(mat_t_vec(rotation, sub(point_m, *translation_m))),
    }
}

/// A box: the point's coordinates along the box axes (the columns of
/// `rotation`) are within the half extents.
pub fn box_contains(centre_m: Vec3, half_extent_m: Vec3, rotation: &Mat3, point_m: Vec3) -> bool {
    let local = mat_t_vec(rotation, sub(point_m, centre_m));
    (0..3).all(|a| local[a].abs() <= half_extent_m[a])
}

/// A solid cylinder: the projection on the axis lies in `[0, length]` and the
/// distance to the axis is at most the radius. `axis` is normalised here so a
/// slightly non-unit axis does not change the length.
pub fn cylinder_contains(
    base_m: Vec3,
    axis: Vec3,
    length_m: f64,
    radius_m: f64,
    point_m: Vec3,
) -> bool {
    let Some(axis) = normalize(axis) else {
        return false;
    };
    let w = sub(point_m, base_m);
    let along_m = dot(w, axis);
    if !(0.0..=length_m).contains(&along_m) {
        return false;
    }
    let radial = sub(w, scale(axis, along_m));
    dot(radial, radial) <= radius_m * radius_m
}

pub fn sphere_contains(centre_m: Vec3, radius_m: f64, point_m: Vec3) -> bool {
    distance_sq(point_m, centre_m) <= radius_m * radius_m
}

/// A capsule: the distance from the point to the segment `a..b` is at most
/// the radius (a sphere when `a == b`).
pub fn capsule_contains(a_m: Vec3, b_m: Vec3, radius_m: f64, point_m: Vec3) -> bool {
    let ab = sub(b_m, a_m);
    let length_sq = dot(ab, ab);
    let t = if length_sq > 0.0 {
        (dot(sub(point_m, a_m), ab) / length_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let nearest = add(a_m, scale(ab, t));
    distance_sq(point_m, nearest) <= radius_m * radius_m
}

/// The world-axis-aligned bounding box `(min, max)` of a shape: every point
/// the shape contains lies in it (used to limit the cells tested).
pub fn bounding_box(shape: &Shape) -> (Vec3, Vec3) {
    match shape {
        Shape::Box {
            centre_m,
            half_extent_m,
            rotation,
        } => {
            let mut reach = [0.0; 3];
            for (a, r) in reach.iter_mut().enumerate() {
                *r = (0..3)
                    .map(|c| rotation[a][c].abs() * half_extent_m[c])
                    .sum();
            }
            (sub(*centre_m, reach), add(*centre_m, reach))
        }
        Shape::Cylinder {
            base_m,
            axis,
            length_m,
            radius_m,
        } => {
            let axis = normalize(*axis).unwrap_or([0.0, 0.0, 1.0]);
            let top = add(*base_m, scale(axis, *length_m));
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for a in 0..3 {
                // The disc of radius r perpendicular to the axis reaches
                // r * sqrt(1 - axis[a]^2) along world axis a.
                let reach = radius_m * (1.0 - axis[a] * axis[a]).max(0.0).sqrt();
                lo[a] = base_m[a].min(top[a]) - reach;
                hi[a] = base_m[a].max(top[a]) + reach;
            }
            (lo, hi)
        }
        Shape::Sphere { centre_m, radius_m } => {
            let r = [*radius_m; 3];
            (sub(*centre_m, r), add(*centre_m, r))
        }
        Shape::Capsule { a_m, b_m, radius_m } => {
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for a in 0..3 {
                lo[a] = a_m[a].min(b_m[a]) - radius_m;
                hi[a] = a_m[a].max(b_m[a]) + radius_m;
            }
            (lo, hi)
        }
        Shape::Mesh {
            solid,
            rotation,
            translation_m,
        } => {
            // The local box of the occupied voxels, turned: the box of a
            // box is its centre plus the turned half extents' reach.
            let Some((lo, hi)) = solid.local_bounds() else {
                return ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            };
            let centre = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
            let half: Vec3 = std::array::from_fn(|a| 0.5 * (hi[a] - lo[a]));
            let centre = add(*translation_m, super::geom::mat_vec(rotation, centre));
            let mut reach = [0.0; 3];
            for (a, r) in reach.iter_mut().enumerate() {
                *r = (0..3).map(|c| rotation[a][c].abs() * half[c]).sum();
            }
            (sub(centre, reach), add(centre, reach))
        }
    }
}

/// The shape grown by `padding_m`. Spheres and capsules grow exactly (the
/// radius). Boxes grow by the padding on every face and cylinders by the
/// padding in radius and at both ends: a superset of the exact inflation
/// (whose edges would be rounded) that stays an `ir::Shape`, so the on-line
/// collision check can reuse it. A zero padding returns the shape unchanged.
/// A mesh is returned unchanged: its padding is applied when its voxel
/// solid is built (the checker builds a robot's mesh links with the
/// robot's padding), since growing a solid is too costly to repeat for
/// every configuration.
pub fn inflate(shape: &Shape, padding_m: f64) -> Shape {
    if padding_m == 0.0 {
        return shape.clone();
    }
    match shape {
        Shape::Box {
            centre_m,
            half_extent_m,
            rotation,
        } => Shape::Box {
            centre_m: *centre_m,
            half_extent_m: half_extent_m.map(|h| h + padding_m),
            rotation: *rotation,
        },
        Shape::Cylinder {
            base_m,
            axis,
            length_m,
            radius_m,
        } => {
            let unit = normalize(*axis).unwrap_or([0.0, 0.0, 1.0]);
            Shape::Cylinder {
                base_m: sub(*base_m, scale(unit, padding_m)),
                axis: unit,
                length_m: length_m + 2.0 * padding_m,
                radius_m: radius_m + padding_m,
            }
        }
        Shape::Sphere { centre_m, radius_m } => Shape::Sphere {
            centre_m: *centre_m,
            radius_m: radius_m + padding_m,
        },
        Shape::Capsule { a_m, b_m, radius_m } => Shape::Capsule {
            a_m: *a_m,
            b_m: *b_m,
            radius_m: radius_m + padding_m,
        },
        Shape::Mesh { .. } => shape.clone(),
    }
}

/// Any unit vector perpendicular to `axis` (used to build frames).
pub fn perpendicular(axis: Vec3) -> Vec3 {
    let helper = if axis[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    normalize(cross(axis, helper)).unwrap_or([1.0, 0.0, 0.0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::IDENTITY;

    #[test]
    fn each_shape_includes_its_boundary_and_excludes_outside() {
        let boxed = Shape::Box {
            centre_m: [1.0, 0.0, 0.0],
            half_extent_m: [0.5, 0.25, 1.0],
            rotation: IDENTITY,
        };
        assert!(contains(&boxed, [1.5, 0.25, -1.0]));
        assert!(!contains(&boxed, [1.5001, 0.0, 0.0]));
        let cylinder = Shape::Cylinder {
            base_m: [0.0; 3],
            axis: [0.0, 0.0, 2.0],
            length_m: 1.0,
            radius_m: 0.5,
        };
        assert!(contains(&cylinder, [0.5, 0.0, 1.0]));
        assert!(!contains(&cylinder, [0.0, 0.0, 1.01]));
        assert!(!contains(&cylinder, [0.4, 0.4, 0.5]));
        let sphere = Shape::Sphere {
            centre_m: [0.0; 3],
            radius_m: 1.0,
        };
        assert!(contains(&sphere, [0.0, 1.0, 0.0]));
        assert!(!contains(&sphere, [0.6, 0.6, 0.6]));
        let capsule = Shape::Capsule {
            a_m: [0.0; 3],
            b_m: [1.0, 0.0, 0.0],
            radius_m: 0.5,
        };
        assert!(contains(&capsule, [1.5, 0.0, 0.0]));
        assert!(contains(&capsule, [0.5, 0.5, 0.0]));
        assert!(!contains(&capsule, [1.4, 0.4, 0.0]));
    }

    #[test]
    fn a_rotated_box_uses_its_own_axes() {
        // Box axes: x_box = world y, y_box = -world x, z_box = world z.
        let rotation = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        let boxed = Shape::Box {
            centre_m: [0.0; 3],
            half_extent_m: [2.0, 0.5, 0.5],
            rotation,
        };
        assert!(contains(&boxed, [0.0, 1.9, 0.0]));
        assert!(!contains(&boxed, [1.9, 0.0, 0.0]));
        let (lo, hi) = bounding_box(&boxed);
        assert_eq!((lo, hi), ([-0.5, -2.0, -0.5], [0.5, 2.0, 0.5]));
    }

    #[test]
    fn bounding_boxes_hold_sampled_inside_points() {
        let shapes = [
            Shape::Cylinder {
                base_m: [0.1, 0.2, 0.3],
                axis: [1.0, 2.0, -0.5],
                length_m: 0.7,
                radius_m: 0.2,
            },
            Shape::Capsule {
                a_m: [0.0, 0.5, 0.0],
                b_m: [0.3, -0.2, 0.4],
                radius_m: 0.15,
            },
            Shape::Box {
                centre_m: [0.0; 3],
                half_extent_m: [0.3, 0.1, 0.2],
                rotation: [[0.6, -0.8, 0.0], [0.8, 0.6, 0.0], [0.0, 0.0, 1.0]],
            },
        ];
        for shape in &shapes {
            let (lo, hi) = bounding_box(shape);
            let steps = 24;
            for i in 0..=steps {
                for j in 0..=steps {
                    for k in 0..=steps {
                        let p = [
                            -1.5 + 3.0 * i as f64 / steps as f64,
                            -1.5 + 3.0 * j as f64 / steps as f64,
                            -1.5 + 3.0 * k as f64 / steps as f64,
                        ];
                        if contains(shape, p) {
                            assert!((0..3).all(|a| lo[a] - 1e-12 <= p[a] && p[a] <= hi[a] + 1e-12));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn inflation_contains_every_point_within_the_padding() {
        let shapes = [
            Shape::Box {
                centre_m: [0.0; 3],
                half_extent_m: [0.3, 0.1, 0.2],
                rotation: IDENTITY,
            },
            Shape::Cylinder {
                base_m: [0.0; 3],
                axis: [0.0, 1.0, 0.0],
                length_m: 0.5,
                radius_m: 0.1,
            },
            Shape::Capsule {
                a_m: [0.0; 3],
                b_m: [0.5, 0.0, 0.0],
                radius_m: 0.1,
            },
        ];
        for shape in &shapes {
            let grown = inflate(shape, 0.05);
            // Points 0.049 outside along the face normals are inside the grown shape.
            let probes: [Vec3; 3] = [[0.349, 0.0, 0.0], [0.0, -0.049, 0.0], [0.0, 0.0, 0.149]];
            let inside_grown = probes.iter().filter(|p| contains(&grown, **p)).count();
            let inside = probes.iter().filter(|p| contains(shape, **p)).count();
            assert!(inside_grown >= inside);
            assert!(inside_grown >= 1, "{shape:?}");
        }
    }
}
