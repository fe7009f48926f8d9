//! Output: renderers of `diag::Diagnostic`: miette's graphical report (for
//! people) and JSON lines (for editors and CI).
//!
//! Both read only the diagnostic data model and the source texts, so every
//! stage's diagnostics render the same way. The graphical renderer takes a
//! fixed theme and width so that tests can snapshot it.

use crate::diag::{Diagnostic, Label, Severity, Sources};
use crate::ir::Span;
use miette::{
    GraphicalReportHandler, GraphicalTheme, LabeledSpan, MietteDiagnostic, NamedSource, Report,
};
use serde::Serialize;

/// Source lines longer than this are not shown in the graphical report
/// (a 10 MB line would flood the terminal); the location is still given.
const MAX_SHOWN_LINE_BYTES: usize = 1000;

/// How the graphical report looks.
#[derive(Debug, Clone, Copy)]
pub struct Style {
    pub colour: bool,
    pub width: usize,
}

impl Style {
    /// Colour only when stdout is a terminal and NO_COLOR is unset.
    pub fn for_stdout(width: Option<usize>) -> Self {
        use std::io::IsTerminal;
        let colour = std::io::stdout().is_terminal()
            && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
        Style {
            colour,
            width: width.unwrap_or(100),
        }
    }

    /// The fixed style of the snapshot tests.
    pub fn plain(width: usize) -> Self {
        Style {
            colour: false,
            width,
        }
    }
}

/// Renders one diagnostic as miette's graphical report.
pub fn render_human(diagnostic: &Diagnostic, sources: &Sources, style: Style) -> String {
    let theme = if style.colour {
        GraphicalTheme::unicode()
    } else {
        GraphicalTheme::unicode_nocolor()
    };
    let handler = GraphicalReportHandler::new_themed(theme)
        .with_width(style.width)
        .with_links(false);
    let file = diagnostic.primary.span.file as usize;
    let source = sources.files.get(file);
    let text = source.map_or("", |s| s.text.as_str());
    let path = source.map_or("<unknown>", |s| s.path.as_str());

    let mut notes = Vec::new();
    let mut labels = Vec::new();
    let mut push_label = |label: &Label, primary: bool, labels: &mut Vec<LabeledSpan>| {
        let same_file = label.span.file as usize == file;
        if same_file && shown(text, label.span) {
            let (start, len) = clamp(text, label.span);
            let message = (!label.message.is_empty()).then(|| label.message.clone());
            labels.push(if primary {
                LabeledSpan::new_primary_with_span(message, (start, len))
            } else {
                LabeledSpan::new_with_span(message, (start, len))
            });
        } else {
            let (p, line, col) = locate(sources, label.span);
            let message = if label.message.is_empty() {
                String::new()
            } else {
                format!(": {}", label.message)
            };
            notes.push(format!("at {p}:{line}:{col}{message}"));
        }
    };
    push_label(&diagnostic.primary, true, &mut labels);
    for s in &diagnostic.secondary {
        push_label(s, false, &mut labels);
    }
    let mut help = diagnostic.help.clone().unwrap_or_default();
    for n in notes {
        if !help.is_empty() {
            help.push('\n');
        }
        help.push_str(&n);
    }
    let mut md = MietteDiagnostic::new(diagnostic.message.clone())
        .with_code(diagnostic.code)
        .with_severity(match diagnostic.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        })
        .with_labels(labels);
    if !help.is_empty() {
        md = md.with_help(help);
    }
    let report = Report::new(md).with_source_code(NamedSource::new(path, text.to_string()));
    let mut out = String::new();
    if handler.render_report(&mut out, report.as_ref()).is_err() {
        out = format!("{}: {}\n", diagnostic.code, diagnostic.message);
    }
    out
}

/// True when the span's line is short enough to show.
fn shown(text: &str, span: Span) -> bool {
    let start = (span.start as usize).min(text.len());
    let line_start = text[..floor_boundary(text, start)]
        .rfind('\n')
        .map_or(0, |i| i + 1);
    let line_end = text[floor_boundary(text, start)..]
        .find('\n')
        .map_or(text.len(), |i| start + i);
    line_end - line_start <= MAX_SHOWN_LINE_BYTES && (span.end as usize) <= text.len()
}

fn floor_boundary(text: &str, mut i: usize) -> usize {
    i = i.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The span as (offset, length), inside the text and on char boundaries.
fn clamp(text: &str, span: Span) -> (usize, usize) {
    let start = floor_boundary(text, span.start as usize);
    let mut end = (span.end as usize).clamp(start, text.len());
    while !text.is_char_boundary(end) {
        end += 1;
    }
    (start, end - start)
}

/// The 1-based line and column (in characters) of a byte offset.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = floor_boundary(text, offset);
    let before = &text[..offset];
    let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

fn locate(sources: &Sources, span: Span) -> (String, usize, usize) {
    match sources.files.get(span.file as usize) {
        Some(f) => {
            let (l, c) = line_column(&f.text, span.start as usize);
            (f.path.clone(), l, c)
        }
        None => ("<unknown>".to_string(), 1, 1),
    }
}

#[derive(Serialize)]
struct JsonSpan {
    file: String,
    offset: u32,
    length: u32,
    line: usize,
    column: usize,
    end_line: usize,
    end_column: usize,
}

#[derive(Serialize)]
struct JsonLabel {
    #[serde(flatten)]
    span: JsonSpan,
    message: String,
    primary: bool,
}

#[derive(Serialize)]
struct JsonDiagnostic<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    code: &'a str,
    severity: Severity,
    message: &'a str,
    #[serde(flatten)]
    span: JsonSpan,
    labels: Vec<JsonLabel>,
    help: Option<&'a str>,
}

fn json_span(sources: &Sources, span: Span) -> JsonSpan {
    let (file, text) = match sources.files.get(span.file as usize) {
        Some(f) => (f.path.clone(), f.text.as_str()),
        None => (String::new(), ""),
    };
    let (line, column) = line_column(text, span.start as usize);
    let (end_line, end_column) = line_column(text, span.end as usize);
    JsonSpan {
        file,
        offset: span.start,
        length: span.end.saturating_sub(span.start),
        line,
        column,
        end_line,
        end_column,
    }
}

/// Renders one diagnostic as one line of JSON (no trailing newline):
/// `type` ("diagnostic"), `code`, `severity`, `message`, the primary span
/// (`file`, byte `offset` and `length`, 1-based `line`, `column`,
/// `end_line`, `end_column`, columns counted in characters), `labels` (each
/// with its span, `message` and `primary`), and `help` (or null).
pub fn render_json(diagnostic: &Diagnostic, sources: &Sources) -> String {
    let mut labels = vec![JsonLabel {
        span: json_span(sources, diagnostic.primary.span),
        message: diagnostic.primary.message.clone(),
        primary: true,
    }];
    for s in &diagnostic.secondary {
        labels.push(JsonLabel {
            span: json_span(sources, s.span),
            message: s.message.clone(),
            primary: false,
        });
    }
    let json = JsonDiagnostic {
        kind: "diagnostic",
        code: diagnostic.code,
        severity: diagnostic.severity,
        message: &diagnostic.message,
        span: json_span(sources, diagnostic.primary.span),
        labels,
        help: diagnostic.help.as_deref(),
    };
    serde_json::to_string(&json).unwrap_or_else(|_| "{}".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::SourceFile;

    #[test]
    fn line_and_column_count_characters() {
        let text = "ab\nçd\nef";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 3), (2, 1));
        // After the two-byte `ç`.
        assert_eq!(line_column(text, 5), (2, 2));
        assert_eq!(line_column(text, text.len()), (3, 3));
    }

    #[test]
    fn json_has_every_field() {
        let sources = Sources {
            files: vec![SourceFile {
                path: "f.cell".into(),
                text: "param a in 0 .. 1\n".into(),
            }],
        };
        let d = Diagnostic::error(
            "cell::check::x",
            "msg",
            Span {
                file: 0,
                start: 6,
                end: 7,
            },
            "here",
        )
        .with_secondary(
            Span {
                file: 0,
                start: 11,
                end: 12,
            },
            "there",
        )
        .with_help("fix it");
        let v: serde_json::Value = serde_json::from_str(&render_json(&d, &sources)).unwrap();
        assert_eq!(v["code"], "cell::check::x");
        assert_eq!(v["severity"], "error");
        assert_eq!(v["file"], "f.cell");
        assert_eq!(
            (v["offset"].as_u64(), v["length"].as_u64()),
            (Some(6), Some(1))
        );
        assert_eq!(
            (
                v["line"].as_u64(),
                v["column"].as_u64(),
                v["end_column"].as_u64()
            ),
            (Some(1), Some(7), Some(8))
        );
        assert_eq!(v["labels"].as_array().unwrap().len(), 2);
        assert_eq!(v["labels"][1]["column"], 12);
        assert_eq!(v["help"], "fix it");
    }
}
