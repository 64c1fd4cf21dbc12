//! `reachplan reach build|show` and `reachplan bench reach`.

use anyhow::Context;
use reachplan::reach::{ReachDatabase, ReachParams, RegionParams, file, plot, region};
use reachplan::robot::description::Uses;
use std::path::PathBuf;
use std::time::Instant;

use super::args::DbArgs;
use super::progress::Bar;
use super::robot_args::RobotArgs;
use crate::outln;

/// The reachability subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum ReachCommand {
    /// Build a database (and fit the region).
    Build(Box<BuildArgs>),
    /// Print a database file's header and region; refuse damaged files.
    Show(ShowArgs),
}

/// Region planes on the command line.
#[derive(Debug, Clone, clap::Args)]
pub struct RegionArgs {
    /// Lowest target height above the floor, m.
    #[arg(long, default_value_t = 0.40)]
    pub z_min_m: f64,
    /// Highest target height above the floor, m.
    #[arg(long, default_value_t = 1.20)]
    pub z_max_m: f64,
    /// Safety distance in front of joint 1, m.
    #[arg(long, default_value_t = 0.40)]
    pub x_min_m: f64,
}

impl RegionArgs {
    fn params(&self) -> RegionParams {
        RegionParams { z_min_m: self.z_min_m, z_max_m: self.z_max_m, x_min_m: self.x_min_m }
    }
}

/// Arguments of `reachplan reach build`.
#[derive(Debug, clap::Args)]
pub struct BuildArgs {
    #[command(flatten)]
    robot: RobotArgs,
    #[command(flatten)]
    db: DbArgs,
    #[command(flatten)]
    region: RegionArgs,
    /// Write the database here (default: the cache folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also draw the side and top views here (SVG).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Check the region by IK at this many random points (and angles) and print the rate.
    #[arg(long, default_value_t = 0)]
    validate: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Arguments of `reachplan reach show`.
#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    /// The database file.
    file: PathBuf,
    #[command(flatten)]
    region: RegionArgs,
    /// Draw the side and top views here (SVG).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn region_json(r: &region::ReachRegion) -> serde_json::Value {
    serde_json::json!({
        "x_min": r.x_min, "z_min": r.z_min, "z_max": r.z_max, "x_s": r.x_s, "z_s": r.z_s,
        "r_min": r.r_min, "r_max": r.r_max, "azimuth_width_deg": r.azimuth_width.to_degrees(),
        "margin_m": r.margin_m, "volume_m3": r.volume(),
    })
}

fn print_summary(db: &ReachDatabase, r: &region::ReachRegion) {
    let p = &db.params;
    outln!("robot        {}", db.robot);
    outln!("fingerprint  {}", db.fingerprint.key());
    outln!(
        "parameters   voxel {} m, polar [{}°, {}°] × {} samples, roll step {}°, |q1| ≤ {}°",
        p.voxel_m,
        p.polar_deg[0],
        p.polar_deg[1],
        p.samples,
        p.roll_step_deg,
        p.j1_res_deg
    );
    outln!(
        "voxels       {} ({} × {} × {}), {} valid",
        db.grid.len(),
        db.grid.nx,
        db.grid.ny,
        db.grid.nz,
        db.valid_count()
    );
    outln!("region       {r}");
    outln!("             margin {:.3} m, volume {:.3} m³", r.margin_m, r.volume());
}

fn write_svg(path: &std::path::Path, db: &ReachDatabase, r: &region::ReachRegion) -> anyhow::Result<()> {
    reachplan::io::write_atomic(path, plot::svg(db, Some(r), None).as_bytes())?;
    Ok(())
}

/// Runs a reach subcommand.
pub fn run(cmd: ReachCommand) -> anyhow::Result<()> {
    match cmd {
        ReachCommand::Build(a) => {
            let robot = a.robot.load_for("vs087-ridgeback-drill", Uses::Kinematics)?;
            let params = a.db.params()?;
            let bar = Bar::new("reachability", a.quiet || a.json);
            let t = Instant::now();
            let db = ReachDatabase::build(&robot, &params, &|d, n| bar.update(d, n))?;
            let build_s = t.elapsed().as_secs_f64();
            bar.finish();
            let out = a.out.clone().unwrap_or_else(|| file::cache_path(&file::cache_dir(), &db.fingerprint));
            db.save(&out)?;
            let r = region::fit(&db, &a.region.params())?;
            if let Some(svg) = &a.svg {
                write_svg(svg, &db, &r)?;
            }
            let validated =
                if a.validate > 0 { Some(region::validate(&robot, &db, &r, a.validate, 1)?) } else { None };
            if a.json {
                let mut v = serde_json::json!({
                    "voxels": db.grid.len(), "valid_voxels": db.valid_count(), "build_s": build_s,
                    "file": out, "region": region_json(&r),
                });
                if let Some(n) = validated {
                    v["validation"] = serde_json::json!({"points": a.validate, "reached": n});
                }
                outln!("{v}");
            } else {
                print_summary(&db, &r);
                outln!("built in     {build_s:.3} s → {}", out.display());
                if let Some(n) = validated {
                    outln!(
                        "validation   {n}/{} random points of the region reached by IK ({:.2} %)",
                        a.validate,
                        100.0 * n as f64 / a.validate as f64
                    );
                }
            }
            Ok(())
        }
        ReachCommand::Show(a) => {
            let db = ReachDatabase::load(&a.file)?;
            let r = region::fit(&db, &a.region.params()).with_context(|| format!("{}", a.file.display()))?;
            if let Some(svg) = &a.svg {
                write_svg(svg, &db, &r)?;
            }
            if a.json {
                outln!(
                    "{}",
                    serde_json::json!({
                        "robot": db.robot, "fingerprint": db.fingerprint, "key": db.fingerprint.key(),
                        "params": db.params, "voxels": db.grid.len(), "valid_voxels": db.valid_count(),
                        "region": region_json(&r),
                    })
                );
            } else {
                print_summary(&db, &r);
            }
            Ok(())
        }
    }
}

/// Arguments of `reachplan bench reach`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Voxel sizes, m.
    #[arg(long, default_value = "0.04,0.05,0.07,0.10", value_delimiter = ',')]
    voxel_m: Vec<f64>,
    /// Repetitions per size (the minimum is reported).
    #[arg(long, default_value_t = 3)]
    repeat: usize,
}

/// The paper's Table I: (voxel m, voxels, seconds).
const PAPER_TABLE_I: [(f64, usize, f64); 4] =
    [(0.04, 74004, 1765.2), (0.05, 40204, 943.5), (0.07, 15902, 366.6), (0.10, 6332, 126.1)];

/// Prints the paper's Table I beside ours.
pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    let robot = a.robot.load_for("vs087-ridgeback-drill", Uses::Kinematics)?;
    outln!(
        "Table I — reachability database build ({} threads, best of {})",
        rayon::current_num_threads(),
        a.repeat.max(1)
    );
    outln!("| voxel (m) | voxels | valid | reachplan (s) | paper voxels | paper (s) | speed-up |");
    outln!("|---:|---:|---:|---:|---:|---:|---:|");
    for &v in &a.voxel_m {
        let params = ReachParams { voxel_m: v, ..ReachParams::default() };
        let mut best = f64::INFINITY;
        let mut db = None;
        for _ in 0..a.repeat.max(1) {
            let t = Instant::now();
            db = Some(ReachDatabase::build(&robot, &params, &|_, _| {})?);
            best = best.min(t.elapsed().as_secs_f64());
        }
        let db = db.expect("built at least once");
        let paper = PAPER_TABLE_I.iter().find(|p| (p.0 - v).abs() < 1e-9);
        let (pv, ps) = paper
            .map_or(("–".to_string(), "–".to_string()), |p| (p.1.to_string(), format!("{:.1}", p.2)));
        let speed = paper.map_or("–".to_string(), |p| format!("{:.0}×", p.2 / best));
        outln!("| {v} | {} | {} | {best:.3} | {pv} | {ps} | {speed} |", db.grid.len(), db.valid_count());
    }
    Ok(())
}
