//! XML as a stream of tags and whitespace-separated tokens of text, each
//! with its line, read byte by byte from a buffered reader: memory holds
//! one tag or one token, and an error is found when its bytes are read.
//! Enough XML for VTK files: comments, processing instructions and
//! declarations are skipped, entities are not expanded. (An XML crate
//! such as quick-xml hands over each text node whole, and a data array of
//! a large mesh is one text node of many megabytes.)

use std::io::{BufRead, Read};

use super::text::{clip, error_at};
use crate::error::{PiolaError, Result};

/// Longest tag read, in bytes: a start tag of a VTK file is a few hundred.
const MAX_TAG: usize = 1 << 16;
/// Longest token kept: longer ones end with "..." and parse as nothing.
const MAX_TOKEN: usize = 256;

/// A start, end or empty-element tag.
pub(crate) struct Tag {
    pub name: String,
    pub attributes: Vec<(String, String)>,
    pub line: usize,
    /// `</name>`.
    pub closing: bool,
}

impl Tag {
    pub(crate) fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// What [`Scanner::next`] found: a tag, or a token of text (in
/// [`Scanner::token`]) on its line.
pub(crate) enum Item {
    Tag(Tag),
    Token(usize),
}

pub(crate) struct Scanner<'a> {
    reader: Box<dyn BufRead + 'a>,
    file: &'a str,
    /// The 1-based line of the next byte.
    line: usize,
    token: String,
    bytes: Vec<u8>,
}

impl<'a> Scanner<'a> {
    pub(crate) fn new(reader: Box<dyn BufRead + 'a>, file: &'a str) -> Self {
        Self {
            reader,
            file,
            line: 1,
            token: String::new(),
            bytes: Vec::new(),
        }
    }

    /// The last token returned.
    pub(crate) fn token(&self) -> &str {
        &self.token
    }

    /// The line the scanner has reached.
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    fn error(&self, line: usize, message: impl std::fmt::Display) -> PiolaError {
        error_at(self.file, line, message)
    }

    fn peek(&mut self) -> Result<Option<u8>> {
        let buf = self
            .reader
            .fill_buf()
            .map_err(|e| PiolaError::InvalidInput(format!("{}: cannot read: {e}", self.file)))?;
        Ok(buf.first().copied())
    }

    fn take(&mut self) -> Result<Option<u8>> {
        let b = self.peek()?;
        if let Some(b) = b {
            self.reader.consume(1);
            if b == b'\n' {
                self.line += 1;
            }
        }
        Ok(b)
    }

    /// The next tag or token; `None` at the end of the file.
    pub(crate) fn next(&mut self) -> Result<Option<Item>> {
        loop {
            let Some(b) = self.peek()? else {
                return Ok(None);
            };
            if b == b'<' {
                let line = self.line;
                self.take()?;
                if let Some(tag) = self.markup(line)? {
                    return Ok(Some(Item::Tag(tag)));
                }
            } else if b.is_ascii_whitespace() {
                self.take()?;
            } else {
                let line = self.line;
                self.bytes.clear();
                let mut long = false;
                while let Some(b) = self.peek()? {
                    if b == b'<' || b.is_ascii_whitespace() {
                        break;
                    }
                    self.take()?;
                    match self.bytes.len() < MAX_TOKEN {
                        true => self.bytes.push(b),
                        false => long = true,
                    }
                }
                let text = std::str::from_utf8(&self.bytes)
                    .map_err(|_| self.error(line, "not a text file (invalid UTF-8)"))?;
                self.token.clear();
                self.token.push_str(text);
                if long {
                    self.token.push_str("...");
                }
                return Ok(Some(Item::Token(line)));
            }
        }
    }

    /// The text up to the next tag, whitespace left out, whole (a base64
    /// data array).
    pub(crate) fn text_block(&mut self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        loop {
            let buf = self.reader.fill_buf().map_err(|e| {
                PiolaError::InvalidInput(format!("{}: cannot read: {e}", self.file))
            })?;
            if buf.is_empty() {
                return Ok(out);
            }
            let end = buf.iter().position(|&b| b == b'<');
            let text = &buf[..end.unwrap_or(buf.len())];
            self.line += text.iter().filter(|&&b| b == b'\n').count();
            out.extend(text.iter().filter(|b| !b.is_ascii_whitespace()));
            let n = text.len();
            self.reader.consume(n);
            if end.is_some() {
                return Ok(out);
            }
        }
    }

    /// Every byte not yet read (appended binary data, which ends the file).
    pub(crate) fn rest(&mut self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        self.reader
            .read_to_end(&mut out)
            .map_err(|e| PiolaError::InvalidInput(format!("{}: cannot read: {e}", self.file)))?;
        Ok(out)
    }

    /// The markup after a '<' on `line`: a tag, or `None` for a comment,
    /// processing instruction or declaration, skipped.
    fn markup(&mut self, line: usize) -> Result<Option<Tag>> {
        let unterminated =
            |s: &Self, end: &str| s.error(line, format!("unterminated markup, expected '{end}'"));
        let first = self.take()?.ok_or_else(|| unterminated(self, ">"))?;
        if first == b'!' || first == b'?' {
            self.skip_markup(first, line)?;
            return Ok(None);
        }
        self.bytes.clear();
        self.bytes.push(first);
        while self.bytes.last() != Some(&b'>') {
            let b = self.take()?.ok_or_else(|| unterminated(self, ">"))?;
            if self.bytes.len() >= MAX_TAG {
                return Err(self.error(
                    line,
                    format!("a tag longer than {MAX_TAG} bytes (not a VTK file?)"),
                ));
            }
            self.bytes.push(b);
        }
        let inner = std::str::from_utf8(&self.bytes[..self.bytes.len() - 1])
            .map_err(|_| self.error(line, "not a text file (invalid UTF-8)"))?;
        parse_tag(inner, line, self.file).map(Some)
    }

    /// Skips `<?..?>`, `<!--..-->` or `<!..>` after its `first` byte,
    /// keeping only the last three bytes read.
    fn skip_markup(&mut self, first: u8, line: usize) -> Result<()> {
        let mut window = vec![first];
        // The shortest markup of each kind, counted from `first`: `?>`, `!-->` ... `!---->`.
        let (end, shortest): (&[u8], usize) = match first {
            b'?' => (b"?>", 2),
            _ => {
                let mut dashes = 0;
                while dashes < 2 && self.peek()? == Some(b'-') {
                    self.take()?;
                    window.push(b'-');
                    dashes += 1;
                }
                if dashes == 2 {
                    (b"-->", 6)
                } else {
                    (b">", 2)
                }
            }
        };
        let mut count = window.len();
        while !(count >= shortest && window.ends_with(end)) {
            let Some(b) = self.take()? else {
                let end = String::from_utf8_lossy(end).into_owned();
                return Err(self.error(line, format!("unterminated markup, expected '{end}'")));
            };
            window.push(b);
            if window.len() > 3 {
                window.remove(0);
            }
            count += 1;
        }
        Ok(())
    }
}

/// A tag from the text between `<` and `>`.
fn parse_tag(inner: &str, line: usize, file: &str) -> Result<Tag> {
    let inner = inner.trim_end_matches('/');
    let closing = inner.starts_with('/');
    let inner = inner.trim_start_matches('/');
    let name_end = inner
        .find(|c: char| c.is_whitespace())
        .unwrap_or(inner.len());
    let name = &inner[..name_end];
    if name.is_empty() {
        return Err(error_at(file, line, "expected a tag name after '<'"));
    }
    let mut attributes = Vec::new();
    let mut a = inner[name_end..].trim_start();
    while !a.is_empty() {
        let bad = || {
            error_at(
                file,
                line,
                format!(
                    "malformed attribute in <{}>: expected name=\"value\"",
                    clip(name)
                ),
            )
        };
        let eq = a.find('=').ok_or_else(bad)?;
        let key = a[..eq].trim();
        let after = a[eq + 1..].trim_start();
        let quote = after
            .chars()
            .next()
            .filter(|c| *c == '"' || *c == '\'')
            .ok_or_else(bad)?;
        let close = after[1..].find(quote).ok_or_else(bad)? + 1;
        attributes.push((key.to_string(), after[1..close].to_string()));
        a = after[close + 1..].trim_start();
    }
    Ok(Tag {
        name: name.to_string(),
        attributes,
        line,
        closing,
    })
}

#[cfg(test)]
mod tests {
    use super::{Item, Scanner};

    fn items(text: &str) -> Vec<String> {
        let mut s = Scanner::new(Box::new(text.as_bytes()), "f.xml");
        let mut out = Vec::new();
        while let Some(item) = s.next().unwrap() {
            out.push(match item {
                Item::Tag(t) => format!(
                    "{}{}{:?}@{}",
                    if t.closing { "/" } else { "" },
                    t.name,
                    t.attributes,
                    t.line
                ),
                Item::Token(line) => format!("{}@{line}", s.token()),
            });
        }
        out
    }

    #[test]
    fn tags_and_tokens_keep_their_lines_and_markup_is_skipped() {
        let text = "<?xml version=\"1.0\"?>\n<!-- a > b -- c -->\n<!DOCTYPE x>\n\
                    <A k='v' m=\"1 2\">\n 1.5 -2\n\n3<B/></A>";
        assert_eq!(
            items(text),
            [
                "A[(\"k\", \"v\"), (\"m\", \"1 2\")]@4",
                "1.5@5",
                "-2@5",
                "3@7",
                "B[]@7",
                "/A[]@7",
            ]
        );
        assert_eq!(items("<!---->x"), ["x@1"]);
    }

    #[test]
    fn malformed_markup_is_an_error_at_its_line() {
        for (text, expected) in [
            ("\n<A", "f.xml:2: unterminated markup, expected '>'"),
            (
                "<!-- never closed ->",
                "f.xml:1: unterminated markup, expected '-->'",
            ),
            ("\n\n< >", "f.xml:3: expected a tag name after '<'"),
            ("<A k=v>", "f.xml:1: malformed attribute in <A>"),
        ] {
            let mut s = Scanner::new(Box::new(text.as_bytes()), "f.xml");
            let e = loop {
                match s.next() {
                    Ok(Some(_)) => continue,
                    Ok(None) => panic!("{text}: no error"),
                    Err(e) => break e.to_string(),
                }
            };
            assert!(e.starts_with(expected), "{text}: {e}");
        }
    }

    #[test]
    fn an_overlong_token_is_cut_and_marked() {
        let long = "7".repeat(1000);
        let out = items(&long);
        assert_eq!(out.len(), 1);
        assert!(
            out[0].ends_with("7...@1") && out[0].len() == 256 + 5,
            "{}",
            out[0].len()
        );
    }
}
