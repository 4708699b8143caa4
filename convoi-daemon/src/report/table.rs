//! One table writer for every report: a table's columns are defined once
//! (a header and how to format the cell of a row), and the table is
//! rendered as Markdown or as CSV from them.
//!
//! Cells are written as formatted: Markdown cells are not escaped and CSV
//! fields are not quoted (the cells of the metric tables hold names and
//! figures, none with `|`, `,` or a line break).

/// The columns of a table whose rows are `R`s, in order.
pub struct Table<'a, R: ?Sized> {
    columns: Vec<Column<'a, R>>,
}

/// One column: its header and how to format its cell from a row.
struct Column<'a, R: ?Sized> {
    header: &'a str,
    cell: Box<dyn Fn(&R) -> String + 'a>,
}

impl<R: ?Sized> std::fmt::Debug for Table<'_, R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Table")
            .field("headers", &self.headers().collect::<Vec<_>>())
            .finish()
    }
}

impl<R: ?Sized> Default for Table<'_, R> {
    fn default() -> Self {
        Self {
            columns: Vec::new(),
        }
    }
}

impl<'a, R: ?Sized> Table<'a, R> {
    /// A table with no columns yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a column after the others: `header`, and `cell` formats its
    /// cell from a row.
    pub fn column(mut self, header: &'a str, cell: impl Fn(&R) -> String + 'a) -> Self {
        self.columns.push(Column {
            header,
            cell: Box::new(cell),
        });
        self
    }

    /// The headers, in order.
    pub fn headers(&self) -> impl Iterator<Item = &str> {
        self.columns.iter().map(|c| c.header)
    }

    fn cells<'r>(&'r self, row: &'r R) -> impl Iterator<Item = String> + 'r {
        self.columns.iter().map(move |c| (c.cell)(row))
    }

    /// The table in Markdown: the header row, the separator, one line per row.
    pub fn markdown<'r>(&self, rows: impl IntoIterator<Item = &'r R>) -> String
    where
        R: 'r,
    {
        let line = |cells: &mut dyn Iterator<Item = String>| {
            let mut s = String::from("|");
            for c in cells {
                s.push(' ');
                s.push_str(&c);
                s.push_str(" |");
            }
            s.push('\n');
            s
        };
        let mut s = line(&mut self.headers().map(str::to_string));
        s.push('|');
        s.push_str(&"---|".repeat(self.columns.len()));
        s.push('\n');
        for row in rows {
            s.push_str(&line(&mut self.cells(row)));
        }
        s
    }

    /// The table as CSV: the header line, then one line per row.
    pub fn csv<'r>(&self, rows: impl IntoIterator<Item = &'r R>) -> String
    where
        R: 'r,
    {
        let line = |cells: &mut dyn Iterator<Item = String>| {
            let mut s = cells.collect::<Vec<_>>().join(",");
            s.push('\n');
            s
        };
        let mut s = line(&mut self.headers().map(str::to_string));
        for row in rows {
            s.push_str(&line(&mut self.cells(row)));
        }
        s
    }
}

/// `x` with `decimals` decimals, or `–` for none (a Markdown cell).
pub fn or_dash(x: Option<f64>, decimals: usize) -> String {
    x.map_or("–".to_string(), |x| format!("{x:.decimals$}"))
}

/// `yes` or `no` (a Markdown cell).
pub fn yes_no(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table<'a>() -> Table<'a, (&'static str, f64)> {
        Table::new()
            .column("name", |r: &(&str, f64)| r.0.to_string())
            .column("value (m)", |r: &(&str, f64)| format!("{:.2}", r.1))
    }

    #[test]
    fn markdown_has_a_header_a_separator_and_a_line_per_row() {
        let rows = [("a", 1.0), ("b", 2.345)];
        assert_eq!(
            table().markdown(&rows),
            "| name | value (m) |\n|---|---|\n| a | 1.00 |\n| b | 2.35 |\n"
        );
    }

    #[test]
    fn csv_has_a_header_and_a_line_per_row() {
        let rows = [("a", 1.0), ("b", 2.345)];
        assert_eq!(table().csv(&rows), "name,value (m)\na,1.00\nb,2.35\n");
    }

    #[test]
    fn no_rows_leave_the_header() {
        let rows: [(&str, f64); 0] = [];
        assert_eq!(table().markdown(&rows), "| name | value (m) |\n|---|---|\n");
        assert_eq!(table().csv(&rows), "name,value (m)\n");
    }

    #[test]
    fn cells_for_missing_values_and_verdicts() {
        assert_eq!(or_dash(None, 3), "–");
        assert_eq!(or_dash(Some(0.12345), 3), "0.123");
        assert_eq!(yes_no(true), "yes");
        assert_eq!(yes_no(false), "no");
    }
}
