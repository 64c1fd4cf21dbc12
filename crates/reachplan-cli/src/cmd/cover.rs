//! `reachplan cover` and `reachplan bench cover`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use reachplan::cover::{CoverProblem, CoverResult, Limits, SolverKind, Status, orlib};

use super::args::choice;

use crate::{out, outln};

/// Arguments of `reachplan cover`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// An OR-Library set-cover file.
    file: PathBuf,
    /// File format: `scp` (row-wise) or `rail` (column-wise).
    #[arg(long, default_value = "scp")]
    format: String,
    /// Solver.
    #[arg(long, default_value = "lrg", value_parser = choice::<SolverKind>())]
    solver: SolverKind,
    /// Replace every cost by 1.
    #[arg(long)]
    unicost: bool,
    /// Wall-clock limit, seconds (default: lrg 2, exact 60, others 10).
    #[arg(long)]
    time_limit_s: Option<f64>,
    /// Iteration limit (subgradient steps; nodes for exact).
    #[arg(long)]
    iteration_limit: Option<u64>,
    /// Work budget in nonzeros visited, which makes the answer independent of the machine's
    /// speed (lrg: subgradient steps and local-search steps scaled to the problem; 10⁸ took
    /// 0.6–0.7 s on a problem of 10⁴ rows and 990 143 nonzeros). The plan sets one.
    #[arg(long)]
    work_limit: Option<u64>,
    /// Seed of the random choices.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON: `{"cost", "lower_bound", "gap", "status", "columns" (1-based), "time_s", …}`.
    #[arg(long)]
    json: bool,
}

fn default_time(solver: SolverKind) -> f64 {
    match solver {
        SolverKind::Lrg => 2.0,
        SolverKind::Exact => 60.0,
        SolverKind::Greedy | SolverKind::Lpr => 10.0,
    }
}

fn limits(
    solver: SolverKind,
    time_limit_s: Option<f64>,
    iteration_limit: Option<u64>,
    work_limit: Option<u64>,
    seed: u64,
) -> anyhow::Result<Limits> {
    let mut l =
        Limits::default().with_time_limit_s(time_limit_s.unwrap_or(default_time(solver)))?.with_seed(seed);
    if let Some(n) = iteration_limit {
        l = l.with_iteration_limit(n)?;
    }
    if let Some(w) = work_limit {
        l = l.with_work_limit(w)?;
    }
    Ok(l)
}

fn load(file: &Path, format: &str, unicost: bool) -> anyhow::Result<CoverProblem> {
    let format: orlib::Format = format.parse()?;
    let p = orlib::read(file, format)?;
    Ok(if unicost { p.with_unit_costs() } else { p })
}

/// Runs `reachplan cover`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let limits = limits(args.solver, args.time_limit_s, args.iteration_limit, args.work_limit, args.seed)?;
    let solver = args.solver.solver(limits);
    let p = load(&args.file, &args.format, args.unicost)?;
    let r = solver.solve(&p);
    let one_based: Vec<usize> = r.columns.iter().map(|j| j + 1).collect();
    if args.json {
        let mut v = serde_json::json!({
            "file": args.file.display().to_string(),
            "solver": solver.name(),
            "rows": p.n_rows(),
            "cols": p.n_cols(),
            "cost": r.cost,
            "lower_bound": r.lower_bound,
            "gap": r.gap,
            "status": r.status.name(),
            "iterations": r.iterations,
            "time_s": r.time_s,
            "columns": one_based,
        });
        if let Status::Infeasible { rows } = &r.status {
            v["uncoverable_rows"] = serde_json::json!(rows.iter().map(|i| i + 1).collect::<Vec<_>>());
        }
        outln!("{}", serde_json::to_string(&v)?);
        return Ok(());
    }
    outln!(
        "{}: {} rows × {} columns, {} nonzeros{}",
        args.file.display(),
        p.n_rows(),
        p.n_cols(),
        p.nnz(),
        if args.unicost { ", unit costs" } else { "" }
    );
    outln!("solver       {}", solver.name());
    outln!("status       {}", r.status.name());
    if let Status::Infeasible { rows } = &r.status {
        let names: Vec<String> = rows.iter().map(|i| (i + 1).to_string()).collect();
        outln!("uncoverable  rows {} (1-based)", names.join(" "));
    }
    outln!("cost         {}", r.cost);
    outln!("lower bound  {}", r.lower_bound);
    outln!("gap          {:.3} %", 100.0 * r.gap);
    let label = format!("columns ({})", one_based.len());
    super::print_search_end(r.iterations, None, r.time_s, &label, &one_based);
    Ok(())
}

/// Arguments of `reachplan bench cover`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// The folder with the OR-Library `scp*.txt` files and `anchors.csv`.
    dir: PathBuf,
    /// Every cost 1 (the unicost variant).
    #[arg(long)]
    unicost: bool,
    /// Comma-separated solvers to run.
    #[arg(long, default_value = "greedy,lpr,lrg,exact", value_delimiter = ',', value_parser = choice::<SolverKind>())]
    solvers: Vec<SolverKind>,
    /// Only instances whose name contains this.
    #[arg(long)]
    only: Option<String>,
    /// Time limit per instance for lrg (s).
    #[arg(long, default_value_t = 2.0)]
    lrg_time_s: f64,
    /// Time limit per instance for exact (s).
    #[arg(long, default_value_t = 60.0)]
    exact_time_s: f64,
    /// Run exact on the NRE–NRH sets too (it does not prove them; default: sets 4–6, A–D only).
    #[arg(long)]
    exact_all: bool,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// One anchor measurement.
#[derive(Debug, Clone)]
struct Anchor {
    cost: f64,
    gap_pct: f64,
    cpu_s: f64,
}

#[derive(Debug, Default)]
struct Anchors {
    best: BTreeMap<String, f64>,
    by: BTreeMap<(String, String), Anchor>,
}

fn read_anchors(path: &Path, variant: &str) -> anyhow::Result<Anchors> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().context("anchors.csv is empty")?.split(',').collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).with_context(|| format!("anchors.csv: no `{name}` column"))
    };
    let (ci, cv, cs, cb, cc, cg, ct) = (
        col("instance")?,
        col("variant")?,
        col("solver")?,
        col("best_known")?,
        col("cost")?,
        col("gap_pct")?,
        col("cpu_s")?,
    );
    let mut a = Anchors::default();
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let get = |c: usize| f.get(c).copied().unwrap_or("");
        if get(cv) != variant {
            continue;
        }
        let num = |c: usize| -> anyhow::Result<f64> {
            get(c)
                .parse::<f64>()
                .with_context(|| format!("{}:{}: bad number `{}`", path.display(), k + 2, get(c)))
        };
        a.best.insert(get(ci).to_string(), num(cb)?);
        let anchor = Anchor { cost: num(cc)?, gap_pct: num(cg)?, cpu_s: num(ct).unwrap_or(f64::NAN) };
        a.by.insert((get(ci).to_string(), get(cs).to_string()), anchor);
    }
    Ok(a)
}

/// `scp41` → ("4", 1); `scpnrh5` → ("NRH", 5).
fn family(name: &str) -> (String, u32) {
    let rest = name.trim_start_matches("scp");
    let letters: String = rest.chars().take_while(|c| c.is_ascii_alphabetic()).collect();
    let digits = &rest[letters.len()..];
    if letters.is_empty() {
        let (f, n) = digits.split_at(1.min(digits.len()));
        (f.to_string(), n.parse().unwrap_or(0))
    } else {
        (letters.to_uppercase(), digits.parse().unwrap_or(0))
    }
}

const FAMILY_ORDER: [&str; 11] = ["4", "5", "6", "A", "B", "C", "D", "NRE", "NRF", "NRG", "NRH"];

fn family_rank(f: &str) -> usize {
    FAMILY_ORDER.iter().position(|x| *x == f).unwrap_or(FAMILY_ORDER.len())
}

const ANCHORS: [(&str, &str); 4] =
    [("setcoverpy", "scpy"), ("pycft", "cft"), ("highs", "highs"), ("greedy_rr", "gr_rr")];

/// Gaps (%), times (s) and the number proven optimal.
type Tally = (Vec<f64>, Vec<f64>, usize);

/// Per family (ordered by its rank), per solver or anchor: its tally.
type FamilyTallies = BTreeMap<(usize, String), BTreeMap<String, Tally>>;

/// lrg's bound against the LP optimum: (instance, bound, LP).
type Bound = (String, f64, f64);

/// Runs `reachplan bench cover DIR`.
pub fn bench(args: BenchArgs) -> anyhow::Result<()> {
    let variant = if args.unicost { "unicost" } else { "weighted" };
    let anchors = read_anchors(&args.dir.join("anchors.csv"), variant)?;
    let files = instance_files(&args.dir, args.only.as_deref())?;
    print_instance_header(variant, &args.solvers);
    let mut stats = FamilyTallies::new();
    let mut bounds: Vec<Bound> = Vec::new();
    for (name, path) in &files {
        bench_instance(&args, &anchors, name, path, &mut stats, &mut bounds)?;
    }
    print_families(&args.solvers, &stats);
    print_bounds(&bounds);
    Ok(())
}

/// The `scp*.txt` instances in `dir` (those whose name contains `only`), by family and number.
fn instance_files(dir: &Path, only: Option<&str>) -> anyhow::Result<Vec<(String, PathBuf)>> {
    let mut files: Vec<(String, PathBuf)> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "txt"))
        .filter_map(|p| Some((p.file_stem()?.to_str()?.to_string(), p.clone())))
        .filter(|(n, _)| n.starts_with("scp"))
        .filter(|(n, _)| only.is_none_or(|o| n.contains(o)))
        .collect();
    files.sort_by_key(|(n, _)| {
        let (f, k) = family(n);
        (family_rank(&f), k)
    });
    anyhow::ensure!(!files.is_empty(), "no scp*.txt files in {}", dir.display());
    Ok(files)
}

/// The title and the header of the per-instance table.
fn print_instance_header(variant: &str, solvers: &[SolverKind]) {
    outln!(
        "set cover, {variant}: cost, gap to best known (%) and wall time (s); anchors from anchors.csv (cost, CPU s)"
    );
    out!("{:<9} {:>10} {:>5}", "instance", "rows×cols", "best");
    for s in solvers {
        out!(" | {:>6} {:>6} {:>6}", s, "gap%", "s");
        if *s == SolverKind::Exact {
            out!(" {:>4}", "opt");
        }
    }
    for (_, short) in ANCHORS {
        out!(" | {:>6} {:>6}", short, "s");
    }
    outln!("");
}

/// One instance's row: every solver run on it, then the anchors; tallied into its family's
/// `stats`, lrg's bound into `bounds`.
fn bench_instance(
    args: &BenchArgs,
    anchors: &Anchors,
    name: &str,
    path: &Path,
    stats: &mut FamilyTallies,
    bounds: &mut Vec<Bound>,
) -> anyhow::Result<()> {
    let p = load(path, "scp", args.unicost)?;
    let best = anchors.best.get(name).copied();
    let (fam, _) = family(name);
    let is_nr = fam.starts_with("NR");
    out!(
        "{:<9} {:>10} {:>5}",
        name,
        format!("{}×{}", p.n_rows(), p.n_cols()),
        best.map_or("?".into(), |b| b.to_string())
    );
    let fam_stats = stats.entry((family_rank(&fam), fam.clone())).or_default();
    for s in &args.solvers {
        if *s == SolverKind::Exact && is_nr && !args.exact_all {
            out!(" | {:>6} {:>6} {:>6} {:>4}", "-", "-", "-", "-");
            continue;
        }
        let r = run_solver(args, *s, name, &p)?;
        let g = best.map_or(f64::NAN, |b| 100.0 * (r.cost - b) / b);
        out!(" | {:>6} {:>6.2} {:>6.2}", r.cost, g, r.time_s);
        if let (SolverKind::Lrg, Some(lp)) = (s, reachplan::cover::orlib::lp_optimum(name, args.unicost)) {
            bounds.push((name.to_string(), r.lower_bound, lp));
        }
        let e = fam_stats.entry(s.to_string()).or_default();
        e.0.push(g);
        e.1.push(r.time_s);
        if *s == SolverKind::Exact {
            let proven = r.status == Status::Optimal;
            out!(" {:>4}", if proven { "yes" } else { "no" });
            e.2 += proven as usize;
        }
    }
    for (a, short) in ANCHORS {
        match anchors.by.get(&(name.to_string(), a.to_string())) {
            Some(x) => {
                out!(" | {:>6} {:>6.2}", x.cost, x.cpu_s);
                let e = fam_stats.entry(short.to_string()).or_default();
                e.0.push(x.gap_pct);
                e.1.push(x.cpu_s);
            }
            None => out!(" | {:>6} {:>6}", "-", "-"),
        }
    }
    outln!("");
    Ok(())
}

/// Solver `s` on instance `name` under its bench time limit; a non-cover is a bug.
fn run_solver(args: &BenchArgs, s: SolverKind, name: &str, p: &CoverProblem) -> anyhow::Result<CoverResult> {
    let t = match s {
        SolverKind::Lrg => args.lrg_time_s,
        SolverKind::Exact => args.exact_time_s,
        SolverKind::Greedy | SolverKind::Lpr => 60.0,
    };
    let solver = s.solver(limits(s, Some(t), None, None, args.seed)?);
    let r: CoverResult = solver.solve(p);
    anyhow::ensure!(p.is_cover(&r.columns), "{name}: {s} returned a non-cover (a bug)");
    Ok(r)
}

/// The per-family table (mean gap and time per solver and anchor), then the row over all.
fn print_families(solvers: &[SolverKind], stats: &FamilyTallies) {
    outln!("");
    outln!("mean gap to best known (%) / mean time (s) per family; `exact` also: proven optimal / instances");
    out!("{:<7} {:>4}", "family", "n");
    let names: Vec<String> =
        solvers.iter().map(|s| s.to_string()).chain(ANCHORS.iter().map(|a| a.1.to_string())).collect();
    for s in &names {
        out!(" | {:>15}", s);
    }
    outln!("");
    let mut overall: BTreeMap<String, Tally> = BTreeMap::new();
    let mut total_n = 0;
    for ((_, fam), m) in stats {
        let n = m.values().map(|v| v.0.len()).max().unwrap_or(0);
        total_n += n;
        out!("{:<7} {:>4}", fam, n);
        for s in &names {
            match m.get(s) {
                Some((g, t, proven)) => {
                    let o = overall.entry(s.clone()).or_default();
                    o.0.extend(g);
                    o.1.extend(t);
                    o.2 += proven;
                    if s == "exact" {
                        out!(" | {:>6.3} {:>4.2} {:>2}/{}", mean(g), mean(t), proven, g.len());
                    } else {
                        out!(" | {:>7.3} {:>7.3}", mean(g), mean(t));
                    }
                }
                None => out!(" | {:>15}", "-"),
            }
        }
        outln!("");
    }
    out!("{:<7} {:>4}", "all", total_n);
    for s in &names {
        match overall.get(s) {
            Some((g, t, proven)) if s == "exact" => {
                out!(" | {:>6.3} {:>4.2} {:>2}/{}", mean(g), mean(t), proven, g.len())
            }
            Some((g, t, _)) => out!(" | {:>7.3} {:>7.3}", mean(g), mean(t)),
            None => out!(" | {:>15}", "-"),
        }
    }
    outln!("");
}

/// How far lrg's lower bounds fall below the LP optima (when any instance has one).
fn print_bounds(bounds: &[Bound]) {
    if bounds.is_empty() {
        return;
    }
    let short = |b: f64, lp: f64| (100.0 * (lp - b) / lp).max(0.0);
    let shortfalls: Vec<f64> = bounds.iter().map(|(_, b, lp)| short(*b, *lp)).collect();
    let far: Vec<String> = bounds
        .iter()
        .filter(|(_, b, lp)| short(*b, *lp) > 1.0)
        .map(|(n, b, lp)| format!("{n} ({b} / {lp:.2})"))
        .collect();
    outln!("");
    outln!(
        "lrg lower bound against the LP optimum (cover::orlib::LP_OPTIMA): within 1 % on {} of {}, mean shortfall {:.2} %{}",
        bounds.len() - far.len(),
        bounds.len(),
        mean(&shortfalls),
        if far.is_empty() { String::new() } else { format!("; more than 1 % below: {}", far.join(", ")) }
    );
}

fn mean(v: &[f64]) -> f64 {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
}
