//! `reachplan robots`.

use crate::outln;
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
    let robot = args.robot.load("vs087")?;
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
    Ok(())
}
