//! The robot-selecting options shared by several commands, and the robot file that
//! `reachplan init --robot-from-urdf` writes from them.
//!
//! An arm given by `--urdf` goes through the same builder as a robot description file
//! ([`RobotFile`]): the flags below are that file's keys, so `--urdf F --mount … --mobile-base ridgeback`
//! and the file `init --robot-from-urdf F --mount … --mobile-base ridgeback` writes give the same robot.

use anyhow::Context;
use reachplan::robot::description::{
    ArmSpec, BaseSpec, DrillSpec, GeometrySpec, HomeSpec, RobotFile, ToolShapeKind, ToolShapeSpec, Uses,
};
use reachplan::robot::{self, HomeOverride, HomeSource, Iso3, Robot, XyzRpy};
use std::path::{Path, PathBuf};

use super::args::{parse_list, parse_values};

/// `--robot NAME | --urdf FILE [--mount …] [--tool …] [--base …] | --robot-file FILE.toml`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RobotArgs {
    /// A preset (see `reachplan robots`).
    #[arg(long, conflicts_with_all = ["urdf", "robot_file"])]
    pub robot: Option<String>,
    /// An arm from a URDF file; `--mount`, `--tool`, `--mobile-base`, `--home-deg` and the limits
    /// complete it into a robot (or write them to a file once: `reachplan init --robot-from-urdf`).
    #[arg(long, conflicts_with = "robot_file")]
    pub urdf: Option<PathBuf>,
    #[command(flatten)]
    pub urdf_parts: UrdfParts,
    /// A robot description file (TOML; `reachplan init` writes an annotated one).
    #[arg(long)]
    pub robot_file: Option<PathBuf>,
    /// A folder searched first for a URDF's `package://` meshes (it may be a package, hold
    /// one, or hold one a few folders down); repeat it for several. Robot file:
    /// `arm.package_path` (these come first).
    #[arg(long, value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
}

/// What a URDF arm needs to become a robot (each flag a key of the robot file).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct UrdfParts {
    /// The URDF's tip link (default `tool0`, else `flange`).
    #[arg(long)]
    pub tip_link: Option<String>,
    /// The arm's base link in the mobile base frame: `x,y,z` m or `x,y,z,roll,pitch,yaw` (m,
    /// degrees). Robot file: `[mount]`. Default: at the base frame's origin (floor level).
    #[arg(long, allow_hyphen_values = true)]
    pub mount: Option<String>,
    /// The tool tip in the tip link's frame, `x,y,z` or `x,y,z,roll,pitch,yaw` (m, degrees);
    /// its z axis is the approach direction. Robot file: `[tool]`. Default: the tip link itself.
    #[arg(long, allow_hyphen_values = true)]
    pub tool: Option<String>,
    /// The mobile base: `ridgeback` (Clearpath Ridgeback, the paper's) or `none` (an arm on a
    /// fixed stand). Robot file: `[base]`. Default: none.
    #[arg(long)]
    pub mobile_base: Option<String>,
    /// A 7-axis arm's redundant joint, held on a grid by its IK (default: chosen so that the
    /// other six have a closed form). Robot file: `arm.redundant_joint`.
    #[arg(long)]
    pub redundant_joint: Option<String>,
    /// The step of the redundant joint's grid, degrees (default 30). Robot file:
    /// `arm.redundant_step_deg`.
    #[arg(long)]
    pub redundant_step_deg: Option<f64>,
    /// The home arm configuration, one value per joint in degrees, for any robot: over the scene's
    /// `arm_home_deg` and the robot's own. With `--urdf` (and `init --robot-from-urdf`) the
    /// robot file's `home.arm_deg`.
    #[arg(long, allow_hyphen_values = true)]
    pub home_deg: Option<String>,
    /// The home base pose `x,y,yaw` (m, m, degrees), for any robot: over the scene's
    /// `base_home` and the robot's own. With `--urdf` (and `init --robot-from-urdf`) the robot
    /// file's `home.base`.
    #[arg(long, allow_hyphen_values = true)]
    pub home_base: Option<String>,
    /// Joint velocity limits, degrees/s: one value for every joint or one per joint (default:
    /// the URDF's).
    /// Robot file: `arm.velocity_limits_deg_s`.
    #[arg(long)]
    pub velocity_limits_deg_s: Option<String>,
    /// Joint acceleration limits, degrees/s²: one value for every joint or one per joint (a URDF
    /// has none).
    /// Robot file: `arm.acceleration_limits_deg_s2`.
    #[arg(long)]
    pub acceleration_limits_deg_s2: Option<String>,
    /// A drill on the tool's axis ending at the tool tip: `BIT_LENGTH_M,BIT_RADIUS_M` (the
    /// paper's spindle, 0.20 m long and 0.04 m in radius, behind it) or
    /// `BIT_LENGTH_M,BIT_RADIUS_M,SPINDLE_LENGTH_M,SPINDLE_RADIUS_M`, with a bracket from the
    /// flange to the axis. Robot file: the same three `[[geometry.tool]]` shapes (`init
    /// --robot-from-urdf` writes them). Default: a stand-in capsule, which the drilling cycle
    /// cannot put into a hole.
    #[arg(long, value_name = "BIT_LENGTH_M,BIT_RADIUS_M[,SPINDLE_LENGTH_M,SPINDLE_RADIUS_M]")]
    pub drill: Option<String>,
}

/// The robot file's keys and the flags that give them, for error messages about a URDF arm.
const FLAG_OF_KEY: [(&str, &str); 11] = [
    ("geometry.tool", "--drill"),
    ("arm.redundant_joint", "--redundant-joint"),
    ("arm.redundant_step_deg", "--redundant-step-deg"),
    ("arm.acceleration_limits_deg_s2", "--acceleration-limits-deg-s2"),
    ("arm.velocity_limits_deg_s", "--velocity-limits-deg-s"),
    ("arm.tip_link", "--tip-link"),
    ("home.arm_deg", "--home-deg"),
    ("home.base", "--home-base"),
    ("mount", "--mount"),
    ("tool", "--tool"),
    ("base", "--mobile-base"),
];

/// `x,y,z` or `x,y,z,roll,pitch,yaw` (m, degrees) as a URDF-convention pose (radians).
fn pose_flag(s: &str, flag: &str) -> anyhow::Result<XyzRpy> {
    let n = s.split(',').count();
    let v: [f64; 6] = match n {
        3 => {
            let [x, y, z] = parse_list::<3>(s, flag)?;
            [x, y, z, 0.0, 0.0, 0.0]
        }
        _ => parse_list::<6>(s, flag).context("expected x,y,z or x,y,z,roll,pitch,yaw")?,
    };
    Ok(XyzRpy { xyz: [v[0], v[1], v[2]], rpy: [v[3], v[4], v[5]].map(f64::to_radians) })
}

/// `--drill`'s tool shapes for the tool frame `tool`.
fn drill_flag(s: &str, tool: &XyzRpy) -> anyhow::Result<Vec<ToolShapeSpec>> {
    let v = parse_values(s, "--drill")?;
    let spec = match v[..] {
        [l, r] => DrillSpec::with_paper_spindle(l, r),
        [l, r, sl, sr] => {
            DrillSpec { bit_length_m: l, bit_radius_m: r, spindle_length_m: sl, spindle_radius_m: sr }
        }
        _ => anyhow::bail!(
            "--drill: expected BIT_LENGTH_M,BIT_RADIUS_M or BIT_LENGTH_M,BIT_RADIUS_M,SPINDLE_LENGTH_M,SPINDLE_RADIUS_M, got {} values",
            v.len()
        ),
    };
    spec.tool_shapes(&Iso3::from(*tool)).map_err(|m| anyhow::anyhow!("--drill: {m}"))
}

/// One value for every joint, or one per joint (the robot file checks the count).
fn per_joint(s: &str, flag: &str) -> anyhow::Result<Vec<f64>> {
    let v = parse_values(s, flag)?;
    anyhow::ensure!(
        v.len() <= robot::MAX_JOINTS,
        "{flag}: at most {} values, got {}",
        robot::MAX_JOINTS,
        v.len()
    );
    Ok(v)
}

impl UrdfParts {
    /// The first of these flags that was given, if any (for `init`, they describe a URDF arm).
    pub fn first_given(&self) -> Option<&'static str> {
        [(self.home_deg.is_some(), "--home-deg"), (self.home_base.is_some(), "--home-base")]
            .into_iter()
            .find_map(|(given, flag)| given.then_some(flag))
            .or_else(|| self.first_urdf_only())
    }

    /// The first flag given that means something only with a URDF (every one but the home's).
    fn first_urdf_only(&self) -> Option<&'static str> {
        [
            (self.tip_link.is_some(), "--tip-link"),
            (self.mount.is_some(), "--mount"),
            (self.tool.is_some(), "--tool"),
            (self.mobile_base.is_some(), "--mobile-base"),
            (self.velocity_limits_deg_s.is_some(), "--velocity-limits-deg-s"),
            (self.acceleration_limits_deg_s2.is_some(), "--acceleration-limits-deg-s2"),
            (self.redundant_joint.is_some(), "--redundant-joint"),
            (self.redundant_step_deg.is_some(), "--redundant-step-deg"),
            (self.drill.is_some(), "--drill"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag))
    }

    /// `--home-base` and `--home-deg` as the top layer of the home's precedence.
    pub fn home_override(&self) -> anyhow::Result<HomeOverride> {
        let base = self.home_base.as_deref().map(|s| parse_list::<3>(s, "--home-base")).transpose()?;
        let arm = self.home_deg.as_deref().map(|s| per_joint(s, "--home-deg")).transpose()?;
        Ok(HomeOverride {
            base: base.map(|[x, y, yaw]| {
                (robot::BasePose::new(x, y, yaw.to_radians()), HomeSource::flag("--home-base"))
            }),
            arm: arm.map(|a| {
                (robot::Joints::from_slice(&a).map(f64::to_radians), HomeSource::flag("--home-deg"))
            }),
        })
    }

    /// The robot file these flags describe for the URDF at `urdf` (named as given).
    pub fn robot_file(&self, urdf: &Path) -> anyhow::Result<RobotFile> {
        let name = urdf
            .file_name()
            .map(|s| s.to_string_lossy().trim_end_matches(".urdf").to_string())
            .unwrap_or_default();
        let base = match self.mobile_base.as_deref() {
            None | Some("none") => None,
            Some("ridgeback") => Some(BaseSpec::from(&robot::presets::ridgeback())),
            Some(other) => anyhow::bail!("--mobile-base: unknown base `{other}` (known: ridgeback, none)"),
        };
        let home_base = self.home_base.as_deref().map(|s| parse_list::<3>(s, "--home-base")).transpose()?;
        let home_arm = self.home_deg.as_deref().map(|s| per_joint(s, "--home-deg")).transpose()?;
        let tool = self.tool.as_deref().map(|s| pose_flag(s, "--tool")).transpose()?.unwrap_or_default();
        let drill = self.drill.as_deref().map(|s| drill_flag(s, &tool)).transpose()?;
        Ok(RobotFile {
            name,
            arm: ArmSpec {
                urdf: Some(urdf.display().to_string()),
                tip_link: self.tip_link.clone(),
                redundant_joint: self.redundant_joint.clone(),
                redundant_step_deg: self.redundant_step_deg,
                velocity_limits_deg_s: self
                    .velocity_limits_deg_s
                    .as_deref()
                    .map(|s| per_joint(s, "--velocity-limits-deg-s"))
                    .transpose()?,
                acceleration_limits_deg_s2: self
                    .acceleration_limits_deg_s2
                    .as_deref()
                    .map(|s| per_joint(s, "--acceleration-limits-deg-s2"))
                    .transpose()?,
                ..ArmSpec::default()
            },
            mount: self.mount.as_deref().map(|s| pose_flag(s, "--mount")).transpose()?.unwrap_or_default(),
            tool,
            base,
            home: HomeSpec { base: home_base.unwrap_or_default(), arm_deg: home_arm },
            geometry: GeometrySpec { tool: drill, ..Default::default() },
        })
    }
}

impl RobotArgs {
    /// Loads the robot, `default` when nothing is given, at the home that `--home-base` and
    /// `--home-deg` give (else its own; a scene's comes between them, see
    /// [`reachplan::plan::config::resolve_home`]).
    pub fn load(&self, default: &str) -> anyhow::Result<Robot> {
        self.load_for(default, Uses::Everything)
    }

    /// [`RobotArgs::load`] for a command that uses `uses` of the robot (its kinematics alone:
    /// no collision mesh is read).
    pub fn load_for(&self, default: &str, uses: Uses) -> anyhow::Result<Robot> {
        if let (None, Some(flag)) = (&self.urdf, self.urdf_parts.first_urdf_only()) {
            anyhow::bail!(
                "{flag} completes a URDF arm: it needs --urdf (a robot file or preset has its own)"
            );
        }
        let robot = if let Some(path) = &self.urdf {
            let mut file = self.urdf_parts.robot_file(path)?;
            self.add_package_path(&mut file)?;
            // The URDF path is taken as given (relative to the working directory).
            let source = format!("{} (with the command's flags)", path.display());
            let (robot, notes) =
                file.build_for(&source, Path::new(""), uses).map_err(|e| name_the_flag(e, &source))?;
            keep_notes(&notes);
            robot
        } else if let Some(path) = &self.robot_file {
            // The library's errors name the file and the field.
            let (mut file, source, dir) = robot::description::read(path)?;
            if !self.package_path.is_empty() && file.arm.urdf.is_none() {
                anyhow::bail!(
                    "--package-path: the robot file `{source}` gives no `arm.urdf` to find meshes for"
                );
            }
            self.add_package_path(&mut file)?;
            let (robot, notes) = file.build_for(&source, &dir, uses)?;
            keep_notes(&notes);
            robot
        } else {
            anyhow::ensure!(
                self.package_path.is_empty(),
                "--package-path finds a URDF's meshes: it needs --urdf or a robot file with `arm.urdf`"
            );
            robot::presets::preset(self.robot.as_deref().unwrap_or(default))?
        };
        Ok(robot.with_home(&self.urdf_parts.home_override()?)?)
    }

    /// The `--package-path` folders (absolute: the file's own are relative to its folder) before
    /// the file's `arm.package_path`.
    fn add_package_path(&self, file: &mut RobotFile) -> anyhow::Result<()> {
        add_package_path(file, &self.package_path)
    }
}

/// `--package-path`'s folders (each must be one), absolute, searched before the file's own
/// `arm.package_path`.
pub fn add_package_path(file: &mut RobotFile, folders: &[PathBuf]) -> anyhow::Result<()> {
    if folders.is_empty() {
        return Ok(());
    }
    let mut paths: Vec<String> = Vec::new();
    for p in folders {
        anyhow::ensure!(p.is_dir(), "--package-path: `{}` is not a folder", p.display());
        paths.push(std::path::absolute(p)?.display().to_string());
    }
    paths.extend(file.arm.package_path.take().into_iter().flatten());
    file.arm.package_path = Some(paths);
    Ok(())
}

static NOTES: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

/// Keeps the notes of a robot's description (tip link, stand-in capsules) for `main` to print
/// once the command has succeeded.
fn keep_notes(notes: &[String]) {
    if let Ok(mut n) = NOTES.lock() {
        n.extend(notes.iter().cloned());
    }
}

/// The notes kept so far (each once), emptying the store.
pub fn take_notes() -> Vec<String> {
    let mut n = NOTES.lock().map(|mut n| std::mem::take(&mut *n)).unwrap_or_default();
    let mut seen = std::collections::HashSet::new();
    n.retain(|x| seen.insert(x.clone()));
    n
}

/// An error about a key of the robot file built from the flags names the flag instead.
fn name_the_flag(e: reachplan::Error, source: &str) -> anyhow::Error {
    if let reachplan::Error::Parse { location, message } = &e
        && location.file == source
        && let Some(field) = &location.field
        && let Some((_, flag)) =
            FLAG_OF_KEY.iter().find(|(k, _)| field == k || field.starts_with(&format!("{k}.")))
    {
        return anyhow::anyhow!("{flag}: {message}");
    }
    e.into()
}

/// The annotated robot file for `urdf` and the flags, checked by loading it back.
pub fn robot_file_text(urdf: &Path, parts: &UrdfParts, out: &Path) -> anyhow::Result<String> {
    // The file names the URDF relative to its own folder where it can.
    let dir = out.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let urdf_abs = std::path::absolute(urdf)?;
    let dir_abs = std::path::absolute(dir)?;
    let rel = urdf_abs.strip_prefix(&dir_abs).map(Path::to_path_buf).unwrap_or(urdf_abs.clone());
    let file = parts.robot_file(&rel)?;
    let a = &file.arm;
    let list = |v: &[f64]| v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", ");
    let pose = |p: &XyzRpy| format!("xyz = [{}]\nrpy = [{}]\n", list(&p.xyz), list(&p.rpy));
    let mut s = format!(
        "# reachplan robot description written by `reachplan init --robot-from-urdf {}`.\n\
         # Units: metres; `xyz`/`rpy` follow URDF (radians); joint quantities carry their unit in the key.\n\
         # Check every value that did not come from the URDF (marked below) against your cell.\n\n\
         name = \"{}\"\n\n[arm]\nurdf = \"{}\"\n",
        urdf.display(),
        file.name.replace('"', "'"),
        rel.display().to_string().replace('\\', "/").replace('"', "\\\"")
    );
    if let Some(t) = &a.tip_link {
        s += &format!("tip_link = \"{t}\"\n");
    }
    if let Some(j) = &a.redundant_joint {
        s += &format!("redundant_joint = \"{}\"  # from --redundant-joint\n", j.replace('"', "\\\""));
    }
    if let Some(v) = a.redundant_step_deg {
        s += &format!("redundant_step_deg = {v}  # from --redundant-step-deg\n");
    }
    match &a.velocity_limits_deg_s {
        Some(v) => {
            s += &format!("velocity_limits_deg_s = [{}]       # from --velocity-limits-deg-s\n", list(v))
        }
        None => s += "# velocity_limits_deg_s = [...]   # from the URDF's <limit velocity>\n",
    }
    match &a.acceleration_limits_deg_s2 {
        Some(v) => {
            s += &format!("acceleration_limits_deg_s2 = [{}]  # from --acceleration-limits-deg-s2\n", list(v))
        }
        None => {
            s += "# A URDF has no acceleration limits: give them from the arm's data sheet or its MoveIt\n\
                  # joint_limits.yaml (max_acceleration, converted to degrees/s²).\n\
                  # acceleration_limits_deg_s2 = [a1, a2, a3, a4, a5, a6]\n"
        }
    }
    s += "\n# The arm's base link in the mobile base frame (floor level, under the base centre, x forward).\n[mount]\n";
    s += &pose(&file.mount);
    s += "\n# The tool tip in the tip link's frame; the tool's z axis is the approach direction.\n[tool]\n";
    s += &pose(&file.tool);
    if let Some(b) = &file.base {
        s += &format!(
            "\n# The mobile base (Clearpath Ridgeback). Omit the section for an arm on a fixed stand.\n[base]\n\
             footprint_x_m = [{}]\nfootprint_y_m = [{}]\nheight_m = {}\nlinear_velocity_m_s = {}\n\
             linear_acceleration_m_s2 = {}\nangular_velocity_rad_s = {}\nangular_acceleration_rad_s2 = {}\n",
            list(&b.footprint_x_m),
            list(&b.footprint_y_m),
            b.height_m,
            b.linear_velocity_m_s,
            b.linear_acceleration_m_s2,
            b.angular_velocity_rad_s,
            b.angular_acceleration_rad_s2
        );
    } else {
        s += "\n# No [base]: an arm on a fixed stand (reachplan then places the arm's stand on the floor grid).\n";
    }
    for t in file.geometry.tool.iter().flatten() {
        s += &tool_shape_text(t);
    }
    s += &format!("\n[home]\nbase = [{}]                # x_m, y_m, yaw_deg\n", list(&file.home.base));
    s += &match &file.home.arm_deg {
        Some(v) => format!("arm_deg = [{}]\n", list(v)),
        None => "# arm_deg = [...]             # one per joint, degrees; default: all zero\n".to_string(),
    };
    Ok(s)
}

/// One `[[geometry.tool]]` table (the shapes `--drill` makes), every number as Rust prints it
/// (read back bit for bit).
fn tool_shape_text(t: &ToolShapeSpec) -> String {
    let list = |v: &[f64]| v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", ");
    let mut s =
        format!("\n[[geometry.tool]]  # from --drill\nname = \"{}\"\n", t.name.as_deref().unwrap_or("tool"));
    let kind = match t.kind {
        ToolShapeKind::Capsule => "capsule",
        ToolShapeKind::Box => "box",
        ToolShapeKind::Cylinder => "cylinder",
        ToolShapeKind::Sphere => "sphere",
    };
    s += &format!("kind = \"{kind}\"\n");
    for (key, v) in [("a", t.a), ("b", t.b), ("size_m", t.size_m), ("xyz", t.xyz), ("rpy", t.rpy)] {
        if let Some(v) = v {
            s += &format!("{key} = [{}]\n", list(&v));
        }
    }
    for (key, v) in [("radius_m", t.radius_m), ("length_m", t.length_m)] {
        if let Some(v) = v {
            s += &format!("{key} = {v}\n");
        }
    }
    s
}

/// Writes the robot file for `reachplan init --robot-from-urdf` and loads it back; the answer
/// names what the file still needs to plan through motion (the acceleration limits a URDF
/// cannot give, say), after the file is written so that the user can fill it in.
pub fn init_robot_file(parts: &UrdfParts, urdf: &Path, out: &Path) -> anyhow::Result<Option<String>> {
    let text = robot_file_text(urdf, parts, out)?;
    reachplan::io::write_atomic(out, text.as_bytes())?;
    Ok(match robot::description::load(out) {
        Err(e) => Some(e.to_string()),
        Ok(r) => r.arm.rates(robot::RATES_NEEDED_BY).err().map(|e| e.to_string()),
    })
}
