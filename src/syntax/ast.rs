//! Stage 1 output: the spanned AST of one `.cell` file.
//!
//! The AST mirrors what was written, not what it means: numbers keep their
//! written unit (or its absence), names are plain strings, and nothing is
//! resolved or defaulted. Every node carries the byte span it came from so
//! that the checker can point at it. Blocks keep their statements in a list
//! in source order, so that the checker can report a field written twice.

use crate::ir::Span;

/// A value with the span of the source text it was read from.
#[derive(Debug, Clone, PartialEq)]
pub struct Spanned<T> {
    pub value: T,
    pub span: Span,
}

/// A number with its optional unit, as written: `170 cm`, `0.5`, `90deg`.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// The number as parsed; may be infinite for huge literals (the checker
    /// rejects those).
    pub number: f64,
    /// The number's text, for messages.
    pub number_text: String,
    pub unit: Option<Spanned<String>>,
    pub span: Span,
}

/// `(x, y, z)` or `(x, y)` where two coordinates are allowed.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuple {
    pub items: Vec<Quantity>,
    pub span: Span,
}

/// `lo .. hi`.
#[derive(Debug, Clone, PartialEq)]
pub struct Range {
    pub lo: Quantity,
    pub hi: Quantity,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

/// A direction: a signed axis (`z`, `-x`) or a vector of pure numbers.
#[derive(Debug, Clone, PartialEq)]
pub enum Direction {
    Axis {
        negative: bool,
        axis: Axis,
        span: Span,
    },
    Vector(Tuple),
}

impl Direction {
    pub fn span(&self) -> Span {
        match self {
            Direction::Axis { span, .. } => *span,
            Direction::Vector(t) => t.span,
        }
    }
}

/// One term of an affine expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Term {
    /// `2*a`: a pure coefficient times a parameter.
    Scaled {
        coef: Quantity,
        name: Spanned<String>,
    },
    /// `a`.
    Param(Spanned<String>),
    /// `10 cm`, `0.5`.
    Constant(Quantity),
}

/// `[+-] term ([+-] term)*`; each term with its sign (+1 or -1).
#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub terms: Vec<(f64, Term)>,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Comparison {
    LessEq,
    GreaterEq,
    Equal,
}

#[derive(Debug, Clone, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
    /// Spans of the blocks with a statement that did not parse: a field
    /// missing there may only be misspelt, so the checker does not report it.
    pub broken_blocks: Vec<Span>,
    /// Names of `param` items that did not parse.
    pub unparsed_params: Vec<String>,
}

// The AST is built once per file and read once: variant sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Use(Spanned<String>),
    Workcell(Workcell),
    Obstacle(Obstacle),
    Occupancy(Occupancy),
    Robot(Robot),
    Param(Param),
    Constraint(Constraint),
    Sensor(Sensor),
    Objective(Objective),
    Solver(Solver),
    Condition(Condition),
}

/// `condition NAME { weight W; operators A, B; robot R { ... } }`: an
/// operating condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    pub name: Spanned<String>,
    pub stmts: Vec<ConditionStmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ConditionStmt {
    Weight(Quantity, Span),
    /// The occupancy sources present (none for `operators none`).
    Operators(Vec<Spanned<String>>, Span),
    /// `robot NAME { sample ...; task ... }`: what the robot does in this
    /// condition (`Sample` and `Task` statements only).
    Robot {
        name: Spanned<String>,
        stmts: Vec<RobotStmt>,
        span: Span,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Workcell {
    pub name: Option<Spanned<String>>,
    pub stmts: Vec<WorkcellStmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum WorkcellStmt {
    Extent {
        axes: Vec<(Spanned<Axis>, Range)>,
        span: Span,
    },
    Cell(Quantity, Span),
}

#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    BoxFromTo {
        from: Tuple,
        to: Tuple,
        span: Span,
    },
    BoxCentre {
        centre: Tuple,
        size: Tuple,
        rotations: Vec<Rotation>,
        span: Span,
    },
    Cylinder {
        from: Tuple,
        to: Tuple,
        radius: Quantity,
        span: Span,
    },
    Sphere {
        centre: Tuple,
        radius: Quantity,
        span: Span,
    },
    Capsule {
        from: Tuple,
        to: Tuple,
        radius: Quantity,
        span: Span,
    },
    /// `mesh "fixture.stl" units mm at (x, y, z) rotate z 90 deg voxel 5 mm`.
    Mesh(MeshRef),
}

/// A mesh file placed in a frame: its own origin moved to `at` after the
/// rotations (about the parent's axes, in order).
#[derive(Debug, Clone, PartialEq)]
pub struct MeshRef {
    pub file: Spanned<String>,
    /// The file's length unit (`mm`, `cm`, `m`, `in`); metres when absent.
    pub units: Option<Spanned<String>>,
    pub at: Option<Tuple>,
    pub rotations: Vec<Rotation>,
    pub voxel: Option<Quantity>,
    pub span: Span,
}

impl Shape {
    pub fn span(&self) -> Span {
        match self {
            Shape::BoxFromTo { span, .. }
            | Shape::BoxCentre { span, .. }
            | Shape::Cylinder { span, .. }
            | Shape::Sphere { span, .. }
            | Shape::Capsule { span, .. } => *span,
            Shape::Mesh(m) => m.span,
        }
    }
}

/// `rotate z 30 deg`: rotations compose in the order written (each about
/// the parent frame's axis, applied after the previous ones).
#[derive(Debug, Clone, PartialEq)]
pub struct Rotation {
    pub axis: Axis,
    pub angle: Quantity,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    pub name: Spanned<String>,
    pub shapes: Vec<Shape>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Occupancy {
    pub name: Spanned<String>,
    pub stmts: Vec<OccupancyStmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum OccupancyStmt {
    Uniform {
        peak: Quantity,
        span: Span,
    },
    Inside {
        shape: Shape,
        peak: Quantity,
        span: Span,
    },
    LinearPoint {
        peak: Quantity,
        at: Tuple,
        span: Span,
    },
    LinearRegion {
        peak: Quantity,
        from: Tuple,
        to: Tuple,
        span: Span,
    },
    Gaussian {
        peak: Quantity,
        mean: Tuple,
        sigma: Tuple,
        span: Span,
    },
    Height(Range, Span),
    /// `thickness 30 cm`: the body's thickness along a line of sight.
    Thickness(Quantity, Span),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DhConvention {
    Standard,
    Modified,
}

/// `q1: a alpha d theta`.
#[derive(Debug, Clone, PartialEq)]
pub struct DhRow {
    pub joint: Spanned<String>,
    pub a: Quantity,
    pub alpha: Quantity,
    pub d: Quantity,
    pub theta: Quantity,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ElementaryValue {
    /// A joint variable, with an optional constant offset (`q1 + 90 deg`).
    Joint {
        name: Spanned<String>,
        offset: Option<(f64, Quantity)>,
    },
    Constant(Quantity),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Elementary {
    pub rotate: bool,
    pub axis: Axis,
    pub value: ElementaryValue,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ChainRow {
    pub frame: Spanned<String>,
    pub transforms: Vec<Elementary>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum LinkBody {
    Segment {
        capsule: bool,
        radius: Quantity,
    },
    Sphere {
        radius: Quantity,
        centre: Option<Tuple>,
    },
    Box {
        size: Tuple,
        centre: Option<Tuple>,
        rotations: Vec<Rotation>,
    },
    Mesh(MeshRef),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub frame: Spanned<String>,
    pub body: LinkBody,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct JointDecl {
    pub name: Spanned<String>,
    /// `in LOW .. HIGH`, or `at VALUE` (both ends the value).
    pub range: Range,
    /// Written as `at VALUE`.
    pub pinned: bool,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Sample {
    Grid(Vec<Spanned<String>>),
    Halton(Spanned<String>),
    List(Vec<Tuple>),
}

#[derive(Debug, Clone, PartialEq)]
pub enum RobotStmt {
    Base {
        at: Tuple,
        rotations: Vec<Rotation>,
        span: Span,
    },
    Dh {
        convention: DhConvention,
        rows: Vec<DhRow>,
        span: Span,
    },
    Chain {
        rows: Vec<ChainRow>,
        span: Span,
    },
    Links {
        links: Vec<Link>,
        span: Span,
    },
    Joints {
        joints: Vec<JointDecl>,
        span: Span,
    },
    Padding(Quantity, Span),
    Sample(Sample, Span),
    /// `thickness 14 cm`: the links' thickness along a line of sight.
    Thickness(Quantity, Span),
    /// `mounted on NAME, ...`: the static obstacles the robot stands on.
    Mounted {
        names: Vec<Spanned<String>>,
        span: Span,
    },
    /// `packages "DIR", ...`: where `package://` paths are looked for.
    Packages(Vec<Spanned<String>>, Span),
    /// `voxel 5 mm`: the voxel side of the mesh links.
    Voxel(Quantity, Span),
    /// The stopping time (ISO 13855's t2).
    Stopping(Quantity, Span),
    /// `task "cycle.csv" share 70%`.
    Task {
        file: Spanned<String>,
        share: Option<Quantity>,
        span: Span,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub name: Spanned<String>,
    /// `from urdf "FILE"`.
    pub urdf: Option<Spanned<String>>,
    pub stmts: Vec<RobotStmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    pub name: Spanned<String>,
    pub range: Range,
    pub start: Option<Quantity>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub lhs: Expr,
    pub cmp: Comparison,
    pub rhs: Expr,
    pub text: String,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorKind {
    Depth,
    Presence,
}

// The AST is built once per file and read once: variant sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Mount {
    Circle {
        centre: Centre,
        radius: Quantity,
        normal: Direction,
        start: Option<Direction>,
        span_angles: Option<(Quantity, Quantity)>,
        at: Expr,
    },
    Point([Expr; 3]),
    Rectangle {
        origin: Tuple,
        u: Direction,
        v: Direction,
        a: Expr,
        b: Expr,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub enum Look {
    At {
        target: Tuple,
        up: Option<Direction>,
    },
    /// `look at (EXPR, EXPR, EXPR)`: a target that moves with the
    /// parameters.
    AtMoving {
        target: [Expr; 3],
        up: Option<Direction>,
    },
    Along {
        dir: Direction,
        up: Option<Direction>,
    },
    PanTilt {
        pan: Expr,
        tilt: Expr,
        /// About the optical axis; 0 when absent.
        roll: Option<Expr>,
    },
}

// The AST is built once per file and read once: variant sizes do not matter.
#[allow(clippy::large_enum_variant)]
/// A circle mount's centre: a point, or one that moves with the parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum Centre {
    Fixed(Tuple),
    Moving([Expr; 3]),
}

// The AST is built once per file and read once: variant sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum SensorStmt {
    Preset(Spanned<String>, Span),
    Image {
        width: Spanned<String>,
        height: Spanned<String>,
        span: Span,
    },
    Fov {
        h: Quantity,
        v: Quantity,
        span: Span,
    },
    Range(Range, Span),
    /// The depth resolution, and how much the slices widen with depth, in
    /// percent of it (`resolution 11 mm + 0.1 %`).
    Resolution(Quantity, Option<Spanned<String>>, Span),
    Slice(Quantity, Span),
    /// A laser scanner's fan: angular range, step, beam height, the scan
    /// planes' elevations.
    Scan {
        range: Option<Quantity>,
        step: Option<Quantity>,
        beam: Option<Quantity>,
        planes: Option<Vec<Quantity>>,
        span: Span,
    },
    /// A light curtain's parallel beams: the emitter's length, the beam
    /// spacing, the beams' thickness.
    Beams {
        length: Option<Quantity>,
        spacing: Option<Quantity>,
        beam: Option<Quantity>,
        span: Span,
    },
    /// ISO 13855's t1.
    Response(Quantity, Span),
    /// ISO 13855's d.
    Detects(Quantity, Span),
    Subrays(Spanned<String>, Span),
    Mount(Mount, Span),
    Look(Look, Span),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    pub name: Spanned<String>,
    pub kind: Spanned<SensorKind>,
    pub stmts: Vec<SensorStmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ObjectiveStmt {
    K(Quantity, Span),
    Eps(Quantity, Span),
    Scale {
        by_n: bool,
        span: Span,
    },
    Separation {
        distance: Quantity,
        weight: Option<Quantity>,
        span: Span,
    },
    Aggregate {
        mean: bool,
        span: Span,
    },
    /// `model consistent` or `model paper`.
    Model {
        paper: bool,
        span: Span,
    },
    /// `safety warn` or `safety constrain [weight W]`.
    Safety {
        constrain: bool,
        weight: Option<Quantity>,
        span: Span,
    },
    /// `conditions mean`, `conditions worst` or `conditions cvar A`.
    Conditions {
        how: Spanned<String>,
        level: Option<Quantity>,
        span: Span,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    pub stmts: Vec<ObjectiveStmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum SolverStmt {
    MeshTolerance(Quantity, Span),
    Evaluations(Spanned<String>, Span),
    /// `global auto|on|off`.
    Global(Spanned<String>, Span),
    Samples(Spanned<String>, Span),
    Starts(Spanned<String>, Span),
    /// `coarse auto|on|off`.
    Coarse(Spanned<String>, Span),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Solver {
    pub stmts: Vec<SolverStmt>,
    pub span: Span,
}
