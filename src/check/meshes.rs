//! Stage 2: mesh files named by the scenario (`mesh "fixture.stl"` in an
//! obstacle or a link) and by URDF files -> `ir::Shape::Mesh`. A file is
//! read, its topology checked (a mesh that does not bound a solid is
//! `cell::check::mesh_not_closed`, with the counts of its bad edges), and
//! voxelised (`mesh::voxel::Solid`). Solids are kept for the life of the
//! process by file, size, modification time, scale, voxel and padding, so
//! that the language server does not voxelise a robot at every keystroke.

use super::Checker;
use super::codes;
use crate::diag::Diagnostic;
use crate::ir::{self, Dimension, Span};
use crate::mesh::{
    self,
    voxel::{Fill, Solid},
};
use crate::syntax::ast;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// The voxel side of a mesh that does not set one: a sixth of the
/// paper's 3 cm cells, and about the accuracy of a vendor's collision mesh.
pub const DEFAULT_VOXEL_M: f64 = 0.005;

/// How a mesh is read: what the cache tells solids apart by.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct SolidKey {
    path: PathBuf,
    len: u64,
    modified: Option<std::time::SystemTime>,
    scale: [u64; 3],
    voxel: u64,
    padding: u64,
}

/// A solid, and the topology of its mesh when the mesh was not closed (its
/// cracks sealed by `Fill::Enclosed`).
pub(super) type Loaded = (Arc<Solid>, Option<mesh::Topology>);

type Cache = Mutex<HashMap<SolidKey, Result<Loaded, MeshProblem>>>;

fn solids() -> &'static Cache {
    static SOLIDS: OnceLock<Cache> = OnceLock::new();
    SOLIDS.get_or_init(|| Mutex::new(HashMap::new()))
}

/// Why a mesh file gives no solid.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum MeshProblem {
    Read(String),
    /// Holes wider than a voxel: the outside leaks in.
    NotClosed(mesh::Topology),
    Voxels(String),
}

/// The length unit of a mesh file, as a scale to metres: the language's
/// own length units.
pub(super) fn unit_scale(unit: &str) -> Option<f64> {
    crate::units::unit(unit)
        .filter(|u| u.dimension == Dimension::Length)
        .map(|u| u.to_si)
}

/// The solid of a mesh file (cached; see the module's documentation).
pub(super) fn load_solid(
    path: &Path,
    shown: &str,
    scale: [f64; 3],
    voxel_m: f64,
    padding_m: f64,
) -> Result<Loaded, MeshProblem> {
    let meta = std::fs::metadata(path)
        .map_err(|e| MeshProblem::Read(format!("cannot read {shown}: {e}")))?;
    if !meta.is_file() {
        return Err(MeshProblem::Read(format!("{shown} is not a regular file")));
    }
    let key = SolidKey {
        path: std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        len: meta.len(),
        modified: meta.modified().ok(),
        scale: scale.map(f64::to_bits),
        voxel: voxel_m.to_bits(),
        padding: padding_m.to_bits(),
    };
    if let Some(found) = solids().lock().ok().and_then(|m| m.get(&key).cloned()) {
        return found;
    }
    let built = (|| {
        let mesh = mesh::read(path).map_err(|e| MeshProblem::Read(e.to_string()))?;
        let mesh = mesh.scaled(scale);
        let topology = mesh.topology();
        if topology.is_closed() {
            return Solid::build(&mesh, shown, voxel_m, padding_m)
                .map(|s| (s.shared(), None))
                .map_err(|e| MeshProblem::Voxels(e.to_string()));
        }
        // Real collision meshes often have cracks (edges that do not quite
        // meet): fill what the surface encloses, and refuse the mesh only
        // when the outside leaks in. The leak is judged without padding.
        let enclosed = Solid::build_with(&mesh, shown, voxel_m, 0.0, Fill::Enclosed)
            .map_err(|e| MeshProblem::Voxels(e.to_string()))?;
        if enclosed.leaked(mesh.signed_volume()) {
            return Err(MeshProblem::NotClosed(topology));
        }
        let solid = if padding_m > 0.0 {
            Solid::build_with(&mesh, shown, voxel_m, padding_m, Fill::Enclosed)
                .map_err(|e| MeshProblem::Voxels(e.to_string()))?
        } else {
            enclosed
        };
        Ok((solid.shared(), Some(topology)))
    })();
    if let Ok(mut m) = solids().lock() {
        // A language server runs for hours: keep the cache bounded.
        if m.len() >= 256 {
            m.clear();
        }
        m.insert(key, built.clone());
    }
    built
}

impl Checker {
    /// A path written in the file of `span`, relative to that file's folder.
    pub(super) fn relative_path(&self, written: &str, span: Span) -> PathBuf {
        let path = Path::new(written);
        if path.is_absolute() {
            return path.to_path_buf();
        }
        match self
            .source_paths
            .get(span.file as usize)
            .and_then(|p| Path::new(p).parent())
        {
            Some(dir) => dir.join(path),
            None => path.to_path_buf(),
        }
    }

    /// The diagnostic of a mesh that gives no solid.
    pub(super) fn mesh_problem(&mut self, problem: MeshProblem, shown: &str, span: Span) {
        let d = match problem {
            MeshProblem::Read(reason) => Diagnostic::error(
                codes::MESH_UNREADABLE,
                reason,
                span,
                "this mesh",
            )
            .with_help("cellc reads STL (binary or ASCII) and OBJ files; paths are relative to the file that names them"),
            MeshProblem::NotClosed(t) => {
                let mut parts = Vec::new();
                if t.boundary_edges > 0 {
                    parts.push(format!("{} edges on one triangle only (holes)", t.boundary_edges));
                }
                if t.non_manifold_edges > 0 {
                    parts.push(format!("{} edges on three or more triangles", t.non_manifold_edges));
                }
                if t.misoriented_edges > 0 {
                    parts.push(format!(
                        "{} edges whose two triangles disagree about the outside",
                        t.misoriented_edges
                    ));
                }
                Diagnostic::error(
                    codes::MESH_NOT_CLOSED,
                    format!(
                        "{shown} does not bound a solid: of its {} edges, {}; its holes are wider than a voxel",
                        t.edges,
                        parts.join(", ")
                    ),
                    span,
                    "not a closed surface",
                )
                .with_help("repair the mesh (close its holes, orient its faces consistently) in a mesh tool, or describe the part with boxes and cylinders: cellc cannot tell the inside of an open surface")
            }
            MeshProblem::Voxels(reason) => Diagnostic::error(
                codes::MESH_UNREADABLE,
                format!("{shown}: {reason}"),
                span,
                "this mesh",
            )
            .with_help("write a larger `voxel` for this mesh"),
        };
        self.push(d);
    }

    /// The warning for a mesh whose cracks were sealed.
    pub(super) fn mesh_sealed(
        &mut self,
        t: &mesh::Topology,
        shown: &str,
        voxel_m: f64,
        span: Span,
    ) {
        self.push(
            Diagnostic::warning(
                codes::MESH_NOT_CLOSED,
                format!(
                    "{shown} is not closed ({} of its {} edges on one triangle only, {} on three or more, {} misoriented): cellc fills what its surface encloses, which seals cracks narrower than a voxel ({} mm)",
                    t.boundary_edges,
                    t.edges,
                    t.non_manifold_edges,
                    t.misoriented_edges,
                    voxel_m * 1e3
                ),
                span,
                "a mesh with cracks",
            )
            .with_help("nothing to do if the cracks are seams of the export; repair the mesh to be sure of its inside"),
        );
    }

    /// The voxel side written, or the default.
    pub(super) fn voxel_side(&mut self, voxel: Option<&ast::Quantity>) -> Option<f64> {
        match voxel {
            Some(q) => self.positive(q, Dimension::Length, "the voxel side"),
            None => Some(DEFAULT_VOXEL_M),
        }
    }

    /// `mesh "FILE" units U at (..) rotate .. voxel Q` -> a mesh shape,
    /// grown by `padding_m`.
    pub(super) fn mesh_shape(
        &mut self,
        m: &ast::MeshRef,
        padding_m: f64,
        default_voxel: Option<f64>,
    ) -> Option<ir::Shape> {
        let scale = match &m.units {
            None => Some(1.0),
            Some(u) => match unit_scale(&u.value) {
                Some(s) => Some(s),
                None => {
                    self.push(
                        Diagnostic::error(
                            codes::UNKNOWN_UNIT,
                            format!("`{}` is not a length unit of mesh files", u.value),
                            u.span,
                            "not a unit",
                        )
                        .with_help("write the unit the file was drawn in: `units mm`, `cm` or `m`"),
                    );
                    None
                }
            },
        };
        let at = match &m.at {
            Some(t) => self.point(t, "the mesh's position"),
            None => Some([0.0; 3]),
        };
        let rotation = self.rotations(&m.rotations);
        let voxel = match (&m.voxel, default_voxel) {
            (None, Some(v)) => Some(v),
            (v, _) => self.voxel_side(v.as_ref()),
        };
        let (scale, at, rotation, voxel_m) = (scale?, at?, rotation?, voxel?);
        let path = self.relative_path(&m.file.value, m.file.span);
        match load_solid(&path, &m.file.value, [scale; 3], voxel_m, padding_m) {
            Ok((solid, sealed)) => {
                if let Some(t) = sealed {
                    self.mesh_sealed(&t, &m.file.value, voxel_m, m.file.span);
                }
                if solid.occupied == 0 {
                    self.push(
                        Diagnostic::error(
                            codes::MESH_NOT_CLOSED,
                            format!("{} encloses no voxel of {} mm", m.file.value, voxel_m * 1e3),
                            m.file.span,
                            "an empty solid",
                        )
                        .with_help("check `units` (a file in millimetres read as metres is a thousand times too small) or write a smaller `voxel`"),
                    );
                    return None;
                }
                Some(ir::Shape::Mesh {
                    solid,
                    rotation,
                    translation_m: at,
                })
            }
            Err(problem) => {
                self.mesh_problem(problem, &m.file.value, m.file.span);
                None
            }
        }
    }
}
