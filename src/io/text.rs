//! Text scan matrices: one row per line, values separated by commas and/or whitespace,
//! `#` comments, `nan`/`inf` allowed (voids in range scans are NaN).

use super::npy::{Matrix, MatrixError};
use std::path::Path;

/// Reads a text matrix file (see [`parse_text_matrix`] for the syntax).
pub fn read_text_matrix(path: &Path) -> Result<Matrix, MatrixError> {
    let bytes = std::fs::read(path).map_err(|error| MatrixError::Io { path: path.to_path_buf(), op: "read", error })?;
    parse_text_bytes(&bytes).map_err(|e| e.in_file(path, "read"))
}

/// Checks UTF-8 (naming the line of the first bad byte), then parses.
pub fn parse_text_bytes(bytes: &[u8]) -> Result<Matrix, MatrixError> {
    match std::str::from_utf8(bytes) {
        Ok(s) => parse_text_matrix(s),
        Err(e) => {
            let at = e.valid_up_to();
            let line_start = bytes[..at].iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
            let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
            Err(MatrixError::InvalidUtf8 { line, byte: at - line_start + 1 })
        }
    }
}

/// Parses a text matrix. Blank lines and lines starting with `#` are skipped, a trailing
/// `# comment` ends a data line, `\r\n` is accepted. Commas and whitespace both separate
/// values, but an empty field between commas (or a leading/trailing comma) is an error
/// because it usually means a missing value, which must not silently shift columns.
pub fn parse_text_matrix(text: &str) -> Result<Matrix, MatrixError> {
    let mut data = Vec::new();
    let mut cols = 0usize;
    let mut first_line = 0usize;
    let mut rows = 0usize;
    for (i, line) in text.split('\n').enumerate() {
        let ln = i + 1;
        let line = line.split('#').next().unwrap_or("");
        if line.trim().is_empty() {
            continue;
        }
        let before = data.len();
        let has_comma = line.contains(',');
        let mut field = 0usize;
        for piece in line.split(',') {
            let mut any = false;
            for tok in piece.split_ascii_whitespace() {
                any = true;
                field += 1;
                let v = tok.parse::<f64>().map_err(|_| MatrixError::BadNumber { line: ln, field, token: tok.to_string() })?;
                data.push(v);
            }
            if !any && has_comma {
                return Err(MatrixError::EmptyField { line: ln, field: field + 1 });
            }
        }
        let count = data.len() - before;
        if rows == 0 {
            cols = count;
            first_line = ln;
            // Guess the row count from the first row's length; never more values than
            // the text could hold (each needs a character and a separator).
            let est = (text.len() / line.len().max(1) + 1).saturating_mul(count).min(text.len() / 2 + 1);
            data.reserve(est.saturating_sub(count));
        } else if count != cols {
            return Err(MatrixError::Ragged { line: ln, count, expected: cols, first_line });
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(MatrixError::NoData);
    }
    data.shrink_to_fit();
    Ok(Matrix { rows, cols, data })
}
