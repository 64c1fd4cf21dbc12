//! `reachplan ik` and `reachplan bench ik`.

use crate::{out, outln};
use anyhow::Context;
use reachplan::glam::{DQuat, DVec3};
use reachplan::robot::description::Uses;
use reachplan::robot::{BasePose, Iso3, Joints, presets};

use super::args::parse_list;
use super::robot_args::RobotArgs;

/// Arguments of `reachplan ik`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    robot: RobotArgs,
    /// Flange (tip link) pose in the arm's base link frame: x,y,z,qw,qx,qy,qz (m, unit quaternion).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "target", required_unless_present = "target")]
    pose: Option<String>,
    /// A 5-D target in the world frame: x,y,z,dx,dy,dz (m; approach direction, normalised here).
    #[arg(long, allow_hyphen_values = true)]
    target: Option<String>,
    /// Base pose for `--target`: x,y,yaw_deg (default 0,0,0).
    #[arg(long, allow_hyphen_values = true, requires = "target")]
    base: Option<String>,
    /// Roll sampling step about the tool axis for `--target`, degrees.
    #[arg(long, default_value_t = 30.0, requires = "target")]
    roll_step_deg: f64,
    /// Print JSON: `{"solutions": [[q1..q6], …]}` in radians.
    #[arg(long)]
    json: bool,
}

/// Runs `reachplan ik`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let robot = args.robot.load_for("vs087", Uses::Kinematics)?;
    let (solutions, rolls): (Vec<Joints>, Option<Vec<f64>>) = if let Some(p) = &args.pose {
        let v = parse_list::<7>(p, "--pose")?;
        let q = DQuat::from_xyzw(v[4], v[5], v[6], v[3]);
        anyhow::ensure!(q.length() > 1e-9, "--pose: the quaternion is zero");
        let tip = Iso3::new(q, DVec3::new(v[0], v[1], v[2]));
        (robot.arm.ik(&tip), None)
    } else {
        let t =
            parse_list::<6>(args.target.as_deref().context("--pose or --target is required")?, "--target")?;
        let dir = DVec3::new(t[3], t[4], t[5]);
        anyhow::ensure!(dir.length() > 1e-12, "--target: the direction (dx,dy,dz) is zero");
        let base = match &args.base {
            Some(b) => {
                let b = parse_list::<3>(b, "--base")?;
                BasePose::new(b[0], b[1], b[2].to_radians())
            }
            None => BasePose::default(),
        };
        let roll = reachplan::robot::RollStep::from_degrees(args.roll_step_deg)?;
        let configs = robot.ik_target(&base, DVec3::new(t[0], t[1], t[2]), dir.normalize(), roll);
        (configs.iter().map(|c| c.joints).collect(), Some(configs.iter().map(|c| c.roll).collect()))
    };
    if args.json {
        let mut out = serde_json::json!({
            "robot": robot.name,
            "ik": robot.arm.ik.kind(),
            "solutions": solutions,
        });
        if let Some(r) = &rolls {
            out["roll_rad"] = serde_json::json!(r);
        }
        outln!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    outln!("{} solution(s) for {} ({} IK)", solutions.len(), robot.name, robot.arm.ik.kind());
    // Why this solver: the analytic ones that were tried before it and refused the chain.
    for c in reachplan::robot::ik_candidates(&robot.arm.chain) {
        if c.name == robot.arm.ik.kind() {
            break;
        }
        if let Err(reason) = &c.result {
            outln!("  (not {}: {reason})", c.name);
        }
    }
    if solutions.is_empty() {
        return Ok(());
    }
    out!("{:>4}", "#");
    if rolls.is_some() {
        out!(" {:>8}", "roll°");
    }
    for j in 1..=robot.arm.dof() {
        out!(" {:>9}", format!("q{j}°"));
    }
    outln!("");
    for (i, q) in solutions.iter().enumerate() {
        out!("{:>4}", i + 1);
        if let Some(r) = &rolls {
            out!(" {:>8.1}", r[i].to_degrees());
        }
        for v in q {
            out!(" {:>9.3}", v.to_degrees());
        }
        outln!("");
    }
    Ok(())
}

/// Arguments of `reachplan bench ik`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Number of poses per robot.
    #[arg(long, default_value_t = 20000)]
    poses: usize,
}

/// Times IK per call on poses from seeded random joint vectors, for every arm preset.
pub fn bench(args: BenchArgs) -> anyhow::Result<()> {
    use std::time::Instant;
    outln!("{:<14} {:>8} {:>10} {:>14} {:>16}", "arm", "ik", "poses", "µs per call", "solutions/call");
    for name in ["vs087", "kr6r900sixx", "irb2400", "ur5e"] {
        let arm = presets::arm(name)?;
        let n = if arm.ik.kind() == "numeric" { args.poses.min(500) } else { args.poses };
        let poses = reachplan::robot::random_reachable_poses(&arm, n, 42);
        let t = Instant::now();
        let mut count = 0usize;
        for p in &poses {
            count += arm.ik(p).len();
        }
        let dt = t.elapsed().as_secs_f64();
        outln!(
            "{name:<14} {:>8} {n:>10} {:>14.2} {:>16.2}",
            arm.ik.kind(),
            dt * 1e6 / n as f64,
            count as f64 / n as f64
        );
    }
    Ok(())
}
