//! `reachplan robots`.

use crate::outln;
use reachplan::robot::presets;

/// Arguments of `reachplan robots`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Lists the presets.
pub fn run(args: Args) -> anyhow::Result<()> {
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
