//! Editor tooling, formatter: prints the lexed tokens in the canonical layout.
//!
//! The layout: 4-space indentation per open brace; every top-level item and
//! every block statement on its own line (separators `;` and `,` between
//! statements are replaced by line breaks); `{` at the end of its line and
//! `}` on a line of its own; single spaces between words and around
//! operators, except none inside parentheses, before `,` and `:`, and
//! around the `*` of `2*a`; a comment stays where it was, at the
//! end of its line or on a line of its own; runs of blank lines become one,
//! and none follow `{` or precede `}`. A statement is joined onto one line
//! unless a comment ends a line inside it; the rest then goes on the next
//! line, indented once more. The rows of a `dh` table are aligned in
//! columns (each as wide as its widest cell, four spaces apart), so that a
//! header comment over the columns stays aligned. Trailing comments on
//! consecutive lines start in one column, one space after the longest code.

use super::{Kind, Token};

const INDENT: &str = "    ";

#[derive(Default)]
struct Printer {
    lines: Vec<String>,
    /// The line being built, without its indentation.
    line: String,
    indent: usize,
    /// The next code token must start a new line.
    pending_break: bool,
    previous: Option<Kind>,
    previous_text: String,
    /// The line being built holds a `{`.
    line_opens: bool,
    /// The last line written held a `{`: no blank line may follow it.
    last_line_opened: bool,
    /// Lines that end with a comment after code: (line index, comment length in bytes).
    trailing: Vec<(usize, usize)>,
}

impl Printer {
    fn flush(&mut self) {
        if !self.line.is_empty() {
            let line = std::mem::take(&mut self.line);
            self.lines.push(line.trim_end().to_string());
            self.last_line_opened = self.line_opens;
        }
        self.line_opens = false;
        self.pending_break = false;
    }

    /// Puts one blank line before the next line, when the input had one and
    /// the previous line neither opens a block nor is blank.
    fn blank_if(&mut self, wanted: bool) {
        if !wanted {
            return;
        }
        if let Some(last) = self.lines.last()
            && !last.is_empty()
            && !self.last_line_opened
        {
            self.lines.push(String::new());
        }
    }

    fn start_line(&mut self, extra: usize) {
        self.line = INDENT.repeat(self.indent + extra);
    }

    fn code(&mut self, token: &Token) {
        let starts = token.item_start || token.statement_start;
        if starts || self.pending_break {
            self.flush();
        }
        if self.line.is_empty() {
            self.blank_if(starts && token.breaks_before >= 2);
            // A line inside a statement (after a comment) is indented once more.
            let continues = !starts
                && !matches!(self.previous, None | Some(Kind::Open) | Some(Kind::Close))
                && token.kind != Kind::Close;
            self.start_line(usize::from(continues));
        } else if self.wants_space(token) {
            self.line.push(' ');
        }
        self.line.push_str(&token.text);
        self.previous = Some(token.kind.clone());
        self.previous_text = token.text.clone();
    }

    fn wants_space(&self, token: &Token) -> bool {
        // `2*a` is written tight, as in the language reference: the product
        // binds more strongly than the `+` and `-` around it.
        let tight_before = [")", ",", ":", "*"].contains(&token.text.as_str());
        let tight_after = self.previous_text == "("
            || self.previous_text == "*"
            || matches!(self.previous, Some(Kind::UnarySign));
        !(tight_before || tight_after || self.line.ends_with(' '))
    }

    fn comment(&mut self, token: &Token) {
        if token.breaks_before == 0 && !self.line.trim().is_empty() {
            self.line.push(' ');
            self.line.push_str(&token.text);
            self.trailing.push((self.lines.len(), token.text.len()));
            self.flush();
        } else {
            self.flush();
            self.blank_if(token.breaks_before >= 2);
            self.start_line(0);
            self.line.push_str(&token.text);
            self.flush();
        }
        // The next code token goes on a new line.
        self.pending_break = true;
    }
}

/// Prints the tokens of a file that parsed cleanly.
pub(super) fn print(tokens: &[Token]) -> String {
    let mut p = Printer::default();
    for token in tokens {
        match token.kind {
            Kind::Comment => p.comment(token),
            Kind::Separator => {}
            Kind::Open => {
                p.code(token);
                p.line_opens = true;
                p.indent += 1;
                p.pending_break = true;
            }
            Kind::Close => {
                p.flush();
                p.indent = p.indent.saturating_sub(1);
                p.code(token);
                p.pending_break = true;
            }
            Kind::Code | Kind::UnarySign => p.code(token),
        }
    }
    p.flush();
    while p.lines.last().is_some_and(String::is_empty) {
        p.lines.pop();
    }
    if p.lines.is_empty() {
        return String::new();
    }
    align_dh_tables(&mut p.lines);
    align_trailing_comments(&mut p.lines, &p.trailing);
    let mut out = p.lines.join("\n");
    out.push('\n');
    out
}

/// The columns of a `dh` row, `q1: 0 cm 90 deg 60 cm 0 deg`: the joint and
/// four quantities (a number and its unit, if any), and the trailing comment.
fn dh_cells(line: &str) -> Option<(Vec<String>, Option<&str>)> {
    let trimmed = line.trim();
    if trimmed.starts_with('#') {
        return None;
    }
    let (code, comment) = match trimmed.find('#') {
        Some(i) => (trimmed[..i].trim_end(), Some(&trimmed[i..])),
        None => (trimmed, None),
    };
    let mut words = code.split(' ').peekable();
    let joint = words.next()?;
    if !joint.ends_with(':') || joint.len() < 2 {
        return None;
    }
    let mut cells = vec![joint.to_string()];
    while let Some(number) = words.next() {
        let mut cell = number.to_string();
        if let Some(unit) = words.next_if(|w| w.starts_with(|c: char| c.is_ascii_alphabetic())) {
            cell.push(' ');
            cell.push_str(unit);
        }
        cells.push(cell);
    }
    (cells.len() == 5).then_some((cells, comment))
}

/// Aligns the rows of every `dh standard { ... }` or `dh modified { ... }`.
fn align_dh_tables(lines: &mut [String]) {
    let mut i = 0;
    while i < lines.len() {
        let opens = {
            let t = lines[i].trim();
            t == "dh standard {" || t == "dh modified {"
        };
        if !opens {
            i += 1;
            continue;
        }
        let indent = lines[i].len() - lines[i].trim_start().len() + INDENT.len();
        let mut end = i + 1;
        while end < lines.len() && lines[end].trim() != "}" {
            end += 1;
        }
        let rows: Vec<(usize, Vec<String>, Option<String>)> = (i + 1..end)
            .filter_map(|k| {
                dh_cells(&lines[k]).map(|(cells, comment)| (k, cells, comment.map(str::to_string)))
            })
            .collect();
        let mut widths = [0usize; 5];
        for (_, cells, _) in &rows {
            for (w, cell) in widths.iter_mut().zip(cells) {
                *w = (*w).max(cell.chars().count());
            }
        }
        for (k, cells, comment) in rows {
            let mut line = " ".repeat(indent);
            for (c, cell) in cells.iter().enumerate() {
                line.push_str(cell);
                if c + 1 < cells.len() {
                    let pad = widths[c] - cell.chars().count() + 4;
                    line.push_str(&" ".repeat(pad));
                }
            }
            if let Some(comment) = comment {
                line.push(' ');
                line.push_str(&comment);
            }
            lines[k] = line;
        }
        i = end;
    }
}

/// Puts the trailing comments of each run of consecutive lines in one
/// column, one space after the longest code of the run.
fn align_trailing_comments(lines: &mut [String], trailing: &[(usize, usize)]) {
    let mut start = 0;
    while start < trailing.len() {
        let mut end = start + 1;
        while end < trailing.len() && trailing[end].0 == trailing[end - 1].0 + 1 {
            end += 1;
        }
        let run = &trailing[start..end];
        let split = |line: &str, comment_len: usize| {
            let at = line.len() - comment_len;
            (line[..at].trim_end().to_string(), line[at..].to_string())
        };
        let width = run
            .iter()
            .map(|&(k, len)| split(&lines[k], len).0.chars().count())
            .max()
            .unwrap_or(0);
        for &(k, len) in run {
            let (code, comment) = split(&lines[k], len);
            let pad = width - code.chars().count() + 1;
            lines[k] = format!("{code}{}{comment}", " ".repeat(pad));
        }
        start = end;
    }
}
