//! `reachplan._reachplan`: the native half of the `reachplan` Python package.
//!
//! Thin: every function converts its arguments, calls the library with the GIL released, and
//! converts the answer (numpy arrays for numbers, `dict`s for the plan file's sections). The pure
//! Python half (`reachplan/__init__.py`) takes keyword parameters and array-likes and documents
//! the API; `reachplan/_reachplan.pyi` types it.
//!
//! Errors are `reachplan.ReachplanError` with the CLI's one-line message (the same words after
//! its `error: `).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use reachplan::compare::Method;
use reachplan::cover::{CoverProblem, Limits, SolverKind};
use reachplan::glam::DVec3;
use reachplan::plan::{Outcome, PlanConfig};
use reachplan::robot::description::{ArmSpec, BaseSpec, HomeSpec, RobotFile};
use reachplan::robot::{BasePose, HomeOverride, Iso3, RollStep, XyzRpy};
use reachplan::sequence::tsp::{Euclidean, IteratedLocalSearch, Matrix, TourProblem, TourSolver};
use reachplan::task::{Task, scenarios, targets};

create_exception!(
    _reachplan,
    ReachplanError,
    PyException,
    "An error of reachplan: the CLI's one-line message."
);

/// The one-line message of an error and its sources (as the CLI prints it).
fn one_line(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(x) = src {
        s += &format!(": {x}");
        src = x.source();
    }
    s.replace('\n', " ")
}

fn err(e: impl std::error::Error) -> PyErr {
    ReachplanError::new_err(one_line(&e))
}

fn fail(msg: impl Into<String>) -> PyErr {
    ReachplanError::new_err(msg.into())
}

/// Progress to stderr after half a second: a line when a stage starts, then at most one a
/// second, and one when it ends.
struct Progress {
    on: bool,
    start: Instant,
    /// The stage last printed, when, and whether its end was.
    last: Mutex<(String, Instant, bool)>,
}

impl Progress {
    fn new(on: bool) -> Self {
        let now = Instant::now();
        Self { on, start: now, last: Mutex::new((String::new(), now, false)) }
    }

    fn report(&self, stage: &str, done: usize, total: usize) {
        if !self.on || self.start.elapsed() < Duration::from_millis(500) {
            return;
        }
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        let end = done >= total;
        let due = last.0 != stage || (end && !last.2) || (!end && last.1.elapsed() >= Duration::from_secs(1));
        if due {
            eprintln!("reachplan: {stage} {done}/{total}");
            *last = (stage.to_string(), Instant::now(), end);
        }
    }
}

fn matrix4<'py>(py: Python<'py>, iso: &Iso3) -> Bound<'py, PyArray2<f64>> {
    let m = iso.matrix();
    let t = iso.translation;
    let mut a = Array2::<f64>::zeros((4, 4));
    for r in 0..3 {
        for c in 0..3 {
            a[[r, c]] = m.col(c)[r];
        }
    }
    a[[0, 3]] = t.x;
    a[[1, 3]] = t.y;
    a[[2, 3]] = t.z;
    a[[3, 3]] = 1.0;
    a.into_pyarray(py)
}

fn rows<T: Copy + numpy::Element>(
    py: Python<'_>,
    data: Vec<T>,
    width: usize,
) -> PyResult<Bound<'_, PyArray2<T>>> {
    let n = data.len().checked_div(width).unwrap_or(0);
    Ok(Array2::from_shape_vec((n, width), data).map_err(|e| fail(e.to_string()))?.into_pyarray(py))
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

fn joints_of(q: &[f64], dof: usize, what: &str) -> PyResult<reachplan::robot::Joints> {
    if q.len() != dof {
        return Err(fail(format!("{what}: {dof} joint values, got {}", q.len())));
    }
    Ok(reachplan::robot::Joints::from_slice(q))
}

fn pose6(v: Option<Vec<f64>>, what: &str) -> PyResult<XyzRpy> {
    match v.as_deref() {
        None => Ok(XyzRpy::default()),
        Some([x, y, z]) => Ok(XyzRpy { xyz: [*x, *y, *z], rpy: [0.0; 3] }),
        Some([x, y, z, r, p, w]) => {
            Ok(XyzRpy { xyz: [*x, *y, *z], rpy: [r.to_radians(), p.to_radians(), w.to_radians()] })
        }
        Some(o) => Err(fail(format!(
            "{what}: expected (x, y, z) or (x, y, z, roll, pitch, yaw), got {} values",
            o.len()
        ))),
    }
}

fn per_joint(v: Option<Vec<f64>>, what: &str) -> PyResult<Option<Vec<f64>>> {
    match v {
        Some(q) if q.is_empty() || q.len() > reachplan::robot::MAX_JOINTS => {
            Err(fail(format!("{what}: one value, or one per joint, got {}", q.len())))
        }
        v => Ok(v),
    }
}

/// What `__reduce__` returns: the function that rebuilds an object, and its arguments.
type Reduced<'py, Args> = (Bound<'py, PyAny>, Args);

/// A robot: an arm (analytic IK where it has one), its tool, its mobile base, its home.
#[pyclass(module = "reachplan._reachplan", frozen)]
#[derive(Debug, Clone)]
struct Robot {
    inner: reachplan::robot::Robot,
    notes: Vec<String>,
}

#[pymethods]
impl Robot {
    /// A built-in robot by name (`reachplan.robots()` lists them).
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        Ok(Self { inner: reachplan::robot::presets::preset(name).map_err(err)?, notes: Vec::new() })
    }

    /// A robot description file (TOML, as `reachplan init --robot-from-urdf` writes).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let (inner, notes) = reachplan::robot::description::load_noted(&path).map_err(err)?;
        Ok(Self { inner, notes })
    }

    /// An arm from a URDF, completed into a robot as the CLI's `--urdf` flags do.
    #[staticmethod]
    #[pyo3(signature = (path, *, tip_link=None, mount=None, tool=None, mobile_base=None, home_deg=None, home_base=None, package_path=None, velocity_limits_deg_s=None, acceleration_limits_deg_s2=None, name=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_urdf(
        path: PathBuf,
        tip_link: Option<String>,
        mount: Option<Vec<f64>>,
        tool: Option<Vec<f64>>,
        mobile_base: Option<String>,
        home_deg: Option<Vec<f64>>,
        home_base: Option<Vec<f64>>,
        package_path: Option<Vec<String>>,
        velocity_limits_deg_s: Option<Vec<f64>>,
        acceleration_limits_deg_s2: Option<Vec<f64>>,
        name: Option<String>,
    ) -> PyResult<Self> {
        let base = match mobile_base.as_deref() {
            None | Some("none") => None,
            Some("ridgeback") => Some(BaseSpec::from(&reachplan::robot::presets::ridgeback())),
            Some(other) => {
                return Err(fail(format!("mobile_base: unknown base `{other}` (known: ridgeback, none)")));
            }
        };
        let home_base = match home_base.as_deref() {
            None => [0.0; 3],
            Some([x, y, yaw]) => [*x, *y, *yaw],
            Some(o) => {
                return Err(fail(format!("home_base: expected (x, y, yaw_deg), got {} values", o.len())));
            }
        };
        let name = name.unwrap_or_else(|| {
            path.file_name()
                .map(|s| s.to_string_lossy().trim_end_matches(".urdf").to_string())
                .unwrap_or_default()
        });
        let file = RobotFile {
            name,
            arm: ArmSpec {
                urdf: Some(path.display().to_string()),
                tip_link,
                package_path,
                velocity_limits_deg_s: per_joint(velocity_limits_deg_s, "velocity_limits_deg_s")?,
                acceleration_limits_deg_s2: per_joint(
                    acceleration_limits_deg_s2,
                    "acceleration_limits_deg_s2",
                )?,
                ..ArmSpec::default()
            },
            mount: pose6(mount, "mount")?,
            tool: pose6(tool, "tool")?,
            base,
            home: HomeSpec { base: home_base, arm_deg: per_joint(home_deg, "home_deg")? },
            geometry: Default::default(),
        };
        let (inner, notes) = file.build_noted(&path.display().to_string(), Path::new("")).map_err(err)?;
        Ok(Self { inner, notes })
    }

    /// Name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The six joint names, from the description.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.arm.chain.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Joint position limits `(6, 2)`, rad.
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows(py, self.inner.arm.limits().iter().flatten().copied().collect(), 2)
    }

    /// Joint velocity limits `(6,)`, rad/s; `None` when the description gives none for some
    /// joint (planning past the cluster stage then asks for them).
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.arm.velocity_limits.as_ref().map(|v| PyArray1::from_slice(py, v))
    }

    /// Joint acceleration limits `(6,)`, rad/s²; `None` when the description gives none (a
    /// URDF has none).
    #[getter]
    fn acceleration_limits<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.arm.acceleration_limits.as_ref().map(|a| PyArray1::from_slice(py, a))
    }

    /// The home arm configuration `(6,)`, rad.
    #[getter]
    fn home_joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.home.arm)
    }

    /// The home base pose `(x, y, yaw)`, m and rad.
    #[getter]
    fn home_base(&self) -> (f64, f64, f64) {
        let b = self.inner.home.base;
        (b.x, b.y, b.yaw)
    }

    /// Whether the robot has a mobile base.
    #[getter]
    fn mobile(&self) -> bool {
        self.inner.base.is_some()
    }

    /// What the description left to defaults (tip link chosen, stand-in capsules, …).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.notes.clone()
    }

    /// The arm's kinematic chain as URDF text; with `geometry=True` the whole robot as a plan's
    /// `robot.urdf` holds it (the base, the mount, the arm, the tool, every collision shape).
    #[pyo3(signature = (*, geometry=false))]
    fn to_urdf(&self, geometry: bool) -> String {
        if geometry {
            return reachplan::export::urdf::robot_urdf(&self.inner);
        }
        self.inner.arm.chain.to_urdf(&self.inner.arm.name, self.inner.arm.velocity_limits.as_ref())
    }

    /// Forward kinematics: the flange (tip link) in the arm's root frame, a 4×4 matrix.
    fn fk<'py>(&self, py: Python<'py>, q: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(matrix4(py, &self.inner.arm.fk(&joints_of(&q, self.inner.arm.dof(), "q")?)))
    }

    /// The tool tip in the world for a base pose `(x, y, yaw)` (default: the home base), 4×4.
    #[pyo3(signature = (q, base=None))]
    fn tool_pose<'py>(
        &self,
        py: Python<'py>,
        q: Vec<f64>,
        base: Option<(f64, f64, f64)>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let b = base.map_or(self.inner.home.base, |(x, y, yaw)| BasePose::new(x, y, yaw));
        Ok(matrix4(py, &self.inner.tool_pose(&b, &joints_of(&q, self.inner.arm.dof(), "q")?)))
    }

    /// The robot as bytes (JSON, format `reachplan.robot/1`): its chain, limits, mount, tool,
    /// base, home and geometry, link meshes' triangles included, and how to make its IK solver
    /// again. An error for a robot with a user's own solver.
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        Ok(pyo3::types::PyBytes::new(py, &self.inner.to_bytes().map_err(err)?))
    }

    /// A robot from the bytes of [`Robot::to_bytes`] (none of its files needed), with the
    /// description's notes `notes`.
    #[staticmethod]
    #[pyo3(signature = (data, notes=None))]
    fn from_bytes(data: &[u8], notes: Option<Vec<String>>) -> PyResult<Self> {
        let inner = reachplan::robot::Robot::from_bytes(data, "the bytes given").map_err(err)?;
        Ok(Self { inner, notes: notes.unwrap_or_default() })
    }

    /// Pickling: rebuilt from its bytes and notes (so it travels to Dask, Ray or
    /// multiprocessing workers).
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Reduced<'py, (Bound<'py, pyo3::types::PyBytes>, Vec<String>)>> {
        Ok((py.get_type::<Self>().getattr("from_bytes")?, (self.to_bytes(py)?, self.notes.clone())))
    }

    fn __repr__(&self) -> String {
        format!("Robot({:?}, joints={:?})", self.inner.name, self.joint_names())
    }
}

/// Every IK configuration `(K, 6)` putting the tool tip at `position` with its z axis along
/// `direction` (world frame) from base pose `base`, the roll about the tool axis sampled.
#[pyfunction]
#[pyo3(signature = (robot, position, direction, base=None, roll_step_deg=30.0))]
fn ik<'py>(
    py: Python<'py>,
    robot: &Robot,
    position: [f64; 3],
    direction: [f64; 3],
    base: Option<(f64, f64, f64)>,
    roll_step_deg: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let r = &robot.inner;
    let b = base.map_or(r.home.base, |(x, y, yaw)| BasePose::new(x, y, yaw));
    let d = reachplan::robot::transform::unit_vector(DVec3::from(direction), 1e-12)
        .ok_or_else(|| fail("direction: the direction is zero"))?;
    let step = RollStep::from_degrees(roll_step_deg).map_err(err)?;
    let configs = py.detach(|| r.ik_target(&b, DVec3::from(position), d, step));
    rows(py, configs.iter().flat_map(|c| c.joints.to_vec()).collect(), r.arm.dof())
}

/// The names of the built-in robots.
#[pyfunction]
fn robots() -> Vec<String> {
    reachplan::robot::presets::names()
}

/// A reachability database: voxels of the robot frame where IK succeeds for sampled tool
/// directions.
#[pyclass(module = "reachplan._reachplan", frozen)]
#[derive(Debug)]
struct ReachDatabase {
    inner: reachplan::reach::ReachDatabase,
}

impl ReachDatabase {
    /// The valid voxels, x fastest: index and grid cell.
    fn valid(&self) -> impl Iterator<Item = (usize, [usize; 3])> + '_ {
        let g = &self.inner.grid;
        (0..g.nz)
            .flat_map(move |k| (0..g.ny).flat_map(move |j| (0..g.nx).map(move |i| [i, j, k])))
            .map(move |[i, j, k]| (g.index(i, j, k), [i, j, k]))
            .filter(|(idx, _)| self.inner.is_valid(*idx))
    }
}

#[pymethods]
impl ReachDatabase {
    /// Voxel edge, m.
    #[getter]
    fn voxel_m(&self) -> f64 {
        self.inner.grid.voxel_m
    }

    /// The centres `(M, 3)` of the valid voxels, robot frame (z from the floor), m.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let g = &self.inner.grid;
        rows(py, self.valid().flat_map(|(_, [i, j, k])| g.center(i, j, k).to_array()).collect(), 3)
    }

    /// Per valid voxel (as `points`), the share of sampled directions reached.
    #[getter]
    fn reached_fraction<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let out: Vec<f64> = self.valid().map(|(idx, _)| self.inner.reached_fraction(idx)).collect();
        Array1::from(out).into_pyarray(py)
    }

    /// The geometric reachable region fitted inside the database: 3 planes and 2 spheres.
    #[pyo3(signature = (z_min_m=0.4, z_max_m=1.2, x_min_m=0.4))]
    fn fit_region<'py>(
        &self,
        py: Python<'py>,
        z_min_m: f64,
        z_max_m: f64,
        x_min_m: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let p = reachplan::reach::RegionParams { z_min_m, z_max_m, x_min_m };
        let r = reachplan::reach::region::fit(&self.inner, &p).map_err(err)?;
        json_to_py(py, &serde_json::to_value(r).map_err(err)?)
    }

    /// The database as bytes: the content of its `.rpdb` file (the robot's fingerprint in it).
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, pyo3::types::PyBytes> {
        pyo3::types::PyBytes::new(py, &self.inner.to_bytes())
    }

    /// A database from the bytes of [`ReachDatabase::to_bytes`] (or of an `.rpdb` file).
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        Ok(Self { inner: reachplan::reach::ReachDatabase::from_bytes(data, "the bytes given").map_err(err)? })
    }

    /// Pickling: rebuilt from its bytes (so it travels to Dask, Ray or multiprocessing workers).
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, pyo3::types::PyBytes>,))> {
        Ok((py.get_type::<Self>().getattr("from_bytes")?, (self.to_bytes(py),)))
    }

    fn __repr__(&self) -> String {
        format!(
            "ReachDatabase({:?}, {} valid voxels of {} m)",
            self.inner.robot,
            self.inner.valid_count(),
            self.voxel_m()
        )
    }
}

/// Builds (or loads from the cache) the reachability database of `robot` for one polar band.
#[pyfunction]
#[pyo3(signature = (robot, params_json, progress=true))]
fn reach_database(
    py: Python<'_>,
    robot: &Robot,
    params_json: &str,
    progress: bool,
) -> PyResult<ReachDatabase> {
    let mut value = serde_json::to_value(reachplan::reach::ReachParams::default()).map_err(err)?;
    let given: serde_json::Value = serde_json::from_str(params_json).map_err(err)?;
    for (k, v) in given.as_object().into_iter().flatten() {
        if value.get(k).is_none() {
            return Err(fail(format!(
                "invalid parameter `reach.{k}`: unknown (known: voxel_m, polar_deg, samples, roll_step_deg, j1_res_deg)"
            )));
        }
        value[k] = v.clone();
    }
    let params: reachplan::reach::ReachParams =
        serde_json::from_value(value).map_err(|e| fail(format!("invalid parameter `reach`: {e}")))?;
    let p = Progress::new(progress);
    let cache = reachplan::reach::file::cache_dir();
    let (db, _) = py
        .detach(|| {
            reachplan::reach::file::load_or_build(&robot.inner, &params, &cache, &|d, n| {
                p.report("reachability", d, n)
            })
        })
        .map_err(err)?;
    Ok(ReachDatabase { inner: db })
}

/// A set cover's answer.
#[pyclass(module = "reachplan._reachplan", frozen, get_all)]
#[derive(Debug)]
struct Cover {
    /// The chosen columns, ascending.
    columns: Vec<usize>,
    /// Their cost.
    cost: f64,
    /// A valid lower bound on the optimal cost.
    lower_bound: f64,
    /// `(cost − lower_bound) / cost`.
    gap: f64,
    /// Why the solver stopped (`optimal`, `time_limit`, …).
    status: String,
    /// Iterations done.
    iterations: u64,
}

#[pymethods]
impl Cover {
    fn __repr__(&self) -> String {
        format!(
            "Cover(cost={}, lower_bound={}, status={:?}, columns={:?})",
            self.cost, self.lower_bound, self.status, self.columns
        )
    }
}

/// The fewest (or cheapest) columns covering every row: `columns[j]` lists the rows column `j`
/// covers.
#[pyfunction]
#[pyo3(signature = (columns, n_rows=None, costs=None, solver="lrg", time_limit_s=10.0, seed=0))]
fn cover(
    py: Python<'_>,
    columns: Vec<Vec<usize>>,
    n_rows: Option<usize>,
    costs: Option<Vec<f64>>,
    solver: &str,
    time_limit_s: f64,
    seed: u64,
) -> PyResult<Cover> {
    let n_rows = n_rows.unwrap_or_else(|| columns.iter().flatten().map(|r| r + 1).max().unwrap_or(0));
    let costs = costs.unwrap_or_else(|| vec![1.0; columns.len()]);
    let problem = CoverProblem::from_columns(n_rows, &columns, costs).map_err(err)?;
    let kind: SolverKind = solver.parse().map_err(err)?;
    let limits = Limits::default().with_time_limit_s(time_limit_s).map_err(err)?.with_seed(seed);
    let r = py.detach(|| kind.solver(limits).solve(&problem));
    if let reachplan::cover::Status::Infeasible { .. } = r.status {
        let rows = problem.uncoverable_rows();
        return Err(fail(format!("no column covers rows {rows:?}")));
    }
    Ok(Cover {
        columns: r.columns,
        cost: r.cost,
        lower_bound: r.lower_bound,
        gap: r.gap,
        status: r.status.name().to_string(),
        iterations: r.iterations,
    })
}

/// A closed tour through points `(N, 2 | 3)` (Euclidean) or of a distance matrix `(N, N)`:
/// `(order, length)`, by iterated local search (deterministic for a seed and iteration budget).
#[pyfunction]
#[pyo3(signature = (points, matrix=false, seed=0, iterations=None, time_limit_s=2.0))]
fn tsp<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    matrix: bool,
    seed: u64,
    iterations: Option<u64>,
    time_limit_s: f64,
) -> PyResult<(Bound<'py, PyArray1<usize>>, f64)> {
    let a = points.as_array();
    let (n, d) = (a.nrows(), a.ncols());
    let mut solver =
        IteratedLocalSearch::default().with_time_limit_s(time_limit_s).map_err(err)?.with_seed(seed);
    if let Some(k) = iterations {
        solver = solver.with_iterations(k);
    }
    let r = if matrix {
        if n != d {
            return Err(fail(format!("matrix: a distance matrix is square, got {n}×{d}")));
        }
        let m = Matrix::new(n, a.iter().copied().collect()).map_err(err)?;
        py.detach(|| solver.solve(&TourProblem::closed(m))).map_err(err)?
    } else {
        match d {
            2 => {
                let pts: Vec<[f64; 2]> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
                py.detach(|| solver.solve(&TourProblem::closed(Euclidean::new(pts)))).map_err(err)?
            }
            3 => {
                let pts: Vec<[f64; 3]> = a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
                py.detach(|| solver.solve(&TourProblem::closed(Euclidean::new(pts)))).map_err(err)?
            }
            _ => return Err(fail(format!("points: 2 or 3 coordinates per point, got {d}"))),
        }
    };
    Ok((Array1::from(r.tour).into_pyarray(py), r.length))
}

/// A plan: base poses, clusters, visits, trajectory, metrics; `write(dir)` writes its files.
#[pyclass(module = "reachplan._reachplan", frozen)]
#[derive(Debug)]
struct Plan {
    outcome: Outcome,
    task: Task,
    robot: reachplan::robot::Robot,
}

impl Plan {
    /// The robot's number of joints (the width of the joint arrays).
    fn dof(&self) -> usize {
        self.robot.arm.dof()
    }
}

#[pymethods]
impl Plan {
    /// Base poses `(C, 3)`: x, y (m), yaw (rad), one per cluster.
    #[getter]
    fn base_poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows(
            py,
            self.outcome.plan.clusters.iter().flat_map(|c| [c.base.x, c.base.y, c.base.yaw]).collect(),
            3,
        )
    }

    /// The targets of each cluster (indices into the targets), one array per base pose.
    #[getter]
    fn clusters<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<usize>>> {
        self.outcome.plan.clusters.iter().map(|c| PyArray1::from_slice(py, &c.targets)).collect()
    }

    /// Per target, its cluster (−1 where unreachable).
    #[getter]
    fn cluster_of<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let mut out = vec![-1i64; self.outcome.plan.targets.len()];
        for (c, cl) in self.outcome.plan.clusters.iter().enumerate() {
            for &t in &cl.targets {
                out[t] = c as i64;
            }
        }
        Array1::from(out).into_pyarray(py)
    }

    /// The visits in execution order `(V, 2)`: target index, cluster index (empty before the
    /// sequence stage).
    #[getter]
    fn visits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<usize>>> {
        let v = self.outcome.plan.visits.as_deref().unwrap_or(&[]);
        rows(py, v.iter().flat_map(|v| [v.target, v.cluster]).collect(), 2)
    }

    /// The arm's joints `(V, 6)` at each visit (the pre-pose), rad.
    #[getter]
    fn visit_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let v = self.outcome.plan.visits.as_deref().unwrap_or(&[]);
        rows(py, v.iter().flat_map(|v| v.joints.to_vec()).collect(), self.dof())
    }

    /// The trajectory `(S, 4 + n)`: t (s), base x, y (m), yaw (rad), the n joints (rad); empty
    /// before the motion stage.
    #[getter]
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let s = self.outcome.plan.trajectory.as_deref().unwrap_or(&[]);
        let mut out = Vec::with_capacity(10 * s.len());
        for s in s {
            out.push(s.t);
            out.extend(s.base);
            out.extend(s.joints.iter());
        }
        rows(py, out, 4 + self.dof())
    }

    /// Joint velocities `(S, 6)` at the trajectory's samples, rad/s.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let s = self.outcome.plan.trajectory.as_deref().unwrap_or(&[]);
        rows(py, s.iter().flat_map(|s| s.velocities.to_vec()).collect(), self.dof())
    }

    /// Joint accelerations `(S, 6)` at the trajectory's samples, rad/s².
    #[getter]
    fn accelerations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let s = self.outcome.plan.trajectory.as_deref().unwrap_or(&[]);
        rows(py, s.iter().flat_map(|s| s.accelerations.to_vec()).collect(), self.dof())
    }

    /// Per sample, its phase: `transfer`, `rapid_approach`, `feed`, `dwell`, `retract`,
    /// `feed_retract`, `base`, `whole_body`.
    #[getter]
    fn phases(&self) -> Vec<&'static str> {
        self.outcome.plan.trajectory.as_deref().unwrap_or(&[]).iter().map(|s| s.phase.name()).collect()
    }

    /// The plan's numbers (`plan.json`'s `metrics`).
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serde_json::to_value(&self.outcome.plan.metrics).map_err(err)?)
    }

    /// The cover's summary (solver, cost, lower bound, status).
    #[getter]
    fn cover<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serde_json::to_value(&self.outcome.plan.cover).map_err(err)?)
    }

    /// Wall times per stage, s (`timing.json`).
    #[getter]
    fn timing<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serde_json::to_value(&self.outcome.timing).map_err(err)?)
    }

    /// Targets no floor point reaches (with `allow_unreachable`), by name.
    #[getter]
    fn unreachable(&self) -> Vec<String> {
        let p = &self.outcome.plan;
        p.unreachable.iter().map(|&i| p.targets[i].name.clone()).collect()
    }

    /// The target names, in input order.
    #[getter]
    fn target_names(&self) -> Vec<String> {
        self.outcome.plan.targets.iter().map(|t| t.name.clone()).collect()
    }

    /// The plan file's text (`plan.json`).
    fn to_json(&self) -> String {
        self.outcome.plan.to_json()
    }

    /// Writes the files `reachplan plan` writes (plan.json, trajectory.csv, trajectory.yaml,
    /// plan.mcap, report.html, …) into `dir`, each atomically; returns their names.
    fn write(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<String>> {
        py.detach(|| {
            let files = reachplan::export::files(&self.outcome, &self.task, &self.robot, None, &dir)?;
            reachplan::export::write_all(&dir, &files)?;
            Ok::<_, reachplan::Error>(files.into_iter().map(|f| f.name).collect())
        })
        .map_err(err)
    }

    /// The plan as bytes: the plan, its trajectory's rates, timing, bigraph, databases, task
    /// and robot (format `reachplan.outcome/1`); `from_bytes` gives back a plan with the same
    /// `to_json()` that writes the same files.
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let bytes = py
            .detach(|| reachplan::plan::snapshot::to_bytes(&self.outcome, &self.task, &self.robot))
            .map_err(err)?;
        Ok(pyo3::types::PyBytes::new(py, &bytes))
    }

    /// A plan from the bytes of [`Plan::to_bytes`].
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        let (outcome, task, robot) =
            py.detach(|| reachplan::plan::snapshot::from_bytes(data, "the bytes given")).map_err(err)?;
        Ok(Self { outcome, task, robot })
    }

    /// Pickling: rebuilt from its bytes (so a plan made on a Dask, Ray or multiprocessing
    /// worker comes back whole).
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, pyo3::types::PyBytes>,))> {
        Ok((py.get_type::<Self>().getattr("from_bytes")?, (self.to_bytes(py)?,)))
    }

    fn __repr__(&self) -> String {
        let p = &self.outcome.plan;
        format!(
            "Plan({:?} on {:?}: {} targets, {} base poses)",
            p.task,
            p.robot.name,
            p.targets.len(),
            p.clusters.len()
        )
    }
}

/// Sets `path = value` in the configuration's JSON; a bare name is looked up among the leaves
/// (`seed` sets the plan's and the RRT's, as the CLI's `--seed` does).
fn set_param(config: &mut serde_json::Value, key: &str, value: serde_json::Value) -> PyResult<()> {
    fn leaves(v: &serde_json::Value, prefix: &str, out: &mut Vec<String>) {
        if let Some(o) = v.as_object() {
            for (k, x) in o {
                let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                out.push(path.clone());
                leaves(x, &path, out);
            }
        }
    }
    let mut all = Vec::new();
    leaves(config, "", &mut all);
    let paths: Vec<String> = if key == "seed" {
        vec!["seed".into(), "rrt.seed".into()]
    } else if key.contains('.') || config.get(key).is_some() {
        vec![key.to_string()]
    } else {
        let found: Vec<String> = all.iter().filter(|p| p.rsplit('.').next() == Some(key)).cloned().collect();
        match found.len() {
            1 => found,
            0 => {
                return Err(fail(format!(
                    "invalid parameter `{key}`: unknown (see `reachplan init` for every parameter)"
                )));
            }
            _ => {
                return Err(fail(format!(
                    "invalid parameter `{key}`: ambiguous, give one of {}",
                    found.join(", ")
                )));
            }
        }
    };
    for path in paths {
        if !all.contains(&path) {
            return Err(fail(format!(
                "invalid parameter `{path}`: unknown (see `reachplan init` for every parameter)"
            )));
        }
        let mut at = &mut *config;
        for part in path.split('.') {
            at = &mut at[part];
        }
        *at = value.clone();
    }
    Ok(())
}

/// Plans a task (the CLI's `plan`). See `reachplan.plan` for the arguments.
#[pyfunction]
#[pyo3(signature = (targets_path=None, targets=None, names=None, scene_path=None, robot=None, scenario=None, panel_targets=None, config_path=None, method=None, params_json="{}", progress=true))]
#[allow(clippy::too_many_arguments)]
fn plan(
    py: Python<'_>,
    targets_path: Option<PathBuf>,
    targets: Option<PyReadonlyArray2<'_, f64>>,
    names: Option<Vec<String>>,
    scene_path: Option<PathBuf>,
    robot: Option<Bound<'_, Robot>>,
    scenario: Option<String>,
    panel_targets: Option<usize>,
    config_path: Option<PathBuf>,
    method: Option<String>,
    params_json: &str,
    progress: bool,
) -> PyResult<Plan> {
    let run = config_path.as_deref().map(reachplan::config::RunConfig::load).transpose().map_err(err)?;
    // The parameters first: a bad one is reported before any file is read.
    let base = run.as_ref().map_or_else(PlanConfig::default, |c| c.plan.clone());
    let mut value = serde_json::to_value(&base).map_err(err)?;
    let given: serde_json::Value = serde_json::from_str(params_json).map_err(err)?;
    for (k, v) in given.as_object().into_iter().flatten() {
        set_param(&mut value, k, v.clone())?;
    }
    let config: PlanConfig =
        serde_json::from_value(value).map_err(|e| fail(format!("invalid parameter: {e}")))?;
    config.validate().map_err(err)?;
    let method: Method = match (&method, &run) {
        (Some(m), _) => m.parse().map_err(err)?,
        (None, Some(c)) => c.method,
        (None, None) => Method::default(),
    };
    // The task: an array, files, a configuration's or a scenario (as the CLI's flags: a scene
    // needs targets, a scenario has its own).
    let from_array = targets.is_some();
    if scene_path.is_some() && !from_array && targets_path.is_none() {
        return Err(fail("scene: needs targets= (a targets file or an (N, 6) array)"));
    }
    if scenario.is_some() && (from_array || targets_path.is_some()) {
        return Err(fail(
            "scenario: a built-in task has its own targets; give targets= and scene=, or scenario=",
        ));
    }
    let task = match (targets, &targets_path, &scene_path, &run) {
        (Some(a), None, Some(s), _) => {
            let a = a.as_array();
            if a.ncols() != 6 {
                return Err(fail(format!("targets: rows of x, y, z, dx, dy, dz, got {} columns", a.ncols())));
            }
            let rows: Vec<[f64; 6]> = a.rows().into_iter().map(|r| std::array::from_fn(|i| r[i])).collect();
            let targets = targets::from_rows(&rows, names.as_deref(), "targets").map_err(err)?;
            let scene = reachplan::task::Scene::load(s).map_err(err)?;
            Task { name: "targets".into(), targets, scene }
        }
        (None, Some(t), Some(s), _) => Task::from_files(t, s).map_err(err)?,
        (_, _, None, _) if from_array || targets_path.is_some() => {
            return Err(fail("targets need a scene: give scene= (a scene file, JSON)"));
        }
        (_, Some(_), Some(_), _) => return Err(fail("give targets= as a file or an array, not both")),
        (None, None, _, Some(c)) if scenario.is_none() => c.task().map_err(err)?,
        _ => match scenario.as_deref().unwrap_or("wing") {
            "panel" => scenarios::panel(panel_targets.unwrap_or(10_000)).map_err(err)?,
            name => scenarios::scenario(name).map_err(err)?,
        },
    };
    let home = HomeOverride::default();
    let robot = match (robot, &run) {
        (Some(r), _) => reachplan::plan::config::resolve_home(
            r.get().inner.clone(),
            &task.scene,
            &scene_label(&scene_path, &task),
            &home,
        ),
        (None, Some(c)) if scene_path.is_none() && !from_array && targets_path.is_none() => {
            c.robot_at_home(&task)
        }
        (None, Some(c)) => c.robot().and_then(|r| {
            reachplan::plan::config::resolve_home(r, &task.scene, &scene_label(&scene_path, &task), &home)
        }),
        (None, None) => reachplan::robot::presets::preset("vs087-ridgeback-drill").and_then(|r| {
            reachplan::plan::config::resolve_home(r, &task.scene, &scene_label(&scene_path, &task), &home)
        }),
    }
    .map_err(err)?;
    let p = Progress::new(progress);
    let outcome = py
        .detach(|| reachplan::compare::run(&robot, &task, &config, method, &|s, d, n| p.report(s, d, n)))
        .map_err(|e| {
            fail(reachplan::plan::describe_error(&e, targets_path.as_deref(), scene_path.as_deref(), &robot))
        })?;
    Ok(Plan { outcome, task, robot })
}

fn scene_label(scene: &Option<PathBuf>, task: &Task) -> String {
    match scene {
        Some(p) => p.display().to_string(),
        None => format!("built-in {}", task.name),
    }
}

/// The native module.
#[pymodule]
fn _reachplan(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ReachplanError", m.py().get_type::<ReachplanError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Robot>()?;
    m.add_class::<Plan>()?;
    m.add_class::<ReachDatabase>()?;
    m.add_class::<Cover>()?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(ik, m)?)?;
    m.add_function(wrap_pyfunction!(robots, m)?)?;
    m.add_function(wrap_pyfunction!(reach_database, m)?)?;
    m.add_function(wrap_pyfunction!(cover, m)?)?;
    m.add_function(wrap_pyfunction!(tsp, m)?)?;
    Ok(())
}
