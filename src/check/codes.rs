//! Stage 2: the stable codes of every diagnostic the front end emits, with a
//! one-line summary each (docs/diagnostics.md has the long form; a test
//! keeps the two in step).

pub const IO: &str = "cell::check::io";
pub const NOT_UTF8: &str = "cell::syntax::not_utf8";
pub const TOO_LARGE_FILE: &str = "cell::syntax::file_too_large";
pub const USE_FAILED: &str = "cell::check::use_failed";
pub const MISSING_WORKCELL: &str = "cell::check::missing_workcell";
pub const UNKNOWN_NAME: &str = "cell::check::unknown_name";
pub const DUPLICATE_NAME: &str = "cell::check::duplicate_name";
pub const DUPLICATE_FIELD: &str = "cell::check::duplicate_field";
pub const MISSING_FIELD: &str = "cell::check::missing_field";
pub const NOT_APPLICABLE: &str = "cell::check::not_applicable";
pub const MISSING_UNIT: &str = "cell::check::missing_unit";
pub const WRONG_UNIT: &str = "cell::check::wrong_unit";
pub const UNKNOWN_UNIT: &str = crate::syntax::UNKNOWN_UNIT;
pub const BAD_NUMBER: &str = "cell::check::bad_number";
pub const PROBABILITY_RANGE: &str = "cell::check::probability_range";
pub const NON_POSITIVE: &str = "cell::check::non_positive";
pub const FOV_RANGE: &str = "cell::check::fov_range";
pub const RANGE_ORDER: &str = "cell::check::range_order";
pub const RESOLUTION_TOO_LARGE: &str = "cell::check::resolution_too_large";
pub const BAD_VECTOR: &str = "cell::check::bad_vector";
pub const UNKNOWN_PARAM: &str = "cell::check::unknown_param";
pub const UNUSED_PARAM: &str = "cell::check::unused_param";
pub const START_OUT_OF_BOUNDS: &str = "cell::check::start_out_of_bounds";
pub const START_VIOLATES_CONSTRAINT: &str = "cell::check::start_violates_constraint";
pub const INFEASIBLE_CONSTRAINTS: &str = "cell::check::infeasible_constraints";
pub const CONSTANT_CONSTRAINT: &str = "cell::check::constant_constraint";
pub const DH_JOINT_MISMATCH: &str = "cell::check::dh_joint_mismatch";
pub const UNKNOWN_FRAME: &str = "cell::check::unknown_frame";
pub const SAMPLE_MISMATCH: &str = "cell::check::sample_mismatch";
pub const MOUNT_IN_OBSTACLE: &str = "cell::check::mount_in_obstacle";
pub const GRID_TOO_LARGE: &str = "cell::check::grid_too_large";
pub const SAMPLES_IN_OBSTACLE: &str = "cell::check::samples_in_obstacle";
pub const NO_FREE_SAMPLE: &str = "cell::check::no_free_sample";
pub const MOUNTING_NOT_TOUCHED: &str = "cell::check::mounting_not_touched";
pub const LOOK_AT_MOUNT: &str = "cell::check::look_at_mount";
pub const SENSOR_SEES_NOTHING: &str = "cell::check::sensor_sees_nothing";
pub const OUTSIDE_WORKCELL: &str = "cell::check::outside_workcell";
pub const NO_ROBOT: &str = "cell::check::no_robot";
pub const ZERO_WEIGHT: &str = "cell::check::zero_weight";
pub const MESH_UNREADABLE: &str = "cell::check::mesh_unreadable";
pub const MESH_NOT_CLOSED: &str = "cell::check::mesh_not_closed";
pub const URDF_UNREADABLE: &str = "cell::check::urdf_unreadable";
pub const URDF_UNSUPPORTED: &str = "cell::check::urdf_unsupported";
pub const TASK_FILE: &str = "cell::check::task_file";

/// Every code with its summary, in the order of docs/diagnostics.md.
pub const ALL: &[(&str, &str)] = &[
    (PARSE, "the text does not follow the grammar"),
    (NOT_UTF8, "the file is not UTF-8 text"),
    (TOO_LARGE_FILE, "the file is larger than cellc reads"),
    (IO, "the file cannot be read"),
    (
        USE_FAILED,
        "a `use`d file cannot be read, or `use`s form a cycle",
    ),
    (MISSING_WORKCELL, "no `workcell` item"),
    (UNKNOWN_NAME, "a name (preset, joint) that is not declared"),
    (DUPLICATE_NAME, "a name declared twice"),
    (DUPLICATE_FIELD, "a field written twice in one block"),
    (MISSING_FIELD, "a required field is missing"),
    (NOT_APPLICABLE, "a field that does not apply here"),
    (
        MISSING_UNIT,
        "a bare number where a length or angle is expected",
    ),
    (WRONG_UNIT, "a unit of the wrong dimension"),
    (UNKNOWN_UNIT, "a unit cellc does not know"),
    (
        BAD_NUMBER,
        "a number that is not finite or not a valid count",
    ),
    (PROBABILITY_RANGE, "a probability outside [0, 1]"),
    (NON_POSITIVE, "a size or count that must be positive"),
    (FOV_RANGE, "a field of view of 180 degrees or more"),
    (
        RANGE_ORDER,
        "a range whose minimum is not below its maximum",
    ),
    (
        RESOLUTION_TOO_LARGE,
        "a depth resolution larger than the range",
    ),
    (
        BAD_VECTOR,
        "a zero direction, or two directions that are parallel",
    ),
    (UNKNOWN_PARAM, "a parameter used but not declared"),
    (
        UNUSED_PARAM,
        "a parameter declared and never used (warning)",
    ),
    (START_OUT_OF_BOUNDS, "a start value outside its bounds"),
    (
        START_VIOLATES_CONSTRAINT,
        "the start point violates a constraint",
    ),
    (
        INFEASIBLE_CONSTRAINTS,
        "no parameter values satisfy the constraints and bounds",
    ),
    (
        CONSTANT_CONSTRAINT,
        "a constraint that mentions no parameter",
    ),
    (
        DH_JOINT_MISMATCH,
        "the chain's rows and the declared joints disagree",
    ),
    (
        UNKNOWN_FRAME,
        "a link attached to a frame the chain does not have",
    ),
    (SAMPLE_MISMATCH, "a sampling that does not fit the joints"),
    (
        MESH_UNREADABLE,
        "a mesh file that cannot be read or voxelised",
    ),
    (MESH_NOT_CLOSED, "a mesh that does not bound a solid"),
    (
        URDF_UNREADABLE,
        "a URDF file that cannot be read, or a `package://` path not found",
    ),
    (
        URDF_UNSUPPORTED,
        "a URDF construct cellc does not model (xacro, floating joints, loops)",
    ),
    (
        TASK_FILE,
        "a task file that cannot be read or does not fit the joints",
    ),
    (
        MOUNT_IN_OBSTACLE,
        "a mount that can put the sensor inside a static obstacle (warning; an error when it always does)",
    ),
    (
        LOOK_AT_MOUNT,
        "a `look at` target on the focal centre (an error for a fixed mount)",
    ),
    (
        SENSOR_SEES_NOTHING,
        "a sensor that can see no cell of the work cell (warning)",
    ),
    (
        OUTSIDE_WORKCELL,
        "an obstacle or occupancy source entirely outside the work cell (warning)",
    ),
    (NO_ROBOT, "no robot: every cell weighs 1 (warning)"),
    (
        ZERO_WEIGHT,
        "every cell's weight is 0, so J is 0 for every placement",
    ),
    (
        SAMPLES_IN_OBSTACLE,
        "some sampled robot configurations run into a static obstacle (warning)",
    ),
    (
        NO_FREE_SAMPLE,
        "every sampled robot configuration runs into a static obstacle",
    ),
    (
        MOUNTING_NOT_TOUCHED,
        "no link touches an obstacle the robot is `mounted on` (warning)",
    ),
    (GRID_TOO_LARGE, "the lowering would not fit in memory"),
];

pub const PARSE: &str = crate::syntax::PARSE_ERROR;
