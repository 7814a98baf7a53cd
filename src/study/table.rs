//! Rows of named values as CSV and JSON text, in the formats that the snapshot selection's and the
//! mean-shift grid search's committed tables were first written in (Python's `csv` and `json` modules):
//! floats as the shortest text that reads back to the same number (`0.1`, `1.0`, `1e-05`), CSV lines
//! ending in CRLF, JSON with `", "` and `": "` separators. New tables thus compare line by line with the
//! old ones.

use std::fmt::Write as _;

/// One value of a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// An integer (a count of targets met, a 0/1 flag).
    Int(i64),
    /// A number.
    Float(f64),
    /// Text (a model directory).
    Text(String),
    /// No value (an interval of a single episode): empty in CSV, `null` in JSON.
    Null,
}

impl Cell {
    /// The value as a number (`Null` and text: NaN).
    pub fn number(&self) -> f64 {
        match self {
            Cell::Int(i) => *i as f64,
            Cell::Float(x) => *x,
            Cell::Text(_) | Cell::Null => f64::NAN,
        }
    }
}

/// A row: named cells in column order.
pub type Row = Vec<(String, Cell)>;

/// The cell named `key` of `row`.
pub fn get<'a>(row: &'a Row, key: &str) -> Option<&'a Cell> {
    row.iter().find(|(k, _)| k == key).map(|(_, c)| c)
}

/// `x` as the shortest decimal text that reads back to it, with a `.0` on whole numbers and an exponent
/// of at least two digits outside `1e-4 <= |x| < 1e16` (`1e-05`, `1e+16`); `nan`, `inf`, `-inf`.
pub fn repr(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    let s = format!("{x:?}");
    match s.split_once('e') {
        Some((m, e)) => {
            let (sign, digits) = match e.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', e),
            };
            format!("{m}e{sign}{digits:0>2}")
        }
        None => s,
    }
}

/// A CSV field: text quoted where it holds a comma, a quote or a line break.
fn field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// `rows` as CSV with a header of the first row's names; floats written by `float`, CRLF line ends.
pub fn csv(rows: &[Row], float: impl Fn(f64) -> String) -> String {
    let mut out = String::new();
    let Some(first) = rows.first() else {
        return out;
    };
    let names: Vec<String> = first.iter().map(|(k, _)| field(k)).collect();
    out.push_str(&names.join(","));
    out.push_str("\r\n");
    for row in rows {
        let cells: Vec<String> = row
            .iter()
            .map(|(_, c)| match c {
                Cell::Int(i) => i.to_string(),
                Cell::Float(x) => float(*x),
                Cell::Text(t) => field(t),
                Cell::Null => String::new(),
            })
            .collect();
        out.push_str(&cells.join(","));
        out.push_str("\r\n");
    }
    out
}

/// A JSON string.
pub fn json_string(s: &str) -> String {
    serde_json::Value::from(s).to_string()
}

/// A cell as JSON (`NaN`, `Infinity` and `-Infinity` for the numbers JSON has no words for).
pub fn json_cell(c: &Cell) -> String {
    match c {
        Cell::Int(i) => i.to_string(),
        Cell::Float(x) if x.is_nan() => "NaN".into(),
        Cell::Float(x) if x.is_infinite() => if *x > 0.0 { "Infinity" } else { "-Infinity" }.into(),
        Cell::Float(x) => repr(*x),
        Cell::Text(t) => json_string(t),
        Cell::Null => "null".into(),
    }
}

/// `row` as one-line JSON: `{"a": 1, "b": 0.5}`.
pub fn json_row(row: &Row) -> String {
    let items: Vec<String> = row
        .iter()
        .map(|(k, c)| format!("{}: {}", json_string(k), json_cell(c)))
        .collect();
    format!("{{{}}}", items.join(", "))
}

/// `row` as JSON indented by two spaces per level, its first line not indented, starting at `level`.
pub fn json_row_pretty(row: &Row, level: usize) -> String {
    if row.is_empty() {
        return "{}".into();
    }
    let pad = "  ".repeat(level + 1);
    let mut s = String::from("{\n");
    for (i, (k, c)) in row.iter().enumerate() {
        let comma = if i + 1 < row.len() { "," } else { "" };
        let _ = writeln!(s, "{pad}{}: {}{comma}", json_string(k), json_cell(c));
    }
    s.push_str(&"  ".repeat(level));
    s.push('}');
    s
}

/// A list as JSON indented by two spaces per level (`[]` when empty), its items already JSON.
pub fn json_list_pretty(items: &[String], level: usize) -> String {
    if items.is_empty() {
        return "[]".into();
    }
    let pad = "  ".repeat(level + 1);
    let lines: Vec<String> = items.iter().map(|i| format!("{pad}{i}")).collect();
    format!("[\n{}\n{}]", lines.join(",\n"), "  ".repeat(level))
}

/// A list as one-line JSON: `[1, 2]`.
pub fn json_list(items: &[String]) -> String {
    format!("[{}]", items.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_read_as_python_writes_them() {
        // python3 -c "print([repr(x) for x in [1.0, 0.1, 1e-5, 1.5e-7, 1e16, 0.0015599999999999998, -0.0]])"
        let want = [
            "1.0",
            "0.1",
            "1e-05",
            "1.5e-07",
            "1e+16",
            "0.0015599999999999998",
            "-0.0",
        ];
        let got: Vec<String> = [1.0, 0.1, 1e-5, 1.5e-7, 1e16, 0.0015599999999999998, -0.0]
            .into_iter()
            .map(repr)
            .collect();
        assert_eq!(got, want);
        assert_eq!(repr(f64::NAN), "nan");
        assert_eq!(repr(f64::INFINITY), "inf");
    }

    #[test]
    fn rows_write_as_csv_with_crlf_and_as_json() {
        let row: Row = vec![
            ("model".into(), Cell::Text("snapshots/ep00010".into())),
            ("targets_met".into(), Cell::Int(3)),
            ("lo".into(), Cell::Null),
            ("x".into(), Cell::Float(0.5)),
        ];
        assert_eq!(
            csv(std::slice::from_ref(&row), repr),
            "model,targets_met,lo,x\r\nsnapshots/ep00010,3,,0.5\r\n"
        );
        assert_eq!(
            json_row(&row),
            r#"{"model": "snapshots/ep00010", "targets_met": 3, "lo": null, "x": 0.5}"#
        );
        assert_eq!(
            json_row_pretty(&row[1..2].to_vec(), 1),
            "{\n    \"targets_met\": 3\n  }"
        );
        assert_eq!(
            json_list_pretty(&["1".into(), "2".into()], 1),
            "[\n    1,\n    2\n  ]"
        );
    }
}
