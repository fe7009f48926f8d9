use super::voxel::{Solid, triangle_meets_cube};
use super::*;

/// An L-shaped prism: two unit squares' worth missing from a 2 x 2 square.
fn l_prism() -> TriangleMesh {
    // Star-shaped about the reflex corner (1, 1), listed first.
    let outline = [
        [1.0, 1.0],
        [1.0, 2.0],
        [0.0, 2.0],
        [0.0, 0.0],
        [2.0, 0.0],
        [2.0, 1.0],
    ];
    prism_mesh(&outline, 0.0, 0.5)
}

fn in_l(p: [f64; 3]) -> bool {
    let in_square = (0.0..=2.0).contains(&p[0]) && (0.0..=2.0).contains(&p[1]);
    in_square && (0.0..=0.5).contains(&p[2]) && !(p[0] > 1.0 && p[1] > 1.0)
}

/// A small deterministic generator for test points.
fn points(n: usize, lo: [f64; 3], hi: [f64; 3]) -> Vec<[f64; 3]> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| std::array::from_fn(|a| lo[a] + next() * (hi[a] - lo[a])))
        .collect()
}

#[test]
fn closed_meshes_have_a_clean_topology_and_their_volume() {
    for mesh in [box_mesh([0.0; 3], [1.0, 2.0, 3.0]), l_prism()] {
        let t = mesh.topology();
        assert!(t.is_closed(), "{t:?}");
        assert_eq!(t.edges, 3 * t.triangles / 2);
    }
    assert!((box_mesh([0.0; 3], [1.0, 2.0, 3.0]).signed_volume() - 6.0).abs() < 1e-12);
    assert!((l_prism().signed_volume() - 1.5).abs() < 1e-12);
}

#[test]
fn holes_seams_and_flipped_faces_are_counted() {
    let mut open = box_mesh([0.0; 3], [1.0; 3]);
    open.triangles.pop();
    let t = open.topology();
    assert_eq!(t.boundary_edges, 3);
    assert!(!t.is_closed());

    let mut flipped = box_mesh([0.0; 3], [1.0; 3]);
    let f = flipped.triangles[0];
    flipped.triangles[0] = [f[0], f[2], f[1]];
    let t = flipped.topology();
    assert_eq!(t.misoriented_edges, 3, "{t:?}");
    assert_eq!(t.boundary_edges, 0);

    let mut doubled = box_mesh([0.0; 3], [1.0; 3]);
    let extra = doubled.triangles[0];
    doubled.triangles.push(extra);
    assert!(doubled.topology().non_manifold_edges >= 1);
}

#[test]
fn ascii_stl_round_trips_and_obj_reads_the_same_solid() {
    let mesh = l_prism();
    let text = to_ascii_stl(&mesh, "l");
    let back = read_stl(text.as_bytes(), "l.stl").unwrap();
    assert_eq!(back.triangles.len(), mesh.triangles.len());
    assert!(back.topology().is_closed());
    assert!((back.signed_volume() - 1.5).abs() < 1e-6);

    let mut obj = String::new();
    for v in &mesh.vertices {
        obj.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
    }
    for t in &mesh.triangles {
        obj.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    let from_obj = read_obj(obj.as_bytes(), "l.obj").unwrap();
    assert_eq!(from_obj.triangles.len(), mesh.triangles.len());
    assert!(from_obj.topology().is_closed());
    assert!((from_obj.signed_volume() - 1.5).abs() < 1e-6);
}

#[test]
fn garbage_is_a_format_error_not_a_panic() {
    assert!(read_stl(b"solid x\n facet nonsense", "x.stl").is_err());
    assert!(read_stl(&[0u8; 10], "x.stl").is_err());
    assert!(read_obj(b"f 1 2 3\n", "x.obj").is_err());
}

/// Brute force: the solid holds every point inside the L (its interior,
/// away from the surface by more than a voxel diagonal) and no point
/// farther than a voxel diagonal outside it.
#[test]
fn the_voxel_solid_of_a_non_convex_mesh_matches_it_to_a_voxel() {
    let h = 0.05;
    let solid = Solid::build(&l_prism(), "l", h, 0.0).unwrap();
    let diagonal = h * 3f64.sqrt();
    let distance_to_l = |p: [f64; 3]| {
        // Distance from the L: the smaller of its two boxes' distances.
        let box_distance = |lo: [f64; 3], hi: [f64; 3]| {
            let d: Vec<f64> = (0..3)
                .map(|a| (lo[a] - p[a]).max(p[a] - hi[a]).max(0.0))
                .collect();
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        box_distance([0.0, 0.0, 0.0], [2.0, 1.0, 0.5])
            .min(box_distance([0.0, 0.0, 0.0], [1.0, 2.0, 0.5]))
    };
    // How deep inside the L a point is (0 outside): the deeper of its
    // depths in the two boxes.
    let depth_in_l = |p: [f64; 3]| {
        [
            ([0.0, 0.0, 0.0], [2.0, 1.0, 0.5]),
            ([0.0, 0.0, 0.0], [1.0, 2.0, 0.5]),
        ]
        .iter()
        .map(|(lo, hi)| {
            (0..3)
                .map(|a| (p[a] - lo[a]).min(hi[a] - p[a]))
                .fold(f64::INFINITY, f64::min)
                .max(0.0)
        })
        .fold(0.0, f64::max)
    };
    let mut inside = 0;
    for p in points(20_000, [-0.3; 3], [2.3, 2.3, 0.8]) {
        let got = solid.contains_local(p);
        if in_l(p) && depth_in_l(p) > diagonal {
            assert!(got, "{p:?} is inside the L");
            inside += 1;
        }
        if distance_to_l(p) > diagonal {
            assert!(!got, "{p:?} is outside the L");
        }
    }
    assert!(inside > 1000);
    // The volume: the L's and at most a shell of a voxel diagonal's
    // thickness more (the solid holds the mesh).
    let surface = 2.0 * 1.5 + 8.0 * 0.5;
    assert!(
        solid.volume_m3() >= 1.5 && solid.volume_m3() - 1.5 <= surface * diagonal,
        "{}",
        solid.volume_m3()
    );
}

#[test]
fn padding_grows_the_solid_by_its_length() {
    let h = 0.02;
    let plain = Solid::build(&box_mesh([0.0; 3], [0.4; 3]), "b", h, 0.0).unwrap();
    let padded = Solid::build(&box_mesh([0.0; 3], [0.4; 3]), "b", h, 0.1).unwrap();
    assert!(padded.volume_m3() > plain.volume_m3());
    // 8 cm out along an axis is in, 15 cm out is not, 8 cm beyond a
    // corner along the diagonal (11 cm... 14 cm) is not.
    assert!(padded.contains_local([0.48, 0.2, 0.2]));
    assert!(!padded.contains_local([0.55, 0.2, 0.2]));
    assert!(!padded.contains_local([0.49, 0.49, 0.49]));
    assert!(!plain.contains_local([0.45, 0.2, 0.2]));
}

#[test]
fn line_hulls_match_the_box_to_a_voxel() {
    let h = 0.01;
    let solid = Solid::build(&box_mesh([0.0; 3], [1.0, 0.5, 0.25]), "b", h, 0.0).unwrap();
    for (o, d) in [
        ([-1.0, 0.25, 0.1], [1.0, 0.0, 0.0]),
        ([-1.0, -1.0, 0.1], [0.6, 0.6, 0.0]),
        ([0.3, 0.2, 2.0], [0.0, 0.0, -1.0]),
    ] {
        let (t0, t1) = solid.hull_from(o, d, f64::NEG_INFINITY).unwrap();
        let exact = crate::lower::raycast::box_interval(
            [0.5, 0.25, 0.125],
            [0.5, 0.25, 0.125],
            &crate::ir::IDENTITY,
            o,
            d,
        )
        .unwrap();
        let speed = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let tol = 2.0 * h * 3f64.sqrt() / speed;
        assert!((t0 - exact.t_in).abs() <= tol, "{t0} vs {}", exact.t_in);
        assert!((t1 - exact.t_out).abs() <= tol, "{t1} vs {}", exact.t_out);
    }
    assert!(
        solid
            .hull_from([-1.0, 2.0, 0.1], [1.0, 0.0, 0.0], f64::NEG_INFINITY)
            .is_none()
    );
}

#[test]
fn a_thin_plate_still_blocks() {
    // 2 mm thick on 1 cm voxels: no voxel centre is inside, but the
    // surface marks the voxels it passes through.
    let solid = Solid::build(
        &box_mesh([0.0, 0.0, 0.0], [0.5, 0.5, 0.002]),
        "p",
        0.01,
        0.0,
    )
    .unwrap();
    assert!(solid.contains_local([0.25, 0.25, 0.001]));
    assert!(
        solid
            .hull_from([0.25, 0.25, 1.0], [0.0, 0.0, -1.0], f64::NEG_INFINITY)
            .is_some()
    );
}

#[test]
fn triangle_cube_overlap_against_sampling() {
    // A triangle meets a cube iff some point of it is in the cube: check
    // the separating-axis answer against dense samples of the triangle.
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.2, 0.1], [0.3, 0.9, 0.4]];
    for centre in points(400, [-0.3; 3], [1.2, 1.2, 0.6]) {
        let half = 0.08;
        let mut sampled = false;
        let n = 120;
        'outer: for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let p: [f64; 3] = std::array::from_fn(|a| {
                    tri[0][a] + u * (tri[1][a] - tri[0][a]) + v * (tri[2][a] - tri[0][a])
                });
                if (0..3).all(|a| (p[a] - centre[a]).abs() <= half) {
                    sampled = true;
                    break 'outer;
                }
            }
        }
        let got = triangle_meets_cube(tri[0], tri[1], tri[2], centre, half);
        // Sampling can only miss a sliver: a sampled hit must be a hit.
        if sampled {
            assert!(got, "{centre:?}");
        }
        if got && !sampled {
            // A sliver: it must be within a sample spacing of the cube.
            assert!(triangle_meets_cube(
                tri[0],
                tri[1],
                tri[2],
                centre,
                half + 0.02
            ));
        }
    }
}

/// Two closed boxes exported as one mesh that overlap: the overlap is
/// inside both, so inside the solid (the winding number, not the parity,
/// of the crossings).
#[test]
fn overlapping_shells_stay_solid_where_they_overlap() {
    let mut mesh = box_mesh([0.0; 3], [0.6, 0.4, 0.4]);
    let other = box_mesh([0.3, 0.0, 0.0], [0.9, 0.4, 0.4]);
    let offset = mesh.vertices.len() as u32;
    mesh.vertices.extend(other.vertices);
    mesh.triangles
        .extend(other.triangles.iter().map(|t| t.map(|i| i + offset)));
    assert!(mesh.topology().is_closed());
    let solid = Solid::build(&mesh, "two", 0.02, 0.0).unwrap();
    for x in [0.1, 0.35, 0.45, 0.55, 0.8] {
        assert!(solid.contains_local([x, 0.2, 0.2]), "x = {x}");
    }
    assert!(!solid.contains_local([1.0, 0.2, 0.2]));
}

/// A padding below half a voxel still grows the solid by the padding.
#[test]
fn a_small_padding_is_not_lost() {
    let h = 0.02;
    let padded = Solid::build(&box_mesh([0.0; 3], [0.4; 3]), "b", h, 0.3 * h).unwrap();
    let plain = Solid::build(&box_mesh([0.0; 3], [0.4; 3]), "b", h, 0.0).unwrap();
    assert!(padded.volume_m3() > plain.volume_m3());
    // Every point within the padding of the box is in.
    for p in points(5000, [-0.02; 3], [0.42; 3]) {
        let d: f64 = (0..3)
            .map(|a| (-p[a]).max(p[a] - 0.4).max(0.0).powi(2))
            .sum::<f64>()
            .sqrt();
        if d <= 0.3 * h {
            assert!(padded.contains_local(p), "{p:?} at {d}");
        }
    }
}

/// A ray from between the prongs of a U-shaped solid: its interval starts
/// where it meets the solid ahead, not behind the origin.
#[test]
fn a_ray_from_inside_a_concave_solid_starts_ahead() {
    // A U in the x-y plane: prongs at x in [0, 0.2] and [0.6, 0.8], joined
    // at y in [0, 0.2]; the gap is x in (0.2, 0.6), y > 0.2. Two boxes and
    // a bar, touching.
    let mut mesh = box_mesh([0.0, 0.0, 0.0], [0.2, 1.0, 0.3]);
    for part in [
        box_mesh([0.6, 0.0, 0.0], [0.8, 1.0, 0.3]),
        box_mesh([0.2, 0.0, 0.0], [0.6, 0.2, 0.3]),
    ] {
        let offset = mesh.vertices.len() as u32;
        mesh.vertices.extend(part.vertices);
        mesh.triangles
            .extend(part.triangles.iter().map(|t| t.map(|i| i + offset)));
    }
    let solid = std::sync::Arc::new(Solid::build(&mesh, "u", 0.01, 0.0).unwrap());
    let shape = crate::ir::Shape::Mesh {
        solid,
        rotation: crate::ir::IDENTITY,
        translation_m: [0.0; 3],
    };
    // From the gap towards +x: the right prong at 0.6 .. 0.8, 0.2 ahead.
    let hit =
        crate::lower::raycast::ray_interval(&shape, [0.4, 0.6, 0.15], [1.0, 0.0, 0.0]).unwrap();
    assert!(
        (hit.t_in - 0.2).abs() < 0.02 && (hit.t_out - 0.4).abs() < 0.02,
        "{hit:?}"
    );
}

/// On a closed mesh the flood of the outside finds the same solid as the
/// winding number: the surface's voxels leave no gap, also where faces lie
/// exactly on voxel boundaries (a box drawn on round numbers).
#[test]
fn the_enclosed_fill_of_a_closed_mesh_is_its_solid() {
    use super::voxel::Fill;
    for (mesh, h) in [
        (box_mesh([0.0; 3], [0.3, 0.2, 0.1]), 0.01),
        (box_mesh([0.013, -0.2, 0.07], [0.31, 0.05, 0.2]), 0.01),
        (l_prism(), 0.05),
        (l_prism(), 0.03),
    ] {
        let parity = Solid::build_with(&mesh, "m", h, 0.0, Fill::Parity).unwrap();
        let enclosed = Solid::build_with(&mesh, "m", h, 0.0, Fill::Enclosed).unwrap();
        assert!(enclosed.enclosed_voxels > 0);
        assert_eq!(parity.occupied, enclosed.occupied);
        let d = parity.dims();
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    assert_eq!(
                        parity.voxel(i, j, k),
                        enclosed.voxel(i, j, k),
                        "({i}, {j}, {k})"
                    );
                }
            }
        }
    }
}
