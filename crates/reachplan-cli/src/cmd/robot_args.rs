//! The robot-selecting options shared by several commands.

use reachplan::robot::{self, IkChoice, Robot};
use std::path::PathBuf;

/// `--robot NAME | --urdf FILE | --robot-file FILE.toml`.
#[derive(Debug, Clone, clap::Args)]
pub struct RobotArgs {
    /// A preset (see `reachplan robots`).
    #[arg(long, conflicts_with_all = ["urdf", "robot_file"])]
    pub robot: Option<String>,
    /// An arm from a URDF file (fixed arm, no tool).
    #[arg(long, conflicts_with = "robot_file")]
    pub urdf: Option<PathBuf>,
    /// The URDF's tip link (default `tool0`, else `flange`).
    #[arg(long, requires = "urdf")]
    pub tip_link: Option<String>,
    /// A robot description file (TOML; `reachplan init` writes an annotated one).
    #[arg(long)]
    pub robot_file: Option<PathBuf>,
}

impl RobotArgs {
    /// Loads the robot, `default` when nothing is given.
    pub fn load(&self, default: &str) -> anyhow::Result<Robot> {
        if let Some(path) = &self.urdf {
            // Velocities must be in the URDF (no flag gives them); collisions are not read yet.
            let options = robot::urdf::UrdfOptions {
                velocity_required: true,
                ..robot::urdf::UrdfOptions::kinematics(self.tip_link.as_deref())
            };
            let model = robot::urdf::UrdfModel::load(path, &options)?;
            for note in &model.notes {
                eprintln!("note: {note}");
            }
            // A URDF has no acceleration limits: they must be given (the flag is to come).
            let acceleration_limits_deg_s2: Option<[f64; 6]> = None;
            let acc = acceleration_limits_deg_s2.ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: a URDF gives no acceleration limits: pass `--acceleration-limits-deg-s2 \
                     A1,A2,A3,A4,A5,A6` (°/s²), or describe the arm in a robot file (`--robot-file`, key \
                     `arm.acceleration_limits_deg_s2`)",
                    path.display()
                )
            })?;
            let chain = model.chain;
            let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let vel = std::array::from_fn(|i| chain.joints[i].velocity.unwrap_or(0.0));
            let arm = robot::Arm::new(name.clone(), chain, vel, acc.map(f64::to_radians), IkChoice::Auto)?;
            // A URDF carries no collision geometry here: the documented default from the chain.
            let geometry = robot::RobotGeometry::derived(&arm, &robot::Iso3::IDENTITY);
            return Ok(Robot {
                name,
                arm,
                mount: robot::Iso3::IDENTITY,
                tool: robot::Iso3::IDENTITY,
                base: None,
                home: robot::Home { base: robot::BasePose::default(), arm: [0.0; 6] },
                geometry,
            });
        }
        if let Some(path) = &self.robot_file {
            // The library's errors name the file and the field.
            return Ok(robot::description::load(path)?);
        }
        Ok(robot::presets::preset(self.robot.as_deref().unwrap_or(default))?)
    }
}
