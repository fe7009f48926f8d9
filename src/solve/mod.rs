//! Stage 5: the linearly constrained derivative-free search for the placement s*.
//!
//! The solver is generic over the objective: it knows nothing of cells or
//! sensors, only a function `f(s)` that may be expensive, a box of bounds and
//! a polytope `A s <= b, A_eq s = b_eq`. It is a generating-set search (Kolda,
//! Lewis and Torczon 2003, 2006) with:
//!
//! - parameters scaled by their bounds (one mesh size fits all), equalities
//!   eliminated by searching in their null space (`space`);
//! - poll directions that generate the tangent cone of the nearly active
//!   constraints, so that the search slides along a face (`directions`);
//! - a quadratic-model search step before each poll, minimised with clarabel
//!   over the polytope intersected with a trust ball (`model`);
//! - a cache (no point is evaluated twice), complete polls evaluated in
//!   parallel and reduced in a fixed order, multi-start, and checkpoints that
//!   resume to the same continuation (`engine`, `cache`, `checkpoint`).
//!
//! Every point handed to the objective satisfies the constraints: steps are
//! clipped to the polytope by an exact ratio test, and a guard re-checks each
//! point against the original rows before it is evaluated.

pub mod analytic;
mod cache;
pub mod checkpoint;
mod design;
mod directions;
mod engine;
mod model;
pub mod multimodal;
mod space;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use serde::{Deserialize, Serialize};

use crate::polytope::{Polytope, RowOrigin, Violation};

pub use checkpoint::{Checkpoint, digest};

/// The function to minimise. `Sync` because a poll evaluates several points
/// at once on a thread pool. An `Err` marks the point as failed: it counts as
/// an evaluation, never becomes the incumbent, and the search goes on.
pub trait Objective: Sync {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String>;
}

/// Any `Fn(&[f64]) -> f64` is an objective (handy for analytic problems).
impl<F: Fn(&[f64]) -> f64 + Sync> Objective for F {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        Ok(self(s))
    }
}

/// The problem: bounds, start, and the feasible polytope (bounds included as
/// rows, as `Polytope::from_scenario` builds it). The scale of parameter i
/// is `upper[i] - lower[i]`; a parameter with `lower == upper` is fixed.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Parameter names, for messages only.
    pub names: Vec<String>,
    /// For messages only: per parameter, the unit values are shown in and
    /// the factor from problem units to it (`("cm", 100.0)`); values are
    /// shown as they are when empty.
    pub display_units: Vec<(String, f64)>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub start: Vec<f64>,
    pub polytope: Polytope,
}

impl Problem {
    /// A problem over a box with extra rows `a . s <= b` (the bound rows are
    /// added here, in the order `Polytope::from_scenario` uses).
    pub fn in_box(
        lower: Vec<f64>,
        upper: Vec<f64>,
        start: Vec<f64>,
        rows: &[(Vec<f64>, f64)],
    ) -> Self {
        use crate::polytope::Row;
        let dim = lower.len();
        let mut inequalities: Vec<Row> = rows
            .iter()
            .enumerate()
            .map(|(i, (coeffs, rhs))| Row {
                coeffs: coeffs.clone(),
                rhs: *rhs,
                origin: RowOrigin::Constraint(i),
            })
            .collect();
        for i in 0..dim {
            let mut unit = vec![0.0; dim];
            unit[i] = -1.0;
            inequalities.push(Row {
                coeffs: unit.clone(),
                rhs: -lower[i],
                origin: RowOrigin::Lower(i),
            });
            unit[i] = 1.0;
            inequalities.push(Row {
                coeffs: unit,
                rhs: upper[i],
                origin: RowOrigin::Upper(i),
            });
        }
        Problem {
            names: (0..dim).map(|i| format!("s{i}")).collect(),
            display_units: Vec::new(),
            lower,
            upper,
            start,
            polytope: Polytope {
                dim,
                inequalities,
                equalities: Vec::new(),
            },
        }
    }

    /// The problem of a scenario: its parameters, bounds, start and constraints.
    pub fn from_scenario(scenario: &crate::ir::Scenario) -> Self {
        Problem {
            names: scenario.params.iter().map(|p| p.name.clone()).collect(),
            display_units: scenario
                .params
                .iter()
                .map(|p| {
                    let to_si = crate::units::unit(&p.display_unit).map_or(1.0, |u| u.to_si);
                    (p.display_unit.clone(), 1.0 / to_si)
                })
                .collect(),
            lower: scenario.params.iter().map(|p| p.lower).collect(),
            upper: scenario.params.iter().map(|p| p.upper).collect(),
            start: scenario.start(),
            polytope: Polytope::from_scenario(scenario),
        }
    }

    pub fn dim(&self) -> usize {
        self.lower.len()
    }
}

/// How a poll set is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum Polling {
    /// Every poll point is evaluated (in parallel); the best one wins.
    Complete,
    /// The poll set is evaluated in chunks of `batch` points, in order; the
    /// poll stops after the first chunk that improves. The chunk size is
    /// fixed (not the thread count) so that results do not depend on it.
    Opportunistic { batch: usize },
}

/// Solver settings. Sizes are in scaled units (each parameter's range is 1).
#[derive(Debug, Clone)]
pub struct Options {
    /// Stop a start when the mesh size falls below this (paper: 0.01).
    pub mesh_tolerance: f64,
    /// The initial mesh size.
    pub initial_mesh: f64,
    /// Distinct evaluations allowed over all starts (cache hits are free).
    pub max_evaluations: usize,
    pub polling: Polling,
    /// Whether to run the quadratic-model search step before each poll.
    pub model_search: bool,
    /// Number of local searches. Without a global phase: the problem's
    /// start, then `starts - 1` points of a space-filling design drawn from
    /// `seed` (feasible by rejection, else projection). With one: the best
    /// `starts` distinct points of its sample.
    pub starts: usize,
    pub seed: u64,
    /// The global phase before the local searches (None: off).
    pub global: Option<Global>,
    /// Coarse-to-fine solving (used with two objectives, coarse then fine).
    pub refine: Option<Refine>,
    /// Threads for the poll evaluations (0: rayon's default). Results do not
    /// depend on it.
    pub threads: usize,
    /// Project an infeasible start onto the polytope (with a warning)
    /// instead of refusing it.
    pub project_start: bool,
    /// Checked between iterations and between evaluations: when set, the
    /// search stops cleanly with the best point so far.
    pub stop: Option<Arc<AtomicBool>>,
    /// What the objective depends on beyond the problem, as labelled values
    /// (for cellc: the resolution, the geometry, the objective's settings,
    /// the model version). Stored in checkpoints; `resume` refuses a
    /// checkpoint whose context differs and names each entry that does.
    pub context: Vec<ContextEntry>,
}

/// The global phase: the objective at `samples` space-filling feasible
/// points (the problem's start first, then a scrambled Sobol design drawn
/// from the seed), then local searches from the best `Options::starts` of
/// them that lie at least `distinct` apart. Every local search but the
/// first stops as soon as its incumbent comes within `basin_radius` of
/// where an earlier one ended without being better than it: it is falling
/// into a basin already explored. Distances are in scaled units (each
/// parameter's range is 1), Euclidean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Global {
    pub samples: usize,
    pub distinct: f64,
    pub basin_radius: f64,
}

impl Global {
    /// Local searches of the default global phase.
    pub const DEFAULT_STARTS: usize = 5;

    /// The default: on for more than one free parameter (example B, with
    /// two, hides its best basin in a narrow valley), with `10 (n + 1)`
    /// samples, never more than a fifth of the budget. Measured on the
    /// paper's examples and the solver benchmark (docs/solver.md).
    pub fn auto(free_parameters: usize, budget: usize) -> Option<Global> {
        (free_parameters > 1).then(|| Global::sized(free_parameters, budget))
    }

    /// The default sizes for `free_parameters` and `budget`.
    pub fn sized(free_parameters: usize, budget: usize) -> Global {
        Global {
            samples: (10 * (free_parameters + 1)).min(budget / 5).max(1),
            distinct: 0.2,
            basin_radius: 0.1,
        }
    }
}

/// Screening, and coarse-to-fine solving: the local searches stop when
/// their mesh falls below `switch_mesh`; then the best `finalists` distinct
/// results are searched again from a mesh of `switch_mesh` down to the
/// tolerance. With one objective this screens many starts cheaply and
/// refines only the best. With two (`solve_coarse_to_fine`), the global
/// phase and the screening use the coarse one and the finalists the fine
/// one, whose values alone make the result.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Refine {
    pub switch_mesh: f64,
    pub finalists: usize,
}

impl Refine {
    /// The switch mesh is this many times the tolerance by default.
    /// Measured with the final phase's mesh capped at the switch mesh:
    /// example C at full resolution, 4 gives 535 coarse and 73 fine
    /// evaluations (49 s), 2 gave 845 and 85 (63 to 74 s) for a J 0.002 %
    /// higher; on scenarios/table-two-operators.cell 2 stopped 2 % above the
    /// plain local search (a valley 2 cm wide that its last polls stepped
    /// over), 4 ends 0.14 % below it.
    pub const SWITCH_FACTOR: f64 = 4.0;
    /// Finalists by default.
    pub const DEFAULT_FINALISTS: usize = 1;

    /// The defaults for a mesh tolerance and an initial mesh.
    pub fn default_for(tolerance: f64, initial_mesh: f64) -> Refine {
        Refine {
            switch_mesh: (Self::SWITCH_FACTOR * tolerance).min(initial_mesh),
            finalists: Self::DEFAULT_FINALISTS,
        }
    }
}

/// One labelled part of what the objective depends on: a value people can
/// read (`0.03 m`) or a digest of a larger one.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ContextEntry {
    pub what: String,
    pub value: String,
}

impl ContextEntry {
    pub fn new(what: impl Into<String>, value: impl Into<String>) -> Self {
        ContextEntry {
            what: what.into(),
            value: value.into(),
        }
    }
}

impl Default for Options {
    fn default() -> Self {
        Options {
            mesh_tolerance: 0.01,
            initial_mesh: 0.25,
            max_evaluations: 2000,
            polling: Polling::Complete,
            model_search: true,
            starts: 1,
            seed: 0,
            global: None,
            refine: None,
            threads: 0,
            project_start: false,
            stop: None,
            context: Vec::new(),
        }
    }
}

/// Why the search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every start ran until its mesh size fell below the tolerance.
    MeshBelowTolerance,
    /// The evaluation budget was spent.
    EvaluationBudget,
    /// The stop flag was raised.
    Interrupted,
}

/// What one iteration did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepKind {
    /// The model step improved the incumbent; no poll was needed.
    Search,
    /// The poll improved the incumbent.
    Poll,
    /// Neither improved: the mesh contracted.
    Unsuccessful,
    /// A chunk of the global phase's sample was evaluated.
    Sample,
}

/// One entry per iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryEntry {
    pub iteration: usize,
    pub start: usize,
    /// The objective in use: 0, or with coarse-to-fine 0 coarse and 1 fine.
    pub level: usize,
    /// Cumulative distinct evaluations after the iteration.
    pub evaluations: usize,
    pub cache_hits: usize,
    /// The best value found so far over all starts (null while none is finite).
    pub best_value: Option<f64>,
    /// The mesh size after the iteration (scaled units).
    pub mesh_size: f64,
    pub step: StepKind,
}

/// The outcome of one start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartSummary {
    pub start_point: Vec<f64>,
    pub best_point: Vec<f64>,
    pub best_value: Option<f64>,
    pub iterations: usize,
    /// The objective searched (see `HistoryEntry::level`).
    pub level: usize,
    /// The earlier search whose basin this one fell into (it was stopped).
    pub merged_into: Option<usize>,
    /// A search of the final phase (else a screening or plain local one).
    pub finalist: bool,
}

/// The result of a search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SolveResult {
    /// The best point found (problem units), inside the polytope.
    pub best_point: Vec<f64>,
    /// Its value; null when no evaluation succeeded.
    pub best_value: Option<f64>,
    pub iterations: usize,
    /// Distinct evaluations of the objective (cache hits apart).
    pub evaluations: usize,
    pub cache_hits: usize,
    /// Evaluations whose objective returned an error or a NaN.
    pub failed_evaluations: usize,
    pub last_failure: Option<String>,
    /// Evaluated points outside the polytope by more than 1e-12 (relative):
    /// zero by construction, reported so that tests and users can see it.
    pub infeasible_evaluations: usize,
    /// Points the guard refused to evaluate because they were outside the
    /// polytope (a solver bug if ever non-zero; they are not evaluated).
    pub guard_rejections: usize,
    pub history: Vec<HistoryEntry>,
    pub stop_reason: StopReason,
    pub starts: Vec<StartSummary>,
    /// Points evaluated by the global phase (0 without one).
    pub samples: usize,
    /// Distinct evaluations per objective (one entry, or coarse and fine).
    pub level_evaluations: Vec<usize>,
    /// The objective `best_value` comes from (the fine one once reached).
    pub best_level: usize,
    /// Warnings, for example that the start was projected onto the polytope.
    pub warnings: Vec<String>,
}

/// A progress report after each iteration.
#[derive(Debug, Clone)]
pub struct Progress<'a> {
    pub entry: &'a HistoryEntry,
    /// The best point so far (problem units).
    pub best_point: &'a [f64],
}

/// Callbacks during the search. Both have empty defaults.
pub trait Observer {
    fn progress(&mut self, _progress: &Progress<'_>) {}
    /// Whether `checkpoint` should be called (building one copies the state).
    fn wants_checkpoints(&self) -> bool {
        false
    }
    /// The state after an iteration; `resume` from it continues exactly as
    /// the uninterrupted run would.
    fn checkpoint(&mut self, _checkpoint: &Checkpoint) {}
}

/// An observer that ignores everything.
pub struct Silent;
impl Observer for Silent {}

/// Why a search could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error("the problem is malformed: {0}")]
    Malformed(String),
    #[error("the constraints cannot hold together")]
    EmptyPolytope { involved: Vec<RowOrigin> },
    #[error("the start violates {} constraint(s)", violations.len())]
    InfeasibleStart { violations: Vec<Violation> },
    #[error("clarabel could not decide feasibility: {0}")]
    Numerical(String),
    #[error("the checkpoint does not belong to this problem: {0}")]
    CheckpointMismatch(String),
}

/// Minimises `objective` over `problem` from its start (and further starts
/// when `options.starts > 1`).
pub fn solve(
    problem: &Problem,
    objective: &dyn Objective,
    options: &Options,
    observer: &mut dyn Observer,
) -> Result<SolveResult, SolveError> {
    engine::Engine::new(problem, vec![objective], options, None)?.run(observer)
}

/// Minimises `fine` coarse-to-fine (`options.refine`): the global phase and
/// the local searches on `coarse`, the last iterations on `fine`; resumes
/// from `checkpoint` when one is given.
pub fn solve_coarse_to_fine(
    problem: &Problem,
    coarse: &dyn Objective,
    fine: &dyn Objective,
    options: &Options,
    observer: &mut dyn Observer,
    checkpoint: Option<&Checkpoint>,
) -> Result<SolveResult, SolveError> {
    if options.refine.is_none() {
        return Err(SolveError::Malformed(
            "coarse-to-fine solving needs refine options".into(),
        ));
    }
    engine::Engine::new(problem, vec![coarse, fine], options, checkpoint)?.run(observer)
}

/// Continues a search from a checkpoint written by `Observer::checkpoint`.
/// The problem and the options that shape the search (polling, starts, seed,
/// initial mesh, model search) must be those of the checkpointed run; the
/// budget and the tolerance may change.
pub fn resume(
    problem: &Problem,
    objective: &dyn Objective,
    options: &Options,
    observer: &mut dyn Observer,
    checkpoint: &Checkpoint,
) -> Result<SolveResult, SolveError> {
    engine::Engine::new(problem, vec![objective], options, Some(checkpoint))?.run(observer)
}
