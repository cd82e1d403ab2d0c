//! One table type behind every number of the report: each table is written as
//! `tables/NAME.csv` (full precision, for a spreadsheet) and `tables/NAME.json` (the same values
//! with the column headers and units), and rendered into `report.md` with the precision of its
//! columns. A number in the report is always one of these cells.

use serde_json::{json, Map, Value};

use crate::timeseries::format_number;

/// How a number is shown in the report (the files keep full precision).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Format {
    /// Fixed decimals.
    Fixed(usize),
    /// Fixed decimals with an explicit sign (changes).
    Signed(usize),
    /// Significant digits.
    Sig(usize),
    /// An integer.
    Int,
    /// The shortest text that reads back as the same number (e.g. 10.24, 1024, 0.5).
    Auto,
}

impl Format {
    /// `v` as the report shows it.
    pub fn show(self, v: f64) -> String {
        match self {
            Self::Fixed(d) => format!("{v:.d$}"),
            Self::Signed(d) => {
                let s = format!("{v:+.d$}");
                // "-0.00" and "+0.00" both read as no change.
                if s[1..].chars().all(|c| c == '0' || c == '.') {
                    s[1..].to_string()
                } else {
                    s
                }
            }
            Self::Sig(n) => sig(v, n),
            Self::Int => format!("{}", v.round() as i64),
            Self::Auto => format!("{v}"),
        }
    }
}

/// `v` to `n` significant digits, plain notation between 1e-4 and 1e6.
pub fn sig(v: f64, n: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let exponent = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&exponent) {
        return format!("{:.*e}", n.saturating_sub(1), v);
    }
    let decimals = (n as i32 - 1 - exponent).max(0) as usize;
    format!("{v:.decimals$}")
}

/// One cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    Num(f64),
    Text(String),
    /// No value; the text says why (e.g. "not resolved", "run failed").
    Missing(String),
}

impl Cell {
    /// A number, or `why` when there is none.
    pub fn maybe(v: Option<f64>, why: &str) -> Cell {
        match v {
            Some(v) if v.is_finite() => Cell::Num(v),
            _ => Cell::Missing(why.to_string()),
        }
    }

    pub fn text(s: impl Into<String>) -> Cell {
        Cell::Text(s.into())
    }

    /// The number, if the cell holds one.
    pub fn number(&self) -> Option<f64> {
        match self {
            Cell::Num(v) => Some(*v),
            _ => None,
        }
    }
}

/// One column: a machine key (CSV header, JSON key), a header for the report, a unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub key: &'static str,
    pub header: &'static str,
    pub unit: &'static str,
    pub format: Format,
}

/// A column.
pub const fn col(
    key: &'static str,
    header: &'static str,
    unit: &'static str,
    format: Format,
) -> Column {
    Column {
        key,
        header,
        unit,
        format,
    }
}

/// A table of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// File stem: `tables/{name}.csv` and `.json`.
    pub name: &'static str,
    pub title: String,
    pub columns: Vec<Column>,
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    pub fn new(name: &'static str, title: impl Into<String>, columns: Vec<Column>) -> Self {
        Self {
            name,
            title: title.into(),
            columns,
            rows: Vec::new(),
        }
    }

    /// Adds a row (one cell per column).
    pub fn push(&mut self, row: Vec<Cell>) {
        assert_eq!(
            row.len(),
            self.columns.len(),
            "table {}: row width",
            self.name
        );
        self.rows.push(row);
    }

    /// The cell of the first row whose column `key_column` holds the text `key`.
    pub fn lookup(&self, key_column: &str, key: &str, column: &str) -> Option<&Cell> {
        let k = self.columns.iter().position(|c| c.key == key_column)?;
        let c = self.columns.iter().position(|c| c.key == column)?;
        self.rows
            .iter()
            .find(|r| matches!(&r[k], Cell::Text(t) if t == key))
            .map(|r| &r[c])
    }

    /// The CSV: a header of keys, numbers in full precision, text quoted where needed,
    /// missing values empty.
    pub fn to_csv(&self) -> String {
        let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
        let header: Vec<&str> = self.columns.iter().map(|c| c.key).collect();
        w.write_record(&header).expect("in memory");
        for row in &self.rows {
            let fields: Vec<String> = row
                .iter()
                .map(|cell| match cell {
                    Cell::Num(v) => format_number(*v),
                    Cell::Text(s) => s.clone(),
                    Cell::Missing(_) => String::new(),
                })
                .collect();
            w.write_record(&fields).expect("in memory");
        }
        String::from_utf8(w.into_inner().expect("in memory")).expect("UTF-8 in, UTF-8 out")
    }

    /// The JSON: title, columns (key, header, unit) and rows as objects; a missing value is
    /// `null` with its reason under `notes`.
    pub fn to_json(&self) -> String {
        let columns: Vec<Value> = self
            .columns
            .iter()
            .map(|c| json!({"key": c.key, "header": c.header, "unit": c.unit}))
            .collect();
        let rows: Vec<Value> = self
            .rows
            .iter()
            .map(|row| {
                let mut object = Map::new();
                let mut notes = Map::new();
                for (c, cell) in self.columns.iter().zip(row) {
                    let value = match cell {
                        Cell::Num(v) => json!(v),
                        Cell::Text(s) => json!(s),
                        Cell::Missing(why) => {
                            notes.insert(c.key.to_string(), json!(why));
                            Value::Null
                        }
                    };
                    object.insert(c.key.to_string(), value);
                }
                if !notes.is_empty() {
                    object.insert("notes".into(), Value::Object(notes));
                }
                Value::Object(object)
            })
            .collect();
        let value = json!({"title": self.title, "columns": columns, "rows": rows});
        format!(
            "{}\n",
            serde_json::to_string_pretty(&value).expect("plain data")
        )
    }

    /// The table in Markdown, headers with units, numbers in the columns' formats.
    pub fn to_markdown(&self) -> String {
        let header = |c: &Column| {
            if c.unit.is_empty() {
                c.header.to_string()
            } else {
                format!("{} [{}]", c.header, c.unit)
            }
        };
        let mut out = String::new();
        let line = |cells: Vec<String>| format!("| {} |\n", cells.join(" | "));
        out.push_str(&line(self.columns.iter().map(header).collect()));
        out.push_str(&line(self.columns.iter().map(|_| "---".into()).collect()));
        for row in &self.rows {
            out.push_str(&line(
                self.columns
                    .iter()
                    .zip(row)
                    .map(|(c, cell)| match cell {
                        Cell::Num(v) => c.format.show(*v),
                        Cell::Text(s) => escape(s),
                        Cell::Missing(why) => format!("*{}*", escape(why)),
                    })
                    .collect(),
            ));
        }
        out
    }
}

/// Text safe inside a Markdown table cell.
fn escape(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        let mut t = Table::new(
            "demo",
            "Demo",
            vec![
                col("case", "case", "", Format::Int),
                col("f_hz", "frequency", "Hz", Format::Fixed(3)),
                col("d_pct", "change", "%", Format::Signed(1)),
            ],
        );
        t.push(vec![
            Cell::text("a|b"),
            Cell::Num(2.14843),
            Cell::Num(-0.01),
        ]);
        t.push(vec![
            Cell::text("c"),
            Cell::maybe(None, "not resolved"),
            Cell::Num(9.06),
        ]);
        t
    }

    #[test]
    fn writes_csv_json_and_markdown_from_the_same_cells() {
        let t = table();
        assert_eq!(t.to_csv(), "case,f_hz,d_pct\na|b,2.14843,-0.01\nc,,9.06\n");
        let json: Value = serde_json::from_str(&t.to_json()).unwrap();
        assert_eq!(json["rows"][1]["f_hz"], Value::Null);
        assert_eq!(json["rows"][1]["notes"]["f_hz"], "not resolved");
        assert_eq!(json["columns"][1]["unit"], "Hz");
        let md = t.to_markdown();
        assert!(md.starts_with("| case | frequency [Hz] | change [%] |\n| --- |"));
        assert!(md.contains("| a\\|b | 2.148 | 0.0 |"), "{md}");
        assert!(md.contains("| c | *not resolved* | +9.1 |"), "{md}");
        assert_eq!(t.lookup("case", "c", "d_pct"), Some(&Cell::Num(9.06)));
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.0033, 2), "0.0033");
        assert_eq!(sig(475.148, 3), "475");
        assert_eq!(sig(1.234e7, 3), "1.23e7");
        assert_eq!(Format::Sig(3).show(0.118), "0.118");
    }
}
