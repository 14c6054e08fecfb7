//! CSV tables with named columns: structure, thrust curves, drag, pitch programs, winds.
//!
//! Every table is read the same way: a header row of column names (units in the names, for
//! example `x_m`), then numeric rows of equal length. Unknown columns are refused (a typo in a
//! header must not silently drop data), as are ragged rows, NaN/inf and non-numbers; each error
//! names the file, the CSV line and the column. The table remembers the line of every row so that
//! the `[corrections]` layer and later checks can point at the user's line numbers.

use crate::error::InputError;
use std::path::Path;

/// A numeric table read from CSV, stored by column.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The file as named in the vehicle description (used in messages).
    pub file: String,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    /// CSV line number (1-based, header is line 1) of every row.
    lines: Vec<usize>,
}

impl Table {
    /// Reads `path` (shown as `shown_as` in errors). `required` columns must be present,
    /// `optional` may be; anything else is an error.
    pub fn read(path: &Path, shown_as: &str, required: &[&str], optional: &[&str]) -> Result<Self, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(shown_as, "", format!("cannot read table: {e}")))?;
        Self::parse(&text, shown_as, required, optional)
    }

    /// Parses CSV text; see [`Table::read`].
    pub fn parse(text: &str, file: &str, required: &[&str], optional: &[&str]) -> Result<Self, InputError> {
        let mut reader =
            csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
        let header_err = |reason: String| InputError::new(file, "line 1 (header)", reason);
        let names: Vec<String> =
            reader.headers().map_err(|e| header_err(e.to_string()))?.iter().map(str::to_owned).collect();
        for name in &names {
            if !required.contains(&name.as_str()) && !optional.contains(&name.as_str()) {
                let mut expected: Vec<&str> = required.to_vec();
                expected.extend_from_slice(optional);
                return Err(header_err(format!("unknown column `{name}`, expected one of {}", expected.join(", "))));
            }
        }
        for want in required {
            if !names.iter().any(|n| n == want) {
                return Err(header_err(format!("missing column `{want}`")));
            }
        }
        let mut columns = vec![Vec::new(); names.len()];
        let mut lines = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                let reason = match e.kind() {
                    csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
                        format!("ragged row: {len} values where the header has {expected_len}")
                    }
                    _ => e.to_string(),
                };
                InputError::new(file, format!("line {line}"), reason)
            })?;
            let line = record.position().map_or(0, |p| p.line() as usize);
            for (k, field) in record.iter().enumerate() {
                let at = || format!("line {line}, column `{}`", names[k]);
                let value: f64 =
                    field.parse().map_err(|_| InputError::new(file, at(), format!("`{field}` is not a number")))?;
                if !value.is_finite() {
                    return Err(InputError::new(file, at(), format!("value {field} is not finite")));
                }
                columns[k].push(value);
            }
            lines.push(line);
        }
        if lines.is_empty() {
            return Err(InputError::new(file, "", "table has no data rows"));
        }
        Ok(Self { file: file.to_owned(), names, columns, lines })
    }

    /// A table computed in memory; `file` names its origin in messages, rows count as lines 2...
    pub fn from_columns(file: &str, names: Vec<String>, columns: Vec<Vec<f64>>) -> Self {
        let rows = columns.first().map_or(0, Vec::len);
        Self { file: file.to_owned(), names, columns, lines: (2..rows + 2).collect() }
    }

    /// Whether the table has this column.
    pub fn has(&self, name: &str) -> bool {
        self.names.iter().any(|n| n == name)
    }

    /// The values of a column; empty when the column is absent (callers ask `has` for optional ones).
    pub fn column(&self, name: &str) -> &[f64] {
        self.names.iter().position(|n| n == name).map_or(&[], |k| self.columns[k].as_slice())
    }

    /// The column names in file order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// Whether the table has no rows (never true for a table that was read successfully).
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// CSV line of data row `row`.
    pub fn line(&self, row: usize) -> usize {
        self.lines[row]
    }

    /// Overrides the value at a CSV line and column (the `[corrections]` layer).
    pub fn set(&mut self, line: usize, column: &str, value: f64) -> Result<(), String> {
        let k = self.names.iter().position(|n| n == column).ok_or_else(|| format!("table has no column `{column}`"))?;
        let row =
            self.lines.iter().position(|&l| l == line).ok_or_else(|| format!("table has no data on line {line}"))?;
        self.columns[k][row] = value;
        Ok(())
    }

    /// Checks that a column is strictly increasing (breakpoints, stations, times).
    pub fn require_increasing(&self, name: &str) -> Result<(), InputError> {
        let col = self.column(name);
        for i in 1..col.len() {
            if col[i] <= col[i - 1] {
                return Err(InputError::new(
                    &self.file,
                    format!("line {}, column `{name}`", self.lines[i]),
                    format!("{} does not increase (previous row has {})", col[i], col[i - 1]),
                ));
            }
        }
        Ok(())
    }

    /// Checks that every value of a column is `> 0` (or `>= 0` when `allow_zero`).
    pub fn require_positive(&self, name: &str, allow_zero: bool) -> Result<(), InputError> {
        for (i, &v) in self.column(name).iter().enumerate() {
            if v < 0.0 || (!allow_zero && v == 0.0) {
                let want = if allow_zero { "must not be negative" } else { "must be positive" };
                return Err(InputError::new(
                    &self.file,
                    format!("line {}, column `{name}`", self.lines[i]),
                    format!("{v} {want}"),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_columns_and_lines() {
        let t = Table::parse("x_m,y\n# comment\n0,1\n2,3\n", "t.csv", &["x_m"], &["y"]).unwrap();
        assert_eq!(t.column("x_m"), &[0.0, 2.0]);
        assert_eq!(t.column("y"), &[1.0, 3.0]);
        assert_eq!(t.line(1), 4);
    }

    #[test]
    fn ragged_row_names_line() {
        let e = Table::parse("x_m,y\n0,1\n2\n", "t.csv", &["x_m", "y"], &[]).unwrap_err();
        assert_eq!(e.to_string(), "t.csv: line 3: ragged row: 1 values where the header has 2");
    }

    #[test]
    fn unknown_and_missing_columns() {
        let e = Table::parse("x_m,yy\n0,1\n", "t.csv", &["x_m"], &["y"]).unwrap_err();
        assert!(e.to_string().contains("unknown column `yy`"), "{e}");
        let e = Table::parse("y\n0\n", "t.csv", &["x_m"], &["y"]).unwrap_err();
        assert!(e.to_string().contains("missing column `x_m`"), "{e}");
    }

    #[test]
    fn non_numbers_and_nan_refused() {
        let e = Table::parse("x_m\nabc\n", "t.csv", &["x_m"], &[]).unwrap_err();
        assert_eq!(e.to_string(), "t.csv: line 2, column `x_m`: `abc` is not a number");
        let e = Table::parse("x_m\nNaN\n", "t.csv", &["x_m"], &[]).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
    }

    #[test]
    fn increasing_check_names_line() {
        let t = Table::parse("x_m\n0\n1\n1\n", "t.csv", &["x_m"], &[]).unwrap();
        let e = t.require_increasing("x_m").unwrap_err();
        assert_eq!(e.to_string(), "t.csv: line 4, column `x_m`: 1 does not increase (previous row has 1)");
    }
}
