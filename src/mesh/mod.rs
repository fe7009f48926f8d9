//! Stage 2 (check), shared with lowering: triangle meshes for robot links
//! and fixtures. A mesh file (STL, binary or ASCII, through `stl_io`; OBJ
//! through `tobj`) is read into a `TriangleMesh`, its topology is checked
//! (a mesh that does not bound a solid is a diagnostic, never a silent
//! wrong answer), and it is turned once into a `voxel::Solid`: the voxels
//! of a fine grid in the mesh's own frame that the solid occupies. Every
//! later stage (P_O, P_R, the collision check, the checks of mounts and
//! samples) reads the solid through `ir::Shape::Mesh`, so one model of the
//! body serves them all (docs/model.md, "Meshes").

pub mod voxel;

use crate::lower::geom;
use std::collections::HashMap;
use std::path::Path;

/// A triangle mesh: vertices (metres, in the mesh's own frame, after the
/// scale of the file's units) and triangles as vertex indices. Vertices
/// that are bit-for-bit equal in the file are one vertex here, so that
/// the topology can be checked.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriangleMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why a mesh file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("cannot read {path}: {reason}")]
    Io { path: String, reason: String },
    #[error("{path} is not a mesh cellc reads: {reason}")]
    Format { path: String, reason: String },
    #[error("{path} holds no triangles")]
    Empty { path: String },
}

/// How the edges of a mesh are shared. A mesh bounds a solid when every
/// edge is shared by exactly two triangles that run along it in opposite
/// directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct Topology {
    pub triangles: usize,
    pub edges: usize,
    /// Edges of one triangle only: holes in the surface.
    pub boundary_edges: usize,
    /// Edges of three or more triangles.
    pub non_manifold_edges: usize,
    /// Edges of two triangles that run along it the same way: the two
    /// faces disagree about which side is outside.
    pub misoriented_edges: usize,
    /// Triangles with a repeated vertex (no area).
    pub degenerate_triangles: usize,
}

impl Topology {
    /// Whether the mesh bounds a solid.
    pub fn is_closed(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

impl TriangleMesh {
    /// The mesh with every vertex scaled per axis (a file in millimetres
    /// has scale 0.001; a URDF's `scale` attribute).
    pub fn scaled(mut self, scale: [f64; 3]) -> TriangleMesh {
        for v in &mut self.vertices {
            for a in 0..3 {
                v[a] *= scale[a];
            }
        }
        self
    }

    /// The axis-aligned bounds of the vertices, `None` for no vertex.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let first = *self.vertices.first()?;
        Some(self.vertices.iter().fold((first, first), |(lo, hi), v| {
            (
                std::array::from_fn(|a| lo[a].min(v[a])),
                std::array::from_fn(|a| hi[a].max(v[a])),
            )
        }))
    }

    /// How the mesh's edges are shared (see `Topology`).
    pub fn topology(&self) -> Topology {
        // Per undirected edge: how many triangles use it, and the sum of
        // their directions (+1 along the lower-to-higher vertex, -1 back).
        let mut edges: HashMap<(u32, u32), (u32, i32)> = HashMap::new();
        let mut degenerate = 0;
        for t in &self.triangles {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                degenerate += 1;
                continue;
            }
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let key = (a.min(b), a.max(b));
                let entry = edges.entry(key).or_insert((0, 0));
                entry.0 += 1;
                entry.1 += if a < b { 1 } else { -1 };
            }
        }
        let mut topology = Topology {
            triangles: self.triangles.len(),
            edges: edges.len(),
            degenerate_triangles: degenerate,
            ..Topology::default()
        };
        for &(count, direction) in edges.values() {
            match count {
                1 => topology.boundary_edges += 1,
                2 if direction != 0 => topology.misoriented_edges += 1,
                2 => {}
                _ => topology.non_manifold_edges += 1,
            }
        }
        topology
    }

    /// The signed volume enclosed (positive when the triangles wind
    /// counter-clockwise seen from outside, the STL and OBJ convention),
    /// measured from the centre of the bounds, so that a mesh with small
    /// cracks gives nearly the same figure wherever it is drawn.
    pub fn signed_volume(&self) -> f64 {
        let Some((lo, hi)) = self.bounds() else {
            return 0.0;
        };
        let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| geom::sub(self.vertices[i as usize], centre));
                geom::dot(a, geom::cross(b, c)) / 6.0
            })
            .sum()
    }

    /// A content hash of the mesh (vertices and triangles), stable across
    /// platforms and releases: it names the mesh in cache keys.
    pub fn content_hash(&self) -> u64 {
        let mut bytes = Vec::with_capacity(self.vertices.len() * 24 + self.triangles.len() * 12);
        for v in &self.vertices {
            for x in v {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
        for t in &self.triangles {
            for i in t {
                bytes.extend_from_slice(&i.to_le_bytes());
            }
        }
        crate::collide::cache::fnv1a_64(&bytes)
    }
}

/// The mesh formats cellc reads, by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Stl,
    Obj,
}

impl Format {
    /// The format of a path by its extension (case-insensitive).
    pub fn of(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(Format::Stl),
            "obj" => Some(Format::Obj),
            _ => None,
        }
    }
}

/// Reads a mesh file (STL or OBJ by extension; an unknown extension is
/// tried as STL). Units are the file's: scale afterwards.
pub fn read(path: &Path) -> Result<TriangleMesh, MeshError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| MeshError::Io {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    let mesh = match Format::of(path) {
        Some(Format::Obj) => read_obj(&bytes, &shown)?,
        _ => read_stl(&bytes, &shown)?,
    };
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty { path: shown });
    }
    Ok(mesh)
}

/// An STL file, binary or ASCII.
pub fn read_stl(bytes: &[u8], shown: &str) -> Result<TriangleMesh, MeshError> {
    let mut cursor = std::io::Cursor::new(bytes);
    let indexed = stl_io::read_stl(&mut cursor).map_err(|e| MeshError::Format {
        path: shown.to_string(),
        reason: e.to_string(),
    })?;
    let vertices = indexed
        .vertices
        .iter()
        .map(|v| v.0.map(f64::from))
        .collect::<Vec<_>>();
    let n = vertices.len();
    let mut triangles = Vec::with_capacity(indexed.faces.len());
    for face in &indexed.faces {
        if face.vertices.iter().any(|&i| i >= n) {
            return Err(MeshError::Format {
                path: shown.to_string(),
                reason: "a triangle names a vertex the file does not have".into(),
            });
        }
        triangles.push(face.vertices.map(|i| i as u32));
    }
    if vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err(MeshError::Format {
            path: shown.to_string(),
            reason: "a vertex is not a finite number".into(),
        });
    }
    Ok(TriangleMesh {
        vertices,
        triangles,
    })
}

/// An OBJ file: every object in it, triangulated; equal positions merged.
pub fn read_obj(bytes: &[u8], shown: &str) -> Result<TriangleMesh, MeshError> {
    let options = tobj::LoadOptions {
        triangulate: true,
        ..tobj::LoadOptions::default()
    };
    let mut reader = std::io::BufReader::new(bytes);
    let (models, _) = tobj::load_obj_buf(&mut reader, &options, |_| {
        // Materials do not matter to a collision body.
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| MeshError::Format {
        path: shown.to_string(),
        reason: e.to_string(),
    })?;
    let mut mesh = TriangleMesh::default();
    // Positions equal across objects are one vertex, as in an STL file.
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    for model in &models {
        let m = &model.mesh;
        let local: Vec<u32> = m
            .positions
            .chunks_exact(3)
            .map(|p| {
                let v = [p[0], p[1], p[2]].map(|x| x as f64);
                *index.entry(v.map(f64::to_bits)).or_insert_with(|| {
                    mesh.vertices.push(v);
                    (mesh.vertices.len() - 1) as u32
                })
            })
            .collect();
        for t in m.indices.chunks_exact(3) {
            let tri = [t[0], t[1], t[2]].map(|i| local.get(i as usize).copied());
            let [Some(a), Some(b), Some(c)] = tri else {
                return Err(MeshError::Format {
                    path: shown.to_string(),
                    reason: "a face names a vertex the file does not have".into(),
                });
            };
            mesh.triangles.push([a, b, c]);
        }
    }
    if mesh.vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err(MeshError::Format {
            path: shown.to_string(),
            reason: "a vertex is not a finite number".into(),
        });
    }
    Ok(mesh)
}

/// An axis-aligned box as a closed mesh (12 triangles, outward), for
/// tests and for writing example fixtures.
pub fn box_mesh(lo: [f64; 3], hi: [f64; 3]) -> TriangleMesh {
    let vertices = (0..8)
        .map(|i| {
            [
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            ]
        })
        .collect();
    // Each face as two triangles, counter-clockwise seen from outside.
    let quads = [
        [0, 2, 3, 1], // z = lo
        [4, 5, 7, 6], // z = hi
        [0, 1, 5, 4], // y = lo
        [2, 6, 7, 3], // y = hi
        [0, 4, 6, 2], // x = lo
        [1, 3, 7, 5], // x = hi
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    TriangleMesh {
        vertices,
        triangles,
    }
}

/// A prism: the polygon `outline` (x, y; counter-clockwise, star-shaped
/// about its first vertex) from `z0` up to `z1`, as a closed mesh facing
/// outward. For tests and example fixtures (an L-shaped jig, a U-shaped
/// guard).
pub fn prism_mesh(outline: &[[f64; 2]], z0: f64, z1: f64) -> TriangleMesh {
    let n = outline.len() as u32;
    let mut vertices = Vec::with_capacity(2 * outline.len());
    for p in outline {
        vertices.push([p[0], p[1], z0]);
    }
    for p in outline {
        vertices.push([p[0], p[1], z1]);
    }
    let mut triangles = Vec::new();
    for i in 1..n.saturating_sub(1) {
        // The bottom faces down (clockwise seen from above), the top up.
        triangles.push([0, i + 1, i]);
        triangles.push([n, n + i, n + i + 1]);
    }
    for i in 0..n {
        let j = (i + 1) % n;
        triangles.push([i, j, n + j]);
        triangles.push([i, n + j, n + i]);
    }
    TriangleMesh {
        vertices,
        triangles,
    }
}

/// The mesh as ASCII STL text (for example fixtures and tests).
pub fn to_ascii_stl(mesh: &TriangleMesh, name: &str) -> String {
    let mut out = format!("solid {name}\n");
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let n = geom::cross(geom::sub(b, a), geom::sub(c, a));
        let len = geom::norm(n).max(f64::MIN_POSITIVE);
        out.push_str(&format!(
            "  facet normal {} {} {}\n    outer loop\n",
            n[0] / len,
            n[1] / len,
            n[2] / len
        ));
        for p in [a, b, c] {
            out.push_str(&format!("      vertex {} {} {}\n", p[0], p[1], p[2]));
        }
        out.push_str("    endloop\n  endfacet\n");
    }
    out.push_str(&format!("endsolid {name}\n"));
    out
}

#[cfg(test)]
mod tests;
