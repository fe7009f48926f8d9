//! Stage 2: a robot from a URDF file (`robot NAME from urdf "FILE"`) -> the
//! IR's tree of frames, joints and collision bodies. The file is parsed by
//! `urdf-rs`; the kinematics are the IR's own (`Elementary::Origin` for a
//! joint's `origin`, `Elementary::JointAxis` for its `axis`), so lowering
//! and the collision check treat a URDF robot like any other. Frame 0 is
//! the root link; every joint adds the frame of its child link, in the
//! order of a depth-first walk from the root in the file's joint order.
//! Collision geometry (boxes, cylinders, spheres, capsules and meshes)
//! becomes bodies attached to the link frames; visual geometry is not
//! read (a missing visual mesh is fine).

// `!(x > 0.0)` is meant: it is true for NaN, which broken files give.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::Checker;
use super::codes;
use super::meshes::{MeshProblem, load_solid};
use crate::diag::Diagnostic;
use crate::ir::{self, Elementary, JointKind, Mat3, Span};
use crate::lower::geom::mat_vec;
use crate::syntax::ast::Spanned;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What a URDF file gives the robot.
pub(super) struct UrdfRobot {
    pub joints: Vec<ir::Joint>,
    pub frames: Vec<Vec<Elementary>>,
    pub parents: Vec<usize>,
    pub bodies: Vec<ir::Body>,
    pub source: ir::UrdfSource,
}

/// The rotation of URDF's `rpy`: roll about x, then pitch about y, then
/// yaw about z, all about the parent's fixed axes: `Rz(yaw) Ry(pitch)
/// Rx(roll)`.
pub fn rpy_matrix(rpy: [f64; 3]) -> Mat3 {
    use crate::syntax::ast::Axis;
    super::values::rotation_matrix(&[(Axis::Z, rpy[2]), (Axis::Y, rpy[1]), (Axis::X, rpy[0])])
}

/// The folders of the command line's `--package-path` (set once by the
/// binary; the library's callers may leave it empty).
static COMMAND_LINE_PACKAGES: std::sync::OnceLock<Vec<PathBuf>> = std::sync::OnceLock::new();

/// Sets the command line's package folders (the first call wins).
pub fn set_package_path(dirs: Vec<PathBuf>) {
    let _ = COMMAND_LINE_PACKAGES.set(dirs);
}

/// Where `package://` paths are looked for: the command line's
/// `--package-path` folders, then the folders the robot's `packages`
/// statement gives, then the environment's `ROS_PACKAGE_PATH`, then every
/// folder above the URDF file.
pub(super) fn package_roots(given: &[PathBuf], urdf: &Path) -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> = COMMAND_LINE_PACKAGES.get().cloned().unwrap_or_default();
    roots.extend(given.iter().cloned());
    if let Some(env) = std::env::var_os("ROS_PACKAGE_PATH") {
        roots.extend(std::env::split_paths(&env));
    }
    let absolute = std::fs::canonicalize(urdf).unwrap_or_else(|_| urdf.to_path_buf());
    roots.extend(absolute.ancestors().skip(1).map(Path::to_path_buf));
    roots
}

/// A URDF file name resolved to a path: `package://NAME/rest` in the
/// roots (`ROOT/NAME/rest`, or `ROOT/rest` when ROOT is the package
/// `NAME` itself), `file://` as a plain path, anything else relative to
/// the URDF file's folder. `Err` lists what was tried.
pub(super) fn resolve(name: &str, urdf: &Path, roots: &[PathBuf]) -> Result<PathBuf, String> {
    if let Some(rest) = name.strip_prefix("package://") {
        let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
        let mut tried = Vec::new();
        for root in roots {
            let inside = root.join(package).join(inner);
            if inside.is_file() {
                return Ok(inside);
            }
            if root.file_name().is_some_and(|n| n == package) {
                let here = root.join(inner);
                if here.is_file() {
                    return Ok(here);
                }
            }
            tried.push(root.display().to_string());
        }
        tried.dedup();
        return Err(format!(
            "package `{package}` is in none of the folders searched ({})",
            tried.join(", ")
        ));
    }
    let plain = name.strip_prefix("file://").unwrap_or(name);
    let path = Path::new(plain);
    let path = if path.is_absolute() {
        path.to_path_buf()
    } else {
        urdf.parent().unwrap_or(Path::new(".")).join(path)
    };
    if path.is_file() {
        Ok(path)
    } else {
        Err(format!("{} does not exist", path.display()))
    }
}

impl Checker {
    fn urdf_error(&mut self, code: &'static str, message: String, span: Span, help: &str) {
        self.push(
            Diagnostic::error(code, message, span, "this URDF file").with_help(help.to_string()),
        );
    }

    /// Reads the URDF file `file` (relative to the scenario file), with
    /// `package://` resolved through `packages` (relative to the scenario
    /// file too). Mesh links are voxelised at `voxel_m` and grown by
    /// `padding_m`.
    pub(super) fn urdf_robot(
        &mut self,
        file: &Spanned<String>,
        packages: &[Spanned<String>],
        padding_m: f64,
        voxel_m: f64,
    ) -> Option<UrdfRobot> {
        let span = file.span;
        let path = self.relative_path(&file.value, span);
        let text = match super::load::read_regular_file(&path) {
            Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
            Err(e) => {
                self.urdf_error(
                    codes::URDF_UNREADABLE,
                    format!("cannot read the URDF file {}: {e}", path.display()),
                    span,
                    "the path is relative to the file that names it",
                );
                return None;
            }
        };
        let is_xacro = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("xacro"))
            || text.contains("<xacro:")
            || text.contains("${");
        if is_xacro {
            self.urdf_error(
                codes::URDF_UNSUPPORTED,
                format!("{} is a xacro file, which cellc does not expand", file.value),
                span,
                "expand it first (`xacro robot.urdf.xacro > robot.urdf`, or `ros2 run xacro xacro ...`) and name the URDF it writes",
            );
            return None;
        }
        let urdf = match urdf_rs::read_from_string(&text) {
            Ok(u) => u,
            Err(e) => {
                self.urdf_error(
                    codes::URDF_UNREADABLE,
                    format!("{} is not a URDF file cellc can read: {e}", file.value),
                    span,
                    "check that the file is a URDF robot description (XML with a <robot> root)",
                );
                return None;
            }
        };
        let roots = package_roots(
            &packages
                .iter()
                .map(|p| self.relative_path(&p.value, p.span))
                .collect::<Vec<_>>(),
            &path,
        );
        self.urdf_tree(&urdf, file, &path, &roots, padding_m, voxel_m)
    }

    fn urdf_tree(
        &mut self,
        urdf: &urdf_rs::Robot,
        file: &Spanned<String>,
        path: &Path,
        roots: &[PathBuf],
        padding_m: f64,
        voxel_m: f64,
    ) -> Option<UrdfRobot> {
        let span = file.span;
        let link_index: HashMap<&str, usize> = urdf
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.as_str(), i))
            .collect();
        // Each link's joint from its parent, and each link's child joints.
        let mut parent_joint: Vec<Option<usize>> = vec![None; urdf.links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); urdf.links.len()];
        let mut ok = true;
        for (j, joint) in urdf.joints.iter().enumerate() {
            let (Some(&p), Some(&c)) = (
                link_index.get(joint.parent.link.as_str()),
                link_index.get(joint.child.link.as_str()),
            ) else {
                self.urdf_error(
                    codes::URDF_UNSUPPORTED,
                    format!(
                        "joint `{}` joins `{}` to `{}`, and the file has no link of one of those names",
                        joint.name, joint.parent.link, joint.child.link
                    ),
                    span,
                    "every joint's parent and child must be links of the file",
                );
                ok = false;
                continue;
            };
            if parent_joint[c].is_some() {
                self.urdf_error(
                    codes::URDF_UNSUPPORTED,
                    format!("link `{}` is the child of two joints", joint.child.link),
                    span,
                    "a URDF robot is a tree: each link has one parent joint (closed loops are not modelled)",
                );
                ok = false;
                continue;
            }
            parent_joint[c] = Some(j);
            children[p].push(j);
            if matches!(
                joint.joint_type,
                urdf_rs::JointType::Floating
                    | urdf_rs::JointType::Planar
                    | urdf_rs::JointType::Spherical
            ) {
                self.urdf_error(
                    codes::URDF_UNSUPPORTED,
                    format!("joint `{}` is a {:?} joint, which cellc does not model", joint.name, joint.joint_type),
                    span,
                    "cellc moves revolute, continuous and prismatic joints; make the joint fixed, or split it into those",
                );
                ok = false;
            }
        }
        let roots_links: Vec<usize> = (0..urdf.links.len())
            .filter(|&l| parent_joint[l].is_none())
            .collect();
        if roots_links.len() != 1 {
            let names: Vec<&str> = roots_links
                .iter()
                .map(|&l| urdf.links[l].name.as_str())
                .collect();
            self.urdf_error(
                codes::URDF_UNSUPPORTED,
                if names.is_empty() {
                    format!("{} has no root link (its joints form a loop)", file.value)
                } else {
                    format!(
                        "{} has {} root links ({}): a robot is one tree",
                        file.value,
                        names.len(),
                        names.join(", ")
                    )
                },
                span,
                "join the links into one tree with fixed joints",
            );
            return None;
        }
        if !ok {
            return None;
        }
        // Depth-first from the root, children in the file's order.
        let mut order: Vec<usize> = Vec::new(); // joints, in frame order
        let mut link_frame: Vec<usize> = vec![usize::MAX; urdf.links.len()];
        link_frame[roots_links[0]] = 0;
        let mut links_by_frame = vec![roots_links[0]];
        let mut stack: Vec<usize> = children[roots_links[0]].iter().rev().copied().collect();
        while let Some(j) = stack.pop() {
            let child = link_index[urdf.joints[j].child.link.as_str()];
            link_frame[child] = links_by_frame.len();
            links_by_frame.push(child);
            order.push(j);
            stack.extend(children[child].iter().rev().copied());
        }
        if links_by_frame.len() != urdf.links.len() {
            let lost: Vec<&str> = (0..urdf.links.len())
                .filter(|&l| link_frame[l] == usize::MAX)
                .map(|l| urdf.links[l].name.as_str())
                .collect();
            self.urdf_error(
                codes::URDF_UNSUPPORTED,
                format!(
                    "links {} are not connected to the root link `{}` (their joints form a loop)",
                    lost.join(", "),
                    urdf.links[roots_links[0]].name
                ),
                span,
                "a URDF robot is one tree from its root link; closed loops are not modelled",
            );
            return None;
        }
        // The joints that move, by name, in frame order (mimics follow one).
        let moves = |j: &urdf_rs::Joint| {
            matches!(
                j.joint_type,
                urdf_rs::JointType::Revolute
                    | urdf_rs::JointType::Continuous
                    | urdf_rs::JointType::Prismatic
            )
        };
        let mut joint_index: HashMap<&str, usize> = HashMap::new();
        let mut joints = Vec::new();
        for &j in &order {
            let joint = &urdf.joints[j];
            if !moves(joint) || joint.mimic.is_some() {
                continue;
            }
            let (kind, range) = match joint.joint_type {
                urdf_rs::JointType::Prismatic => {
                    (JointKind::Prismatic, (joint.limit.lower, joint.limit.upper))
                }
                urdf_rs::JointType::Continuous => (
                    JointKind::Revolute,
                    (-std::f64::consts::PI, std::f64::consts::PI),
                ),
                _ => (JointKind::Revolute, (joint.limit.lower, joint.limit.upper)),
            };
            if !(range.0 < range.1) || !range.0.is_finite() || !range.1.is_finite() {
                self.urdf_error(
                    codes::URDF_UNSUPPORTED,
                    format!(
                        "joint `{}` has the limits {} .. {}, an empty range",
                        joint.name, range.0, range.1
                    ),
                    span,
                    "give the joint its limits in the file, or hold it still in the scenario (`joints { NAME at 0 deg }`)",
                );
                ok = false;
            }
            joint_index.insert(joint.name.as_str(), joints.len());
            joints.push(ir::Joint {
                name: joint.name.clone(),
                kind,
                range,
                span: Some(span),
            });
        }
        let mut frames = Vec::with_capacity(order.len());
        let mut parents = Vec::with_capacity(order.len());
        for &j in &order {
            let joint = &urdf.joints[j];
            let parent = link_frame[link_index[joint.parent.link.as_str()]];
            parents.push(parent);
            let mut transforms = vec![Elementary::Origin {
                translation_m: joint.origin.xyz.0,
                rotation: rpy_matrix(joint.origin.rpy.0),
            }];
            if moves(joint) {
                let a = joint.axis.xyz.0;
                let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                if !(norm > 0.0) || !norm.is_finite() {
                    self.urdf_error(
                        codes::URDF_UNSUPPORTED,
                        format!("joint `{}` has a zero axis", joint.name),
                        span,
                        "give the joint a non-zero `<axis xyz=...>`",
                    );
                    ok = false;
                    continue;
                }
                let axis = a.map(|x| x / norm);
                let (target, multiplier, offset) = match &joint.mimic {
                    None => (joint_index.get(joint.name.as_str()).copied(), 1.0, 0.0),
                    Some(m) => (
                        joint_index.get(m.joint.as_str()).copied(),
                        m.multiplier.unwrap_or(1.0),
                        m.offset.unwrap_or(0.0),
                    ),
                };
                let Some(target) = target else {
                    self.urdf_error(
                        codes::URDF_UNSUPPORTED,
                        format!(
                            "joint `{}` mimics `{}`, which is not a moving joint of the file",
                            joint.name,
                            joint.mimic.as_ref().map(|m| m.joint.as_str()).unwrap_or("")
                        ),
                        span,
                        "a mimic joint follows a revolute, continuous or prismatic joint",
                    );
                    ok = false;
                    continue;
                };
                transforms.push(Elementary::JointAxis {
                    joint: target,
                    axis,
                    multiplier,
                    offset,
                    kind: if joint.joint_type == urdf_rs::JointType::Prismatic {
                        JointKind::Prismatic
                    } else {
                        JointKind::Revolute
                    },
                });
            }
            frames.push(transforms);
        }
        // Collision bodies, link by link in frame order.
        let mut bodies = Vec::new();
        let mut meshes = Vec::new();
        let mut missing_visual = 0;
        let mut sealed_meshes = Vec::new();
        for (frame, &l) in links_by_frame.iter().enumerate() {
            let link = &urdf.links[l];
            for visual in &link.visual {
                if let urdf_rs::Geometry::Mesh { filename, .. } = &visual.geometry
                    && resolve(filename, path, roots).is_err()
                {
                    missing_visual += 1;
                }
            }
            for collision in &link.collision {
                let translation = collision.origin.xyz.0;
                let rotation = rpy_matrix(collision.origin.rpy.0);
                let z = mat_vec(&rotation, [0.0, 0.0, 1.0]);
                let shape = match &collision.geometry {
                    urdf_rs::Geometry::Box { size } => Some(ir::Shape::Box {
                        centre_m: translation,
                        half_extent_m: size.0.map(|s| 0.5 * s),
                        rotation,
                    }),
                    urdf_rs::Geometry::Cylinder { radius, length } => Some(ir::Shape::Cylinder {
                        base_m: std::array::from_fn(|a| translation[a] - 0.5 * length * z[a]),
                        axis: z,
                        length_m: *length,
                        radius_m: *radius,
                    }),
                    urdf_rs::Geometry::Capsule { radius, length } => Some(ir::Shape::Capsule {
                        a_m: std::array::from_fn(|a| translation[a] - 0.5 * length * z[a]),
                        b_m: std::array::from_fn(|a| translation[a] + 0.5 * length * z[a]),
                        radius_m: *radius,
                    }),
                    urdf_rs::Geometry::Sphere { radius } => Some(ir::Shape::Sphere {
                        centre_m: translation,
                        radius_m: *radius,
                    }),
                    urdf_rs::Geometry::Mesh { filename, scale } => {
                        let scale = scale.as_ref().map_or([1.0; 3], |s| s.0);
                        if scale.iter().any(|s| !(s.is_finite() && *s != 0.0)) {
                            self.urdf_error(
                                codes::URDF_UNSUPPORTED,
                                format!(
                                    "the collision mesh {filename} of link `{}` has the scale {scale:?}",
                                    link.name
                                ),
                                span,
                                "a mesh's scale must be three finite, non-zero numbers",
                            );
                            ok = false;
                            continue;
                        }
                        match resolve(filename, path, roots) {
                            Err(reason) => {
                                self.urdf_error(
                                    codes::URDF_UNREADABLE,
                                    format!("the collision mesh {filename} of link `{}`: {reason}", link.name),
                                    span,
                                    "name the folder that holds the package in the robot's `packages \"DIR\"`, or set ROS_PACKAGE_PATH",
                                );
                                ok = false;
                                None
                            }
                            Ok(mesh_path) => {
                                let shown = mesh_path.display().to_string();
                                meshes.push(shown.clone());
                                match load_solid(&mesh_path, &shown, scale, voxel_m, padding_m) {
                                    Ok((solid, sealed)) => {
                                        sealed_meshes.extend(sealed.map(|t| (t, shown.clone())));
                                        Some(ir::Shape::Mesh {
                                            solid,
                                            rotation,
                                            translation_m: translation,
                                        })
                                    }
                                    Err(problem) => {
                                        let problem = match problem {
                                            MeshProblem::Read(r) => MeshProblem::Read(format!(
                                                "link `{}`: {r}",
                                                link.name
                                            )),
                                            other => other,
                                        };
                                        self.mesh_problem(problem, &shown, span);
                                        ok = false;
                                        None
                                    }
                                }
                            }
                        }
                    }
                };
                if let Some(shape) = shape {
                    bodies.push(ir::Body::Attached { frame, shape });
                }
            }
        }
        if !sealed_meshes.is_empty() {
            // One warning for the robot, not one per link.
            let (boundary, edges) = sealed_meshes
                .iter()
                .fold((0, 0), |(b, e), (t, _)| (b + t.boundary_edges, e + t.edges));
            let names: Vec<&str> = sealed_meshes
                .iter()
                .map(|(_, s)| {
                    Path::new(s)
                        .file_name()
                        .and_then(|n| n.to_str())
                        .unwrap_or(s)
                })
                .collect();
            self.push(
                Diagnostic::warning(
                    codes::MESH_NOT_CLOSED,
                    format!(
                        "{} of the robot's collision meshes are not closed ({}; {boundary} of their {edges} edges on one triangle only): cellc fills what each surface encloses, which seals cracks narrower than a voxel ({} mm)",
                        names.len(),
                        names.join(", "),
                        voxel_m * 1e3
                    ),
                    span,
                    "meshes with cracks",
                )
                .with_help("nothing to do if the cracks are seams of the export; repair the meshes to be sure of their inside"),
            );
        }
        if !ok {
            return None;
        }
        Some(UrdfRobot {
            joints,
            frames,
            parents,
            bodies,
            source: ir::UrdfSource {
                path: file.value.clone(),
                resolved: path.display().to_string(),
                robot_name: urdf.name.clone(),
                links: links_by_frame
                    .iter()
                    .map(|&l| urdf.links[l].name.clone())
                    .collect(),
                joints: order
                    .iter()
                    .map(|&j| {
                        let joint = &urdf.joints[j];
                        let kind = match joint.joint_type {
                            urdf_rs::JointType::Revolute => "revolute",
                            urdf_rs::JointType::Continuous => "continuous",
                            urdf_rs::JointType::Prismatic => "prismatic",
                            urdf_rs::JointType::Fixed => "fixed",
                            _ => "other",
                        };
                        ir::UrdfJoint {
                            name: joint.name.clone(),
                            kind: kind.to_string(),
                            limits: matches!(
                                joint.joint_type,
                                urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic
                            )
                            .then_some((joint.limit.lower, joint.limit.upper)),
                            mimic: joint.mimic.as_ref().map(|m| m.joint.clone()),
                        }
                    })
                    .collect(),
                meshes,
                missing_visual,
            },
        })
    }
}
