//! The LP optimum of every OR-Library set-cover instance of a folder, weighted and with unit
//! costs, by the simplex of `good_lp` + `microlp`: the reference the Lagrangian bound is measured
//! against (`tests/fixtures/orlib-lp.csv` is this program's output).
//!
//! `cargo run --release -p reachplan --example orlib_lp -- ../shared/data/orlib-scp > crates/reachplan/tests/fixtures/orlib-lp.csv`

use good_lp::{Expression, Solution, SolverModel, constraint, microlp, variable, variables};
use reachplan::cover::{CoverProblem, orlib};

fn lp_optimum(p: &CoverProblem) -> Result<f64, String> {
    let mut vars = variables!();
    let x: Vec<_> = (0..p.n_cols()).map(|_| vars.add(variable().min(0.0))).collect();
    let objective: Expression = x.iter().enumerate().map(|(j, v)| p.cost(j) * *v).sum();
    let mut model = vars.minimise(&objective).using(microlp);
    for i in 0..p.n_rows() {
        let row: Expression = p.row(i).iter().map(|&j| x[j as usize]).sum();
        model = model.with(constraint!(row >= 1));
    }
    let solution = model.solve().map_err(|e| e.to_string())?;
    Ok(x.iter().enumerate().map(|(j, v)| p.cost(j) * solution.value(*v)).sum())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: orlib_lp DIR")?;
    let mut files: Vec<_> = std::fs::read_dir(&dir)?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "txt")
                && p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("scp"))
        })
        .collect();
    files.sort();
    println!("instance,variant,lp_optimum,seconds");
    for f in files {
        let name = f.file_stem().unwrap_or_default().to_string_lossy().into_owned();
        let p = orlib::read_scp(&f)?;
        for (variant, q) in [("weighted", p.clone()), ("unicost", p.with_unit_costs())] {
            let t = std::time::Instant::now();
            let v = lp_optimum(&q)?;
            println!("{name},{variant},{v:.6},{:.2}", t.elapsed().as_secs_f64());
        }
    }
    Ok(())
}
