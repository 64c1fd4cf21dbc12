//! The local-search engine behind the 2-opt, Or-opt and iterated-local-search front ends.
//!
//! - **Input**: an [`Aug`], its [`Neighbours`] and a starting cycle over all `big_n` nodes.
//! - **Output**: an [`Engine`]: the cycle as an [`ArrayTour`] (an array plus a position index),
//!   its tracked length, and a queue of active nodes (don't-look bits). [`Engine::run`] applies
//!   the best improving 2-opt move (and, with `or_opt`, Or-opt move: a segment of 1–3 nodes
//!   moved elsewhere in either orientation) found from each queued node until the queue is empty
//!   or the deadline passes; [`Engine::kick`] makes a double bridge on three short consecutive
//!   blocks after a random position, and [`Engine::undo`] reverts the journaled reversals.
//! - **Complexity**: a move `O(k)` to find (only the `k` neighbours of a node are scanned, and
//!   the scan stops once no gain is possible) and `O(n)` at worst to apply (a move reverses the
//!   shorter side of the cycle); a kick `O(max_segment)`.
//! - **Failure**: none; the tracked length drifts from the exact one only by rounding.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

use super::Metric;
use super::augment::Aug;
use super::neighbours::Neighbours;
use crate::deadline::Deadline;

/// A cyclic tour as an array plus positions; every change is a reversal, optionally journaled
/// so that it can be undone.
pub(super) struct ArrayTour {
    pub(super) t: Vec<u32>,
    pos: Vec<u32>,
    pub(super) journal: Vec<(u32, u32)>,
    pub(super) record: bool,
}

impl ArrayTour {
    fn new(t: Vec<u32>) -> Self {
        let mut pos = vec![0u32; t.len()];
        for (k, &v) in t.iter().enumerate() {
            pos[v as usize] = k as u32;
        }
        Self { t, pos, journal: Vec::new(), record: false }
    }

    #[inline(always)]
    fn n(&self) -> usize {
        self.t.len()
    }

    #[inline(always)]
    fn succ(&self, v: u32) -> u32 {
        let p = self.pos[v as usize] as usize + 1;
        self.t[if p == self.t.len() { 0 } else { p }]
    }

    #[inline(always)]
    fn pred(&self, v: u32) -> u32 {
        let p = self.pos[v as usize] as usize;
        self.t[if p == 0 { self.t.len() - 1 } else { p - 1 }]
    }

    #[inline(always)]
    fn next(&self, v: u32, forward: bool) -> u32 {
        if forward { self.succ(v) } else { self.pred(v) }
    }

    /// Reverses the `len` entries from position `start`, cyclically.
    fn reverse_positions(&mut self, start: usize, len: usize) {
        if len < 2 {
            return;
        }
        if self.record {
            self.journal.push((start as u32, len as u32));
        }
        let n = self.t.len();
        let mut i = start % n;
        let mut j = (start + len - 1) % n;
        for _ in 0..len / 2 {
            self.t.swap(i, j);
            self.pos[self.t[i] as usize] = i as u32;
            self.pos[self.t[j] as usize] = j as u32;
            i = if i + 1 == n { 0 } else { i + 1 };
            j = if j == 0 { n - 1 } else { j - 1 };
        }
    }

    /// Reverses the path `from → … → to` (forward), or its complement if that is shorter (the
    /// same cycle).
    fn reverse_path(&mut self, from: u32, to: u32) {
        let n = self.t.len();
        let (i, j) = (self.pos[from as usize] as usize, self.pos[to as usize] as usize);
        let len = (j + n - i) % n + 1;
        if 2 * len > n {
            self.reverse_positions(j + 1, n - len);
        } else {
            self.reverse_positions(i, len);
        }
    }

    /// The 2-opt move removing edges `(x, y)` and `(z, w)` and adding `(x, z)` and `(y, w)`,
    /// where `y` follows `x` in the same direction as `w` follows `z`.
    fn move2(&mut self, x: u32, y: u32, z: u32, w: u32) {
        if self.succ(x) == y {
            debug_assert!(self.succ(z) == w || y == z);
            self.reverse_path(y, z);
        } else {
            debug_assert!(self.succ(y) == x && (self.succ(w) == z || x == w));
            self.reverse_path(x, w);
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Move {
    /// Remove `(x, y)`, `(z, w)`; add `(x, z)`, `(y, w)`.
    Two { x: u32, y: u32, z: u32, w: u32 },
    /// Move the segment `a … b` (between `p` and `q`) between `c` and `d`, `c` next to `a`.
    Or { p: u32, a: u32, b: u32, q: u32, c: u32, d: u32 },
}

/// Local search state: the tour, its tracked length and the queue of active nodes.
pub(super) struct Engine<'a, M> {
    aug: &'a Aug<'a, M>,
    nb: &'a Neighbours,
    pub(super) tour: ArrayTour,
    queue: VecDeque<u32>,
    queued: Vec<bool>,
    pub(super) or_opt: bool,
    pub(super) len: f64,
    pub(super) tol: f64,
}

impl<'a, M: Metric> Engine<'a, M> {
    pub(super) fn new(aug: &'a Aug<'a, M>, nb: &'a Neighbours, cycle: Vec<u32>) -> Self {
        let big = cycle.len();
        let len: f64 = (0..big).map(|k| aug.d(cycle[k], cycle[(k + 1) % big])).sum();
        let tol = 1e-10 * (len / big as f64).max(f64::MIN_POSITIVE);
        let mut e = Self {
            aug,
            nb,
            tour: ArrayTour::new(cycle),
            queue: VecDeque::with_capacity(big),
            queued: vec![false; big],
            or_opt: false,
            len,
            tol,
        };
        e.push_all();
        e
    }

    fn push(&mut self, v: u32) {
        if !std::mem::replace(&mut self.queued[v as usize], true) {
            self.queue.push_back(v);
        }
    }

    pub(super) fn push_all(&mut self) {
        for k in 0..self.tour.n() {
            self.push(self.tour.t[k]);
        }
    }

    /// Runs the queue dry (or until the deadline); returns (moves, deadline passed).
    pub(super) fn run(&mut self, deadline: &Deadline) -> (u64, bool) {
        if self.tour.n() < 5 {
            self.queue.clear();
            self.queued.fill(false);
            return (0, false);
        }
        let mut moves = 0;
        let mut count = 0u32;
        while let Some(a) = self.queue.pop_front() {
            self.queued[a as usize] = false;
            count = count.wrapping_add(1);
            if count.is_multiple_of(256) && deadline.passed() {
                self.push(a);
                return (moves, true);
            }
            if let Some((m, delta)) = self.best_move(a) {
                self.apply(m);
                self.len += delta;
                moves += 1;
            }
        }
        (moves, false)
    }

    /// Runs 2-opt to a local optimum, then, if `or_opt`, 2-opt and Or-opt together (Or-opt then
    /// stays on, also if the deadline stopped the first run); returns (moves, deadline passed).
    pub(super) fn descend(&mut self, or_opt: bool, deadline: &Deadline) -> (u64, bool) {
        let (mut moves, timed_out) = self.run(deadline);
        if !or_opt {
            return (moves, timed_out);
        }
        self.or_opt = true;
        if timed_out {
            return (moves, true);
        }
        self.push_all();
        let (m2, timed_out) = self.run(deadline);
        moves += m2;
        (moves, timed_out)
    }

    /// The best improving 2-opt or Or-opt move that adds an edge from `a` to one of its
    /// neighbours.
    fn best_move(&self, a: u32) -> Option<(Move, f64)> {
        let t = &self.tour;
        let n = t.n();
        let d = |i: u32, j: u32| self.aug.d(i, j);
        let (ns, nd) = self.nb.of(a);
        let mut best = -self.tol;
        let mut mv = None;
        for fwd in [true, false] {
            let a2 = t.next(a, fwd);
            let d12 = d(a, a2);
            for (&c, &dac) in ns.iter().zip(nd) {
                if d12 - dac <= self.tol {
                    break;
                }
                if c == a2 {
                    continue;
                }
                let c2 = t.next(c, fwd);
                if c2 == a {
                    continue;
                }
                let delta = dac + d(a2, c2) - d12 - d(c, c2);
                if delta < best {
                    best = delta;
                    mv = Some(if fwd {
                        Move::Two { x: a, y: a2, z: c, w: c2 }
                    } else {
                        Move::Two { x: a2, y: a, z: c2, w: c }
                    });
                }
            }
        }
        if !self.or_opt {
            return mv.map(|m| (m, best));
        }
        for fwd in [true, false] {
            let p = t.next(a, !fwd);
            let pa = t.pos[a as usize] as usize;
            let mut b = a;
            for l in 1..=3usize {
                if l > 1 {
                    b = t.next(b, fwd);
                } else if !fwd {
                    continue; // a single node is the same segment both ways
                }
                if l + 3 > n {
                    break;
                }
                let q = t.next(b, fwd);
                let g = d(p, a) + d(b, q) - d(p, q);
                if g <= self.tol {
                    continue;
                }
                let in_seg = |x: u32| {
                    let px = t.pos[x as usize] as usize;
                    let off = if fwd { (px + n - pa) % n } else { (pa + n - px) % n };
                    off < l
                };
                for (&c, &dca) in ns.iter().zip(nd) {
                    if dca >= g - self.tol {
                        break;
                    }
                    if c == p || in_seg(c) {
                        continue;
                    }
                    for dd in [t.succ(c), t.pred(c)] {
                        if in_seg(dd) || (c == q && dd == p) {
                            continue;
                        }
                        let delta = dca + d(b, dd) - d(c, dd) - g;
                        if delta < best {
                            best = delta;
                            mv = Some(Move::Or { p, a, b, q, c, d: dd });
                        }
                    }
                }
            }
        }
        mv.map(|m| (m, best))
    }

    fn apply(&mut self, m: Move) {
        match m {
            Move::Two { x, y, z, w } => {
                self.tour.move2(x, y, z, w);
                for v in [x, y, z, w] {
                    self.push(v);
                }
            }
            Move::Or { p, a, b, q, c, d } => {
                let t = &mut self.tour;
                let fwd = t.succ(p) == a;
                let same_way = if fwd { t.succ(c) == d } else { t.succ(d) == c };
                if same_way {
                    t.move2(p, a, c, d);
                    t.move2(p, c, q, b);
                    t.move2(c, b, a, d);
                } else {
                    t.move2(p, a, d, c);
                    t.move2(p, d, q, b);
                }
                for v in [p, a, b, q, c, d] {
                    self.push(v);
                }
            }
        }
    }

    /// A double bridge on three consecutive blocks of 1..=`max_segment` nodes after a random
    /// position: `R B1 B2 B3 → R B3 B2 B1`. Returns false (having changed nothing, or only
    /// journaled reversals) when the tour is too short or the kick would use a forbidden edge.
    pub(super) fn kick(&mut self, rng: &mut ChaCha8Rng, max_segment: usize) -> bool {
        let n = self.tour.n();
        if n < 8 {
            return false;
        }
        let lmax = max_segment.min((n - 2) / 3).max(1);
        let p = rng.random_range(0..n);
        let l1 = rng.random_range(1..=lmax);
        let l2 = rng.random_range(1..=lmax);
        let l3 = rng.random_range(1..=lmax);
        let s = p + 1;
        let w = l1 + l2 + l3;
        let at = |k: usize| self.tour.t[k % n];
        let (r, b1s, b1e, b2s, b2e, b3s, b3e, r2) = (
            at(p),
            at(s),
            at(s + l1 - 1),
            at(s + l1),
            at(s + l1 + l2 - 1),
            at(s + l1 + l2),
            at(s + w - 1),
            at(s + w),
        );
        let d = |i: u32, j: u32| self.aug.d(i, j);
        let delta = d(r, b3s) + d(b3e, b2s) + d(b2e, b1s) + d(b1e, r2)
            - d(r, b1s)
            - d(b1e, b2s)
            - d(b2e, b3s)
            - d(b3e, r2);
        if !delta.is_finite() {
            return false;
        }
        self.tour.reverse_positions(s, w);
        self.tour.reverse_positions(s, l3);
        self.tour.reverse_positions(s + l3, l2);
        self.tour.reverse_positions(s + l3 + l2, l1);
        self.len += delta;
        for v in [r, b1s, b1e, b2s, b2e, b3s, b3e, r2] {
            self.push(v);
        }
        true
    }

    /// Undoes every journaled reversal and stops journaling.
    pub(super) fn undo(&mut self) {
        self.tour.record = false;
        while let Some((s, l)) = self.tour.journal.pop() {
            self.tour.reverse_positions(s as usize, l as usize);
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::super::solvers::nn_engine;
    use super::super::{Ends, Euclidean, TourProblem};
    use super::*;

    fn random_points(n: usize, seed: u64) -> Euclidean<2> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Euclidean::new((0..n).map(|_| [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)]).collect())
    }

    #[test]
    fn reversals_keep_positions_consistent_and_undo() {
        let mut t = ArrayTour::new((0..11).collect());
        t.record = true;
        t.reverse_path(9, 2); // wraps: the complement is reversed
        t.move2(4, 5, 7, 8);
        for (k, &v) in t.t.iter().enumerate() {
            assert_eq!(t.pos[v as usize] as usize, k);
        }
        t.record = false;
        while let Some((s, l)) = t.journal.pop() {
            t.reverse_positions(s as usize, l as usize);
        }
        assert_eq!(t.t, (0..11).collect::<Vec<u32>>());
    }

    #[test]
    fn tracked_length_matches_recomputed() {
        let m = random_points(200, 3);
        for ends in
            [Ends::Closed, Ends::Open { start: Some(5), end: None }, Ends::Open { start: None, end: None }]
        {
            let p = TourProblem { metric: &m, ends };
            let aug = Aug::new(&p);
            let nb = Neighbours::new(&aug, 8);
            let mut e = nn_engine(&aug, &nb);
            e.descend(true, &Deadline::never());
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            for _ in 0..300 {
                e.tour.journal.clear();
                e.tour.record = true;
                let before = e.len;
                if e.kick(&mut rng, 10) {
                    e.run(&Deadline::never());
                }
                if e.len > before {
                    e.undo();
                    e.len = before;
                }
            }
            let big = e.tour.n();
            let exact: f64 = (0..big).map(|k| aug.d(e.tour.t[k], e.tour.t[(k + 1) % big])).sum();
            assert!((exact - e.len).abs() < 1e-6, "{exact} vs {}", e.len);
            assert!(p.check_tour(&aug.cycle_to_route(&e.tour.t)).is_ok());
        }
    }
}
