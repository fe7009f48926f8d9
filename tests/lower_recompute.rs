//! J recomputed from the files of `cellc lower --out` alone, with the
//! formulas of docs/ir.md written as plain loops over the exported arrays
//! (nothing of cellc's engine is called to recompute), against the
//! evaluator's J: both models, a depth and a presence sensor, a wall, an
//! operator and a robot. `ir_numpy.py` does the same with numpy and scipy
//! where they are installed (`exports_recompute_with_numpy`).

use cellc::cli::lower::lower_and_write;
use cellc::ir::{Aggregate, Model, Scenario, SensorKind};
use cellc::prob::Evaluator;
use cellc::report::export::{
    GridFile, ObjectiveFile, SensorsFile, read_json, read_npy_f64, read_pattern_mtx,
    read_slices_npy,
};
use std::path::Path;

/// The models, and whether the scene keeps its robot (without one every
/// cell weighs 1, and the weights are written to `robot_weight.npy` under
/// either model).
const CASES: [(Model, Aggregate, bool); 5] = [
    (Model::Consistent, Aggregate::Union, true),
    (Model::Paper, Aggregate::Union, true),
    (Model::Paper, Aggregate::Mean, true),
    (Model::Consistent, Aggregate::Union, false),
    (Model::Paper, Aggregate::Union, false),
];

/// `scene` with or without its robot.
fn scene_of(model: Model, aggregate: Aggregate, robot: bool) -> Scenario {
    let mut scenario = scene(model, aggregate);
    if !robot {
        scenario.robots.clear();
    }
    scenario
}

/// A coarse scene with every kind of input: a wall, an operator, the
/// paper's arm, a depth sensor on a circle and a presence sensor above.
fn scene(model: Model, aggregate: Aggregate) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper/b-two-sensors.cell");
    let scenario = cellc::check::check_file(&path)
        .scenario
        .expect("example B checks")
        .with_model(model, aggregate)
        .with_cell_size(0.18)
        .with_image_size(24, 18);
    assert!(!scenario.robots.is_empty() && !scenario.obstacles.is_empty());
    scenario
}

/// The slices' gray-area and variable-dark-area probabilities of one
/// pixel from its slices' transmittances `t_o`, `t_r` (1 - P), by the
/// recurrences of docs/model.md, products written out.
fn pixel_recurrence(kind: &str, t_o: &[f64], t_r: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = t_o.len();
    let (mut ga, mut vda) = (vec![0.0; m], vec![0.0; m]);
    if kind == "depth" {
        let onr: Vec<f64> = (0..m)
            .map(|k| (1.0 - t_o[k]) * t_r[..k].iter().product::<f64>())
            .collect();
        let rno: Vec<f64> = (0..m)
            .map(|k| (1.0 - t_r[k]) * t_o[..k].iter().product::<f64>())
            .collect();
        for j in 0..m {
            ga[j] = 1.0 - onr[..j].iter().map(|x| 1.0 - x).product::<f64>();
            vda[j] = 1.0 - rno[..j].iter().map(|x| 1.0 - x).product::<f64>();
        }
    } else {
        let h = t_o.iter().position(|&t| t == 0.0).unwrap_or(m);
        for j in 0..m {
            if j >= h {
                ga[j] = 1.0;
                continue;
            }
            let others = |t: &[f64]| -> f64 { (0..h).filter(|&k| k != j).map(|k| t[k]).product() };
            let no_robot = others(t_r);
            ga[j] = no_robot * (1.0 - others(t_o));
            vda[j] = 1.0 - no_robot;
        }
    }
    (ga, vda)
}

/// J from the files in `dir`, following docs/ir.md.
fn recompute(dir: &Path) -> f64 {
    let grid: GridFile = read_json(&dir.join("grid.json")).unwrap();
    let objective: ObjectiveFile = read_json(&dir.join("objective.json")).unwrap();
    let sensors: SensorsFile = read_json(&dir.join("sensors.json")).unwrap();
    let p_o = read_npy_f64(&dir.join("p_obstacle.npy")).unwrap();
    let p_r = read_npy_f64(&dir.join("p_robot.npy")).unwrap();
    let n = p_o.len();
    let consistent = objective.model == "consistent";
    let (mu_o, mu_r) = if consistent {
        (
            read_npy_f64(&dir.join("mu_obstacle.npy")).unwrap(),
            read_npy_f64(&dir.join("mu_robot.npy")).unwrap(),
        )
    } else {
        (Vec::new(), Vec::new())
    };
    // The weights, when they are not the paper's rule on P_R (the
    // consistent model's, or 1 everywhere without a robot).
    let robot_weight = read_npy_f64(&dir.join("robot_weight.npy")).ok();
    assert!(!consistent || robot_weight.is_some());
    let mut fused_ga = vec![1.0; n];
    let mut fused_keep_vda = vec![1.0; n];
    for sensor in &sensors.sensors {
        let a = read_pattern_mtx(&dir.join(&sensor.incidence_file)).unwrap();
        let rows = read_slices_npy(&dir.join(&sensor.slices_file)).unwrap();
        let chords = if consistent {
            read_npy_f64(&dir.join(&sensor.chords_file)).unwrap()
        } else {
            vec![1.0; a.entries.len()]
        };
        assert_eq!(chords.len(), a.entries.len());
        // Slice transmittances: exp(-L mu) (consistent), prod (1 - P) (paper).
        let mut t_o = vec![1.0; a.n_rows];
        let mut t_r = vec![1.0; a.n_rows];
        let mut depth_o = vec![0.0; a.n_rows];
        let mut depth_r = vec![0.0; a.n_rows];
        for (&(row, cell), &chord) in a.entries.iter().zip(&chords) {
            let (row, cell) = (row as usize, cell as usize);
            if consistent {
                depth_o[row] += chord * mu_o[cell];
                depth_r[row] += chord * mu_r[cell];
            } else {
                t_o[row] *= 1.0 - p_o[cell];
                t_r[row] *= 1.0 - p_r[cell];
            }
        }
        if consistent {
            for r in 0..a.n_rows {
                t_o[r] = (-depth_o[r]).exp();
                t_r[r] = (-depth_r[r]).exp();
            }
        }
        // The recurrences, pixel by pixel (rows of one pixel are consecutive).
        let mut ga = vec![0.0; a.n_rows];
        let mut vda = vec![0.0; a.n_rows];
        let mut start = 0;
        while start < rows.len() {
            let mut end = start + 1;
            while end < rows.len() && rows[end].0 == rows[start].0 {
                end += 1;
            }
            let (g, v) = pixel_recurrence(&sensor.kind, &t_o[start..end], &t_r[start..end]);
            ga[start..end].copy_from_slice(&g);
            vda[start..end].copy_from_slice(&v);
            start = end;
        }
        // Back to cells over the columns.
        let mut weight = vec![0.0; n];
        let (mut sum_ga, mut sum_vda) = (vec![0.0; n], vec![0.0; n]);
        let (mut keep_ga, mut keep_vda) = (vec![1.0; n], vec![1.0; n]);
        for (&(row, cell), &chord) in a.entries.iter().zip(&chords) {
            let (row, cell) = (row as usize, cell as usize);
            weight[cell] += chord;
            sum_ga[cell] += chord * ga[row];
            sum_vda[cell] += chord * vda[row];
            keep_ga[cell] *= 1.0 - ga[row];
            keep_vda[cell] *= 1.0 - vda[row];
        }
        let view = if consistent {
            read_npy_f64(&dir.join(&sensor.view_file)).unwrap()
        } else {
            vec![1.0; n]
        };
        for c in 0..n {
            if weight[c] == 0.0 {
                continue;
            }
            let (g, v) = match (consistent, objective.aggregate.as_str()) {
                (true, _) => {
                    let f = view[c];
                    (
                        f * sum_ga[c] / weight[c] + (1.0 - f),
                        f * sum_vda[c] / weight[c],
                    )
                }
                (false, "union") => (1.0 - keep_ga[c], 1.0 - keep_vda[c]),
                (false, _) => (sum_ga[c] / weight[c], sum_vda[c] / weight[c]),
            };
            fused_ga[c] *= g;
            fused_keep_vda[c] *= 1.0 - v;
        }
    }
    let [nx, ny, nz] = grid.dims;
    let (mut so, mut uo) = (0.0, 0.0);
    for c in 0..n {
        let (ix, iy, iz) = (c % nx, c / nx % ny, c / (nx * ny));
        let q = if objective.quadrature == "volume" {
            let w = &objective.axis_weights;
            assert_eq!((w[0].len(), w[1].len(), w[2].len()), (nx, ny, nz));
            w[0][ix] * w[1][iy] * w[2][iz]
        } else {
            1.0
        };
        let w = if let Some(robot_weight) = &robot_weight {
            robot_weight[c]
        } else if p_r[c] <= 1.0 - objective.eps {
            p_r[c]
        } else {
            0.0
        } * q;
        so += w * fused_ga[c] * (1.0 - p_o[c]);
        uo += w * (1.0 - fused_keep_vda[c]) * p_o[c];
    }
    objective.scale * so + objective.scale * objective.k * uo + objective.penalty
}

#[test]
fn j_is_recomputed_from_the_exported_files_alone() {
    for (model, aggregate, robot) in CASES {
        let scenario = scene_of(model, aggregate, robot);
        for s in [[0.1, 0.8], [0.45, 0.3]] {
            let dir = tempfile::tempdir().unwrap();
            lower_and_write(&scenario, &s, dir.path()).unwrap();
            let evaluator = Evaluator::new(&scenario, false).unwrap();
            let expected = evaluator.evaluate(&s).unwrap();
            // Without a robot nothing is unobserved (no variable dark area).
            assert!(expected.so > 0.0 && (expected.uo > 0.0) == robot);
            let j = recompute(dir.path());
            assert!(
                (j - expected.j).abs() <= 1e-9 * expected.j,
                "{model:?} {aggregate:?} (robot {robot}) at {s:?}: {j} from the files, {} from cellc",
                expected.j
            );
            let objective: ObjectiveFile = read_json(&dir.path().join("objective.json")).unwrap();
            let name = if model == Model::Consistent {
                "consistent"
            } else {
                "paper"
            };
            assert_eq!(objective.model, name);
            let chords_written = dir.path().join("depth_cam.chords.npy").exists();
            assert_eq!(chords_written, model == Model::Consistent);
        }
    }
}

#[test]
fn chords_follow_the_matrix_market_entries() {
    let scenario = scene(Model::Consistent, Aggregate::Union);
    let s = [0.3, 0.6];
    let dir = tempfile::tempdir().unwrap();
    lower_and_write(&scenario, &s, dir.path()).unwrap();
    let grid = cellc::lower::Grid::from_workcell(&scenario.workcell);
    let sensors: SensorsFile = read_json(&dir.path().join("sensors.json")).unwrap();
    for (index, (sensor, file)) in scenario.sensors.iter().zip(&sensors.sensors).enumerate() {
        let pose = cellc::lower::sensor_pose(&scenario, index, &s).unwrap();
        let incidence = cellc::lower::lower_sensor(&grid, sensor, &pose);
        let chords = read_npy_f64(&dir.path().join(&file.chords_file)).unwrap();
        let l = incidence.to_faer_chords();
        assert_eq!(chords, l.val().to_vec(), "{}", sensor.name);
        assert!(
            chords
                .iter()
                .all(|&c| c > 0.0 && c <= grid.cell_m * 3f64.sqrt() + 1e-12)
        );
        let view = read_npy_f64(&dir.path().join(&file.view_file)).unwrap();
        assert_eq!(view.len(), grid.n_cells());
        assert!(view.iter().all(|f| (0.0..=1.0).contains(f)));
        assert!(
            view.iter().any(|&f| f > 0.0 && f < 1.0),
            "some cells partly in view"
        );
        let kind = if sensor.kind == SensorKind::Depth {
            "depth"
        } else {
            "presence"
        };
        assert_eq!(file.kind, kind);
    }
    let mu = read_npy_f64(&dir.path().join("mu_obstacle.npy")).unwrap();
    assert!(mu.iter().any(|m| m.is_infinite()), "the wall blocks");
    assert!(
        mu.iter().any(|&m| m > 0.0 && m.is_finite()),
        "the operator attenuates"
    );
}

/// The same recomputation in numpy and scipy (`tests/ir_numpy.py`), which
/// is what a user of the exports runs. Skipped, with a message, where
/// python3 has no numpy or scipy.
#[test]
fn exports_recompute_with_numpy() {
    let has_numpy = std::process::Command::new("python3")
        .args(["-c", "import numpy, scipy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_numpy {
        eprintln!(
            "skipped: python3 with numpy and scipy is not installed (pip install numpy scipy)"
        );
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ir_numpy.py");
    for (model, aggregate, robot) in CASES {
        let scenario = scene_of(model, aggregate, robot);
        let s = [0.45, 0.3];
        let dir = tempfile::tempdir().unwrap();
        lower_and_write(&scenario, &s, dir.path()).unwrap();
        let expected = Evaluator::new(&scenario, false)
            .unwrap()
            .evaluate(&s)
            .unwrap()
            .j;
        let output = std::process::Command::new("python3")
            .arg(&script)
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let j: f64 = String::from_utf8_lossy(&output.stdout)
            .trim()
            .parse()
            .unwrap();
        assert!(
            (j - expected).abs() <= 1e-9 * expected,
            "{model:?} {aggregate:?} (robot {robot}): numpy {j}, cellc {expected}"
        );
    }
}
