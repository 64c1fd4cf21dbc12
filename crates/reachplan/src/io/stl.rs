//! The STL reader (binary and ASCII): triangle corners, no indexing, for every module that reads
//! meshes (scenes in `task`, URDF collision meshes in `robot`).

use glam::DVec3;

use crate::error::{Error, Location, Result};

/// Parses STL bytes, binary or ASCII, into triangle corners (`source` names the file in errors).
pub fn read_triangles(bytes: &[u8], source: &str) -> Result<Vec<[DVec3; 3]>> {
    let loc = || Location::file(source);
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len()) {
            return parse_binary(bytes, n, source);
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        Error::parse(loc(), "neither a binary STL (size does not match its triangle count) nor ASCII text")
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err(Error::parse(
            loc(),
            "neither a binary STL (size does not match its triangle count) nor an ASCII STL (no `solid`)",
        ));
    }
    parse_ascii(text, source)
}

fn parse_binary(bytes: &[u8], n: usize, source: &str) -> Result<Vec<[DVec3; 3]>> {
    if n == 0 {
        return Err(Error::parse(Location::file(source), "the STL has no triangles"));
    }
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as f64;
    let mut tris = Vec::with_capacity(n);
    for i in 0..n {
        let base = 84 + 50 * i + 12; // skip the facet normal
        let t: [DVec3; 3] = std::array::from_fn(|k| {
            let o = base + 12 * k;
            DVec3::new(f(o), f(o + 4), f(o + 8))
        });
        if t.iter().any(|v| !v.is_finite()) {
            return Err(Error::parse(
                Location::file(source).with_field(format!("triangle {}", i + 1)),
                "non-finite vertex",
            ));
        }
        tris.push(t);
    }
    Ok(tris)
}

fn parse_ascii(text: &str, source: &str) -> Result<Vec<[DVec3; 3]>> {
    let mut tris = Vec::new();
    let mut corners: Vec<DVec3> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let loc = || Location::file(source).at_line(i + 1);
        let mut words = line.split_whitespace();
        match words.next() {
            Some("vertex") => {
                let v: Vec<f64> = words
                    .map(|w| {
                        w.parse::<f64>().map_err(|_| Error::parse(loc(), format!("`{w}` is not a number")))
                    })
                    .collect::<Result<_>>()?;
                if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
                    return Err(Error::parse(loc(), "a vertex needs three finite coordinates"));
                }
                corners.push(DVec3::new(v[0], v[1], v[2]));
            }
            Some("endfacet") => {
                if corners.len() != 3 {
                    return Err(Error::parse(
                        loc(),
                        format!("a facet has {} vertices, not 3", corners.len()),
                    ));
                }
                tris.push([corners[0], corners[1], corners[2]]);
                corners.clear();
            }
            Some("solid" | "facet" | "outer" | "endloop" | "endsolid") | None => {}
            Some(w) => return Err(Error::parse(loc(), format!("unexpected `{w}`"))),
        }
    }
    if !corners.is_empty() {
        return Err(Error::parse(
            Location::file(source),
            "the last facet is not closed (`endfacet` missing)",
        ));
    }
    if tris.is_empty() {
        return Err(Error::parse(Location::file(source), "the STL has no triangles"));
    }
    Ok(tris)
}
