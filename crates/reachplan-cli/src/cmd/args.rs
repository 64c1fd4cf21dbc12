//! Argument types shared by several commands: named choices, database parameters, number lists.

use anyhow::Context;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use reachplan::choice::Choice;
use reachplan::reach::ReachParams;

/// A value parser for one of the library's named choices: its names (and aliases) are the
/// possible values, with their descriptions in `--help`.
pub fn choice<T: Choice + Clone + Send + Sync>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(
        T::ALL
            .iter()
            .map(|v| PossibleValue::new(v.name()).aliases(v.aliases().iter().copied()).help(v.describe())),
    )
    .try_map(|s| T::from_name(&s))
}

/// Database parameters on the command line.
#[derive(Debug, Clone, clap::Args)]
pub struct DbArgs {
    /// Voxel edge, m.
    #[arg(long, default_value_t = 0.05)]
    pub voxel_m: f64,
    /// Polar band of the tool direction, degrees from +z: lo,hi.
    #[arg(long, default_value = "110,150")]
    pub polar_deg: String,
    /// Polar samples spanning the band.
    #[arg(long, default_value_t = 10)]
    pub samples: usize,
    /// Roll step about the tool axis, degrees.
    #[arg(long, default_value_t = 45.0)]
    pub roll_step_deg: f64,
    /// Joint 1 restriction for the database, ± degrees.
    #[arg(long = "j1-deg", default_value_t = 90.0)]
    pub j1_res_deg: f64,
}

impl DbArgs {
    /// The library's parameters.
    pub fn params(&self) -> anyhow::Result<ReachParams> {
        let p = ReachParams {
            voxel_m: self.voxel_m,
            polar_deg: parse_list::<2>(&self.polar_deg, "--polar-deg")?,
            samples: self.samples,
            roll_step_deg: self.roll_step_deg,
            j1_res_deg: self.j1_res_deg,
        };
        p.validate()?;
        Ok(p)
    }
}

/// Parses `N` comma-separated finite numbers.
pub fn parse_list<const N: usize>(s: &str, what: &str) -> anyhow::Result<[f64; N]> {
    let v = parse_values(s, what)?;
    anyhow::ensure!(v.len() == N, "{what}: expected {N} comma-separated numbers, got {}", v.len());
    Ok(std::array::from_fn(|i| v[i]))
}

/// Comma-separated finite numbers, as many as given.
pub fn parse_values(s: &str, what: &str) -> anyhow::Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().with_context(|| format!("{what}: `{t}` is not a number")))
        .collect::<anyhow::Result<_>>()?;
    anyhow::ensure!(v.iter().all(|x| x.is_finite()), "{what}: values must be finite");
    Ok(v)
}
