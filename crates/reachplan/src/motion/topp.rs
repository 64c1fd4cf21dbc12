//! Time-optimal path parameterisation by reachability analysis (TOPP-RA, Pham & Pham 2018).
//!
//! - **Input**: a [`JointPath`] `q(s)`, joint velocity and acceleration limits, a grid size.
//! - **Output**: [`Parameterisation`]: `x_i = ṡ²` at every grid point and a constant `u_i = s̈`
//!   per grid segment, the duration, and sampling by time.
//! - **Algorithm**: with `x = ṡ²`, `u = s̈`, the constraints at grid point `i` are
//!   `ṡ·|q′_j| ≤ v_j` (so `x ≤ (v_j / q′_j)²`) and `|q′_j·u + q″_j·x| ≤ a_j`, and
//!   `x_{i+1} = x_i + 2·Δ_i·u_i`. A backward pass computes the controllable sets `K_i` (intervals of
//!   `x_i` from which the end is reachable at rest); a forward pass takes the largest admissible
//!   `u_i` that keeps `x_{i+1}` in `K_{i+1}`. Each `K_i` is exact: for fixed `x` the admissible `u`
//!   form an interval between the largest lower line and the smallest upper line, so the feasible
//!   `x` form an interval whose ends are at `0`, the velocity bound, or crossings of a lower with an
//!   upper line.
//! - **Guarantees**: the limits hold at the grid points (between them, up to the grid's
//!   discretisation: the toppra reference overshoots 3 % at 100 points, < 0.1 % at 1000), and
//!   every segment of the path takes time: where the discretisation comes to rest at both ends
//!   of a segment (no constant `s̈` crosses it), the segment is crossed bang-bang.
//! - **Complexity**: O(N·J²) for N grid points and J = 6 joints.
//! - **Failure**: an empty controllable set (the path cannot be followed from rest to rest).

use super::spline::JointPath;
use crate::error::{Error, Result};

/// A parameterisation of a path by time.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameterisation {
    /// Grid points `s_i`.
    pub grid: Vec<f64>,
    /// `ṡ²` at the grid points.
    pub x: Vec<f64>,
    /// `s̈` on each grid segment (one fewer than the grid).
    pub u: Vec<f64>,
    /// Time at each grid point, s.
    pub times: Vec<f64>,
}

impl Parameterisation {
    /// The duration, s.
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// `(s, ṡ)` at time `t` (clamped to `[0, duration]`).
    pub fn state_at(&self, t: f64) -> (f64, f64) {
        let t = t.clamp(0.0, self.duration());
        let i = self.times.partition_point(|x| *x <= t).saturating_sub(1).min(self.u.len().saturating_sub(1));
        if self.u.is_empty() {
            return (self.grid[0], 0.0);
        }
        let tau = t - self.times[i];
        let span = self.times[i + 1] - self.times[i];
        if self.x[i] == 0.0 && self.x[i + 1] == 0.0 && span > 0.0 {
            // A segment crossed bang-bang from rest to rest: ±ū with ū = 4Δ/T².
            let (delta, half) = (self.grid[i + 1] - self.grid[i], 0.5 * span);
            let u = 4.0 * delta / (span * span);
            let tau = tau.min(span);
            return if tau <= half {
                (self.grid[i] + 0.5 * u * tau * tau, u * tau)
            } else {
                let r = span - tau;
                ((self.grid[i + 1] - 0.5 * u * r * r).min(self.grid[i + 1]), u * r)
            };
        }
        let sd0 = self.x[i].max(0.0).sqrt();
        let s = (self.grid[i] + sd0 * tau + 0.5 * self.u[i] * tau * tau).min(self.grid[i + 1]);
        (s, (sd0 + self.u[i] * tau).max(0.0))
    }
}

#[derive(Clone, Copy)]
struct Line {
    a: f64,
    b: f64,
}

impl Line {
    #[inline]
    fn at(&self, x: f64) -> f64 {
        self.a + self.b * x
    }
}

/// The constraints at one grid point: lower and upper lines of `u` in `x`, and `x`'s bound.
struct Point {
    lower: Vec<Line>,
    upper: Vec<Line>,
    x_max: f64,
}

const X_CAP: f64 = 1e12;

fn constraints(dq: &[f64; 6], ddq: &[f64; 6], v: &[f64; 6], a: &[f64; 6]) -> Point {
    let mut p = Point { lower: Vec::with_capacity(7), upper: Vec::with_capacity(7), x_max: X_CAP };
    for j in 0..6 {
        let (d1, d2) = (dq[j], ddq[j]);
        if d1.abs() > 1e-12 {
            p.x_max = p.x_max.min((v[j] / d1).powi(2));
            // −a ≤ d1·u + d2·x ≤ a
            let lo = Line { a: -a[j] / d1, b: -d2 / d1 };
            let hi = Line { a: a[j] / d1, b: -d2 / d1 };
            if d1 > 0.0 {
                p.lower.push(lo);
                p.upper.push(hi);
            } else {
                p.lower.push(hi);
                p.upper.push(lo);
            }
        } else if d2.abs() > 1e-12 {
            p.x_max = p.x_max.min(a[j] / d2.abs());
        }
    }
    p
}

/// The interval of `x ∈ [0, x_max]` with an admissible `u` that lands in `[lo, hi]` after a step
/// of `2·delta·u`; `None` if empty.
fn controllable(p: &Point, delta: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    let k = 1.0 / (2.0 * delta);
    let mut lower = p.lower.clone();
    let mut upper = p.upper.clone();
    lower.push(Line { a: lo * k, b: -k });
    upper.push(Line { a: hi * k, b: -k });
    let gap = |x: f64| {
        let l = lower.iter().map(|l| l.at(x)).fold(f64::NEG_INFINITY, f64::max);
        let u = upper.iter().map(|l| l.at(x)).fold(f64::INFINITY, f64::min);
        u - l
    };
    let mut candidates = vec![0.0, p.x_max];
    for l in &lower {
        for u in &upper {
            let db = l.b - u.b;
            if db.abs() > 1e-300 {
                let x = (u.a - l.a) / db;
                if x > 0.0 && x < p.x_max {
                    candidates.push(x);
                }
            }
        }
    }
    let tol = 1e-9;
    let feasible: Vec<f64> = candidates.into_iter().filter(|&x| gap(x) >= -tol * (1.0 + x.abs())).collect();
    let a = feasible.iter().copied().fold(f64::INFINITY, f64::min);
    let b = feasible.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (a <= b).then_some((a, b))
}

/// The `s̈ = ±ū` of a segment `[s0, s1]` crossed from rest to rest: accelerate by `ū` to the
/// middle, decelerate by `ū` to the end, so `ṡ² ≤ ū·Δ` on it. With `|q′_j|`, `|q″_j|` the larger
/// of the two ends' values, `ū` keeps `|q′_j|·ū + |q″_j|·ū·Δ ≤ a_j` and `|q′_j|²·ū·Δ ≤ v_j²`
/// for every joint (the limits at the ends, like every grid point's; between the grid points,
/// up to the discretisation, as everywhere).
fn rest_to_rest_acceleration(path: &dyn JointPath, s0: f64, s1: f64, v: &[f64; 6], a: &[f64; 6]) -> f64 {
    let delta = s1 - s0;
    let (_, dq0, ddq0) = path.eval(s0);
    let (_, dq1, ddq1) = path.eval(s1);
    let mut u = X_CAP;
    for j in 0..6 {
        let d1 = dq0[j].abs().max(dq1[j].abs());
        let d2 = ddq0[j].abs().max(ddq1[j].abs());
        if d1 + d2 * delta > 0.0 {
            u = u.min(a[j] / (d1 + d2 * delta));
        }
        if d1 > 0.0 {
            u = u.min((v[j] / d1).powi(2) / delta);
        }
    }
    u
}

/// Time-parameterises `path` from rest to rest on `grid_points` uniform grid points (≥ 2).
pub fn parameterise(
    path: &dyn JointPath,
    velocity: &[f64; 6],
    acceleration: &[f64; 6],
    grid_points: usize,
) -> Result<Parameterisation> {
    parameterise_with_speed(path, velocity, acceleration, grid_points, None)
}

/// [`parameterise`] with the path speed `ṡ` bounded by `speed` too (a feed speed when `s` is
/// the tool's distance along a line).
pub fn parameterise_with_speed(
    path: &dyn JointPath,
    velocity: &[f64; 6],
    acceleration: &[f64; 6],
    grid_points: usize,
    speed: Option<f64>,
) -> Result<Parameterisation> {
    if let Some(v) = speed
        && !(v.is_finite() && v > 0.0)
    {
        return Err(Error::param("speed", format!("must be > 0, got {v}")));
    }
    let x_speed = speed.map_or(X_CAP, |v| v * v);
    if grid_points < 2 {
        return Err(Error::param("grid_points", "must be ≥ 2"));
    }
    if velocity.iter().chain(acceleration).any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(Error::param("limits", "velocity and acceleration limits must be positive"));
    }
    let length = path.length();
    let n = grid_points - 1;
    let grid: Vec<f64> = (0..=n).map(|i| length * i as f64 / n as f64).collect();
    if length <= 0.0 {
        return Ok(Parameterisation { grid: vec![0.0], x: vec![0.0], u: vec![], times: vec![0.0] });
    }
    let points: Vec<Point> = grid
        .iter()
        .map(|&s| {
            let (_, dq, ddq) = path.eval(s);
            let mut p = constraints(&dq, &ddq, velocity, acceleration);
            p.x_max = p.x_max.min(x_speed);
            p
        })
        .collect();
    // Backward pass: controllable sets, ending at rest.
    let mut k = vec![(0.0, 0.0); n + 1];
    for i in (0..n).rev() {
        let (lo, hi) = k[i + 1];
        let delta = grid[i + 1] - grid[i];
        k[i] = controllable(&points[i], delta, lo, hi).ok_or_else(|| {
            Error::param(
                "path",
                format!("not time-parameterisable: no admissible velocity at s = {:.4}", grid[i]),
            )
        })?;
    }
    if k[0].0 > 1e-9 {
        return Err(Error::param("path", "cannot start from rest"));
    }
    // Forward pass: greedy largest acceleration.
    let mut x = vec![0.0; n + 1];
    let mut u = vec![0.0; n];
    for i in 0..n {
        let delta = grid[i + 1] - grid[i];
        let p = &points[i];
        let (lo, hi) = k[i + 1];
        let xi = x[i];
        let up = p.upper.iter().map(|l| l.at(xi)).fold((hi - xi) / (2.0 * delta), f64::min);
        let dn = p.lower.iter().map(|l| l.at(xi)).fold((lo - xi) / (2.0 * delta), f64::max);
        let ui = up.max(dn);
        u[i] = ui;
        x[i + 1] = (xi + 2.0 * delta * ui).clamp(lo, hi).max(0.0);
        // Keep u consistent with the clamped step.
        u[i] = (x[i + 1] - xi) / (2.0 * delta);
    }
    let mut times = vec![0.0; n + 1];
    for i in 0..n {
        let delta = grid[i + 1] - grid[i];
        let v = x[i].sqrt() + x[i + 1].sqrt();
        let dt = if v > 0.0 {
            2.0 * delta / v
        } else {
            // At rest at both ends (the discretisation stops twice in a row): no constant s̈
            // crosses the segment, so it is crossed bang-bang (see `rest_to_rest_acceleration`).
            let u = rest_to_rest_acceleration(path, grid[i], grid[i + 1], velocity, acceleration)
                .min(x_speed / delta);
            2.0 * (delta / u).sqrt()
        };
        times[i + 1] = times[i] + dt;
    }
    Ok(Parameterisation { grid, x, u, times })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::spline::CubicSpline;

    #[test]
    fn a_segment_at_rest_at_both_ends_takes_time_and_the_path_ends_where_it_should() {
        // Found by the property test (seed 0): the forward pass stops at the last interior grid
        // point, so the last segment runs from rest to rest; it used to take no time at all
        // (the sampled path ended at s = 0.97).
        let z = 0.0;
        let pts = [
            [z, z, z, z, z, -0.7974152316480542],
            [z, z, z, z, -1.1193158921161868, z],
            [z; 6],
            [z, z, z, z, z, -1.9338010537211638],
            [z, z, z, z, z, 0.21215890624002512],
            [z, z, z, z, z, 1.1316024240429972],
        ];
        let vel = [0.2, 0.2, 0.2, 0.2, 0.2, 3.246789128789655];
        let acc = [0.5, 0.5, 0.5, 0.5, 0.5, 1.2346898258806336];
        let path = CubicSpline::uniform(&pts).unwrap();
        let p = parameterise(&path, &vel, &acc, 35).unwrap();
        let n = p.grid.len();
        assert!(p.x[n - 2] == 0.0 && p.x[n - 1] == 0.0, "the case no longer stops twice");
        assert!(p.times.windows(2).all(|w| w[1] > w[0]), "a segment takes no time");
        let (s, sd) = p.state_at(p.duration());
        assert!((s - path.length()).abs() < 1e-12 && sd.abs() < 1e-12, "ends at s = {s}, ṡ = {sd}");
        // Within the rest-to-rest segment: halfway in time is halfway in s, at the peak speed.
        let (t0, t1) = (p.times[n - 2], p.times[n - 1]);
        let (s_mid, sd_mid) = p.state_at(0.5 * (t0 + t1));
        let delta = p.grid[n - 1] - p.grid[n - 2];
        assert!((s_mid - (p.grid[n - 2] + 0.5 * delta)).abs() < 1e-12);
        assert!((sd_mid - 2.0 * delta / (t1 - t0)).abs() < 1e-9);
    }

    #[test]
    fn a_straight_line_gives_the_bang_bang_profile() {
        // One joint moves 1 rad, v = 1, a = 1: trapezoid of duration 1 + 1 = 2 s.
        let path = CubicSpline::uniform(&[[0.0; 6], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]]).unwrap();
        let p = parameterise(&path, &[1.0; 6], &[1.0; 6], 2001).unwrap();
        assert!((p.duration() - 2.0).abs() < 2e-3, "{}", p.duration());
        // Triangular when the limit is not reached: 2·√(1/a) with a = 1, v = 10.
        let p = parameterise(&path, &[10.0; 6], &[1.0; 6], 2001).unwrap();
        assert!((p.duration() - 2.0).abs() < 2e-3);
        let p = parameterise(&path, &[0.5; 6], &[1.0; 6], 2001).unwrap();
        assert!((p.duration() - (2.0 + 0.5)).abs() < 2e-3, "{}", p.duration());
    }
}
