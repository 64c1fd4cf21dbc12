//! The [`Metric`] trait and its implementations: points ([`Euclidean`]), an explicit
//! [`Matrix`] and a callback ([`FnMetric`]).
//!
//! - **Input**: points in `D` dimensions, `n × n` row-major entries or rows, or a callback over
//!   `0..n`.
//! - **Output**: a symmetric distance `dist(i, j)` over nodes `0..len()`.
//! - **Complexity**: `dist` is `O(D)` for points and `O(1)` for a matrix; [`Matrix::new`] checks
//!   its `n²` entries, [`Matrix::from_metric`] makes `n²` evaluations.
//! - **Failure**: a matrix of the wrong size, with a negative or non-finite entry, or asymmetric
//!   is [`Error::InvalidParameter`].

use std::fmt;

use crate::error::{Error, Result};

/// A symmetric distance between nodes `0..len()`.
///
/// Distances must be finite, non-negative and symmetric (`dist(i, j) == dist(j, i)`); the
/// diagonal is never asked for. The engine calls `dist` many times: keep it cheap.
pub trait Metric {
    /// The number of nodes.
    fn len(&self) -> usize;

    /// Whether there are no nodes.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The distance between nodes `i` and `j` (both `< len()`).
    fn dist(&self, i: usize, j: usize) -> f64;

    /// Planar coordinates of the nodes, if `dist` is a non-decreasing function of the Euclidean
    /// distance between them (as for [`Euclidean<2>`] and TSPLIB's rounded rules). The engine
    /// then finds neighbour lists with a grid in about `O(n k)` instead of `O(n²)` (ties between
    /// equal rounded distances may then be broken differently). Default: `None`.
    fn planar_points(&self) -> Option<Vec<[f64; 2]>> {
        None
    }

    /// Per node, the nodes among which its nearest are to be found, if the caller knows them
    /// (a GTSP route's sets near each other, say). The engine then takes each node's neighbour
    /// list from its candidates (and any augmented nodes) in `O(Σ candidates)` instead of
    /// `O(n²)`; a list that misses a near node only narrows the moves tried. Default: `None`.
    fn candidates(&self) -> Option<&[Vec<usize>]> {
        None
    }
}

impl<M: Metric + ?Sized> Metric for &M {
    fn len(&self) -> usize {
        (**self).len()
    }
    fn dist(&self, i: usize, j: usize) -> f64 {
        (**self).dist(i, j)
    }
    fn planar_points(&self) -> Option<Vec<[f64; 2]>> {
        (**self).planar_points()
    }
    fn candidates(&self) -> Option<&[Vec<usize>]> {
        (**self).candidates()
    }
}

/// Euclidean distance between points in `D` dimensions (`Euclidean<2>`, `Euclidean<3>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Euclidean<const D: usize> {
    /// The points, one per node.
    pub points: Vec<[f64; D]>,
}

impl<const D: usize> Euclidean<D> {
    /// The metric of `points`; node `i` is `points[i]`.
    pub fn new(points: Vec<[f64; D]>) -> Self {
        Self { points }
    }
}

impl<const D: usize> Metric for Euclidean<D> {
    fn len(&self) -> usize {
        self.points.len()
    }
    #[inline]
    fn dist(&self, i: usize, j: usize) -> f64 {
        let (a, b) = (&self.points[i], &self.points[j]);
        let mut s = 0.0;
        for k in 0..D {
            let d = a[k] - b[k];
            s += d * d;
        }
        s.sqrt()
    }
    fn planar_points(&self) -> Option<Vec<[f64; 2]>> {
        (D == 2).then(|| self.points.iter().map(|p| [p[0], p[1]]).collect())
    }
}

/// An explicit symmetric `n × n` distance matrix, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    n: usize,
    d: Vec<f64>,
}

impl Matrix {
    /// A matrix from `n × n` row-major entries.
    ///
    /// Fails with [`Error::InvalidParameter`] unless there are
    /// `n²` entries, each finite and non-negative, and the matrix is symmetric (to `1e-9`
    /// relative). The diagonal is not used.
    pub fn new(n: usize, d: Vec<f64>) -> Result<Self> {
        if n.checked_mul(n) != Some(d.len()) {
            return Err(Error::param("matrix", format!("{} entries for {n} nodes (need n²)", d.len())));
        }
        for i in 0..n {
            for j in 0..n {
                let v = d[i * n + j];
                if i != j && (!v.is_finite() || v < 0.0) {
                    return Err(Error::param("matrix", format!("d({i}, {j}) = {v}: must be finite and ≥ 0")));
                }
                let w = d[j * n + i];
                if j > i && (v - w).abs() > 1e-9 * v.abs().max(w.abs()).max(1.0) {
                    return Err(Error::param("matrix", format!("d({i}, {j}) = {v} but d({j}, {i}) = {w}")));
                }
            }
        }
        Ok(Self { n, d })
    }

    /// A matrix from rows (each of length `rows.len()`); fails as [`Matrix::new`].
    pub fn from_rows(rows: &[Vec<f64>]) -> Result<Self> {
        let n = rows.len();
        if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != n) {
            return Err(Error::param("matrix", format!("row {i} has {} entries for {n} nodes", r.len())));
        }
        Self::new(n, rows.concat())
    }

    /// The matrix of any metric (`n²` evaluations).
    pub fn from_metric<M: Metric + ?Sized>(m: &M) -> Self {
        let n = m.len();
        let mut d = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                if i != j {
                    d[i * n + j] = m.dist(i, j);
                }
            }
        }
        Self { n, d }
    }
}

impl Metric for Matrix {
    fn len(&self) -> usize {
        self.n
    }
    #[inline]
    fn dist(&self, i: usize, j: usize) -> f64 {
        self.d[i * self.n + j]
    }
}

/// A metric `m` whose neighbour lists are taken from given candidates per node
/// ([`Metric::candidates`]).
#[derive(Debug, Clone)]
pub struct WithCandidates<M> {
    m: M,
    candidates: Vec<Vec<usize>>,
}

impl<M: Metric> WithCandidates<M> {
    /// `m` with `candidates[i]` the nodes among which node `i`'s nearest are found (one list per
    /// node, each entry a node).
    pub fn new(m: M, candidates: Vec<Vec<usize>>) -> Self {
        debug_assert_eq!(candidates.len(), m.len());
        Self { m, candidates }
    }
}

impl<M: Metric> Metric for WithCandidates<M> {
    fn len(&self) -> usize {
        self.m.len()
    }
    #[inline]
    fn dist(&self, i: usize, j: usize) -> f64 {
        self.m.dist(i, j)
    }
    fn planar_points(&self) -> Option<Vec<[f64; 2]>> {
        self.m.planar_points()
    }
    fn candidates(&self) -> Option<&[Vec<usize>]> {
        Some(&self.candidates)
    }
}

/// A metric given by a callback `f(i, j)` over nodes `0..n`.
#[derive(Clone)]
pub struct FnMetric<F> {
    n: usize,
    f: F,
}

impl<F: Fn(usize, usize) -> f64> FnMetric<F> {
    /// The metric `f` over `n` nodes.
    pub fn new(n: usize, f: F) -> Self {
        Self { n, f }
    }
}

impl<F> fmt::Debug for FnMetric<F> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FnMetric").field("n", &self.n).finish_non_exhaustive()
    }
}

impl<F: Fn(usize, usize) -> f64> Metric for FnMetric<F> {
    fn len(&self) -> usize {
        self.n
    }
    #[inline]
    fn dist(&self, i: usize, j: usize) -> f64 {
        (self.f)(i, j)
    }
}
