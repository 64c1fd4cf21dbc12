//! Signed distance of a point to a workpiece given as plain vertex and triangle arrays.
//!
//! The magnitude is the distance to the nearest triangle (brute force over all triangles:
//! the workpieces here have about a thousand). The sign (negative = inside / below the
//! surface) depends on the mesh:
//!
//! - **Closed** (every edge shared by exactly two triangles, each direction once: the built-in
//!   wing is, see the tests): inside by ray parity, the majority of three rays in fixed generic
//!   directions (one ray may graze an edge; three rarely all do).
//! - **Open** (a sheet, such as the one the tests build through the panel's targets): the side
//!   of the angle-weighted pseudo-normal of the nearest feature (face, edge or vertex;
//!   Bærentzen & Aanæs 2005), with the front given by the triangles' counter-clockwise winding.
//!   A point whose nearest feature lies on the sheet's boundary is outside: past its edges the
//!   sheet says nothing.

use std::collections::{HashMap, HashSet};

use reachplan::glam::DVec3;

/// Which part of a triangle is nearest a point: one of its corners, edges or its face.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Feature {
    Corner(usize),
    /// Edge from corner `i` to corner `(i + 1) % 3`.
    Edge(usize),
    Face,
}

/// The point of triangle `abc` nearest `p`, and the feature it lies on (Ericson, *Real-Time
/// Collision Detection*, 5.1.5).
fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Corner(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Corner(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Corner(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))), Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
}

/// Distance `t > 0` along the ray `o + t·d` to triangle `abc`, if it hits (Möller–Trumbore).
fn ray_hits(o: DVec3, d: DVec3, a: DVec3, b: DVec3, c: DVec3) -> bool {
    let (e1, e2) = (b - a, c - a);
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-15 {
        return false;
    }
    let s = o - a;
    let u = s.dot(h) / det;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = s.cross(e1);
    let v = d.dot(qv) / det;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    e2.dot(qv) / det > 1e-12
}

fn edge_key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The nearest point of the surface to a query point.
#[derive(Debug, Clone, Copy)]
pub struct Nearest {
    /// Signed distance, m: negative inside the workpiece (closed) / behind the sheet (open).
    pub distance: f64,
    /// The nearest surface point.
    pub point: DVec3,
    /// Its triangle.
    pub triangle: usize,
}

/// A triangle mesh prepared for signed-distance queries.
#[derive(Debug, Clone)]
pub struct Surface {
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    face_normals: Vec<DVec3>,
    vertex_normals: Vec<DVec3>,
    edge_normals: HashMap<(u32, u32), DVec3>,
    boundary_edges: HashSet<(u32, u32)>,
    boundary_vertices: Vec<bool>,
    closed: bool,
    lo: DVec3,
    hi: DVec3,
}

impl Surface {
    /// A surface from vertices and counter-clockwise (seen from outside / the front) triangles.
    pub fn new(vertices: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let v = |i: u32| vertices[i as usize];
        let mut face_normals = Vec::with_capacity(triangles.len());
        let mut vertex_normals = vec![DVec3::ZERO; vertices.len()];
        let mut edge_normals: HashMap<(u32, u32), DVec3> = HashMap::new();
        let mut edge_uses: HashMap<(u32, u32), usize> = HashMap::new();
        let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
        for t in triangles {
            let n = (v(t[1]) - v(t[0])).cross(v(t[2]) - v(t[0])).normalize_or_zero();
            face_normals.push(n);
            for i in 0..3 {
                let (a, b, c) = (t[i], t[(i + 1) % 3], t[(i + 2) % 3]);
                let (e1, e2) = ((v(b) - v(a)).normalize_or_zero(), (v(c) - v(a)).normalize_or_zero());
                vertex_normals[a as usize] += e1.dot(e2).clamp(-1.0, 1.0).acos() * n;
                *edge_normals.entry(edge_key(a, b)).or_default() += n;
                *edge_uses.entry(edge_key(a, b)).or_default() += 1;
                *directed.entry((a, b)).or_default() += 1;
            }
        }
        let closed = edge_uses.values().all(|&u| u == 2) && directed.values().all(|&u| u == 1);
        let mut boundary_vertices = vec![false; vertices.len()];
        let mut boundary_edges = HashSet::new();
        for (&(a, b), &u) in &edge_uses {
            if u == 1 {
                boundary_vertices[a as usize] = true;
                boundary_vertices[b as usize] = true;
                boundary_edges.insert((a, b));
            }
        }
        let lo = vertices.iter().copied().fold(DVec3::INFINITY, DVec3::min);
        let hi = vertices.iter().copied().fold(DVec3::NEG_INFINITY, DVec3::max);
        Self {
            vertices: vertices.to_vec(),
            triangles: triangles.to_vec(),
            face_normals,
            vertex_normals,
            edge_normals,
            boundary_edges,
            boundary_vertices,
            closed,
            lo,
            hi,
        }
    }

    /// Whether every edge joins exactly two triangles, once in each direction.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    fn corner(&self, t: usize, i: usize) -> DVec3 {
        self.vertices[self.triangles[t][i] as usize]
    }

    /// The squared distance to the nearest surface point, the point, its triangle and feature.
    fn closest(&self, p: DVec3) -> (f64, DVec3, usize, Feature) {
        let mut best = (f64::INFINITY, DVec3::ZERO, 0, Feature::Face);
        for t in 0..self.triangles.len() {
            let (c, f) = closest_on_triangle(p, self.corner(t, 0), self.corner(t, 1), self.corner(t, 2));
            let d2 = (p - c).length_squared();
            if d2 < best.0 {
                best = (d2, c, t, f);
            }
        }
        best
    }

    /// The nearest surface point and the signed distance of `p`.
    pub fn nearest(&self, p: DVec3) -> Nearest {
        let (d2, point, triangle, feature) = self.closest(p);
        let inside = if self.closed { self.contains(p) } else { self.behind(p, point, triangle, feature) };
        let d = d2.sqrt();
        Nearest { distance: if inside { -d } else { d }, point, triangle }
    }

    /// The signed distance of `p`, m (negative inside).
    pub fn signed_distance(&self, p: DVec3) -> f64 {
        self.nearest(p).distance
    }

    /// Whether `p` is inside a closed mesh: the majority of three rays' crossing parities.
    pub fn contains(&self, p: DVec3) -> bool {
        if p.cmplt(self.lo).any() || p.cmpgt(self.hi).any() {
            return false;
        }
        const RAYS: [[f64; 3]; 3] =
            [[0.5773, 0.3141, 0.7536], [-0.6213, 0.7072, -0.3377], [0.1234, -0.9021, 0.4132]];
        let odd = RAYS
            .iter()
            .filter(|d| {
                let d = DVec3::from_array(**d).normalize();
                let hits = (0..self.triangles.len())
                    .filter(|&t| ray_hits(p, d, self.corner(t, 0), self.corner(t, 1), self.corner(t, 2)))
                    .count();
                hits % 2 == 1
            })
            .count();
        odd >= 2
    }

    /// Whether `p` is inside by the pseudo-normal of its nearest feature (the open-mesh rule,
    /// also valid on a closed mesh: the tests compare it with [`Self::contains`]).
    pub fn inside_by_pseudo_normal(&self, p: DVec3) -> bool {
        let (_, c, t, f) = self.closest(p);
        self.behind(p, c, t, f)
    }

    /// The unit normal of triangle `t` (outward / to the front).
    pub fn normal(&self, t: usize) -> DVec3 {
        self.face_normals[t]
    }

    /// Whether `p` lies behind an open sheet at its nearest point `c` on `feature` of triangle `t`.
    fn behind(&self, p: DVec3, c: DVec3, t: usize, feature: Feature) -> bool {
        let tri = self.triangles[t];
        let n = match feature {
            Feature::Face => self.face_normals[t],
            Feature::Edge(i) => {
                let key = edge_key(tri[i], tri[(i + 1) % 3]);
                if self.boundary_edges.contains(&key) {
                    return false;
                }
                self.edge_normals[&key]
            }
            Feature::Corner(i) => {
                if self.boundary_vertices[tri[i] as usize] {
                    return false;
                }
                self.vertex_normals[tri[i] as usize]
            }
        };
        (p - c).dot(n) < 0.0
    }
}

/// An open sheet through a grid of points (`points[c * rows + r]`, column-major like the panel's
/// targets; a last partial column is left out), each quad split in two, each triangle wound so
/// its normal points along `front` of its first corner.
pub fn grid_sheet(
    points: &[DVec3],
    rows: usize,
    front: impl Fn(usize) -> DVec3,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let cols = points.len() / rows;
    let id = |c: usize, r: usize| (c * rows + r) as u32;
    let mut tris = Vec::new();
    for c in 0..cols.saturating_sub(1) {
        for r in 0..rows - 1 {
            for t in [[id(c, r), id(c + 1, r), id(c + 1, r + 1)], [id(c, r), id(c + 1, r + 1), id(c, r + 1)]]
            {
                let [a, b, cc] = t.map(|i| points[i as usize]);
                let n = (b - a).cross(cc - a);
                tris.push(if n.dot(front(t[0] as usize)) >= 0.0 { t } else { [t[0], t[2], t[1]] });
            }
        }
    }
    (points[..cols * rows].to_vec(), tris)
}
