//! The min–max multiple travelling salesman problem: `m` salesmen, each from its own depot,
//! share the customers so that the longest route (the makespan) is as short as it can be.
//!
//! - **Input**: a [`MinMaxProblem`]: a symmetric [`Metric`] over nodes `0..n`, each salesman's
//!   depot (a node; several may share one), whether the routes return to their depots, and a
//!   service time per node (the work done there, added to the route that visits it). Every node
//!   that is no depot is a customer, visited by exactly one salesman.
//! - **Output**: a [`MinMaxResult`] from any [`MinMaxSolver`]: each salesman's customers in
//!   visiting order, each route's cost (travel and service), the makespan, the total, a lower
//!   bound on the makespan ([`MinMaxProblem::lower_bound`]), the iterations, the wall time and
//!   why the solver stopped.
//! - **Solvers**:
//!   - [`MinMaxLns`]: large-neighbourhood search (removal of up to half the customers, never
//!     fewer than eight: at random, near one another, from the longest route, or a stretch of
//!     a route; reinsertion where the makespan grows least, then the travel; each changed
//!     route improved by the TSP engine's 2-opt and Or-opt; simulated annealing on the makespan
//!     plus a little of the total), several seeds in parallel.
//!   - [`MinMaxExact`]: exact dynamic programme over subsets (each salesman's best route over
//!     every subset, then the best split), for at most [`MinMaxExact::MAX_CUSTOMERS`] customers.
//! - **Guarantees**: every customer is on exactly one route, each route starts at its salesman's
//!   depot; the costs are recomputed from the metric. The same problem, parameters and seed give
//!   the same routes as long as no time limit stops the solver.
//! - **Failure**: no salesman, a depot that is no node, service times of the wrong length or not
//!   finite and non-negative: [`Error::InvalidParameter`].

mod exact;
mod lns;

use serde::{Deserialize, Serialize};

pub use exact::MinMaxExact;
pub use lns::MinMaxLns;

use super::tsp::{Metric, Termination};
use crate::error::{Error, Result};

/// A min–max mTSP instance (see the module doc).
#[derive(Debug, Clone)]
pub struct MinMaxProblem<M> {
    metric: M,
    depots: Vec<usize>,
    closed: bool,
    service: Vec<f64>,
    customers: Vec<usize>,
}

impl<M: Metric> MinMaxProblem<M> {
    /// Salesman `k` starting at node `depots[k]`; `closed`: each route returns to its depot;
    /// `service[v]`: the time spent at node `v` (empty: none anywhere).
    pub fn new(metric: M, depots: Vec<usize>, closed: bool, service: Vec<f64>) -> Result<Self> {
        let n = metric.len();
        if depots.is_empty() {
            return Err(Error::param("salesmen", "there must be at least one"));
        }
        if let Some(d) = depots.iter().find(|&&d| d >= n) {
            return Err(Error::param("depots", format!("node {d}, but there are {n} nodes")));
        }
        let service = if service.is_empty() { vec![0.0; n] } else { service };
        if service.len() != n {
            return Err(Error::param("service", format!("{} times for {n} nodes", service.len())));
        }
        if let Some((v, s)) = service.iter().enumerate().find(|(_, s)| !(s.is_finite() && **s >= 0.0)) {
            return Err(Error::param("service", format!("node {v}: {s} (must be finite, ≥ 0)")));
        }
        let mut is_depot = vec![false; n];
        for &d in &depots {
            is_depot[d] = true;
        }
        let customers = (0..n).filter(|&v| !is_depot[v]).collect();
        Ok(Self { metric, depots, closed, service, customers })
    }

    /// The metric.
    pub fn metric(&self) -> &M {
        &self.metric
    }

    /// Each salesman's depot.
    pub fn depots(&self) -> &[usize] {
        &self.depots
    }

    /// The number of salesmen.
    pub fn salesmen(&self) -> usize {
        self.depots.len()
    }

    /// Whether the routes return to their depots.
    pub fn closed(&self) -> bool {
        self.closed
    }

    /// The customers (every node that is no depot), ascending.
    pub fn customers(&self) -> &[usize] {
        &self.customers
    }

    /// The service time at node `v`.
    pub fn service(&self, v: usize) -> f64 {
        self.service[v]
    }

    /// The cost of salesman `k` visiting `route` in order: its travel from the depot (and back,
    /// when closed) and the service of its customers.
    pub fn route_cost(&self, k: usize, route: &[usize]) -> f64 {
        let d = self.depots[k];
        let mut prev = d;
        let mut c = 0.0;
        for &v in route {
            c += self.metric.dist(prev, v) + self.service[v];
            prev = v;
        }
        if self.closed && !route.is_empty() {
            c += self.metric.dist(prev, d);
        }
        c
    }

    /// Checks that `routes` has one route per salesman and visits every customer exactly once
    /// (and no depot).
    pub fn check_routes(&self, routes: &[Vec<usize>]) -> Result<()> {
        if routes.len() != self.salesmen() {
            return Err(Error::param(
                "routes",
                format!("{} routes for {} salesmen", routes.len(), self.salesmen()),
            ));
        }
        let n = self.metric.len();
        let mut seen = vec![0u32; n];
        for &v in routes.iter().flatten() {
            if v >= n {
                return Err(Error::param("routes", format!("node {v}, but there are {n} nodes")));
            }
            seen[v] += 1;
        }
        for &d in &self.depots {
            if seen[d] > 0 {
                return Err(Error::param("routes", format!("depot {d} is visited as a customer")));
            }
        }
        if let Some(&v) = self.customers.iter().find(|&&v| seen[v] != 1) {
            return Err(Error::param("routes", format!("customer {v} is visited {} times", seen[v])));
        }
        Ok(())
    }

    /// A lower bound on the makespan of any solution, the larger of two:
    /// - the customer farthest from every depot: some salesman must go there (and back, when
    ///   closed) and serve it (this term holds for metrics with the triangle inequality, as
    ///   every [`Metric`] of this crate's plans has);
    /// - the routes' total over `m`: together they connect every customer to a depot, so their
    ///   travel is at least a minimum spanning tree of the nodes with the depots merged into one,
    ///   and their service is all the service.
    pub fn lower_bound(&self) -> f64 {
        let back = if self.closed { 2.0 } else { 1.0 };
        let farthest = self
            .customers
            .iter()
            .map(|&v| back * self.nearest_depot(v) + self.service[v])
            .fold(0.0, f64::max);
        let service: f64 = self.customers.iter().map(|&v| self.service[v]).sum();
        farthest.max((self.merged_spanning_tree() + service) / self.salesmen() as f64)
    }

    /// The distance from node `v` to its nearest depot.
    fn nearest_depot(&self, v: usize) -> f64 {
        self.depots.iter().map(|&d| self.metric.dist(d, v)).fold(f64::INFINITY, f64::min)
    }

    /// The weight of a minimum spanning tree of the customers and one node standing for all the
    /// depots (Prim, `O(n²)`).
    fn merged_spanning_tree(&self) -> f64 {
        let m = &self.metric;
        let c = &self.customers;
        // Distance of each customer to the tree, which starts as the merged depot.
        let mut near: Vec<f64> = c.iter().map(|&v| self.nearest_depot(v)).collect();
        let mut done = vec![false; c.len()];
        let mut total = 0.0;
        for _ in 0..c.len() {
            let Some(i) = (0..c.len()).filter(|&i| !done[i]).min_by(|&a, &b| near[a].total_cmp(&near[b]))
            else {
                break;
            };
            done[i] = true;
            total += near[i];
            for j in 0..c.len() {
                if !done[j] {
                    near[j] = near[j].min(m.dist(c[i], c[j]));
                }
            }
        }
        total
    }

    /// The result for `routes` (its costs recomputed).
    fn result(
        &self,
        routes: Vec<Vec<usize>>,
        iterations: u64,
        t0: std::time::Instant,
        termination: Termination,
    ) -> MinMaxResult {
        let costs: Vec<f64> = routes.iter().enumerate().map(|(k, r)| self.route_cost(k, r)).collect();
        MinMaxResult {
            makespan: costs.iter().copied().fold(0.0, f64::max),
            total: costs.iter().sum(),
            lower_bound: self.lower_bound(),
            routes,
            costs,
            iterations,
            time_s: t0.elapsed().as_secs_f64(),
            termination,
        }
    }
}

/// A solver's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MinMaxResult {
    /// Each salesman's customers in visiting order (the depot not listed).
    pub routes: Vec<Vec<usize>>,
    /// Each route's cost: travel (from the depot, and back when closed) and service.
    pub costs: Vec<f64>,
    /// The largest route cost.
    pub makespan: f64,
    /// The sum of the route costs.
    pub total: f64,
    /// [`MinMaxProblem::lower_bound`].
    pub lower_bound: f64,
    /// Iterations of the search (0 for the exact solver).
    pub iterations: u64,
    /// Wall time, s.
    pub time_s: f64,
    /// Why the solver stopped.
    pub termination: Termination,
}

/// A min–max mTSP solver. Every implementation returns valid routes for every valid problem.
pub trait MinMaxSolver {
    /// The solver's short name.
    fn name(&self) -> &'static str;

    /// Solves `problem`.
    fn solve<M: Metric + Sync>(&self, problem: &MinMaxProblem<M>) -> Result<MinMaxResult>;
}
