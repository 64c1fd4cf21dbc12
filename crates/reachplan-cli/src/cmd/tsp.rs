//! `reachplan tsp` and `reachplan bench tsp`.

use std::path::PathBuf;

use anyhow::Context;
use reachplan::sequence::tsp::{IteratedLocalSearch, LocalSearch, TourProblem, TourResult, TourSolver};
use reachplan::sequence::tsplib;

use crate::outln;

/// Arguments of `reachplan tsp`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A TSPLIB `.tsp` file (EUC_2D, CEIL_2D or ATT).
    file: PathBuf,
    /// Wall-clock limit, seconds (a safety net: only the iteration budget is reproducible).
    #[arg(long, default_value_t = 10.0)]
    time_limit_s: f64,
    /// Kicks of the iterated local search (default: grows with n).
    #[arg(long)]
    iterations: Option<u64>,
    /// Seed of the kicks.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON: `{"length", "tour" (1-based), "time_s", …}`.
    #[arg(long)]
    json: bool,
}

fn ils(time_limit_s: f64, iterations: Option<u64>, seed: u64) -> anyhow::Result<IteratedLocalSearch> {
    let mut s = IteratedLocalSearch::default().with_time_limit_s(time_limit_s)?.with_seed(seed);
    if let Some(n) = iterations {
        s = s.with_iterations(n);
    }
    Ok(s)
}

/// Runs `reachplan tsp`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let solver = ils(args.time_limit_s, args.iterations, args.seed)?;
    let inst = tsplib::read(&args.file)?;
    let n = inst.coords.len();
    let problem = TourProblem::closed(&inst);
    let r = solver.solve(&problem)?;
    let one_based: Vec<usize> = r.tour.iter().map(|v| v + 1).collect();
    let optimum = tsplib::known_optimum(&inst.name);
    if args.json {
        let v = serde_json::json!({
            "file": args.file.display().to_string(),
            "name": inst.name,
            "n": n,
            "edge_weight_type": inst.edge_weight_type.keyword(),
            "length": r.length,
            "known_optimum": optimum,
            "iterations": r.iterations,
            "termination": r.termination.name(),
            "time_s": r.time_s,
            "tour": one_based,
        });
        outln!("{}", serde_json::to_string(&v)?);
        return Ok(());
    }
    outln!("{}: {} nodes, {}", args.file.display(), n, inst.edge_weight_type.keyword());
    outln!("solver       {}", solver.name());
    outln!("length       {}", r.length);
    if let Some(o) = optimum {
        outln!("optimum      {o} (gap {:.3} %)", 100.0 * (r.length - o) / o);
    }
    super::print_search_end(r.iterations, Some(r.termination.name()), r.time_s, "tour", &one_based);
    Ok(())
}

/// Arguments of `reachplan bench tsp`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// The folder with the TSPLIB `.tsp` files.
    dir: PathBuf,
    /// Time limit of the iterated local search per instance, s.
    #[arg(long, default_value_t = 0.2)]
    time_limit_s: f64,
    /// Kicks of the iterated local search (default: grows with n).
    #[arg(long)]
    iterations: Option<u64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Only instances whose name contains this.
    #[arg(long)]
    only: Option<String>,
    /// Skip instances with more nodes than this.
    #[arg(long)]
    max_n: Option<usize>,
    /// Neighbour-list size of the local searches.
    #[arg(long, default_value_t = reachplan::sequence::tsp::DEFAULT_NEIGHBOURS)]
    neighbours: usize,
    /// Largest block of an ILS kick, nodes.
    #[arg(long)]
    max_segment: Option<usize>,
    /// Instances up to this many nodes enter the means (the larger ones are listed below them).
    #[arg(long, default_value_t = 1002)]
    mean_max_n: usize,
}

/// The measured anchors (this machine, instances of 100–1002 nodes), printed beside the means.
const ANCHORS: &str = "anchors (100–1002 nodes): 2-opt from NN 6.4 %, 2-opt + Or-opt 4.2 %, \
                       LKH (1 run) 0.02 % in 1–4 s at ~1000 nodes, fast-tsp (2 s budget) 0 %";

fn gap(r: &TourResult, opt: Option<f64>) -> f64 {
    opt.map_or(f64::NAN, |o| 100.0 * (r.length - o) / o)
}

fn mean(v: &[f64]) -> f64 {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
}

/// Runs `reachplan bench tsp DIR`.
pub fn bench(args: BenchArgs) -> anyhow::Result<()> {
    let mut solver = ils(args.time_limit_s, args.iterations, args.seed)?.with_neighbours(args.neighbours)?;
    if let Some(l) = args.max_segment {
        solver = solver.with_max_segment(l)?;
    }
    let two_opt = LocalSearch::two_opt().with_neighbours(args.neighbours)?;
    let or_opt = LocalSearch::or_opt().with_neighbours(args.neighbours)?;
    let mut insts = Vec::new();
    for e in std::fs::read_dir(&args.dir).with_context(|| format!("reading {}", args.dir.display()))? {
        let p = e?.path();
        if p.extension().is_none_or(|x| x != "tsp") {
            continue;
        }
        let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        if args.only.as_ref().is_some_and(|o| !stem.contains(o.as_str())) {
            continue;
        }
        let inst = tsplib::read(&p)?;
        if args.max_n.is_some_and(|m| inst.coords.len() > m) {
            continue;
        }
        insts.push((stem, inst));
    }
    anyhow::ensure!(!insts.is_empty(), "no .tsp files in {}", args.dir.display());
    insts.sort_by(|a, b| a.1.coords.len().cmp(&b.1.coords.len()).then(a.0.cmp(&b.0)));

    outln!(
        "TSP (closed tours): gap to the optimum (%), ILS wall time (s), budget {} kicks (default: {}) and {} s",
        args.iterations.map_or("default".to_string(), |n| n.to_string()),
        "100 n, ≥ 100 000",
        args.time_limit_s
    );
    outln!(
        "{:<10} {:>6} {:>8} | {:>8} {:>7} | {:>8} {:>7} | {:>8} {:>7} {:>7} {:>8} {:>15}",
        "instance",
        "n",
        "optimum",
        "2opt",
        "gap%",
        "oropt",
        "gap%",
        "ils",
        "gap%",
        "s",
        "kicks",
        "stop"
    );
    let (mut g2, mut go, mut gi, mut ti) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut header_done = false;
    for (stem, inst) in &insts {
        let n = inst.coords.len();
        if n > args.mean_max_n && !header_done {
            print_means(&g2, &go, &gi, &ti, args.mean_max_n);
            outln!("");
            outln!("larger instances (not in the means):");
            header_done = true;
        }
        let opt = tsplib::known_optimum(stem).or_else(|| tsplib::known_optimum(&inst.name));
        let problem = TourProblem::closed(inst);
        let r2 = two_opt.solve(&problem)?;
        let ro = or_opt.solve(&problem)?;
        let ri = solver.solve(&problem)?;
        for r in [&r2, &ro, &ri] {
            problem.check_tour(&r.tour).context("a solver returned an invalid tour (a bug)")?;
        }
        outln!(
            "{:<10} {:>6} {:>8} | {:>8} {:>7.2} | {:>8} {:>7.2} | {:>8} {:>7.2} {:>7.3} {:>8} {:>15}",
            stem,
            n,
            opt.map_or("?".to_string(), |o| o.to_string()),
            r2.length,
            gap(&r2, opt),
            ro.length,
            gap(&ro, opt),
            ri.length,
            gap(&ri, opt),
            ri.time_s,
            ri.iterations,
            ri.termination.name()
        );
        if n <= args.mean_max_n {
            g2.push(gap(&r2, opt));
            go.push(gap(&ro, opt));
            gi.push(gap(&ri, opt));
            ti.push(ri.time_s);
        }
    }
    if !header_done {
        print_means(&g2, &go, &gi, &ti, args.mean_max_n);
    }
    Ok(())
}

fn print_means(g2: &[f64], go: &[f64], gi: &[f64], ti: &[f64], max_n: usize) {
    outln!(
        "{:<10} {:>6} {:>8} | {:>8} {:>7.2} | {:>8} {:>7.2} | {:>8} {:>7.2} {:>7.3}",
        format!("mean ({})", g2.len()),
        format!("≤{max_n}"),
        "",
        "",
        mean(g2),
        "",
        mean(go),
        "",
        mean(gi),
        mean(ti)
    );
    outln!("{ANCHORS}");
}
