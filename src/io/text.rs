//! Text scan matrices: one row per line, values separated by commas and/or whitespace,
//! `#` comments, `nan`/`inf` allowed (voids in range scans are NaN), an optional UTF-8 byte
//! order mark at the start.
//!
//! The parser streams: it holds one number token and the values, never the whole text, and
//! stops at [`ReadLimits::max_samples`] values or [`ReadLimits::max_bytes`] bytes, so an
//! endless or binary input (a FIFO, `/dev/zero`) is refused without growing.

use super::limits::{strip_bom, Input, InputError, LimitKind, ReadLimits};
use super::npy::{Matrix, MatrixError};
use std::io::{BufRead, Read};
use std::path::Path;

/// Longest number token accepted, in bytes. The shortest round-trip form of any f64 has at
/// most 24 characters; a longer token is reported (shortened) as not a number, so a file
/// without separators cannot make the parser buffer it.
pub const MAX_TOKEN_BYTES: usize = 1024;

/// How many characters of a bad token an error shows.
const SHOWN_TOKEN_CHARS: usize = 40;

/// Reads a text matrix file with the default limits (see [`parse_text_matrix`] for the syntax).
pub fn read_text_matrix(path: &Path) -> Result<Matrix, MatrixError> {
    read_text_matrix_with(path, &ReadLimits::default())
}

/// Reads a text matrix file, streaming it through the limits.
pub fn read_text_matrix_with(path: &Path, limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    let input = Input::open(path, limits).map_err(|e| MatrixError::from_input(e, path))?;
    read_text_input(input, path, limits)
}

/// [`read_text_matrix_with`] on an opened input.
pub(crate) fn read_text_input(input: Input, path: &Path, limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    parse_text_reader(input.into_reader(), limits).map_err(|e| match e {
        MatrixError::Write(io) => MatrixError::from_input(io.into(), path),
        e => e.in_file(path, "read"),
    })
}

/// Checks UTF-8 (naming the line of the first bad byte), then parses.
pub fn parse_text_bytes(bytes: &[u8]) -> Result<Matrix, MatrixError> {
    parse_text_bytes_with(bytes, &ReadLimits::default())
}

/// [`parse_text_bytes`] with explicit limits.
pub fn parse_text_bytes_with(bytes: &[u8], limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    parse_text_reader(bytes, limits)
}

/// Parses a text matrix. Blank lines and lines starting with `#` are skipped, a trailing
/// `# comment` ends a data line, `\r\n` is accepted. Commas and whitespace both separate
/// values, but an empty field between commas (or a leading/trailing comma) is an error
/// because it usually means a missing value, which must not silently shift columns.
pub fn parse_text_matrix(text: &str) -> Result<Matrix, MatrixError> {
    parse_text_reader(text.as_bytes(), &ReadLimits::default())
}

/// Streams a text matrix from `r` (syntax of [`parse_text_matrix`]); bytes must be UTF-8
/// and contain no control characters other than whitespace. A limit hit comes back as
/// [`MatrixError::Limit`]; any other read failure as [`MatrixError::Write`] holding the
/// `io::Error` (the path-level reader names the file).
pub fn parse_text_reader<R: Read>(r: R, limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    let mut r = std::io::BufReader::with_capacity(64 * 1024, super::limits::Capped::new(r, limits.max_bytes));
    let mut p = Parser::new(limits);
    let mut first = true;
    loop {
        let chunk = r.fill_buf().map_err(|e| match InputError::from(e) {
            InputError::Limit(l) => MatrixError::Limit(l),
            InputError::Io(e) => MatrixError::Write(e),
        })?;
        if chunk.is_empty() {
            break;
        }
        let n = chunk.len();
        let body = if first { strip_bom(chunk) } else { chunk };
        first = false;
        p.feed(body)?;
        r.consume(n);
    }
    p.finish()
}

/// The streaming state: where we are, the current token and line, the values so far.
struct Parser<'a> {
    limits: &'a ReadLimits,
    data: Vec<f64>,
    rows: usize,
    cols: usize,
    first_line: usize,
    /// Current line (1-based) and byte in it (1-based, of the next byte).
    line: usize,
    col: usize,
    in_comment: bool,
    token: Vec<u8>,
    /// The token is longer than [`MAX_TOKEN_BYTES`] (only its start is kept).
    token_long: bool,
    /// Values on this line, values since the last comma, whether the line has a comma or any
    /// non-blank character before a comment.
    line_values: usize,
    piece_values: usize,
    line_comma: bool,
    line_used: bool,
    /// UTF-8 validation: continuation bytes still expected, their allowed range, and the
    /// column where the sequence started.
    utf8_need: u8,
    utf8_lo: u8,
    utf8_hi: u8,
    utf8_start: usize,
}

impl<'a> Parser<'a> {
    fn new(limits: &'a ReadLimits) -> Self {
        Parser {
            limits,
            data: Vec::new(),
            rows: 0,
            cols: 0,
            first_line: 0,
            line: 1,
            col: 1,
            in_comment: false,
            token: Vec::new(),
            token_long: false,
            line_values: 0,
            piece_values: 0,
            line_comma: false,
            line_used: false,
            utf8_need: 0,
            utf8_lo: 0x80,
            utf8_hi: 0xBF,
            utf8_start: 0,
        }
    }

    fn bad_utf8(&self, at: usize) -> MatrixError {
        MatrixError::InvalidUtf8 { line: self.line, byte: at }
    }

    /// Advances the UTF-8 check by one byte (the same acceptance as `std::str::from_utf8`).
    fn utf8(&mut self, b: u8) -> Result<(), MatrixError> {
        if self.utf8_need > 0 {
            if !(self.utf8_lo..=self.utf8_hi).contains(&b) {
                return Err(self.bad_utf8(self.utf8_start));
            }
            self.utf8_need -= 1;
            (self.utf8_lo, self.utf8_hi) = (0x80, 0xBF);
            return Ok(());
        }
        let (need, lo, hi) = match b {
            0x00..=0x7F => return Ok(()),
            0xC2..=0xDF => (1, 0x80, 0xBF),
            0xE0 => (2, 0xA0, 0xBF),
            0xE1..=0xEC | 0xEE..=0xEF => (2, 0x80, 0xBF),
            0xED => (2, 0x80, 0x9F),
            0xF0 => (3, 0x90, 0xBF),
            0xF1..=0xF3 => (3, 0x80, 0xBF),
            0xF4 => (3, 0x80, 0x8F),
            _ => return Err(self.bad_utf8(self.col)),
        };
        (self.utf8_need, self.utf8_lo, self.utf8_hi, self.utf8_start) = (need, lo, hi, self.col);
        Ok(())
    }

    fn feed(&mut self, chunk: &[u8]) -> Result<(), MatrixError> {
        for &b in chunk {
            self.utf8(b)?;
            if b == b'\n' {
                self.end_token()?;
                self.end_line()?;
                continue;
            }
            if b.is_ascii_control() && !b.is_ascii_whitespace() {
                return Err(MatrixError::Binary { line: self.line, byte: self.col, value: b });
            }
            if !self.in_comment {
                match b {
                    b'#' => {
                        self.end_token()?;
                        self.in_comment = true;
                    }
                    b',' => {
                        self.end_token()?;
                        self.line_used = true;
                        self.line_comma = true;
                        if self.piece_values == 0 {
                            return Err(MatrixError::EmptyField { line: self.line, field: self.line_values + 1 });
                        }
                        self.piece_values = 0;
                    }
                    _ if b.is_ascii_whitespace() => self.end_token()?,
                    _ => {
                        self.line_used = true;
                        if self.token.len() == MAX_TOKEN_BYTES {
                            // No number is this long: refuse now rather than buffer on.
                            self.token_long = true;
                            return self.end_token();
                        }
                        self.token.push(b);
                    }
                }
            }
            self.col += 1;
        }
        Ok(())
    }

    fn end_token(&mut self) -> Result<(), MatrixError> {
        if self.token.is_empty() {
            return Ok(());
        }
        let field = self.line_values + 1;
        let v = std::str::from_utf8(&self.token).ok().filter(|_| !self.token_long).and_then(|s| s.parse::<f64>().ok());
        let Some(v) = v else {
            let text = String::from_utf8_lossy(&self.token);
            let mut token: String = text.chars().take(SHOWN_TOKEN_CHARS).collect();
            if self.token_long || text.chars().count() > SHOWN_TOKEN_CHARS {
                token.push('…');
            }
            return Err(MatrixError::BadNumber { line: self.line, field, token });
        };
        if self.data.len() as u64 >= self.limits.max_samples {
            return Err(self.limits.exceeded(LimitKind::Samples, "text matrix has").into());
        }
        self.data.push(v);
        self.token.clear();
        self.line_values += 1;
        self.piece_values += 1;
        Ok(())
    }

    fn end_line(&mut self) -> Result<(), MatrixError> {
        if self.line_comma && self.piece_values == 0 {
            return Err(MatrixError::EmptyField { line: self.line, field: self.line_values + 1 });
        }
        if self.line_used {
            let count = self.line_values;
            if self.rows == 0 {
                self.cols = count;
                self.first_line = self.line;
            } else if count != self.cols {
                return Err(MatrixError::Ragged { line: self.line, count, expected: self.cols, first_line: self.first_line });
            }
            self.rows += 1;
        }
        self.line += 1;
        self.col = 1;
        self.in_comment = false;
        self.line_values = 0;
        self.piece_values = 0;
        self.line_comma = false;
        self.line_used = false;
        Ok(())
    }

    fn finish(mut self) -> Result<Matrix, MatrixError> {
        if self.utf8_need > 0 {
            return Err(self.bad_utf8(self.utf8_start));
        }
        self.end_token()?;
        if self.line_used || self.line_comma {
            self.end_line()?;
        }
        if self.rows == 0 {
            return Err(MatrixError::NoData);
        }
        self.data.shrink_to_fit();
        Ok(Matrix { rows: self.rows, cols: self.cols, data: self.data })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::LimitError;

    #[test]
    fn bom_and_crlf_are_accepted() {
        let m = parse_text_bytes(b"\xEF\xBB\xBF1, 2\r\n3 4\r\n").unwrap();
        assert_eq!((m.rows, m.cols, m.data.clone()), (2, 2, vec![1.0, 2.0, 3.0, 4.0]));
        // A BOM anywhere else is not a number.
        let e = parse_text_bytes(b"1 2\n\xEF\xBB\xBF3 4\n").unwrap_err();
        assert!(matches!(&e, MatrixError::BadNumber { line: 2, field: 1, .. }), "{e:?}");
    }

    #[test]
    fn binary_and_endless_inputs_stop_early() {
        let e = parse_text_reader(std::io::repeat(0), &ReadLimits::default()).unwrap_err();
        assert_eq!(e.to_string(), "line 1: byte 1 is the control character 0x00: binary data, not a text matrix");
        // Digits without a separator: refused after one long token.
        let e = parse_text_reader(std::io::repeat(b'7'), &ReadLimits::default()).unwrap_err();
        assert!(matches!(&e, MatrixError::BadNumber { line: 1, field: 1, token } if token.ends_with('…') && token.len() < 50), "{e:?}");
        // Endless valid values: refused at the sample limit.
        let small = ReadLimits { max_samples: 1000, ..ReadLimits::default() };
        let e = parse_text_reader(b"1 ".repeat(2000).as_slice(), &small).unwrap_err();
        assert_eq!(e.to_string(), "text matrix has more than 1000 samples, the limit (raise it with --max-samples)");
        // Endless blanks: refused at the byte limit.
        let tiny = ReadLimits { max_bytes: 10_000, ..ReadLimits::default() };
        let e = parse_text_reader(std::io::repeat(b' '), &tiny).unwrap_err();
        assert!(matches!(e, MatrixError::Limit(LimitError { kind: LimitKind::Bytes, max: 10_000, .. })), "{e:?}");
    }

    #[test]
    fn utf8_is_checked_in_comments_and_across_chunks() {
        assert!(parse_text_bytes("# café ✓ 𝄞\n1 2\n".as_bytes()).is_ok());
        for (bytes, line, byte) in [(&b"1 2\n# \xC3\n"[..], 2, 3), (&b"# \xE2\x28\xA1\n"[..], 1, 3), (&b"# \xED\xA0\x80\n"[..], 1, 3), (&b"1 \xF0\x9F"[..], 1, 3)] {
            let e = parse_text_bytes(bytes).unwrap_err();
            assert!(matches!(e, MatrixError::InvalidUtf8 { line: l, byte: b } if (l, b) == (line, byte)), "{bytes:?}: {e:?}");
        }
        // A multi-byte character split between two reads.
        let text = format!("# {}\n1\n", "é".repeat(40_000));
        assert_eq!(parse_text_reader(std::io::Cursor::new(text.into_bytes()), &ReadLimits::default()).unwrap().rows, 1);
    }
}
