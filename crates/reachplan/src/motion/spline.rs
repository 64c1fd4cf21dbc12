//! Joint-space paths for time parameterisation: a cubic spline through waypoints.

use crate::error::{Error, Result};
use crate::robot::{Joints, MAX_JOINTS};

/// A geometric path `q(s)`, `s ∈ [0, length]`, with its first two derivatives.
pub trait JointPath {
    /// The path parameter's range end (it starts at 0).
    fn length(&self) -> f64;
    /// `(q, q′, q″)` at `s`.
    fn eval(&self, s: f64) -> (Joints, Joints, Joints);
    /// `(q′, q″)` at `s`: those of [`JointPath::eval`].
    fn derivatives(&self, s: f64) -> (Joints, Joints) {
        let (_, d1, d2) = self.eval(s);
        (d1, d2)
    }
    /// Where the path is a straight line at constant speed, its `q′`: then [`JointPath::eval`]
    /// gives that `q′` and a zero `q″` at every `s`.
    fn straight(&self) -> Option<Joints> {
        None
    }
}

/// A C² cubic spline through waypoints at given knots, per coordinate (`N` of them), with
/// not-a-knot ends (as `scipy.interpolate.CubicSpline`'s default); two
/// waypoints give a straight line, three a parabola.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline<const N: usize> {
    knots: Vec<f64>,
    /// The coordinates in use (≤ `N`; the others are zero).
    dims: usize,
    /// Per segment and coordinate: coefficients `a + b·τ + c·τ² + d·τ³`, τ = s − knot.
    coeffs: Vec<[[f64; 4]; N]>,
}

impl<const N: usize> CubicSpline<N> {
    /// A spline through `points` at increasing `knots`.
    pub fn new(knots: &[f64], points: &[[f64; N]]) -> Result<Self> {
        Self::with_dims(knots, points, N)
    }

    /// As [`CubicSpline::new`], fitting only the first `dims` coordinates (the others zero).
    pub fn with_dims(knots: &[f64], points: &[[f64; N]], dims: usize) -> Result<Self> {
        let dims = dims.min(N);
        let n = knots.len();
        if n < 2 || points.len() != n {
            return Err(Error::param(
                "spline",
                format!("needs ≥ 2 waypoints with one knot each, got {n} knots, {} points", points.len()),
            ));
        }
        if knots.windows(2).any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
            || knots.iter().any(|k| !k.is_finite())
        {
            return Err(Error::param("spline", "knots must be finite and strictly increasing"));
        }
        if points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::param("spline", "waypoints must be finite"));
        }
        let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let mut coeffs = vec![[[0.0; 4]; N]; n - 1];
        for j in 0..dims {
            let y: Vec<f64> = points.iter().map(|p| p[j]).collect();
            let m = second_derivatives(&h, &y);
            for i in 0..n - 1 {
                let (a, b2) = (y[i], y[i + 1]);
                let c = m[i] / 2.0;
                let d = (m[i + 1] - m[i]) / (6.0 * h[i]);
                let b = (b2 - a) / h[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0;
                coeffs[i][j] = [a, b, c, d];
            }
        }
        Ok(Self { knots: knots.to_vec(), dims, coeffs })
    }

    /// A spline through `points` at uniformly spaced knots on `[0, 1]`.
    pub fn uniform(points: &[[f64; N]]) -> Result<Self> {
        let n = points.len().max(2);
        let knots: Vec<f64> = (0..points.len()).map(|i| i as f64 / (n - 1) as f64).collect();
        Self::new(&knots, points)
    }

    /// The parameter range's end (it starts at 0).
    pub fn span(&self) -> f64 {
        self.knots[self.knots.len() - 1] - self.knots[0]
    }

    /// The knots, shifted to start at 0.
    pub fn knots(&self) -> impl Iterator<Item = f64> + '_ {
        self.knots.iter().map(|k| k - self.knots[0])
    }

    /// The segment holding `s ∈ [0, span]` and `s`'s offset into it.
    fn segment(&self, s: f64) -> (usize, f64) {
        let s = s + self.knots[0];
        let i = self.knots.partition_point(|k| *k <= s).saturating_sub(1).min(self.coeffs.len() - 1);
        (i, s - self.knots[i])
    }

    /// `(c, c′, c″)` at `s ∈ [0, span]`.
    pub fn evaluate(&self, s: f64) -> ([f64; N], [f64; N], [f64; N]) {
        let (i, t) = self.segment(s);
        let mut q = [0.0; N];
        for (j, q) in q.iter_mut().enumerate().take(self.dims) {
            let [a, b, c, d] = self.coeffs[i][j];
            *q = a + t * (b + t * (c + t * d));
        }
        let (dq, ddq) = self.derivatives_in(i, t);
        (q, dq, ddq)
    }

    /// `(c′, c″)` at `s ∈ [0, span]`: those of [`CubicSpline::evaluate`].
    pub fn derivatives(&self, s: f64) -> ([f64; N], [f64; N]) {
        let (i, t) = self.segment(s);
        self.derivatives_in(i, t)
    }

    /// `(c′, c″)` at `t` into segment `i`.
    fn derivatives_in(&self, i: usize, t: f64) -> ([f64; N], [f64; N]) {
        let mut dq = [0.0; N];
        let mut ddq = [0.0; N];
        for j in 0..self.dims {
            let [_, b, c, d] = self.coeffs[i][j];
            dq[j] = b + t * (2.0 * c + 3.0 * d * t);
            ddq[j] = 2.0 * c + 6.0 * d * t;
        }
        (dq, ddq)
    }

    /// The constant `c′` of a spline that is a straight line at constant speed (every
    /// segment's quadratic and cubic coefficients zero, its linear ones equal), or `None`.
    pub fn straight(&self) -> Option<[f64; N]> {
        let first = self.coeffs.first()?;
        let line = self.coeffs.iter().all(|seg| {
            (0..self.dims).all(|j| seg[j][2] == 0.0 && seg[j][3] == 0.0 && seg[j][1] == first[j][1])
        });
        line.then(|| std::array::from_fn(|j| if j < self.dims { first[j][1] } else { 0.0 }))
    }
}

/// The second derivatives at the knots, not-a-knot ends (natural-free); two points: a line,
/// three points: the parabola.
fn second_derivatives(h: &[f64], y: &[f64]) -> Vec<f64> {
    let n = y.len();
    if n == 2 {
        return vec![0.0, 0.0];
    }
    if n == 3 {
        // The parabola through the three points.
        let s0 = (y[1] - y[0]) / h[0];
        let s1 = (y[2] - y[1]) / h[1];
        let m = 2.0 * (s1 - s0) / (h[0] + h[1]);
        return vec![m; 3];
    }
    // Dense system A·M = r (n is small: waypoints of one motion).
    let mut a = vec![vec![0.0; n]; n];
    let mut r = vec![0.0; n];
    // Not-a-knot: the third derivative is continuous at knots 1 and n − 2.
    a[0][0] = h[1];
    a[0][1] = -(h[0] + h[1]);
    a[0][2] = h[0];
    a[n - 1][n - 3] = h[n - 2];
    a[n - 1][n - 2] = -(h[n - 3] + h[n - 2]);
    a[n - 1][n - 1] = h[n - 3];
    for i in 1..n - 1 {
        a[i][i - 1] = h[i - 1];
        a[i][i] = 2.0 * (h[i - 1] + h[i]);
        a[i][i + 1] = h[i];
        r[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
    }
    // Gaussian elimination with partial pivoting.
    for c in 0..n {
        let p = (c..n).max_by(|&i, &k| a[i][c].abs().total_cmp(&a[k][c].abs())).unwrap_or(c);
        a.swap(c, p);
        r.swap(c, p);
        let piv = a[c][c];
        if piv.abs() < 1e-300 {
            continue;
        }
        for i in c + 1..n {
            let f = a[i][c] / piv;
            if f != 0.0 {
                let pivot_row = a[c].clone();
                for (x, p) in a[i][c..].iter_mut().zip(&pivot_row[c..]) {
                    *x -= f * p;
                }
                r[i] -= f * r[c];
            }
        }
    }
    let mut m = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| a[i][k] * m[k]).sum();
        m[i] = if a[i][i].abs() < 1e-300 { 0.0 } else { (r[i] - s) / a[i][i] };
    }
    m
}

/// A [`CubicSpline`] through joint vectors (of one arm: all of the same length).
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpline {
    spline: CubicSpline<MAX_JOINTS>,
    dof: usize,
}

impl JointSpline {
    /// A spline through `points` at increasing `knots`.
    pub fn new(knots: &[f64], points: &[Joints]) -> Result<Self> {
        let dof = points.first().map_or(0, |p| p.len());
        if points.iter().any(|p| p.len() != dof) {
            return Err(Error::param("spline", "waypoints must have the same number of joints"));
        }
        let padded: Vec<[f64; MAX_JOINTS]> = points.iter().map(Joints::padded).collect();
        Ok(Self { spline: CubicSpline::with_dims(knots, &padded, dof)?, dof })
    }

    /// A spline through `points` at uniformly spaced knots on `[0, 1]`.
    pub fn uniform(points: &[Joints]) -> Result<Self> {
        let n = points.len().max(2);
        let knots: Vec<f64> = (0..points.len()).map(|i| i as f64 / (n - 1) as f64).collect();
        Self::new(&knots, points)
    }

    /// The parameter range's end (it starts at 0).
    pub fn span(&self) -> f64 {
        self.spline.span()
    }

    /// The knots, shifted to start at 0.
    pub fn knots(&self) -> impl Iterator<Item = f64> + '_ {
        self.spline.knots()
    }

    /// The joints of a padded coordinate vector (the spline's coordinates beyond `dof` are
    /// zero: it fits `dof` of them).
    fn cut(&self, v: [f64; MAX_JOINTS]) -> Joints {
        Joints::from_padded(v, self.dof)
    }
}

impl JointPath for JointSpline {
    fn length(&self) -> f64 {
        self.span()
    }

    fn eval(&self, s: f64) -> (Joints, Joints, Joints) {
        let (q, dq, ddq) = self.spline.evaluate(s);
        (self.cut(q), self.cut(dq), self.cut(ddq))
    }

    fn derivatives(&self, s: f64) -> (Joints, Joints) {
        let (dq, ddq) = self.spline.derivatives(s);
        (self.cut(dq), self.cut(ddq))
    }

    fn straight(&self) -> Option<Joints> {
        self.spline.straight().map(|d| self.cut(d))
    }
}

/// The stretch of a path from `from` to `to` (either way), parameterised from 0 by the distance
/// from `from`: `q(u) = path(from ± u)`, its derivatives signed to match.
#[derive(Debug, Clone, Copy)]
pub struct Stretch<'a, P: ?Sized> {
    path: &'a P,
    from: f64,
    to: f64,
}

impl<'a, P: JointPath + ?Sized> Stretch<'a, P> {
    /// `path` from `from` to `to` (each clamped to the path's range).
    pub fn new(path: &'a P, from: f64, to: f64) -> Self {
        let l = path.length();
        Self { path, from: from.clamp(0.0, l), to: to.clamp(0.0, l) }
    }

    /// `+1` forwards along the path, `−1` backwards.
    fn sign(&self) -> f64 {
        if self.to >= self.from { 1.0 } else { -1.0 }
    }
}

impl<P: JointPath + ?Sized> JointPath for Stretch<'_, P> {
    fn length(&self) -> f64 {
        (self.to - self.from).abs()
    }

    fn eval(&self, u: f64) -> (Joints, Joints, Joints) {
        let k = self.sign();
        let (q, dq, ddq) = self.path.eval(self.from + k * u.clamp(0.0, self.length()));
        (q, dq.map(|v| v * k), ddq)
    }

    fn derivatives(&self, u: f64) -> (Joints, Joints) {
        let k = self.sign();
        let (dq, ddq) = self.path.derivatives(self.from + k * u.clamp(0.0, self.length()));
        (dq.map(|v| v * k), ddq)
    }

    fn straight(&self) -> Option<Joints> {
        self.path.straight().map(|d| d.map(|v| v * self.sign()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cubic both tests interpolate.
    fn f(s: f64) -> f64 {
        1.0 + 2.0 * s - 3.0 * s * s + 0.5 * s * s * s
    }

    /// The not-a-knot spline through [`f`] at 7 knots 0.5 apart, on all 6 joints.
    fn cubic_spline() -> JointSpline {
        let knots: Vec<f64> = (0..7).map(|i| i as f64 * 0.5).collect();
        let pts: Vec<Joints> = knots.iter().map(|&s| Joints::from([f(s); 6])).collect();
        JointSpline::new(&knots, &pts).unwrap()
    }

    #[test]
    fn a_stretch_backwards_is_the_path_reversed() {
        let sp = cubic_spline();
        let back = Stretch::new(&sp, 2.5, 0.5);
        assert!((back.length() - 2.0).abs() < 1e-15);
        for k in 0..=20 {
            let u = 0.1 * k as f64;
            let (q, dq, ddq) = back.eval(u);
            let (p, dp, ddp) = sp.eval(2.5 - u);
            assert_eq!(q, p);
            assert!((dq[0] + dp[0]).abs() < 1e-15 && (ddq[0] - ddp[0]).abs() < 1e-15);
            assert_eq!(back.derivatives(u), (dq, ddq));
        }
        let ahead = Stretch::new(&sp, 1.0, 9.0);
        assert_eq!(ahead.length(), 2.0);
        assert_eq!(ahead.eval(0.5).0, sp.eval(1.5).0);
    }

    #[test]
    fn interpolates_and_reproduces_cubics() {
        // A cubic polynomial is reproduced exactly by a not-a-knot spline.
        let sp = cubic_spline();
        for k in 0..60 {
            let s = k as f64 * 0.05;
            let (q, dq, ddq) = sp.eval(s);
            assert!((q[0] - f(s)).abs() < 1e-9);
            assert!((dq[0] - (2.0 - 6.0 * s + 1.5 * s * s)).abs() < 1e-8);
            assert!((ddq[3] - (-6.0 + 3.0 * s)).abs() < 1e-7);
        }
        assert_eq!(sp.eval(0.3).0.len(), 6);
        let line = JointSpline::uniform(&[[0.0; 7].into(), [1.0; 7].into()]).unwrap();
        assert!((line.eval(0.25).0[6] - 0.25).abs() < 1e-12);
        assert!(JointSpline::new(&[0.0, 0.0], &[[0.0; 6].into(), [1.0; 6].into()]).is_err());
        assert!(JointSpline::uniform(&[[0.0; 6].into(), [1.0; 7].into()]).is_err());
    }
}
