//! The `cellc fmt` command: rewrites `.cell` files in the canonical layout, or checks that they are.

use crate::diag::{SourceFile, Sources};
use crate::fmt::format_source;
use crate::report::diagnostics::{Style, render_human};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Format scenario files in place (or only check that they are formatted).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// `.cell` files, or directories searched recursively for `.cell` files.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Change nothing: print a unified diff for each file that is not
    /// formatted and exit with 1 if there is one.
    #[arg(long)]
    pub check: bool,
}

pub fn run(args: Args) -> ExitCode {
    let mut files = Vec::new();
    let mut failed = false;
    for path in &args.paths {
        if let Err(e) = collect(path, &mut files) {
            eprintln!("error: cannot read `{}`: {e}", path.display());
            failed = true;
        }
    }
    let mut unformatted = 0usize;
    for path in &files {
        match format_file(path, args.check) {
            Ok(Outcome::Unchanged) => {}
            Ok(Outcome::Changed(diff)) => {
                unformatted += 1;
                if args.check {
                    // A closed pipe (`cellc fmt --check x | head`) is not an error of ours.
                    let _ = std::io::Write::write_all(&mut std::io::stdout(), diff.as_bytes());
                } else {
                    eprintln!("formatted {}", path.display());
                }
            }
            Err(message) => {
                eprint!("{message}");
                failed = true;
            }
        }
    }
    if args.check && unformatted > 0 {
        eprintln!("{unformatted} file(s) not formatted; run `cellc fmt` on them");
    }
    if failed || (args.check && unformatted > 0) {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

enum Outcome {
    Unchanged,
    /// The unified diff from the file to its formatted text.
    Changed(String),
}

/// Formats one file; writes it unless `check_only`. Errors are rendered text.
fn format_file(path: &Path, check_only: bool) -> Result<Outcome, String> {
    let label = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| format!("error: cannot read `{label}`: {e}\n"))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| format!("error: `{label}` is not UTF-8 text; left unchanged\n"))?;
    let formatted = match format_source(&text) {
        Ok(formatted) => formatted,
        Err(diagnostics) => {
            let sources = Sources {
                files: vec![SourceFile {
                    path: label.clone(),
                    text,
                }],
            };
            let style = Style::for_stdout(Some(100));
            let mut out: String = diagnostics
                .iter()
                .map(|d| render_human(d, &sources, style))
                .collect();
            out.push_str(&format!("`{label}` has syntax errors; left unchanged\n"));
            return Err(out);
        }
    };
    if formatted == text {
        return Ok(Outcome::Unchanged);
    }
    let diff = unified_diff(&label, &text, &formatted);
    if !check_only {
        std::fs::write(path, &formatted)
            .map_err(|e| format!("error: cannot write `{label}`: {e}\n"))?;
    }
    Ok(Outcome::Changed(diff))
}

/// A unified diff with three lines of context, `a/` and `b/` headers as git prints.
pub fn unified_diff(label: &str, old: &str, new: &str) -> String {
    similar::TextDiff::from_lines(old, new)
        .unified_diff()
        .context_radius(3)
        .header(&format!("a/{label}"), &format!("b/{label}"))
        .to_string()
}

/// Adds `path` if it is a file, or every `.cell` file below it (sorted, so
/// the output order does not depend on the file system).
fn collect(path: &Path, files: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_dir() {
        files.push(path.to_path_buf());
        return Ok(());
    }
    let mut entries: Vec<PathBuf> = std::fs::read_dir(path)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for entry in entries {
        if entry.is_dir() {
            collect(&entry, files)?;
        } else if entry.extension().is_some_and(|e| e == "cell") {
            files.push(entry);
        }
    }
    Ok(())
}
