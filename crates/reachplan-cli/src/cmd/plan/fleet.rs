//! `reachplan plan --robots N`: a fleet of copies of the robot on one task ([`reachplan::fleet`]).

use reachplan::compare::Method;
use reachplan::fleet::{self, FleetOutcome, FleetParams, SeparationParams};

use super::{Args, Run, StageBars, attribute, home_line};
use crate::outln;

/// Plans the fleet, writes `plan.json` (the fleet's) and each robot's files in `robot_K/`, and
/// prints a summary.
pub(super) fn finish(a: Args, run: Run) -> anyhow::Result<()> {
    let Run { robot, task, config, method, files, overrides: _ } = run;
    anyhow::ensure!(
        method == Method::Reachplan && !a.compare,
        "--robots plans with reachplan's own method: leave out --method and --compare"
    );
    let sep = a.robot_separation_m;
    anyhow::ensure!(sep.is_finite() && sep >= 0.0, "--robot-separation-m must be ≥ 0, got {sep}");
    let spacing = a.home_spacing_m.unwrap_or_else(|| fleet::default_spacing(&robot, sep));
    anyhow::ensure!(spacing.is_finite(), "--home-spacing-m must be a finite number, got {spacing}");
    let robots = fleet::spaced_homes(&robot, a.robots as usize, spacing);
    let params = FleetParams { separation: SeparationParams { footprint_m: sep, ..Default::default() } };
    let bars = StageBars { bars: std::sync::Mutex::new(Vec::new()), hidden: a.quiet || a.json };
    let planned = fleet::plan(&robots, &task, &config, &params, &|s, d, n| bars.update(s, d, n));
    bars.finish();
    let out = planned.map_err(|e| attribute(e, &files, &robot))?;
    // Everything is planned: now write, each file atomically, each robot's in its folder, one
    // folder's files in memory at a time (at 10⁴ targets a robot's are hundreds of MB).
    let mut written: Vec<String> = Vec::new();
    for (k, (o, t)) in out.outcomes.iter().zip(&out.tasks).enumerate() {
        let dir = a.out.join(format!("robot_{k}"));
        let own = reachplan::export::files(o, t, &robots[k], None, &dir)?;
        reachplan::export::write_all(&dir, &own)?;
        written.push(format!(
            "robot_{k}/{{{}}}",
            own.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ")
        ));
    }
    let fleet_files = reachplan::export::fleet_files(&out.plan, &task.scene, &robots, &a.out)?;
    reachplan::export::write_all(&a.out, &fleet_files)?;
    written.splice(0..0, fleet_files.iter().map(|f| f.name.clone()));
    if a.quiet && !a.json {
        return Ok(());
    }
    if a.json {
        outln!(
            "{}",
            serde_json::json!({ "out": a.out, "metrics": out.plan.metrics, "planning_s": out.planning_s })
        );
        return Ok(());
    }
    print_summary(&out, &robots, spacing);
    outln!("wrote        {}/{{{}}}", a.out.display(), written.join(", "));
    Ok(())
}

fn print_summary(out: &FleetOutcome, robots: &[reachplan::robot::Robot], spacing: f64) {
    let p = &out.plan;
    let m = &p.metrics;
    outln!(
        "task         {}: {} targets, {} unreachable; {} robots, homes {spacing:.2} m apart",
        p.task,
        p.targets.len(),
        p.unreachable.len(),
        m.robots
    );
    for (k, e) in p.fleet.iter().enumerate() {
        let poses: Vec<String> = e
            .plan
            .clusters
            .iter()
            .map(|c| {
                format!(
                    "({:+.2}, {:+.2}, {:+.0}°) {}",
                    c.base.x,
                    c.base.y,
                    c.base.yaw.to_degrees(),
                    c.targets.len()
                )
            })
            .collect();
        let motion = e.plan.metrics.motion.as_ref().map_or(String::new(), |mm| {
            format!("; motion {:.1} s (at least {:.1} s)", mm.motion_time_s, mm.motion_lower_bound_s)
        });
        let waits = e.waits.iter().map(|w| w.wait_s).fold(0.0, |a, b| a + b);
        outln!(
            "robot {k}      {} targets from {} base poses: {}{motion}, waits {waits:.2} s",
            e.task_targets.len() - e.plan.unreachable.len(),
            e.plan.clusters.len(),
            poses.join(", ")
        );
        let moved = if k > 0 {
            format!(" (then moved {:.2} m to its right)", k as f64 * spacing)
        } else {
            String::new()
        };
        outln!("  home       {}{moved}", home_line(&robots[k]));
    }
    if let (Some(ms), Some(lb), Some(bal)) =
        (m.makespan_s, m.makespan_lower_bound_s, m.balanced_lower_bound_s)
    {
        outln!(
            "makespan     {ms:.1} s (at least {lb:.1} s for these moves; {bal:.1} s for these moves split evenly); waits {:.2} s in all",
            m.wait_s
        );
    }
    if let (Some(f), Some(b)) = (m.footprint_separation_m, m.body_separation_m) {
        outln!(
            "separation   footprints at least {f:.3} m apart, bodies at least {b:.3} m, on the shared clock"
        );
    }
    outln!("time         planning {:.2} s in {} passes", out.planning_s, m.passes);
}
