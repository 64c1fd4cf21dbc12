//! `report.html`: one self-contained page (inline SVG and CSS, no scripts, no network) with the
//! summary, the top view with the base tour, the reachable region, a table per cluster, the
//! planning-time breakdown (the paper's Fig. 7), the motion timeline and the cover's bound.

use std::fmt::Write as _;

use super::svg::{PALETTE, clusters_svg};
use crate::plan::Outcome;
use crate::robot::Robot;
use crate::task::Task;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Drops the XML prologue so an SVG document can be inlined.
fn inline_svg(svg: &str) -> &str {
    svg.find("<svg").map_or(svg, |i| &svg[i..])
}

fn row(out: &mut String, name: &str, key: &str, value: String) {
    let _ = writeln!(out, "<tr><th>{}</th><td data-metric=\"{key}\">{}</td></tr>", esc(name), esc(&value));
}

/// A horizontal bar chart (label, value, colour) as inline SVG.
fn bars(items: &[(String, f64, String)], unit: &str) -> String {
    let max = items.iter().map(|i| i.1).fold(0.0, f64::max).max(1e-12);
    let h = 22 * items.len() + 10;
    let mut s =
        format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"760\" height=\"{h}\" role=\"img\">");
    for (k, (label, v, colour)) in items.iter().enumerate() {
        let y = 5 + 22 * k;
        let w = (480.0 * v / max).max(1.0);
        let _ = write!(
            s,
            "<text x=\"0\" y=\"{}\" font-size=\"12\">{}</text><rect x=\"190\" y=\"{y}\" width=\"{w:.1}\" height=\"16\" fill=\"{colour}\"/>\
             <text x=\"{:.1}\" y=\"{}\" font-size=\"12\">{v:.1} {unit}</text>",
            y + 13,
            esc(label),
            195.0 + w,
            y + 13
        );
    }
    s + "</svg>"
}

fn hex(c: plotters::style::RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The report page.
pub fn report_html(
    outcome: &Outcome,
    task: &Task,
    robot: &Robot,
    comparison: Option<&[crate::compare::CompareRow]>,
) -> String {
    let p = &outcome.plan;
    let t = &outcome.timing;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>reachplan: {}</title><style>\
         body{{font-family:sans-serif;margin:24px;max-width:1000px;color:#222}}h1{{font-size:22px}}h2{{font-size:17px;margin-top:28px}}\
         table{{border-collapse:collapse;margin:8px 0}}th,td{{border:1px solid #ccc;padding:3px 8px;text-align:left;font-size:13px}}\
         th{{background:#f4f4f4}}td{{font-variant-numeric:tabular-nums}}.swatch{{display:inline-block;width:10px;height:10px;margin-right:4px}}\
         </style></head><body>\n<h1>reachplan: {} on {}</h1>\n",
        esc(&p.task),
        esc(&p.task),
        esc(&p.robot.name)
    );
    h += "<h2>Summary</h2><table>\n";
    row(&mut h, "targets", "targets", p.targets.len().to_string());
    row(&mut h, "unreachable targets", "unreachable", p.unreachable.len().to_string());
    row(&mut h, "base poses (clusters)", "clusters", p.clusters.len().to_string());
    let r = &p.metrics.robustness;
    let per_base: Vec<String> =
        (0..p.clusters.len()).map(|c| format!("{}: {}", c + 1, r.survives(c).unwrap_or_default())).collect();
    row(
        &mut h,
        "robustness to the base's localisation error",
        "robustness",
        format!("{}; {}", r.summary(), per_base.join("; ")),
    );
    if let Some(bound) = p.cover.lower_bound {
        row(
            &mut h,
            "cover (solver, cost, lower bound, gap, status)",
            "cover",
            format!(
                "{}, {}, {}, {:.1} %, {}",
                p.cover.solver,
                p.cover.cost,
                bound,
                100.0 * crate::cover::gap(p.cover.cost, bound),
                p.cover.status
            ),
        );
    } else {
        row(&mut h, "method (no lower bound)", "cover", format!("{}, {}", p.cover.solver, p.cover.status));
    }
    if let Some(s) = &p.metrics.sequence {
        row(
            &mut h,
            "base travel",
            "base_travel",
            format!("{:.2} m, {:.1} s", s.base_travel_m, s.base_travel_s),
        );
        row(&mut h, "tool path", "tool_path", format!("{:.2} m", s.task_path_m));
        row(
            &mut h,
            "configuration cost",
            "configuration_cost",
            format!("{:.2} s ({} configurations)", s.configuration_cost, s.configurations),
        );
    }
    if let Some(m) = &p.metrics.motion {
        row(
            &mut h,
            "motion time",
            "motion_time_s",
            format!("{:.1} s ({:?} limits)", m.motion_time_s, m.motion_limits),
        );
        row(
            &mut h,
            "transfers / approach and retract / base / base and arm together / dwell",
            "times",
            format!(
                "{:.1} s / {:.1} s / {:.1} s / {:.1} s / {:.1} s",
                m.arm_time_s, m.approach_time_s, m.base_time_s, m.whole_body_time_s, m.dwell_time_s
            ),
        );
        row(
            &mut h,
            "drilling cycle",
            "drill_cycle",
            if m.drill_cycle {
                format!(
                    "on: standoff {:.3} m, the tip within {:.1e} m of each hole's axis",
                    p.standoff_m, m.max_line_deviation_m
                )
            } else {
                format!("off: point-to-point visits at the standoff {:.3} m", p.standoff_m)
            },
        );
        let mm = |c: &crate::motion::collision::Clearance| {
            format!("{:.1} / {:.1} / {:.1} mm", 1e3 * c.scene_m, 1e3 * c.self_m, 1e3 * c.base_m)
        };
        row(&mut h, "margins (scene / self / base)", "margins", mm(&m.margins));
        row(&mut h, "smallest clearance at the samples", "min_clearance", mm(&m.min_clearance));
        row(
            &mut h,
            "smallest clearance between samples (bound)",
            "min_clearance_between_samples",
            mm(&m.min_clearance_between_samples),
        );
        row(&mut h, "arm moves around obstacles (RRT-Connect)", "rrt_moves", m.rrt_moves.to_string());
        if !m.unplanned_moves.is_empty() {
            let listed: Vec<String> = m.unplanned_moves.iter().map(|u| esc(&u.describe())).collect();
            row(
                &mut h,
                "UNPLANNED moves (partial plan: no motion for these)",
                "unplanned_moves",
                format!("{}: {}", m.unplanned_moves.len(), listed.join("; ")),
            );
        }
    }
    row(&mut h, "planning time (database excluded)", "planning_ms", format!("{:.1} ms", t.planning_s * 1e3));
    row(
        &mut h,
        "database",
        "database",
        format!("{:.3} s ({})", t.database_s, if t.database_cached { "cached" } else { "built" }),
    );
    h += "</table>\n<h2>Top view: floor points, clusters, bases and the base tour</h2>\n";
    h += inline_svg(&clusters_svg(outcome, task, robot));
    if let (Some(db), Some(r)) = (outcome.databases.first(), p.regions.first()) {
        h += "\n<h2>Reachable region (robot frame)</h2>\n";
        let _ = writeln!(h, "<p>{}.</p>", esc(&r.to_string()));
        h += inline_svg(&crate::reach::plot::svg(db, Some(r), None));
    }
    h += "\n<h2>Clusters</h2><table><tr><th>#</th><th>base x (m)</th><th>base y (m)</th><th>yaw (°)</th><th>targets</th><th>arm time (s)</th></tr>\n";
    let arm_time = |c: usize| {
        p.trajectory.as_ref().map(|_| {
            outcome
                .timeline
                .iter()
                .filter(|ph| ph.cluster == Some(c))
                .map(|ph| ph.end_s - ph.start_s)
                .sum::<f64>()
        })
    };
    for (k, c) in p.clusters.iter().enumerate() {
        let _ = writeln!(
            h,
            "<tr><td><span class=\"swatch\" style=\"background:{}\"></span>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.1}</td><td>{}</td><td>{}</td></tr>",
            hex(PALETTE[k % PALETTE.len()]),
            k + 1,
            c.base.x,
            c.base.y,
            c.base.yaw.to_degrees(),
            c.targets.len(),
            arm_time(k).map_or("–".into(), |v| format!("{v:.1}"))
        );
    }
    h += "</table>\n";
    if let Some(rows) = comparison {
        h += &comparison_table(rows, &p.task);
    }
    h += "<h2>Planning time by stage</h2>\n";
    let stages = [
        ("database load/build", t.database_s),
        ("region fit", t.region_s),
        ("floor grid", t.floor_s),
        ("bigraph", t.bigraph_s),
        ("set cover", t.cover_s),
        ("placement, other steps", (t.placement_s - t.cover_s - t.azimuth_split_s - t.ik_check_s).max(0.0)),
        ("azimuth split", t.azimuth_split_s),
        ("IK post-check", t.ik_check_s),
        ("tours", t.tours_s),
        ("IK configurations", t.ik_s),
        ("configuration path", t.config_path_s),
        ("collision model", t.collision_setup_s),
        ("motion + TOPP-RA", t.motion_s),
    ];
    let items: Vec<(String, f64, String)> =
        stages.iter().map(|(n, s)| (n.to_string(), s * 1e3, "#4c78a8".to_string())).collect();
    h += &bars(&items, "ms");
    if let Some(samples) = &p.trajectory {
        h += "\n<h2>Motion timeline</h2>\n";
        let total = samples.last().map_or(0.0, |s| s.t).max(1e-9);
        let mut s = String::from(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"760\" height=\"60\" role=\"img\">",
        );
        for ph in &outcome.timeline {
            let x = 740.0 * ph.start_s / total;
            let w = (740.0 * (ph.end_s - ph.start_s) / total).max(0.5);
            let colour = match ph.cluster {
                Some(c) => hex(PALETTE[c % PALETTE.len()]),
                None => "#999999".into(),
            };
            let _ = write!(
                s,
                "<rect x=\"{x:.1}\" y=\"5\" width=\"{w:.1}\" height=\"26\" fill=\"{colour}\"><title>{} {:.1}–{:.1} s</title></rect>",
                ph.kind, ph.start_s, ph.end_s
            );
        }
        let _ = write!(
            s,
            "<text x=\"0\" y=\"50\" font-size=\"12\">0 s</text><text x=\"700\" y=\"50\" font-size=\"12\">{total:.1} s</text></svg>"
        );
        h += &s;
        h += "<p>Grey: base moves (arm at home); colours: the arm at each cluster, in the clusters' colours.</p>";
    }
    h += "\n</body></html>\n";
    h
}

/// Table II: every method beside the paper's figures (the paper's are for the one-sided wing).
fn comparison_table(rows: &[crate::compare::CompareRow], task: &str) -> String {
    let mut h = format!(
        "<h2>Comparison with the paper's baselines (Table II)</h2>\n<p>Measured on <code>{}</code> in this run, same robot, \
         collision model and limits ({:?}); planning time excludes the (cached) database. The paper's figures are for \
         the one-sided wing, its motion times under its code's limits (<code>--motion-limits paper</code>).</p>\n<table id=\"compare\"><tr><th>method</th><th>base poses</th><th>planning (s)</th>\
         <th>motion (s)</th><th>paper: base poses</th><th>paper: planning (s)</th><th>paper: motion (s)</th></tr>\n",
        esc(task),
        rows.first().map(|r| r.motion_limits).unwrap_or_default()
    );
    for r in rows {
        let (pb, pp, pm) = r.method.paper_table_ii();
        let _ = writeln!(
            h,
            "<tr data-method=\"{}\"><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.1}</td><td>{pb}</td><td>{pp:.1}</td><td>{pm:.1}</td></tr>",
            r.method.name(),
            esc(r.method.table_name()),
            r.base_poses,
            r.planning_time_s,
            r.motion_time_s
        );
    }
    h += "</table>\n";
    h
}
