//! Stage 2 input: reads a scenario file and the files it `use`s, parses
//! each (stage 1), and hands all items to the checker.

use super::{Checked, Checker, MAX_FILE_BYTES, MAX_USE_DEPTH, codes};
use crate::diag::{Diagnostic, SourceFile, Sources};
use crate::ir::Span;
use crate::syntax::{self, ast};
use std::path::{Path, PathBuf};

/// Reads files and collects their items, following `use`.
#[derive(Default)]
pub(super) struct Loader {
    pub(super) sources: Sources,
    items: Vec<ast::Item>,
    pub(super) diagnostics: Vec<Diagnostic>,
    /// Canonical paths already loaded, to break cycles and repeats.
    pub(super) seen: Vec<PathBuf>,
    broken_blocks: Vec<Span>,
    unparsed_params: Vec<String>,
}

impl Loader {
    pub(super) fn load_bytes(
        &mut self,
        label: String,
        dir: Option<PathBuf>,
        bytes: Vec<u8>,
        used_at: Option<Span>,
        depth: usize,
    ) {
        let file = self.sources.files.len() as u32;
        if bytes.len() > MAX_FILE_BYTES {
            self.sources.files.push(SourceFile {
                path: label.clone(),
                text: String::new(),
            });
            let d = Diagnostic::error(
                codes::TOO_LARGE_FILE,
                format!(
                    "`{label}` is larger than {} MiB, the most cellc reads",
                    MAX_FILE_BYTES >> 20
                ),
                Span {
                    file,
                    start: 0,
                    end: 0,
                },
                "",
            );
            self.diagnostics.push(d);
            return;
        }
        let text = match String::from_utf8(bytes) {
            Ok(text) => text,
            Err(e) => {
                let valid = e.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
                // The lossy text keeps the valid prefix byte for byte, so the
                // span points at the replacement character.
                let end = text[valid..]
                    .chars()
                    .next()
                    .map_or(valid, |c| valid + c.len_utf8());
                self.sources.files.push(SourceFile {
                    path: label.clone(),
                    text,
                });
                self.diagnostics.push(
                    Diagnostic::error(
                        codes::NOT_UTF8,
                        format!("`{label}` is not UTF-8 text (invalid byte at offset {valid})"),
                        Span {
                            file,
                            start: valid as u32,
                            end: end as u32,
                        },
                        "not UTF-8",
                    )
                    .with_help("save the file as UTF-8"),
                );
                return;
            }
        };
        let (parsed, diagnostics) = syntax::parse(file, &text);
        self.sources.files.push(SourceFile { path: label, text });
        self.diagnostics.extend(diagnostics);
        let _ = used_at;
        self.broken_blocks.extend(parsed.broken_blocks);
        self.unparsed_params.extend(parsed.unparsed_params);
        for item in parsed.items {
            if let ast::Item::Use(path) = &item {
                self.follow_use(path, dir.as_deref(), depth);
            }
            self.items.push(item);
        }
    }

    fn follow_use(&mut self, path: &ast::Spanned<String>, dir: Option<&Path>, depth: usize) {
        let target = match dir {
            Some(d) => d.join(&path.value),
            None => PathBuf::from(&path.value),
        };
        if depth + 1 > MAX_USE_DEPTH {
            self.diagnostics.push(
                Diagnostic::error(
                    codes::USE_FAILED,
                    format!("`use` nests more than {MAX_USE_DEPTH} files deep"),
                    path.span,
                    "too deep",
                )
                .with_help("flatten the chain of `use`d files"),
            );
            return;
        }
        let canonical = std::fs::canonicalize(&target).unwrap_or_else(|_| target.clone());
        if self.seen.contains(&canonical) {
            // Already loaded (a cycle or a diamond): its items are in.
            return;
        }
        match read_regular_file(&target) {
            Ok(bytes) => {
                self.seen.push(canonical);
                let label = target.display().to_string();
                let next_dir = target.parent().map(Path::to_path_buf);
                self.load_bytes(label, next_dir, bytes, Some(path.span), depth + 1);
            }
            Err(e) => self.diagnostics.push(
                Diagnostic::error(
                    codes::USE_FAILED,
                    format!("cannot read `{}`: {e}", target.display()),
                    path.span,
                    "used here",
                )
                .with_help("`use` paths are relative to the file that contains them"),
            ),
        }
    }

    pub(super) fn finish(mut self, overrides: &super::Overrides) -> Checked {
        let main_name = self
            .sources
            .files
            .first()
            .map(|f| f.path.clone())
            .unwrap_or_default();
        let mut checker = Checker::default();
        let no_files = self.sources.files.is_empty();
        // The command line is one more source, after the files (pushed once
        // the scenario is assembled, so that it is not one of its files).
        let command_line = (!overrides.is_empty()).then(|| {
            let placed = overrides.place(self.sources.files.len() as u32);
            let text = placed.text.clone();
            checker.overrides = Some((overrides.clone(), placed));
            text
        });
        let unreadable = self
            .diagnostics
            .iter()
            .any(|d| [codes::IO, codes::NOT_UTF8, codes::TOO_LARGE_FILE].contains(&d.code));
        checker.had_parse_errors = self.diagnostics.iter().any(|d| d.code == codes::PARSE);
        checker.had_load_errors = self.diagnostics.iter().any(Diagnostic::is_error);
        checker.broken_blocks = std::mem::take(&mut self.broken_blocks);
        checker
            .poisoned_params
            .extend(std::mem::take(&mut self.unparsed_params));
        let scenario = if no_files || unreadable {
            None
        } else {
            checker.scenario(&self.items, &main_name, &self.sources)
        };
        if let Some(text) = command_line {
            self.sources.files.push(SourceFile {
                path: super::COMMAND_LINE.to_string(),
                text,
            });
        }
        self.diagnostics.extend(checker.diagnostics);
        let mut diagnostics = drop_repeated_units(self.diagnostics, &self.sources);
        diagnostics.sort_by_key(|d| {
            (
                d.primary.span.file,
                d.primary.span.start,
                d.primary.span.end,
            )
        });
        let has_errors = diagnostics.iter().any(Diagnostic::is_error);
        Checked {
            scenario: if has_errors { None } else { scenario },
            diagnostics,
            sources: self.sources,
        }
    }
}

/// Drops the "needs a unit" of a number that is followed by a word the
/// parser already reported as not a unit (`radius 43 in`): one problem,
/// one diagnostic, the one that names the word.
fn drop_repeated_units(diagnostics: Vec<Diagnostic>, sources: &Sources) -> Vec<Diagnostic> {
    let not_units: Vec<Span> = diagnostics
        .iter()
        .filter(|d| d.code == codes::UNKNOWN_UNIT)
        .map(|d| d.primary.span)
        .collect();
    let followed = |number: Span| {
        let Some(file) = sources.files.get(number.file as usize) else {
            return false;
        };
        not_units.iter().any(|word| {
            word.file == number.file
                && word.start >= number.end
                && file
                    .text
                    .get(number.end as usize..word.start as usize)
                    .is_some_and(|gap| gap.chars().all(|c| c == ' ' || c == '\t'))
        })
    };
    diagnostics
        .into_iter()
        .filter(|d| d.code != codes::MISSING_UNIT || !followed(d.primary.span))
        .collect()
}

/// Reads a regular file of at most `MAX_FILE_BYTES` (plus one byte, so that
/// a larger file is recognised), refusing devices, pipes and directories,
/// which could block or never end.
pub(super) fn read_regular_file(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(MAX_FILE_BYTES as u64 + 1)
        .read_to_end(&mut bytes)?;
    Ok(bytes)
}
