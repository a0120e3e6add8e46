//! CSV tables whose every column is declared once, its header beside the value it holds, so that
//! a header and its cells cannot drift apart.
//!
//! Cells follow RFC 4180: text holding a comma, a quote or a line break is quoted (quotes
//! doubled); a missing number is an empty cell; numbers are written in Rust's shortest
//! round-trip form (`{}`), so a table read back gives the same `f64`s.
//!
//! ```
//! use analysis::csv::{CsvTable, num, text};
//!
//! struct Hit { name: String, cee: Option<f64> }
//! let table = CsvTable::new()
//!     .column("name", |h: &Hit| text(&h.name))
//!     .column("cee_px", |h: &Hit| num(h.cee));
//! let rows = [
//!     Hit { name: "Eros, x".into(), cee: Some(0.25) },
//!     Hit { name: "Ida".into(), cee: None },
//! ];
//! assert_eq!(table.render(&rows), "name,cee_px\n\"Eros, x\",0.25\nIda,\n");
//! ```

use std::fmt::Display;

/// A CSV table over rows of type `T`: an ordered list of named columns, each a function from a
/// row to its cell.
pub struct CsvTable<'a, T> {
    columns: Vec<(String, Cell<'a, T>)>,
}

/// How a column writes its cell of a row.
type Cell<'a, T> = Box<dyn Fn(&T) -> String + 'a>;

impl<T> Default for CsvTable<'_, T> {
    fn default() -> Self {
        CsvTable {
            columns: Vec::new(),
        }
    }
}

impl<'a, T> CsvTable<'a, T> {
    /// A table with no columns yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the column `name`, whose cell in a row is `cell(row)` (already written as CSV: see
    /// [`text`], [`num`], [`plain`]).
    pub fn column(mut self, name: impl Into<String>, cell: impl Fn(&T) -> String + 'a) -> Self {
        self.columns.push((name.into(), Box::new(cell)));
        self
    }

    /// Adds every column of `inner`, reading each row's inner value through `part`: a table of
    /// rows that contain the rows of another table.
    pub fn columns_of<U: 'a>(
        mut self,
        inner: CsvTable<'a, U>,
        part: impl Fn(&T) -> &U + Clone + 'a,
    ) -> Self {
        for (name, cell) in inner.columns {
            let part = part.clone();
            self.columns
                .push((name, Box::new(move |row: &T| cell(part(row)))));
        }
        self
    }

    /// The header line (no line break).
    pub fn header(&self) -> String {
        let names: Vec<&str> = self.columns.iter().map(|(n, _)| n.as_str()).collect();
        names.join(",")
    }

    /// One row as a CSV line (no line break).
    pub fn line(&self, row: &T) -> String {
        let cells: Vec<String> = self.columns.iter().map(|(_, cell)| cell(row)).collect();
        cells.join(",")
    }

    /// The whole table: the header, then a line per row, each ending in a line break.
    pub fn render<'r>(&self, rows: impl IntoIterator<Item = &'r T>) -> String
    where
        T: 'r,
    {
        let mut out = self.header();
        out.push('\n');
        for row in rows {
            out.push_str(&self.line(row));
            out.push('\n');
        }
        out
    }
}

/// A text cell, quoted when it holds a comma, a quote or a line break.
pub fn text(value: &str) -> String {
    if value.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", value.replace('"', "\"\""))
    } else {
        value.to_string()
    }
}

/// A number cell in shortest round-trip form; empty when absent.
pub fn num(value: Option<f64>) -> String {
    value.map(|x| format!("{x}")).unwrap_or_default()
}

/// A cell written as the value displays (integers, booleans, names that cannot hold a comma).
pub fn plain(value: impl Display) -> String {
    value.to_string()
}

/// An optional text cell; empty when absent.
pub fn opt_text(value: Option<&str>) -> String {
    text(value.unwrap_or(""))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_cells_stay_in_step() {
        struct Inner(f64);
        struct Outer(&'static str, Inner);
        let inner = CsvTable::new().column("x", |i: &Inner| num(Some(i.0)));
        let table = CsvTable::new()
            .column("label", |o: &Outer| text(o.0))
            .columns_of(inner, |o: &Outer| &o.1)
            .column("n", |_: &Outer| plain(3));
        assert_eq!(table.header(), "label,x,n");
        assert_eq!(table.line(&Outer("a\"b", Inner(1.5))), "\"a\"\"b\",1.5,3");
        assert_eq!(table.render(&[]), "label,x,n\n");
        assert_eq!(opt_text(None), "");
        assert_eq!(num(Some(1e-7)), "0.0000001");
    }
}
