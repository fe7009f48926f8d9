//! Editor tooling, formatter: layout cases, each an input and its expected canonical text.

use super::format_source;

/// (input, expected output) pairs; the expected text is also a fixed point.
const CASES: &[(&str, &str)] = &[
    (
        "param   a in 0..1   start 0.5\n\n\n\nparam b in -1 .. 1\n",
        "param a in 0 .. 1 start 0.5\n\nparam b in -1 .. 1\n",
    ),
    (
        "workcell \"w\" { extent x 0cm..270 cm, y 0 cm .. 270cm, z 0 m .. 3 m; cell 3cm }",
        "workcell \"w\" {\n    extent x 0 cm .. 270 cm, y 0 cm .. 270 cm, z 0 m .. 3 m\n    cell 3 cm\n}\n",
    ),
    (
        "robot r {\n  links { 1: capsule radius 8 cm; 2: capsule radius 7 cm }\n  joints { q1 in -180 deg .. 180 deg, q2 in 0 deg..90 deg }\n}\n",
        "robot r {\n    links {\n        1: capsule radius 8 cm\n        2: capsule radius 7 cm\n    }\n    joints {\n        q1 in -180 deg .. 180 deg\n        q2 in 0 deg .. 90 deg\n    }\n}\n",
    ),
    (
        "# head\n\n\nrobot r { # trailing\n\n\n  # own line\n  padding 1 cm    # why\n\n}\n# tail\n",
        "# head\n\nrobot r { # trailing\n    # own line\n    padding 1 cm # why\n}\n# tail\n",
    ),
    (
        // The comma between names, and the comma between statements.
        "robot r { mounted   on  table ,plate, padding 1 cm }\n",
        "robot r {\n    mounted on table, plate\n    padding 1 cm\n}\n",
    ),
    (
        "constraint 2 * a+b-10 cm<=-a\nconstraint - a + 0.5 >= 0\n",
        "constraint 2*a + b - 10 cm <= -a\nconstraint -a + 0.5 >= 0\n",
    ),
    (
        "sensor s: depth { mount point (a, -b ,1 m) ; look along -z up +x; pan -a tilt b-1 deg }",
        "sensor s: depth {\n    mount point (a, -b, 1 m)\n    look along -z up +x\n    pan -a tilt b - 1 deg\n}\n",
    ),
    (
        "param a in 0 .. 1 # the range\n    start 0.5\n",
        "param a in 0 .. 1 # the range\n    start 0.5\n",
    ),
    (
        "robot r { sample list { (0 deg, 1 deg); (2 deg,3 deg) } }\nobjective { scale 1/N\n aggregate union }",
        "robot r {\n    sample list {\n        (0 deg, 1 deg)\n        (2 deg, 3 deg)\n    }\n}\nobjective {\n    scale 1/N\n    aggregate union\n}\n",
    ),
    (
        "\u{feff}sensor s: depth {\r\n  image 640x480 px\r\n  fov 57deg x 43deg\r\n}\r\n",
        "sensor s: depth {\n    image 640 x 480 px\n    fov 57 deg x 43 deg\n}\n",
    ),
    (
        "robot r { dh modified {\n  # a alpha d theta\n  q1: 0cm 90 deg 60 cm 0 deg\n  q22:  150 cm -90 deg 0 cm 0 # elbow\n} }",
        "robot r {\n    dh modified {\n        # a alpha d theta\n        q1:     0 cm      90 deg     60 cm    0 deg\n        q22:    150 cm    -90 deg    0 cm     0 # elbow\n    }\n}\n",
    ),
    (
        "obstacle t {\n  box from (0 m, 0 m, 0 m) to (1 m, 1 m, 1 m)   # the top\n  sphere centre (0 m, 0 m, 0 m) radius 1 cm # a ball\n\n  sphere centre (0 m, 0 m, 0 m) radius 2 cm    # alone\n}",
        "obstacle t {\n    box from (0 m, 0 m, 0 m) to (1 m, 1 m, 1 m) # the top\n    sphere centre (0 m, 0 m, 0 m) radius 1 cm   # a ball\n\n    sphere centre (0 m, 0 m, 0 m) radius 2 cm # alone\n}\n",
    ),
    ("", ""),
    ("\n\n# only a comment\n\n", "# only a comment\n"),
];

#[test]
fn canonical_layout_cases() {
    for (input, expected) in CASES {
        let got = format_source(input).unwrap_or_else(|d| panic!("{input:?}: {d:?}"));
        assert_eq!(&got, expected, "input {input:?}");
        let again = format_source(&got).expect("formatted text parses");
        assert_eq!(again, got, "not idempotent on {input:?}");
    }
}

#[test]
fn syntax_errors_leave_the_text_alone() {
    let diagnostics = format_source("param a ni 0 .. 1\n").expect_err("a syntax error");
    assert_eq!(diagnostics.len(), 1);
    assert_eq!(diagnostics[0].code, crate::syntax::PARSE_ERROR);
}

#[test]
fn formatting_keeps_the_ast_up_to_spans() {
    let input = "workcell { extent x 0 cm..1 m, y 0 cm .. 1 m\n extent z 0 m..2 m; cell 5cm }\nrobot r { chain { 1: rotate z q1, translate z 10 cm; 2: rotate y q2 - 90 deg } }";
    let formatted = format_source(input).expect("formats");
    let strip = |text: &str| {
        let (file, d) = crate::syntax::parse(0, text);
        assert!(d.is_empty());
        // Spans differ by design; the debug text without span numbers must not.
        let debug = format!("{:?}", file.items);
        let mut out = String::new();
        let mut skip = false;
        for part in debug.split("Span {") {
            if skip {
                out.push_str(part.split_once('}').map_or("", |(_, rest)| rest));
            } else {
                out.push_str(part);
            }
            skip = true;
        }
        out
    };
    assert_eq!(strip(input), strip(&formatted));
}
