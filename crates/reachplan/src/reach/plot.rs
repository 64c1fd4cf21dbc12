//! SVG plots of a database: a side view (x′z′ at y′ = 0) and a top view slice (x′y′), the valid
//! voxels shaded by their mean number of IK solutions, partly reached voxels by the fraction of
//! directions reached, and the fitted region drawn over them (the paper's Fig. 4).

use plotters::prelude::*;

use super::{ReachDatabase, ReachRegion};

type Plot<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Runs of consecutive samples `t ↦ point` where `keep` holds, as polylines.
fn runs(
    n: usize,
    point: impl Fn(f64) -> (f64, f64),
    keep: impl Fn((f64, f64)) -> bool,
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur = Vec::new();
    for s in 0..=n {
        let p = point(s as f64 / n as f64);
        if keep(p) {
            cur.push(p);
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out.retain(|r| r.len() > 1);
    out
}

fn circle(c: (f64, f64), r: f64) -> impl Fn(f64) -> (f64, f64) {
    move |t| {
        let a = t * std::f64::consts::TAU;
        (c.0 + r * a.cos(), c.1 + r * a.sin())
    }
}

fn voxel_color(db: &ReachDatabase, idx: usize, max_mean: f64) -> Option<RGBColor> {
    if db.is_valid(idx) {
        // Valid: green, darker with more solutions.
        let t = (db.mean_solutions(idx) / max_mean.max(1e-9)).clamp(0.0, 1.0);
        Some(RGBColor((170.0 - 140.0 * t) as u8, (220.0 - 90.0 * t) as u8, (170.0 - 120.0 * t) as u8))
    } else if db.reached[idx] > 0 {
        let f = db.reached_fraction(idx);
        Some(RGBColor(250, (235.0 - 80.0 * f) as u8, (200.0 - 150.0 * f) as u8))
    } else {
        None
    }
}

fn draw_runs(chart: &mut Plot, runs: Vec<Vec<(f64, f64)>>) {
    for r in runs {
        let _ = chart.draw_series(LineSeries::new(r, BLACK.stroke_width(2)));
    }
}

/// The side and top views as one SVG document. `top_z` picks the top view's height (default:
/// the middle of the region's z range, or of the grid).
pub fn svg(db: &ReachDatabase, region: Option<&ReachRegion>, top_z: Option<f64>) -> String {
    let g = &db.grid;
    let v = g.voxel_m;
    let max_mean = (0..g.len()).filter(|&i| db.is_valid(i)).map(|i| db.mean_solutions(i)).fold(0.0, f64::max);
    let x_hi = g.nx as f64 * v;
    let z_hi = g.nz as f64 * v;
    let y_hi = (g.ny / 2) as f64 * v + 0.5 * v;
    let z_top = top_z.unwrap_or_else(|| region.map_or(0.5 * z_hi, |r| 0.5 * (r.z_min + r.z_max)));
    let k_top = ((z_top / v).floor().max(0.0) as usize).min(g.nz.saturating_sub(1));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (1100, 520)).into_drawing_area();
        let _ = root.fill(&WHITE);
        let title = format!(
            "{}: θ ∈ [{:.0}°, {:.0}°], voxel {} m, {} valid of {} voxels",
            db.robot,
            db.params.polar_deg[0],
            db.params.polar_deg[1],
            v,
            db.valid_count(),
            g.len()
        );
        let root = root.titled(&title, ("sans-serif", 16)).unwrap_or(root);
        let (left, right) = root.split_horizontally(520);
        // Side view: y′ = 0 slice.
        if let Ok(mut c) = ChartBuilder::on(&left)
            .caption("side view (y′ = 0)", ("sans-serif", 14))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..x_hi, 0.0..z_hi)
        {
            let _ = c.configure_mesh().x_desc("x′ (m)").y_desc("z′ (m), floor = 0").draw();
            let j0 = g.ny / 2;
            let cells = (0..g.nz).flat_map(|k| (0..g.nx).map(move |i| (i, k))).filter_map(|(i, k)| {
                let idx = g.index(i, j0, k);
                voxel_color(db, idx, max_mean).map(|col| {
                    let p = g.center(i, j0, k);
                    Rectangle::new(
                        [(p.x - v / 2.0, p.z - v / 2.0), (p.x + v / 2.0, p.z + v / 2.0)],
                        col.filled(),
                    )
                })
            });
            let _ = c.draw_series(cells);
            if let Some(r) = region {
                let inside = |(x, z): (f64, f64)| {
                    let d = ((x - r.x_s).powi(2) + (z - r.z_s).powi(2)).sqrt();
                    x >= r.x_min - 1e-9
                        && z >= r.z_min - 1e-9
                        && z <= r.z_max + 1e-9
                        && d >= r.r_min - 1e-9
                        && d <= r.r_max + 1e-9
                };
                draw_runs(&mut c, runs(720, circle((r.x_s, r.z_s), r.r_max), inside));
                draw_runs(&mut c, runs(720, circle((r.x_s, r.z_s), r.r_min), inside));
                draw_runs(&mut c, runs(400, |t| (r.x_min, t * z_hi), inside));
                draw_runs(&mut c, runs(400, |t| (t * x_hi, r.z_min), inside));
                draw_runs(&mut c, runs(400, |t| (t * x_hi, r.z_max), inside));
                let _ = c.draw_series(std::iter::once(Circle::new((r.x_s, r.z_s), 3, BLACK.filled())));
            }
        }
        // Top view slice.
        if let Ok(mut c) = ChartBuilder::on(&right)
            .caption(format!("top view (z′ = {:.2} m)", g.center(0, 0, k_top).z), ("sans-serif", 14))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..x_hi, -y_hi..y_hi)
        {
            let _ = c.configure_mesh().x_desc("x′ (m)").y_desc("y′ (m)").draw();
            let cells = (0..g.ny).flat_map(|j| (0..g.nx).map(move |i| (i, j))).filter_map(|(i, j)| {
                let idx = g.index(i, j, k_top);
                voxel_color(db, idx, max_mean).map(|col| {
                    let p = g.center(i, j, k_top);
                    Rectangle::new(
                        [(p.x - v / 2.0, p.y - v / 2.0), (p.x + v / 2.0, p.y + v / 2.0)],
                        col.filled(),
                    )
                })
            });
            let _ = c.draw_series(cells);
            if let Some(r) = region
                && let Some((a, b)) = r.annulus_at(g.center(0, 0, k_top).z)
            {
                let inside = |(x, y): (f64, f64)| {
                    let d = ((x - r.x_s).powi(2) + y * y).sqrt();
                    x >= r.x_min - 1e-9 && d >= a - 1e-9 && d <= b + 1e-9
                };
                draw_runs(&mut c, runs(720, circle((r.x_s, 0.0), b), inside));
                draw_runs(&mut c, runs(720, circle((r.x_s, 0.0), a), inside));
                draw_runs(&mut c, runs(400, |t| (r.x_min, -y_hi + 2.0 * y_hi * t), inside));
            }
        }
        let _ = root.present();
    }
    out
}
