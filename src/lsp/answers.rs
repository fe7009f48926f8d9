//! Editor tooling, language server: answers to hover, definition, outline (document symbols) and completion requests.

use super::diagnostics::location;
use super::{Document, analysis, text};
use crate::ir::Span;
use crate::syntax::{self, ast};
use lsp_types as lsp;

/// The file a string literal under the cursor names (a URDF, mesh, task
/// or `use`d file), relative to the edited file's folder, when it exists.
fn file_at(document: &Document, offset: usize) -> Option<(usize, usize, std::path::PathBuf)> {
    let (start, end) = analysis::string_at(&document.text, offset)?;
    let written = std::path::Path::new(&document.text[start..end]);
    let path = if written.is_absolute() {
        written.to_path_buf()
    } else {
        let own = text::uri_to_path(&document.uri)?;
        std::path::Path::new(&own).parent()?.join(written)
    };
    path.is_file().then_some((start, end, path))
}

pub(crate) fn hover(document: &Document, position: lsp::Position) -> Option<lsp::Hover> {
    let offset = text::offset(&document.text, position);
    let (start, end, markdown) = if let Some((start, end, path)) = file_at(document, offset) {
        // A URDF robot's file: its joints; any other file: where it is.
        let robot = document.checked.scenario.as_ref().and_then(|s| {
            s.robots.iter().find(|r| {
                r.urdf.as_ref().is_some_and(|u| {
                    std::fs::canonicalize(&u.resolved).ok() == std::fs::canonicalize(&path).ok()
                })
            })
        });
        let markdown = match robot {
            Some(r) => format!("file `{}`\n\n{}", path.display(), analysis::robot_hover(r)),
            None => format!("file `{}`", path.display()),
        };
        (start, end, markdown)
    } else if let Some((start, end, number, unit)) = analysis::quantity_at(&document.text, offset) {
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

pub(crate) fn definition(
    document: &Document,
    position: lsp::Position,
) -> Option<lsp::GotoDefinitionResponse> {
    let offset = text::offset(&document.text, position);
    if let Some((_, _, path)) = file_at(document, offset) {
        // A file the scenario names opens at its start.
        let uri = text::path_to_uri(&path.display().to_string())?;
        return Some(lsp::GotoDefinitionResponse::Scalar(lsp::Location {
            uri,
            range: lsp::Range::default(),
        }));
    }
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
pub(crate) fn symbols(document: &Document) -> Vec<lsp::DocumentSymbol> {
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
            ast::Item::Condition(c) => s(
                &c.name.value,
                "condition",
                K::ENUM_MEMBER,
                c.span,
                c.name.span,
                vec![],
            ),
        });
    }
    out
}

/// Keywords, units and every declared name.
pub(crate) fn completion(document: &Document) -> Vec<lsp::CompletionItem> {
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
