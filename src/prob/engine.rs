//! Stage 4 entry point: the cached `Evaluator` of J(s), the API that the
//! solver and `cellc eval` call (docs/model.md sections 5 to 7).
//!
//! An `Evaluator` lowers the grid and the priors once. Each evaluation
//! checks s against the constraints, poses every sensor, takes each
//! sensor's per-cell vectors from a small per-sensor cache keyed by the bits
//! of the parameters that sensor uses (on a miss, one fused pass lowers the
//! sensor and runs the slice pass, `Lowering::sensor_cells`), fuses them
//! and sums the cost. A search that moves one
//! sensor at a time thus pays for one sensor per step.

use crate::ir::{ConditionObjective, ModelInfo, Objective, Scenario, Sensor, Vec3};
use crate::lower::incidence::RangeAndSlices;
use crate::lower::{Grid, Incidence, Priors, SensorPose, Weighting, attitude};
use crate::polytope::{Polytope, RowOrigin};
use crate::prob::cells::{
    Aggregation, CellValues, SensorCells, attenuations, complements, sensor_cells_in_chunks,
};
use crate::prob::cost::{
    CellFields, CostTerms, Coverage, Quadrature, VolumeWeights, fuse_and_cost,
};
use crate::prob::standards::{SafetyFinding, Unchecked};
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Cached placements per sensor (`limits::CACHE_ENTRIES_PER_SENSOR`).
pub use crate::limits::CACHE_ENTRIES_PER_SENSOR;

/// Relative tolerance of the constraint check (see `Polytope::violations`).
pub const FEASIBILITY_TOLERANCE: f64 = 1e-9;

/// What the engine needs from stage 3 (`crate::lower`). `Evaluator::new`
/// uses the real lowering; tests substitute hand-built incidences and count
/// the calls.
pub trait Lowering: Send + Sync {
    fn priors(&self, scenario: &Scenario, grid: &Grid, progress: bool) -> Priors;
    /// The pose of sensor `sensor_index` at s, or why there is none.
    fn sensor_pose(
        &self,
        scenario: &Scenario,
        sensor_index: usize,
        s: &[f64],
    ) -> Result<SensorPose, String>;
    fn lower_sensor(&self, grid: &Grid, sensor: &Sensor, pose: &SensorPose) -> Incidence;
    /// The sensor's volume fraction in view per cell (the consistent model).
    fn view_fractions(&self, grid: &Grid, sensor: &Sensor, pose: &SensorPose) -> Vec<f32> {
        let range = RangeAndSlices::of(sensor, grid);
        crate::lower::view::view_fractions(grid, sensor.width_px, sensor.height_px, &range, pose)
    }
    /// One sensor's per-cell vectors at a pose: by default `lower_sensor`
    /// then the pass over its incidence; the real stage 3 fuses the two
    /// (same bits, never storing the incidence). `values` are what
    /// `aggregation` gathers per cell (`cells::complements` or
    /// `cells::attenuations`).
    fn sensor_cells(
        &self,
        grid: &Grid,
        sensor: &Sensor,
        pose: &SensorPose,
        values: &[[f64; 2]],
        aggregation: Aggregation,
    ) -> Result<SensorCells, String> {
        self.sensor_cells_multi(grid, sensor, pose, &CellValues::single(values), aggregation)?
            .pop()
            .ok_or_else(|| "no set of cell values".to_string())
    }
    /// `sensor_cells` for several sets of cell values (the operating
    /// conditions), in their order; one result per set, from one lowering
    /// and one pass over it.
    fn sensor_cells_multi(
        &self,
        grid: &Grid,
        sensor: &Sensor,
        pose: &SensorPose,
        values: &CellValues,
        aggregation: Aggregation,
    ) -> Result<Vec<SensorCells>, String> {
        let incidence = self.lower_sensor(grid, sensor, pose);
        let view = (aggregation == Aggregation::ChordMean)
            .then(|| self.view_fractions(grid, sensor, pose));
        sensor_cells_in_chunks(
            &incidence,
            sensor.kind,
            values,
            aggregation,
            view.as_deref(),
            crate::limits::CHUNKS,
        )
    }
    fn separation_penalty(&self, positions_m: &[Vec3], objective: &Objective) -> f64;
}

/// A constraint or bound that a placement violates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViolatedConstraint {
    /// The constraint as written, or the bound (`s_d >= 0`).
    pub text: String,
    /// By how much, in `unit`.
    pub amount: f64,
    /// The display unit of the row's first parameter ("" for a pure number).
    pub unit: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "error", rename_all = "snake_case")]
pub enum EvalError {
    #[error("expected {expected} parameter values, got {got}")]
    WrongLength { expected: usize, got: usize },
    #[error("parameter `{name}` is not a finite number")]
    NotFinite { name: String },
    #[error("the placement violates {}", describe_violations(.violated))]
    Infeasible { violated: Vec<ViolatedConstraint> },
    #[error("no sensor pose at this placement: {message}")]
    Pose { sensor: String, message: String },
    #[error("the scenario cannot be evaluated: {message}")]
    Scenario { message: String },
    /// Every cell's weight [24] is 0, so J would be 0 (plus the separation
    /// penalty) for every placement: a cost that tells nothing.
    #[error(
        "the robot-weighted volume is 0: no cell has a weight, so J is 0 for every placement. {reason}"
    )]
    ZeroWeight { reason: String },
}

fn describe_violations(violated: &[ViolatedConstraint]) -> String {
    let texts: Vec<String> = violated
        .iter()
        .map(|v| {
            let to_si = crate::units::unit(&v.unit).map_or(1.0, |u| u.to_si);
            format!(
                "`{}` (by {})",
                v.text,
                crate::units::show(v.amount * to_si, &v.unit)
            )
        })
        .collect();
    texts.join(", ")
}

/// Where a sensor ended up.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorPlacement {
    pub name: String,
    /// Focal centre in the world frame.
    pub position_m: Vec3,
    /// Optical axis (+z of the sensor frame) in the world frame.
    pub optical_axis: Vec3,
    /// The image's up direction (-y of the sensor frame) in the world frame.
    pub image_up: Vec3,
    /// World-from-sensor rotation (sensor frame: x image right, y image
    /// down, z optical axis) as a unit quaternion (w, x, y, z), w >= 0.
    pub quaternion_wxyz: [f64; 4],
    /// Yaw, pitch, roll in degrees of the body frame (x optical axis, y
    /// image left, z image up): `R = Rz(yaw) Ry(pitch) Rx(roll)`, pitch > 0
    /// below the horizontal (`crate::lower::attitude`).
    pub yaw_pitch_roll_deg: [f64; 3],
    /// Cells this sensor sees (E^s = 1).
    pub n_seen: usize,
}

/// Wall-clock seconds of the stages of one evaluation (not serialised:
/// results must not depend on timing).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timings {
    /// The sensors that missed the cache: lowering, slice pass and return
    /// to cells [15]-[19] (one fused pass per sensor).
    pub sensors_s: f64,
    /// Fusion and cost [20]-[24], [6].
    pub fuse_s: f64,
    /// Sensors lowered in this evaluation (cache misses).
    pub sensors_lowered: usize,
}

/// The value of one placement, with its parts.
///
/// `J = so + uo + penalty`, where `so` and `uo` are the two sums of [6]
/// as they enter J (scaled by 1/N when `objective.scale_by_n`, `uo`
/// including the factor k).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    #[serde(rename = "J")]
    pub j: f64,
    pub so: f64,
    pub uo: f64,
    pub penalty: f64,
    pub coverage: Coverage,
    /// What the cells' weights stand for: the robot's, or 1 everywhere for
    /// a scenario without a robot.
    pub weighting: Weighting,
    /// The model J was computed with.
    pub model: ModelInfo,
    /// The parameters, SI units, declaration order.
    pub s: Vec<f64>,
    pub sensors: Vec<SensorPlacement>,
    /// ISO 13855's distances of the scanners and light curtains
    /// (`standards`); empty when there are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub safety: Vec<crate::prob::standards::SafetyFinding>,
    /// The guards whose distance could not be checked, and why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub safety_unchecked: Vec<crate::prob::standards::Unchecked>,
    /// With operating conditions: each one's J and parts, and its share in
    /// J (`Objective::conditions`). J's parts above are the same shares'
    /// combination of theirs, and `safety` is the first condition's.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub conditions: Vec<ConditionValue>,
    #[serde(skip)]
    pub timings: Timings,
}

/// One operating condition's value at a placement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionValue {
    pub name: String,
    /// Its weight as written, and its share in J: the normalised weight
    /// for the mean, 1 for the condition that binds the worst case, the
    /// tail's shares for the CVaR.
    pub weight: f64,
    pub share: f64,
    #[serde(rename = "J")]
    pub j: f64,
    pub so: f64,
    pub uo: f64,
    pub penalty: f64,
    pub coverage: Coverage,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub safety: Vec<crate::prob::standards::SafetyFinding>,
}

impl ConditionValue {
    /// Whether this condition alone makes J (the worst case's binding
    /// condition), among `n_conditions`.
    pub fn binds(&self, n_conditions: usize) -> bool {
        self.share == 1.0 && n_conditions > 1
    }
}

/// Counters over an evaluator's life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct EvalStats {
    pub evaluations: usize,
    /// Sensor lowerings (cache misses).
    pub lowerings: usize,
    pub cache_hits: usize,
}

/// One cached sensor placement.
struct CachedSensor {
    key: Vec<u64>,
    /// One per operating condition (one without conditions).
    cells: Vec<SensorCells>,
}

/// What one operating condition (or the scenario itself, without
/// conditions) brings to the evaluation: its priors and its safety check.
struct ConditionState {
    name: String,
    weight: f64,
    priors: Priors,
    safety: Option<crate::prob::standards::Safety>,
}

/// A most-recently-used-first list of cached placements of one sensor.
#[derive(Default)]
struct SensorCache {
    entries: Vec<Arc<CachedSensor>>,
}

impl SensorCache {
    fn get(&mut self, key: &[u64]) -> Option<Arc<CachedSensor>> {
        let i = self.entries.iter().position(|e| e.key == key)?;
        let entry = self.entries.remove(i);
        self.entries.insert(0, entry.clone());
        Some(entry)
    }

    fn put(&mut self, entry: Arc<CachedSensor>) {
        self.entries.retain(|e| e.key != entry.key);
        self.entries.insert(0, entry);
        self.entries.truncate(CACHE_ENTRIES_PER_SENSOR);
    }
}

/// Evaluates J(s) for one scenario. Thread-safe: `evaluate` takes `&self`
/// and may run on several threads at once (the caches are behind locks
/// held only to look up and insert, never while computing). Two threads
/// that miss on the same sensor placement at the same moment both lower
/// it; the results are identical and the cache keeps one.
///
/// Results are bit-identical for any thread count and any cache history:
/// a cached sensor's vectors are the ones a fresh lowering would give.
pub struct Evaluator {
    scenario: Scenario,
    grid: Grid,
    /// Per operating condition (the scenario itself without conditions):
    /// its priors and safety check.
    states: Vec<ConditionState>,
    /// What the hot loop gathers per cell from each condition's priors,
    /// `[1 - P_O(C), 1 - P_R(C)]` under the paper's model, `[mu_O(C),
    /// mu_R(C)]` under the consistent one; the conditions side by side.
    values: CellValues<'static>,
    aggregation: Aggregation,
    quadrature: Quadrature,
    polytope: Polytope,
    lowering: Arc<dyn Lowering>,
    /// Per sensor: the indices of the parameters its pose depends on.
    params_used: Vec<Vec<usize>>,
    caches: Vec<Mutex<SensorCache>>,
    evaluations: AtomicUsize,
    lowerings: AtomicUsize,
    cache_hits: AtomicUsize,
}

impl Evaluator {
    /// Lowers the grid and the priors of `scenario` once, with the real
    /// stage 3.
    pub fn new(scenario: &Scenario, progress: bool) -> Result<Evaluator, EvalError> {
        Self::with_lowering(
            scenario,
            Arc::new(crate::prob::stage3::StageThree),
            progress,
        )
    }

    /// As `new`, with another implementation of stage 3.
    pub fn with_lowering(
        scenario: &Scenario,
        lowering: Arc<dyn Lowering>,
        progress: bool,
    ) -> Result<Evaluator, EvalError> {
        if scenario.sensors.is_empty() {
            return Err(EvalError::Scenario {
                message: "it declares no sensor".into(),
            });
        }
        let grid = Grid::from_workcell(&scenario.workcell);
        let n_cells = grid.n_cells();
        if n_cells == 0 || n_cells > u32::MAX as usize {
            return Err(EvalError::Scenario {
                message: format!("{n_cells} cells is outside 1 to 2^32 - 1"),
            });
        }
        let aggregation = Aggregation::of(&scenario.objective);
        let consistent = aggregation == Aggregation::ChordMean;
        let quadrature = if consistent {
            Quadrature::Volume(VolumeWeights::of(&scenario.workcell))
        } else {
            Quadrature::Cells
        };
        // The scenario itself, or each operating condition as a scenario.
        let plain: Vec<(String, f64, Scenario)> = if scenario.conditions.is_empty() {
            vec![(String::new(), 1.0, scenario.clone())]
        } else {
            (0..scenario.conditions.len())
                .filter_map(|c| {
                    let condition = &scenario.conditions[c];
                    let s = scenario.condition(c)?;
                    Some((condition.name.clone(), condition.weight, s))
                })
                .collect()
        };
        if plain.iter().any(|(_, w, _)| !(w.is_finite() && *w > 0.0)) {
            return Err(EvalError::Scenario {
                message: "every operating condition needs a positive, finite weight".into(),
            });
        }
        let mut states = Vec::with_capacity(plain.len());
        let mut sets = Vec::with_capacity(plain.len());
        for (name, weight, plain) in plain {
            let priors = lowering.priors(&plain, &grid, progress);
            let covers = |v: &Vec<f64>| v.len() == n_cells;
            let uniform = priors.weighting == Weighting::Uniform;
            if !covers(&priors.p_obstacle)
                || !covers(&priors.p_robot)
                || ((consistent || uniform) && !covers(&priors.robot_weight))
                || (consistent && !(covers(&priors.mu_obstacle) && covers(&priors.mu_robot)))
            {
                return Err(EvalError::Scenario {
                    message: "the priors do not cover the grid".into(),
                });
            }
            refuse_zero_weight(&plain, &priors, consistent, &quadrature)?;
            let values = if consistent {
                attenuations(&priors.mu_obstacle, &priors.mu_robot)
            } else {
                complements(&priors.p_obstacle, &priors.p_robot)
            };
            sets.push(values);
            states.push(ConditionState {
                name,
                weight,
                safety: crate::prob::standards::Safety::new(&plain, &grid, &priors),
                priors,
            });
        }
        let values = {
            let refs: Vec<&[[f64; 2]]> = sets.iter().map(Vec::as_slice).collect();
            CellValues::interleave(&refs).map_err(|message| EvalError::Scenario { message })?
        };
        drop(sets);
        Ok(Evaluator {
            polytope: Polytope::from_scenario(scenario),
            params_used: scenario.sensors.iter().map(Sensor::params_used).collect(),
            caches: scenario
                .sensors
                .iter()
                .map(|_| Mutex::new(SensorCache::default()))
                .collect(),
            scenario: scenario.clone(),
            grid,
            states,
            values,
            aggregation,
            quadrature,
            lowering,
            evaluations: AtomicUsize::new(0),
            lowerings: AtomicUsize::new(0),
            cache_hits: AtomicUsize::new(0),
        })
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn priors(&self) -> &Priors {
        &self.states[0].priors
    }

    pub fn stats(&self) -> EvalStats {
        EvalStats {
            evaluations: self.evaluations.load(Ordering::Relaxed),
            lowerings: self.lowerings.load(Ordering::Relaxed),
            cache_hits: self.cache_hits.load(Ordering::Relaxed),
        }
    }

    /// J(s) and its parts. `s` is in SI units, in declaration order.
    pub fn evaluate(&self, s: &[f64]) -> Result<Evaluation, EvalError> {
        self.run(s, None, false).map(|(evaluation, _)| evaluation)
    }

    /// J(s) with sensor `skip` left out: what the placement is worth
    /// without it (`cellc report`). The same as a fresh evaluator of the
    /// scenario without that sensor, bit for bit, but the other sensors'
    /// cached vectors serve it and the left-out sensor is not lowered.
    pub fn evaluate_without(&self, s: &[f64], skip: usize) -> Result<Evaluation, EvalError> {
        let n = self.scenario.sensors.len();
        if skip >= n || n == 1 {
            return Err(EvalError::Scenario {
                message: format!("sensor {skip} cannot be left out of a scenario of {n} sensor(s)"),
            });
        }
        self.run(s, Some(skip), false)
            .map(|(evaluation, _)| evaluation)
    }

    /// Each sensor's view fraction f_s(C) per cell at placement `s` (0 or
    /// 1 under the paper's model; the cached vectors when the pose is
    /// cached), in sensor order.
    pub fn sensor_views(&self, s: &[f64]) -> Result<Vec<Vec<f32>>, EvalError> {
        self.check_placement(s)?;
        let poses = self.poses(s)?;
        let (entries, _) = self.sensor_vectors(s, &poses, None)?;
        // The view is the geometry's: the same in every condition.
        Ok(entries.iter().map(|e| e.cells[0].view.clone()).collect())
    }

    /// The weight each cell has in J's sums: w(C) (the robot's, or 1
    /// without a robot) times the cell's quadrature weight; the coverage
    /// figures are shares of their total.
    pub fn cell_weights(&self) -> Vec<f64> {
        let consistent = self.aggregation == Aggregation::ChordMean;
        let weight_limit = 1.0 - self.scenario.objective.eps;
        let priors = &self.states[0].priors;
        let robot_weight =
            uses_robot_weight(priors, consistent).then_some(priors.robot_weight.as_slice());
        (0..self.grid.n_cells())
            .map(|cell| {
                let p_r = priors.p_robot[cell];
                let w = match robot_weight {
                    Some(weight) => weight[cell],
                    None if p_r <= weight_limit => p_r,
                    None => 0.0,
                };
                match &self.quadrature {
                    Quadrature::Cells => w,
                    Quadrature::Volume(v) => w * v.weight(cell),
                }
            })
            .collect()
    }

    /// Every sensor's pose at `s`.
    fn poses(&self, s: &[f64]) -> Result<Vec<SensorPose>, EvalError> {
        self.poses_but(s, None)
    }

    /// The pose at `s` of every sensor but `skip`, in sensor order.
    fn poses_but(&self, s: &[f64], skip: Option<usize>) -> Result<Vec<SensorPose>, EvalError> {
        let sensors = &self.scenario.sensors;
        (0..sensors.len())
            .filter(|&i| skip != Some(i))
            .map(|i| {
                self.lowering
                    .sensor_pose(&self.scenario, i, s)
                    .map_err(|message| EvalError::Pose {
                        sensor: sensors[i].name.clone(),
                        message,
                    })
            })
            .collect()
    }

    /// As `evaluate`, with the fused per-cell fields (for exports).
    pub fn evaluate_with_fields(&self, s: &[f64]) -> Result<(Evaluation, CellFields), EvalError> {
        self.run(s, None, true)
            .map(|(evaluation, fields)| (evaluation, fields.unwrap_or_default()))
    }

    /// Checks that s has the right length, is finite and satisfies every
    /// constraint and bound.
    pub fn check_placement(&self, s: &[f64]) -> Result<(), EvalError> {
        let params = &self.scenario.params;
        if s.len() != params.len() {
            return Err(EvalError::WrongLength {
                expected: params.len(),
                got: s.len(),
            });
        }
        if let Some(i) = s.iter().position(|x| !x.is_finite()) {
            return Err(EvalError::NotFinite {
                name: params[i].name.clone(),
            });
        }
        let violations = self.polytope.violations(s, FEASIBILITY_TOLERANCE);
        if violations.is_empty() {
            return Ok(());
        }
        let violated = violations
            .iter()
            .map(|v| {
                let unit = self.row_unit(v.origin);
                ViolatedConstraint {
                    text: self.row_text(v.origin),
                    amount: crate::units::from_si(v.amount, &unit),
                    unit,
                }
            })
            .collect();
        Err(EvalError::Infeasible { violated })
    }

    /// The unit a row's amounts are shown in.
    fn row_unit(&self, origin: RowOrigin) -> String {
        let scenario = &self.scenario;
        match origin {
            RowOrigin::Constraint(i) => scenario.row_unit(&scenario.constraints[i].coeffs),
            RowOrigin::Lower(i) | RowOrigin::Upper(i) => &scenario.params[i].display_unit,
        }
        .to_string()
    }

    fn row_text(&self, origin: RowOrigin) -> String {
        let params = &self.scenario.params;
        let bound = |i: usize, op: &str, value: f64| {
            let p = &params[i];
            let shown = crate::units::from_si(value, &p.display_unit);
            format!("{} {op} {shown}{}", p.name, p.display_unit)
        };
        match origin {
            RowOrigin::Constraint(i) => self.scenario.constraints[i].text.clone(),
            RowOrigin::Lower(i) => bound(i, ">=", params[i].lower),
            RowOrigin::Upper(i) => bound(i, "<=", params[i].upper),
        }
    }

    /// Every sensor's per-cell vectors at s but `skip`'s: from the cache,
    /// or lowered and passed (then cached). Also the time the misses took.
    /// `poses` holds the poses of those sensors (`poses_but`).
    fn sensor_vectors(
        &self,
        s: &[f64],
        poses: &[SensorPose],
        skip: Option<usize>,
    ) -> Result<(Vec<Arc<CachedSensor>>, Timings), EvalError> {
        let sensors = &self.scenario.sensors;
        let keys: Vec<Vec<u64>> = self
            .params_used
            .iter()
            .map(|used| used.iter().map(|&i| s[i].to_bits()).collect())
            .collect();
        let wanted = |i: usize| skip != Some(i);
        let mut cached: Vec<Option<Arc<CachedSensor>>> = keys
            .iter()
            .zip(&self.caches)
            .enumerate()
            .map(|(i, (key, cache))| {
                if wanted(i) {
                    lock(cache).get(key)
                } else {
                    None
                }
            })
            .collect();
        let missing: Vec<usize> = (0..sensors.len())
            .filter(|&i| wanted(i) && cached[i].is_none())
            .collect();
        let used = sensors.len() - usize::from(skip.is_some());
        self.cache_hits
            .fetch_add(used - missing.len(), Ordering::Relaxed);
        self.lowerings.fetch_add(missing.len(), Ordering::Relaxed);
        // One sensor at a time: the fused pass is parallel inside (chunks of
        // image rows) and keeps both cores busy, so passing several sensors
        // at once would only multiply the accumulators in memory (80 MB
        // per sensor on the paper's grid) without any gain in speed.
        let fresh = missing
            .iter()
            .map(|&i| {
                let started = Instant::now();
                let cells = self
                    .lowering
                    .sensor_cells_multi(
                        &self.grid,
                        &sensors[i],
                        &poses[i - usize::from(skip.is_some_and(|k| i > k))],
                        &self.values,
                        self.aggregation,
                    )
                    .map_err(|message| EvalError::Scenario {
                        message: format!("sensor `{}`: {message}", sensors[i].name),
                    })?;
                let sensor_s = started.elapsed().as_secs_f64();
                Ok((
                    i,
                    Arc::new(CachedSensor {
                        key: keys[i].clone(),
                        cells,
                    }),
                    sensor_s,
                ))
            })
            .collect::<Result<Vec<(usize, Arc<CachedSensor>, f64)>, EvalError>>()?;
        let mut timings = Timings {
            sensors_lowered: missing.len(),
            ..Timings::default()
        };
        for (i, entry, sensor_s) in fresh {
            lock(&self.caches[i]).put(entry.clone());
            cached[i] = Some(entry);
            timings.sensors_s += sensor_s;
        }
        Ok((cached.into_iter().flatten().collect(), timings))
    }

    /// J(s), every sensor but `skip` taking part.
    fn run(
        &self,
        s: &[f64],
        skip: Option<usize>,
        want_fields: bool,
    ) -> Result<(Evaluation, Option<CellFields>), EvalError> {
        self.check_placement(s)?;
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        // The poses, scenario and vectors of the sensors that take part.
        let poses = self.poses_but(s, skip)?;
        let (entries, mut timings) = self.sensor_vectors(s, &poses, skip)?;
        let reduced;
        let scenario = match skip {
            None => &self.scenario,
            Some(i) => {
                let mut r = self.scenario.clone();
                r.sensors.remove(i);
                reduced = r;
                &reduced
            }
        };
        let sensors = &scenario.sensors;
        let started = Instant::now();
        let objective = &self.scenario.objective;
        let consistent = self.aggregation == Aggregation::ChordMean;
        let positions: Vec<Vec3> = poses.iter().map(|p| p.position_m).collect();
        let separation = self.lowering.separation_penalty(&positions, objective);
        // Each condition's cost; the fields are the first condition's.
        let mut values = Vec::with_capacity(self.states.len());
        let mut fields = None;
        for (c, state) in self.states.iter().enumerate() {
            let views: Vec<&SensorCells> = entries.iter().map(|e| &e.cells[c]).collect();
            let priors = &state.priors;
            let robot_weight =
                uses_robot_weight(priors, consistent).then_some(priors.robot_weight.as_slice());
            let (terms, f) = fuse_and_cost(
                &views,
                &priors.p_obstacle,
                &priors.p_robot,
                robot_weight,
                objective,
                &self.quadrature,
                want_fields && c == 0,
            );
            if c == 0 {
                fields = f;
            }
            let (safety, unchecked) = match &state.safety {
                Some(safety) => safety.check(scenario, &poses),
                None => Default::default(),
            };
            let penalty =
                separation + crate::prob::standards::penalty(&safety, objective.safety_weight);
            values.push((terms, penalty, safety, unchecked));
        }
        timings.fuse_s = started.elapsed().as_secs_f64();
        let (j, so, uo, penalty, coverage, conditions) = if self.scenario.conditions.is_empty() {
            let (terms, penalty, _, _) = &values[0];
            (
                terms.so + terms.uo + penalty,
                terms.so,
                terms.uo,
                *penalty,
                terms.coverage,
                Vec::new(),
            )
        } else {
            self.combine(&values)
        };
        let (_, _, safety, safety_unchecked) = values.swap_remove(0);
        let placements = sensors
            .iter()
            .zip(&poses)
            .zip(entries.iter().map(|e| &e.cells[0]))
            .map(|((sensor, pose), cells)| SensorPlacement {
                name: sensor.name.clone(),
                position_m: pose.position_m,
                optical_axis: attitude::optical_axis(&pose.rotation),
                image_up: attitude::image_up(&pose.rotation),
                quaternion_wxyz: attitude::quaternion_wxyz(&pose.rotation),
                yaw_pitch_roll_deg: attitude::yaw_pitch_roll(&pose.rotation).map(f64::to_degrees),
                n_seen: cells.seen.iter().filter(|&&x| x).count(),
            })
            .collect();
        let evaluation = Evaluation {
            j,
            so,
            uo,
            penalty,
            coverage,
            weighting: self.states[0].priors.weighting,
            model: objective.model_info(),
            s: s.to_vec(),
            sensors: placements,
            safety,
            safety_unchecked,
            conditions,
            timings,
        };
        Ok((evaluation, fields))
    }

    /// The operating conditions' costs combined as `Objective::conditions`
    /// asks: J, its parts and coverage (the same shares' combination), and
    /// each condition's value with its share.
    #[allow(clippy::type_complexity)]
    fn combine(
        &self,
        values: &[(CostTerms, f64, Vec<SafetyFinding>, Vec<Unchecked>)],
    ) -> (f64, f64, f64, f64, Coverage, Vec<ConditionValue>) {
        let costs: Vec<f64> = values
            .iter()
            .map(|(t, penalty, _, _)| t.so + t.uo + penalty)
            .collect();
        let weights: Vec<f64> = self.states.iter().map(|s| s.weight).collect();
        let shares = condition_shares(&costs, &weights, self.scenario.objective.conditions);
        // J as the least cost plus the shares of the excesses: conditions
        // with equal costs give that cost exactly, whatever the weights.
        let least = costs.iter().copied().fold(f64::INFINITY, f64::min);
        let j = least
            + costs
                .iter()
                .zip(&shares)
                .map(|(c, w)| w * (c - least))
                .sum::<f64>();
        let mix = |part: &dyn Fn(usize) -> f64| -> f64 {
            (0..values.len()).map(|c| shares[c] * part(c)).sum()
        };
        let cov = |c: usize| values[c].0.coverage;
        let coverage = Coverage {
            clear: mix(&|c| cov(c).clear),
            shadowed: mix(&|c| cov(c).shadowed),
            unobserved: mix(&|c| cov(c).unobserved),
            unviewed: mix(&|c| cov(c).unviewed),
            saturated: mix(&|c| cov(c).saturated),
            weight_cells: mix(&|c| cov(c).weight_cells),
        };
        let conditions = self
            .states
            .iter()
            .zip(values)
            .zip(&shares)
            .zip(&costs)
            .map(
                |(((state, (terms, penalty, safety, _)), &share), &j)| ConditionValue {
                    name: state.name.clone(),
                    weight: state.weight,
                    share,
                    j,
                    so: terms.so,
                    uo: terms.uo,
                    penalty: *penalty,
                    coverage: terms.coverage,
                    safety: safety.clone(),
                },
            )
            .collect();
        (
            j,
            mix(&|c| values[c].0.so),
            mix(&|c| values[c].0.uo),
            mix(&|c| values[c].1),
            coverage,
            conditions,
        )
    }
}

/// Each condition's share in J (summing to 1) for costs `costs` and
/// weights `weights` (positive): the normalised weights for the mean; all
/// of it on the first costliest condition for the worst case; for the
/// CVaR at `alpha`, the normalised weights of the costliest conditions
/// until they hold `alpha` of the weight (the last one in part), rescaled
/// to 1.
pub fn condition_shares(costs: &[f64], weights: &[f64], how: ConditionObjective) -> Vec<f64> {
    let total: f64 = weights.iter().sum();
    let mut shares = vec![0.0; costs.len()];
    if costs.is_empty() || total.is_nan() || total <= 0.0 {
        return shares;
    }
    // The costliest first; ties in declaration order.
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    match how {
        ConditionObjective::Mean => {
            for (s, w) in shares.iter_mut().zip(weights) {
                *s = w / total;
            }
        }
        ConditionObjective::Worst => shares[order[0]] = 1.0,
        ConditionObjective::Cvar(alpha) => {
            let alpha = alpha.clamp(f64::MIN_POSITIVE, 1.0);
            let mut left = alpha;
            for &c in &order {
                let w = weights[c] / total;
                let take = w.min(left);
                shares[c] = take / alpha;
                left -= take;
                if left <= 0.0 {
                    break;
                }
            }
        }
    }
    shares
}

/// Whether the cost weighs the cells by `Priors::robot_weight` (the
/// consistent model's rule, or 1 everywhere without a robot) rather than by
/// the paper's `P_R` where `P_R <= 1 - eps`.
fn uses_robot_weight(priors: &Priors, consistent: bool) -> bool {
    consistent || priors.weighting == Weighting::Uniform
}

/// Refuses priors in which every cell weighs 0: J would then be 0 (plus
/// the separation penalty) whatever the sensors see, and a search would
/// stop at its start with a meaningless J* = 0. `cellc check` finds the
/// causes it can decide from the geometry (`cell::check::zero_weight`);
/// this catches the rest. The sum is in cell order, so its verdict does not
/// depend on the thread count.
fn refuse_zero_weight(
    scenario: &Scenario,
    priors: &Priors,
    consistent: bool,
    quadrature: &Quadrature,
) -> Result<(), EvalError> {
    let weight_limit = 1.0 - scenario.objective.eps;
    let weighed = |cell: usize| -> f64 {
        let w = if uses_robot_weight(priors, consistent) {
            priors.robot_weight[cell]
        } else if priors.p_robot[cell] <= weight_limit {
            priors.p_robot[cell]
        } else {
            0.0
        };
        match quadrature {
            Quadrature::Cells => w,
            Quadrature::Volume(v) => w * v.weight(cell),
        }
    };
    if (0..priors.p_robot.len()).any(|cell| weighed(cell) > 0.0) {
        return Ok(());
    }
    let eps = scenario.objective.eps;
    let names = scenario
        .robots
        .iter()
        .map(|r| format!("`{}`", r.name))
        .collect::<Vec<_>>()
        .join(", ");
    let reason = match scenario.robots.first() {
        None => "The weights are 1 without a robot, so the priors are not the scenario's.".into(),
        Some(_) if priors.p_robot.iter().all(|&p| p == 0.0) => format!(
            "Robot {names} fills no cell in any of its sampled configurations: move its base into \
             the work cell or widen the extent.",
        ),
        Some(_) => format!(
            "Every point robot {names} reaches is inside it in more than 1 - eps = {} of its \
             sampled configurations (eps {eps}): it never moves enough to leave a weight. Sample \
             more configurations, check that its joints move its links, or lower `eps`.",
            1.0 - eps
        ),
    };
    Err(EvalError::ZeroWeight { reason })
}

/// Locks a cache; a panic on another thread while it held the lock leaves
/// the list itself consistent, so the poison is ignored.
fn lock(cache: &Mutex<SensorCache>) -> std::sync::MutexGuard<'_, SensorCache> {
    cache
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}
