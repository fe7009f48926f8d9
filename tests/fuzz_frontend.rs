//! Robustness of stages 1 and 2: random bytes, random mutations of the
//! shipped scenarios, and hostile inputs (empty, truncated, a 10 MB line,
//! deep nesting, huge numbers) never panic the front end or its renderers,
//! and always yield either a scenario or at least one error. Bounded so
//! that it runs in a few seconds in debug mode.

use cellc::check::{Checked, check_file, check_source};
use cellc::report::diagnostics::{Style, render_human, render_json};
use proptest::prelude::*;
use std::path::Path;

fn scenarios() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut texts = Vec::new();
    for dir in ["scenarios", "scenarios/paper", "tests/data/check/ok"] {
        let mut paths: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        paths.sort();
        for p in paths {
            if p.extension().is_some_and(|x| x == "cell") {
                texts.push(std::fs::read_to_string(p).unwrap());
            }
        }
    }
    texts
}

/// The invariants every check must keep, whatever the input.
fn assert_sound(checked: &Checked) {
    assert!(
        checked.scenario.is_some() || checked.has_errors(),
        "no scenario and no error"
    );
    for d in &checked.diagnostics {
        let file = checked
            .sources
            .files
            .get(d.primary.span.file as usize)
            .expect("span file exists");
        assert!(d.primary.span.start <= d.primary.span.end);
        assert!(
            d.primary.span.end as usize <= file.text.len(),
            "span past the end: {d:?}"
        );
        // A syntax error always says what would fix it, and never blames
        // a blank.
        if d.code == "cell::syntax::unexpected" {
            assert!(d.help.is_some(), "a syntax error without help: {d:?}");
            if let Some(found) = d
                .message
                .strip_prefix("unexpected `")
                .and_then(|m| m.strip_suffix('`'))
            {
                assert!(!found.trim().is_empty(), "blames a blank: {d:?}");
            }
        }
        let _ = render_json(d, &checked.sources);
        // The graphical renderer is the slow part: render short files only.
        if file.text.len() < 20_000 {
            let _ = render_human(d, &checked.sources, Style::plain(80));
        }
    }
}

fn check_bytes(bytes: &[u8]) -> Checked {
    match std::str::from_utf8(bytes) {
        Ok(text) => check_source("fuzz.cell", text),
        Err(_) => {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("fuzz.cell");
            std::fs::write(&path, bytes).unwrap();
            check_file(&path)
        }
    }
}

#[derive(Debug, Clone)]
enum Mutation {
    Delete { at: usize, len: usize },
    Insert { at: usize, bytes: Vec<u8> },
    Duplicate { at: usize, len: usize },
    Truncate { at: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let token = prop_oneof![
        Just(b"{".to_vec()),
        Just(b"}".to_vec()),
        Just(b"(".to_vec()),
        Just(b" cm".to_vec()),
        Just(b" deg".to_vec()),
        Just(b"..".to_vec()),
        Just(b"-".to_vec()),
        Just(b"1e999".to_vec()),
        Just(b"\n".to_vec()),
        Just(b"#".to_vec()),
        Just(b"\"".to_vec()),
        Just(b"param".to_vec()),
        Just(vec![0xff]),
        proptest::collection::vec(any::<u8>(), 1..8),
    ];
    prop_oneof![
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), token).prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        (any::<usize>(), 1usize..200).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
    ]
}

fn apply(text: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut bytes = text.to_vec();
    for m in mutations {
        let n = bytes.len().max(1);
        match m {
            Mutation::Delete { at, len } => {
                let start = at % n;
                let end = (start + len).min(bytes.len());
                bytes.drain(start.min(bytes.len())..end);
            }
            Mutation::Insert { at, bytes: b } => {
                let at = (at % n).min(bytes.len());
                bytes.splice(at..at, b.iter().copied());
            }
            Mutation::Duplicate { at, len } => {
                let start = (at % n).min(bytes.len());
                let end = (start + len).min(bytes.len());
                let copy = bytes[start..end].to_vec();
                bytes.splice(end..end, copy);
            }
            Mutation::Truncate { at } => bytes.truncate(at % n),
        }
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, max_shrink_iters: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        assert_sound(&check_bytes(&bytes));
    }

    #[test]
    fn mutated_scenarios_never_panic(which in any::<usize>(), mutations in proptest::collection::vec(mutation(), 1..6)) {
        let texts = scenarios();
        let text = &texts[which % texts.len()];
        assert_sound(&check_bytes(&apply(text.as_bytes(), &mutations)));
    }
}

#[test]
fn every_prefix_of_a_scenario_is_handled() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper/b-two-sensors.cell"),
    )
    .unwrap();
    let step = (text.len() / 150).max(1);
    let mut cut = 0;
    while cut <= text.len() {
        if text.is_char_boundary(cut) {
            assert_sound(&check_source("prefix.cell", &text[..cut]));
        }
        cut += step;
    }
}

#[test]
fn hostile_inputs_give_diagnostics() {
    let ten_mb_line = format!("param a in 0 .. 1 start {}\n", "9".repeat(10 << 20));
    let long_garbage = "x".repeat(10 << 20);
    let deep_parens = format!("constraint {}a <= 1\n", "(".repeat(100_000));
    let deep_braces = format!("workcell {}\n", "{".repeat(100_000));
    let huge = "workcell { extent x 0 m .. 1e308 m, y 0 m .. 1e308 m, z 0 m .. 1e308 m; cell 1e-300 m }\nsensor s: depth { image 99999999999999999999 x 1 }\n";
    // Inputs that once made recovery quadratic: blank lines after an item
    // with an open brace, and a line of open braces inside a block.
    let blank_lines = format!("sensor s: depth {{\n{}", "\n  # c\n".repeat(2 << 20));
    let brace_line = format!("sensor s: depth {{\n  image {}\n}}\n", "{(".repeat(200_000));
    let tiny_cell =
        "workcell { extent x 0 m .. 100 m, y 0 m .. 100 m, z 0 m .. 100 m; cell 1 mm }\n";
    for text in [
        "",
        "\n\n\n",
        "#",
        "}",
        "{",
        "\"",
        "workcell",
        &ten_mb_line,
        &long_garbage,
        &deep_parens,
        &deep_braces,
        &blank_lines,
        &brace_line,
        huge,
        tiny_cell,
    ] {
        let checked = check_source("hostile.cell", text);
        assert!(
            checked.has_errors(),
            "no error for {:?}...",
            &text[..text.len().min(40)]
        );
        assert_sound(&checked);
    }
    let grid = check_source("hostile.cell", tiny_cell);
    assert!(
        grid.diagnostics
            .iter()
            .any(|d| d.code == "cell::check::grid_too_large")
    );
}
