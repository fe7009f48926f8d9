//! Stage 2: checks over the assembled IR: feasibility of the constraints
//! (clarabel), the start point against the constraints, sensor mounts inside
//! static obstacles, and the memory the lowering would need.

use super::params::fmt_in;
use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{self, ConstraintKind, Scenario};
use crate::lower::robot::sample_contacts;
use crate::polytope::{Feasibility, Polytope};

/// The lowering is refused above this estimate of its memory.
pub const MAX_LOWERING_BYTES: f64 = 16.0 * (1u64 << 30) as f64;

impl Checker {
    pub(super) fn post_checks(&mut self, scenario: &Scenario) {
        // The start cannot satisfy constraints that nothing satisfies, and
        // no placement can put a mount anywhere.
        if self.check_feasibility(scenario) {
            self.check_start(scenario);
            let placements = Polytope::from_scenario(scenario);
            self.check_mounts(scenario, &placements);
            self.check_views(scenario, &placements);
        }
        let mut weightless = Vec::new();
        for (k, robot) in scenario.robots.iter().enumerate() {
            self.robot_spans = self.all_robot_spans.get(k).cloned().unwrap_or_default();
            let contacts = sample_contacts(robot, &scenario.obstacles);
            self.check_robot_samples(scenario, robot, &contacts);
            let before = self.diagnostics.len();
            self.check_weights(scenario, robot, &contacts);
            weightless.push(before..self.diagnostics.len());
        }
        // A robot that moves otherwise in a condition: its samples there
        // against the obstacles, and its weights, as for its own block.
        for (c, k, span) in std::mem::take(&mut self.condition_motions) {
            let (Some(condition), Some(spans)) =
                (scenario.conditions.get(c), self.all_robot_spans.get(k))
            else {
                continue;
            };
            let Some(robot) = condition.robots.get(k) else {
                continue;
            };
            self.robot_spans = super::samples::RobotSpans {
                sample: Some(span),
                ..spans.clone()
            };
            let before = self.diagnostics.len();
            let contacts = sample_contacts(robot, &scenario.obstacles);
            self.check_robot_samples(scenario, robot, &contacts);
            self.check_weights(scenario, robot, &contacts);
            for d in &mut self.diagnostics[before..] {
                d.message += &format!(" (in the condition `{}`)", condition.name);
            }
        }
        // With several robots, one whose cells all weigh 0 (it never
        // moves, say) leaves the others' weights: a warning, unless every
        // robot weighs nothing.
        if weightless.len() > 1 && weightless.iter().any(|r| r.is_empty()) {
            for range in weightless {
                for d in &mut self.diagnostics[range] {
                    if d.code == codes::ZERO_WEIGHT {
                        d.severity = crate::diag::Severity::Warning;
                        d.message += " (the other robots' cells still weigh)";
                    }
                }
            }
        }
        self.check_extent(scenario);
        self.check_memory(scenario);
        // What J means without a robot, once the scenario can be used (a
        // robot with errors, or one that may not have parsed, is not
        // missing).
        if scenario.robots.is_empty()
            && !self.robot_written
            && !self.had_load_errors
            && !self.diagnostics.iter().any(Diagnostic::is_error)
        {
            self.report_no_robot(scenario);
        }
    }

    /// False when the constraints are infeasible (reported).
    fn check_feasibility(&mut self, scenario: &Scenario) -> bool {
        if scenario.constraints.is_empty() {
            return true;
        }
        let polytope = Polytope::from_scenario(scenario);
        match polytope.feasibility() {
            Feasibility::Feasible(_) => true,
            Feasibility::Infeasible { involved } => {
                // The primary label goes on a constraint when one is involved.
                let mut rows = involved.clone();
                rows.sort_by_key(|o| !matches!(o, crate::polytope::RowOrigin::Constraint(_)));
                let Some((&first, rest)) = rows.split_first() else {
                    return false;
                };
                let (span, what) = self.row_span(scenario, first);
                let mut d = Diagnostic::error(
                    codes::INFEASIBLE_CONSTRAINTS,
                    "no parameter values satisfy these constraints together",
                    span,
                    format!("{what} conflicts with the rows labelled below"),
                )
                .with_help("relax one of the labelled constraints or bounds");
                for &origin in rest {
                    let (s, w) = self.row_span(scenario, origin);
                    d = d.with_secondary(s, format!("{w} takes part"));
                }
                self.push(d);
                false
            }
            Feasibility::Unknown(status) => {
                self.push(
                    Diagnostic::warning(
                        codes::INFEASIBLE_CONSTRAINTS,
                        format!(
                            "could not decide whether the constraints can hold together ({status})"
                        ),
                        scenario.constraints[0].span.unwrap_or_default(),
                        "these constraints",
                    )
                    .with_help("check the constraints for very large or very small coefficients"),
                );
                true
            }
        }
    }

    fn check_start(&mut self, scenario: &Scenario) {
        let s = scenario.start();
        let role = self.applied.at_role;
        for c in &scenario.constraints {
            let bad_start = c
                .coeffs
                .iter()
                .enumerate()
                .any(|(i, a)| *a != 0.0 && !self.param_spans[i].start_ok);
            if bad_start {
                continue; // its start value is already reported
            }
            // The first parameter of the row whose value came from `--at`.
            let overridden = c
                .coeffs
                .iter()
                .enumerate()
                .find_map(|(i, a)| (*a != 0.0).then(|| self.applied.at_span(i)).flatten());
            if overridden.is_some() && !role.checks_constraints() {
                continue;
            }
            let lhs: f64 = c.coeffs.iter().zip(&s).map(|(a, x)| a * x).sum();
            let scale = 1.0 + c.rhs.abs() + c.coeffs.iter().map(|a| a.abs()).sum::<f64>();
            let excess = match c.kind {
                ConstraintKind::LessEq => lhs - c.rhs,
                ConstraintKind::Equal => (lhs - c.rhs).abs(),
            };
            if excess <= 1e-9 * scale {
                continue;
            }
            let unit = scenario.row_unit(&c.coeffs);
            let values: Vec<String> = c
                .coeffs
                .iter()
                .enumerate()
                .filter(|(_, a)| **a != 0.0)
                .map(|(i, _)| {
                    format!(
                        "{} = {}",
                        scenario.params[i].name,
                        fmt_in(s[i], &scenario.params[i].display_unit)
                    )
                })
                .collect();
            let by = format!("violated by {}", fmt_in(excess, unit));
            let mut d = match overridden {
                // The culprit is the value typed on the command line.
                Some(span) => {
                    let mut d = Diagnostic::error(
                        codes::START_VIOLATES_CONSTRAINT,
                        format!("{} violates `{}`", role.point(), c.text),
                        span,
                        by,
                    )
                    .with_help(format!(
                        "at {}; {}",
                        values.join(", "),
                        role.help()
                    ));
                    d.severity = role.severity();
                    d.with_secondary(c.span.unwrap_or_default(), "the constraint")
                }
                None => Diagnostic::error(
                    codes::START_VIOLATES_CONSTRAINT,
                    format!("the start point violates `{}`", c.text),
                    c.span.unwrap_or_default(),
                    format!("{by} at the start"),
                )
                .with_help(format!(
                    "at the start {}; change the start values so that the constraint holds",
                    values.join(", ")
                )),
            };
            for (i, a) in c.coeffs.iter().enumerate() {
                if *a != 0.0 && (overridden.is_none() || self.param_spans[i].start != overridden) {
                    let span = self.param_spans[i]
                        .start
                        .unwrap_or(self.param_spans[i].name);
                    let what = if self.applied.at_span(i).is_some() {
                        "`--at` value of"
                    } else {
                        "start of"
                    };
                    d = d.with_secondary(span, format!("{what} `{}`", scenario.params[i].name));
                }
            }
            self.push(d);
        }
    }

    fn check_memory(&mut self, scenario: &Scenario) {
        let w = &scenario.workcell;
        if fits(scenario, w.cell_m) {
            return;
        }
        let bytes = lowering_bytes(scenario, w.cell_m);
        // The smallest cell (to the millimetre) whose estimate fits.
        let mut lo = w.cell_m;
        let mut hi = w.cell_m.max(1e-3);
        while !fits(scenario, hi) && hi < 1e6 {
            hi *= 2.0;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if fits(scenario, mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let fits_mm = (hi * 1000.0).ceil();
        let mut help = if fits(scenario, fits_mm / 1000.0) && fits_mm < 1e9 {
            format!("a cell of {fits_mm} mm or more fits with these images")
        } else {
            "no cell size fits with these images".to_string()
        };
        match largest_image(scenario) {
            ImageFit::Largest(width, height) => help.push_str(&format!(
                "; at this cell size, images of at most {width}x{height} fit"
            )),
            ImageFit::None => help.push_str("; at this cell size no image fits"),
            ImageFit::Mixed => help.push_str("; or use smaller images or fewer sub-rays"),
        }
        let cells = format!(
            "{} cells of {} mm",
            thousands_f64(n_cells_f64(w, w.cell_m)),
            super::format_number(w.cell_m * 1000.0)
        );
        let images = image_sizes(scenario);
        let culprit = self.applied.cell_size.or(self.applied.image_size);
        let label = match (self.applied.cell_size, self.applied.image_size) {
            (Some(_), _) => format!("{cells} ({images})"),
            (None, Some(_)) => format!("{images}, with {cells}"),
            (None, None) => cells,
        };
        let mut d = Diagnostic::error(
            codes::GRID_TOO_LARGE,
            format!(
                "lowering would need about {}, more than the limit of {}",
                gib(bytes),
                gib(MAX_LOWERING_BYTES)
            ),
            culprit.or(w.span).unwrap_or_default(),
            label,
        )
        .with_help(help);
        if culprit.is_some()
            && let Some(span) = w.span
        {
            d = d.with_secondary(span, "the work cell");
        }
        self.push(d);
    }
}

/// `12.3 GiB`, or `2.1e3 GiB` for absurd sizes.
fn gib(bytes: f64) -> String {
    let g = bytes / (1u64 << 30) as f64;
    if g < 1e6 {
        let text = format!("{g:.1}");
        format!("{} GiB", text.trim_end_matches(".0"))
    } else {
        format!("{g:.1e} GiB")
    }
}

/// Whether lowering at `cell_m` fits: the estimate within the limit, and
/// the cells countable with 32-bit indices.
fn fits(scenario: &Scenario, cell_m: f64) -> bool {
    lowering_bytes(scenario, cell_m) <= MAX_LOWERING_BYTES
        && n_cells_f64(&scenario.workcell, cell_m) <= u32::MAX as f64
}

/// The sensors' image sizes, for labels: `640x480` or `a 640x480, b 160x120`.
fn image_sizes(scenario: &Scenario) -> String {
    let mut sizes: Vec<(u32, u32)> = scenario
        .sensors
        .iter()
        .map(|s| (s.width_px, s.height_px))
        .collect();
    sizes.dedup();
    match sizes.as_slice() {
        [] => "no sensor".to_string(),
        [(w, h)] => format!("images of {w}x{h}"),
        _ => {
            let each: Vec<String> = scenario
                .sensors
                .iter()
                .map(|s| format!("{} {}x{}", s.name, s.width_px, s.height_px))
                .collect();
            format!("images {}", each.join(", "))
        }
    }
}

/// The largest image that fits at the scenario's cell size.
enum ImageFit {
    /// Width and height, of the sensors' aspect ratio.
    Largest(u32, u32),
    /// Even 1 pixel does not fit: the cells alone are too many.
    None,
    /// The sensors' images differ (or there is no sensor).
    Mixed,
}

/// When every sensor has the same image size: the largest size of the same
/// aspect ratio whose estimate fits at the scenario's cell size.
fn largest_image(scenario: &Scenario) -> ImageFit {
    let Some(first) = scenario.sensors.first() else {
        return ImageFit::Mixed;
    };
    let (w0, h0) = (first.width_px, first.height_px);
    if scenario
        .sensors
        .iter()
        .any(|s| (s.width_px, s.height_px) != (w0, h0))
    {
        return ImageFit::Mixed;
    }
    let at = |width: u32| {
        let height = ((width as f64 * h0 as f64 / w0 as f64).round() as u32).max(1);
        (width, height)
    };
    let fits_at = |width: u32| {
        let (w, h) = at(width);
        fits(
            &scenario.clone().with_image_size(w, h),
            scenario.workcell.cell_m,
        )
    };
    if !fits_at(1) {
        return ImageFit::None;
    }
    let (mut lo, mut hi) = (1u32, w0);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if fits_at(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (width, height) = at(lo);
    ImageFit::Largest(width, height)
}

/// `4,008,005,001` for a float count.
fn thousands_f64(n: f64) -> String {
    if n < 1e18 {
        super::thousands(n as usize)
    } else {
        format!("{n:.3e}")
    }
}

/// N as a float, without overflow for absurd grids.
fn n_cells_f64(w: &ir::Workcell, cell_m: f64) -> f64 {
    (0..3)
        .map(|a| ((w.max_m[a] - w.min_m[a]) / cell_m).round() + 1.0)
        .product()
}

/// The estimate of the peak memory of any command on the scenario at cell
/// side `cell_m`, bytes: the larger of an evaluation's (what `eval`,
/// `solve` and `sweep` hold) and a stored lowering's (`cellc lower`).
///
/// An evaluation holds, per cell: the priors and the values its hot loop
/// gathers (`EVAL_PRIORS_BYTES`), for every sensor pass running at once
/// (one per thread: the solver polls in parallel) the pass's accumulators,
/// the sensor's view fractions and its result (`EVAL_PASS_BYTES`), and the
/// cached sensor results (`CACHED_SENSOR_BYTES` each,
/// `CACHE_ENTRIES_PER_SENSOR` per sensor), all of it once per operating
/// condition; times `ALLOCATOR_SLACK`, the
/// measured excess of the peak resident memory over those (freed blocks
/// kept for reuse, fragmentation), plus `FIXED_BYTES`. A stored lowering
/// holds the priors and one sensor's incidence: 16 bytes (cell, bin,
/// chord) for each of at most `w * h * k^2 * ceil(diagonal / cell)`
/// entries (every ray crossing the whole work cell).
/// `tests/memory_estimate.rs` holds the estimate against measured peaks.
pub fn lowering_bytes(scenario: &Scenario, cell_m: f64) -> f64 {
    let w = &scenario.workcell;
    let n = n_cells_f64(w, cell_m);
    let consistent = scenario.objective.model == ir::Model::Consistent;
    let priors = if consistent {
        EVAL_PRIORS_BYTES[0]
    } else {
        EVAL_PRIORS_BYTES[1]
    };
    let threads = rayon::current_num_threads().max(1) as f64;
    // Each operating condition has its own priors, accumulators and
    // results (the walk of the rays is shared).
    let conditions = scenario.conditions.len().max(1) as f64;
    let cache = scenario.sensors.len() as f64
        * crate::limits::CACHE_ENTRIES_PER_SENSOR as f64
        * CACHED_SENSOR_BYTES;
    let evaluation =
        ALLOCATOR_SLACK * n * conditions * (priors + threads * EVAL_PASS_BYTES + cache)
            + FIXED_BYTES;
    let diagonal: f64 = (0..3)
        .map(|a| (w.max_m[a] - w.min_m[a]).powi(2))
        .sum::<f64>()
        .sqrt();
    let steps = (diagonal / cell_m).ceil();
    let incidence = scenario
        .sensors
        .iter()
        .map(|s| s.width_px as f64 * s.height_px as f64 * (s.subrays as f64).powi(2) * steps * 16.0)
        .fold(0.0, f64::max);
    let lowering = n * priors + incidence + FIXED_BYTES;
    evaluation.max(lowering)
}

/// Per cell, the priors and the hot loop's values: under the consistent
/// model P_O, P_R, mu_O, mu_R and the weight (8 bytes each) and the
/// gathered pair (16); under the paper's P_O, P_R and the pair, and the
/// sampling's transient counts.
const EVAL_PRIORS_BYTES: [f64; 2] = [56.0, 48.0];

/// Per cell and concurrent sensor pass: the chunks' accumulators, the view
/// fractions (f32) and the result.
const EVAL_PASS_BYTES: f64 = (crate::limits::CHUNKS * crate::limits::ACCUMULATOR_BYTES
    + 4
    + crate::limits::SENSOR_CELLS_BYTES) as f64;

/// Per cell, one cached sensor result.
const CACHED_SENSOR_BYTES: f64 = crate::limits::SENSOR_CELLS_BYTES as f64;

/// The measured peak over the allocations above (1.3 at most on the
/// development machine, for `eval` and `solve` from 0.4 to 7 million cells;
/// a `solve` of the quickstart at 1.2 cm once peaked 4 % above 1.5, when
/// its parallel polls overlapped their passes).
const ALLOCATOR_SLACK: f64 = 1.6;

/// The process without its per-cell data: code, threads, buffers.
const FIXED_BYTES: f64 = 64.0 * 1024.0 * 1024.0;
