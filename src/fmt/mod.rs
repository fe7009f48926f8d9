//! Editor tooling, formatter: `.cell` text -> the same scenario in canonical layout.
//!
//! The formatter works on tokens, not on the AST, because the AST drops
//! comments and the exact spelling of units. The pest parse tree of each
//! top-level item (the same grammar and item splitting as `crate::syntax`)
//! says three things the tokens alone cannot: which spans are one word
//! (`3cm`, `-85`, `-x`, `"name"`), where the statements of a block start and
//! end (so that `;` and `,` between statements can be told from the commas
//! inside `extent x .., y ..`), and which `+`/`-` are unary. The gaps
//! between those spans hold only keywords, punctuation, blanks and
//! comments, which a small lexer reads. `layout` prints the tokens.
//!
//! Text with syntax errors is never formatted: `format_source` returns the
//! parse diagnostics instead, so that a broken file is left alone.

mod layout;

use crate::diag::Diagnostic;
use crate::ir::Span;
use crate::syntax::{self, CellParser, Rule};
use pest::Parser;
use pest::iterators::Pair;
use std::collections::{HashMap, HashSet};

/// The code of the diagnostic for a formatter bug (its output would not
/// parse the same); the file is then left alone.
pub const INTERNAL_ERROR: &str = "cell::fmt::internal";

/// Formats one file's text. Returns the canonical text, or the syntax
/// diagnostics when the text does not parse (nothing is formatted then).
pub fn format_source(text: &str) -> Result<String, Vec<Diagnostic>> {
    let (parsed, diagnostics) = syntax::parse(0, text);
    if !diagnostics.is_empty() {
        return Err(diagnostics);
    }
    let tree = TreeFacts::collect(text);
    let tokens = lex(text, &tree);
    let formatted = layout::print(&tokens);
    // A last guard: the output must parse cleanly into as many items.
    let (reparsed, rediagnostics) = syntax::parse(0, &formatted);
    if !rediagnostics.is_empty() || reparsed.items.len() != parsed.items.len() {
        let detail = rediagnostics
            .first()
            .map(|d| format!(": {}", d.message))
            .unwrap_or_default();
        return Err(vec![
            Diagnostic::error(
                INTERNAL_ERROR,
                format!("the formatter produced text that does not parse the same{detail}"),
                Span::default(),
                "",
            )
            .with_help("the file was left unchanged; please report this input"),
        ]);
    }
    Ok(formatted)
}

/// What the parse tree says about the text, in byte offsets of the file.
#[derive(Default)]
struct TreeFacts {
    /// Spans printed as one word, by start offset: (end, printed text, unary sign).
    atoms: HashMap<usize, (usize, String, bool)>,
    /// Start offsets of block statements (`cell 3 cm`, `q1 in ..`).
    statement_starts: HashSet<usize>,
    /// End offsets of block statements: a `,` or `;` right after one separates.
    statement_ends: HashSet<usize>,
    /// Start offsets of top-level items.
    item_starts: HashSet<usize>,
}

/// Rules that hold a `{ ... }` block of statements.
const BLOCK_RULES: &[Rule] = &[
    Rule::workcell,
    Rule::obstacle,
    Rule::occupancy,
    Rule::robot,
    Rule::dh,
    Rule::chain,
    Rule::links,
    Rule::joints,
    Rule::sample_list,
    Rule::sensor,
    Rule::objective,
    Rule::solver,
    Rule::condition,
    Rule::cond_robot,
];

/// Children of a block rule that come before its `{` (names, kinds).
const HEADER_RULES: &[Rule] = &[
    Rule::obstacle_kw,
    Rule::ident,
    Rule::sensor_kind,
    Rule::string,
    Rule::dh_convention,
    Rule::robot_source,
];

/// Compound-atomic rules printed as one word even though they have inner pairs.
const WORD_RULES: &[Rule] = &[
    Rule::string,
    Rule::quantity,
    Rule::uquantity,
    Rule::signed_axis,
];

impl TreeFacts {
    fn collect(text: &str) -> TreeFacts {
        let mut facts = TreeFacts::default();
        for (start, end) in syntax::split_items(text) {
            facts.item_starts.insert(start);
            if let Ok(pairs) = CellParser::parse(Rule::item, &text[start..end]) {
                for pair in pairs {
                    facts.visit(pair, start, None, false);
                }
            }
        }
        facts
    }

    fn visit(&mut self, pair: Pair<'_, Rule>, base: usize, parent: Option<Rule>, first: bool) {
        let rule = pair.as_rule();
        let span = pair.as_span();
        let (start, end) = (base + span.start(), base + span.end());
        if start == end {
            // `SOI`, `EOI`: nothing to print.
            return;
        }
        if parent.is_some_and(|p| BLOCK_RULES.contains(&p)) && !HEADER_RULES.contains(&rule) {
            self.statement_starts.insert(start);
            self.statement_ends.insert(end);
        }
        let mut inner = pair.clone().into_inner().peekable();
        if WORD_RULES.contains(&rule) || inner.peek().is_none() {
            let written = pair.as_str();
            // A leaf holding blanks is several literals: the lexer reads them.
            if !written.chars().any(char::is_whitespace) || WORD_RULES.contains(&rule) {
                let printed = match rule {
                    Rule::quantity | Rule::uquantity => canonical_quantity(pair),
                    _ => written.to_string(),
                };
                let unary = rule == Rule::sign && parent == Some(Rule::expr) && first;
                self.atoms.insert(start, (end, printed, unary));
            }
            return;
        }
        for (i, child) in inner.enumerate() {
            self.visit(child, base, Some(rule), i == 0);
        }
    }
}

/// `3cm` and `3  cm` print as `3 cm`; the number and unit as written.
fn canonical_quantity(pair: Pair<'_, Rule>) -> String {
    let mut number = "";
    let mut unit = None;
    for child in pair.clone().into_inner() {
        match child.as_rule() {
            Rule::unit => unit = Some(child.as_str()),
            _ => number = child.as_str(),
        }
    }
    match unit {
        Some(unit) => format!("{number} {unit}"),
        None if number.is_empty() => pair.as_str().to_string(),
        None => number.to_string(),
    }
}

/// What one token is, for the printer.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    /// A word, number, quantity, string or operator.
    Code,
    /// A unary `+` or `-` (no space after it).
    UnarySign,
    Open,
    Close,
    /// A `,` or `;` between two statements of a block (dropped).
    Separator,
    /// `# ...` up to the end of the line, without trailing blanks.
    Comment,
}

#[derive(Debug, Clone)]
struct Token {
    kind: Kind,
    text: String,
    /// Line breaks between the previous token and this one.
    breaks_before: usize,
    statement_start: bool,
    item_start: bool,
}

fn is_word_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// Splits the text into tokens, taking the parse tree's words whole.
fn lex(text: &str, tree: &TreeFacts) -> Vec<Token> {
    let bytes = text.as_bytes();
    let mut tokens: Vec<Token> = Vec::new();
    let mut breaks = 0;
    // End offset of the previous non-comment token and whether it was `{`
    // or a separator: a `,`/`;` after one of those separates statements.
    let mut previous_end = usize::MAX;
    let mut previous_opens = false;
    let mut i = 0;
    while i < bytes.len() {
        let start = i;
        let (kind, text_of, end) = if let Some((end, printed, unary)) = tree.atoms.get(&i) {
            let kind = if *unary { Kind::UnarySign } else { Kind::Code };
            (kind, printed.clone(), *end)
        } else {
            let b = bytes[i];
            if b == b'\n' {
                breaks += 1;
                i += 1;
                continue;
            }
            if b == b' ' || b == b'\t' || b == b'\r' {
                i += 1;
                continue;
            }
            if text[i..].starts_with('\u{feff}') {
                i += '\u{feff}'.len_utf8();
                continue;
            }
            if b == b'#' {
                let mut e = i;
                while e < bytes.len() && bytes[e] != b'\n' {
                    e += 1;
                }
                (Kind::Comment, text[i..e].trim_end().to_string(), e)
            } else if is_word_byte(b) {
                let mut e = i + 1;
                while e < bytes.len() && is_word_byte(bytes[e]) && !tree.atoms.contains_key(&e) {
                    e += 1;
                }
                (Kind::Code, text[i..e].to_string(), e)
            } else {
                let two = text.get(i..i + 2).unwrap_or("");
                if ["..", "<=", ">=", "=="].contains(&two) {
                    (Kind::Code, two.to_string(), i + 2)
                } else {
                    let c = text[i..].chars().next().unwrap_or(' ');
                    let e = i + c.len_utf8();
                    let kind = match c {
                        '{' => Kind::Open,
                        '}' => Kind::Close,
                        ',' | ';'
                            if previous_opens || tree.statement_ends.contains(&previous_end) =>
                        {
                            Kind::Separator
                        }
                        _ => Kind::Code,
                    };
                    (kind, c.to_string(), e)
                }
            }
        };
        if kind != Kind::Comment {
            previous_end = end;
            previous_opens = matches!(kind, Kind::Open | Kind::Separator);
        }
        tokens.push(Token {
            kind,
            text: text_of,
            breaks_before: breaks,
            statement_start: tree.statement_starts.contains(&start),
            item_start: tree.item_starts.contains(&start),
        });
        breaks = 0;
        i = end.max(start + 1);
    }
    tokens
}

#[cfg(test)]
mod tests;
