//! Stage 4 tests: the per-ray recurrences against the independent oracle
//! `tests/data/vectors/slices.json` (docs/model.md section 5), and against a
//! direct loop over the printed formulas on random rays.

use cellc::prob::slices::{depth_ray, presence_ray_from_priors};
use proptest::prelude::*;
use serde_json::Value;

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn assert_close(actual: &[f64], expected: &[f64], what: &str) {
    assert_eq!(actual.len(), expected.len(), "{what}: length");
    for (j, (a, e)) in actual.iter().zip(expected).enumerate() {
        assert!(
            (a - e).abs() <= 1e-12,
            "{what}: slice {j}: got {a}, expected {e}"
        );
    }
}

#[test]
fn every_case_of_the_oracle() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/vectors/slices.json"
    ))
    .unwrap();
    let data: Value = serde_json::from_str(&text).unwrap();
    let cases = data["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 20);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let o = floats(&case["p_obstacle"]);
        let r = floats(&case["p_robot"]);
        let (mut ga, mut vda) = (vec![f64::NAN; o.len()], vec![f64::NAN; o.len()]);
        depth_ray(&o, &r, &mut ga, &mut vda);
        assert_close(
            &ga,
            &floats(&case["depth"]["p_ga"]),
            &format!("{name}, depth P_GA"),
        );
        assert_close(
            &vda,
            &floats(&case["depth"]["p_vda"]),
            &format!("{name}, depth P_VDA"),
        );
        presence_ray_from_priors(&o, &r, &mut ga, &mut vda);
        assert_close(
            &ga,
            &floats(&case["presence"]["p_ga"]),
            &format!("{name}, presence P_GA"),
        );
        assert_close(
            &vda,
            &floats(&case["presence"]["p_vda"]),
            &format!("{name}, presence P_VDA"),
        );
    }
}

/// [15]-[18] written as printed, one nested loop per product.
fn depth_by_loops(o: &[f64], r: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = o.len();
    let onr: Vec<f64> = (0..m)
        .map(|j| o[j] * (0..j).map(|k| 1.0 - r[k]).product::<f64>())
        .collect();
    let rno: Vec<f64> = (0..m)
        .map(|j| r[j] * (0..j).map(|k| 1.0 - o[k]).product::<f64>())
        .collect();
    let ga = (0..m)
        .map(|j| 1.0 - (0..j).map(|k| 1.0 - onr[k]).product::<f64>())
        .collect();
    let vda = (0..m)
        .map(|j| 1.0 - (0..j).map(|k| 1.0 - rno[k]).product::<f64>())
        .collect();
    (ga, vda)
}

/// [12]-[14] written as printed.
fn presence_by_loops(o: &[f64], r: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = o.len();
    let h = (0..m).find(|&j| o[j] == 1.0).unwrap_or(m);
    let mut ga = vec![1.0; m];
    let mut vda = vec![0.0; m];
    for j in 0..h {
        let nr: f64 = (0..h).filter(|&k| k != j).map(|k| 1.0 - r[k]).product();
        let free: f64 = (0..h).filter(|&k| k != j).map(|k| 1.0 - o[k]).product();
        ga[j] = nr * (1.0 - free);
        vda[j] = 1.0 - nr;
    }
    (ga, vda)
}

/// A slice probability: often exactly 0 or 1 (free space, walls, a certain
/// robot), otherwise anywhere in between.
fn probability() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(1.0), 0.0..=1.0f64]
}

proptest! {
    #[test]
    fn recurrences_match_the_printed_formulas(
        ray in (1usize..12).prop_flat_map(|m| (prop::collection::vec(probability(), m), prop::collection::vec(probability(), m)))
    ) {
        let (o, r) = ray;
        let m = o.len();
        let (mut ga, mut vda) = (vec![0.0; m], vec![0.0; m]);
        depth_ray(&o, &r, &mut ga, &mut vda);
        let (ga_ref, vda_ref) = depth_by_loops(&o, &r);
        for j in 0..m {
            prop_assert!((ga[j] - ga_ref[j]).abs() <= 1e-12 && (vda[j] - vda_ref[j]).abs() <= 1e-12);
            prop_assert!((0.0..=1.0).contains(&ga[j]) && (0.0..=1.0).contains(&vda[j]));
        }
        presence_ray_from_priors(&o, &r, &mut ga, &mut vda);
        let (ga_ref, vda_ref) = presence_by_loops(&o, &r);
        for j in 0..m {
            prop_assert!((ga[j] - ga_ref[j]).abs() <= 1e-12 && (vda[j] - vda_ref[j]).abs() <= 1e-12);
            prop_assert!((0.0..=1.0).contains(&ga[j]) && (0.0..=1.0).contains(&vda[j]));
        }
    }
}
