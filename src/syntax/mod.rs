//! Stage 1: source text -> spanned AST. The only module that knows the pest grammar.
//!
//! Parsing never fails: `parse` returns the items it could read and a
//! diagnostic for each item it could not. The text is first split into
//! top-level items (see `split_items`), then each item is parsed on its own,
//! so that one error does not hide the next ones and every error points at
//! the place pest gave up.

pub mod ast;
mod build;
mod build_devices;

use crate::diag::Diagnostic;
use crate::ir::Span;
use pest::Parser;
use std::sync::Once;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/cell.pest"]
pub(crate) struct CellParser;

/// The words that open a top-level item.
pub const TOP_LEVEL_KEYWORDS: &[&str] = &[
    "use",
    "workcell",
    "wall",
    "obstacle",
    "occupancy",
    "robot",
    "param",
    "constraint",
    "sensor",
    "objective",
    "solver",
    "condition",
];

/// The stable code of every syntax error.
pub const PARSE_ERROR: &str = "cell::syntax::unexpected";
/// The code of a word after a number that is not a unit; the parser emits
/// it for a keyword there (`43 in`), the checker for any other word.
pub const UNKNOWN_UNIT: &str = "cell::check::unknown_unit";

/// Parses one file. `file` is the index spans will carry.
pub fn parse(file: u32, text: &str) -> (ast::File, Vec<Diagnostic>) {
    static DETAIL: Once = Once::new();
    // Collect the expected literals at the failure point, for "expected one
    // of" messages. A global switch of pest; setting it twice is harmless.
    DETAIL.call_once(|| pest::set_error_detail(true));
    let mut items = Vec::new();
    let mut diagnostics = Vec::new();
    let mut broken_blocks = Vec::new();
    let mut unparsed_params = Vec::new();
    for (start, end) in split_items(text) {
        let chunk = &text[start..end];
        match CellParser::parse(Rule::item, chunk) {
            Ok(mut pairs) => {
                let builder = build::Builder::new(file, start);
                if let Some(item) = pairs.next().and_then(|p| builder.item(p)) {
                    items.push(item);
                }
                let (errors, broken) = builder.finish();
                diagnostics.extend(errors);
                broken_blocks.extend(broken);
            }
            Err(error) => {
                diagnostics.push(parse_error(file, start, chunk, &error, true));
                if let Some(name) = declared_param_name(chunk) {
                    unparsed_params.push(name);
                }
            }
        }
    }
    let file = ast::File {
        items,
        broken_blocks,
        unparsed_params,
    };
    (file, diagnostics)
}

/// Splits the text into byte ranges of top-level items. An item starts at
/// its first non-blank character and ends at a line break after which the
/// next line opens another item: a top-level keyword either outside every
/// brace, or at the very start of a line (so that a missing `}` costs one
/// item, not the rest of the file). Comments and strings are skipped while
/// counting braces.
pub(crate) fn split_items(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut ranges = Vec::new();
    let mut depth: usize = 0;
    let mut start: Option<usize> = None;
    let mut i = 0;
    while i < bytes.len() {
        let b = bytes[i];
        match b {
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'\n' => {
                if let Some(s) = start {
                    match next_item_start(bytes, i + 1, depth == 0) {
                        Ok(next) => {
                            ranges.push((s, trim_end(bytes, s, i)));
                            start = None;
                            depth = 0;
                            i = next;
                            continue;
                        }
                        // The lines skipped are blank or comments: going on
                        // from there keeps the split linear in the text.
                        Err(reached) => {
                            i = reached;
                            continue;
                        }
                    }
                }
            }
            b' ' | b'\t' | b'\r' => {}
            _ => {
                if start.is_none() {
                    start = Some(i);
                }
                match b {
                    b'{' => depth += 1,
                    b'}' => depth = depth.saturating_sub(1),
                    b'"' => {
                        i += 1;
                        while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                            i += 1;
                        }
                        if i < bytes.len() && bytes[i] == b'\n' {
                            continue;
                        }
                    }
                    _ => {}
                }
            }
        }
        i += 1;
    }
    if let Some(s) = start {
        ranges.push((s, trim_end(bytes, s, bytes.len())));
    }
    ranges
}

/// Where the next item starts after a line break at `from`, if the next
/// non-blank, non-comment text opens one (`Ok`); otherwise `Err` with the
/// position of that text, where scanning resumes. With `indented_ok` false,
/// only a keyword in the first column counts.
fn next_item_start(bytes: &[u8], from: usize, indented_ok: bool) -> Result<usize, usize> {
    let mut i = from;
    let mut line_start = from;
    loop {
        while i < bytes.len() && matches!(bytes[i], b' ' | b'\t' | b'\r') {
            i += 1;
        }
        if i >= bytes.len() {
            return Ok(bytes.len());
        }
        match bytes[i] {
            b'\n' => {
                i += 1;
                line_start = i;
            }
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            _ => {
                if !indented_ok && i != line_start {
                    return Err(i);
                }
                let rest = &bytes[i..];
                let opens = TOP_LEVEL_KEYWORDS.iter().any(|k| {
                    rest.starts_with(k.as_bytes())
                        && rest
                            .get(k.len())
                            .is_none_or(|c| !(c.is_ascii_alphanumeric() || *c == b'_'))
                });
                return if opens { Ok(i) } else { Err(i) };
            }
        }
    }
}

/// The end of `bytes[start..end]` without trailing blanks and comments.
fn trim_end(bytes: &[u8], start: usize, end: usize) -> usize {
    let mut e = end;
    while e > start && matches!(bytes[e - 1], b' ' | b'\t' | b'\r' | b'\n') {
        e -= 1;
    }
    e
}

/// Human words for the rules pest may name in "expected" lists.
fn rule_words(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::ident => "a name",
        Rule::mounted_name => "the name of an obstacle",
        Rule::quantity | Rule::uquantity | Rule::number | Rule::unsigned => "a number",
        Rule::integer => "a whole number",
        Rule::string => "a quoted string",
        Rule::vec3 | Rule::vec23 | Rule::config => "a tuple `(.., .., ..)`",
        Rule::axis | Rule::signed_axis => "an axis `x`, `y` or `z`",
        Rule::direction => "a direction (an axis or a vector)",
        Rule::expr | Rule::term => "an expression",
        Rule::cmp => "`<=`, `>=` or `==`",
        Rule::sign => "`+` or `-`",
        Rule::EOI => "the end of the item",
        _ => return None,
    })
}

/// The name of a `param NAME ...` item that did not parse, so that the
/// checker does not report its uses as undeclared.
fn declared_param_name(chunk: &str) -> Option<String> {
    let rest = chunk.strip_prefix("param")?;
    let rest = rest.trim_start();
    let name: String = rest
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect();
    (!name.is_empty()).then_some(name)
}

/// Parses a quantity written outside a file (a command-line value such as
/// `6cm` or `-40 cm`) with the grammar's own `quantity` rule, so that it
/// means exactly what the same text means in a file. `base` is the offset
/// of `text` in the source `file` its spans point into.
pub fn parse_quantity(
    file: u32,
    base: usize,
    text: &str,
) -> Result<ast::Quantity, Box<Diagnostic>> {
    let lead = text.len() - text.trim_start().len();
    let trimmed = text.trim();
    let base = base + lead;
    let help = "write a number and a unit, for example `6cm`, `-40 cm` or `30deg` (a bare number for a pure quantity)";
    match CellParser::parse(Rule::quantity, trimmed) {
        Ok(mut pairs) => {
            let Some(pair) = pairs.next() else {
                return Err(Box::new(
                    parse_error_at(file, base, trimmed, 0).with_help(help),
                ));
            };
            let used = pair.as_str().len();
            if used < trimmed.len() {
                return Err(Box::new(
                    parse_error_at(file, base, trimmed, used).with_help(help),
                ));
            }
            Ok(build::Builder::new(file, base).quantity(pair))
        }
        Err(error) => Err(Box::new(
            parse_error(file, base, trimmed, &error, false).with_help(help),
        )),
    }
}

/// "unexpected ..." at byte `offset` of `text`.
fn parse_error_at(file: u32, base: usize, text: &str, offset: usize) -> Diagnostic {
    let offset = offset.min(text.len());
    let found = found_text(&text[offset..]);
    let span = Span {
        file,
        start: (base + offset) as u32,
        end: (base + offset + found.len()) as u32,
    };
    if found.is_empty() {
        Diagnostic::error(
            PARSE_ERROR,
            "unexpected end of the value",
            span,
            "the value ends here",
        )
    } else {
        Diagnostic::error(
            PARSE_ERROR,
            format!("unexpected `{found}`"),
            span,
            "not expected here",
        )
    }
}

/// Parses the text of a statement that failed in its block on its own, with
/// the block's entry rule, to say what was expected there.
pub(crate) fn statement_error(file: u32, base: usize, text: &str, entry: Rule) -> Diagnostic {
    match CellParser::parse(entry, text) {
        Err(error) => {
            let mut d = parse_error(file, base, text, &error, false);
            // The entry rule ends at the statement's end, not the item's.
            d.help = d.help.map(|h| {
                h.replace(
                    "the end of the item",
                    "the end of the statement (a line break, `,` or `;`)",
                )
            });
            d
        }
        // The statement parses alone but not in its place (two statements
        // on one line without a separator, for example).
        Ok(_) => Diagnostic::error(
            PARSE_ERROR,
            format!("unexpected `{}`", found_text(text)),
            Span {
                file,
                start: base as u32,
                end: (base + found_text(text).len().max(1).min(text.len())) as u32,
            },
            "not expected here",
        )
        .with_help("separate statements with a line break or `;`"),
    }
}

/// A diagnostic for a pest error in `chunk`, which starts at byte `base` of
/// the file.
fn parse_error(
    file: u32,
    base: usize,
    chunk: &str,
    error: &pest::error::Error<Rule>,
    top_level: bool,
) -> Diagnostic {
    let mut offset = match error.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let mut expected: Vec<String> = Vec::new();
    let attempts = error.parse_attempts();
    // pest's own location tracks rules only; the farthest literal attempt
    // is where the item truly went wrong.
    let farthest = attempts.as_ref().map_or(0, |a| a.max_position);
    let use_rules = farthest <= offset;
    offset = offset.max(farthest);
    if let Some(attempts) = attempts {
        for token in attempts.expected_tokens() {
            // `ParsingToken` is not exported by pest; its display is the
            // literal for the tokens we want, `a..z` for character ranges.
            let token = token.to_string();
            let is_char_range = token.chars().count() == 4 && token.get(1..3) == Some("..");
            // Characters inside numbers, names and comments are noise here.
            let inner = ["#", "_", ".", "e", "E", "\"", "\n", "\u{feff}"].contains(&token.as_str());
            if !is_char_range && !inner && token != "BUILTIN_RULE" && !token.trim().is_empty() {
                expected.push(format!("`{token}`"));
            }
        }
    }
    if let (true, pest::error::ErrorVariant::ParsingError { positives, .. }) =
        (use_rules, &error.variant)
    {
        for rule in positives {
            if let Some(words) = rule_words(*rule) {
                expected.push(words.to_string());
            }
        }
    }
    expected.sort();
    expected.dedup();
    // A rule's words already name its literals.
    for (words, literals) in [
        ("an axis", &["`x`", "`y`", "`z`"][..]),
        ("`<=`, `>=` or `==`", &["`<=`", "`>=`", "`==`"][..]),
        ("`+` or `-`", &["`+`", "`-`"][..]),
    ] {
        if expected.iter().any(|e| e.starts_with(words)) {
            expected.retain(|e| !literals.contains(&e.as_str()));
        }
    }
    // Keep the list readable: the first few, alphabetically.
    let shown = if expected.len() > 10 {
        format!("{}, ...", expected[..10].join(", "))
    } else {
        expected.join(", ")
    };
    let mut offset = offset.min(chunk.len());
    // Never blame a blank: the culprit is the next word.
    offset += chunk[offset..].len() - chunk[offset..].trim_start().len();
    // When pest names nothing it expected, it gave up past a keyword; a
    // keyword right after a number was then meant as its unit (`43 in`).
    if expected.is_empty()
        && let Some(word) = word_after_number(chunk, offset)
    {
        return not_a_unit(file, base, chunk, word);
    }
    let found = found_text(&chunk[offset..]);
    let len = found.len().max(if offset < chunk.len() { 1 } else { 0 });
    let mut end = (offset + len).min(chunk.len());
    while !chunk.is_char_boundary(end) {
        end += 1;
    }
    let span = Span {
        file,
        start: (base + offset) as u32,
        end: (base + end) as u32,
    };
    let (message, label) = if found.is_empty() {
        (
            "unexpected end of item".to_string(),
            "the item ends here".to_string(),
        )
    } else {
        (
            format!("unexpected `{found}`"),
            "not expected here".to_string(),
        )
    };
    let mut diagnostic = Diagnostic::error(PARSE_ERROR, message, span, label);
    if !shown.is_empty() {
        diagnostic = diagnostic.with_help(format!("expected {shown}"));
    } else {
        diagnostic = diagnostic.with_help(item_syntax(chunk));
    }
    if offset == 0 && top_level {
        diagnostic = diagnostic.with_help(format!(
            "expected {}; a top-level item starts with one of {}",
            if shown.is_empty() {
                "an item".to_string()
            } else {
                shown
            },
            TOP_LEVEL_KEYWORDS
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    diagnostic
}

/// The byte range of a word that follows a number where the parse failed
/// (`43 in`, `2 inch`): the failure is at the word, or just after it (pest
/// looks past a keyword before it gives up). `None` when the word is a unit
/// cellc knows, or when no number precedes it.
fn word_after_number(chunk: &str, offset: usize) -> Option<(usize, usize)> {
    let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let starts_word = |t: &str| t.starts_with(|c: char| c.is_ascii_alphabetic());
    // The word at the offset, and the one that ends just before it.
    let mut candidates = Vec::new();
    if starts_word(&chunk[offset..]) {
        let len = chunk[offset..]
            .find(|c: char| !is_word(c))
            .unwrap_or(chunk.len() - offset);
        candidates.push((offset, offset + len));
    }
    let before = chunk[..offset].trim_end();
    let start = before
        .char_indices()
        .rev()
        .find(|&(_, c)| !is_word(c))
        .map_or(0, |(i, c)| i + c.len_utf8());
    if start < before.len() && starts_word(&before[start..]) {
        candidates.push((start, before.len()));
    }
    candidates.into_iter().find(|&(start, end)| {
        if crate::units::unit(&chunk[start..end]).is_some() {
            return false;
        }
        // A number, then blanks on the same line, then the word (not a
        // word glued to what precedes it, as in `1e` or `x1`).
        let gap = chunk[..start].trim_end_matches([' ', '\t']);
        gap.len() < start
            && gap
                .as_bytes()
                .last()
                .is_some_and(|b| b.is_ascii_digit() || *b == b'.')
    })
}

/// "`in` is not a unit": a number followed by a word that is not one.
fn not_a_unit(file: u32, base: usize, chunk: &str, (start, end): (usize, usize)) -> Diagnostic {
    let word = &chunk[start..end];
    let known: Vec<&str> = crate::units::UNITS.iter().map(|u| u.name).collect();
    let imperial = match word {
        "in" | "inch" | "inches" => Some(("inch", 2.54)),
        "ft" | "foot" | "feet" => Some(("foot", 30.48)),
        _ => None,
    };
    let help = match imperial {
        Some((name, cm)) => format!(
            "cellc's units are {}; there are no imperial units: one {name} is {cm} cm",
            known.join(", ")
        ),
        None => format!(
            "cellc's units are {}; write one of them after the number, or end the statement before `{word}`",
            known.join(", ")
        ),
    };
    Diagnostic::error(
        UNKNOWN_UNIT,
        format!("`{word}` is not a unit cellc knows"),
        Span {
            file,
            start: (base + start) as u32,
            end: (base + end) as u32,
        },
        "not a unit",
    )
    .with_help(help)
}

/// The syntax of the item `chunk` opens, for a help line when pest names
/// nothing it expected.
fn item_syntax(chunk: &str) -> String {
    let keyword = chunk
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .next()
        .unwrap_or("");
    let form = match keyword {
        "use" => "`use \"other.cell\"`",
        "workcell" => {
            "`workcell { extent x 0 cm .. 270 cm, y 0 cm .. 270 cm, z 0 cm .. 300 cm; cell 3 cm }`"
        }
        "wall" | "obstacle" => {
            "`wall NAME { box from (0 cm, 0 cm, 0 cm) to (10 cm, 200 cm, 200 cm) }`"
        }
        "occupancy" => "`occupancy NAME { uniform peak 0.1 }`",
        "robot" => {
            "`robot NAME { base at (..); dh standard { .. }; links { .. }; joints { .. }; sample grid .. }`"
        }
        "param" => {
            "`param NAME in LOW .. HIGH start VALUE`, for example `param x in -40 cm .. 40 cm start 0 cm`"
        }
        "constraint" => {
            "`constraint EXPRESSION <= EXPRESSION`, for example `constraint x1 + x2 <= 120 cm`"
        }
        "sensor" => {
            "`sensor NAME: depth { image .. ; fov .. ; range .. ; resolution .. ; mount .. ; look at .. }`"
        }
        "objective" => "`objective { k 14; eps 0.01; scale 1/N }`",
        "solver" => "`solver { mesh tolerance 0.01; evaluations 2000 }`",
        "condition" => "`condition NAME { weight 3; operators station_a }`",
        _ => return "docs/language.md gives the syntax of every item".to_string(),
    };
    format!("the item is written {form} (docs/language.md)")
}

/// The word (or single character) at the start of `rest`, at most 40 bytes.
fn found_text(rest: &str) -> &str {
    let mut end = 0;
    for (i, c) in rest.char_indices() {
        if c.is_alphanumeric() || c == '_' || c == '.' {
            end = i + c.len_utf8();
            if end >= 40 {
                break;
            }
        } else {
            if i == 0 {
                end = c.len_utf8();
            }
            break;
        }
    }
    &rest[..end]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_items_at_top_level_keywords() {
        let text = "param a in 0 .. 1\n  # c\nparam b in 0 .. 1 start\n  0.5\nsensor s: depth {\n  range 1 m .. 2 m\n}\n";
        let ranges = split_items(text);
        let items: Vec<&str> = ranges.iter().map(|&(s, e)| &text[s..e]).collect();
        assert_eq!(
            items,
            vec![
                "param a in 0 .. 1",
                "param b in 0 .. 1 start\n  0.5",
                "sensor s: depth {\n  range 1 m .. 2 m\n}"
            ]
        );
    }

    #[test]
    fn a_missing_brace_costs_one_item() {
        let text = "sensor s: depth {\n  range 1 m .. 2 m\nparam a in 0 .. 1\n";
        let (file, diagnostics) = parse(0, text);
        assert_eq!(diagnostics.len(), 1);
        assert_eq!(file.items.len(), 1);
    }

    #[test]
    fn keeps_going_after_errors() {
        let text = "param a in 0 .. \nparam b in 0 .. 1\nparam c ni 0 .. 1\n";
        let (file, diagnostics) = parse(0, text);
        assert_eq!(file.items.len(), 1);
        assert_eq!(diagnostics.len(), 2);
        assert!(diagnostics.iter().all(|d| d.code == PARSE_ERROR));
        assert_eq!(
            &text[diagnostics[1].primary.span.start as usize
                ..diagnostics[1].primary.span.end as usize],
            "ni"
        );
    }

    #[test]
    fn units_do_not_swallow_keywords() {
        let (file, diagnostics) = parse(
            0,
            "sensor s: depth { mount circle centre (0 m, 0 m, 1 m) radius 170 normal z at s }",
        );
        assert!(diagnostics.is_empty(), "{diagnostics:?}");
        let ast::Item::Sensor(sensor) = &file.items[0] else {
            panic!("not a sensor")
        };
        let ast::SensorStmt::Mount(ast::Mount::Circle { radius, .. }, _) = &sensor.stmts[0] else {
            panic!("not a circle")
        };
        assert!(radius.unit.is_none());
        assert_eq!(radius.number, 170.0);
    }

    #[test]
    fn byte_order_mark_and_crlf_are_blanks() {
        let (file, diagnostics) = parse(
            0,
            "\u{feff}param a in 0 .. 1 start 0.5\r\nparam b in 0 .. 1\r\n",
        );
        assert!(diagnostics.is_empty(), "{diagnostics:?}");
        assert_eq!(file.items.len(), 2);
    }

    #[test]
    fn a_word_after_a_multibyte_character_is_cut_on_a_character_boundary() {
        // Found by the language server's fuzz test: `é` glued to a word.
        for text in ["43 éin", "43 𝔸in", "1 éé"] {
            for offset in (0..=text.len()).filter(|&i| text.is_char_boundary(i)) {
                let _ = word_after_number(text, offset);
            }
        }
        assert_eq!(word_after_number("43 in", 5), Some((3, 5)));
        assert_eq!(word_after_number("43 éin", 7), None);
    }

    #[test]
    fn multibyte_characters_beside_the_culprit_never_panic() {
        for base in [
            "param a in 0 cm .. 43 in start 0 cm",
            "constraint a <= 43 in",
            "wall w { box centre (1 m, 1 m, 1 m) size (1 m, 1 m, 1 m) rotate w 10 deg }",
        ] {
            for at in 0..=base.len() {
                for c in ["é", "𝔸"] {
                    let text = format!("{}{c}{}", &base[..at], &base[at..]);
                    let (_, diagnostics) = parse(0, &text);
                    for d in diagnostics {
                        let span = d.primary.span;
                        assert!(text.is_char_boundary(span.start as usize), "{text}");
                        assert!(text.is_char_boundary(span.end as usize), "{text}");
                    }
                }
            }
        }
    }

    #[test]
    fn ranges_without_spaces() {
        let (file, diagnostics) = parse(0, "param a in 0..1 start 0.5");
        assert!(diagnostics.is_empty(), "{diagnostics:?}");
        let ast::Item::Param(p) = &file.items[0] else {
            panic!("not a param")
        };
        assert_eq!((p.range.lo.number, p.range.hi.number), (0.0, 1.0));
    }
}
