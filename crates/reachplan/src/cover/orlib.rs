//! Readers for Beasley's OR-Library set-cover files.
//!
//! Both formats are whitespace-separated numbers whose line breaks carry no meaning:
//!
//! - **`scp`** (row-wise, the `scp4x` … `scpnrh5` files): `m n`, then the `n` column costs, then
//!   for each row its count `k` and the `k` 1-based columns covering it.
//! - **`rail`** (column-wise, the `rail507` … files): `m n`, then for each column its cost, its
//!   row count `k` and the `k` 1-based rows it covers.
//!
//! A reader checks that the file holds exactly the numbers its header promises: a missing or
//! extra number, a negative or non-integer count, or an index out of range is an
//! [`Error::Parse`] naming the file and the line. (Some public copies keep
//! Beasley's rows but replace the cost section; a lax reader would parse them silently and
//! wrongly.)

use std::path::Path;
use std::str::FromStr;

use super::CoverProblem;
use crate::error::{Error, Location, Result};
use crate::io::read_text;

/// An OR-Library file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    /// Row-wise `scp*` files.
    #[default]
    Scp,
    /// Column-wise `rail*` files.
    Rail,
}

impl FromStr for Format {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "scp" => Ok(Format::Scp),
            "rail" => Ok(Format::Rail),
            _ => Err(Error::UnknownName {
                kind: "set-cover format",
                name: s.to_string(),
                known: vec!["scp".into(), "rail".into()],
            }),
        }
    }
}

/// The LP optimum of every OR-Library `scp*` instance, weighted and with unit costs
/// (`instance,variant,lp_optimum`), computed once by the simplex of `good_lp` + `microlp`
/// (`cargo run --release -p reachplan --example orlib_lp -- DIR`): the reference a Lagrangian
/// bound is measured against. The instances themselves are not in this repository.
pub const LP_OPTIMA: &str = include_str!("orlib-lp.csv");

/// The LP optimum of OR-Library instance `name` (`scp41`, …) from [`LP_OPTIMA`], with unit costs
/// if `unit_costs`.
pub fn lp_optimum(name: &str, unit_costs: bool) -> Option<f64> {
    let variant = if unit_costs { "unicost" } else { "weighted" };
    LP_OPTIMA.lines().skip(1).find_map(|l| {
        let mut f = l.split(',');
        let (n, v, x) = (f.next()?, f.next()?, f.next()?);
        (n == name && v == variant).then(|| x.parse().ok()).flatten()
    })
}

/// Reads a file in the given format.
pub fn read(path: &Path, format: Format) -> Result<CoverProblem> {
    let text = read_text(path)?;
    let name = path.display().to_string();
    match format {
        Format::Scp => parse_scp(&text, &name),
        Format::Rail => parse_rail(&text, &name),
    }
}

/// Reads an `scp` file.
pub fn read_scp(path: &Path) -> Result<CoverProblem> {
    read(path, Format::Scp)
}

/// Reads a `rail` file.
pub fn read_rail(path: &Path) -> Result<CoverProblem> {
    read(path, Format::Rail)
}

/// Parses the text of an `scp` file; `name` is used in error messages.
pub fn parse_scp(text: &str, name: &str) -> Result<CoverProblem> {
    let mut t = Tokens::new(text, name);
    let m = t.count("the number of rows m")?;
    let n = t.count("the number of columns n")?;
    let mut costs = Vec::with_capacity(n.min(t.remaining_hint()));
    for j in 0..n {
        costs.push(t.cost(&format!("the cost of column {} of {n}", j + 1))?);
    }
    let mut rows: Vec<Vec<usize>> = Vec::with_capacity(m.min(t.remaining_hint()));
    for i in 0..m {
        let k = t.count(&format!("the column count of row {} of {m}", i + 1))?;
        let mut r = Vec::with_capacity(k.min(t.remaining_hint()));
        for _ in 0..k {
            r.push(t.index(n, &format!("a column of row {} (1..={n})", i + 1))?);
        }
        rows.push(r);
    }
    t.end(&format!("end of file after the {m} rows"))?;
    CoverProblem::from_rows(&rows, costs).map_err(|e| Error::parse(Location::file(name), e.to_string()))
}

/// Parses the text of a `rail` file; `name` is used in error messages.
pub fn parse_rail(text: &str, name: &str) -> Result<CoverProblem> {
    let mut t = Tokens::new(text, name);
    let m = t.count("the number of rows m")?;
    // Nothing else in the file bounds m (rows are only named by the columns), and the problem
    // allocates per row: more rows than the file has characters cannot all be named, so such a
    // header is an error rather than a huge allocation.
    if m > text.len() {
        return Err(
            t.err(format!("{m} rows announced, but a file of {} bytes cannot name that many", text.len()))
        );
    }
    let n = t.count("the number of columns n")?;
    let mut costs = Vec::with_capacity(n.min(t.remaining_hint()));
    let mut cols: Vec<Vec<usize>> = Vec::with_capacity(n.min(t.remaining_hint()));
    for j in 0..n {
        costs.push(t.cost(&format!("the cost of column {} of {n}", j + 1))?);
        let k = t.count(&format!("the row count of column {} of {n}", j + 1))?;
        let mut c = Vec::with_capacity(k.min(t.remaining_hint()));
        for _ in 0..k {
            c.push(t.index(m, &format!("a row of column {} (1..={m})", j + 1))?);
        }
        cols.push(c);
    }
    t.end(&format!("end of file after the {n} columns"))?;
    CoverProblem::from_columns(m, &cols, costs).map_err(|e| Error::parse(Location::file(name), e.to_string()))
}

/// Whitespace-separated tokens with their 1-based line numbers.
struct Tokens<'a> {
    name: &'a str,
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    words: std::str::SplitWhitespace<'a>,
    line: usize,
    len: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str, name: &'a str) -> Self {
        Self { name, lines: text.lines().enumerate(), words: "".split_whitespace(), line: 0, len: text.len() }
    }

    /// An upper bound on the numbers left, to cap allocations driven by a header.
    fn remaining_hint(&self) -> usize {
        self.len / 2 + 1
    }

    fn next(&mut self) -> Option<&'a str> {
        loop {
            if let Some(w) = self.words.next() {
                return Some(w);
            }
            let (k, l) = self.lines.next()?;
            self.line = k + 1;
            self.words = l.split_whitespace();
        }
    }

    fn err(&self, msg: String) -> Error {
        Error::parse(Location::file(self.name).at_line(self.line.max(1)), msg)
    }

    fn word(&mut self, what: &str) -> Result<&'a str> {
        match self.next() {
            Some(w) => Ok(w),
            None => Err(self.err(format!("the file ends early: expected {what}"))),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize> {
        let w = self.word(what)?;
        w.parse::<usize>().map_err(|_| self.err(format!("expected {what} (an integer ≥ 0), found `{w}`")))
    }

    fn index(&mut self, n: usize, what: &str) -> Result<usize> {
        let w = self.word(what)?;
        match w.parse::<usize>() {
            Ok(k) if (1..=n).contains(&k) => Ok(k - 1),
            Ok(k) => Err(self.err(format!("expected {what}, found {k}: out of range"))),
            Err(_) => Err(self.err(format!("expected {what}, found `{w}`"))),
        }
    }

    fn cost(&mut self, what: &str) -> Result<f64> {
        let w = self.word(what)?;
        match w.parse::<f64>() {
            Ok(c) if c.is_finite() && c >= 0.0 => Ok(c),
            _ => Err(self.err(format!("expected {what} (a number ≥ 0), found `{w}`"))),
        }
    }

    fn end(&mut self, what: &str) -> Result<()> {
        match self.next() {
            None => Ok(()),
            Some(w) => Err(self.err(format!("expected {what}, found an extra number `{w}`"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCP: &str = " 3 4 \n 1 2 3 4 \n 2 1 2\n 1 3\n 3 2 3 4 \n";
    const RAIL: &str = "3 4\n1 1 1\n2 1 1\n3 2 2 3\n4 1 3\n";

    fn line_of(e: Error) -> (Option<usize>, String) {
        match e {
            Error::Parse { location, message } => (location.line, message),
            other => panic!("not a parse error: {other}"),
        }
    }

    #[test]
    fn scp_parses() {
        let p = parse_scp(SCP, "t").unwrap();
        assert_eq!((p.n_rows(), p.n_cols(), p.nnz()), (3, 4, 6));
        assert_eq!(p.row(0), &[0, 1]);
        assert_eq!(p.column(2), &[1, 2]);
        assert_eq!(p.costs(), &[1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn rail_parses() {
        let p = parse_rail(RAIL, "t").unwrap();
        assert_eq!((p.n_rows(), p.n_cols(), p.nnz()), (3, 4, 5));
        assert_eq!(p.column(2), &[1, 2]);
        assert_eq!(p.row(0), &[0, 1]);
    }

    #[test]
    fn scp_extra_number_is_an_error_naming_the_line() {
        let (line, msg) = line_of(parse_scp(&format!("{SCP}\n7\n"), "t").unwrap_err());
        assert_eq!(line, Some(7));
        assert!(msg.contains("extra"), "{msg}");
    }

    #[test]
    fn scp_missing_numbers_are_an_error() {
        let (line, msg) = line_of(parse_scp(" 3 4 \n 1 2 3 4 \n 2 1 2\n 1 3\n 3 2 3", "t").unwrap_err());
        assert_eq!(line, Some(5));
        assert!(msg.contains("ends early") && msg.contains("row 3"), "{msg}");
    }

    #[test]
    fn scp_column_out_of_range_is_an_error() {
        let (line, msg) = line_of(parse_scp(" 3 4 \n 1 2 3 4 \n 2 1 5\n 1 3\n 3 2 3 4 \n", "t").unwrap_err());
        assert_eq!(line, Some(3));
        assert!(msg.contains("out of range"), "{msg}");
        let (line, _) = line_of(parse_scp(" 3 4 \n 1 2 3 4 \n 2 0 1\n 1 3\n 3 2 3 4 \n", "t").unwrap_err());
        assert_eq!(line, Some(3));
    }

    #[test]
    fn scp_garbage_and_negative_counts_are_errors() {
        let (line, _) = line_of(parse_scp("3 x\n", "t").unwrap_err());
        assert_eq!(line, Some(1));
        let (line, _) = line_of(parse_scp(" 3 4 \n 1 2 -3 4 \n", "t").unwrap_err());
        assert_eq!(line, Some(2));
        let (line, _) = line_of(parse_scp(" 3 4 \n 1 2 3 4 \n -2 1 2\n", "t").unwrap_err());
        assert_eq!(line, Some(3));
        let (line, _) = line_of(parse_scp("", "t").unwrap_err());
        assert_eq!(line, Some(1));
    }

    #[test]
    fn scp_replaced_cost_section_is_caught() {
        // The rows of a valid file after a cost section with two numbers too many: every later
        // number shifts, and the reader must not accept the result.
        let (line, _) =
            line_of(parse_scp(" 3 4 \n 1 2 3 4 5 6 \n 2 1 2\n 1 3\n 3 2 3 4 \n", "t").unwrap_err());
        assert_eq!(line, Some(2));
        // One number short: here the shifted stream ends early.
        assert!(parse_scp(" 3 4 \n 1 2 3 \n 2 1 2\n 1 3\n 3 2 3 \n", "t").is_err());
    }

    #[test]
    fn huge_header_does_not_allocate_or_panic() {
        assert!(parse_scp("4000000000 4000000000\n1 2 3\n", "t").is_err());
        assert!(parse_rail("99999999999 99999999999\n", "t").is_err());
        // No columns: nothing but the header bounds the row count.
        let (line, msg) = line_of(parse_rail("4000000000 0\n", "t").unwrap_err());
        assert_eq!(line, Some(1));
        assert!(msg.contains("4000000000 rows announced"), "{msg}");
    }

    #[test]
    fn rail_errors_name_the_line() {
        let (line, _) = line_of(parse_rail("3 4\n1 1 1\n2 1 4\n3 2 2 3\n4 1 3\n", "t").unwrap_err());
        assert_eq!(line, Some(3));
        let (line, _) = line_of(parse_rail(&format!("{RAIL}5\n"), "t").unwrap_err());
        assert_eq!(line, Some(6));
        let (line, _) = line_of(parse_rail("3 4\n1 1 1\n2 1 1\n3 2 2 3\n4 1\n", "t").unwrap_err());
        assert_eq!(line, Some(5));
    }

    #[test]
    fn format_names() {
        assert_eq!("rail".parse::<Format>().unwrap(), Format::Rail);
        assert!("mps".parse::<Format>().is_err());
    }
}
