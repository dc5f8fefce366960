//! A small line tokenizer shared by the text readers (Skeletool formats, OBJ, PLY headers).
//!
//! Lines are split on `\n`; a trailing `\r` is stripped so CRLF files read like LF files, and
//! a UTF-8 byte-order mark is skipped. Line numbers are 1-based. Blank lines are skipped by
//! [`LineReader::next_line`] (every format here tolerates them). Number helpers return
//! [`InputError`]s of kind [`ErrorKind::Syntax`] (not a number), [`ErrorKind::NonFinite`]
//! (NaN, inf, or a value overflowing `f32`) or [`ErrorKind::Truncated`] (token missing), each
//! naming the file, the line and the field.

use ddc_core::error::Result;
use ddc_core::{ErrorKind, InputError};
use std::path::Path;

/// Reads `path` as UTF-8 text, at most [`ddc_core::input::MAX_TEXT_BYTES`]. A missing file
/// gives [`ErrorKind::MissingFile`], a device, FIFO or folder [`ErrorKind::Io`], a larger
/// file [`ErrorKind::TooLarge`] (before anything is read), invalid UTF-8
/// [`ErrorKind::Syntax`] at the line holding the first bad byte.
pub fn read_text(path: &Path) -> Result<String> {
    ddc_core::input::read_text_bounded(path, ddc_core::input::MAX_TEXT_BYTES)
}

/// True when `line` equals `expected` ignoring case and runs of whitespace (headers such as
/// `Skeletool Skeleton Definition V1.0` occur with varying case and spacing).
pub fn header_matches(line: &str, expected: &str) -> bool {
    let a = line.split_whitespace().map(str::to_ascii_lowercase);
    let b = expected.split_whitespace().map(str::to_ascii_lowercase);
    a.eq(b)
}

/// One non-blank line: its 1-based number, its text (without line terminator) and its
/// whitespace-separated tokens.
#[derive(Debug, Clone)]
pub struct Line<'a> {
    /// 1-based line number.
    pub number: usize,
    /// The line without `\n`/`\r`.
    pub text: &'a str,
    /// Whitespace-separated tokens.
    pub tokens: Vec<&'a str>,
    file: &'a Path,
}

impl<'a> Line<'a> {
    /// Builds a line of `file` (used by readers that split lines themselves).
    pub fn new(file: &'a Path, number: usize, text: &'a str) -> Self {
        Line {
            number,
            text,
            tokens: text.split_whitespace().collect(),
            file,
        }
    }

    /// Number of tokens.
    pub fn len(&self) -> usize {
        self.tokens.len()
    }

    /// True for a line without tokens.
    pub fn is_empty(&self) -> bool {
        self.tokens.is_empty()
    }

    /// An error of `kind` at this line.
    pub fn error(&self, kind: ErrorKind, field: &str, message: impl Into<String>) -> InputError {
        InputError::at_line(kind, self.file, self.number, field, message)
    }

    /// [`ErrorKind::CountMismatch`] unless the line has exactly `n` tokens.
    pub fn expect_len(&self, n: usize, field: &str) -> Result<()> {
        self.expect_len_in(&[n], field)
    }

    /// [`ErrorKind::CountMismatch`] unless the token count is one of `allowed`.
    pub fn expect_len_in(&self, allowed: &[usize], field: &str) -> Result<()> {
        if allowed.contains(&self.len()) {
            return Ok(());
        }
        Err(self.error(
            ErrorKind::CountMismatch,
            field,
            format!("expected {allowed:?} tokens, found {}", self.len()),
        ))
    }

    /// [`ErrorKind::BadHeader`] unless token `i` is `keyword`.
    pub fn expect_keyword(&self, i: usize, keyword: &str, field: &str) -> Result<()> {
        match self.tokens.get(i) {
            Some(t) if *t == keyword => Ok(()),
            other => Err(self.error(
                ErrorKind::BadHeader,
                field,
                format!(
                    "expected `{keyword}`, found `{}`",
                    other.copied().unwrap_or("")
                ),
            )),
        }
    }

    /// Token `i`, or [`ErrorKind::Truncated`] when the line is shorter.
    pub fn token(&self, i: usize, field: &str) -> Result<&'a str> {
        self.tokens.get(i).copied().ok_or_else(|| {
            self.error(
                ErrorKind::Truncated,
                field,
                format!("line ends before token {}", i + 1),
            )
        })
    }

    /// Token `i` as a finite `f32`.
    pub fn f32(&self, i: usize, field: &str) -> Result<f32> {
        parse_f32(self.file, self.number, field, self.token(i, field)?)
    }

    /// Token `i` as a finite `f64`.
    pub fn f64(&self, i: usize, field: &str) -> Result<f64> {
        parse_f64(self.file, self.number, field, self.token(i, field)?)
    }

    /// Token `i` (millimetres) as metres in `f32`, converted in `f64` so that writing back
    /// with [`m_to_mm`] reproduces the file value.
    pub fn mm(&self, i: usize, field: &str) -> Result<f32> {
        let v = (self.f64(i, field)? * 0.001) as f32;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.error(ErrorKind::NonFinite, field, "value overflows f32"))
        }
    }

    /// Token `i` as a non-negative integer.
    pub fn usize(&self, i: usize, field: &str) -> Result<usize> {
        parse_usize(self.file, self.number, field, self.token(i, field)?)
    }

    /// Token `i` as a signed integer.
    pub fn i64(&self, i: usize, field: &str) -> Result<i64> {
        parse_i64(self.file, self.number, field, self.token(i, field)?)
    }
}

/// Metres (internal) → millimetres (file), the inverse of [`Line::mm`].
pub fn m_to_mm(v: f32) -> f32 {
    (f64::from(v) * 1000.0) as f32
}

/// Iterates the non-blank lines of a text, tracking line numbers for errors.
#[derive(Debug, Clone)]
pub struct LineReader<'a> {
    file: &'a Path,
    lines: std::iter::Enumerate<std::str::Split<'a, char>>,
    peeked: Option<Line<'a>>,
    last: usize,
}

impl<'a> LineReader<'a> {
    /// Reads `text`, the content of `file` (named in errors).
    pub fn new(file: &'a Path, text: &'a str) -> Self {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        LineReader {
            file,
            lines: text.split('\n').enumerate(),
            peeked: None,
            last: 0,
        }
    }

    /// The file named in errors.
    pub fn file(&self) -> &'a Path {
        self.file
    }

    /// The next non-blank line, or `None` at the end of the text.
    pub fn next_line(&mut self) -> Option<Line<'a>> {
        if let Some(l) = self.peeked.take() {
            self.last = l.number;
            return Some(l);
        }
        for (i, raw) in self.lines.by_ref() {
            let text = raw.strip_suffix('\r').unwrap_or(raw);
            let line = Line::new(self.file, i + 1, text);
            if !line.is_empty() {
                self.last = line.number;
                return Some(line);
            }
        }
        None
    }

    /// The next non-blank line without consuming it.
    pub fn peek_line(&mut self) -> Option<&Line<'a>> {
        if self.peeked.is_none() {
            let last = self.last;
            self.peeked = self.next_line();
            self.last = last;
        }
        self.peeked.as_ref()
    }

    /// The next non-blank line, or [`ErrorKind::Truncated`] (at the line after the last
    /// non-blank one) naming `field`, the thing that was expected.
    pub fn expect_line(&mut self, field: &str) -> Result<Line<'a>> {
        match self.next_line() {
            Some(l) => Ok(l),
            None => Err(self.eof_error(field, format!("file ends where `{field}` is expected"))),
        }
    }

    /// Number of the last non-blank line consumed (0 before the first).
    pub fn line_number(&self) -> usize {
        self.last
    }

    /// A [`ErrorKind::Truncated`] error one line past the last non-blank line read.
    pub fn eof_error(&self, field: &str, message: impl Into<String>) -> InputError {
        InputError::at_line(
            ErrorKind::Truncated,
            self.file,
            self.last + 1,
            field,
            message,
        )
    }

    /// Reads the first line and checks it against `expected` ([`header_matches`]):
    /// [`ErrorKind::Truncated`] for an empty file, [`ErrorKind::BadHeader`] otherwise.
    pub fn expect_header(&mut self, expected: &str) -> Result<Line<'a>> {
        let line = self.expect_line("header")?;
        if header_matches(line.text, expected) {
            Ok(line)
        } else {
            Err(line.error(
                ErrorKind::BadHeader,
                "header",
                format!("expected `{expected}`, found `{}`", line.text.trim()),
            ))
        }
    }
}

/// Parses a finite `f32`; [`ErrorKind::Syntax`] or [`ErrorKind::NonFinite`].
pub fn parse_f32(file: &Path, line: usize, field: &str, tok: &str) -> Result<f32> {
    let v = parse_f64(file, line, field, tok)? as f32;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(InputError::at_line(
            ErrorKind::NonFinite,
            file,
            line,
            field,
            format!("`{tok}` overflows f32"),
        ))
    }
}

/// Parses a finite `f64`; [`ErrorKind::Syntax`] or [`ErrorKind::NonFinite`].
pub fn parse_f64(file: &Path, line: usize, field: &str, tok: &str) -> Result<f64> {
    let err = |kind, msg: String| InputError::at_line(kind, file, line, field, msg);
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(err(ErrorKind::NonFinite, format!("`{tok}` is not finite"))),
        Err(_) => Err(err(ErrorKind::Syntax, format!("`{tok}` is not a number"))),
    }
}

/// Parses a non-negative integer; [`ErrorKind::Syntax`] otherwise.
pub fn parse_usize(file: &Path, line: usize, field: &str, tok: &str) -> Result<usize> {
    tok.parse::<usize>().map_err(|_| {
        let msg = format!("`{tok}` is not a non-negative integer");
        InputError::at_line(ErrorKind::Syntax, file, line, field, msg)
    })
}

/// Parses a signed integer; [`ErrorKind::Syntax`] otherwise.
pub fn parse_i64(file: &Path, line: usize, field: &str, tok: &str) -> Result<i64> {
    tok.parse::<i64>().map_err(|_| {
        let msg = format!("`{tok}` is not an integer");
        InputError::at_line(ErrorKind::Syntax, file, line, field, msg)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crlf_blank_lines_and_numbers() {
        let p = Path::new("t.txt");
        let mut r = LineReader::new(p, "\u{feff}a 1\r\n\r\n  \nb nan 2e99\r\n");
        let a = r.expect_line("a").unwrap();
        assert_eq!(
            (a.number, a.text, a.tokens.clone()),
            (1, "a 1", vec!["a", "1"])
        );
        assert_eq!(a.usize(1, "n").unwrap(), 1);
        let b = r.expect_line("b").unwrap();
        assert_eq!(b.number, 4);
        assert_eq!(b.f32(1, "x").unwrap_err().kind, ErrorKind::NonFinite);
        assert_eq!(b.f32(2, "x").unwrap_err().kind, ErrorKind::NonFinite);
        assert_eq!(b.f32(0, "x").unwrap_err().kind, ErrorKind::Syntax);
        let t = b.f32(3, "x").unwrap_err();
        assert_eq!((t.kind, t.field.as_str()), (ErrorKind::Truncated, "x"));
        let e = r.expect_line("c").unwrap_err();
        assert_eq!(
            (e.kind, e.location.clone()),
            (ErrorKind::Truncated, ddc_core::Location::Line(5))
        );
    }

    #[test]
    fn peek_does_not_consume() {
        let p = Path::new("t.txt");
        let mut r = LineReader::new(p, "x\ny\n");
        assert_eq!(r.peek_line().map(|l| l.number), Some(1));
        assert_eq!(r.line_number(), 0);
        assert_eq!(r.next_line().map(|l| l.text), Some("x"));
        assert_eq!(r.next_line().map(|l| l.text), Some("y"));
        assert!(r.next_line().is_none());
    }

    #[test]
    fn mm_round_trip_is_exact_for_typical_values() {
        for v in [0.0f32, 1.0, -12.3, 153.2771, 1000.0, 0.001, 4868.044] {
            let m = (f64::from(v) * 0.001) as f32;
            assert_eq!(m_to_mm(m), v, "value {v}");
        }
    }
}
