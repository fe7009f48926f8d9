//! Stage 2 tests: the lowering equations of the checker against direct
//! computations (DH rows against the textbook matrices, constraint rows
//! against the written inequality, the memory estimate against its formula).

use super::check_source;
use crate::ir::{Axis, ConstraintKind, Elementary, Scenario};
use proptest::prelude::*;

type M4 = [[f64; 4]; 4];

fn mul(a: &M4, b: &M4) -> M4 {
    let mut out = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                out[i][j] += a[i][k] * b[k][j];
            }
        }
    }
    out
}

fn elementary_matrix(axis: Axis, rotate: bool, value: f64) -> M4 {
    let mut m = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    let a = match axis {
        Axis::X => 0,
        Axis::Y => 1,
        Axis::Z => 2,
    };
    if !rotate {
        m[a][3] = value;
        return m;
    }
    let (s, c) = value.sin_cos();
    let (i, j) = ((a + 1) % 3, (a + 2) % 3);
    m[i][i] = c;
    m[i][j] = -s;
    m[j][i] = s;
    m[j][j] = c;
    m
}

/// The transform of one frame's elementary list at joint values `q`.
fn frame_matrix(list: &[Elementary], q: &[f64], prismatic: &[bool]) -> M4 {
    let mut m = elementary_matrix(Axis::X, false, 0.0);
    for e in list {
        let t = match e {
            Elementary::Translate { axis, m } => elementary_matrix(*axis, false, *m),
            Elementary::Rotate { axis, rad } => elementary_matrix(*axis, true, *rad),
            Elementary::Joint {
                joint,
                axis,
                offset,
            } => elementary_matrix(*axis, !prismatic[*joint], q[*joint] + offset),
            // DH tables never lower to these (URDF robots do).
            Elementary::Origin { .. } | Elementary::JointAxis { .. } => {
                panic!("a DH table lowered to a URDF transform")
            }
        };
        m = mul(&m, &t);
    }
    m
}

/// The textbook standard DH matrix.
fn standard_dh(a: f64, alpha: f64, d: f64, theta: f64) -> M4 {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    [
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// The textbook modified (Craig) DH matrix.
fn modified_dh(a: f64, alpha: f64, d: f64, theta: f64) -> M4 {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    [
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn scenario(text: &str) -> Scenario {
    let checked = check_source("test.cell", text);
    assert!(!checked.has_errors(), "{:#?}", checked.diagnostics);
    checked.scenario.unwrap()
}

const WORKCELL: &str = "workcell { extent x 0 m .. 1 m, y 0 m .. 1 m, z 0 m .. 1 m; cell 10 cm }\n";

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn dh_rows_match_the_textbook_matrices(
        a in -1.0f64..1.0, alpha in -3.0f64..3.0, d in -1.0f64..1.0, theta in -3.0f64..3.0,
        q in -2.0f64..2.0, modified in any::<bool>(), prismatic in any::<bool>(),
    ) {
        let convention = if modified { "modified" } else { "standard" };
        let range = if prismatic { "-3 m .. 3 m" } else { "-4 rad .. 4 rad" };
        let text = format!(
            "{WORKCELL}robot r {{\n dh {convention} {{ j: {a:?} m {alpha:?} rad {d:?} m {theta:?} rad }}\n \
             joints {{ j in {range} }}\n links {{ 1: capsule radius 1 cm }}\n sample grid 2\n}}\n\
             objective {{ eps 0 }}\n"
        );
        // (`eps 0`: with a = 0 a revolute joint moves no link, which with
        // a positive eps would leave every cell's weight 0.)
        let s = scenario(&text);
        let robot = s.robots.into_iter().next().unwrap();
        prop_assert_eq!(robot.frames.len(), 1);
        let got = frame_matrix(&robot.frames[0], &[q], &[prismatic]);
        let (d_q, theta_q) = if prismatic { (d + q, theta) } else { (d, theta + q) };
        let want = if modified { modified_dh(a, alpha, d_q, theta_q) } else { standard_dh(a, alpha, d_q, theta_q) };
        for i in 0..4 {
            for j in 0..4 {
                prop_assert!((got[i][j] - want[i][j]).abs() < 1e-12, "{i},{j}: {} vs {}", got[i][j], want[i][j]);
            }
        }
    }

    #[test]
    fn constraint_rows_match_the_written_inequality(
        c1 in -5.0f64..5.0, c2 in -5.0f64..5.0, k in -100.0f64..100.0, c3 in -5.0f64..5.0,
        op in 0usize..3, x in -50.0f64..50.0, y in -50.0f64..50.0,
    ) {
        prop_assume!(c1.abs() > 1e-3 && (c2 - c3).abs() > 1e-3);
        let cmp = ["<=", ">=", "=="][op];
        // c1*x + c2*y - 3 cm CMP k cm + c3*y, with x, y in cm.
        let (s1, s2, s3) = (if c1 < 0.0 { "-" } else { "+" }, if c2 < 0.0 { "-" } else { "+" }, if c3 < 0.0 { "-" } else { "+" });
        let text = format!(
            "{WORKCELL}param x in -1 m .. 1 m start 0 m\nparam y in -1 m .. 1 m start 0 m\n\
             constraint {s1} {:?}*x {s2} {:?}*y - 3 cm {cmp} {k:?} cm {s3} {:?}*y\n\
             sensor c: presence {{ image 4 x 4; fov 50 deg x 50 deg; mount point (x, y, 2 m); look at (0 m, 0 m, 0 m) }}\n",
            c1.abs(), c2.abs(), c3.abs()
        );
        let checked = check_source("test.cell", &text);
        // The start (0, 0) may violate the constraint or make it infeasible:
        // those are diagnostics about the start, not about the lowering.
        let scenario = match checked.scenario {
            Some(s) => s,
            None => {
                prop_assert!(checked.diagnostics.iter().all(|d| d.code.contains("start") || d.code.contains("infeasible")), "{:#?}", checked.diagnostics);
                return Ok(());
            }
        };
        let row = &scenario.constraints[0];
        let (xm, ym) = (x / 100.0, y / 100.0);
        // The written difference lhs - rhs, in metres.
        let written = c1 * xm + c2 * ym - 0.03 - (k / 100.0 + c3 * ym);
        let lowered = row.coeffs[0] * xm + row.coeffs[1] * ym - row.rhs;
        match cmp {
            "<=" => { prop_assert_eq!(row.kind, ConstraintKind::LessEq); prop_assert!((lowered - written).abs() < 1e-9); }
            ">=" => { prop_assert_eq!(row.kind, ConstraintKind::LessEq); prop_assert!((lowered + written).abs() < 1e-9); }
            _ => { prop_assert_eq!(row.kind, ConstraintKind::Equal); prop_assert!((lowered - written).abs() < 1e-9); }
        }
    }
}

#[test]
fn memory_estimate_follows_its_formula() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/paper/a-depth.cell"
    ))
    .unwrap();
    let s = scenario(&text);
    let diagonal = (2.7f64 * 2.7 + 2.7 * 2.7 + 3.0 * 3.0).sqrt();
    let steps = (diagonal / 0.03).ceil();
    // 162 steps along the 4.86 m diagonal.
    assert_eq!(steps, 162.0);
    let n = 836_381.0;
    let fixed = 64.0 * 1024.0 * 1024.0;
    let threads = rayon::current_num_threads() as f64;
    // The evaluation: priors (56), a pass per thread (4 x 24 + 4 + 21), the
    // cache (3 x 21 for the one sensor), times the slack 1.5.
    let evaluation = 1.5 * n * (56.0 + threads * 121.0 + 63.0) + fixed;
    // The stored lowering: priors and 16 bytes per entry of the bound.
    let lowering = n * 56.0 + 640.0 * 480.0 * steps * 16.0 + fixed;
    let want = evaluation.max(lowering);
    assert!((super::post::lowering_bytes(&s, 0.03) - want).abs() < 1.0);
    // About 0.9 GiB either way, well under the limit.
    assert!(want < 1.5 * (1u64 << 30) as f64);
}

#[test]
fn circle_defaults_and_look_at_up() {
    let s = scenario(&format!(
        "{WORKCELL}param t in 0 .. 1\nsensor c: presence {{ image 4 x 4; fov 50 deg x 50 deg; \
         mount circle centre (0 m, 0 m, 1 m) radius 1 m normal -y at t; look at (0 m, 0 m, 0 m) }}\n"
    ));
    let crate::ir::Mount::Circle {
        normal, start_dir, ..
    } = &s.sensors[0].mount
    else {
        panic!("circle")
    };
    assert_eq!(*normal, [0.0, -1.0, 0.0]);
    assert_eq!(*start_dir, [0.0, 0.0, 1.0]);
}

#[test]
fn presets_fill_fields_and_are_overridden() {
    let s = scenario(&format!(
        "{WORKCELL}sensor c: depth {{ preset azure_kinect_nfov; range 1 m .. 2 m; resolution 1 cm; \
         mount point (0 m, 0 m, 2 m); look at (0 m, 0 m, 0 m) }}\n"
    ));
    let c = &s.sensors[0];
    assert_eq!((c.width_px, c.height_px), (640, 576));
    assert!((c.fov_h_rad - 75f64.to_radians()).abs() < 1e-12);
    assert_eq!(c.range_m, Some((1.0, 2.0)));
    assert_eq!(c.preset.as_deref(), Some("azure_kinect_nfov"));
}
