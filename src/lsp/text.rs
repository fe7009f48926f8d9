//! Editor tooling, language server: byte offsets <-> LSP positions (UTF-16 columns) and file paths <-> URIs.

use lsp_types::{Position, Range, Uri};
use std::str::FromStr;

/// The LSP position of a byte offset: zero-based line and UTF-16 column, as
/// the protocol requires. Offsets past the end or inside a character are
/// moved back to the character boundary before them.
pub fn position(text: &str, offset: usize) -> Position {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count();
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column: usize = before[line_start..].chars().map(char::len_utf16).sum();
    Position {
        line: line as u32,
        character: column as u32,
    }
}

pub fn range(text: &str, start: usize, end: usize) -> Range {
    Range {
        start: position(text, start),
        end: position(text, end.max(start)),
    }
}

/// The byte offset of an LSP position. A column past the end of its line
/// gives the end of the line; a line past the end gives the end of the text.
pub fn offset(text: &str, position: Position) -> usize {
    let mut line_start = 0;
    for _ in 0..position.line {
        match text[line_start..].find('\n') {
            Some(i) => line_start += i + 1,
            None => return text.len(),
        }
    }
    let line_end = text[line_start..]
        .find('\n')
        .map_or(text.len(), |i| line_start + i);
    let mut units = 0u32;
    for (i, c) in text[line_start..line_end].char_indices() {
        if units >= position.character {
            return line_start + i;
        }
        units += c.len_utf16() as u32;
    }
    line_end
}

/// The range covering the whole text.
pub fn whole(text: &str) -> Range {
    range(text, 0, text.len())
}

/// The file path of a `file:` URI (percent-decoded), or None for another scheme.
pub fn uri_to_path(uri: &Uri) -> Option<String> {
    let rest = uri.as_str().strip_prefix("file://")?;
    // `file:///C:/x` on Windows; `file:///x` elsewhere. A host part is kept.
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && let Some(hex) = rest.get(i + 1..i + 3)
            && let Ok(v) = u8::from_str_radix(hex, 16)
        {
            out.push(v);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8(out).ok()
}

/// The `file:` URI of a path (absolute or not), percent-encoding what URIs do not allow.
pub fn path_to_uri(path: &str) -> Option<Uri> {
    let absolute = std::path::absolute(path).ok()?;
    let mut encoded = String::from("file://");
    let text = absolute.to_string_lossy().replace('\\', "/");
    if !text.starts_with('/') {
        encoded.push('/');
    }
    for b in text.bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~:".contains(&b) {
            encoded.push(b as char);
        } else {
            encoded.push_str(&format!("%{b:02X}"));
        }
    }
    Uri::from_str(&encoded).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utf16_columns_count_surrogate_pairs_and_accents() {
        // 'é' is 2 bytes and 1 UTF-16 unit; '𝔸' is 4 bytes and 2 units.
        let text = "ab\n# é𝔸 x\nlast";
        let x = text.find('x').unwrap();
        assert_eq!(position(text, x), Position::new(1, 6));
        assert_eq!(offset(text, Position::new(1, 6)), x);
        assert_eq!(position(text, text.len()), Position::new(2, 4));
        // Inside the surrogate pair: the character after it.
        assert_eq!(
            offset(text, Position::new(1, 4)),
            text.find('𝔸').unwrap() + 4
        );
        assert_eq!(offset(text, Position::new(9, 0)), text.len());
        assert_eq!(offset(text, Position::new(0, 99)), 2);
    }

    #[test]
    fn positions_and_offsets_agree_on_every_boundary() {
        let text = "é\r\n𝔸b\n\nc";
        for (i, _) in text.char_indices() {
            assert_eq!(offset(text, position(text, i)), i, "offset {i}");
        }
    }

    #[test]
    fn uris_round_trip_with_spaces() {
        let uri = path_to_uri("/tmp/a b/c é.cell").unwrap();
        assert_eq!(uri.as_str(), "file:///tmp/a%20b/c%20%C3%A9.cell");
        assert_eq!(uri_to_path(&uri).as_deref(), Some("/tmp/a b/c é.cell"));
        assert_eq!(uri_to_path(&Uri::from_str("untitled:x").unwrap()), None);
    }
}
