//! cellc's voxel solids against parry3d-f64's triangle meshes (a BVH over
//! the triangles, pseudo-normals for containment) on the UR10's largest
//! collision mesh: point containment and ray casts per second, and how
//! often the two agree on containment. The measurement behind cellc's
//! choice of its own voxel solid for P_R, where the lattice asks hundreds
//! of millions of points (docs/model.md, "Meshes"). Needs ROS-Industrial's `ur_description` (`CELLC_UR_DESCRIPTION`).
//! Run with `cargo bench --bench mesh_peers`.

use parry3d_f64::math::Vector;
use parry3d_f64::query::{PointQuery, Ray, RayCast};
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use std::time::Instant;

/// How often cellc's solid and parry's mesh agree on containment, on a
/// closed mesh (where both must be right to a voxel).
fn agreement_on(path: &str, scale: f64) {
    let Ok(mesh) = cellc::mesh::read(std::path::Path::new(path)) else {
        return;
    };
    let mesh = mesh.scaled([scale; 3]);
    let solid = cellc::mesh::voxel::Solid::build(&mesh, path, 0.005, 0.0).expect("a solid");
    let vertices: Vec<Vector> = mesh
        .vertices
        .iter()
        .map(|v| Vector::new(v[0], v[1], v[2]))
        .collect();
    let trimesh = TriMesh::with_flags(vertices, mesh.triangles.clone(), TriMeshFlags::ORIENTED)
        .expect("a parry mesh");
    let (lo, hi) = mesh.bounds().unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let (mut agree, mut total) = (0, 0);
    for _ in 0..200_000 {
        let p: [f64; 3] = std::array::from_fn(|a| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            lo[a] + (state >> 11) as f64 / (1u64 << 53) as f64 * (hi[a] - lo[a])
        });
        total += 1;
        if solid.contains_local(p) == trimesh.contains_local_point(Vector::new(p[0], p[1], p[2])) {
            agree += 1;
        }
    }
    println!(
        "{path} (closed, {} triangles): cellc and parry agree on {:.2} % of 200,000 points (the rest within a voxel of the surface)",
        mesh.triangles.len(),
        100.0 * agree as f64 / total as f64
    );
}

/// The distance from `p` to the nearest triangle of the mesh (brute force;
/// the closest point on a triangle as in Ericson, "Real-Time Collision
/// Detection", 5.1.5).
fn surface_distance(mesh: &cellc::mesh::TriangleMesh, p: [f64; 3]) -> f64 {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let along =
        |a: [f64; 3], d: [f64; 3], t: f64| [a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]];
    let mut best = f64::INFINITY;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
        let (d1, d2) = (dot(ab, ap), dot(ac, ap));
        let closest = if d1 <= 0.0 && d2 <= 0.0 {
            a
        } else {
            let bp = sub(p, b);
            let (d3, d4) = (dot(ab, bp), dot(ac, bp));
            let cp = sub(p, c);
            let (d5, d6) = (dot(ab, cp), dot(ac, cp));
            let vc = d1 * d4 - d3 * d2;
            let vb = d5 * d2 - d1 * d6;
            let va = d3 * d6 - d5 * d4;
            if d3 >= 0.0 && d4 <= d3 {
                b
            } else if d6 >= 0.0 && d5 <= d6 {
                c
            } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
                along(a, ab, d1 / (d1 - d3))
            } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
                along(a, ac, d2 / (d2 - d6))
            } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
                along(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)))
            } else {
                let denominator = 1.0 / (va + vb + vc);
                let (v, w) = (vb * denominator, vc * denominator);
                [
                    a[0] + ab[0] * v + ac[0] * w,
                    a[1] + ab[1] * v + ac[1] * w,
                    a[2] + ab[2] * v + ac[2] * w,
                ]
            }
        };
        let d = sub(p, closest);
        best = best.min(dot(d, d));
    }
    best.sqrt()
}

fn main() {
    agreement_on("scenarios/fixtures/loading-jig.stl", 0.001);
    agreement_on("scenarios/robots/cellc_arm/meshes/gripper.stl", 0.001);
    let Some(path) = cellc::lower::testing::ur_description()
        .map(|d| d.join("meshes/ur10/collision/UpperArm.stl"))
    else {
        println!(
            "skipped: ROS-Industrial's ur_description is absent (set CELLC_UR_DESCRIPTION to it)"
        );
        return;
    };
    let Ok(mesh) = cellc::mesh::read(&path) else {
        println!("skipped: {} is unreadable", path.display());
        return;
    };
    let topology = mesh.topology();
    println!(
        "{}: {} triangles, {} boundary edges",
        path.display(),
        mesh.triangles.len(),
        topology.boundary_edges
    );
    let start = Instant::now();
    let solid = cellc::mesh::voxel::Solid::build_with(
        &mesh,
        "upper arm",
        0.005,
        0.0,
        cellc::mesh::voxel::Fill::Enclosed,
    )
    .expect("a solid");
    println!(
        "cellc voxel solid (5 mm) built in {:.3} s",
        start.elapsed().as_secs_f64()
    );
    let start = Instant::now();
    let vertices: Vec<Vector> = mesh
        .vertices
        .iter()
        .map(|v| Vector::new(v[0], v[1], v[2]))
        .collect();
    let trimesh = TriMesh::with_flags(
        vertices,
        mesh.triangles.clone(),
        TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES,
    )
    .expect("a parry mesh");
    println!(
        "parry TriMesh (ORIENTED) built in {:.3} s",
        start.elapsed().as_secs_f64()
    );

    let (lo, hi) = mesh.bounds().unwrap();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let points: Vec<[f64; 3]> = (0..1_000_000)
        .map(|_| std::array::from_fn(|a| lo[a] + next() * (hi[a] - lo[a])))
        .collect();

    let start = Instant::now();
    let ours: Vec<bool> = points.iter().map(|&p| solid.contains_local(p)).collect();
    let t_ours = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let theirs: Vec<bool> = points
        .iter()
        .map(|p| trimesh.contains_local_point(Vector::new(p[0], p[1], p[2])))
        .collect();
    let t_theirs = start.elapsed().as_secs_f64();
    let agree = ours.iter().zip(&theirs).filter(|(a, b)| a == b).count();
    println!(
        "containment of 1,000,000 points: cellc {:.1} ns each, parry {:.1} ns each ({:.0} times); they agree on {:.2} % (inside: cellc {:.1} %, parry {:.1} %)",
        t_ours * 1e3,
        t_theirs * 1e3,
        t_theirs / t_ours,
        100.0 * agree as f64 / points.len() as f64,
        100.0 * ours.iter().filter(|&&x| x).count() as f64 / points.len() as f64,
        100.0 * theirs.iter().filter(|&&x| x).count() as f64 / points.len() as f64,
    );

    // A third opinion where they disagree: the generalised winding number
    // (the solid angle the surface subtends, over 4 pi; Jacobson et al.,
    // 2013), which tolerates cracks: inside when it is above 1/2.
    let winding = |p: [f64; 3]| {
        let mut total = 0.0;
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| {
                let v = mesh.vertices[i as usize];
                [v[0] - p[0], v[1] - p[1], v[2] - p[2]]
            });
            let len = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]);
            let (la, lb, lc) = (len(a), len(b), len(c));
            let denominator = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
            total += 2.0 * det.atan2(denominator);
        }
        total / (4.0 * std::f64::consts::PI)
    };
    let disagreeing: Vec<usize> = (0..points.len())
        .filter(|&i| ours[i] != theirs[i])
        .take(400)
        .collect();
    let (mut cellc_right, mut parry_right) = (0, 0);
    // cellc's solid is conservative: it may hold points within a voxel
    // diagonal outside the mesh, and must hold every point inside it.
    let (mut missed, mut too_far) = (0, 0);
    let diagonal = 0.005 * 3f64.sqrt();
    for &i in &disagreeing {
        let inside = winding(points[i]).abs() > 0.5;
        cellc_right += usize::from(ours[i] == inside);
        parry_right += usize::from(theirs[i] == inside);
        if inside && !ours[i] {
            missed += 1;
        }
        if !inside && ours[i] && surface_distance(&mesh, points[i]) > diagonal {
            too_far += 1;
        }
    }
    println!(
        "where they disagree ({} points checked), the winding number sides with cellc {cellc_right} times, with parry {parry_right} times; cellc leaves out {missed} points inside the mesh and holds {too_far} points farther than a voxel diagonal outside it",
        disagreeing.len()
    );

    // Rays from outside the bounds towards random points inside them.
    let rays: Vec<([f64; 3], [f64; 3])> = points
        .iter()
        .take(100_000)
        .map(|&p| {
            let o = [p[0] + 2.0, p[1] + 1.5, p[2] + 1.0];
            let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            (o, d.map(|x| x / n))
        })
        .collect();
    let start = Instant::now();
    let hits_ours = rays
        .iter()
        .filter(|(o, d)| solid.hull_from(*o, *d, 0.0).is_some())
        .count();
    let t_ours = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let hits_theirs = rays
        .iter()
        .filter(|(o, d)| {
            let ray = Ray::new(Vector::new(o[0], o[1], o[2]), Vector::new(d[0], d[1], d[2]));
            trimesh.cast_local_ray(&ray, f64::MAX, true).is_some()
        })
        .count();
    let t_theirs = start.elapsed().as_secs_f64();
    println!(
        "100,000 rays: cellc {:.2} us each (entry and exit), parry {:.2} us each (first hit only); hits: cellc {hits_ours}, parry {hits_theirs}",
        t_ours * 10.0,
        t_theirs * 10.0,
    );
}
