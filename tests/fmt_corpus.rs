//! Editor tooling, formatter: over every shipped scenario and every accepted test file, formatting is idempotent and keeps the checked IR.

use cellc::check::check_source;
use cellc::fmt::format_source;
use std::path::{Path, PathBuf};

fn cell_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("readable directory")
        .map(|e| e.expect("entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            cell_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "cell") {
            out.push(path);
        }
    }
}

/// The shipped scenarios and the files `cellc check` accepts.
fn corpus() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    cell_files(&root.join("scenarios"), &mut files);
    let mut data = Vec::new();
    cell_files(&root.join("tests/data"), &mut data);
    files.extend(
        data.into_iter()
            .filter(|p| p.components().any(|c| c.as_os_str() == "ok")),
    );
    assert!(files.len() >= 10, "corpus too small: {files:?}");
    files
}

/// The IR as JSON (spans are not serialised) and the diagnostics without spans.
fn meaning(label: &str, text: &str) -> (serde_json::Value, Vec<(String, String)>) {
    let checked = check_source(label, text);
    let ir = serde_json::to_value(&checked.scenario).expect("IR serialises");
    let diagnostics = checked
        .diagnostics
        .iter()
        .map(|d| (d.code.to_string(), d.message.clone()))
        .collect();
    (ir, diagnostics)
}

#[test]
fn formatting_is_idempotent_and_keeps_the_ir() {
    for path in corpus() {
        let label = path.display().to_string();
        let text = std::fs::read_to_string(&path).expect("UTF-8 file");
        let once = format_source(&text).unwrap_or_else(|d| panic!("{label}: {d:?}"));
        let twice = format_source(&once).unwrap_or_else(|d| panic!("{label} (again): {d:?}"));
        assert_eq!(once, twice, "{label}: fmt(fmt(x)) != fmt(x)");
        let (ir_before, diagnostics_before) = meaning(&label, &text);
        let (ir_after, diagnostics_after) = meaning(&label, &once);
        assert_eq!(ir_before, ir_after, "{label}: the IR changed");
        assert_eq!(
            diagnostics_before, diagnostics_after,
            "{label}: diagnostics changed"
        );
        // Comments are all kept, in order.
        let comments = |t: &str| -> Vec<String> {
            t.lines()
                .filter_map(|l| l.find('#').map(|i| l[i..].trim_end().to_string()))
                .collect()
        };
        assert_eq!(
            comments(&text),
            comments(&once),
            "{label}: comments changed"
        );
    }
}

/// Files with semantic errors format too, and keep their diagnostics
/// (codes and messages; positions move with the layout).
#[test]
fn semantic_errors_are_kept() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    cell_files(&root.join("tests/data/check/err"), &mut files);
    let mut formatted_files = 0;
    for path in files {
        let label = path.display().to_string();
        let Ok(bytes) = std::fs::read(&path) else {
            continue;
        };
        let Ok(text) = String::from_utf8(bytes) else {
            continue;
        };
        let Ok(once) = format_source(&text) else {
            continue;
        };
        formatted_files += 1;
        assert_eq!(
            format_source(&once).as_ref(),
            Ok(&once),
            "{label}: not idempotent"
        );
        assert_eq!(
            meaning(&label, &text),
            meaning(&label, &once),
            "{label}: diagnostics changed"
        );
    }
    assert!(
        formatted_files >= 5,
        "only {formatted_files} error files parse"
    );
}

#[test]
fn shipped_scenarios_are_formatted() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    cell_files(&root.join("scenarios"), &mut files);
    for path in files {
        let text = std::fs::read_to_string(&path).expect("UTF-8 file");
        let formatted = format_source(&text).expect("parses");
        assert!(
            formatted == text,
            "{} is not formatted: run `cellc fmt scenarios`",
            path.display()
        );
    }
}
