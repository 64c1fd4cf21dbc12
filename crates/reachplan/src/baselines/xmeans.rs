//! k-means and X-means in joint space, as Cluster-RTSP uses them.
//!
//! - **k-means**: k-means++ seeding from a seeded ChaCha stream, then Lloyd iterations until no
//!   label changes (at most 100); an emptied cluster is re-seeded at the point farthest from its
//!   centre. Deterministic for a seed, whatever the thread count.
//! - **X-means** (Pelleg and Moore, in the form of Cluster-RTSP's `XMeans.py`): k-means with
//!   `k_min`, then rounds in which every cluster of more than one point is split in two (children
//!   seeded a third of the way towards and away from its farthest point, one assignment, means)
//!   and the split is kept when the children's BIC exceeds the parent's, until `k_max` clusters or
//!   a round without a split; a final k-means with the resulting `k` (on the weighted points when
//!   weights are given) gives the labels.
//! - **BIC**: the reference code's, including its spread term: the *sum of weighted distances*
//!   (not squared) of the points to their centres.
//! - **Complexity**: O(n·k·iterations) per k-means, assignments in parallel.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// A point in joint space.
pub type Point = [f64; 6];

/// A clustering: one label per point, the centres and the sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct Clustering {
    /// Cluster of each point.
    pub labels: Vec<usize>,
    /// Centre of each cluster (mean of its points, unweighted coordinates).
    pub centres: Vec<Point>,
    /// Points per cluster.
    pub counts: Vec<usize>,
}

impl Clustering {
    /// Number of clusters.
    pub fn k(&self) -> usize {
        self.centres.len()
    }
}

fn d2(a: &Point, b: &Point) -> f64 {
    (0..6).map(|j| (a[j] - b[j]).powi(2)).sum()
}

fn mean(points: &[Point], members: &[usize]) -> Point {
    let mut m = [0.0; 6];
    for &i in members {
        for j in 0..6 {
            m[j] += points[i][j];
        }
    }
    m.map(|x| x / members.len().max(1) as f64)
}

fn nearest(p: &Point, centres: &[Point]) -> usize {
    let mut best = (f64::INFINITY, 0);
    for (k, c) in centres.iter().enumerate() {
        let d = d2(p, c);
        if d < best.0 {
            best = (d, k);
        }
    }
    best.1
}

/// k-means with `k` clusters (clamped to the number of points); `points` must not be empty.
pub fn kmeans(points: &[Point], k: usize, seed: u64) -> Clustering {
    let n = points.len();
    let k = k.clamp(1, n.max(1));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // k-means++ seeding.
    let mut centres = vec![points[rng.random_range(0..n)]];
    let mut best_d: Vec<f64> = points.iter().map(|p| d2(p, &centres[0])).collect();
    while centres.len() < k {
        let total: f64 = best_d.iter().sum();
        let next = if total > 0.0 {
            let mut u = rng.random::<f64>() * total;
            let mut pick = n - 1;
            for (i, d) in best_d.iter().enumerate() {
                if u < *d {
                    pick = i;
                    break;
                }
                u -= d;
            }
            pick
        } else {
            rng.random_range(0..n)
        };
        centres.push(points[next]);
        for (i, p) in points.iter().enumerate() {
            best_d[i] = best_d[i].min(d2(p, &points[next]));
        }
    }
    let mut labels = vec![usize::MAX; n];
    for _ in 0..100 {
        let new: Vec<usize> = points.par_iter().map(|p| nearest(p, &centres)).collect();
        if new == labels {
            break;
        }
        labels = new;
        let mut members = vec![Vec::new(); k];
        for (i, &l) in labels.iter().enumerate() {
            members[l].push(i);
        }
        for c in 0..k {
            if members[c].is_empty() {
                // Re-seed at the point farthest from its own centre.
                let far = (0..n)
                    .max_by(|&a, &b| {
                        d2(&points[a], &centres[labels[a]]).total_cmp(&d2(&points[b], &centres[labels[b]]))
                    })
                    .unwrap_or(0);
                centres[c] = points[far];
            } else {
                centres[c] = mean(points, &members[c]);
            }
        }
    }
    let mut counts = vec![0; k];
    for &l in &labels {
        counts[l] += 1;
    }
    Clustering { labels, centres, counts }
}

/// The reference code's BIC of a set of clusters.
fn bic(points: &[Point], clusters: &[&[usize]], centres: &[Point], weights: Option<&Point>) -> f64 {
    let w = weights.copied().unwrap_or([1.0; 6]);
    let k = clusters.len() as f64;
    let m = 6.0;
    let r: f64 = clusters.iter().map(|c| c.len() as f64).sum();
    let spread: f64 = clusters
        .iter()
        .zip(centres)
        .map(|(c, centre)| {
            c.iter()
                .map(|&i| (0..6).map(|j| (w[j] * (points[i][j] - centre[j])).powi(2)).sum::<f64>().sqrt())
                .sum::<f64>()
        })
        .sum();
    let sigma = if spread > 0.0 { m * 0.5 * spread.ln() } else { f64::INFINITY };
    let p = (k - 1.0) + m * k + 1.0;
    let log_likelihood: f64 = clusters
        .iter()
        .map(|c| {
            let rn = c.len() as f64;
            rn * rn.ln() - rn * r.ln() - rn * 0.5 * std::f64::consts::TAU.ln() - rn * sigma - (rn - k) * 0.5
        })
        .sum();
    log_likelihood - p * 0.5 * r.ln()
}

/// Splits one cluster in two along its farthest point; `None` when a child would be empty.
fn split(points: &[Point], members: &[usize], centre: &Point) -> Option<([Vec<usize>; 2], [Point; 2])> {
    let (far, dist) = members
        .iter()
        .map(|&i| (i, d2(&points[i], centre).sqrt()))
        .fold((usize::MAX, -1.0), |b, x| if x.1 > b.1 { x } else { b });
    if far == usize::MAX || dist <= 0.0 {
        return None;
    }
    let v: Point = std::array::from_fn(|j| (points[far][j] - centre[j]) / dist);
    let seeds: [Point; 2] = [
        std::array::from_fn(|j| centre[j] + v[j] * dist / 3.0),
        std::array::from_fn(|j| centre[j] - v[j] * dist / 3.0),
    ];
    let mut children = [Vec::new(), Vec::new()];
    for &i in members {
        children[nearest(&points[i], &seeds)].push(i);
    }
    if children.iter().any(Vec::is_empty) {
        return None;
    }
    let centres = [mean(points, &children[0]), mean(points, &children[1])];
    Some((children, centres))
}

/// X-means between `k_min` and `k_max` clusters; `weights` scale the coordinates of the BIC and
/// of the final k-means. `points` must not be empty.
pub fn xmeans(
    points: &[Point],
    k_min: usize,
    k_max: usize,
    weights: Option<&Point>,
    seed: u64,
) -> Clustering {
    let n = points.len();
    let k_max = k_max.clamp(1, n);
    let k_min = k_min.clamp(1, k_max);
    let start = kmeans(points, k_min, seed);
    let mut clusters: Vec<Vec<usize>> = vec![Vec::new(); start.k()];
    for (i, &l) in start.labels.iter().enumerate() {
        clusters[l].push(i);
    }
    let mut centres = start.centres;
    let mut free = k_max.saturating_sub(clusters.len());
    let mut changed = true;
    while clusters.len() < k_max && changed {
        changed = false;
        let mut next_clusters = Vec::with_capacity(clusters.len() * 2);
        let mut next_centres = Vec::with_capacity(clusters.len() * 2);
        for (members, centre) in clusters.into_iter().zip(centres) {
            let children =
                (members.len() > 1 && free > 0).then(|| split(points, &members, &centre)).flatten();
            match children {
                Some((kids, kid_centres))
                    if bic(points, &[&kids[0], &kids[1]], &kid_centres, weights)
                        > bic(points, &[&members], &[centre], weights) =>
                {
                    let [a, b] = kids;
                    next_clusters.push(a);
                    next_clusters.push(b);
                    next_centres.extend(kid_centres);
                    free -= 1;
                    changed = true;
                }
                _ => {
                    next_clusters.push(members);
                    next_centres.push(centre);
                }
            }
        }
        clusters = next_clusters;
        centres = next_centres;
    }
    let k = clusters.len();
    match weights {
        None => kmeans(points, k, seed),
        Some(w) => {
            let scaled: Vec<Point> = points.iter().map(|p| std::array::from_fn(|j| w[j] * p[j])).collect();
            let mut c = kmeans(&scaled, k, seed);
            let mut members = vec![Vec::new(); c.k()];
            for (i, &l) in c.labels.iter().enumerate() {
                members[l].push(i);
            }
            c.centres = members.iter().map(|m| mean(points, m)).collect();
            c
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blobs(centres: &[Point], per: usize, seed: u64) -> Vec<Point> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        for c in centres {
            for _ in 0..per {
                out.push(std::array::from_fn(|j| c[j] + rng.random_range(-0.05..0.05)));
            }
        }
        out
    }

    #[test]
    fn kmeans_separates_well_separated_blobs() {
        let c = [[0.0; 6], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 2.0, 0.0, 1.0, 0.0, 0.0]];
        let pts = blobs(&c, 40, 3);
        let r = kmeans(&pts, 3, 0);
        for b in 0..3 {
            let l = r.labels[b * 40];
            assert!(r.labels[b * 40..(b + 1) * 40].iter().all(|&x| x == l), "blob {b} split");
        }
        assert_eq!(r.counts, vec![40, 40, 40]);
        assert_eq!(kmeans(&pts, 3, 0), r, "deterministic");
    }

    #[test]
    fn xmeans_finds_the_number_of_blobs() {
        let c: Vec<Point> = (0..5).map(|b| std::array::from_fn(|j| if j == b { 3.0 } else { 0.0 })).collect();
        let pts = blobs(&c, 60, 9);
        let r = xmeans(&pts, 2, 20, None, 0);
        assert_eq!(r.k(), 5, "X-means should stop at the 5 blobs: {:?}", r.counts);
        assert!(r.counts.iter().all(|&n| n == 60));
    }

    #[test]
    fn xmeans_respects_k_bounds() {
        let pts = blobs(&[[0.0; 6]], 50, 1);
        assert!(xmeans(&pts, 3, 4, None, 0).k() >= 3);
        assert!(xmeans(&pts, 1, 2, None, 0).k() <= 2);
        assert_eq!(xmeans(&pts[..2], 8, 100, None, 0).k(), 2);
    }
}
