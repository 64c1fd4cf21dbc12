//! The top view of a plan (the paper's Fig. 2e): obstacles, floor points shaded by how many
//! targets they reach, targets coloured by cluster, each base footprint with a yaw arrow.

use plotters::prelude::*;

use crate::plan::Outcome;
use crate::robot::Robot;
use crate::task::Task;

/// A qualitative palette (Tableau 10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour of cluster (or series) `k`: [`PALETTE`], repeating.
pub fn cluster_colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// The clusters plot as an SVG document.
pub fn clusters_svg(outcome: &Outcome, task: &Task, robot: &Robot) -> String {
    let plan = &outcome.plan;
    let bg = &outcome.bigraph;
    let scene = &task.scene;
    // Extent: the floor region, the targets and the bases, with a margin.
    let mut xs = vec![scene.floor.x_m[0], scene.floor.x_m[1]];
    let mut ys = vec![scene.floor.y_m[0], scene.floor.y_m[1]];
    for t in &task.targets {
        xs.push(t.position.x);
        ys.push(t.position.y);
    }
    for (lo, hi) in scene.obstacles.iter().map(crate::task::BoxObstacle::bounds) {
        xs.extend([lo.x, hi.x]);
        ys.extend([lo.y, hi.y]);
    }
    if plan.base_tour.is_some() {
        xs.push(robot.home.base.x);
        ys.push(robot.home.base.y);
    }
    let lim = |v: &[f64]| {
        (
            v.iter().copied().fold(f64::INFINITY, f64::min) - 0.3,
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.3,
        )
    };
    let (x0, x1) = lim(&xs);
    let (y0, y1) = lim(&ys);
    let width = 900u32;
    let height = ((width as f64 - 80.0) * (y1 - y0) / (x1 - x0) + 100.0).clamp(300.0, 2000.0) as u32;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        let _ = root.fill(&WHITE);
        let bound = plan.cover.lower_bound.map_or("none".to_string(), |b| b.to_string());
        let caption = format!(
            "{}: {} targets, {} clusters (cover {} by {}, lower bound {bound})",
            plan.task,
            plan.targets.len() - plan.unreachable.len(),
            plan.clusters.len(),
            plan.cover.cost,
            plan.cover.solver,
        );
        let Ok(mut c) = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(x0..x1, y0..y1)
        else {
            return String::new();
        };
        let _ = c.configure_mesh().x_desc("x (m)").y_desc("y (m)").disable_mesh().draw();
        // Floor points shaded by the number of targets they reach.
        let g = bg.floor.region.grid_m;
        let most =
            (0..bg.point_targets.rows()).map(|f| bg.point_targets.row(f).len()).max().unwrap_or(1).max(1);
        let _ = c.draw_series((0..bg.floor.points.len()).map(|f| {
            let p = bg.floor.points[f];
            let n = bg.point_targets.row(f).len();
            let shade = if n == 0 { 245 } else { (225.0 - 150.0 * n as f64 / most as f64) as u8 };
            let col = if n == 0 { RGBColor(245, 245, 245) } else { RGBColor(shade, shade, 255) };
            Rectangle::new(
                [(p[0] - 0.45 * g, p[1] - 0.45 * g), (p[0] + 0.45 * g, p[1] + 0.45 * g)],
                col.filled(),
            )
        }));
        // Obstacles.
        for o in &scene.obstacles {
            let corners = o.floor_corners().map(|[x, y]| (x, y));
            let _ = c.draw_series(std::iter::once(Polygon::new(
                corners.to_vec(),
                RGBColor(120, 120, 120).mix(0.5).filled(),
            )));
            let (lo, hi) = o.bounds();
            let _ = c.draw_series(std::iter::once(Text::new(
                o.name.clone(),
                (lo.x + 0.02, hi.y - 0.02),
                ("sans-serif", 11),
            )));
        }
        // Targets by cluster; unreachable ones as black crosses.
        for (k, cl) in plan.clusters.iter().enumerate() {
            let col = cluster_colour(k);
            let _ = c.draw_series(cl.targets.iter().map(|&t| {
                let p = task.targets[t].position;
                Circle::new((p.x, p.y), 3, col.filled())
            }));
        }
        let _ = c.draw_series(plan.unreachable.iter().map(|&t| {
            let p = task.targets[t].position;
            Cross::new((p.x, p.y), 4, BLACK.stroke_width(2))
        }));
        // The base tour: home → bases in visiting order → home.
        if let Some(order) = &plan.base_tour {
            let h = robot.home.base;
            let pts: Vec<(f64, f64)> = std::iter::once((h.x, h.y))
                .chain(order.iter().map(|&c| (plan.clusters[c].base.x, plan.clusters[c].base.y)))
                .chain(std::iter::once((h.x, h.y)))
                .collect();
            let _ = c.draw_series(std::iter::once(PathElement::new(pts, BLACK.mix(0.6).stroke_width(1))));
            let _ = c.draw_series(std::iter::once(Text::new("home", (h.x + 0.05, h.y), ("sans-serif", 12))));
        }
        // Bases: footprint, yaw arrow, the floor point.
        if let Some(base) = &robot.base {
            for (k, cl) in plan.clusters.iter().enumerate() {
                let col = cluster_colour(k);
                let corners = base.footprint.corners(&cl.base);
                let mut ring: Vec<(f64, f64)> = corners.iter().map(|p| (p[0], p[1])).collect();
                ring.push(ring[0]);
                let _ = c.draw_series(std::iter::once(Polygon::new(ring.clone(), col.mix(0.15).filled())));
                let _ = c.draw_series(std::iter::once(PathElement::new(ring, col.stroke_width(2))));
                let (s, co) = cl.base.yaw.sin_cos();
                let tip = (cl.base.x + 0.35 * co, cl.base.y + 0.35 * s);
                let _ = c.draw_series(std::iter::once(PathElement::new(
                    vec![(cl.base.x, cl.base.y), tip],
                    col.stroke_width(3),
                )));
                let head =
                    |a: f64| (tip.0 - 0.08 * (cl.base.yaw + a).cos(), tip.1 - 0.08 * (cl.base.yaw + a).sin());
                let _ = c.draw_series(std::iter::once(PathElement::new(
                    vec![head(0.5), tip, head(-0.5)],
                    col.stroke_width(3),
                )));
                let fp = cl.floor_point;
                let _ = c.draw_series(std::iter::once(Cross::new((fp[0], fp[1]), 5, col.stroke_width(2))));
                let _ = c.draw_series(std::iter::once(Text::new(
                    format!("{}", k + 1),
                    (cl.base.x - 0.05, cl.base.y - 0.05),
                    ("sans-serif", 14).into_font().color(&col),
                )));
            }
        }
        let _ = root.present();
    }
    out
}

/// A line chart (markers and lines per series) as an SVG document.
pub fn line_chart(title: &str, x_label: &str, y_label: &str, series: &[(String, Vec<(f64, f64)>)]) -> String {
    let pts = series.iter().flat_map(|s| s.1.iter().copied());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, f64::NEG_INFINITY);
    for (x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() || !y1.is_finite() {
        return String::new();
    }
    let (dx, dy) = (((x1 - x0) * 0.05).max(1e-9), ((y1 - y0) * 0.1).max(1e-9));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (640, 400)).into_drawing_area();
        let _ = root.fill(&WHITE);
        let Ok(mut c) = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 15))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(x0 - dx..x1 + dx, y0..y1 + dy)
        else {
            return String::new();
        };
        let _ = c.configure_mesh().x_desc(x_label).y_desc(y_label).draw();
        for (k, (name, data)) in series.iter().enumerate() {
            let col = cluster_colour(k);
            if let Ok(a) = c.draw_series(LineSeries::new(data.iter().copied(), col.stroke_width(2))) {
                a.label(name.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2)));
            }
            let _ = c.draw_series(data.iter().map(|&(x, y)| Circle::new((x, y), 3, col.filled())));
        }
        let _ = c.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw();
        let _ = root.present();
    }
    out
}
