//! `report.html`: one self-contained page (inline SVG, CSS and one inline script, no network)
//! with the summary, the robot at each base pose (its collision shapes at a representative
//! configuration, top and side), a replay of the whole trajectory, the top view with the base
//! tour, the reachable region, a table per cluster, the planning-time breakdown (the paper's
//! Fig. 7), the motion timeline and the cover's bound.

use std::fmt::Write as _;

use super::robot_view::{self, Frame2, Outline, View};
use super::svg::{cluster_colour, clusters_svg};
use crate::motion::trajectory::VisitCycle;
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
    let mut h = page_head(&p.task, &p.robot.name);
    h += &summary_table(outcome);
    h += &robot_section(outcome, task, robot);
    h += &replay_section(outcome, task, robot);
    h += "<h2>Top view: floor points, clusters, bases and the base tour</h2>\n";
    h += inline_svg(&clusters_svg(outcome, task, robot));
    h += &region_section(outcome);
    h += &clusters_table(outcome);
    if let Some(rows) = comparison {
        h += &comparison_table(rows, &p.task);
    }
    h += &stages_chart(&outcome.timing);
    h += &timeline_section(outcome);
    h += "\n</body></html>\n";
    h
}

/// The page's head (title, styles) and its heading, for task `task` on robot `robot`.
fn page_head(task: &str, robot: &str) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>reachplan: {}</title><style>\
         body{{font-family:sans-serif;margin:24px;max-width:1000px;color:#222}}h1{{font-size:22px}}h2{{font-size:17px;margin-top:28px}}\
         table{{border-collapse:collapse;margin:8px 0}}th,td{{border:1px solid #ccc;padding:3px 8px;text-align:left;font-size:13px}}\
         th{{background:#f4f4f4}}td{{font-variant-numeric:tabular-nums}}.swatch{{display:inline-block;width:10px;height:10px;margin-right:4px}}\
         {ROBOT_CSS}\
         </style></head><body>\n<h1>reachplan: {} on {}</h1>\n",
        esc(task),
        esc(task),
        esc(robot)
    );
    h
}

/// "Summary": the plan's counts, robustness, cover, sequence and motion metrics and timings,
/// each row tagged with its `data-metric` key.
fn summary_table(outcome: &Outcome) -> String {
    let p = &outcome.plan;
    let t = &outcome.timing;
    let mut h = String::from("<h2>Summary</h2><table>\n");
    row(&mut h, "targets", "targets", p.targets.len().to_string());
    row(&mut h, "unreachable targets", "unreachable", p.unreachable.len().to_string());
    row(&mut h, "base poses (clusters)", "clusters", p.clusters.len().to_string());
    robustness_row(&mut h, p);
    cover_row(&mut h, &p.cover);
    if let Some(s) = &p.metrics.sequence {
        sequence_rows(&mut h, s);
    }
    if let Some(m) = &p.metrics.motion {
        let cycle = p.visits.as_ref().and_then(|v| v.first()).and_then(|v| v.cycle.as_ref());
        motion_rows(&mut h, m, p.standoff_m, cycle);
    }
    row(&mut h, "planning time (database excluded)", "planning_ms", format!("{:.1} ms", t.planning_s * 1e3));
    row(
        &mut h,
        "database",
        "database",
        format!("{:.3} s ({})", t.database_s, if t.database_cached { "cached" } else { "built" }),
    );
    h += "</table>\n";
    h
}

/// The robustness row: the summary, then whether each base survives.
fn robustness_row(h: &mut String, p: &crate::plan::Plan) {
    let r = &p.metrics.robustness;
    let per_base: Vec<String> =
        (0..p.clusters.len()).map(|c| format!("{}: {}", c + 1, r.survives(c).unwrap_or_default())).collect();
    row(
        h,
        "robustness to the base's localisation error",
        "robustness",
        format!("{}; {}", r.summary(), per_base.join("; ")),
    );
}

/// The cover row: with its lower bound and gap when the solver gives one.
fn cover_row(h: &mut String, cover: &crate::cluster::CoverSummary) {
    if let Some(bound) = cover.lower_bound {
        row(
            h,
            "cover (solver, cost, lower bound, gap, status)",
            "cover",
            format!(
                "{}, {}, {}, {:.1} %, {}",
                cover.solver,
                cover.cost,
                bound,
                100.0 * crate::cover::gap(cover.cost, bound),
                cover.status
            ),
        );
    } else {
        row(h, "method (no lower bound)", "cover", format!("{}, {}", cover.solver, cover.status));
    }
}

/// The sequence stage's rows: base travel, tool path, configuration cost.
fn sequence_rows(h: &mut String, s: &crate::sequence::plan::SequenceMetrics) {
    row(h, "base travel", "base_travel", format!("{:.2} m, {:.1} s", s.base_travel_m, s.base_travel_s));
    row(h, "tool path", "tool_path", format!("{:.2} m", s.task_path_m));
    row(
        h,
        "configuration cost",
        "configuration_cost",
        format!("{:.2} s ({} configurations)", s.configuration_cost, s.configurations),
    );
}

/// The motion stage's rows: times, drilling cycle, clearances, planned and unplanned moves.
fn motion_rows(h: &mut String, m: &crate::plan::MotionMetrics, standoff_m: f64, cycle: Option<&VisitCycle>) {
    row(
        h,
        "motion time",
        "motion_time_s",
        format!(
            "{:.1} s ({:?} limits), at least {:.1} s for these moves",
            m.motion_time_s, m.motion_limits, m.motion_lower_bound_s
        ),
    );
    row(
        h,
        "transfers / drilling cycles (of which feed) / base / base and arm together / dwell",
        "times",
        format!(
            "{:.1} s / {:.1} s ({:.1} s) / {:.1} s / {:.1} s / {:.1} s",
            m.arm_time_s,
            m.approach_time_s,
            m.feed_time_s,
            m.base_time_s,
            m.whole_body_time_s,
            m.dwell_time_s
        ),
    );
    row(
        h,
        "drilling cycle",
        "drill_cycle",
        if let Some(c) = cycle.filter(|_| m.drill_cycle) {
            format!(
                "{}: standoff {:.3} m, R-plane {:.3} m, depth {:.3} m, feed {} m/s; the tip within {:.1e} m of each hole's axis",
                c.kind, standoff_m, c.r_plane_m, c.depth_m, c.feed_m_s, m.max_line_deviation_m
            )
        } else {
            format!("off: point-to-point visits at the standoff {standoff_m:.3} m")
        },
    );
    row(h, "margins (scene / self / base)", "margins", mm(&m.margins));
    row(h, "smallest clearance at the samples", "min_clearance", mm(&m.min_clearance));
    row(
        h,
        "smallest clearance between samples (bound)",
        "min_clearance_between_samples",
        mm(&m.min_clearance_between_samples),
    );
    row(h, "arm moves around obstacles (RRT-Connect)", "rrt_moves", m.rrt_moves.to_string());
    if !m.unplanned_moves.is_empty() {
        let listed: Vec<String> = m.unplanned_moves.iter().map(|u| esc(&u.describe())).collect();
        row(
            h,
            "UNPLANNED moves (partial plan: no motion for these)",
            "unplanned_moves",
            format!("{}: {}", m.unplanned_moves.len(), listed.join("; ")),
        );
    }
}

/// A clearance (scene / self / base) in millimetres.
fn mm(c: &crate::motion::collision::Clearance) -> String {
    format!("{:.1} / {:.1} / {:.1} mm", 1e3 * c.scene_m, 1e3 * c.self_m, 1e3 * c.base_m)
}

/// "Reachable region": the first database's plot with the fitted region, when both exist.
fn region_section(outcome: &Outcome) -> String {
    let mut h = String::new();
    if let (Some(db), Some(r)) = (outcome.databases.first(), outcome.plan.regions.first()) {
        h += "\n<h2>Reachable region (robot frame)</h2>\n";
        let _ = writeln!(h, "<p>{}.</p>", esc(&r.to_string()));
        h += inline_svg(&crate::reach::plot::svg(db, Some(r), None));
    }
    h
}

/// "Clusters": a row per cluster, its base pose, target count and arm time (once there is a
/// trajectory).
fn clusters_table(outcome: &Outcome) -> String {
    let p = &outcome.plan;
    let mut h = String::from(
        "\n<h2>Clusters</h2><table><tr><th>#</th><th>base x (m)</th><th>base y (m)</th><th>yaw (°)</th><th>targets</th><th>arm time (s)</th></tr>\n",
    );
    for (k, c) in p.clusters.iter().enumerate() {
        let _ = writeln!(
            h,
            "<tr><td><span class=\"swatch\" style=\"background:{}\"></span>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.1}</td><td>{}</td><td>{}</td></tr>",
            hex(cluster_colour(k)),
            k + 1,
            c.base.x,
            c.base.y,
            c.base.yaw.to_degrees(),
            c.targets.len(),
            cluster_arm_time(outcome, k).map_or("–".into(), |v| format!("{v:.1}"))
        );
    }
    h += "</table>\n";
    h
}

/// The time the timeline spends at cluster `c`, when the plan has a trajectory.
fn cluster_arm_time(outcome: &Outcome, c: usize) -> Option<f64> {
    outcome.plan.trajectory.as_ref().map(|_| {
        outcome
            .timeline
            .iter()
            .filter(|ph| ph.cluster == Some(c))
            .map(|ph| ph.end_s - ph.start_s)
            .sum::<f64>()
    })
}

/// "Planning time by stage" (the paper's Fig. 7) as a bar chart in milliseconds.
fn stages_chart(t: &crate::plan::Timing) -> String {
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
    String::from("<h2>Planning time by stage</h2>\n") + &bars(&items, "ms")
}

/// "Motion timeline": each phase as a bar in its cluster's colour (grey for base moves), when
/// the plan has a trajectory.
fn timeline_section(outcome: &Outcome) -> String {
    let Some(samples) = &outcome.plan.trajectory else {
        return String::new();
    };
    let mut h = String::from("\n<h2>Motion timeline</h2>\n");
    let total = samples.last().map_or(0.0, |s| s.t).max(1e-9);
    let mut s =
        String::from("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"760\" height=\"60\" role=\"img\">");
    for ph in &outcome.timeline {
        let x = 740.0 * ph.start_s / total;
        let w = (740.0 * (ph.end_s - ph.start_s) / total).max(0.5);
        let colour = match ph.cluster {
            Some(c) => hex(cluster_colour(c)),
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
    h
}

/// The styles of the robot's pictures: base grey, arm orange, tool red, obstacles grey,
/// workpiece blue-grey.
const ROBOT_CSS: &str = ".rb{fill:#c8c8c8;stroke:#555;stroke-width:.6}polygon.ra,circle.ra{fill:#e8a33d;fill-opacity:.85;stroke:#8a5a10;stroke-width:.6}\
line.ra{stroke:#e8a33d;stroke-opacity:.85;stroke-linecap:round}polygon.rt,circle.rt{fill:#c0392b;stroke:#7b241c;stroke-width:.5}\
line.rt{stroke:#c0392b;stroke-linecap:round}.so{fill:#dddddd;stroke:#999;stroke-width:.5}.sw{fill:#cfd8e3;stroke:#9aa8b8;stroke-width:.3}\
.views{display:flex;gap:12px;flex-wrap:wrap;align-items:flex-start}.views figure{margin:0}.views figcaption{font-size:12px;color:#555}";

/// The outlines `(class, outline)` of a view in frame `f` as an SVG `width` × `height` px, then
/// `extra` (the closing tag left to the caller).
fn view_svg(items: &[(&str, &Outline)], f: &Frame2, (width, height): (f64, f64), extra: &str) -> String {
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" role=\"img\">"
    );
    for (class, o) in items {
        s += &robot_view::svg_element(o, f, class);
    }
    s + extra
}

/// Targets `targets` as dots of radius `r` px in `view`.
fn target_dots(task: &Task, targets: &[usize], view: View, f: &Frame2, colour: &str, r: f64) -> String {
    let mut s = String::new();
    for &t in targets {
        let [x, y] = f.px(view.project(task.targets[t].position));
        let _ = write!(s, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{r}\" fill=\"{colour}\"/>");
    }
    s
}

/// "The robot at each base pose": per cluster its collision shapes at the configuration of the
/// cluster's middle visit (home before the sequence stage), with the workpiece, obstacles and the
/// cluster's targets, from above and from the base's side.
fn robot_section(outcome: &Outcome, task: &Task, robot: &Robot) -> String {
    let p = &outcome.plan;
    if p.clusters.is_empty() {
        return String::new();
    }
    let mut h = String::from(
        "<h2 id=\"robot\">The robot at each base pose</h2>\n<p>Its collision shapes (from the robot description) at the \
         configuration of the cluster's middle visit, with the workpiece and obstacles: from above, and from the base's \
         left side (horizontal: along its heading). Dots: the cluster's targets.</p>\n",
    );
    let visits = p.visits.as_deref().unwrap_or(&[]);
    for (c, cl) in p.clusters.iter().enumerate() {
        let mine: Vec<_> = visits.iter().filter(|v| v.cluster == c).collect();
        let (q, which) = match mine.get(mine.len() / 2) {
            Some(v) => (v.joints, format!("visit of target {}", esc(&p.targets[v.target].name))),
            None => (robot.home.arm, "home configuration (no sequence yet)".to_string()),
        };
        let colour = hex(cluster_colour(c));
        let _ = write!(
            h,
            "<h3 style=\"font-size:14px\"><span class=\"swatch\" style=\"background:{colour}\"></span>Base pose {}: ({:+.2}, {:+.2}) m, yaw {:+.1}°, {} targets; the arm at the {which}</h3>\n<div class=\"views\" data-cluster=\"{c}\">",
            c + 1,
            cl.base.x,
            cl.base.y,
            cl.base.yaw.to_degrees(),
            cl.targets.len()
        );
        let side = View::Side { yaw: cl.base.yaw, origin: [cl.base.x, cl.base.y] };
        for (view, name) in [(View::Top, "top"), (side, "side")] {
            let robot_o = robot_view::robot_outlines(robot, &cl.base, &q, view);
            let scene_o = robot_view::scene_outlines(&task.scene, view);
            let pts: Vec<Outline> = cl
                .targets
                .iter()
                .map(|&t| Outline::Disc(view.project(task.targets[t].position), 0.0))
                .collect();
            let (mut lo, mut hi) = robot_view::bounds(robot_o.iter().map(|(_, o)| o).chain(&pts));
            for k in 0..2 {
                lo[k] -= 0.15;
                hi[k] += 0.15;
            }
            // Only what falls in the window is drawn: a big workpiece's far triangles are left out.
            let inside = |o: &Outline| {
                let (a, b) = robot_view::bounds([o]);
                a[0] <= hi[0] && b[0] >= lo[0] && a[1] <= hi[1] && b[1] >= lo[1]
            };
            let mut items: Vec<(&str, &Outline)> =
                scene_o.iter().filter(|(_, o)| inside(o)).map(|(k, o)| (*k, o)).collect();
            items.extend(robot_o.iter().map(|(part, o)| (part.class(), o)));
            let width = if name == "top" { 420.0 } else { 480.0 };
            let (f, height) = Frame2::fit(lo, hi, width);
            let dots = target_dots(task, &cl.targets, view, &f, &colour, 2.0);
            let svg = view_svg(&items, &f, (width, height), &dots);
            let _ = write!(
                h,
                "<figure data-view=\"{name}\">{svg}</svg><figcaption>{name} view</figcaption></figure>"
            );
        }
        h += "</div>\n";
    }
    h
}

/// The most frames the replay holds (evenly spread in time).
pub const REPLAY_FRAMES: usize = 300;

/// "Replay": the whole trajectory from above, the robot's collision shapes at up to
/// [`REPLAY_FRAMES`] instants, stepped by an inline script (play/pause, a slider).
fn replay_section(outcome: &Outcome, task: &Task, robot: &Robot) -> String {
    let Some(samples) = outcome.plan.trajectory.as_deref().filter(|s| !s.is_empty()) else {
        return String::new();
    };
    let frames = robot_view::replay_frames(samples, REPLAY_FRAMES);
    let posed: Vec<Vec<(robot_view::Part, Outline)>> = frames
        .iter()
        .map(|&i| {
            let s = &samples[i];
            let base = crate::robot::BasePose::from(s.base);
            robot_view::robot_outlines(robot, &base, &s.joints, View::Top)
        })
        .collect();
    let scene_o = robot_view::scene_outlines(&task.scene, View::Top);
    let target_o: Vec<Outline> =
        task.targets.iter().map(|t| Outline::Disc(View::Top.project(t.position), 0.0)).collect();
    let (mut lo, mut hi) = robot_view::bounds(
        posed.iter().flatten().map(|(_, o)| o).chain(&target_o).chain(scene_o.iter().map(|(_, o)| o)),
    );
    for k in 0..2 {
        lo[k] -= 0.2;
        hi[k] += 0.2;
    }
    let width = 760.0;
    let (f, height) = Frame2::fit(lo, hi, width);
    // Each cluster's targets in its colour, the unreachable ones grey.
    let mut dots = target_dots(task, &outcome.plan.unreachable, View::Top, &f, "#444", 1.5);
    for (c, cl) in outcome.plan.clusters.iter().enumerate() {
        dots += &target_dots(task, &cl.targets, View::Top, &f, &hex(cluster_colour(c)), 1.5);
    }
    let items: Vec<(&str, &Outline)> = scene_o.iter().map(|(k, o)| (*k, o)).collect();
    let mut svg = view_svg(&items, &f, (width, height), &dots);
    let _ = write!(
        svg,
        "<g id=\"replay-robot\"></g><text id=\"replay-time\" x=\"8\" y=\"{:.0}\" font-size=\"13\"></text></svg>",
        height - 8.0
    );
    let data: Vec<String> = posed.iter().map(|o| robot_view::frame_json(o, &f)).collect();
    let times: Vec<String> = frames.iter().map(|&i| format!("{:.2}", samples[i].t)).collect();
    let phases: Vec<String> = frames.iter().map(|&i| format!("\"{}\"", samples[i].phase.name())).collect();
    let mut h = format!(
        "<h2 id=\"replay\">Replay</h2>\n<p>The whole trajectory from above ({} s), the robot's collision shapes at {} instants evenly \
         spread in time.</p>\n<p><button id=\"replay-play\" type=\"button\">pause</button> \
         <input id=\"replay-slider\" type=\"range\" min=\"0\" max=\"{}\" value=\"0\" style=\"width:600px\"></p>\n\
         <div id=\"replay-view\" data-frame=\"0\" data-frames=\"{}\">{svg}</div>\n",
        format_args!("{:.1}", samples.last().map_or(0.0, |s| s.t)),
        frames.len(),
        frames.len() - 1,
        frames.len()
    );
    let _ = write!(
        h,
        "<script>\n(function(){{\nconst F=[{}];\nconst T=[{}];\nconst P=[{}];\n{REPLAY_JS}\n}})();\n</script>\n",
        data.join(",\n"),
        times.join(","),
        phases.join(",")
    );
    h
}

/// Steps the replay: draws frame `k` of `F` into `#replay-robot`, `data-frame` on the view
/// follows it; plays by itself at 20 frames a second, looping; the button pauses, the slider
/// picks a frame.
const REPLAY_JS: &str = r#"const NS="http://www.w3.org/2000/svg";
const g=document.getElementById("replay-robot"),view=document.getElementById("replay-view"),
  label=document.getElementById("replay-time"),slider=document.getElementById("replay-slider"),
  button=document.getElementById("replay-play");
function el(name,attrs,cls){const e=document.createElementNS(NS,name);e.setAttribute("class",cls);
  for(const k in attrs)e.setAttribute(k,attrs[k]);return e;}
function draw(k){g.replaceChildren();
  for(const s of F[k]){const c=s[0],v=s.slice(2);
    if(s[1]===0){const p=[];for(let i=0;i<v.length;i+=2)p.push(v[i]+","+v[i+1]);g.appendChild(el("polygon",{points:p.join(" ")},c));}
    else if(s[1]===1)g.appendChild(el("line",{x1:v[0],y1:v[1],x2:v[2],y2:v[3],"stroke-width":v[4]},c));
    else g.appendChild(el("circle",{cx:v[0],cy:v[1],r:v[2]},c));}
  label.textContent="t = "+T[k]+" s ("+P[k]+")";view.dataset.frame=k;slider.value=k;}
let k=0,timer=null;
function play(){timer=setInterval(()=>{k=(k+1)%F.length;draw(k);},50);button.textContent="pause";}
function pause(){clearInterval(timer);timer=null;button.textContent="play";}
button.addEventListener("click",()=>timer?pause():play());
slider.addEventListener("input",()=>{pause();k=+slider.value;draw(k);});
draw(0);play();"#;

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
