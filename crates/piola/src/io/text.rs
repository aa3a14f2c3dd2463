//! Whitespace-separated text as a stream of tokens that remember their
//! line, shared by the text mesh formats, so every parse error can say
//! `file:line: expected ..., found ...`.

use std::io::{BufRead, Read};

use crate::error::PiolaError;

/// A file's bytes as a stream: the reader and the number of bytes it holds.
pub(crate) struct Source<'a> {
    reader: Box<dyn BufRead + 'a>,
    len: u64,
}

impl<'a> Source<'a> {
    pub(crate) fn new(reader: impl BufRead + 'a, len: u64) -> Self {
        Self {
            reader: Box::new(reader),
            len,
        }
    }

    pub(crate) fn bytes(bytes: &'a [u8]) -> Self {
        Self::new(bytes, bytes.len() as u64)
    }

    /// The reader and the number of bytes it holds, for formats read in
    /// binary records or scanned byte by byte.
    pub(crate) fn into_parts(self) -> (Box<dyn BufRead + 'a>, u64) {
        (self.reader, self.len)
    }
}

/// The tokens of a text file, read one line at a time: memory holds one
/// line, and an error is found as soon as its line is read.
pub(crate) struct Text<'a> {
    file: &'a str,
    source: Source<'a>,
    comment: Option<char>,
    raw: Vec<u8>,
    /// The line whose tokens are being read, and their byte ranges in it.
    line: String,
    spans: Vec<(usize, usize)>,
    /// The next token's index in `spans`.
    column: usize,
    /// The 1-based number of `line` (of the last non-empty line at the end).
    number: usize,
    /// Lines read so far.
    lines_read: usize,
    /// Bytes of the source not yet read: every token not yet read takes at
    /// least two of them (itself and a separator), which bounds any count a
    /// file can honestly declare before anything is allocated for it.
    unread: u64,
    /// A read or UTF-8 failure, reported by the next token read.
    failure: Option<PiolaError>,
    end: bool,
}

/// A parse failure at `file:line`.
pub(crate) fn error_at(file: &str, line: usize, message: impl std::fmt::Display) -> PiolaError {
    PiolaError::InvalidInput(format!("{file}:{line}: {message}"))
}

impl<'a> Text<'a> {
    /// Tokens of `source`; text after `comment` on a line is ignored.
    pub(crate) fn new(source: Source<'a>, file: &'a str, comment: Option<char>) -> Self {
        Self {
            file,
            unread: source.len,
            source,
            comment,
            raw: Vec::new(),
            line: String::new(),
            spans: Vec::new(),
            column: 0,
            number: 1,
            lines_read: 0,
            failure: None,
            end: false,
        }
    }

    pub(crate) fn file(&self) -> &'a str {
        self.file
    }

    /// Reads the next line, whole, into `line` (false at the end of the file).
    fn read_line(&mut self) -> Result<bool, PiolaError> {
        self.raw.clear();
        let n = self
            .source
            .reader
            .read_until(b'\n', &mut self.raw)
            .map_err(|e| PiolaError::InvalidInput(format!("{}: cannot read: {e}", self.file)))?;
        if n == 0 {
            return Ok(false);
        }
        self.unread = self.unread.saturating_sub(n as u64);
        self.lines_read += 1;
        let text = std::str::from_utf8(&self.raw).map_err(|_| {
            error_at(
                self.file,
                self.lines_read,
                "not a text file (invalid UTF-8)",
            )
        })?;
        let text = text.strip_suffix('\n').unwrap_or(text);
        self.line.clear();
        self.line.push_str(text.strip_suffix('\r').unwrap_or(text));
        Ok(true)
    }

    /// Bytes of the source not yet read.
    pub(crate) fn unread(&self) -> u64 {
        self.unread
    }

    /// Bytes of the source read so far.
    pub(crate) fn offset(&self) -> u64 {
        self.source.len.saturating_sub(self.unread)
    }

    /// A parse failure at byte `offset` of the file (binary data).
    pub(crate) fn error_at_byte(&self, offset: u64, message: impl std::fmt::Display) -> PiolaError {
        PiolaError::InvalidInput(format!("{}: byte {offset}: {message}", self.file))
    }

    /// Fills `buf` with the bytes that follow the last line read (binary
    /// data between text lines); only once that line's tokens are read.
    pub(crate) fn read_exact(&mut self, buf: &mut [u8], what: &str) -> Result<(), PiolaError> {
        if let Some(e) = self.failure.take() {
            return Err(e);
        }
        if let Some(&(a, b)) = self.spans.get(self.column) {
            return Err(self.error(
                self.number,
                format!(
                    "expected the end of the line before {what}, found '{}'",
                    clip(&self.line[a..b])
                ),
            ));
        }
        let at = self.offset();
        self.source
            .reader
            .read_exact(buf)
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::UnexpectedEof => {
                    self.error_at_byte(at, format!("unexpected end of file, expected {what}"))
                }
                _ => PiolaError::InvalidInput(format!("{}: cannot read: {e}", self.file)),
            })?;
        self.unread = self.unread.saturating_sub(buf.len() as u64);
        // Line numbers stay those of the file's physical lines.
        self.lines_read += buf.iter().filter(|&&b| b == b'\n').count();
        Ok(())
    }

    /// Skips the rest of the current line and whole lines after it, unread
    /// as text (they may hold binary data), up to and including the line
    /// `end`.
    pub(crate) fn skip_to_line(&mut self, end: &str) -> Result<(), PiolaError> {
        self.column = self.spans.len();
        loop {
            self.raw.clear();
            let n = self
                .source
                .reader
                .read_until(b'\n', &mut self.raw)
                .map_err(|e| {
                    PiolaError::InvalidInput(format!("{}: cannot read: {e}", self.file))
                })?;
            if n == 0 {
                return Err(self.error(
                    self.lines_read,
                    format!("unexpected end of file, expected '{end}'"),
                ));
            }
            self.unread = self.unread.saturating_sub(n as u64);
            self.lines_read += 1;
            if self.raw.trim_ascii() == end.as_bytes() {
                self.number = self.lines_read;
                return Ok(());
            }
        }
    }

    /// Makes `line` hold the next token, unless the file has ended.
    fn fill(&mut self) {
        while self.column == self.spans.len() && !self.end && self.failure.is_none() {
            match self.read_line() {
                Ok(true) => {
                    let content = match self.comment {
                        Some(c) => self.line.split(c).next().unwrap_or(""),
                        None => &self.line,
                    };
                    let base = self.line.as_ptr() as usize;
                    self.spans.clear();
                    self.spans.extend(content.split_whitespace().map(|t| {
                        let start = t.as_ptr() as usize - base;
                        (start, start + t.len())
                    }));
                    self.column = 0;
                    if !self.spans.is_empty() {
                        self.number = self.lines_read;
                    }
                }
                Ok(false) => self.end = true,
                Err(e) => self.failure = Some(e),
            }
        }
    }

    /// The next physical line as it is, blank or not (fixed header lines,
    /// line-based formats), with its number; `None` at the end of the
    /// file. Only before any token of the file is read.
    pub(crate) fn raw_line(&mut self) -> Result<Option<(&str, usize)>, PiolaError> {
        debug_assert!(self.spans.is_empty(), "a raw line after tokens");
        Ok(self
            .read_line()?
            .then_some((self.line.as_str(), self.lines_read)))
    }

    /// The line of the next token (the last line at the end of the file).
    pub(crate) fn line_number(&mut self) -> usize {
        self.fill();
        if self.failure.is_some() {
            self.lines_read
        } else {
            self.number
        }
    }

    pub(crate) fn error(&self, line: usize, message: impl std::fmt::Display) -> PiolaError {
        error_at(self.file, line, message)
    }

    pub(crate) fn at_end(&mut self) -> bool {
        self.fill();
        self.end && self.failure.is_none()
    }

    pub(crate) fn peek(&mut self) -> Option<&str> {
        self.fill();
        let &(a, b) = self.spans.get(self.column)?;
        Some(&self.line[a..b])
    }

    /// The next token and its line.
    pub(crate) fn next(&mut self, what: &str) -> Result<(&str, usize), PiolaError> {
        self.fill();
        if let Some(e) = self.failure.take() {
            return Err(e);
        }
        let Some(&(a, b)) = self.spans.get(self.column) else {
            return Err(self.error(
                self.number,
                format!("unexpected end of file, expected {what}"),
            ));
        };
        self.column += 1;
        Ok((&self.line[a..b], self.number))
    }

    /// The rest of the line of the last token read, from its next token on,
    /// as written (spaces within kept; quoted names); an error if the line
    /// has no more tokens.
    pub(crate) fn rest_of_line(&mut self, what: &str) -> Result<(&str, usize), PiolaError> {
        let Some(&(a, _)) = self.spans.get(self.column) else {
            return Err(self.error(self.number, format!("expected {what} on this line")));
        };
        let end = self.spans.last().map_or(a, |s| s.1);
        self.column = self.spans.len();
        Ok((&self.line[a..end], self.number))
    }

    /// Skips the rest of the current line (the whole next line at a line start).
    pub(crate) fn skip_line(&mut self, what: &str) -> Result<(), PiolaError> {
        self.next(what)?;
        self.column = self.spans.len();
        Ok(())
    }

    pub(crate) fn keyword(&mut self, keyword: &str) -> Result<usize, PiolaError> {
        let file = self.file;
        let (t, line) = self.next(&format!("'{keyword}'"))?;
        if t != keyword {
            return Err(error_at(
                file,
                line,
                format!("expected '{keyword}', found '{}'", clip(t)),
            ));
        }
        Ok(line)
    }

    pub(crate) fn usize(&mut self, what: &str) -> Result<usize, PiolaError> {
        let file = self.file;
        let (t, line) = self.next(what)?;
        parse_usize(t).ok_or_else(|| {
            error_at(
                file,
                line,
                format!("expected {what} (an integer >= 0), found '{}'", clip(t)),
            )
        })
    }

    pub(crate) fn i64(&mut self, what: &str) -> Result<i64, PiolaError> {
        let file = self.file;
        let (t, line) = self.next(what)?;
        t.parse::<i64>().map_err(|_| {
            error_at(
                file,
                line,
                format!("expected {what} (an integer), found '{}'", clip(t)),
            )
        })
    }

    pub(crate) fn f64(&mut self, what: &str) -> Result<f64, PiolaError> {
        let file = self.file;
        let (t, line) = self.next(what)?;
        parse_finite(t).ok_or_else(|| {
            error_at(
                file,
                line,
                format!("expected {what} (a finite number), found '{}'", clip(t)),
            )
        })
    }

    /// A count of items that each take at least `tokens_each` more tokens:
    /// a count the rest of the file cannot hold is an error here, before
    /// anything is allocated for it.
    pub(crate) fn count(&mut self, what: &str, tokens_each: usize) -> Result<usize, PiolaError> {
        let line = self.line_number();
        let n = self.usize(what)?;
        let on_line = (self.spans.len() - self.column) as u64;
        let remaining = on_line.saturating_add(self.unread.div_ceil(2));
        if (n as u64).saturating_mul(tokens_each as u64) > remaining {
            return Err(self.error(
                line,
                format!("{what} {n} is more than the rest of the file holds (truncated file?)"),
            ));
        }
        Ok(n)
    }
}

pub(crate) fn parse_usize(t: &str) -> Option<usize> {
    t.parse().ok()
}

pub(crate) fn parse_finite(t: &str) -> Option<f64> {
    t.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// A token as quoted in a message: at most 32 characters, one line.
pub(crate) fn clip(t: &str) -> String {
    let mut s: String = t.chars().take(32).filter(|c| !c.is_control()).collect();
    if t.chars().count() > 32 {
        s.push_str("...");
    }
    s
}

/// Streams for tests of the readers: a gigabyte that only begins with
/// text, read through a counter of the bytes taken from it.
#[cfg(test)]
pub(crate) mod stream {
    use std::cell::Cell;
    use std::io::{BufReader, Read};
    use std::rc::Rc;

    use super::Source;

    /// A reader that counts the bytes taken from it.
    pub(crate) struct Counted<R> {
        inner: R,
        taken: Rc<Cell<u64>>,
    }

    impl<R: Read> Read for Counted<R> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.inner.read(buf)?;
            self.taken.set(self.taken.get() + n as u64);
            Ok(n)
        }
    }

    /// `head`, then `fill` up to 1 GiB, and the count of bytes read from it.
    pub(crate) fn gigabyte(
        head: &'static [u8],
        fill: u8,
    ) -> (BufReader<impl Read>, u64, Rc<Cell<u64>>) {
        let taken = Rc::new(Cell::new(0));
        let len = 1u64 << 30;
        let body = std::io::repeat(fill).take(len - head.len() as u64);
        let reader = Counted {
            inner: head.chain(body),
            taken: taken.clone(),
        };
        (BufReader::new(reader), len, taken)
    }

    /// [`gigabyte`] as a mesh file's source.
    pub(crate) fn gigabyte_source(
        head: &'static [u8],
        fill: u8,
    ) -> (Source<'static>, Rc<Cell<u64>>) {
        let (reader, len, taken) = gigabyte(head, fill);
        (Source::new(reader, len), taken)
    }

    /// What one error found near the start may cost: one `BufReader` fill
    /// (8 KiB) holds the first lines; the bound leaves room.
    pub(crate) const NEAR_THE_START: u64 = 64 * 1024;
}

#[cfg(test)]
mod tests {
    use super::stream::{gigabyte_source, NEAR_THE_START};
    use super::{Source, Text};
    use crate::io::gmsh::read_msh_from;

    #[test]
    fn tokens_keep_their_lines_across_blank_lines_comments_and_crlf() {
        let bytes = b"a b # c\r\n\n  # only a comment\nd\r\n\n";
        let mut t = Text::new(Source::bytes(bytes), "f", Some('#'));
        assert_eq!(t.next("a").unwrap(), ("a", 1));
        assert_eq!(t.line_number(), 1);
        assert_eq!(t.next("b").unwrap(), ("b", 1));
        assert_eq!(t.line_number(), 4);
        assert_eq!(t.peek(), Some("d"));
        assert_eq!(t.next("d").unwrap(), ("d", 4));
        assert!(t.at_end());
        assert_eq!(t.line_number(), 4);
        let e = t.next("e").unwrap_err().to_string();
        assert!(e.contains("f:4: unexpected end of file, expected e"), "{e}");
    }

    #[test]
    fn an_error_near_the_start_of_a_gigabyte_file_is_found_after_reading_its_start() {
        let (source, taken) = gigabyte_source(b"$MeshFormat\n9.9 0 8\n", b'7');
        let e = read_msh_from(source, "big.msh").unwrap_err().to_string();
        assert!(
            e.contains("big.msh:2: expected format version 4.1 or 2.2"),
            "{e}"
        );
        assert!(taken.get() <= NEAR_THE_START, "read {} bytes", taken.get());
    }

    #[test]
    fn a_count_the_rest_of_the_file_cannot_hold_is_refused_at_its_line() {
        // Five bytes follow the count: at most three more tokens.
        let mut t = Text::new(Source::bytes(b"4\n1 2 3"), "f", None);
        let e = t.count("number of points", 1).unwrap_err().to_string();
        assert!(
            e.contains("f:1: number of points 4 is more than the rest"),
            "{e}"
        );
        let mut t = Text::new(Source::bytes(b"3\n1 2 3"), "f", None);
        assert_eq!(t.count("number of points", 1).unwrap(), 3);
    }

    #[test]
    fn invalid_utf8_is_reported_at_its_line() {
        let mut t = Text::new(Source::bytes(b"1 2\n3 \xff\n"), "f", None);
        assert_eq!(t.usize("one").unwrap(), 1);
        assert_eq!(t.usize("two").unwrap(), 2);
        let e = t.usize("three").unwrap_err().to_string();
        assert!(e.contains("f:2: not a text file (invalid UTF-8)"), "{e}");
    }
}
