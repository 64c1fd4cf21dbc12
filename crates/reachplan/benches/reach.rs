//! ② Reachability database build per voxel size (the paper's Table I; `reachplan bench reach`
//! prints the same figures beside the paper's).

use reachplan::reach::{ReachDatabase, ReachParams, RegionParams, region};
use reachplan::robot::presets;

fn main() {
    divan::main();
}

#[divan::bench(args = [0.10, 0.07, 0.05], sample_count = 5)]
fn build(bencher: divan::Bencher, voxel_m: f64) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let params = ReachParams { voxel_m, ..ReachParams::default() };
    bencher.bench(|| ReachDatabase::build(&robot, &params, &|_, _| {}).unwrap().valid_count());
}

#[divan::bench(sample_count = 20)]
fn fit_region(bencher: divan::Bencher) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let db = ReachDatabase::build(&robot, &ReachParams::default(), &|_, _| {}).unwrap();
    bencher.bench(|| region::fit(&db, &RegionParams::default()).unwrap().r_max);
}

#[divan::bench(sample_count = 20)]
fn load(bencher: divan::Bencher) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let bytes = ReachDatabase::build(&robot, &ReachParams::default(), &|_, _| {}).unwrap().to_bytes();
    bencher.bench(|| ReachDatabase::from_bytes(&bytes, "db").unwrap().grid.len());
}
