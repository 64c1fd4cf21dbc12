//! `reachplan robots`.

use crate::outln;
use reachplan::robot::description::Uses;
use reachplan::robot::{ik_candidates, presets};

use super::robot_args::RobotArgs;

/// Arguments of `reachplan robots`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Describe one robot (`--robot`, `--urdf` or `--robot-file`): the IK solver chosen and why
    /// the others were not. Without it, list the presets.
    #[command(flatten)]
    robot: RobotArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Lists the presets, or describes one robot's IK choice.
pub fn run(args: Args) -> anyhow::Result<()> {
    let r = &args.robot;
    if r.robot.is_some() || r.urdf.is_some() || r.robot_file.is_some() {
        return describe(&args);
    }
    let mut rows = Vec::new();
    for (name, about) in presets::PRESETS {
        let r = presets::preset(name)?;
        rows.push((name, about, r.arm.ik.kind().to_string(), r.base.is_some()));
    }
    if args.json {
        let v: Vec<_> = rows
            .iter()
            .map(|(n, a, ik, b)| serde_json::json!({"name": n, "description": a, "ik": ik, "mobile_base": b}))
            .collect();
        outln!("{}", serde_json::to_string_pretty(&serde_json::json!({ "robots": v }))?);
    } else {
        outln!("{:<24} {:<8} {:<5} description", "name", "ik", "base");
        for (n, a, ik, b) in rows {
            outln!("{n:<24} {ik:<8} {:<5} {a}", if b { "yes" } else { "no" });
        }
    }
    Ok(())
}

/// One robot: its chain, the IK solver in use, and each candidate's verdict.
fn describe(args: &Args) -> anyhow::Result<()> {
    let robot = args.robot.load_for("vs087", Uses::Kinematics)?;
    let robot = folded(args, robot);
    let chain = &robot.arm.chain;
    let chosen = robot.arm.ik.kind().to_string();
    let candidates = ik_candidates(chain);
    if args.json {
        let c: Vec<_> = candidates
            .iter()
            .map(|c| match &c.result {
                Ok(()) => serde_json::json!({"name": c.name, "applies": true}),
                Err(reason) => serde_json::json!({"name": c.name, "applies": false, "reason": reason}),
            })
            .collect();
        let v = serde_json::json!({
            "name": robot.name,
            "root_link": chain.root_link,
            "tip_link": chain.tip_link,
            "ik": chosen,
            "candidates": c,
            "base_limits": robot.base.map(|b| b.limits),
            "home": reachplan::plan::file::PlanHome::of(&robot),
            "front_deg": reachplan::reach::arm_front(&robot).0.to_degrees(),
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    outln!("robot      {}", robot.name);
    outln!("chain      {} → {} ({} joints)", chain.root_link, chain.tip_link, chain.joints.len());
    outln!("ik         {chosen}");
    for c in &candidates {
        match &c.result {
            Ok(()) if c.name == chosen => outln!("  {:<8} chosen", c.name),
            Ok(()) => outln!("  {:<8} applies, not chosen (an earlier solver applies)", c.name),
            Err(reason) => outln!("  {:<8} rejected: {reason}", c.name),
        }
    }
    let (front, how) = reachplan::reach::arm_front(&robot);
    outln!(
        "front      the arm faces yaw {:.1}° at zero ({how}); the region's front x′ is the mount's x, yaw {:.1}°",
        (front.to_degrees() * 10.0).round() / 10.0 + 0.0,
        (reachplan::reach::mount_yaw(&robot).to_degrees() * 10.0).round() / 10.0 + 0.0
    );
    if let Some(b) = &robot.base {
        let l = &b.limits;
        outln!(
            "base       path {} m/s, {} m/s², {} rad/s, {} rad/s²; per axis x {} m/s, {} m/s², y {} m/s, {} m/s², yaw {} rad/s, {} rad/s²",
            l.linear_velocity_m_s,
            l.linear_acceleration_m_s2,
            l.angular_velocity_rad_s,
            l.angular_acceleration_rad_s2,
            l.x_velocity_m_s,
            l.x_acceleration_m_s2,
            l.y_velocity_m_s,
            l.y_acceleration_m_s2,
            l.yaw_velocity_rad_s,
            l.yaw_acceleration_rad_s2
        );
    }
    let (h, q) = (robot.home.base, robot.home.arm);
    let arm: Vec<String> = q.iter().map(|v| format!("{:.1}", v.to_degrees())).collect();
    outln!(
        "home       base ({}, {}) m, yaw {:.1}° ({}); arm ({})° ({})",
        h.x,
        h.y,
        h.yaw.to_degrees(),
        robot.home_source.base,
        arm.join(", "),
        robot.home_source.arm
    );
    Ok(())
}

/// A robot with no home of its own with the home `plan` derives for it (folded clear of itself
/// and its base, in an empty scene): that needs its collision meshes, read here only for it;
/// when they cannot be read, the derived home as it is, the note saying why it is not folded.
fn folded(args: &Args, robot: reachplan::robot::Robot) -> reachplan::robot::Robot {
    use reachplan::robot::{HomeOverride, HomeSource};
    let HomeSource::Derived { note } = &robot.home_source.arm else { return robot };
    let empty = reachplan::task::Scene {
        floor: reachplan::task::FloorRegion { x_m: [-1.0, 1.0], y_m: [-1.0, 1.0], grid_m: 0.1 },
        obstacles: Vec::new(),
        keep_out: Vec::new(),
        workpiece: None,
        base_home: None,
        arm_home: None,
    };
    let note = note.clone();
    let whole = args.robot.load_for("vs087", Uses::Everything).map_err(|e| e.to_string());
    match whole.and_then(|r| {
        reachplan::plan::config::resolve_home(r, &empty, "", &HomeOverride::default())
            .map_err(|e| e.to_string())
    }) {
        Ok(r) => r,
        Err(why) => {
            let first = why.lines().next().unwrap_or("").to_string();
            let mut robot = robot;
            robot.home_source.arm = HomeSource::Derived {
                note: format!("{note}; not folded: its collision shapes do not load ({first})"),
            };
            robot
        }
    }
}

/// Arguments of `reachplan bench robots`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// A folder of URDF files (`*.urdf`, read in name order; each arm alone, tip `tool0`, else
    /// `flange`, else the one leaf six joints out).
    dir: std::path::PathBuf,
    /// Voxel edge of the database built per arm, m.
    #[arg(long, default_value_t = 0.05)]
    voxel_m: f64,
    /// Random configurations per arm for the IK round trip.
    #[arg(long, default_value_t = 200)]
    trials: usize,
}

/// One arm's row of `bench robots`.
struct ArmRow {
    file: String,
    ik: String,
    why_not: Vec<String>,
    database_s: f64,
    valid: usize,
    voxels: usize,
    branch_found: usize,
    worst_m: f64,
}

/// For every URDF of a folder: the IK solver chosen (and why not the others), the reachability
/// database's build time, and the IK round trip (FK of random joints, then IK: is the original
/// branch among the solutions, modulo turns, and how far is the worst solution from the pose).
/// An arm that cannot be read is a row with its error, not the end of the run.
pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    use reachplan::robot::{self, Arm, IkChoice, Iso3, Robot, urdf};
    use std::time::Instant;
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(&a.dir)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    files.sort();
    anyhow::ensure!(!files.is_empty(), "{}: no *.urdf file", a.dir.display());
    outln!(
        "| URDF | IK | not chosen | database {} m (s) | valid / voxels | IK round trip: branch found | worst error (m) |",
        a.voxel_m
    );
    outln!("|---|---|---|---:|---:|---:|---:|");
    let params = reachplan::reach::ReachParams { voxel_m: a.voxel_m, ..Default::default() };
    for path in files {
        let file = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let row = (|| -> anyhow::Result<ArmRow> {
            let model = urdf::UrdfModel::load(&path, &urdf::UrdfOptions::kinematics(None))?;
            let why_not = robot::ik_candidates(&model.chain)
                .into_iter()
                .filter_map(|c| c.result.err().map(|why| format!("{}: {why}", c.name)))
                .collect();
            let dof = model.chain.dof();
            let vel = robot::Joints::from_fn(dof, |i| model.chain.joints[i].velocity.unwrap_or(1.0));
            // Rates play no part in a database or an IK round trip.
            let arm = Arm::new(
                file.clone(),
                model.chain,
                vel,
                robot::Joints::from_fn(dof, |_| 1.0),
                IkChoice::Auto,
            )?;
            let geometry = robot::RobotGeometry::derived(&arm, &Iso3::IDENTITY);
            let robot = Robot::arm_alone(arm, geometry);
            let t = Instant::now();
            let db = reachplan::reach::ReachDatabase::build(&robot, &params, &|_, _| {})?;
            let database_s = t.elapsed().as_secs_f64();
            let (mut branch_found, mut worst_m) = (0, 0.0f64);
            for mut q in robot::random_joints(&robot.arm, a.trials, 1) {
                // A 7-axis arm's IK holds one joint on a grid: the trial's is put on the nearest value.
                if let robot::IkBackend::Redundant(r) = &robot.arm.ik {
                    let k = r.joint();
                    q[k] = r
                        .values()
                        .min_by(|x, y| (x - q[k]).abs().total_cmp(&(y - q[k]).abs()))
                        .unwrap_or(q[k]);
                }
                let pose = robot.arm.fk(&q);
                let sols = robot.arm.ik(&pose);
                let same =
                    |s: &robot::Joints| s.iter().zip(&q).all(|(x, y)| robot::wrap_angle(x - y).abs() < 1e-9);
                branch_found += usize::from(sols.iter().any(same));
                for s in &sols {
                    worst_m = worst_m.max(robot.arm.fk(s).distance(&pose).0);
                }
            }
            Ok(ArmRow {
                file: file.clone(),
                ik: robot.arm.ik.kind().to_string(),
                why_not,
                database_s,
                valid: db.valid_count(),
                voxels: db.grid.len(),
                branch_found,
                worst_m,
            })
        })();
        match row {
            Ok(r) => outln!(
                "| {} | {} | {} | {:.2} | {} / {} | {} / {} | {:.1e} |",
                r.file,
                r.ik,
                if r.why_not.is_empty() { "–".to_string() } else { r.why_not.join("; ") },
                r.database_s,
                r.valid,
                r.voxels,
                r.branch_found,
                a.trials,
                r.worst_m
            ),
            Err(e) => outln!("| {file} | – | {} | – | – | – | – |", format!("{e:#}").replace('|', "/")),
        }
    }
    Ok(())
}
