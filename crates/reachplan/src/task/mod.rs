//! Targets and scenes: what the robot must visit and where it may stand.
//!
//! - **Input**: targets from CSV (header-driven) or JSON, a scene from JSON (floor region and
//!   grid, obstacle boxes, workpiece STL with scale and transform, home pose), or a built-in
//!   scenario ([`scenarios`]).
//! - **Output**: a [`Task`]: `Vec<Target>` (unit approach directions) and a [`Scene`].
//! - **Failure**: every malformed value is an [`Error::Parse`](crate::Error::Parse) naming the
//!   file, the line and the column or field.

pub mod cycle;
pub mod scenarios;
pub mod scene;
pub mod stl;
pub mod targets;

pub use scenarios::{Task, scenario};
pub use scene::{BoxObstacle, FloorObstacles, FloorRegion, Scene, Workpiece};
pub use stl::TriMesh;
pub use targets::Target;

use std::path::Path;

impl Task {
    /// A task from a targets file (CSV or JSON) and a scene file (JSON).
    pub fn from_files(targets: &Path, scene: &Path) -> crate::Result<Task> {
        let name = targets.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Ok(Task { name, targets: targets::load(targets)?, scene: Scene::load(scene)? })
    }
}
