//! Editor tooling, formatter: the `cellc fmt` command (in place, `--check` with a diff and exit 1, syntax errors left alone), and canonical output under blank-space perturbations.

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn cellc(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(args)
        .output()
        .expect("cellc runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cellc-fmt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    dir
}

const MESSY: &str = "param a in 0..1   start 0.5\n\n\n\nparam b in 0 .. 1 # why\n";
const TIDY: &str = "param a in 0 .. 1 start 0.5\n\nparam b in 0 .. 1 # why\n";

#[test]
fn check_prints_a_diff_and_fails_then_fmt_rewrites_in_place() {
    let dir = scratch("check");
    let messy = dir.join("sub/messy.cell");
    let tidy = dir.join("tidy.cell");
    std::fs::write(&messy, MESSY).unwrap();
    std::fs::write(&tidy, TIDY).unwrap();
    std::fs::write(dir.join("notes.txt"), "not a scenario {").unwrap();
    let d = dir.to_str().unwrap();

    let (code, stdout, _) = cellc(&["fmt", "--check", d]);
    assert_eq!(code, 1);
    assert!(stdout.contains("-param a in 0..1   start 0.5"), "{stdout}");
    assert!(stdout.contains("+param a in 0 .. 1 start 0.5"), "{stdout}");
    assert!(stdout.contains("messy.cell"), "{stdout}");
    assert!(!stdout.contains("tidy.cell"), "{stdout}");
    assert_eq!(
        std::fs::read_to_string(&messy).unwrap(),
        MESSY,
        "--check writes nothing"
    );

    let (code, _, _) = cellc(&["fmt", d]);
    assert_eq!(code, 0);
    assert_eq!(std::fs::read_to_string(&messy).unwrap(), TIDY);
    let (code, stdout, _) = cellc(&["fmt", "--check", d]);
    assert_eq!((code, stdout.as_str()), (0, ""));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn syntax_errors_are_shown_and_the_file_left_alone() {
    let dir = scratch("broken");
    let broken = dir.join("broken.cell");
    let text = "param a ni 0 .. 1\nparam   b in 0 .. 1\n";
    std::fs::write(&broken, text).unwrap();
    let (code, _, stderr) = cellc(&["fmt", broken.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(stderr.contains("cell::syntax::unexpected"), "{stderr}");
    assert!(stderr.contains("left unchanged"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&broken).unwrap(), text);
    let (code, _, stderr) = cellc(&["fmt", dir.join("missing.cell").to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(stderr.contains("cannot read"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn corpus() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut texts = Vec::new();
    for dir in ["scenarios", "scenarios/paper", "tests/data/check/ok"] {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "cell"))
            .collect();
        entries.sort();
        texts.extend(entries.iter().map(|p| std::fs::read_to_string(p).unwrap()));
    }
    texts
}

/// Widens the blanks between words of code (not inside comments or
/// strings), re-indents lines and multiplies blank lines: the formatted
/// text must not change.
fn perturb(text: &str, choices: &[u8]) -> String {
    let mut out = String::new();
    let mut k = 0;
    let mut next = || {
        k += 1;
        choices[k % choices.len()]
    };
    for line in text.lines() {
        let code_end = line.find('#').unwrap_or(line.len());
        let (code, comment) = line.split_at(code_end);
        out.push_str(&" ".repeat(usize::from(next() % 7)));
        if code.contains('"') {
            out.push_str(code.trim_start());
        } else {
            for (i, word) in code.split_whitespace().enumerate() {
                if i > 0 {
                    out.push_str(["  ", " ", "\t", "   "][usize::from(next() % 4)]);
                }
                out.push_str(word);
            }
        }
        if !comment.is_empty() {
            out.push_str(if code.trim().is_empty() { "" } else { " " });
            out.push_str(comment);
        }
        out.push('\n');
        // A blank line may become several (they collapse back to one).
        if line.trim().is_empty() && next() % 2 == 0 {
            out.push_str("\n  \n");
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn blank_space_does_not_change_the_output(
        file in 0usize..64,
        choices in proptest::collection::vec(any::<u8>(), 1..64),
    ) {
        let texts = corpus();
        let text = &texts[file % texts.len()];
        let expected = cellc::fmt::format_source(text).expect("corpus formats");
        let perturbed = perturb(text, &choices);
        let got = cellc::fmt::format_source(&perturbed).expect("perturbed text formats");
        prop_assert_eq!(got, expected);
    }
}

/// Cuts a byte range out of a corpus file and splices in other text: the
/// formatter must never panic, and when the result parses, formatting it
/// must be idempotent and keep its checked meaning.
fn mutate(text: &str, cut_at: usize, cut_len: usize, insert: &str) -> String {
    let mut start = cut_at % (text.len() + 1);
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let mut end = (start + cut_len).min(text.len());
    while !text.is_char_boundary(end) {
        end += 1;
    }
    format!("{}{insert}{}", &text[..start], &text[end..])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn mutated_text_never_panics_and_formats_faithfully(
        file in 0usize..64,
        cut_at in 0usize..100_000,
        cut_len in 0usize..40,
        insert in "[ \t\n#{}(),;:.a-z0-9\"é+*-]{0,12}",
    ) {
        let texts = corpus();
        let text = mutate(&texts[file % texts.len()], cut_at, cut_len, &insert);
        if let Ok(once) = cellc::fmt::format_source(&text) {
            let twice = cellc::fmt::format_source(&once);
            prop_assert_eq!(twice.as_ref(), Ok(&once));
            let meaning = |t: &str| {
                let c = cellc::check::check_source("mutated.cell", t);
                let codes: Vec<(&str, String)> =
                    c.diagnostics.iter().map(|d| (d.code, d.message.clone())).collect();
                (serde_json::to_value(&c.scenario).unwrap(), format!("{codes:?}"))
            };
            prop_assert_eq!(meaning(&text), meaning(&once));
        }
    }
}
