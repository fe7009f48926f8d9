//! Stage 2 output: the validated scenario IR.
//!
//! The checker (`crate::check`) turns the spanned AST into these types. Every
//! quantity here is in SI units (metres, radians), every name is resolved to
//! an index, every default is filled in. Later stages (`lower`, `prob`,
//! `solve`) read only this module; they never see the AST or the grammar.
//!
//! Spans are kept beside the values so that later stages can still point at
//! the source (a parameter out of its bounds, a sensor mount inside a wall).
//! They are skipped when the IR is serialised, so that two files that mean
//! the same thing (for example a file and its formatted version) give equal
//! JSON.

use serde::Serialize;

/// A byte range in one source file. `file` indexes `Scenario::files`.
/// A value written in the source has `Some(span)`; a default filled in by
/// the checker has `None`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Span {
    pub file: u32,
    pub start: u32,
    pub end: u32,
}

/// A point or vector in the world frame, metres.
pub type Vec3 = [f64; 3];
/// A rotation matrix, row-major; columns are the rotated frame's axes.
pub type Mat3 = [[f64; 3]; 3];

pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// The whole validated scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scenario {
    pub name: String,
    /// Paths of the files the scenario was read from (the main file first,
    /// then every `use`d file); `Span::file` indexes this list.
    #[serde(skip)]
    pub files: Vec<String>,
    pub workcell: Workcell,
    pub obstacles: Vec<Obstacle>,
    pub occupancy: Vec<Occupancy>,
    /// The robots sharing the cell (none, one, or several: their bodies
    /// combine as independent ones, docs/model.md section 2).
    pub robots: Vec<Robot>,
    pub sensors: Vec<Sensor>,
    pub params: Vec<Param>,
    pub constraints: Vec<Constraint>,
    pub objective: Objective,
    pub solver: SolverSettings,
    /// The operating conditions the placement must serve (none: the
    /// scenario as written is the only one). Each has its own operators
    /// and robots; geometry, sensors, parameters and constraints are
    /// shared (issue 18; `Objective::conditions` combines their J).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub conditions: Vec<Condition>,
}

/// One operating condition: a share of the time with its own occupancy
/// sources and robots (their tasks or sampling), the rest of the scenario
/// shared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    pub name: String,
    /// Its share of the time (positive; the shares need not sum to 1).
    pub weight: f64,
    pub occupancy: Vec<Occupancy>,
    pub robots: Vec<Robot>,
    #[serde(skip)]
    pub span: Option<Span>,
}

/// How the conditions' costs J_c make the J the search minimises.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ConditionObjective {
    /// The expected cost: the weighted mean of J_c.
    #[default]
    Mean,
    /// The worst case: the largest J_c.
    Worst,
    /// The conditional value at risk at level `alpha` in (0, 1]: the
    /// weighted mean of J_c over the worst conditions that hold `alpha` of
    /// the weight (1: the mean; towards 0: the worst case).
    Cvar(f64),
}

impl ConditionObjective {
    pub fn is_mean(&self) -> bool {
        *self == ConditionObjective::Mean
    }
}

// ---------------------------------------------------------------------------
// Work cell and grid
// ---------------------------------------------------------------------------

/// The axis-aligned work cell and its cubic cells of side `cell_m`.
///
/// Cells are centred on grid nodes `min_m[a] + i * cell_m` for
/// `i = 0..=round((max_m[a] - min_m[a]) / cell_m)`, so the paper's
/// 270 x 270 x 300 cm cell at 3 cm has 91 x 91 x 101 = 836,381 cells.
/// Cell order everywhere: x fastest, then y, then z.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Workcell {
    pub min_m: Vec3,
    pub max_m: Vec3,
    pub cell_m: f64,
    #[serde(skip)]
    pub span: Option<Span>,
}

impl Workcell {
    /// Number of cells along each axis.
    pub fn dims(&self) -> [usize; 3] {
        std::array::from_fn(|a| {
            ((self.max_m[a] - self.min_m[a]) / self.cell_m).round() as usize + 1
        })
    }

    /// Total number of cells N.
    pub fn n_cells(&self) -> usize {
        let d = self.dims();
        d[0] * d[1] * d[2]
    }

    /// Centre of the cell with integer coordinates `(ix, iy, iz)`.
    pub fn centre(&self, ix: usize, iy: usize, iz: usize) -> Vec3 {
        [
            self.min_m[0] + ix as f64 * self.cell_m,
            self.min_m[1] + iy as f64 * self.cell_m,
            self.min_m[2] + iz as f64 * self.cell_m,
        ]
    }
}

// ---------------------------------------------------------------------------
// Shapes (static obstacles, occupancy regions, robot links)
// ---------------------------------------------------------------------------

/// A solid in some frame (the world for obstacles, a link frame for robot
/// bodies). Membership is "the point is inside or on the boundary".
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Shape {
    /// A box with centre, half extents along its own axes, and the rotation
    /// whose columns are the box axes in the parent frame.
    Box {
        centre_m: Vec3,
        half_extent_m: Vec3,
        rotation: Mat3,
    },
    /// A solid cylinder from `base_m` along `axis` (unit) for `length_m`.
    Cylinder {
        base_m: Vec3,
        axis: Vec3,
        length_m: f64,
        radius_m: f64,
    },
    Sphere {
        centre_m: Vec3,
        radius_m: f64,
    },
    /// All points within `radius_m` of the segment from `a_m` to `b_m`.
    Capsule {
        a_m: Vec3,
        b_m: Vec3,
        radius_m: f64,
    },
    /// A closed triangle mesh read from a file, as its voxel solid in the
    /// mesh's own frame (`mesh::voxel::Solid`: every voxel the mesh
    /// encloses or passes through, grown by any padding), placed in the
    /// parent frame: a point `p` is inside when `rotation^T (p -
    /// translation_m)` is inside the solid. The only shape that need not
    /// be convex.
    Mesh {
        solid: std::sync::Arc<crate::mesh::voxel::Solid>,
        rotation: Mat3,
        translation_m: Vec3,
    },
}

/// A static obstacle (wall, table, pillar): P_O = 1 for every cell whose
/// centre lies inside it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Obstacle {
    pub name: String,
    pub shape: Shape,
    #[serde(skip)]
    pub span: Option<Span>,
}

// ---------------------------------------------------------------------------
// Occupancy (the human operator's prior)
// ---------------------------------------------------------------------------

/// One source of obstacle probability per cell centre. Several sources
/// combine as independent events: `1 - prod(1 - p)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Occupancy {
    pub name: String,
    pub peak: f64,
    pub distribution: Distribution,
    /// Only cells whose centre z lies in `[lo, hi]` get a value.
    pub height_m: Option<(f64, f64)>,
    /// The thickness of the body this source describes along a line of
    /// sight (a person: about 30 cm): the correlation length lambda of the
    /// consistent model, whose attenuation is `-ln(1 - p) / lambda`.
    pub thickness_m: f64,
    /// Where the thickness was written; `None` when it is the default.
    #[serde(skip)]
    pub thickness_span: Option<Span>,
    #[serde(skip)]
    pub span: Option<Span>,
}

/// The thickness of an occupancy source that does not declare one: a
/// person's body along a line of sight.
pub const DEFAULT_OCCUPANCY_THICKNESS_M: f64 = 0.30;

/// The slice width of a presence sensor that does not declare one, under
/// the consistent model: the depth resolution of the paper's depth sensor,
/// so that both kinds of sensor are compared on slices of the same width.
/// (The paper's model takes the cell side, as it always did.)
pub const DEFAULT_PRESENCE_SLICE_M: f64 = 0.02;

/// The shape of an occupancy source; every variant yields a value in
/// `[0, peak]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Distribution {
    /// `peak` everywhere in the work cell.
    Uniform,
    /// `peak` inside the shape, 0 outside.
    Inside { shape: Shape },
    /// `peak` on the peak region (an axis-aligned box, possibly a single
    /// point), falling linearly to 0 at the work-cell boundary along the ray
    /// from the nearest peak point through the cell centre. Only the axes
    /// with `axes[a] == true` take part (the paper's human: x and y).
    Linear {
        peak_min_m: Vec3,
        peak_max_m: Vec3,
        axes: [bool; 3],
    },
    /// `peak * exp(-0.5 * sum(((x - mean) / sigma)^2))` over the axes whose
    /// sigma is given.
    Gaussian {
        mean_m: Vec3,
        sigma_m: [Option<f64>; 3],
    },
}

// ---------------------------------------------------------------------------
// Robot
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    X,
    Y,
    Z,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// One elementary transform of a kinematic chain. The checker lowers DH
/// tables (standard or modified) to this form, so lowering knows only one
/// representation.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Elementary {
    Translate {
        axis: Axis,
        m: f64,
    },
    Rotate {
        axis: Axis,
        rad: f64,
    },
    /// The joint variable `q[joint]` (plus `offset`): a rotation about
    /// `axis` for a revolute joint (radians), a translation along it for a
    /// prismatic one (metres).
    Joint {
        joint: usize,
        axis: Axis,
        offset: f64,
    },
    /// A fixed transform: the translation, then the rotation (a URDF
    /// joint's `origin`: `xyz`, then roll, pitch, yaw about the parent's
    /// fixed x, y, z axes).
    Origin {
        translation_m: Vec3,
        rotation: Mat3,
    },
    /// The joint variable about (revolute) or along (prismatic) a unit axis
    /// of the current frame, scaled and offset: `multiplier * q[joint] +
    /// offset` (a URDF joint's `axis`, and `mimic` for a joint that follows
    /// another).
    JointAxis {
        joint: usize,
        axis: Vec3,
        multiplier: f64,
        offset: f64,
        /// How this joint moves (a mimic joint may move otherwise than the
        /// joint it follows).
        kind: JointKind,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Inclusive range, radians or metres.
    pub range: (f64, f64),
    #[serde(skip)]
    pub span: Option<Span>,
}

/// The body attached to the chain.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Body {
    /// A capsule or cylinder from the origin of `from_frame` to the origin
    /// of `to_frame` (frames are numbered 0 = base, i = after joint i).
    Segment {
        from_frame: usize,
        to_frame: usize,
        radius_m: f64,
        capsule: bool,
    },
    /// A shape given in the coordinates of `frame`.
    Attached { frame: usize, shape: Shape },
}

/// How configurations are sampled to estimate P_R.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Sampling {
    /// `counts[j]` values per joint at the centres of equal sub-ranges:
    /// `lo + (i + 0.5) * (hi - lo) / counts[j]`.
    Grid { counts: Vec<usize> },
    /// The first `n` points of the Halton sequence (bases 2, 3, 5, ...),
    /// skipping the point at the origin, scaled to the joint ranges.
    Halton { n: usize },
    /// Explicit task configurations, one value per joint each.
    List { configs: Vec<Vec<f64>> },
}

/// A robot read from a URDF file: the file and what came from it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UrdfSource {
    /// The path as the scenario writes it.
    pub path: String,
    /// The path read.
    #[serde(skip)]
    pub resolved: String,
    /// The robot's name in the file.
    pub robot_name: String,
    /// The links, by frame: `links[i]` is frame i's link.
    pub links: Vec<String>,
    /// Every joint of the file, as the file gives it.
    pub joints: Vec<UrdfJoint>,
    /// The mesh files the collision geometry names, as resolved.
    pub meshes: Vec<String>,
    /// Collision meshes that were read and visual meshes that were missing
    /// (not an error: only the collision geometry counts).
    pub missing_visual: usize,
}

/// A joint as a URDF file declares it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UrdfJoint {
    pub name: String,
    /// `revolute`, `continuous`, `prismatic`, `fixed`.
    pub kind: String,
    /// The file's limits (radians or metres); `None` for fixed and
    /// continuous joints.
    pub limits: Option<(f64, f64)>,
    /// The joint it follows (`mimic`).
    pub mimic: Option<String>,
}

/// Timed configurations of what the robot does: each configuration stands
/// for the time from halfway since the previous one to halfway to the
/// next (the first and the last for half their interval), so its weight
/// is its share of the cycle. `share` is the task's share of the robot's
/// time beside the uniform `sampling` (1 when the task is all it does).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Task {
    pub path: String,
    pub configs: Vec<Vec<f64>>,
    /// Sum to 1.
    pub weights: Vec<f64>,
    pub share: f64,
    pub duration_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Robot {
    pub name: String,
    /// Pose of the base frame in the world.
    pub base_position_m: Vec3,
    pub base_rotation: Mat3,
    pub joints: Vec<Joint>,
    /// Frame `i` (i >= 1) is frame `parent(i)` times `frames[i - 1]`, the
    /// list of elementary transforms from the parent frame to frame i.
    pub frames: Vec<Vec<Elementary>>,
    /// The parent frame of each frame i >= 1 (`parents[i - 1] < i`), for a
    /// tree (a URDF's links); empty for a chain, where frame i's parent is
    /// frame i - 1.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub parents: Vec<usize>,
    /// Where the robot was read from, when it came from a URDF file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub urdf: Option<UrdfSource>,
    /// The timed configurations of a task, when the scenario gives one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub task: Option<Task>,
    pub bodies: Vec<Body>,
    /// Every body is inflated by this much.
    pub padding_m: f64,
    /// The time the robot takes to stop once a sensor trips (ISO 13855's
    /// t2), for the safety distances of scanners and light curtains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopping_s: Option<f64>,
    pub sampling: Sampling,
    /// The thickness of the robot's links along a line of sight: the
    /// correlation length of its attenuation in the consistent model. By
    /// default the mean thickness of its bodies, padding included
    /// (`Robot::mean_body_thickness_m`).
    pub thickness_m: f64,
    /// Where the thickness was written; `None` when it is the default.
    #[serde(skip)]
    pub thickness_span: Option<Span>,
    /// `mounted on`: the static obstacles (indices into
    /// `Scenario::obstacles`) the robot stands on. A body that meets them in
    /// every sampled configuration is fastened to them: that contact is not
    /// a collision (see `lower::robot::sample_contacts`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub mounted_on: Vec<usize>,
    #[serde(skip)]
    pub span: Option<Span>,
}

// ---------------------------------------------------------------------------
// Placement parameters and linear expressions
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Dimension {
    /// A pure number (for example a position in [0, 1] along a circle).
    None,
    /// Metres.
    Length,
    /// Radians.
    Angle,
    /// Seconds (response and stopping times).
    Time,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Param {
    pub name: String,
    pub dimension: Dimension,
    /// SI bounds and start value.
    pub lower: f64,
    pub upper: f64,
    pub start: f64,
    /// The unit the user wrote the bounds in ("cm", "deg", "" for none);
    /// results are reported in it.
    pub display_unit: String,
    #[serde(skip)]
    pub span: Option<Span>,
}

/// An affine function of the parameters, in SI units: `constant + sum(coef * s[param])`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Affine {
    pub constant: f64,
    pub terms: Vec<(usize, f64)>,
}

impl Affine {
    /// The constant 0 (no parameter, no offset).
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty() && self.constant == 0.0
    }

    pub fn constant(c: f64) -> Self {
        Affine {
            constant: c,
            terms: Vec::new(),
        }
    }
    pub fn param(index: usize) -> Self {
        Affine {
            constant: 0.0,
            terms: vec![(index, 1.0)],
        }
    }
    pub fn eval(&self, s: &[f64]) -> f64 {
        self.terms
            .iter()
            .fold(self.constant, |acc, &(i, c)| acc + c * s[i])
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintKind {
    /// `coeffs . s <= rhs`
    LessEq,
    /// `coeffs . s == rhs`
    Equal,
}

/// A linear constraint over the parameters, SI units, dense coefficients
/// (one per parameter, in declaration order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Constraint {
    pub coeffs: Vec<f64>,
    pub rhs: f64,
    pub kind: ConstraintKind,
    /// The constraint as written, for messages.
    pub text: String,
    #[serde(skip)]
    pub span: Option<Span>,
}

// ---------------------------------------------------------------------------
// Sensors
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    Depth,
    Presence,
}

/// Where the focal centre is, as a function of the parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Mount {
    /// A point whose coordinates are affine in s (a fixed point, or a point
    /// on a rectangle of a wall with two parameter coordinates).
    Point { coords: [Affine; 3] },
    /// A point on a circle or arc: `centre + radius * (cos t * u + sin t * v)`
    /// with `t = from + at * (to - from)`, `u` the start direction, `v =
    /// normal x u`. `at` is normally a parameter in [0, 1]. The centre is
    /// affine in s (metres): fixed, or carried by a linear axis.
    Circle {
        centre: [Affine; 3],
        radius_m: f64,
        normal: Vec3,
        start_dir: Vec3,
        from_rad: f64,
        to_rad: f64,
        at: Affine,
    },
    /// A point `origin + a * u + b * v` on a rectangle spanned by the unit
    /// vectors `u`, `v`; `a` and `b` are lengths (affine in s).
    Rectangle {
        origin_m: Vec3,
        u: Vec3,
        v: Vec3,
        a: Affine,
        b: Affine,
    },
}

/// How the optical axis (+z of the sensor frame) is chosen.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Orientation {
    /// Optical axis towards `target_m`; image x to the right of `up`.
    LookAt { target_m: Vec3, up: Vec3 },
    /// The optical axis towards a target that moves with the parameters
    /// (an aim point to optimise); metres, affine in s.
    LookAtMoving { target: [Affine; 3], up: Vec3 },
    /// A fixed optical axis direction (unit) and up hint.
    Direction { dir: Vec3, up: Vec3 },
    /// A pan-tilt-roll bracket (radians, affine in s): the sensor frame is
    /// `Rz(pan) Ry(-tilt) Rx(roll)` of the frame looking along +x with the
    /// image's left along +y and its up along +z. So pan turns about the
    /// world's z axis from +x, tilt raises the axis above the horizontal,
    /// roll turns the image about the optical axis (raising its left
    /// side), and every angle keeps its meaning at any tilt: looking
    /// straight down, pan still turns the image.
    PanTilt {
        pan: Affine,
        tilt: Affine,
        #[serde(skip_serializing_if = "Affine::is_zero")]
        roll: Affine,
    },
}

/// How a sensor's pixels make their rays (docs/model.md section 3).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Projection {
    /// A pinhole camera: `width x height` pixels spanning the fields of view
    /// `fov_h_rad x fov_v_rad`, all rays through the focal centre.
    #[default]
    Pinhole,
    /// A laser scanner's fan: `width` beams spread evenly over the angular
    /// range `fov_h_rad` (up to a full turn), symmetric about the optical
    /// axis, turning about the image's up axis; one image row per scan
    /// plane, at these elevations above the optical axis (radians); each
    /// plane `fov_v_rad` high (the beam's height as an angle).
    Fan { elevations_rad: Vec<f64> },
    /// A light curtain or grid: `width` parallel beams along the optical
    /// axis, from points spread evenly over `length_m` along the image's up
    /// direction from the mount (the emitter's first beam), each
    /// `thickness_m` across; the receiver is at the far end of the range.
    /// Presence only, one row.
    Parallel { length_m: f64, thickness_m: f64 },
}

impl Projection {
    pub fn is_pinhole(&self) -> bool {
        matches!(self, Projection::Pinhole)
    }

    /// The word results and messages use: `pinhole`, `fan`, `parallel`.
    pub fn word(&self) -> &'static str {
        match self {
            Projection::Pinhole => "pinhole",
            Projection::Fan { .. } => "fan",
            Projection::Parallel { .. } => "parallel",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensor {
    pub name: String,
    pub kind: SensorKind,
    /// How the pixels make rays; `width_px x height_px` is the number of
    /// beams by the number of scan planes for a fan, and of beams by 1 for
    /// parallel beams.
    #[serde(skip_serializing_if = "Projection::is_pinhole")]
    pub projection: Projection,
    pub width_px: u32,
    pub height_px: u32,
    /// Full horizontal and vertical fields of view, each in (0, pi), of a
    /// pinhole; a fan's angular range (up to 2 pi) and beam height; unused
    /// (0) for parallel beams.
    pub fov_h_rad: f64,
    pub fov_v_rad: f64,
    /// [rho_min, rho_max): required for depth sensors, optional for presence.
    pub range_m: Option<(f64, f64)>,
    /// Depth resolution (depth sensors).
    pub resolution_m: Option<f64>,
    /// How the slices widen with depth, a fraction of the depth (0: every
    /// slice `slice_m` wide; docs/model.md section 3, depth noise).
    #[serde(skip_serializing_if = "is_zero_f64")]
    pub slice_growth: f64,
    /// The sensor's response time t1 for ISO 13855's minimum distance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub response_s: Option<f64>,
    /// The smallest object the sensor detects for sure (ISO 13855's d).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detection_m: Option<f64>,
    /// Width of a depth slice: the resolution for a depth sensor; for a
    /// presence sensor the declared width, else `DEFAULT_PRESENCE_SLICE_M`
    /// under the consistent model and the cell side under the paper's.
    pub slice_m: f64,
    /// Whether the slice width was written in the scenario.
    pub slice_declared: bool,
    /// k x k sub-rays per pixel (1 = the central ray only).
    pub subrays: u32,
    pub mount: Mount,
    pub orientation: Orientation,
    /// The preset the sensor was declared from, if any.
    pub preset: Option<String>,
    /// Where the sensor's name is written (the label of diagnostics about
    /// the whole sensor).
    #[serde(skip)]
    pub span: Option<Span>,
}

// ---------------------------------------------------------------------------
// Objective and solver
// ---------------------------------------------------------------------------

/// Which model of the cost J is evaluated (docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    /// The resolution-consistent model: occupancy as attenuation along the
    /// line of sight, chord lengths in every incidence entry, slices by
    /// optical depth, the chord-weighted mean back to cells, partly seen
    /// cells by their volume fraction in view, conservative rasterisation
    /// of static obstacles. The default.
    Consistent,
    /// The paper's model read literally, with its aggregation
    /// (`Objective::aggregate`): kept for comparison and for the paper's
    /// snapshots.
    Paper,
}

/// How a sensor's slice probabilities return to a cell crossed by several
/// rays under the paper's model (docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Aggregate {
    /// The paper's [19]: `1 - prod(1 - P(S))` over every slice holding the cell.
    Union,
    /// The mean of `P(S)` over the slices holding the cell.
    Mean,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Objective {
    /// Weight of the unobserved-obstacle term (paper: 14).
    pub k: f64,
    /// Cells with P_R > 1 - eps get weight 0.
    pub eps: f64,
    /// Divide J by N.
    pub scale_by_n: bool,
    /// Focal centres closer than this are penalised (0 = no penalty).
    pub separation_m: f64,
    pub separation_weight: f64,
    pub model: Model,
    /// The aggregation of the paper's model (unused by the consistent one).
    pub aggregate: Aggregate,
    /// `safety constrain`: J adds `safety_weight * sum shortfall^2` (metres)
    /// of ISO 13855's distances; 0 (`safety warn`, the default) only
    /// reports them.
    #[serde(skip_serializing_if = "is_zero_f64")]
    pub safety_weight: f64,
    /// How the operating conditions' J combine (unused without conditions).
    #[serde(skip_serializing_if = "ConditionObjective::is_mean")]
    pub conditions: ConditionObjective,
    /// Where `model` was written; `None` for the default or an override.
    #[serde(skip)]
    pub model_span: Option<Span>,
    #[serde(skip)]
    pub span: Option<Span>,
}

impl Objective {
    /// The model's name as results print it: `consistent`, `paper (union)`
    /// or `paper (mean)`.
    pub fn model_label(&self) -> &'static str {
        self.model_info().label()
    }

    /// The model as results serialise it.
    pub fn model_info(&self) -> ModelInfo {
        ModelInfo {
            name: self.model,
            aggregate: (self.model == Model::Paper).then_some(self.aggregate),
        }
    }
}

/// The model of a result, for JSON: `{"name": "consistent"}` or
/// `{"name": "paper", "aggregate": "union"}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ModelInfo {
    pub name: Model,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aggregate: Option<Aggregate>,
}

impl ModelInfo {
    /// `consistent`, `paper (union)` or `paper (mean)`.
    pub fn label(&self) -> &'static str {
        match (self.name, self.aggregate) {
            (Model::Consistent, _) => "consistent",
            (Model::Paper, Some(Aggregate::Mean)) => "paper (mean)",
            (Model::Paper, _) => "paper (union)",
        }
    }
}

impl Default for Objective {
    fn default() -> Self {
        Objective {
            k: 1.0,
            eps: 0.01,
            scale_by_n: true,
            separation_m: 0.0,
            separation_weight: 1.0,
            model: Model::Consistent,
            aggregate: Aggregate::Union,
            safety_weight: 0.0,
            conditions: ConditionObjective::Mean,
            model_span: None,
            span: None,
        }
    }
}

/// The penalty weight of `safety constrain`, per square metre of shortfall:
/// 10 cm short adds 1 to J, far more than any placement's J (a share of
/// the robot-weighted volume, at most 1 + k).
pub const DEFAULT_SAFETY_WEIGHT: f64 = 100.0;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SolverSettings {
    /// Stop when the mesh size (in parameter units scaled by their bounds)
    /// falls below this.
    pub mesh_tolerance: f64,
    /// Evaluation budget (cache hits apart).
    pub max_evaluations: usize,
    /// `global on|off` (None: auto), docs/solver.md.
    pub global: Option<bool>,
    /// `samples N`: the global phase's sample size (None: its default).
    pub samples: Option<usize>,
    /// `starts N`: the number of local searches (None: the default).
    pub starts: Option<usize>,
    /// `coarse on|off` (None: auto).
    pub coarse: Option<bool>,
    #[serde(skip)]
    pub span: Option<Span>,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            mesh_tolerance: 0.01,
            max_evaluations: 2000,
            global: None,
            samples: None,
            starts: None,
            coarse: None,
            span: None,
        }
    }
}

impl Scenario {
    /// Start values of the parameters, in declaration order.
    pub fn start(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.start).collect()
    }

    /// Index of a parameter by name.
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// The unit a constraint row's amounts are reported in: the display
    /// unit of its first parameter (every term of a row has one dimension).
    pub fn row_unit(&self, coeffs: &[f64]) -> &str {
        coeffs
            .iter()
            .position(|&a| a != 0.0)
            .and_then(|i| self.params.get(i))
            .map_or("", |p| p.display_unit.as_str())
    }

    /// Index of a sensor by name.
    pub fn sensor_index(&self, name: &str) -> Option<usize> {
        self.sensors.iter().position(|s| s.name == name)
    }
}

// ---------------------------------------------------------------------------
// Overrides for quick coarse runs
// ---------------------------------------------------------------------------

/// Coarse images divide each side by this (example C at full resolution:
/// 320 x 240 coarse images took 590 evaluations of 75 ms, 160 x 120 ones
/// 845 of 25 ms, for the same J).
pub const COARSE_IMAGE_DIVISOR: u32 = 4;
/// Coarse images keep at least this many pixels a side.
pub const COARSE_IMAGE_MIN_PX: u32 = 8;

impl Scenario {
    /// The same scenario with another cell side (`--cell-size`). Under the
    /// paper's model, presence sensors whose slice width defaulted to the
    /// cell side follow it (the consistent model's slices are lengths of
    /// the world and do not move).
    pub fn with_cell_size(mut self, cell_m: f64) -> Self {
        self.workcell.cell_m = cell_m;
        if self.objective.model == Model::Paper {
            for sensor in &mut self.sensors {
                if sensor.kind == SensorKind::Presence && !sensor.slice_declared {
                    sensor.slice_m = cell_m;
                }
            }
        }
        self
    }

    /// The same scenario at a coarser resolution (the first level of
    /// `cellc solve`'s coarse-to-fine, and `cellc report`'s searches):
    /// cells of `cell_m`, and every sensor's image `image`, or by default
    /// each side divided by `COARSE_IMAGE_DIVISOR` (at least
    /// `COARSE_IMAGE_MIN_PX` pixels, or the side itself when smaller).
    /// Only cameras: a scanner's or light curtain's beams are physical (its
    /// step or spacing, hence its detection capability and its safety
    /// distance, follow from them) and stay.
    pub fn coarsened(self, cell_m: f64, image: Option<(u32, u32)>) -> Self {
        let mut coarse = self.with_cell_size(cell_m);
        for sensor in coarse
            .sensors
            .iter_mut()
            .filter(|s| s.projection.is_pinhole())
        {
            (sensor.width_px, sensor.height_px) = image.unwrap_or_else(|| {
                let side = |px: u32| {
                    px.div_ceil(COARSE_IMAGE_DIVISOR)
                        .max(COARSE_IMAGE_MIN_PX.min(px))
                };
                (side(sensor.width_px), side(sensor.height_px))
            });
        }
        coarse
    }

    /// Operating condition `c` as a scenario of its own: the shared parts,
    /// with the condition's occupancy and robots, and no conditions.
    pub fn condition(&self, c: usize) -> Option<Scenario> {
        let condition = self.conditions.get(c)?;
        let mut plain = self.clone();
        plain.conditions = Vec::new();
        plain.occupancy = condition.occupancy.clone();
        plain.robots = condition.robots.clone();
        Some(plain)
    }

    /// The same scenario under another model (`--model`): presence sensors
    /// whose slice width was not declared take that model's default.
    pub fn with_model(mut self, model: Model, aggregate: Aggregate) -> Self {
        if (model, aggregate) != (self.objective.model, self.objective.aggregate) {
            self.objective.model_span = None;
        }
        self.objective.model = model;
        self.objective.aggregate = aggregate;
        for sensor in &mut self.sensors {
            if sensor.kind == SensorKind::Presence && !sensor.slice_declared {
                sensor.slice_m = default_presence_slice_m(model, self.workcell.cell_m);
            }
        }
        self
    }

    /// The same scenario with every camera's image resized (`--image-size`),
    /// the fields of view kept; scanners and light curtains keep their beams.
    pub fn with_image_size(mut self, width_px: u32, height_px: u32) -> Self {
        // Scanners and light curtains have beams, not images: their counts
        // are physical and stay.
        for sensor in self
            .sensors
            .iter_mut()
            .filter(|s| s.projection.is_pinhole())
        {
            sensor.width_px = width_px;
            sensor.height_px = height_px;
        }
        self
    }
}

/// The slice width of a presence sensor that declares none.
pub fn default_presence_slice_m(model: Model, cell_m: f64) -> f64 {
    match model {
        Model::Consistent => DEFAULT_PRESENCE_SLICE_M,
        Model::Paper => cell_m,
    }
}

impl Robot {
    /// The mean thickness of the robot's bodies, padding included: a
    /// segment's or sphere's diameter, a box's smallest side. The default
    /// of `thickness_m`; 0 for a robot without bodies.
    pub fn mean_body_thickness_m(bodies: &[Body], padding_m: f64) -> f64 {
        if bodies.is_empty() {
            return 0.0;
        }
        let thickness = |body: &Body| -> f64 {
            let core = match body {
                Body::Segment { radius_m, .. } => 2.0 * radius_m,
                Body::Attached { shape, .. } => match shape {
                    Shape::Box { half_extent_m, .. } => {
                        2.0 * half_extent_m.iter().copied().fold(f64::INFINITY, f64::min)
                    }
                    Shape::Cylinder { radius_m, .. }
                    | Shape::Sphere { radius_m, .. }
                    | Shape::Capsule { radius_m, .. } => 2.0 * radius_m,
                    // A mesh link's padding is in its solid already.
                    Shape::Mesh { solid, .. } => {
                        return solid.typical_thickness_m();
                    }
                },
            };
            core + 2.0 * padding_m
        };
        bodies.iter().map(thickness).sum::<f64>() / bodies.len() as f64
    }
}

impl Sensor {
    /// Indices of the parameters this sensor's pose depends on, sorted.
    /// Two evaluations that agree on these give the same sensor pose, which
    /// is what the per-sensor cache relies on.
    pub fn params_used(&self) -> Vec<usize> {
        let mut used = self.mount.params_used();
        if let Orientation::LookAtMoving { target, .. } = &self.orientation {
            used.extend(target.iter().flat_map(|a| a.terms.iter().map(|t| t.0)));
        }
        if let Orientation::PanTilt { pan, tilt, roll } = &self.orientation {
            used.extend(
                pan.terms
                    .iter()
                    .chain(&tilt.terms)
                    .chain(&roll.terms)
                    .map(|t| t.0),
            );
        }
        used.sort_unstable();
        used.dedup();
        used
    }
}

impl Mount {
    /// A circle's centre when it does not move with the parameters.
    pub fn fixed_circle_centre(&self) -> Option<Vec3> {
        match self {
            Mount::Circle { centre, .. } if centre.iter().all(|a| a.terms.is_empty()) => {
                Some(centre.each_ref().map(|a| a.constant))
            }
            _ => None,
        }
    }

    /// Indices of the parameters the focal centre depends on, sorted.
    pub fn params_used(&self) -> Vec<usize> {
        let mut used = Vec::new();
        let mut add = |a: &Affine| used.extend(a.terms.iter().map(|t| t.0));
        match self {
            Mount::Point { coords } => coords.iter().for_each(&mut add),
            Mount::Circle { at, centre, .. } => {
                add(at);
                centre.iter().for_each(&mut add);
            }
            Mount::Rectangle { a, b, .. } => {
                add(a);
                add(b);
            }
        }
        used.sort_unstable();
        used.dedup();
        used
    }
}

fn is_zero_f64(v: &f64) -> bool {
    *v == 0.0
}
