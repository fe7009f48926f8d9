//! Stage 2 harness: every `tests/data/check/ok/*.cell` and every shipped
//! scenario checks without error; every `tests/data/check/err/*.cell`
//! produces the code its first line names (`# expect: CODE`), and its
//! rendered diagnostics (miette, no colour, 80 columns) match an insta
//! snapshot in `tests/snapshots/`.

use cellc::check::check_file;
use cellc::report::diagnostics::{Style, render_human, render_json};
use std::path::{Path, PathBuf};

/// `.cell` files directly in `dir`, sorted (subdirectories hold files that
/// are only `use`d).
fn cell_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "cell"))
        .collect();
    files.sort();
    files
}

/// The path relative to the package root, so snapshots do not depend on
/// where the repository lives.
fn relative(path: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    path.strip_prefix(root).unwrap_or(path).to_path_buf()
}

fn render_all(path: &Path) -> (cellc::check::Checked, String) {
    let checked = check_file(&relative(path));
    let mut out = String::new();
    for d in &checked.diagnostics {
        out.push_str(&render_human(d, &checked.sources, Style::plain(80)));
    }
    (checked, out)
}

#[test]
fn ok_files_and_shipped_scenarios_have_no_errors() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = cell_files(&root.join("tests/data/check/ok"));
    files.extend(cell_files(&root.join("scenarios")));
    files.extend(cell_files(&root.join("scenarios/paper")));
    assert!(
        files.len() >= 9,
        "expected the ok cases and the shipped scenarios, found {files:?}"
    );
    for path in files {
        let (checked, rendered) = render_all(&path);
        assert!(!checked.has_errors(), "{}:\n{rendered}", path.display());
        assert!(checked.scenario.is_some(), "{}", path.display());
    }
}

#[test]
fn err_files_report_their_expected_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = cell_files(&root.join("tests/data/check/err"));
    assert!(files.len() >= 25, "too few err cases: {}", files.len());
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(root.join("tests/snapshots"));
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| {
        for path in files {
            let bytes = std::fs::read(&path).unwrap();
            let first_line =
                String::from_utf8_lossy(bytes.split(|&b| b == b'\n').next().unwrap_or(&[]))
                    .into_owned();
            let expected = first_line
                .strip_prefix("# expect: ")
                .unwrap_or_else(|| {
                    panic!(
                        "{}: the first line must be `# expect: CODE`",
                        path.display()
                    )
                })
                .trim()
                .to_string();
            let (checked, rendered) = render_all(&path);
            assert!(checked.scenario.is_none() || !checked.has_errors());
            let codes: Vec<&str> = checked.diagnostics.iter().map(|d| d.code).collect();
            assert!(
                codes.contains(&expected.as_str()),
                "{}: expected {expected}, got {codes:?}\n{rendered}",
                path.display()
            );
            let name = path.file_stem().unwrap().to_string_lossy().into_owned();
            insta::assert_snapshot!(format!("check__{name}"), rendered);
        }
    });
}

#[test]
fn every_code_is_documented() {
    let docs =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/diagnostics.md"))
            .unwrap();
    for (code, _) in cellc::check::CODES {
        assert!(
            docs.contains(&format!("`{code}`")),
            "docs/diagnostics.md lacks an entry for {code}"
        );
    }
    // The warnings an evaluation raises (`cellc eval`, `cellc solve`).
    for code in cellc::prob::advice::CODES {
        assert!(
            docs.contains(&format!("### `{code}`")),
            "docs/diagnostics.md lacks an entry for {code}"
        );
    }
}

#[test]
fn json_lines_carry_positions() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let checked = check_file(&relative(
        &root.join("tests/data/check/err/several-errors.cell"),
    ));
    assert!(checked.diagnostics.len() >= 3);
    for d in &checked.diagnostics {
        let line = render_json(d, &checked.sources);
        assert!(!line.contains('\n'));
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["type"], "diagnostic");
        assert_eq!(v["code"], d.code);
        assert_eq!(v["offset"].as_u64(), Some(d.primary.span.start as u64));
        let text = &checked.sources.files[0].text;
        // The reported line and column point at the primary span's start.
        let line_no = v["line"].as_u64().unwrap() as usize;
        let column = v["column"].as_u64().unwrap() as usize;
        let line_text = text.lines().nth(line_no - 1).unwrap();
        let offset_in_line: usize = line_text.chars().take(column - 1).map(char::len_utf8).sum();
        let line_start: usize = text.lines().take(line_no - 1).map(|l| l.len() + 1).sum();
        assert_eq!(line_start + offset_in_line, d.primary.span.start as usize);
    }
}

#[test]
fn unreadable_file_is_a_diagnostic() {
    let checked = check_file(Path::new("tests/data/check/no-such-file.cell"));
    assert_eq!(checked.diagnostics.len(), 1);
    assert_eq!(checked.diagnostics[0].code, "cell::check::io");
    assert!(checked.scenario.is_none());
}
