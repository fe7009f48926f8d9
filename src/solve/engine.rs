//! Stage 5 (solve): the search loop. Each iteration tries the model step;
//! when it does not improve, it polls the tangent-cone directions at the
//! mesh size, expanding the mesh after a successful poll and halving it
//! after an unsuccessful one. A start ends when the mesh falls below the
//! tolerance; the next start (if any) begins from its own point.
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
use super::directions::{favour, poll_directions};
use super::model;
use super::space::{Space, dot, feasible_start, pull_inside};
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
    /// Index of the current start.
    pub start: usize,
    pub run: Option<Run>,
    /// Cache index of the best point over all starts.
    pub best: Option<usize>,
    pub summaries: Vec<StartSummary>,
}

pub(crate) struct Engine<'a> {
    problem: &'a Problem,
    objective: &'a dyn Objective,
    options: &'a Options,
    space: Space,
    start_points: Vec<Vec<f64>>,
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
        objective: &'a dyn Objective,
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
        let (s0, warnings) = feasible_start(problem, options.project_start)?;
        let space = Space::new(problem, &s0);
        let start_points = (0..options.starts.max(1))
            .map(|k| space.to_y(&start_point(problem, &s0, options.seed, k)))
            .collect();
        let fingerprint = checkpoint::fingerprint(problem, options);
        let state = match checkpoint {
            Some(c) => {
                if let Some(why) = checkpoint::mismatch(c, &fingerprint, options) {
                    return Err(SolveError::CheckpointMismatch(why));
                }
                let mut state = c.state.clone();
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
                start: 0,
                run: None,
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
            objective,
            options,
            space,
            start_points,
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
            if self.state.run.is_none() {
                if self.state.start >= self.start_points.len() {
                    break StopReason::MeshBelowTolerance;
                }
                if let Err(reason) = self.begin_start() {
                    break reason;
                }
            }
            if self
                .state
                .run
                .as_ref()
                .is_some_and(|r| r.mesh < self.options.mesh_tolerance)
            {
                self.close_start();
                continue;
            }
            if self.state.evaluations >= self.options.max_evaluations {
                break StopReason::EvaluationBudget;
            }
            match self.iterate() {
                Ok(step) => self.record(step, observer),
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

    fn begin_start(&mut self) -> Result<(), StopReason> {
        let y = self.start_points[self.state.start].clone();
        let value = self.evaluate(std::slice::from_ref(&y))?[0];
        let mesh = if self.space.dim() == 0 {
            0.0
        } else {
            self.options.initial_mesh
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

    fn close_start(&mut self) {
        if let Some(run) = self.state.run.take() {
            self.state.summaries.push(self.summary(&run));
        }
        self.state.start += 1;
    }

    fn summary(&self, run: &Run) -> StartSummary {
        StartSummary {
            start_point: self.space.to_s(&run.start_y),
            best_point: self.space.to_s(&run.y),
            best_value: run.value,
            iterations: run.iterations,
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
                run.radius = (2.0 * run.radius).min(MAX_RADIUS);
            } else if ratio < 0.1 {
                run.radius = (0.5 * run.radius).max(0.1 * self.options.mesh_tolerance);
            }
            if step_inf >= run.mesh {
                run.mesh = (2.0 * run.mesh).min(self.options.initial_mesh);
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
                run.mesh = (2.0 * run.mesh).min(self.options.initial_mesh);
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
        let remaining = self
            .options
            .max_evaluations
            .saturating_sub(self.state.evaluations);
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
        let objective = self.objective;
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
            None => self.space.to_s(&self.start_points[0]),
        }
    }

    fn record(&mut self, step: StepKind, observer: &mut dyn Observer) {
        let entry = HistoryEntry {
            iteration: self.state.iterations,
            start: self.state.start,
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
            warnings: self.warnings,
        }
    }
}

/// Start k: the problem's (feasible) start for k = 0, else a point drawn
/// uniformly in the box from `(seed, k)` by SplitMix64 and pulled into the
/// polytope when it lies outside.
fn start_point(problem: &Problem, s0: &[f64], seed: u64, k: usize) -> Vec<f64> {
    if k == 0 {
        return s0.to_vec();
    }
    let mut state = seed ^ (k as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    let mut next = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = problem.dim();
    let s: Vec<f64> = (0..n)
        .map(|i| problem.lower[i] + next() * (problem.upper[i] - problem.lower[i]))
        .collect();
    if problem.polytope.contains(&s, super::space::START_TOLERANCE) {
        return s;
    }
    let scale: Vec<f64> = (0..n)
        .map(|i| (problem.upper[i] - problem.lower[i]).max(1e-12))
        .collect();
    pull_inside(problem, &s, &scale).unwrap_or_else(|| s0.to_vec())
}
