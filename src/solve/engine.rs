//! Stage 5 (solve): the search loop, in up to three phases.
//!
//! 1. *Global* (optional): the objective at a space-filling sample, in
//!    chunks; the best distinct sample points become the local starts.
//! 2. *Local*: each iteration tries the model step; when it does not
//!    improve, it polls the tangent-cone directions at the mesh size,
//!    expanding the mesh after a successful poll and halving it after an
//!    unsuccessful one. A start ends when the mesh falls below the
//!    tolerance, or (with a global phase) when it enters the basin where an
//!    earlier start ended; the next start begins from its own point.
//! 3. *Final* (coarse-to-fine only): phases 1 and 2 ran on the coarse
//!    objective down to the switch mesh; the best coarse results are
//!    searched again on the fine objective, from the switch mesh down to the
//!    tolerance, with a cache of their own.
//!
//! **Determinism.** Every decision depends only on the state (never on
//! timing or thread count): a batch of points is evaluated in parallel and
//! the results are read back in the batch's order; ties go to the earlier
//! point. An iteration cut short (stop flag, budget) is not recorded, so the
//! last checkpoint replays it exactly on resume.

use std::sync::atomic::Ordering;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::cache::Cache;
use super::checkpoint::{self, Checkpoint};
use super::design::feasible_points;
use super::directions::{favour, poll_directions};
use super::model;
use super::space::{Space, dot, feasible_start};
use super::{
    HistoryEntry, Objective, Observer, Options, Polling, Problem, Progress, SolveError,
    SolveResult, StartSummary, StepKind, StopReason,
};

/// Points the guard refuses: outside a row by more than this (relative).
const GUARD_TOLERANCE: f64 = 1e-9;
/// Points evaluated but outside a row by more than this are counted.
const STRICT_TOLERANCE: f64 = 1e-12;
/// The trust radius never grows beyond the whole scaled range.
const MAX_RADIUS: f64 = 1.0;
/// Model steps tried per iteration before polling (each failure shrinks the
/// trust radius and adds a point to the model); never more than the
/// dimension, so that failed tries never cost more than half a poll.
const SEARCH_TRIES: usize = 5;
/// Cached points within this many trust radii (or mesh sizes) feed the
/// model. Measured on the benchmark: 2 gave 50 evaluations to the target on
/// the 12-D quadratic, 3 gives 32; 4 is no better and hurts Rosenbrock.
const MODEL_REACH: f64 = 3.0;
/// Sample points of the global phase evaluated together (one history entry
/// and one checkpoint each). Fixed, so that a budget cut falls at the same
/// point whatever the thread count.
const SAMPLE_CHUNK: usize = 16;
/// The finalists of coarse-to-fine lie at least this far apart (scaled
/// units) when there is no global phase to say.
const FINALIST_DISTANCE: f64 = 0.2;

/// Where the search is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum Phase {
    Global,
    Local,
    Final,
}

/// The state of the start being searched.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Run {
    pub start_y: Vec<f64>,
    pub y: Vec<f64>,
    pub value: Option<f64>,
    pub mesh: f64,
    pub radius: f64,
    pub iterations: usize,
    pub last_step: Option<Vec<f64>>,
    /// The last model's Hessian: the next minimum-Frobenius-norm fit
    /// changes it least (Powell's least-change update) instead of starting
    /// from zero, so curvature accumulates over iterations.
    pub hessian: Option<Vec<Vec<f64>>>,
}

/// Everything a checkpoint holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct State {
    pub cache: Cache,
    pub evaluations: usize,
    pub cache_hits: usize,
    pub failed_evaluations: usize,
    pub last_failure: Option<String>,
    pub infeasible_evaluations: usize,
    pub guard_rejections: usize,
    pub iterations: usize,
    pub history: Vec<HistoryEntry>,
    pub phase: Phase,
    /// The objective in use (an index into the engine's objectives).
    pub level: usize,
    /// The global phase's sample (reduced), the start first; empty
    /// without. Kept in the state so that a resumed run (whose budget, and
    /// so whose default sample size, may differ) goes on with the same one.
    pub sample: Vec<Vec<f64>>,
    /// Sample points of the global phase evaluated so far.
    pub samples_done: usize,
    /// The starts of the current phase (reduced coordinates).
    pub start_points: Vec<Vec<f64>>,
    /// Index of the current start in `start_points`.
    pub start: usize,
    pub run: Option<Run>,
    /// Distinct evaluations per objective.
    pub level_evaluations: Vec<usize>,
    /// The switch mesh of screening and coarse-to-fine, fixed when the
    /// search began (its default follows the tolerance, which may change on
    /// resume).
    pub switch_mesh: f64,
    /// Cache index of the best point over all starts.
    pub best: Option<usize>,
    pub summaries: Vec<StartSummary>,
}

pub(crate) struct Engine<'a> {
    problem: &'a Problem,
    /// One objective, or the coarse and the fine one.
    objectives: Vec<&'a dyn Objective>,
    options: &'a Options,
    space: Space,
    /// The (feasible) start, reduced.
    origin: Vec<f64>,
    state: State,
    pool: Option<rayon::ThreadPool>,
    fingerprint: String,
    warnings: Vec<String>,
}

/// `a` strictly better than `b`, failures (None) counting as +infinity.
fn better(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => a < b,
        (Some(_), None) => true,
        _ => false,
    }
}

impl<'a> Engine<'a> {
    pub fn new(
        problem: &'a Problem,
        objectives: Vec<&'a dyn Objective>,
        options: &'a Options,
        checkpoint: Option<&Checkpoint>,
    ) -> Result<Self, SolveError> {
        if !(options.mesh_tolerance > 0.0
            && options.initial_mesh > 0.0
            && options.initial_mesh.is_finite())
        {
            return Err(SolveError::Malformed(
                "the mesh tolerance and the initial mesh must be positive".into(),
            ));
        }
        match (objectives.len(), options.refine) {
            (1, None) => {}
            (1 | 2, Some(refine)) => {
                if !(refine.switch_mesh > options.mesh_tolerance
                    && refine.switch_mesh <= options.initial_mesh
                    && refine.finalists > 0)
                {
                    return Err(SolveError::Malformed(format!(
                        "the switch mesh {} must lie above the tolerance {} and at most at the initial mesh {}, with at least one finalist",
                        refine.switch_mesh, options.mesh_tolerance, options.initial_mesh
                    )));
                }
            }
            _ => {
                return Err(SolveError::Malformed(
                    "two objectives (coarse, fine) need refine options".into(),
                ));
            }
        }
        if let Some(global) = options.global
            && !(global.samples > 0 && global.distinct >= 0.0 && global.basin_radius >= 0.0)
        {
            return Err(SolveError::Malformed(
                "the global phase needs samples, and distances that are not negative".into(),
            ));
        }
        let (s0, warnings) = feasible_start(problem, options.project_start)?;
        let space = Space::new(problem, &s0);
        let origin = space.to_y(&s0);
        let global = options.global.filter(|_| space.dim() > 0);
        // The design's points: the sample, or the extra starts.
        let extra = match global {
            Some(g) => g.samples - 1,
            None => options.starts.max(1) - 1,
        };
        let mut points = vec![origin.clone()];
        // A projected point may sit 1e-9 outside a face: only those the
        // guard would take without counting them infeasible are kept.
        points.extend(
            feasible_points(problem, extra, options.seed)
                .iter()
                .map(|s| space.to_y(s))
                .filter(|y| problem.polytope.contains(&space.to_s(y), STRICT_TOLERANCE)),
        );
        let (phase, sample, start_points) = match global {
            Some(_) => (Phase::Global, points, Vec::new()),
            None => (Phase::Local, Vec::new(), points),
        };
        let fingerprint = checkpoint::fingerprint(problem, options);
        let state = match checkpoint {
            Some(c) => {
                if let Some(why) = checkpoint::mismatch(c, &fingerprint, options) {
                    return Err(SolveError::CheckpointMismatch(why));
                }
                let mut state = c.state.clone();
                if state.level_evaluations.len() != objectives.len() {
                    return Err(SolveError::CheckpointMismatch(format!(
                        "the checkpoint was written by a search with {} objective(s), this one has {} (coarse-to-fine on one side only)",
                        state.level_evaluations.len(),
                        objectives.len()
                    )));
                }
                state.cache.rebuild_index();
                state
            }
            None => State {
                cache: Cache::default(),
                evaluations: 0,
                cache_hits: 0,
                failed_evaluations: 0,
                last_failure: None,
                infeasible_evaluations: 0,
                guard_rejections: 0,
                iterations: 0,
                history: Vec::new(),
                phase,
                level: 0,
                sample,
                samples_done: 0,
                start_points,
                start: 0,
                run: None,
                level_evaluations: vec![0; objectives.len()],
                switch_mesh: options.refine.map_or(0.0, |r| r.switch_mesh),
                best: None,
                summaries: Vec::new(),
            },
        };
        let pool = match options.threads {
            1 => None,
            n => rayon::ThreadPoolBuilder::new().num_threads(n).build().ok(),
        };
        Ok(Engine {
            problem,
            objectives,
            options,
            space,
            origin,
            state,
            pool,
            fingerprint,
            warnings,
        })
    }

    pub fn run(mut self, observer: &mut dyn Observer) -> Result<SolveResult, SolveError> {
        let reason = loop {
            if self.stopped() {
                break StopReason::Interrupted;
            }
            if self.state.phase == Phase::Global {
                if self.state.samples_done < self.state.sample.len() && !self.screening_spent() {
                    match self.sample_chunk() {
                        Ok(()) => self.record(StepKind::Sample, observer),
                        // The final phase's reserve reached: a chunk cut
                        // short is not recorded (a resume replays it).
                        Err(StopReason::EvaluationBudget) if self.screening_spent() => {}
                        Err(reason) => break reason,
                    }
                } else {
                    self.choose_starts();
                }
                continue;
            }
            // The final phase keeps a quarter of the budget: screening ends
            // when the rest is spent.
            if self.screening_spent() {
                if self.state.run.is_some() {
                    self.close_start(None);
                }
                self.state.start = self.state.start_points.len();
            }
            if self.state.run.is_none() {
                if self.state.start >= self.state.start_points.len() {
                    if self.state.phase == Phase::Local && self.options.refine.is_some() {
                        self.switch_to_fine();
                        continue;
                    }
                    break StopReason::MeshBelowTolerance;
                }
                if let Err(reason) = self.begin_start() {
                    break reason;
                }
            }
            let tolerance = self.tolerance();
            if self.state.run.as_ref().is_some_and(|r| r.mesh < tolerance) {
                self.close_start(None);
                continue;
            }
            // Decided from the state alone, so that a resumed run decides
            // the same.
            if let Some(earlier) = self.explored_basin() {
                self.close_start(Some(earlier));
                continue;
            }
            if self.state.evaluations >= self.options.max_evaluations {
                break StopReason::EvaluationBudget;
            }
            match self.iterate() {
                Ok(step) => self.record(step, observer),
                // Screening cut short by the final phase's reserve: the
                // iteration is not recorded; the next turn closes the start.
                Err(StopReason::EvaluationBudget) if self.screening_spent() => {}
                Err(reason) => break reason,
            }
        };
        Ok(self.finish(reason))
    }

    fn stopped(&self) -> bool {
        self.options
            .stop
            .as_ref()
            .is_some_and(|flag| flag.load(Ordering::SeqCst))
    }

    /// The mesh size that ends a start in the current phase.
    fn tolerance(&self) -> f64 {
        match (self.state.phase, self.options.refine) {
            (Phase::Local, Some(_)) => self.state.switch_mesh,
            _ => self.options.mesh_tolerance,
        }
    }

    /// Whether the local (screening) phase has spent its share of the
    /// budget, three quarters, when a final phase follows.
    fn screening_spent(&self) -> bool {
        self.state.phase != Phase::Final
            && self.options.refine.is_some()
            && self.state.evaluations >= self.limit()
    }

    /// The evaluations the current phase may reach: the whole budget, less
    /// a quarter (rounded up) before a final phase.
    fn limit(&self) -> usize {
        let max = self.options.max_evaluations;
        if self.options.refine.is_some() && self.state.phase != Phase::Final {
            max - max.div_ceil(4)
        } else {
            max
        }
    }

    /// The largest mesh of the current phase: the final phase polishes, so
    /// its mesh never grows beyond the switch mesh it starts from.
    fn max_mesh(&self) -> f64 {
        match (self.state.phase, self.options.refine) {
            (Phase::Final, Some(_)) => self.state.switch_mesh,
            _ => self.options.initial_mesh,
        }
    }

    /// The largest trust radius of the current phase (twice the largest
    /// mesh in the final phase).
    fn max_radius(&self) -> f64 {
        match self.state.phase {
            Phase::Final => (2.0 * self.max_mesh()).min(MAX_RADIUS),
            _ => MAX_RADIUS,
        }
    }

    /// Evaluates the next chunk of the global phase's sample.
    fn sample_chunk(&mut self) -> Result<(), StopReason> {
        let from = self.state.samples_done;
        let to = (from + SAMPLE_CHUNK).min(self.state.sample.len());
        let chunk = self.state.sample[from..to].to_vec();
        self.evaluate(&chunk)?;
        self.state.samples_done = to;
        Ok(())
    }

    /// The local starts from the evaluated sample: best first (ties to the
    /// earlier point), each at least `distinct` from those taken before.
    fn choose_starts(&mut self) {
        let global = self.options.global.expect("a global phase");
        let valued: Vec<(usize, f64)> = self
            .state
            .sample
            .iter()
            .enumerate()
            .filter_map(|(i, y)| {
                let index = self.state.cache.lookup(&Cache::key(y))?;
                Some((i, self.state.cache.values[index]?))
            })
            .collect();
        let candidates: Vec<(Vec<f64>, Option<f64>)> = valued
            .iter()
            .map(|&(i, v)| (self.state.sample[i].clone(), Some(v)))
            .collect();
        let mut starts = pick_distinct(candidates, self.options.starts.max(1), global.distinct);
        if starts.is_empty() {
            starts.push(self.origin.clone());
        }
        self.state.start_points = starts;
        self.state.start = 0;
        self.state.phase = Phase::Local;
    }

    /// The final phase: the best `finalists` distinct results of the local
    /// phase become the starts. With a coarse and a fine objective, the cache
    /// and the best point start anew (their values belong to the coarse
    /// one); with one objective the local searches were screening runs and
    /// the finalists go on with the same cache.
    fn switch_to_fine(&mut self) {
        let refine = self.options.refine.expect("refine options");
        let distinct = self
            .options
            .global
            .map_or(FINALIST_DISTANCE, |g| g.distinct);
        let candidates: Vec<(Vec<f64>, Option<f64>)> = self
            .state
            .summaries
            .iter()
            .filter(|summary| summary.level == 0 && summary.merged_into.is_none())
            .map(|summary| (self.space.to_y(&summary.best_point), summary.best_value))
            .collect();
        let mut starts = pick_distinct(candidates, refine.finalists, distinct);
        if starts.is_empty() {
            starts.push(match self.state.best {
                Some(b) => self.state.cache.points[b].clone(),
                None => self.origin.clone(),
            });
        }
        self.state.start_points = starts;
        self.state.start = 0;
        self.state.phase = Phase::Final;
        let level = self.objectives.len() - 1;
        if level != self.state.level {
            self.state.level = level;
            self.state.cache = Cache::default();
            self.state.best = None;
        }
    }

    /// With a global phase, in the local phase: the earlier start (of this
    /// objective) within the basin radius of whose end the current
    /// incumbent lies, without being better than it.
    fn explored_basin(&self) -> Option<usize> {
        let global = self.options.global?;
        if self.state.phase != Phase::Local {
            return None;
        }
        let run = self.state.run.as_ref()?;
        self.state
            .summaries
            .iter()
            .enumerate()
            .find(|(_, summary)| {
                summary.level == self.state.level
                    && summary.merged_into.is_none()
                    && distance(&self.space.to_y(&summary.best_point), &run.y) < global.basin_radius
                    && !better(run.value, summary.best_value)
            })
            .map(|(i, _)| i)
    }

    fn begin_start(&mut self) -> Result<(), StopReason> {
        let y = self.state.start_points[self.state.start].clone();
        let value = self.evaluate(std::slice::from_ref(&y))?[0];
        let mesh = match (self.space.dim(), self.state.phase, self.options.refine) {
            (0, _, _) => 0.0,
            (_, Phase::Final, Some(_)) => self.state.switch_mesh,
            _ => self.options.initial_mesh,
        };
        self.state.run = Some(Run {
            start_y: y.clone(),
            y,
            value,
            mesh,
            radius: mesh,
            iterations: 0,
            last_step: None,
            hessian: None,
        });
        Ok(())
    }

    fn close_start(&mut self, merged_into: Option<usize>) {
        if let Some(run) = self.state.run.take() {
            let mut summary = self.summary(&run);
            summary.merged_into = merged_into;
            self.state.summaries.push(summary);
        }
        self.state.start += 1;
    }

    fn summary(&self, run: &Run) -> StartSummary {
        StartSummary {
            start_point: self.space.to_s(&run.start_y),
            best_point: self.space.to_s(&run.y),
            best_value: run.value,
            iterations: run.iterations,
            level: self.state.level,
            merged_into: None,
            finalist: self.state.phase == Phase::Final,
        }
    }

    fn iterate(&mut self) -> Result<StepKind, StopReason> {
        let mut run = self.state.run.clone().expect("a start is running");
        let mut searched = false;
        if self.options.model_search {
            for _ in 0..SEARCH_TRIES.min(self.space.dim().max(1)) {
                let radius = run.radius;
                if self.search(&mut run)? {
                    searched = true;
                    break;
                }
                if run.radius >= radius {
                    break;
                }
            }
        }
        let step = if searched {
            StepKind::Search
        } else if self.poll(&mut run)? {
            StepKind::Poll
        } else {
            StepKind::Unsuccessful
        };
        run.iterations += 1;
        self.state.run = Some(run);
        self.state.iterations += 1;
        Ok(step)
    }

    /// The model step: fit, minimise over polytope and trust box, evaluate.
    /// A failure halves the trust radius (down to a tenth of the tolerance).
    fn search(&mut self, run: &mut Run) -> Result<bool, StopReason> {
        let Some(f_incumbent) = run.value else {
            return Ok(false);
        };
        let m = self.space.dim();
        let reach = MODEL_REACH * run.radius.max(run.mesh);
        let mut near: Vec<(f64, usize)> = (0..self.state.cache.len())
            .filter_map(|i| {
                self.state.cache.values[i]?;
                let d: Vec<f64> = self.state.cache.points[i]
                    .iter()
                    .zip(&run.y)
                    .map(|(a, b)| a - b)
                    .collect();
                let distance = dot(&d, &d).sqrt();
                (distance <= reach).then_some((distance, i))
            })
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        near.truncate(model::full_size(m));
        if near.len() < m + 1 {
            return Ok(false);
        }
        let displacements: Vec<Vec<f64>> = near
            .iter()
            .map(|&(_, i)| {
                self.state.cache.points[i]
                    .iter()
                    .zip(&run.y)
                    .map(|(a, b)| a - b)
                    .collect()
            })
            .collect();
        let values: Vec<f64> = near
            .iter()
            .map(|&(_, i)| self.state.cache.values[i].unwrap_or(0.0) - f_incumbent)
            .collect();
        let Some(quadratic) = model::fit(&displacements, &values, run.hessian.as_deref()) else {
            return Ok(false);
        };
        run.hessian = Some(quadratic.hessian.clone());
        let polytope = self.space.polytope_around(&run.y, run.radius);
        let Some((step, predicted)) = model::minimise(&quadratic, &polytope, run.radius) else {
            return Ok(false);
        };
        let length = dot(&step, &step).sqrt();
        let min_length = 0.1 * self.options.mesh_tolerance.min(run.mesh);
        if predicted.is_nan() || predicted <= 0.0 || length < min_length {
            run.radius = (0.5 * run.radius).max(0.1 * self.options.mesh_tolerance);
            return Ok(false);
        }
        let Some(candidate) = self.space.clipped_step(&run.y, &step, length, min_length) else {
            return Ok(false);
        };
        // Clarabel stops about 1e-8 short of the faces the step converges
        // to: land on them (s* then reads 135 cm, not 134.999997 cm).
        let candidate = self.space.snap_to_faces(&candidate, 1e-7);
        let value = self.evaluate(std::slice::from_ref(&candidate))?[0];
        let success = better(value, run.value);
        let step_inf = step.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if success {
            let ratio = (f_incumbent - value.unwrap_or(f_incumbent)) / predicted;
            if ratio >= 0.75 && step_inf >= 0.5 * run.radius {
                run.radius = (2.0 * run.radius).min(self.max_radius());
            } else if ratio < 0.1 {
                run.radius = (0.5 * run.radius).max(0.1 * self.options.mesh_tolerance);
            }
            if step_inf >= run.mesh {
                run.mesh = (2.0 * run.mesh).min(self.max_mesh());
            }
            run.last_step = Some(candidate.iter().zip(&run.y).map(|(a, b)| a - b).collect());
            run.y = candidate;
            run.value = value;
        } else {
            run.radius = (0.5 * run.radius).max(0.1 * self.options.mesh_tolerance);
        }
        Ok(success)
    }

    /// The poll: clipped steps of the mesh size along the cone generators.
    fn poll(&mut self, run: &mut Run) -> Result<bool, StopReason> {
        let mut directions = poll_directions(&self.space, &run.y, run.mesh);
        favour(&mut directions, run.last_step.as_deref());
        let min_length = 1e-3 * run.mesh;
        let points: Vec<Vec<f64>> = directions
            .iter()
            .filter_map(|d| self.space.clipped_step(&run.y, d, run.mesh, min_length))
            .collect();
        let batch = match self.options.polling {
            Polling::Complete => points.len().max(1),
            Polling::Opportunistic { batch } => batch.max(1),
        };
        let mut winner: Option<(Vec<f64>, Option<f64>)> = None;
        for chunk in points.chunks(batch) {
            if self.stopped() {
                return Err(StopReason::Interrupted);
            }
            let values = self.evaluate(chunk)?;
            let mut best_value = run.value;
            for (point, value) in chunk.iter().zip(values) {
                if better(value, best_value) {
                    best_value = value;
                    winner = Some((point.clone(), value));
                }
            }
            if winner.is_some() {
                break;
            }
        }
        match winner {
            Some((point, value)) => {
                run.last_step = Some(point.iter().zip(&run.y).map(|(a, b)| a - b).collect());
                run.y = point;
                run.value = value;
                run.mesh = (2.0 * run.mesh).min(self.max_mesh());
                run.radius = run.radius.max(run.mesh);
                Ok(true)
            }
            None => {
                run.mesh *= 0.5;
                run.radius = run.radius.max(run.mesh);
                Ok(false)
            }
        }
    }

    /// Values of `points` (reduced coordinates), from the cache or the
    /// objective. New points are evaluated in parallel and stored in order.
    /// `Err` when the stop flag or the budget cut the batch short (the
    /// points that were evaluated stay in the cache and in the best).
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Result<Vec<Option<f64>>, StopReason> {
        let mut values = vec![None; points.len()];
        let mut pending: Vec<(usize, Vec<i64>)> = Vec::new();
        let mut duplicates: Vec<(usize, usize)> = Vec::new();
        for (i, y) in points.iter().enumerate() {
            let key = Cache::key(y);
            if let Some(index) = self.state.cache.lookup(&key) {
                values[i] = self.state.cache.values[index];
                self.state.cache_hits += 1;
            } else if let Some(p) = pending.iter().position(|(_, k)| *k == key) {
                duplicates.push((i, p));
                self.state.cache_hits += 1;
            } else {
                pending.push((i, key));
            }
        }
        let remaining = self.limit().saturating_sub(self.state.evaluations);
        let truncated = pending.len() > remaining;
        pending.truncate(remaining);
        // The guard: map to problem units and re-check every original row.
        let mut jobs: Vec<(usize, Vec<f64>)> = Vec::new();
        for (i, _) in &pending {
            let s = self.space.to_s(&points[*i]);
            if !self.problem.polytope.contains(&s, GUARD_TOLERANCE) {
                self.state.guard_rejections += 1;
                continue;
            }
            if !self.problem.polytope.contains(&s, STRICT_TOLERANCE) {
                self.state.infeasible_evaluations += 1;
            }
            jobs.push((*i, s));
        }
        let stop = self.options.stop.clone();
        let objective = self.objectives[self.state.level];
        let evaluate_one = |s: &Vec<f64>| -> Option<Result<f64, String>> {
            if stop
                .as_ref()
                .is_some_and(|flag| flag.load(Ordering::SeqCst))
            {
                return None;
            }
            Some(objective.evaluate(s))
        };
        let results: Vec<Option<Result<f64, String>>> = match (&self.pool, jobs.len()) {
            (Some(pool), n) if n > 1 => {
                pool.install(|| jobs.par_iter().map(|(_, s)| evaluate_one(s)).collect())
            }
            _ => jobs.iter().map(|(_, s)| evaluate_one(s)).collect(),
        };
        let mut interrupted = false;
        for ((i, _), result) in jobs.iter().zip(results) {
            let value = match result {
                None => {
                    interrupted = true;
                    continue;
                }
                Some(Ok(v)) if !v.is_nan() => Some(v),
                Some(Ok(_)) => {
                    self.note_failure("the objective returned NaN".into());
                    None
                }
                Some(Err(message)) => {
                    self.note_failure(message);
                    None
                }
            };
            self.state.evaluations += 1;
            self.state.level_evaluations[self.state.level] += 1;
            let index = self.state.cache.insert(points[*i].clone(), value);
            if better(
                value,
                self.state.best.and_then(|b| self.state.cache.values[b]),
            ) {
                self.state.best = Some(index);
            }
            values[*i] = value;
        }
        for (i, p) in duplicates {
            values[i] = values[pending.get(p).map_or(i, |(j, _)| *j)];
        }
        if interrupted {
            Err(StopReason::Interrupted)
        } else if truncated {
            Err(StopReason::EvaluationBudget)
        } else {
            Ok(values)
        }
    }

    fn note_failure(&mut self, message: String) {
        self.state.failed_evaluations += 1;
        self.state.last_failure = Some(message);
    }

    fn best_value(&self) -> Option<f64> {
        self.state.best.and_then(|b| self.state.cache.values[b])
    }

    fn best_point(&self) -> Vec<f64> {
        match self.state.best {
            Some(b) => self.space.to_s(&self.state.cache.points[b]),
            None => self
                .space
                .to_s(self.state.start_points.first().unwrap_or(&self.origin)),
        }
    }

    fn record(&mut self, step: StepKind, observer: &mut dyn Observer) {
        let entry = HistoryEntry {
            iteration: self.state.iterations,
            start: self.state.summaries.len(),
            level: self.state.level,
            evaluations: self.state.evaluations,
            cache_hits: self.state.cache_hits,
            best_value: self.best_value(),
            mesh_size: self.state.run.as_ref().map_or(0.0, |r| r.mesh),
            step,
        };
        self.state.history.push(entry.clone());
        let best_point = self.best_point();
        observer.progress(&Progress {
            entry: &entry,
            best_point: &best_point,
        });
        if observer.wants_checkpoints() {
            let checkpoint = Checkpoint {
                format: checkpoint::FORMAT.to_string(),
                fingerprint: self.fingerprint.clone(),
                context: self.options.context.clone(),
                state: self.state.clone(),
            };
            observer.checkpoint(&checkpoint);
        }
    }

    fn finish(self, stop_reason: StopReason) -> SolveResult {
        let mut starts = self.state.summaries.clone();
        if let Some(run) = &self.state.run {
            starts.push(self.summary(run));
        }
        SolveResult {
            best_point: self.best_point(),
            best_value: self.best_value(),
            iterations: self.state.iterations,
            evaluations: self.state.evaluations,
            cache_hits: self.state.cache_hits,
            failed_evaluations: self.state.failed_evaluations,
            last_failure: self.state.last_failure.clone(),
            infeasible_evaluations: self.state.infeasible_evaluations,
            guard_rejections: self.state.guard_rejections,
            history: self.state.history.clone(),
            stop_reason,
            starts,
            samples: self.state.samples_done,
            level_evaluations: self.state.level_evaluations.clone(),
            best_level: self.state.level,
            warnings: self.warnings,
        }
    }
}

/// Euclidean distance (reduced coordinates are scaled units).
fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Up to `count` of `candidates`, best value first (failures last, ties to
/// the earlier candidate), each at least `min_distance` from those taken.
fn pick_distinct(
    mut candidates: Vec<(Vec<f64>, Option<f64>)>,
    count: usize,
    min_distance: f64,
) -> Vec<Vec<f64>> {
    // A stable sort keeps the earlier of equal values first.
    candidates.sort_by(|a, b| match (a.1, b.1) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    let mut picked: Vec<Vec<f64>> = Vec::new();
    for (y, value) in candidates {
        if picked.len() == count {
            break;
        }
        if value.is_some() && picked.iter().all(|p| distance(p, &y) >= min_distance) {
            picked.push(y);
        }
    }
    picked
}
