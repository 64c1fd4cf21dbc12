//! 5-D targets: a point plus a unit approach direction (the roll about it is free), and their
//! CSV / JSON readers.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Location, Result};
use crate::robot::transform::unit_vector;

/// One 5-D target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Unique name.
    pub name: String,
    /// Position in the world frame, m.
    pub position: DVec3,
    /// Unit approach direction of the tool (pointing into the surface).
    pub direction: DVec3,
}

impl Target {
    /// Polar angle of the direction from +z, radians in [0, π].
    pub fn polar(&self) -> f64 {
        self.direction.z.clamp(-1.0, 1.0).acos()
    }

    /// Azimuth of the direction in the xy-plane from +x, radians in (−π, π]; `None` for a
    /// (numerically) vertical direction, which any base yaw serves alike.
    pub fn azimuth(&self) -> Option<f64> {
        let h = self.direction.truncate();
        (h.length() > 1e-9).then(|| h.y.atan2(h.x))
    }
}

/// The direction with a polar angle from +z and an azimuth from +x (radians).
pub fn direction_from_angles(polar: f64, azimuth: f64) -> DVec3 {
    let (sp, cp) = polar.sin_cos();
    let (sa, ca) = azimuth.sin_cos();
    DVec3::new(sp * ca, sp * sa, cp)
}

/// The known CSV columns.
pub const CSV_COLUMNS: [&str; 12] =
    ["name", "x", "y", "z", "dx", "dy", "dz", "nx", "ny", "nz", "polar_deg", "azimuth_deg"];

/// Reads targets from a file: `.json` as JSON, anything else as CSV.
pub fn load(path: &Path) -> Result<Vec<Target>> {
    let text = crate::io::read_text(path)?;
    let source = path.display().to_string();
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
        parse_json(&text, &source)
    } else {
        parse_csv(&text, &source)
    }
}

/// Parses header-driven CSV: `x,y,z` and one of `dx,dy,dz` (approach), `nx,ny,nz` (surface
/// normal; approach = −normal) or `polar_deg,azimuth_deg`; optional `name`. Where several are
/// given, they must agree within 0.01°. Directions are normalised; a zero or non-finite value
/// is an error naming the line and column.
pub fn parse_csv(text: &str, source: &str) -> Result<Vec<Target>> {
    let mut rdr =
        csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
    let loc = || Location::file(source);
    let headers = rdr.headers().map_err(|e| csv_error(e, source))?.clone();
    if headers.is_empty() || headers.iter().all(|h| h.is_empty()) {
        return Err(Error::parse(
            loc().at_line(1),
            "the file is empty: expected a header line such as `name,x,y,z,dx,dy,dz`",
        ));
    }
    let mut col: HashMap<&str, usize> = HashMap::new();
    for (i, h) in headers.iter().enumerate() {
        let key = h.to_ascii_lowercase();
        let Some(&known) = CSV_COLUMNS.iter().find(|c| **c == key) else {
            return Err(Error::parse(
                loc().at_line(1).with_field(h),
                format!("unknown column (known: {})", CSV_COLUMNS.join(", ")),
            ));
        };
        if col.insert(known, i).is_some() {
            return Err(Error::parse(loc().at_line(1).with_field(h), "column given twice"));
        }
    }
    for c in ["x", "y", "z"] {
        if !col.contains_key(c) {
            return Err(Error::parse(loc().at_line(1).with_field(c), "missing column"));
        }
    }
    let group = |names: [&str; 3]| -> Result<Option<[usize; 3]>> {
        let present: Vec<_> = names.iter().filter(|n| col.contains_key(**n)).collect();
        match present.len() {
            0 => Ok(None),
            3 => Ok(Some(names.map(|n| col[n]))),
            _ => {
                let missing = names.iter().find(|n| !col.contains_key(**n)).copied().unwrap_or_default();
                Err(Error::parse(loc().at_line(1).with_field(missing), "missing column"))
            }
        }
    };
    let d_cols = group(["dx", "dy", "dz"])?;
    let n_cols = group(["nx", "ny", "nz"])?;
    let a_cols = match (col.get("polar_deg"), col.get("azimuth_deg")) {
        (Some(&p), Some(&a)) => Some([p, a]),
        (None, None) => None,
        (Some(_), None) => {
            return Err(Error::parse(loc().at_line(1).with_field("azimuth_deg"), "missing column"));
        }
        (None, Some(_)) => {
            return Err(Error::parse(loc().at_line(1).with_field("polar_deg"), "missing column"));
        }
    };
    if d_cols.is_none() && n_cols.is_none() && a_cols.is_none() {
        return Err(Error::parse(
            loc().at_line(1),
            "no direction columns: give `dx,dy,dz`, `nx,ny,nz` or `polar_deg,azimuth_deg`",
        ));
    }
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(e, source))?;
        let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
        let num = |c: usize| -> Result<f64> {
            let s = rec.get(c).unwrap_or("");
            let v: f64 = s.parse().map_err(|_| {
                Error::parse(loc().at_line(line).with_field(&headers[c]), format!("`{s}` is not a number"))
            })?;
            if !v.is_finite() {
                return Err(Error::parse(
                    loc().at_line(line).with_field(&headers[c]),
                    format!("`{s}` is not finite"),
                ));
            }
            Ok(v)
        };
        let vec3 = |c: [usize; 3]| -> Result<DVec3> { Ok(DVec3::new(num(c[0])?, num(c[1])?, num(c[2])?)) };
        let position = vec3([col["x"], col["y"], col["z"]])?;
        let unit = |v: DVec3, c: usize| -> Result<DVec3> {
            unit_vector(v, 1e-12).ok_or_else(|| {
                Error::parse(loc().at_line(line).with_field(headers[c].to_string()), "the direction is zero")
            })
        };
        let mut candidates: Vec<(DVec3, usize)> = Vec::new();
        if let Some(c) = d_cols {
            candidates.push((unit(vec3(c)?, c[0])?, c[0]));
        }
        if let Some(c) = n_cols {
            candidates.push((-unit(vec3(c)?, c[0])?, c[0]));
        }
        if let Some([p, a]) = a_cols {
            candidates.push((direction_from_angles(num(p)?.to_radians(), num(a)?.to_radians()), p));
        }
        let (direction, _) = candidates[0];
        for &(other, c) in &candidates[1..] {
            if other.angle_between(direction) > 0.01f64.to_radians() {
                return Err(Error::parse(
                    loc().at_line(line).with_field(&headers[c]),
                    format!(
                        "disagrees with the first direction columns by {:.3}°",
                        other.angle_between(direction).to_degrees()
                    ),
                ));
            }
        }
        let name = match col.get("name") {
            Some(&c) if !rec.get(c).unwrap_or("").is_empty() => rec.get(c).unwrap_or("").to_string(),
            Some(&c) => return Err(Error::parse(loc().at_line(line).with_field(&headers[c]), "empty name")),
            None => format!("t{:04}", out.len() + 1),
        };
        out.push((line, Target { name, position, direction }));
    }
    finish(out, source)
}

/// Targets from rows `[x, y, z, dx, dy, dz]` (an array a program holds; the Python package's
/// `targets=`), named `names` or `t0001`, `t0002`, …. The checks are the files' own: finite
/// numbers, a non-zero direction (normalised), unique names; an error names `source`, the row
/// (from 0) and the field.
pub fn from_rows(rows: &[[f64; 6]], names: Option<&[String]>, source: &str) -> Result<Vec<Target>> {
    const FIELDS: [&str; 6] = ["x", "y", "z", "dx", "dy", "dz"];
    if let Some(n) = names
        && n.len() != rows.len()
    {
        return Err(Error::parse(
            Location::file(source).with_field("names"),
            format!("{} names for {} rows", n.len(), rows.len()),
        ));
    }
    let mut out = Vec::with_capacity(rows.len());
    for (i, r) in rows.iter().enumerate() {
        let at = |field: &str| Location::file(format!("{source} row {i}")).with_field(field);
        if let Some(c) = r.iter().position(|v| !v.is_finite()) {
            return Err(Error::parse(at(FIELDS[c]), format!("`{}` is not finite", r[c])));
        }
        let direction = unit_vector(DVec3::new(r[3], r[4], r[5]), 1e-12)
            .ok_or_else(|| Error::parse(at("dx"), "the direction is zero"))?;
        let name = match names {
            Some(n) if n[i].is_empty() => return Err(Error::parse(at("name"), "empty name")),
            Some(n) => n[i].clone(),
            None => format!("t{:04}", i + 1),
        };
        out.push((i, Target { name, position: DVec3::new(r[0], r[1], r[2]), direction }));
    }
    finish(out, source)
}

fn csv_error(e: csv::Error, source: &str) -> Error {
    let line = e.position().map(|p| p.line() as usize);
    let mut l = Location::file(source);
    l.line = line;
    let msg = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("the row has {len} fields, the header {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "the file is not valid UTF-8".to_string(),
        _ => e.to_string(),
    };
    Error::parse(l, msg)
}

/// Rejects an empty list and duplicate names.
fn finish(rows: Vec<(usize, Target)>, source: &str) -> Result<Vec<Target>> {
    if rows.is_empty() {
        return Err(Error::parse(Location::file(source), "no targets"));
    }
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for (line, t) in &rows {
        if let Some(first) = seen.insert(t.name.as_str(), *line) {
            return Err(Error::parse(
                Location::file(source).at_line(*line).with_field("name"),
                format!("duplicate target name `{}` (first on line {first})", t.name),
            ));
        }
    }
    Ok(rows.into_iter().map(|(_, t)| t).collect())
}

/// The wrapped form; other top-level keys of the plan file (`format`, `robot`, …) are ignored so
/// that a plan file reads back as targets.
#[derive(Deserialize)]
struct JsonTargets {
    targets: Vec<JsonTarget>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonTarget {
    name: Option<String>,
    position: [f64; 3],
    direction: Option<[f64; 3]>,
    normal: Option<[f64; 3]>,
}

/// Parses `{"targets": [{"name", "position": [x, y, z], "direction": [dx, dy, dz]}]}` (the plan
/// file's form) or a bare array of such objects; `"normal"` may replace `"direction"`.
pub fn parse_json(text: &str, source: &str) -> Result<Vec<Target>> {
    let err = |e| crate::io::json_error(e, source);
    // The first non-blank character tells the form, so that an error is about that form.
    let list = if text.trim_start().starts_with('[') {
        serde_json::from_str::<Vec<JsonTarget>>(text).map_err(err)?
    } else {
        serde_json::from_str::<JsonTargets>(text).map_err(err)?.targets
    };
    let mut out = Vec::with_capacity(list.len());
    for (i, t) in list.into_iter().enumerate() {
        let field = |f: &str| Location::file(source).with_field(format!("targets[{i}].{f}"));
        let p = DVec3::from_array(t.position);
        if !p.is_finite() {
            return Err(Error::parse(field("position"), "values must be finite"));
        }
        let (d, key) = match (t.direction, t.normal) {
            (Some(d), None) => (DVec3::from_array(d), "direction"),
            (None, Some(n)) => (-DVec3::from_array(n), "normal"),
            _ => return Err(Error::parse(field("direction"), "give exactly one of `direction` or `normal`")),
        };
        let Some(direction) = unit_vector(d, 1e-12) else {
            return Err(Error::parse(field(key), "the direction is zero or not finite"));
        };
        let name = t.name.unwrap_or_else(|| format!("t{:04}", i + 1));
        out.push((i + 1, Target { name, position: p, direction }));
    }
    finish(out, source)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_with_normals_negates_them() {
        let t = parse_csv("x,y,z,nx,ny,nz\n0,0,1,0,0,2\n", "t.csv").unwrap();
        assert_eq!(t[0].direction, DVec3::new(0.0, 0.0, -1.0));
        assert_eq!(t[0].name, "t0001");
        assert_eq!(t[0].azimuth(), None);
    }

    #[test]
    fn csv_with_angles() {
        let t = parse_csv("name,x,y,z,polar_deg,azimuth_deg\na,0,0,1,90,90\n", "t.csv").unwrap();
        assert!((t[0].direction - DVec3::Y).length() < 1e-12);
        assert!((t[0].azimuth().unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    fn err(text: &str) -> String {
        parse_csv(text, "t.csv").unwrap_err().to_string()
    }

    #[test]
    fn csv_errors_name_line_and_column() {
        assert_eq!(err("x,y,z,dx,dy,dz\n0,0,1,0,0,0\n"), "t.csv:2: field `dx`: the direction is zero");
        assert_eq!(
            err("x,y,z,dx,dy,dz\n0,0,1,0,0,1\n0,NaN,1,0,0,1\n"),
            "t.csv:3: field `y`: `NaN` is not finite"
        );
        assert_eq!(err("x,y,z,dx,dy,dz\n0,0,1,0,0,abc\n"), "t.csv:2: field `dz`: `abc` is not a number");
        assert!(err("x,y,z,dx,dy\n").contains("field `dz`: missing column"));
        assert!(err("x,y,z,dx,dy,dz,w\n").contains("field `w`: unknown column"));
        assert!(err("x,y,z\n0,0,0\n").contains("no direction columns"));
        assert!(err("x,y,z,dx,dy,dz\n0,0,1,0,0\n").starts_with("t.csv:2: the row has 5 fields"));
        assert_eq!(
            err(""),
            "t.csv:1: the file is empty: expected a header line such as `name,x,y,z,dx,dy,dz`"
        );
        assert_eq!(err("x,y,z,dx,dy,dz\n"), "t.csv: no targets");
        assert!(
            err("name,x,y,z,dx,dy,dz\na,0,0,0,1,0,0\na,1,0,0,1,0,0\n")
                .contains("t.csv:3: field `name`: duplicate")
        );
        assert!(err("x,y,z,dx,dy,dz,polar_deg,azimuth_deg\n0,0,0,1,0,0,45,0\n").contains("disagrees"));
    }

    #[test]
    fn json_forms() {
        let a = parse_json(r#"{"targets":[{"name":"a","position":[1,2,3],"direction":[0,0,-2]}]}"#, "t.json")
            .unwrap();
        let b = parse_json(r#"[{"position":[1,2,3],"normal":[0,0,1]}]"#, "t.json").unwrap();
        assert_eq!(a[0].direction, b[0].direction);
        let e = parse_json(r#"[{"position":[1,2,3],"direction":[0,0,0]}]"#, "t.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.json: field `targets[0].direction`: the direction is zero or not finite"
        );
        assert!(parse_json("[", "t.json").unwrap_err().to_string().starts_with("t.json:1:"));
        let e = parse_json(
            "{\"targets\": [\n{\"position\": [1, 2, 3], \"normal\": [0, 0, 1], \"colour\": 1}]}",
            "t.json",
        );
        assert_eq!(
            e.unwrap_err().to_string(),
            "t.json:2: unknown field `colour`, expected one of `name`, `position`, `direction`, `normal` (column 53)"
        );
        assert!(parse_json("{}", "t.json").unwrap_err().to_string().contains("missing field `targets`"));
        // Directions too long to square in f64 still normalise (they came out zero before).
        let t = parse_json(r#"[{"position":[0,0,0],"direction":[1e300,0,1e300]}]"#, "t.json").unwrap();
        assert!((t[0].direction - DVec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-12);
        let t = parse_csv("x,y,z,dx,dy,dz\n0,0,0,0,-1e300,0\n", "t.csv").unwrap();
        assert_eq!(t[0].direction, DVec3::NEG_Y);
    }
}
