//! Readers for TSPLIB symmetric instances (`.tsp`) and tours (`.opt.tour`).
//!
//! - **`.tsp`**: a header of `KEY : VALUE` lines (split on the first `:`, both sides trimmed, so
//!   `DIMENSION: 52` and `DIMENSION : 52` both work; unknown keys are ignored), then
//!   `NODE_COORD_SECTION` and `DIMENSION` lines of `index x y` (1-based indices, each once, in
//!   any order; numbers may use scientific notation; whitespace runs anywhere), then an optional
//!   `EOF`. `TYPE` must be `TSP` and `EDGE_WEIGHT_TYPE` one of `EUC_2D`, `CEIL_2D` or `ATT`.
//! - **Distances** (integers, as TSPLIB defines them, with `nint(v) = ⌊v + 0.5⌋`):
//!   `EUC_2D` `nint(‖pᵢ − pⱼ‖)`; `CEIL_2D` `⌈‖pᵢ − pⱼ‖⌉`; `ATT` `r = √((Δx² + Δy²) / 10)`,
//!   `t = nint(r)`, `t + 1` if `t < r` else `t`.
//! - **`.tour`**: a header (`TYPE : TOUR`, optional `DIMENSION`), `TOUR_SECTION`, the 1-based
//!   nodes in order (any number per line), `-1`, then an optional `EOF`.
//!
//! A malformed file (a missing or repeated key, an unsupported type or section, a bad number, a
//! node index out of range or repeated, fewer or more nodes than `DIMENSION`) is an
//! [`Error::Parse`] naming the file, the line and, where there is one, the
//! key. The readers never panic.
//!
//! ```
//! use reachplan::sequence::tsplib;
//! use reachplan::sequence::tsp::Metric;
//!
//! let text = "NAME: tri\nTYPE : TSP\nDIMENSION:3\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n\
//!             1 0 0\n2 3.0e0 0\n3   0   4.5\nEOF\n";
//! let inst = tsplib::parse(text, "tri.tsp")?;
//! assert_eq!(inst.len(), 3);
//! assert_eq!(inst.dist(1, 2), 5.0); // nint(√(9 + 20.25)) = nint(5.41)
//! assert_eq!(inst.tour_length(&[0, 1, 2]), 3.0 + 5.0 + 5.0);
//! # Ok::<(), reachplan::Error>(())
//! ```

use std::path::Path;

use super::tsp::Metric;
use crate::error::{Error, Location, Result};
use crate::io::read_text;

/// How a TSPLIB instance turns coordinates into distances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeWeightType {
    /// Euclidean, rounded to the nearest integer (`⌊d + 0.5⌋`).
    Euc2d,
    /// Euclidean, rounded up.
    Ceil2d,
    /// Pseudo-Euclidean (the `att48` / `att532` rule).
    Att,
}

impl EdgeWeightType {
    /// The TSPLIB keyword (`EUC_2D`, `CEIL_2D`, `ATT`).
    pub fn keyword(&self) -> &'static str {
        match self {
            EdgeWeightType::Euc2d => "EUC_2D",
            EdgeWeightType::Ceil2d => "CEIL_2D",
            EdgeWeightType::Att => "ATT",
        }
    }
}

/// A TSPLIB instance with node coordinates; a [`Metric`] with the file's own rounding.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// `NAME` (empty if absent).
    pub name: String,
    /// `COMMENT` (empty if absent).
    pub comment: String,
    /// The distance rule.
    pub edge_weight_type: EdgeWeightType,
    /// The coordinates, node `i` (0-based) at `coords[i]`.
    pub coords: Vec<[f64; 2]>,
}

impl Instance {
    /// The length of the closed tour `tour` (0-based nodes).
    pub fn tour_length(&self, tour: &[usize]) -> f64 {
        let n = tour.len();
        (0..n).map(|k| self.dist(tour[k], tour[(k + 1) % n])).sum()
    }
}

fn nint(v: f64) -> f64 {
    (v + 0.5).floor()
}

impl Metric for Instance {
    fn len(&self) -> usize {
        self.coords.len()
    }
    #[inline]
    fn dist(&self, i: usize, j: usize) -> f64 {
        let (a, b) = (self.coords[i], self.coords[j]);
        let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
        match self.edge_weight_type {
            EdgeWeightType::Euc2d => nint((dx * dx + dy * dy).sqrt()),
            EdgeWeightType::Ceil2d => (dx * dx + dy * dy).sqrt().ceil(),
            EdgeWeightType::Att => {
                let r = ((dx * dx + dy * dy) / 10.0).sqrt();
                let t = nint(r);
                if t < r { t + 1.0 } else { t }
            }
        }
    }
    fn planar_points(&self) -> Option<Vec<[f64; 2]>> {
        Some(self.coords.clone())
    }
}

/// Published optimal tour lengths of the TSPLIB symmetric instances whose edge weights this
/// reader computes (`EUC_2D`, `CEIL_2D`, `ATT`; 85 instances, by size), with the files' own
/// rounding: TSPLIB95's `bestSolutions`, all proven optima.
pub const KNOWN_OPTIMA: &[(&str, u64)] = &[
    ("att48", 10628),
    ("eil51", 426),
    ("berlin52", 7542),
    ("st70", 675),
    ("eil76", 538),
    ("pr76", 108159),
    ("rat99", 1211),
    ("kroA100", 21282),
    ("kroB100", 22141),
    ("kroC100", 20749),
    ("kroD100", 21294),
    ("kroE100", 22068),
    ("rd100", 7910),
    ("eil101", 629),
    ("lin105", 14379),
    ("pr107", 44303),
    ("pr124", 59030),
    ("bier127", 118282),
    ("ch130", 6110),
    ("pr136", 96772),
    ("pr144", 58537),
    ("ch150", 6528),
    ("kroA150", 26524),
    ("kroB150", 26130),
    ("pr152", 73682),
    ("u159", 42080),
    ("rat195", 2323),
    ("d198", 15780),
    ("kroA200", 29368),
    ("kroB200", 29437),
    ("ts225", 126643),
    ("tsp225", 3916),
    ("pr226", 80369),
    ("gil262", 2378),
    ("pr264", 49135),
    ("a280", 2579),
    ("pr299", 48191),
    ("lin318", 42029),
    ("linhp318", 41345),
    ("rd400", 15281),
    ("fl417", 11861),
    ("pr439", 107217),
    ("pcb442", 50778),
    ("d493", 35002),
    ("att532", 27686),
    ("u574", 36905),
    ("rat575", 6773),
    ("p654", 34643),
    ("d657", 48912),
    ("u724", 41910),
    ("rat783", 8806),
    ("dsj1000", 18659688),
    ("dsj1000ceil", 18660188),
    ("pr1002", 259045),
    ("u1060", 224094),
    ("vm1084", 239297),
    ("pcb1173", 56892),
    ("d1291", 50801),
    ("rl1304", 252948),
    ("rl1323", 270199),
    ("nrw1379", 56638),
    ("fl1400", 20127),
    ("u1432", 152970),
    ("fl1577", 22249),
    ("d1655", 62128),
    ("vm1748", 336556),
    ("u1817", 57201),
    ("rl1889", 316536),
    ("d2103", 80450),
    ("u2152", 64253),
    ("u2319", 234256),
    ("pr2392", 378032),
    ("pcb3038", 137694),
    ("fl3795", 28772),
    ("fnl4461", 182566),
    ("rl5915", 565530),
    ("rl5934", 556045),
    ("pla7397", 23260728),
    ("rl11849", 923288),
    ("usa13509", 19982859),
    ("brd14051", 469385),
    ("d15112", 1573084),
    ("d18512", 645238),
    ("pla33810", 66048945),
    ("pla85900", 142382641),
];

/// The optimal length of a TSPLIB instance named `name`, if [`KNOWN_OPTIMA`] lists it.
pub fn known_optimum(name: &str) -> Option<f64> {
    KNOWN_OPTIMA.iter().find(|(n, _)| *n == name).map(|&(_, v)| v as f64)
}

/// Reads a `.tsp` file.
pub fn read(path: &Path) -> Result<Instance> {
    parse(&read_text(path)?, &path.display().to_string())
}

/// Reads a `.tour` file: the tour as 0-based nodes.
pub fn read_tour(path: &Path) -> Result<Vec<usize>> {
    parse_tour(&read_text(path)?, &path.display().to_string())
}

/// One `KEY : VALUE` header line, or a section keyword.
enum Line<'a> {
    Key(&'a str, &'a str),
    Section(&'a str),
}

fn header_line<'a>(line: &'a str, name: &str, ln: usize) -> Result<Line<'a>> {
    match line.split_once(':') {
        Some((k, v)) => {
            let (k, v) = (k.trim(), v.trim());
            if k.is_empty() {
                return Err(Error::parse(Location::file(name).at_line(ln), "a `:` with no key before it"));
            }
            if k.ends_with("_SECTION") && v.is_empty() { Ok(Line::Section(k)) } else { Ok(Line::Key(k, v)) }
        }
        None if line.ends_with("_SECTION") || line == "EOF" => Ok(Line::Section(line)),
        None => Err(Error::parse(
            Location::file(name).at_line(ln),
            format!("expected `KEY : VALUE` or a section keyword, found `{}`", clip(line)),
        )),
    }
}

fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

fn dimension(v: &str, loc: Location) -> Result<usize> {
    match v.parse::<usize>() {
        Ok(d) if d > 0 && d < (u32::MAX / 2) as usize => Ok(d),
        _ => Err(Error::parse(loc, format!("`{}` is not a positive node count", clip(v)))),
    }
}

/// Parses the text of a `.tsp` file; `name` is used in error messages.
pub fn parse(text: &str, name: &str) -> Result<Instance> {
    let at = |ln: usize| Location::file(name).at_line(ln);
    let mut inst_name = None;
    let mut comment = String::new();
    let mut seen_keys: Vec<&str> = Vec::new();
    let mut dim: Option<usize> = None;
    let mut ewt: Option<EdgeWeightType> = None;
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l.trim()));
    let mut section_line = None;
    for (ln, line) in lines.by_ref() {
        if line.is_empty() {
            continue;
        }
        match header_line(line, name, ln)? {
            Line::Section("NODE_COORD_SECTION") => {
                section_line = Some(ln);
                break;
            }
            Line::Section("EOF") => {
                return Err(Error::parse(at(ln), "EOF before NODE_COORD_SECTION"));
            }
            Line::Section(s) => {
                return Err(Error::parse(
                    at(ln),
                    format!("section `{}` is not supported (only NODE_COORD_SECTION)", clip(s)),
                ));
            }
            Line::Key(k, v) => {
                let loc = at(ln).with_field(k);
                if ["NAME", "TYPE", "DIMENSION", "EDGE_WEIGHT_TYPE"].contains(&k) {
                    if seen_keys.contains(&k) {
                        return Err(Error::parse(loc, "key given twice"));
                    }
                    seen_keys.push(k);
                }
                match k {
                    "NAME" => inst_name = Some(v.to_string()),
                    "COMMENT" => {
                        if !comment.is_empty() {
                            comment.push('\n');
                        }
                        comment.push_str(v);
                    }
                    "TYPE" if v != "TSP" => {
                        return Err(Error::parse(loc, format!("type `{}`: only TSP is supported", clip(v))));
                    }
                    "DIMENSION" => dim = Some(dimension(v, loc)?),
                    "EDGE_WEIGHT_TYPE" => {
                        let t = match v {
                            "EUC_2D" => EdgeWeightType::Euc2d,
                            "CEIL_2D" => EdgeWeightType::Ceil2d,
                            "ATT" => EdgeWeightType::Att,
                            _ => {
                                return Err(Error::parse(
                                    loc,
                                    format!("`{}` is not supported (EUC_2D, CEIL_2D or ATT)", clip(v)),
                                ));
                            }
                        };
                        ewt = Some(t);
                    }
                    _ => {} // NODE_COORD_TYPE, DISPLAY_DATA_TYPE, …: nothing to do
                }
            }
        }
    }
    let last_line = text.lines().count().max(1);
    let Some(section_line) = section_line else {
        return Err(Error::parse(at(last_line), "no NODE_COORD_SECTION"));
    };
    let Some(n) = dim else {
        return Err(Error::parse(at(section_line).with_field("DIMENSION"), "missing before the coordinates"));
    };
    let Some(edge_weight_type) = ewt else {
        return Err(Error::parse(
            at(section_line).with_field("EDGE_WEIGHT_TYPE"),
            "missing before the coordinates",
        ));
    };
    // Every node takes a line of its own: a DIMENSION larger than the lines left is an error
    // before anything is allocated for it.
    let lines_left = text.lines().count().saturating_sub(section_line);
    if n > lines_left {
        return Err(Error::parse(
            at(section_line).with_field("DIMENSION"),
            format!("DIMENSION is {n}, but only {lines_left} lines follow NODE_COORD_SECTION"),
        ));
    }
    let mut coords = vec![[f64::NAN; 2]; n];
    let mut seen = vec![false; n];
    let mut count = 0usize;
    for (ln, line) in lines {
        if line.is_empty() {
            continue;
        }
        if line == "EOF" {
            break;
        }
        let mut it = line.split_whitespace();
        let (Some(i), Some(x), Some(y), None) = (it.next(), it.next(), it.next(), it.next()) else {
            return Err(Error::parse(at(ln), format!("expected `index x y`, found `{}`", clip(line))));
        };
        let i = match i.parse::<usize>() {
            Ok(i) if (1..=n).contains(&i) => i,
            _ => {
                return Err(Error::parse(at(ln), format!("node index `{}` is not in 1..={n}", clip(i))));
            }
        };
        let num = |s: &str, what: &str| match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => {
                Err(Error::parse(at(ln), format!("{what} `{}` of node {i} is not a finite number", clip(s))))
            }
        };
        let (x, y) = (num(x, "x")?, num(y, "y")?);
        if std::mem::replace(&mut seen[i - 1], true) {
            return Err(Error::parse(at(ln), format!("node {i} is given twice")));
        }
        coords[i - 1] = [x, y];
        count += 1;
    }
    if count != n {
        let missing =
            seen.iter().position(|s| !s).map_or(String::new(), |k| format!(" (node {} missing)", k + 1));
        return Err(Error::parse(
            at(last_line).with_field("DIMENSION"),
            format!("{count} nodes read, but DIMENSION is {n}{missing}"),
        ));
    }
    Ok(Instance { name: inst_name.unwrap_or_default(), comment, edge_weight_type, coords })
}

/// Parses the text of a `.tour` file into 0-based nodes; `name` is used in error messages.
pub fn parse_tour(text: &str, name: &str) -> Result<Vec<usize>> {
    let at = |ln: usize| Location::file(name).at_line(ln);
    let mut dim: Option<usize> = None;
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l.trim()));
    let mut section = false;
    for (ln, line) in lines.by_ref() {
        if line.is_empty() {
            continue;
        }
        match header_line(line, name, ln)? {
            Line::Section("TOUR_SECTION") => {
                section = true;
                break;
            }
            Line::Section(s) => {
                return Err(Error::parse(at(ln), format!("`{}` before TOUR_SECTION", clip(s))));
            }
            Line::Key("TYPE", v) if v != "TOUR" => {
                return Err(Error::parse(at(ln).with_field("TYPE"), format!("`{}`: expected TOUR", clip(v))));
            }
            Line::Key("DIMENSION", v) => {
                if dim.replace(dimension(v, at(ln).with_field("DIMENSION"))?).is_some() {
                    return Err(Error::parse(at(ln).with_field("DIMENSION"), "key given twice"));
                }
            }
            Line::Key(..) => {}
        }
    }
    let last_line = text.lines().count().max(1);
    if !section {
        return Err(Error::parse(at(last_line), "no TOUR_SECTION"));
    }
    let mut tour = Vec::new();
    // A set, not a `DIMENSION`-long table, so a huge DIMENSION or node number allocates nothing.
    let mut seen = std::collections::HashSet::new();
    let mut largest = 0usize;
    let mut ended = false;
    for (ln, line) in lines {
        if line.is_empty() {
            continue;
        }
        if ended {
            if line == "EOF" {
                break;
            }
            return Err(Error::parse(at(ln), format!("`{}` after the closing -1", clip(line))));
        }
        for tok in line.split_whitespace() {
            if ended {
                return Err(Error::parse(at(ln), format!("`{}` after the closing -1", clip(tok))));
            }
            if tok == "-1" {
                ended = true;
                continue;
            }
            if tok == "EOF" {
                return Err(Error::parse(at(ln), "EOF before the closing -1"));
            }
            let v = match tok.parse::<usize>() {
                Ok(v) if v >= 1 && dim.is_none_or(|d| v <= d) && v < (u32::MAX / 2) as usize => v,
                _ => {
                    let range = dim.map_or("≥ 1".to_string(), |d| format!("in 1..={d}"));
                    return Err(Error::parse(at(ln), format!("tour node `{}` is not {range}", clip(tok))));
                }
            };
            largest = largest.max(v);
            if !seen.insert(v) {
                return Err(Error::parse(at(ln), format!("node {v} is visited twice")));
            }
            tour.push(v - 1);
        }
    }
    if !ended {
        return Err(Error::parse(at(last_line), "the tour does not end with -1"));
    }
    let n = dim.unwrap_or(tour.len());
    // Distinct nodes, as many as `n`, none above `n`: a permutation of 1..=n.
    if tour.len() != n || largest > n {
        return Err(Error::parse(
            at(last_line).with_field("DIMENSION"),
            format!("the tour visits {} nodes, not every one of 1..={n}", tour.len()),
        ));
    }
    Ok(tour)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "NAME : t\nCOMMENT : a: b\nTYPE: TSP\nDIMENSION : 4\nEDGE_WEIGHT_TYPE :EUC_2D\n\
                        NODE_COORD_SECTION\n1 0 0\n 2   1.0e1   0 \n3 10 10\n4 0 10\nEOF\n";

    fn err(text: &str) -> String {
        parse(text, "f.tsp").unwrap_err().to_string()
    }

    #[test]
    fn parses_a_good_file() {
        let i = parse(GOOD, "f.tsp").unwrap();
        assert_eq!(i.name, "t");
        assert_eq!(i.comment, "a: b");
        assert_eq!(i.coords[1], [10.0, 0.0]);
        assert_eq!(i.tour_length(&[0, 1, 2, 3]), 40.0);
        // No EOF line is fine.
        assert_eq!(parse(GOOD.trim_end_matches("EOF\n"), "f.tsp").unwrap(), i);
    }

    #[test]
    fn rounding_rules() {
        let mut i = parse(GOOD, "f.tsp").unwrap();
        i.coords = vec![[0.0, 0.0], [1.5, 0.0], [2.5, 0.0], [3.0, 4.0]];
        assert_eq!(i.dist(0, 1), 2.0); // 1.5 rounds up
        assert_eq!(i.dist(1, 2), 1.0);
        i.edge_weight_type = EdgeWeightType::Ceil2d;
        assert_eq!(i.dist(0, 1), 2.0);
        assert_eq!(i.dist(0, 3), 5.0);
        i.edge_weight_type = EdgeWeightType::Att;
        // r = √(25 / 10) = 1.58 → t = 2 ≥ r → 2; r = √(2.25 / 10) = 0.47 → t = 0 < r → 1.
        assert_eq!(i.dist(0, 3), 2.0);
        assert_eq!(i.dist(0, 1), 1.0);
    }

    #[test]
    fn malformed_files_name_the_line() {
        let cases: Vec<(String, &str)> = vec![
            (GOOD.replace("DIMENSION : 4", "DIMENSION : 5"), "f.tsp:11: field `DIMENSION`: 4 nodes read"),
            (GOOD.replace("DIMENSION : 4", "DIMENSION : 3"), "f.tsp:10: node index `4` is not in 1..=3"),
            (GOOD.replace("DIMENSION : 4", "DIMENSION : four"), "f.tsp:4: field `DIMENSION`"),
            (GOOD.replace("DIMENSION : 4\n", ""), "field `DIMENSION`: missing"),
            (GOOD.replace("EUC_2D", "GEO"), "f.tsp:5: field `EDGE_WEIGHT_TYPE`: `GEO` is not supported"),
            (GOOD.replace("TYPE: TSP", "TYPE: ATSP"), "f.tsp:3: field `TYPE`"),
            (GOOD.replace("3 10 10", "3 10"), "f.tsp:9: expected `index x y`"),
            (GOOD.replace("3 10 10", "3 10 10 1"), "f.tsp:9: expected `index x y`"),
            (GOOD.replace("3 10 10", "3 1x 10"), "f.tsp:9: x `1x` of node 3"),
            (GOOD.replace("3 10 10", "3 10 nan"), "f.tsp:9: y `nan` of node 3"),
            (GOOD.replace("3 10 10", "2 10 10"), "f.tsp:9: node 2 is given twice"),
            (GOOD.replace("3 10 10", "-3 10 10"), "f.tsp:9: node index `-3`"),
            (
                GOOD.replace("NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION"),
                "f.tsp:6: section `EDGE_WEIGHT_SECTION`",
            ),
            (GOOD.replace("NAME : t", "NAME t"), "f.tsp:1: expected `KEY : VALUE`"),
            (GOOD.replace("EDGE_", "DIMENSION : 4\nEDGE_"), "f.tsp:5: field `DIMENSION`: key given twice"),
            ("".to_string(), "f.tsp:1: no NODE_COORD_SECTION"),
            (GOOD.replace("EOF", "5 1 1"), "f.tsp:11: node index `5`"),
        ];
        for (text, want) in cases {
            let e = err(&text);
            assert!(e.contains(want), "got `{e}`, want `{want}`");
        }
    }

    #[test]
    fn tours() {
        let t = "NAME : x.tour\nTYPE : TOUR\nDIMENSION : 5\nTOUR_SECTION\n1 3\n  2\n5 4 -1\nEOF\n";
        assert_eq!(parse_tour(t, "x.tour").unwrap(), vec![0, 2, 1, 4, 3]);
        let bad = |s: String, want: &str| {
            let e = parse_tour(&s, "x.tour").unwrap_err().to_string();
            assert!(e.contains(want), "got `{e}`, want `{want}`");
        };
        bad(t.replace("5 4 -1", "5 -1"), "x.tour:8: field `DIMENSION`: the tour visits 4 nodes");
        bad(t.replace("5 4 -1", "5 4"), "x.tour:8: EOF before the closing -1");
        bad(t.replace("5 4 -1\nEOF\n", "5 4"), "x.tour:7: the tour does not end with -1");
        bad(t.replace("5 4 -1", "5 4 6 -1"), "x.tour:7: tour node `6` is not in 1..=5");
        bad(t.replace("  2", "  3"), "x.tour:6: node 3 is visited twice");
        bad(t.replace("5 4 -1", "5 4 -1 2"), "x.tour:7: `2` after the closing -1");
        bad(t.replace("TOUR_SECTION", "TOUR_SECTON"), "x.tour:4: expected `KEY : VALUE`");
        bad(t.replace("TYPE : TOUR", "TYPE : TSP"), "x.tour:2: field `TYPE`");
    }

    #[test]
    fn huge_dimensions_are_errors_not_allocations() {
        let e = err(&GOOD.replace("DIMENSION : 4", "DIMENSION : 2000000000"));
        assert!(e.contains("DIMENSION is 2000000000, but only 5 lines follow"), "{e}");
        // A tour names its nodes; a large DIMENSION or node number reserves nothing.
        let t = "TYPE : TOUR\nDIMENSION : 2000000000\nTOUR_SECTION\n1 2 -1\n";
        assert!(parse_tour(t, "x.tour").unwrap_err().to_string().contains("visits 2 nodes"));
        let t = "TYPE : TOUR\nTOUR_SECTION\n2000000000 -1\n";
        assert!(parse_tour(t, "x.tour").unwrap_err().to_string().contains("not every one of 1..=1"));
    }
}
