//! The placement method: the stage that turns the bigraph into clusters (base poses), and
//! optionally also sequences them. The pipeline owns the trait and never names a concrete method
//! but its own default, [`CoverPlacement`]; the paper's baselines implement it in
//! [`crate::baselines`], and [`crate::compare`] chooses among them by name.

use crate::cluster::{self, ClusterParams, ClusterTimings, Clusters, PlacementInputs};
use crate::cover::Limits;
use crate::error::Result;
use crate::sequence::plan::Sequence;

use super::config::PlanConfig;
use super::file::MethodFigures;

/// What a placement method returns.
#[derive(Debug, Clone)]
pub struct Placement {
    /// The clusters, each a base pose with its targets, and the cover summary.
    pub clusters: Clusters,
    /// The sequence, if the method plans its own (otherwise the pipeline sequences the
    /// clusters).
    pub sequence: Option<Sequence>,
    /// The method's own figures for the plan's metrics (`None` for reachplan's own).
    pub figures: Option<MethodFigures>,
    /// Wall time of its steps, where it has cover / split / post-check steps.
    pub timing: ClusterTimings,
}

/// A way of choosing base poses for the targets.
///
/// # Contract
/// Every target of `inputs` that the method does not list in [`Clusters::unreachable`] is in
/// exactly one cluster, each cluster's base pose has a free footprint, and the result depends
/// only on the inputs and `config` (its seed), never on timing or threads.
pub trait PlacementMethod: Sync {
    /// The method's name in plan files and tables (`reachplan`, `baseline1`, …).
    fn name(&self) -> &'static str;

    /// The clusters (and optionally the sequence) for the targets of `inputs`.
    fn place(&self, inputs: &PlacementInputs, config: &PlanConfig) -> Result<Placement>;
}

/// reachplan's own placement: the set cover over the bigraph with azimuth windows
/// ([`cluster::assign`]), under `config.cluster`.
#[derive(Debug, Clone, Copy, Default)]
pub struct CoverPlacement;

impl PlacementMethod for CoverPlacement {
    fn name(&self) -> &'static str {
        "reachplan"
    }

    fn place(&self, inputs: &PlacementInputs, config: &PlanConfig) -> Result<Placement> {
        let c = &config.cluster;
        let params = ClusterParams {
            method: c.method,
            solver: c.solver,
            limits: Limits::default()
                .with_time_limit_s(c.cover_time_limit_s)?
                .with_work_limit(c.cover_work)?
                .with_seed(config.seed),
            refine: c.refine,
            maximise_margin: c.maximise_margin,
        };
        let (clusters, timing) = cluster::assign(inputs, &params)?;
        Ok(Placement { clusters, sequence: None, figures: None, timing })
    }
}
