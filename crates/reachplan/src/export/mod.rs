//! What `plan` writes, and the exports for ROS 2 users.
//!
//! - [`files`]: every file of a plan's output folder, as bytes, and [`write_all`] writing them
//!   atomically (the CLI and the Python package write the same files through it);
//! - [`ros`]: `trajectory.yaml`, the trajectory as `trajectory_msgs/JointTrajectory` segments and
//!   the base path as a `nav_msgs/Path`;
//! - [`urdf`]: `robot.urdf`, the robot with its collision shapes (base, arm, tool);
//! - [`mcap`]: `plan.mcap`, the plan as an MCAP recording (`/joint_states`, `/tf`, the targets as
//!   markers, the robot description, the trajectory segments), a ROS 2 bag (CDR, `ros2msg`
//!   schemas: [`cdr`]);
//! - `workpiece.stl` ([`WORKPIECE_FILE`]): the scene's workpiece in `map`, which the recording
//!   refers to when the mesh is too big to carry ([`EMBEDDED_TRIANGLES_MAX`]).
//!
//! Both exports name the frames the same way ([`Frames`]): `map` (the scene), the mobile base
//! (`base_footprint`), the arm's own links from its description, then `tool_tip`.

use std::path::{Path, PathBuf};

use crate::compare::{self, CompareRow};
use crate::error::{Error, Result};
use crate::plan::Outcome;
use crate::robot::Robot;
use crate::task::Task;

pub mod cdr;
pub mod mcap;
pub mod ros;
pub mod urdf;

pub use crate::robot::frames::Frames;

/// The workpiece's file in the output folder: binary STL, metres, in `map` (the scene's frame).
pub const WORKPIECE_FILE: &str = "workpiece.stl";

/// The most workpiece triangles `plan.mcap` carries in a marker (a triangle list: the recording
/// shows the part on its own). A bigger mesh — a CAD surface — is written once, as
/// [`WORKPIECE_FILE`], and the recording's marker refers to it by its `file://` URI.
pub const EMBEDDED_TRIANGLES_MAX: usize = 20_000;

/// One file of a plan's output folder.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputFile {
    /// File name in the folder.
    pub name: String,
    /// Content.
    pub bytes: Vec<u8>,
}

/// Every file `plan` writes for an outcome into `folder`: `robot.urdf`, `plan.json`,
/// `timing.json`, `clusters.svg`, the trajectory CSV (or its pieces), `trajectory.yaml` and
/// `plan.mcap` (with a trajectory), `compare.json` (with a comparison), `report.html`,
/// `reach.svg`, `workpiece.stl` (with a workpiece), in that order; each is built on its own, in
/// parallel. `folder` counts only for a workpiece of more than [`EMBEDDED_TRIANGLES_MAX`]
/// triangles: the recording names its file by the absolute path.
pub fn files(
    outcome: &Outcome,
    task: &Task,
    robot: &Robot,
    comparison: Option<&[CompareRow]>,
    folder: &Path,
) -> Result<Vec<OutputFile>> {
    use rayon::prelude::*;
    let p = &outcome.plan;
    let workpiece = mcap::WorkpieceMarker::for_scene(&task.scene, &absolute(folder)?.join(WORKPIECE_FILE));
    let one = |name: &str, bytes: Vec<u8>| Ok(vec![OutputFile { name: name.into(), bytes }]);
    type Job<'a> = Box<dyn Fn() -> Result<Vec<OutputFile>> + Sync + 'a>;
    let jobs: Vec<Job> = vec![
        Box::new(|| one(urdf::FILE, urdf::robot_urdf(robot).into_bytes())),
        Box::new(|| one("plan.json", p.to_json().into_bytes())),
        Box::new(|| {
            let timing = serde_json::to_string_pretty(&outcome.timing).expect("the timing serialises") + "\n";
            one("timing.json", timing.into_bytes())
        }),
        Box::new(|| one("clusters.svg", crate::report::svg::clusters_svg(outcome, task, robot).into_bytes())),
        Box::new(|| {
            Ok(p.trajectory_files()
                .into_iter()
                .map(|(name, csv)| OutputFile { name, bytes: csv.into_bytes() })
                .collect())
        }),
        Box::new(|| match ros::trajectory_yaml(p, robot) {
            Some(yaml) => one(ros::FILE, yaml.into_bytes()),
            None => Ok(Vec::new()),
        }),
        Box::new(|| match p.trajectory {
            Some(_) => one(mcap::FILE, mcap::plan_mcap(p, task, robot, &workpiece)?),
            None => Ok(Vec::new()),
        }),
        Box::new(|| match comparison {
            Some(rows) => one("compare.json", (compare::rows_json(rows) + "\n").into_bytes()),
            None => Ok(Vec::new()),
        }),
        Box::new(|| {
            one(
                "report.html",
                crate::report::html::report_html(outcome, task, robot, comparison).into_bytes(),
            )
        }),
        Box::new(|| match (outcome.databases.first(), p.regions.first()) {
            (Some(db), Some(r)) => one("reach.svg", crate::reach::plot::svg(db, Some(r), None).into_bytes()),
            _ => Ok(Vec::new()),
        }),
        Box::new(|| match &task.scene.workpiece {
            Some(w) => one(WORKPIECE_FILE, crate::task::stl::to_binary_stl(&w.mesh)),
            None => Ok(Vec::new()),
        }),
    ];
    let built: Vec<Result<Vec<OutputFile>>> = jobs.par_iter().map(|job| job()).collect();
    let mut out = Vec::new();
    for b in built {
        out.extend(b?);
    }
    Ok(out)
}

/// The files of a fleet's folder, beside each robot's own in `robot_K/` ([`files`]): the
/// fleet's `plan.json`, and with trajectories `plan.mcap`, every robot on the shared clock
/// ([`mcap::fleet_mcap`]; a large workpiece named by `robot_0/workpiece.stl`).
pub fn fleet_files(
    fleet: &crate::fleet::FleetPlan,
    scene: &crate::task::Scene,
    robots: &[Robot],
    folder: &Path,
) -> Result<Vec<OutputFile>> {
    let mut out = vec![OutputFile { name: "plan.json".into(), bytes: fleet.to_json().into_bytes() }];
    if fleet.fleet.iter().any(|e| e.plan.trajectory.is_some()) {
        let stl = absolute(folder)?.join("robot_0").join(WORKPIECE_FILE);
        let workpiece = mcap::WorkpieceMarker::for_scene(scene, &stl);
        let plans: Vec<(&crate::plan::Plan, &Robot)> =
            fleet.fleet.iter().map(|e| &e.plan).zip(robots).collect();
        out.push(OutputFile { name: mcap::FILE.into(), bytes: mcap::fleet_mcap(&plans, scene, &workpiece)? });
    }
    Ok(out)
}

/// `path` made absolute against the working folder (not resolved: a link stays a link).
fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).map_err(|e| Error::io(path, e))
}

/// Writes `files` into `dir` (created if missing), each atomically, then removes the trajectory
/// files of an earlier run that these do not have: a `trajectory.csv` left next to a partial
/// plan would pass for one a cell could run, a `plan.mcap` next to a plan without motion for
/// its recording, a `workpiece.stl` next to a plan of another scene for its part.
pub fn write_all(dir: &Path, files: &[OutputFile]) -> Result<()> {
    for f in files {
        crate::io::write_atomic(&dir.join(&f.name), &f.bytes)?;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let ours = name == "trajectory.csv"
            || name == ros::FILE
            || name == mcap::FILE
            || name == WORKPIECE_FILE
            || name
                .strip_prefix("trajectory.part")
                .and_then(|r| r.strip_suffix(".csv"))
                .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
        if ours && !files.iter().any(|f| f.name == name) {
            let _ = std::fs::remove_file(e.path());
        }
    }
    Ok(())
}

/// Nanoseconds since the plan's start, rounded (both exports stamp with it: a time read back is
/// within 0.5 ns of the sample's).
pub fn nanoseconds(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// `{sec, nanosec}` of a time in nanoseconds.
pub fn sec_nanosec(ns: u64) -> (u64, u32) {
    (ns / 1_000_000_000, (ns % 1_000_000_000) as u32)
}
