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
mod answers;
mod diagnostics;
pub mod text;

use crate::check::{Checked, check_source};
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types as lsp;
use serde_json::Value;
use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// One open document and the last check of its text.
pub(crate) struct Document {
    pub(crate) uri: lsp::Uri,
    pub(crate) text: String,
    pub(crate) version: i32,
    pub(crate) checked: Checked,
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
                to_value(answers::hover(
                    self.document(&at.text_document.uri)?,
                    at.position,
                ))
            }
            "textDocument/definition" => {
                let q: lsp::GotoDefinitionParams = params(p)?;
                let at = q.text_document_position_params;
                to_value(answers::definition(
                    self.document(&at.text_document.uri)?,
                    at.position,
                ))
            }
            "textDocument/documentSymbol" => {
                let q: lsp::DocumentSymbolParams = params(p)?;
                to_value(lsp::DocumentSymbolResponse::Nested(answers::symbols(
                    self.document(&q.text_document.uri)?,
                )))
            }
            "textDocument/completion" => {
                let q: lsp::CompletionParams = params(p)?;
                let uri = q.text_document_position.text_document.uri;
                to_value(lsp::CompletionResponse::Array(answers::completion(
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
        let diagnostics = diagnostics::diagnostics(&document);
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
