//! Editor tooling, language server: LSP over stdio, a thin layer over `check::check_source` and `fmt::format_source`.
//!
//! Built on `lsp-server` and `lsp-types` (the crates rust-analyzer uses):
//! the checker is synchronous and fast (milliseconds for the shipped
//! scenarios), so a plain message loop on one thread is enough, and there is
//! no async runtime to carry. Every text change re-checks the whole document
//! (full-text sync). LSP types stay in this module: the library stages know
//! nothing of them.
//!
//! The server never stops on bad input: a request it cannot answer gets an
//! error response, and a panic while handling one message is caught, turned
//! into an error response (or a log line for a notification), and the loop
//! goes on.

pub mod analysis;
pub mod text;

use crate::check::{Checked, check_source};
use crate::diag::{Diagnostic, Severity};
use crate::ir::Span;
use crate::syntax::{self, ast};
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types as lsp;
use serde_json::Value;
use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

/// One open document and the last check of its text.
struct Document {
    uri: lsp::Uri,
    text: String,
    version: i32,
    checked: Checked,
}

#[derive(Default)]
struct Server {
    /// By URI text.
    documents: HashMap<String, Document>,
}

/// The capabilities the server announces.
pub fn capabilities() -> lsp::ServerCapabilities {
    lsp::ServerCapabilities {
        text_document_sync: Some(lsp::TextDocumentSyncCapability::Kind(
            lsp::TextDocumentSyncKind::FULL,
        )),
        hover_provider: Some(lsp::HoverProviderCapability::Simple(true)),
        definition_provider: Some(lsp::OneOf::Left(true)),
        document_symbol_provider: Some(lsp::OneOf::Left(true)),
        completion_provider: Some(lsp::CompletionOptions::default()),
        document_formatting_provider: Some(lsp::OneOf::Left(true)),
        ..Default::default()
    }
}

/// Runs the server on a connection until the client shuts it down (or the
/// connection closes). Errors are protocol failures, not document problems.
pub fn serve(connection: &Connection) -> Result<(), String> {
    let capabilities = serde_json::to_value(capabilities()).map_err(|e| e.to_string())?;
    connection
        .initialize(capabilities)
        .map_err(|e| e.to_string())?;
    let mut server = Server::default();
    for message in &connection.receiver {
        match message {
            Message::Request(request) => {
                if connection
                    .handle_shutdown(&request)
                    .map_err(|e| e.to_string())?
                {
                    return Ok(());
                }
                let response = answer(request.id.clone(), || server.request(&request));
                connection
                    .sender
                    .send(response.into())
                    .map_err(|e| e.to_string())?;
            }
            Message::Notification(notification) => {
                if notification.method == "exit" {
                    return Ok(());
                }
                let outcome = catch_unwind(AssertUnwindSafe(|| server.notification(notification)));
                match outcome {
                    Ok(publish) => {
                        for message in publish {
                            connection
                                .sender
                                .send(message.into())
                                .map_err(|e| e.to_string())?;
                        }
                    }
                    Err(_) => eprintln!("cellc lsp: internal error on a notification (ignored)"),
                }
            }
            Message::Response(_) => {}
        }
    }
    Ok(())
}

/// A failed request: an LSP error code and a message.
type Failure = (ErrorCode, String);

/// Runs one request handler, turning its failure or panic into an error
/// response, so that one bad request never stops the server.
pub(crate) fn answer(id: RequestId, handler: impl FnOnce() -> Result<Value, Failure>) -> Response {
    match catch_unwind(AssertUnwindSafe(handler)) {
        Ok(Ok(value)) => Response::new_ok(id, value),
        Ok(Err((code, message))) => Response::new_err(id, code as i32, message),
        Err(_) => Response::new_err(
            id,
            ErrorCode::InternalError as i32,
            "cellc lsp: internal error while answering this request".to_string(),
        ),
    }
}

fn params<P: serde::de::DeserializeOwned>(value: &Value) -> Result<P, Failure> {
    serde_json::from_value(value.clone())
        .map_err(|e| (ErrorCode::InvalidParams, format!("invalid parameters: {e}")))
}

fn to_value<T: serde::Serialize>(value: T) -> Result<Value, Failure> {
    serde_json::to_value(value).map_err(|e| (ErrorCode::InternalError, e.to_string()))
}

impl Server {
    fn document(&self, uri: &lsp::Uri) -> Result<&Document, Failure> {
        self.documents.get(uri.as_str()).ok_or_else(|| {
            (
                ErrorCode::InvalidParams,
                format!("`{}` is not an open document", uri.as_str()),
            )
        })
    }

    fn request(&mut self, request: &Request) -> Result<Value, Failure> {
        let p = &request.params;
        match request.method.as_str() {
            "textDocument/hover" => {
                let q: lsp::HoverParams = params(p)?;
                let at = q.text_document_position_params;
                to_value(hover(self.document(&at.text_document.uri)?, at.position))
            }
            "textDocument/definition" => {
                let q: lsp::GotoDefinitionParams = params(p)?;
                let at = q.text_document_position_params;
                to_value(definition(
                    self.document(&at.text_document.uri)?,
                    at.position,
                ))
            }
            "textDocument/documentSymbol" => {
                let q: lsp::DocumentSymbolParams = params(p)?;
                to_value(lsp::DocumentSymbolResponse::Nested(symbols(
                    self.document(&q.text_document.uri)?,
                )))
            }
            "textDocument/completion" => {
                let q: lsp::CompletionParams = params(p)?;
                let uri = q.text_document_position.text_document.uri;
                to_value(lsp::CompletionResponse::Array(completion(
                    self.document(&uri)?,
                )))
            }
            "textDocument/formatting" => {
                let q: lsp::DocumentFormattingParams = params(p)?;
                let document = self.document(&q.text_document.uri)?;
                match crate::fmt::format_source(&document.text) {
                    Ok(formatted) if formatted == document.text => {
                        to_value(Vec::<lsp::TextEdit>::new())
                    }
                    Ok(formatted) => to_value(vec![lsp::TextEdit {
                        range: text::whole(&document.text),
                        new_text: formatted,
                    }]),
                    Err(diagnostics) => Err((
                        ErrorCode::RequestFailed,
                        format!(
                            "not formatted: the file has {} syntax error(s); fix them first",
                            diagnostics.len()
                        ),
                    )),
                }
            }
            other => Err((
                ErrorCode::MethodNotFound,
                format!("cellc lsp does not handle `{other}`"),
            )),
        }
    }

    /// Handles a notification; returns the diagnostics to publish.
    fn notification(&mut self, notification: Notification) -> Vec<Notification> {
        let p = &notification.params;
        match notification.method.as_str() {
            "textDocument/didOpen" => {
                let Ok(q) = params::<lsp::DidOpenTextDocumentParams>(p) else {
                    return Vec::new();
                };
                let d = q.text_document;
                self.update(d.uri, d.text, d.version)
            }
            "textDocument/didChange" => {
                let Ok(q) = params::<lsp::DidChangeTextDocumentParams>(p) else {
                    return Vec::new();
                };
                let uri = q.text_document.uri;
                let Some(mut text) = self.documents.get(uri.as_str()).map(|d| d.text.clone())
                else {
                    return Vec::new();
                };
                for change in q.content_changes {
                    match change.range {
                        // A client that sends ranges anyway: apply them.
                        Some(range) => {
                            let start = text::offset(&text, range.start);
                            let end = text::offset(&text, range.end).max(start);
                            text.replace_range(start..end, &change.text);
                        }
                        None => text = change.text,
                    }
                }
                self.update(uri, text, q.text_document.version)
            }
            "textDocument/didClose" => {
                let Ok(q) = params::<lsp::DidCloseTextDocumentParams>(p) else {
                    return Vec::new();
                };
                let uri = q.text_document.uri;
                self.documents.remove(uri.as_str());
                vec![publish(uri, Vec::new(), None)]
            }
            _ => Vec::new(),
        }
    }

    fn update(&mut self, uri: lsp::Uri, text: String, version: i32) -> Vec<Notification> {
        let label = text::uri_to_path(&uri).unwrap_or_else(|| uri.as_str().to_string());
        let checked = check_source(&label, &text);
        let document = Document {
            uri: uri.clone(),
            text,
            version,
            checked,
        };
        let diagnostics = diagnostics(&document);
        let version = document.version;
        self.documents.insert(uri.as_str().to_string(), document);
        vec![publish(uri, diagnostics, Some(version))]
    }
}

fn publish(uri: lsp::Uri, diagnostics: Vec<lsp::Diagnostic>, version: Option<i32>) -> Notification {
    Notification::new(
        "textDocument/publishDiagnostics".to_string(),
        lsp::PublishDiagnosticsParams {
            uri,
            diagnostics,
            version,
        },
    )
}

/// Where a span is, in the edited file or in a `use`d one.
fn location(document: &Document, span: Span) -> Option<lsp::Location> {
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
fn diagnostics(document: &Document) -> Vec<lsp::Diagnostic> {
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

fn hover(document: &Document, position: lsp::Position) -> Option<lsp::Hover> {
    let offset = text::offset(&document.text, position);
    let (start, end, markdown) =
        if let Some((start, end, number, unit)) = analysis::quantity_at(&document.text, offset) {
            (start, end, analysis::quantity_hover(number, unit))
        } else {
            let (start, end) = analysis::word_at(&document.text, offset)?;
            let word = &document.text[start..end];
            let declarations = analysis::declarations(&document.checked);
            let declaration = declarations.iter().find(|d| d.name == word)?;
            (
                start,
                end,
                analysis::name_hover(declaration, &document.checked),
            )
        };
    Some(lsp::Hover {
        contents: lsp::HoverContents::Markup(lsp::MarkupContent {
            kind: lsp::MarkupKind::Markdown,
            value: markdown,
        }),
        range: Some(text::range(&document.text, start, end)),
    })
}

fn definition(document: &Document, position: lsp::Position) -> Option<lsp::GotoDefinitionResponse> {
    let offset = text::offset(&document.text, position);
    let (start, end) = analysis::word_at(&document.text, offset)?;
    let word = &document.text[start..end];
    let locations: Vec<lsp::Location> = analysis::declarations(&document.checked)
        .iter()
        .filter(|d| d.name == word)
        .filter_map(|d| location(document, d.name_span))
        .collect();
    match locations.len() {
        0 => None,
        1 => locations
            .into_iter()
            .next()
            .map(lsp::GotoDefinitionResponse::Scalar),
        _ => Some(lsp::GotoDefinitionResponse::Array(locations)),
    }
}

#[allow(deprecated)] // `DocumentSymbol::deprecated` must be written out.
fn symbol(
    text: &str,
    name: String,
    detail: &str,
    kind: lsp::SymbolKind,
    span: Span,
    name_span: Span,
    children: Vec<lsp::DocumentSymbol>,
) -> lsp::DocumentSymbol {
    lsp::DocumentSymbol {
        name: if name.is_empty() {
            detail.to_string()
        } else {
            name
        },
        detail: Some(detail.to_string()),
        kind,
        tags: None,
        deprecated: None,
        range: text::range(text, span.start as usize, span.end as usize),
        selection_range: text::range(text, name_span.start as usize, name_span.end as usize),
        children: (!children.is_empty()).then_some(children),
    }
}

/// The outline: every top-level item, and the joints of the robot.
fn symbols(document: &Document) -> Vec<lsp::DocumentSymbol> {
    use lsp::SymbolKind as K;
    let text = &document.text;
    let (parsed, _) = syntax::parse(0, text);
    let mut out = Vec::new();
    for item in &parsed.items {
        let s = |name: &str, detail, kind, span, name_span, children| {
            symbol(
                text,
                name.to_string(),
                detail,
                kind,
                span,
                name_span,
                children,
            )
        };
        out.push(match item {
            ast::Item::Use(p) => s(&p.value, "use", K::FILE, p.span, p.span, vec![]),
            ast::Item::Workcell(w) => {
                let name_span = w.name.as_ref().map_or(w.span, |n| n.span);
                let name = w.name.as_ref().map_or("", |n| n.value.as_str());
                s(name, "workcell", K::NAMESPACE, w.span, name_span, vec![])
            }
            ast::Item::Obstacle(o) => s(
                &o.name.value,
                "obstacle",
                K::OBJECT,
                o.span,
                o.name.span,
                vec![],
            ),
            ast::Item::Occupancy(o) => s(
                &o.name.value,
                "occupancy",
                K::FIELD,
                o.span,
                o.name.span,
                vec![],
            ),
            ast::Item::Robot(r) => {
                let mut joints = Vec::new();
                for stmt in &r.stmts {
                    if let ast::RobotStmt::Joints { joints: list, .. } = stmt {
                        for j in list {
                            joints.push(s(
                                &j.name.value,
                                "joint",
                                K::VARIABLE,
                                j.span,
                                j.name.span,
                                vec![],
                            ));
                        }
                    }
                }
                s(
                    &r.name.value,
                    "robot",
                    K::CLASS,
                    r.span,
                    r.name.span,
                    joints,
                )
            }
            ast::Item::Param(p) => s(
                &p.name.value,
                "parameter",
                K::VARIABLE,
                p.span,
                p.name.span,
                vec![],
            ),
            ast::Item::Constraint(c) => {
                s(&c.text, "constraint", K::OPERATOR, c.span, c.span, vec![])
            }
            ast::Item::Sensor(x) => s(
                &x.name.value,
                "sensor",
                K::EVENT,
                x.span,
                x.name.span,
                vec![],
            ),
            ast::Item::Objective(o) => s("", "objective", K::FUNCTION, o.span, o.span, vec![]),
            ast::Item::Solver(o) => s("", "solver", K::PROPERTY, o.span, o.span, vec![]),
        });
    }
    out
}

/// Keywords, units and every declared name.
fn completion(document: &Document) -> Vec<lsp::CompletionItem> {
    let keyword = |word: &str, detail: &str| lsp::CompletionItem {
        label: word.to_string(),
        kind: Some(lsp::CompletionItemKind::KEYWORD),
        detail: Some(detail.to_string()),
        ..Default::default()
    };
    let mut items: Vec<lsp::CompletionItem> = syntax::TOP_LEVEL_KEYWORDS
        .iter()
        .map(|k| keyword(k, "top-level item"))
        .collect();
    items.extend(
        analysis::STATEMENT_KEYWORDS
            .iter()
            .map(|k| keyword(k, "keyword")),
    );
    items.extend(crate::units::UNITS.iter().map(|u| lsp::CompletionItem {
        label: u.name.to_string(),
        kind: Some(lsp::CompletionItemKind::UNIT),
        detail: Some(format!("unit, {} in SI", u.to_si)),
        ..Default::default()
    }));
    let mut seen = std::collections::HashSet::new();
    for d in analysis::declarations(&document.checked) {
        if seen.insert(d.name.clone()) {
            items.push(lsp::CompletionItem {
                label: d.name.clone(),
                kind: Some(lsp::CompletionItemKind::VARIABLE),
                detail: Some(d.kind.to_string()),
                ..Default::default()
            });
        }
    }
    items
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_handler_gets_an_error_response() {
        let response = answer(RequestId::from(7), || panic!("deliberate"));
        let error = response.response_result.expect_err("an error response");
        assert_eq!(error.code, ErrorCode::InternalError as i32);
        let fine = answer(RequestId::from(8), || Ok(Value::Bool(true)));
        assert_eq!(fine.response_result.ok(), Some(Value::Bool(true)));
    }
}
