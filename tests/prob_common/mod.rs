//! Shared by the stage 4 tests: small scenarios built in code, a stand-in
//! for stage 3 that serves hand-built incidences, and a plain loop-based
//! reference implementation of both models (docs/model.md: the paper's
//! sections on slices, cells, fusion and cost, and the consistent model)
//! over the rows of the incidence matrices, written for obviousness, not
//! speed.
#![allow(dead_code)]

use cellc::ir::*;
use cellc::lower::{Grid, Incidence, Priors, SensorPose};
use cellc::prob::Lowering;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A scenario with `n_sensors` sensors on circles, sensor i driven by
/// parameter `p{i}` in [0, n_placements - 1], and a work cell of `dims`
/// cells of 1 m.
pub fn scenario(
    dims: [usize; 3],
    kinds: &[SensorKind],
    n_placements: usize,
    objective: Objective,
) -> Scenario {
    let sensors = kinds
        .iter()
        .enumerate()
        .map(|(i, &kind)| Sensor {
            name: format!("sensor{i}"),
            kind,
            projection: Projection::Pinhole,
            width_px: 1,
            height_px: 1,
            fov_h_rad: 1.0,
            fov_v_rad: 1.0,
            range_m: None,
            resolution_m: None,
            slice_m: 1.0,
            slice_growth: 0.0,
            response_s: None,
            detection_m: None,
            slice_declared: true,
            subrays: 1,
            mount: Mount::Circle {
                centre: [0.0; 3].map(Affine::constant),
                radius_m: 1.0,
                normal: [0.0, 0.0, 1.0],
                start_dir: [1.0, 0.0, 0.0],
                from_rad: 0.0,
                to_rad: 1.0,
                at: Affine::param(i),
            },
            orientation: Orientation::Direction {
                dir: [1.0, 0.0, 0.0],
                up: [0.0, 0.0, 1.0],
            },
            preset: None,
            span: None,
        })
        .collect();
    let params = (0..kinds.len())
        .map(|i| Param {
            name: format!("p{i}"),
            dimension: Dimension::None,
            lower: 0.0,
            upper: (n_placements - 1) as f64,
            start: 0.0,
            display_unit: String::new(),
            span: None,
        })
        .collect();
    Scenario {
        name: "test".into(),
        files: Vec::new(),
        workcell: Workcell {
            min_m: [0.0; 3],
            max_m: [
                (dims[0] - 1) as f64,
                (dims[1] - 1) as f64,
                (dims[2] - 1) as f64,
            ],
            cell_m: 1.0,
            span: None,
        },
        obstacles: Vec::new(),
        occupancy: Vec::new(),
        robots: Vec::new(),
        sensors,
        params,
        constraints: Vec::new(),
        objective,
        solver: SolverSettings::default(),
        conditions: Vec::new(),
    }
}

/// Stage 3 stand-in: fixed priors, and for sensor i at `p_i = t` the
/// incidence `incidences[i][round(t)]`. The pose's focal centre is
/// `(i, t, 0)`, which carries the choice to `lower_sensor`.
pub struct FakeLowering {
    pub priors: Priors,
    pub incidences: Vec<Vec<Incidence>>,
    /// The view fractions per sensor and placement (`fake_view` when `None`).
    pub views: Option<Vec<Vec<Vec<f32>>>>,
    pub lowerings: AtomicUsize,
}

impl FakeLowering {
    pub fn new(priors: Priors, incidences: Vec<Vec<Incidence>>) -> Self {
        FakeLowering {
            priors,
            incidences,
            views: None,
            lowerings: AtomicUsize::new(0),
        }
    }
}

/// The stand-in's separation penalty: squared shortfall of each pair's
/// distance below the separation.
pub fn penalty(positions_m: &[Vec3], objective: &Objective) -> f64 {
    let mut total = 0.0;
    for a in 0..positions_m.len() {
        for b in a + 1..positions_m.len() {
            let d: f64 = (0..3)
                .map(|k| (positions_m[a][k] - positions_m[b][k]).powi(2))
                .sum::<f64>()
                .sqrt();
            total += objective.separation_weight * (objective.separation_m - d).max(0.0).powi(2);
        }
    }
    total
}

impl Lowering for FakeLowering {
    fn priors(&self, _scenario: &Scenario, _grid: &Grid, _progress: bool) -> Priors {
        self.priors.clone()
    }
    fn sensor_pose(
        &self,
        _scenario: &Scenario,
        sensor_index: usize,
        s: &[f64],
    ) -> Result<SensorPose, String> {
        Ok(SensorPose {
            position_m: [sensor_index as f64, s[sensor_index], 0.0],
            rotation: IDENTITY,
            projection: cellc::lower::PixelRays::Pinhole { k: IDENTITY },
        })
    }
    fn lower_sensor(&self, _grid: &Grid, _sensor: &Sensor, pose: &SensorPose) -> Incidence {
        self.lowerings.fetch_add(1, Ordering::Relaxed);
        self.incidences[pose.position_m[0] as usize][pose.position_m[1].round() as usize].clone()
    }
    fn view_fractions(&self, grid: &Grid, _sensor: &Sensor, pose: &SensorPose) -> Vec<f32> {
        let (sensor, placement) = (
            pose.position_m[0] as usize,
            pose.position_m[1].round() as usize,
        );
        match &self.views {
            Some(views) => views[sensor][placement].clone(),
            None => fake_view(sensor, placement, grid.n_cells()),
        }
    }
    fn separation_penalty(&self, positions_m: &[Vec3], objective: &Objective) -> f64 {
        penalty(positions_m, objective)
    }
}

/// The stand-in's view fractions of sensor `sensor` at placement
/// `placement`: a fixed pattern of k/27 with zeros, ones and fractions.
pub fn fake_view(sensor: usize, placement: usize, n_cells: usize) -> Vec<f32> {
    (0..n_cells)
        .map(|c| ((sensor * 7 + placement * 3 + c * 5) % 31).min(27) as f32 / 27.0)
        .collect()
}

/// The three models the tests run: the paper's with each aggregation, and
/// the consistent one.
pub const MODELS: [(Model, Aggregate); 3] = [
    (Model::Paper, Aggregate::Union),
    (Model::Paper, Aggregate::Mean),
    (Model::Consistent, Aggregate::Union),
];

/// The default objective under one of `MODELS`.
pub fn objective(model: (Model, Aggregate)) -> Objective {
    Objective {
        model: model.0,
        aggregate: model.1,
        ..Objective::default()
    }
}

/// A tiny deterministic generator (SplitMix64), so that random inputs need
/// no extra dependency and are reproducible from a seed.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A probability that is often exactly 0 or 1.
    pub fn probability(&mut self) -> f64 {
        match self.below(6) {
            0 | 1 => 0.0,
            2 => 1.0,
            _ => self.unit(),
        }
    }
}

/// Random priors: some walls (P_O = 1), some certain robot (P_R = 1), and
/// their attenuations for bodies 0.3 m (obstacles) and 0.15 m (robot) thick.
pub fn random_priors(rng: &mut SplitMix, n_cells: usize) -> Priors {
    let p_obstacle: Vec<f64> = (0..n_cells)
        .map(|_| {
            if rng.below(4) == 0 {
                rng.probability()
            } else {
                0.0
            }
        })
        .collect();
    let p_robot: Vec<f64> = (0..n_cells).map(|_| rng.probability()).collect();
    priors_with_attenuation(p_obstacle, p_robot)
}

/// Priors from P_O and P_R, with attenuations for bodies 0.3 m (obstacles)
/// and 0.15 m (robot) thick.
pub fn priors_with_attenuation(p_obstacle: Vec<f64>, p_robot: Vec<f64>) -> Priors {
    use cellc::lower::obstacle::attenuation;
    Priors {
        mu_obstacle: p_obstacle.iter().map(|&p| attenuation(p, 0.3)).collect(),
        mu_robot: p_robot.iter().map(|&p| attenuation(p, 0.15)).collect(),
        // The weight [24] of the consistent model, for eps = 0.01 (the
        // tests' objectives), halved where P_R is 1/2 to tell it from P_R.
        robot_weight: p_robot
            .iter()
            .map(|&p| match p {
                0.5 => 0.25,
                p if p <= 0.99 => p,
                _ => 0.0,
            })
            .collect(),
        p_obstacle,
        p_robot,
        weighting: cellc::lower::Weighting::Robot,
    }
}

/// A random incidence: per pixel a random set of distinct cells in random
/// order with non-decreasing random bins (some pixels empty, some cells
/// never seen).
pub fn random_incidence(
    rng: &mut SplitMix,
    n_cells: usize,
    width: u32,
    height: u32,
    max_per_pixel: usize,
) -> Incidence {
    let mut pixel_ptr = vec![0u64];
    let mut cells = Vec::new();
    let mut bins = Vec::new();
    let mut chords = Vec::new();
    for _ in 0..width * height {
        let n = rng.below(max_per_pixel.min(n_cells) + 1);
        let mut chosen: Vec<u32> = Vec::new();
        while chosen.len() < n {
            let c = rng.below(n_cells) as u32;
            if !chosen.contains(&c) {
                chosen.push(c);
            }
        }
        let mut bin = rng.below(3) as u32;
        for c in chosen {
            cells.push(c);
            bins.push(bin);
            chords.push(0.05 + 1.6 * rng.unit());
            bin += rng.below(2) as u32;
        }
        pixel_ptr.push(cells.len() as u64);
    }
    Incidence {
        n_cells,
        width,
        height,
        pixel_ptr,
        cells,
        bins,
        chords,
    }
}

/// The reference result: J, its sums and the fused per-cell fields.
pub struct Reference {
    pub j: f64,
    pub so: f64,
    pub uo: f64,
    pub penalty: f64,
    pub p_ga: Vec<f64>,
    pub p_vda: Vec<f64>,
    pub p_so: Vec<f64>,
    pub p_uo: Vec<f64>,
}

/// The incidence matrix A of docs/model.md section 4, read from stage 3's
/// reference sparse matrix (`Incidence::to_faer`): for each row (slice,
/// pixel-major, then depth) the cells with A = 1 and the row's pixel.
pub fn matrix_rows(incidence: &Incidence) -> (Vec<Vec<usize>>, Vec<usize>) {
    let a = incidence.to_faer();
    let symbolic = a.symbolic();
    let (row_ptr, col_idx) = (symbolic.row_ptr(), symbolic.col_idx());
    let values = a.val();
    let rows = (0..a.nrows())
        .map(|r| {
            (row_ptr[r] as usize..row_ptr[r + 1] as usize)
                .filter(|&k| values[k] == 1.0)
                .map(|k| col_idx[k] as usize)
                .collect()
        })
        .collect();
    let row_pixel = incidence
        .row_pixels_and_bins()
        .iter()
        .map(|&(p, _)| p as usize)
        .collect();
    (rows, row_pixel)
}

/// The chord matrix L (`Incidence::to_faer_chords`) by rows: the
/// `(cell, chord)` pairs of each slice.
pub fn chord_rows(incidence: &Incidence) -> Vec<Vec<(usize, f64)>> {
    let l = incidence.to_faer_chords();
    let symbolic = l.symbolic();
    let (row_ptr, col_idx) = (symbolic.row_ptr(), symbolic.col_idx());
    let values = l.val();
    (0..l.nrows())
        .map(|r| {
            (row_ptr[r] as usize..row_ptr[r + 1] as usize)
                .map(|k| (col_idx[k] as usize, values[k]))
                .collect()
        })
        .collect()
}

/// Both models by plain loops: per sensor the slice priors ([8], [11]:
/// products over the cells of each row of A; consistent: `1 - exp(-L mu)`
/// over the rows of the chord matrix L), the recurrences as printed, the
/// return to cells over the columns of A ([19], union or mean) or of L
/// (the chord-weighted mean, mixed with the neutral values by the view
/// fraction `views[s]`, all 1 when `None`), then [20]-[24] and [6].
pub fn reference(
    sensors: &[(SensorKind, &Incidence, Option<&[f32]>)],
    priors: &Priors,
    objective: &Objective,
    positions_m: &[Vec3],
    dims: [usize; 3],
) -> Reference {
    let n = priors.p_obstacle.len();
    let consistent = objective.model == Model::Consistent;
    let mut per_sensor = Vec::new();
    for &(kind, incidence, view) in sensors {
        let (a, row_pixel) = matrix_rows(incidence);
        let l = chord_rows(incidence);
        let rows = a.len();
        let slice_prior = |p: &[f64], mu: &[f64], r: usize| -> f64 {
            if consistent {
                let depth: f64 = l[r].iter().map(|&(i, chord)| chord * mu[i]).sum();
                1.0 - (-depth).exp()
            } else {
                1.0 - a[r].iter().map(|&i| 1.0 - p[i]).product::<f64>()
            }
        };
        let o: Vec<f64> = (0..rows)
            .map(|r| slice_prior(&priors.p_obstacle, &priors.mu_obstacle, r))
            .collect();
        let rr: Vec<f64> = (0..rows)
            .map(|r| slice_prior(&priors.p_robot, &priors.mu_robot, r))
            .collect();
        // The columns of L: the rows that hold each cell, with the chords.
        let mut holding_rows = vec![Vec::new(); n];
        let mut holding_chords = vec![Vec::new(); n];
        for (r, entries) in l.iter().enumerate() {
            for &(i, chord) in entries {
                holding_rows[i].push(r);
                holding_chords[i].push(chord);
            }
        }
        let mut rays = vec![Vec::new(); incidence.n_pixels()];
        for (r, &p) in row_pixel.iter().enumerate() {
            rays[p].push(r);
        }
        let mut ga = vec![0.0; rows];
        let mut vda = vec![0.0; rows];
        for ray in &rays {
            let m = ray.len();
            match kind {
                SensorKind::Depth => {
                    // [15], [17], then [16], [18], each product written out.
                    let onr: Vec<f64> = (0..m)
                        .map(|k| o[ray[k]] * (0..k).map(|l| 1.0 - rr[ray[l]]).product::<f64>())
                        .collect();
                    let rno: Vec<f64> = (0..m)
                        .map(|k| rr[ray[k]] * (0..k).map(|l| 1.0 - o[ray[l]]).product::<f64>())
                        .collect();
                    for j in 0..m {
                        ga[ray[j]] = 1.0 - (0..j).map(|k| 1.0 - onr[k]).product::<f64>();
                        vda[ray[j]] = 1.0 - (0..j).map(|k| 1.0 - rno[k]).product::<f64>();
                    }
                }
                SensorKind::Presence => {
                    let h = (0..m).find(|&j| o[ray[j]] == 1.0).unwrap_or(m);
                    for j in 0..m {
                        if j >= h {
                            ga[ray[j]] = 1.0;
                            vda[ray[j]] = 0.0;
                            continue;
                        }
                        let nr: f64 = (0..h)
                            .filter(|&k| k != j)
                            .map(|k| 1.0 - rr[ray[k]])
                            .product();
                        let free: f64 = (0..h)
                            .filter(|&k| k != j)
                            .map(|k| 1.0 - o[ray[k]])
                            .product();
                        ga[ray[j]] = nr * (1.0 - free);
                        vda[ray[j]] = 1.0 - nr;
                    }
                }
            }
        }
        let mut cell_ga = vec![0.0; n];
        let mut cell_vda = vec![0.0; n];
        let mut seen = vec![false; n];
        for i in 0..n {
            let holding = &holding_rows[i];
            seen[i] = !holding.is_empty();
            if !seen[i] {
                continue;
            }
            if consistent {
                let chords = &holding_chords[i];
                let total: f64 = chords.iter().sum();
                let mean = |p: &[f64]| {
                    holding
                        .iter()
                        .zip(chords)
                        .map(|(&r, c)| c * p[r])
                        .sum::<f64>()
                        / total
                };
                let f = f64::from(view.map_or(1.0, |v| v[i]));
                seen[i] = f > 0.0;
                cell_ga[i] = f * mean(&ga) + (1.0 - f);
                cell_vda[i] = f * mean(&vda);
                continue;
            }
            match objective.aggregate {
                Aggregate::Union => {
                    cell_ga[i] = 1.0 - holding.iter().map(|&r| 1.0 - ga[r]).product::<f64>();
                    cell_vda[i] = 1.0 - holding.iter().map(|&r| 1.0 - vda[r]).product::<f64>();
                }
                Aggregate::Mean => {
                    cell_ga[i] = holding.iter().map(|&r| ga[r]).sum::<f64>() / holding.len() as f64;
                    cell_vda[i] =
                        holding.iter().map(|&r| vda[r]).sum::<f64>() / holding.len() as f64;
                }
            }
        }
        per_sensor.push((cell_ga, cell_vda, seen));
    }
    let mut out = Reference {
        j: 0.0,
        so: 0.0,
        uo: 0.0,
        penalty: penalty(positions_m, objective),
        p_ga: vec![0.0; n],
        p_vda: vec![0.0; n],
        p_so: vec![0.0; n],
        p_uo: vec![0.0; n],
    };
    let mut sum_so = 0.0;
    let mut sum_uo = 0.0;
    for i in 0..n {
        let seeing: Vec<usize> = (0..per_sensor.len())
            .filter(|&s| per_sensor[s].2[i])
            .collect();
        let (p_ga, p_vda) = if seeing.is_empty() {
            (1.0, 0.0)
        } else {
            (
                seeing.iter().map(|&s| per_sensor[s].0[i]).product::<f64>(),
                1.0 - seeing
                    .iter()
                    .map(|&s| 1.0 - per_sensor[s].1[i])
                    .product::<f64>(),
            )
        };
        let p_so = p_ga * (1.0 - priors.p_obstacle[i]);
        let p_uo = p_vda * priors.p_obstacle[i];
        let w = if consistent {
            priors.robot_weight[i] * volume_weight(i, dims)
        } else if priors.p_robot[i] <= 1.0 - objective.eps {
            priors.p_robot[i]
        } else {
            0.0
        };
        sum_so += w * p_so;
        sum_uo += w * p_uo;
        (out.p_ga[i], out.p_vda[i], out.p_so[i], out.p_uo[i]) = (p_ga, p_vda, p_so, p_uo);
    }
    let scale = match (objective.scale_by_n, consistent) {
        (false, _) => 1.0,
        (true, false) => 1.0 / n as f64,
        (true, true) => 1.0 / volume_in_cells(dims),
    };
    out.so = scale * sum_so;
    out.uo = scale * objective.k * sum_uo;
    out.j = out.so + out.uo + out.penalty;
    out
}

/// The consistent model's quadrature weight of cell `index` of a grid of
/// `dims` that fits its work cell exactly (the tests' grids): 1/2 for each
/// axis on which the cell lies on a face of the work cell (its cube is
/// half outside).
pub fn volume_weight(index: usize, dims: [usize; 3]) -> f64 {
    let c = [
        index % dims[0],
        index / dims[0] % dims[1],
        index / (dims[0] * dims[1]),
    ];
    (0..3)
        .map(|a| {
            if dims[a] > 1 && (c[a] == 0 || c[a] + 1 == dims[a]) {
                0.5
            } else {
                1.0
            }
        })
        .product()
}

/// The work cell's volume in cells, `prod (n_a - 1)`.
pub fn volume_in_cells(dims: [usize; 3]) -> f64 {
    dims.iter().map(|&n| n.max(2) as f64 - 1.0).product()
}

/// Relative closeness, with a floor of 1e-18 so that two values both
/// (nearly) zero compare equal.
pub fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-18
}
