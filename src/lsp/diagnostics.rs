//! Editor tooling, language server: cellc diagnostics -> LSP diagnostics (ranges in UTF-16, `use`d files, help and labels as related information).

use super::Document;
use super::text;
use crate::diag::{Diagnostic, Severity};
use crate::ir::Span;
use crate::syntax::{self, ast};
use lsp_types as lsp;
use std::path::Path;

/// Where a span is, in the edited file or in a `use`d one.
pub(crate) fn location(document: &Document, span: Span) -> Option<lsp::Location> {
    let source = document.checked.sources.files.get(span.file as usize)?;
    let uri = if span.file == 0 {
        document.uri.clone()
    } else {
        text::path_to_uri(&source.path)?
    };
    Some(lsp::Location {
        uri,
        range: text::range(&source.text, span.start as usize, span.end as usize),
    })
}

/// The span of the `use` item of the edited file through which file `file`
/// was read (the first `use` when it came through a nested one).
fn use_span(document: &Document, file: u32) -> Option<Span> {
    let target = document.checked.sources.files.get(file as usize)?;
    let target = std::fs::canonicalize(&target.path).ok();
    let (parsed, _) = syntax::parse(0, &document.text);
    let dir = text::uri_to_path(&document.uri)
        .and_then(|p| Path::new(&p).parent().map(Path::to_path_buf));
    let uses: Vec<&ast::Spanned<String>> = parsed
        .items
        .iter()
        .filter_map(|i| match i {
            ast::Item::Use(path) => Some(path),
            _ => None,
        })
        .collect();
    uses.iter()
        .find(|u| {
            let path = dir
                .as_ref()
                .map_or(Path::new(&u.value).to_path_buf(), |d| d.join(&u.value));
            target.is_some() && std::fs::canonicalize(path).ok() == target
        })
        .or(uses.first())
        .map(|u| u.span)
}

/// Each cellc diagnostic as one LSP diagnostic for the edited file, stage
/// by stage: while any file has a syntax error, only the reading and
/// syntax diagnostics (the checker still runs beside syntax errors, but
/// its findings wait until the text parses).
pub(crate) fn diagnostics(document: &Document) -> Vec<lsp::Diagnostic> {
    let all = &document.checked.diagnostics;
    let is_reading = |d: &Diagnostic| {
        d.code.starts_with("cell::syntax::")
            || d.code == "cell::check::io"
            || d.code == "cell::check::use_failed"
    };
    let syntax_broken = all.iter().any(|d| d.code.starts_with("cell::syntax::"));
    all.iter()
        .filter(|d| !syntax_broken || is_reading(d))
        .map(|d| convert(document, d))
        .collect()
}

fn convert(document: &Document, d: &Diagnostic) -> lsp::Diagnostic {
    let primary = d.primary.span;
    let mut related = Vec::new();
    let mut message = d.message.clone();
    let range_span = if primary.file == 0 {
        primary
    } else {
        // A problem in a `use`d file: shown on the `use`, with the place
        // itself as related information.
        let path = document
            .checked
            .sources
            .files
            .get(primary.file as usize)
            .map_or("a used file", |f| f.path.as_str());
        message = format!("in `{path}`: {message}");
        if let Some(at) = location(document, primary) {
            let label = if d.primary.message.is_empty() {
                d.message.clone()
            } else {
                d.primary.message.clone()
            };
            related.push(lsp::DiagnosticRelatedInformation {
                location: at,
                message: label,
            });
        }
        use_span(document, primary.file).unwrap_or_default()
    };
    for label in &d.secondary {
        if let Some(at) = location(document, label.span) {
            related.push(lsp::DiagnosticRelatedInformation {
                location: at,
                message: label.message.clone(),
            });
        }
    }
    if let Some(help) = &d.help {
        message.push_str("\nhelp: ");
        message.push_str(help);
        if let Some(at) = location(document, primary) {
            related.push(lsp::DiagnosticRelatedInformation {
                location: at,
                message: format!("help: {help}"),
            });
        }
    }
    lsp::Diagnostic {
        range: text::range(
            &document.text,
            range_span.start as usize,
            range_span.end as usize,
        ),
        severity: Some(match d.severity {
            Severity::Error => lsp::DiagnosticSeverity::ERROR,
            Severity::Warning => lsp::DiagnosticSeverity::WARNING,
        }),
        code: Some(lsp::NumberOrString::String(d.code.to_string())),
        source: Some("cellc".to_string()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        ..Default::default()
    }
}
