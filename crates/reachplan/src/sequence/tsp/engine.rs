//! The local-search engine behind the 2-opt, Or-opt and iterated-local-search front ends.
//!
//! - **Input**: an [`Aug`], its [`Neighbours`] and a starting cycle over all `big_n` nodes.
//! - **Output**: an [`Engine`]: the cycle as an [`ArrayTour`] (an array plus a position index),
//!   its tracked length, and a queue of active nodes (don't-look bits). [`Engine::run`] applies
//!   the best improving 2-opt move (and, with `or_opt`, Or-opt move: a segment of 1–3 nodes
//!   moved elsewhere in either orientation) found from each queued node, and with `lk`, where
//!   there is none, a Lin–Kernighan chain ([`Engine::lk_move`]), until the queue is empty or the
//!   deadline passes; [`Engine::kick`] makes a double bridge on three short consecutive blocks
//!   after a random position, [`Engine::kick_close`] a segment swap between cuts near one another
//!   in the plane, [`Engine::kick_long`] a 3-opt move on three of the longest edges, and
//!   [`Engine::undo`] reverts the journaled reversals.
//! - **Complexity**: a move `O(k)` to find (only the `k` neighbours of a node are scanned, and
//!   the scan stops once no gain is possible) and `O(n)` at worst to apply (a move reverses the
//!   shorter side of the cycle); a kick `O(max_segment)`, [`Engine::kick_long`] `O(n)`.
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

/// The deepest level of a Lin–Kernighan chain ([`Engine::lk_move`]).
const LK_DEPTH: usize = 12;

/// How many `(t3, t4)` a Lin–Kernighan chain tries at its first level (one at every deeper
/// level). Measured on 15 TSPLIB instances of 439–2392 nodes in 2 s (`bench tsp`): breadth
/// 5, 3, 1 by level ran about half as many kicks for no better tours; depth 6 or 3 left d1291
/// and pr439 ~2 % above the optimum.
const LK_BREADTH: usize = 5;

/// How many of the tour's longest edges [`Engine::kick_long`] draws its three cuts from.
/// Measured on fl1577 (clusters joined by long edges), 2 s, seeds 0–7 (`bench tsp`): without
/// the kick 0.02–2.05 % above the optimum (five seeds ≥ 2 %), with it 0.00–0.09 %.
const LONG_EDGES: usize = 16;

/// Local search state: the tour, its tracked length and the queue of active nodes.
pub(super) struct Engine<'a, M> {
    aug: &'a Aug<'a, M>,
    nb: &'a Neighbours,
    pub(super) tour: ArrayTour,
    queue: VecDeque<u32>,
    queued: Vec<bool>,
    pub(super) or_opt: bool,
    /// Also try a Lin–Kernighan chain from a node without an improving 2-opt or Or-opt move.
    pub(super) lk: bool,
    pub(super) len: f64,
    pub(super) tol: f64,
    /// The LK chain's scratch: its best closed gain, the journal length there, and the nodes the
    /// chain touched up to it.
    lk_best: (f64, usize, usize),
    lk_nodes: Vec<u32>,
    lk_added: Vec<(u32, u32)>,
    /// [`Engine::kick_long`]'s scratch: the tour's finite edges as (length, position).
    edges: Vec<(f64, usize)>,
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
            lk: false,
            len,
            tol,
            lk_best: (0.0, 0, 0),
            lk_nodes: Vec::new(),
            lk_added: Vec::new(),
            edges: Vec::new(),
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
            } else if self.lk && self.lk_move(a) {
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

    /// A Lin–Kernighan chain of 2-opt moves from `t1`, in either direction: remove `(t1, t2)`,
    /// then repeatedly add `(t2, t3)` for a neighbour `t3` of `t2` and remove `(t3, t4)`, `t4`
    /// the neighbour of `t3` that keeps a cycle when `(t4, t1)` closes it, while the partial gain
    /// stays positive ([`LK_BREADTH`] tries at the first level, one deeper, depth ≤
    /// [`LK_DEPTH`]; an edge added by the chain is never removed by it). Applies the chain up to
    /// its best closed gain if that improves the tour; returns whether it did. The tour, the
    /// journal (if not recording) and the length are unchanged when it returns false.
    fn lk_move(&mut self, t1: u32) -> bool {
        if self.tour.n() < 8 {
            return false;
        }
        let record = std::mem::replace(&mut self.tour.record, true);
        let j0 = self.tour.journal.len();
        let mut done = false;
        for fwd in [true, false] {
            let t2 = self.tour.next(t1, fwd);
            self.lk_best = (self.tol, usize::MAX, 0);
            self.lk_nodes.clear();
            self.lk_added.clear();
            self.lk_nodes.push(t2);
            let g = self.aug.d(t1, t2);
            self.lk_step(1, t1, t2, g);
            let (gain, at, nodes) = self.lk_best;
            if at != usize::MAX {
                self.rollback(at);
                self.len -= gain;
                self.push(t1);
                for k in 0..nodes {
                    self.push(self.lk_nodes[k]);
                }
                done = true;
                break;
            }
            self.rollback(j0);
        }
        self.tour.record = record;
        if !record {
            self.tour.journal.truncate(j0);
        }
        done
    }

    /// One level of [`Engine::lk_move`]: `(t1, t2)` is the edge to remove, `g` the gain so far
    /// with it removed. Returns true once an improving chain is recorded in `lk_best`.
    fn lk_step(&mut self, level: usize, t1: u32, t2: u32, g: f64) -> bool {
        let breadth = if level == 1 { LK_BREADTH } else { 1 };
        let aug = self.aug;
        let d = |i: u32, j: u32| aug.d(i, j);
        let fwd = self.tour.succ(t1) == t2;
        let t2_next = self.tour.next(t2, fwd);
        let nb = self.nb;
        let (ns, nd) = nb.of(t2);
        // Candidates (t3, t4) by the LKH rule: the largest d(t3, t4) − d(t2, t3).
        let mut cands = [(f64::NEG_INFINITY, 0u32, 0u32); LK_BREADTH];
        let mut nc = 0usize;
        for (&t3, &d23) in ns.iter().zip(nd) {
            if g - d23 <= self.tol {
                break;
            }
            if t3 == t1 || t3 == t2_next {
                continue;
            }
            let t4 = self.tour.next(t3, !fwd);
            if t4 == t2 || self.lk_added.iter().any(|&(a, b)| (a == t3 && b == t4) || (a == t4 && b == t3)) {
                continue;
            }
            let key = d(t3, t4) - d23;
            if nc < breadth {
                cands[nc] = (key, t3, t4);
                nc += 1;
            } else if key > cands[nc - 1].0 {
                cands[nc - 1] = (key, t3, t4);
            } else {
                continue;
            }
            cands[..nc].sort_by(|a, b| b.0.total_cmp(&a.0));
        }
        for &(_, t3, t4) in &cands[..nc] {
            let g_new = g - d(t2, t3) + d(t3, t4);
            let closed = g_new - d(t4, t1);
            let improves = closed > self.lk_best.0;
            // The next level needs g_new > d(t4, t5) for a neighbour t5 of t4: without an
            // improvement here and a chance there, the move is not even made.
            let deeper = level < LK_DEPTH && nb.of(t4).1.first().is_some_and(|&d45| g_new - d45 > self.tol);
            if !improves && !deeper {
                continue;
            }
            let j = self.tour.journal.len();
            let n_nodes = self.lk_nodes.len();
            self.tour.move2(t1, t2, t4, t3);
            self.lk_added.push((t2, t3));
            self.lk_nodes.extend([t3, t4]);
            if improves {
                self.lk_best = (closed, self.tour.journal.len(), self.lk_nodes.len());
            }
            if deeper && self.lk_step(level + 1, t1, t4, g_new) {
                return true;
            }
            if self.lk_best.1 != usize::MAX {
                return true;
            }
            self.lk_added.pop();
            self.lk_nodes.truncate(n_nodes);
            self.rollback(j);
        }
        false
    }

    /// Undoes the journaled reversals past the first `at`.
    fn rollback(&mut self, at: usize) {
        while self.tour.journal.len() > at {
            let (s, l) = self.tour.journal.pop().expect("journal longer than at");
            let record = std::mem::replace(&mut self.tour.record, false);
            self.tour.reverse_positions(s as usize, l as usize);
            self.tour.record = record;
        }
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

    /// A segment swap between three cuts near one another in the plane but anywhere in the tour:
    /// a random node and two nodes a short random walk away over the neighbour lists; the cycle
    /// `A B C`, cut after each of the three, becomes `A C B` (the two shorter segments swap).
    /// Returns false, changing nothing, when the cuts are not three distinct edges or the swap
    /// would use a forbidden edge.
    pub(super) fn kick_close(&mut self, rng: &mut ChaCha8Rng) -> bool {
        let n = self.tour.n();
        if n < 8 {
            return false;
        }
        let a = self.tour.t[rng.random_range(0..n)];
        let walk = |from: u32, rng: &mut ChaCha8Rng| {
            let mut v = from;
            for _ in 0..3 {
                let (ns, _) = self.nb.of(v);
                if ns.is_empty() {
                    break;
                }
                v = ns[rng.random_range(0..ns.len())];
            }
            v
        };
        let b = walk(a, rng);
        let c = walk(b, rng);
        let mut cut = [a, b, c].map(|v| self.tour.pos[v as usize] as usize);
        cut.sort_unstable();
        if cut[0] == cut[1] || cut[1] == cut[2] {
            return false;
        }
        let [p1, p2, p3] = cut;
        let at = |k: usize| self.tour.t[k % n];
        let (a2, b1, b2, c1, c2, a1) = (at(p1), at(p1 + 1), at(p2), at(p2 + 1), at(p3), at(p3 + 1));
        let d = |i: u32, j: u32| self.aug.d(i, j);
        let delta = d(a2, c1) + d(c2, b1) + d(b2, a1) - d(a2, b1) - d(b2, c1) - d(c2, a1);
        if !delta.is_finite() {
            return false;
        }
        // Segments as (start position, length): B = p1+1..=p2, C = p2+1..=p3, A the rest; swapping
        // any two neighbours gives the same cycle, so swap the two shortest.
        let segs = [(p1 + 1, p2 - p1), (p2 + 1, p3 - p2), ((p3 + 1) % n, n - (p3 - p1))];
        let k = (0..3).max_by_key(|&k| (segs[k].1, k)).unwrap();
        let (x, y) = (segs[(k + 1) % 3], segs[(k + 2) % 3]);
        let (start, lx, ly) = (x.0, x.1, y.1);
        self.tour.reverse_positions(start, lx + ly);
        self.tour.reverse_positions(start, ly);
        self.tour.reverse_positions(start + ly, lx);
        self.len += delta;
        for v in [a2, b1, b2, c1, c2, a1] {
            self.push(v);
        }
        true
    }

    /// A 3-opt move on three of the tour's [`LONG_EDGES`] longest edges, drawn at random: the
    /// cycle `A B C`, cut at the three, reconnected in the best of the four ways that replace
    /// all three edges (`A C B`, `A C' B`, `A C B'`, `A B' C'`; `'` reversed; two edges where
    /// a segment is one node), improving or not. Where the tour joins clusters of points, the
    /// edges between clusters are the longest, and this kick reorders how the clusters are
    /// joined, which kicks of nearby cuts do not. Returns false, changing nothing, when the
    /// tour has fewer than `4 LONG_EDGES` nodes or every reconnection would use a forbidden
    /// edge.
    pub(super) fn kick_long(&mut self, rng: &mut ChaCha8Rng) -> bool {
        let n = self.tour.n();
        if n < 4 * LONG_EDGES {
            return false;
        }
        let aug = self.aug;
        let d = |i: u32, j: u32| aug.d(i, j);
        let t = &self.tour.t;
        let edges = &mut self.edges;
        edges.clear();
        // Infinite (forbidden) edges are never removed, so they stay out of the draw.
        edges.extend((0..n).map(|k| (d(t[k], t[(k + 1) % n]), k)).filter(|e| e.0.is_finite()));
        if edges.len() < LONG_EDGES {
            return false;
        }
        let m = edges.len() - LONG_EDGES;
        edges.select_nth_unstable_by(m, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let long = &mut edges[m..];
        long.sort_unstable_by_key(|e| e.1);
        let mut pick = [0usize; 3];
        let mut k = 0;
        while k < 3 {
            let c = long[rng.random_range(0..LONG_EDGES)].1;
            if !pick[..k].contains(&c) {
                pick[k] = c;
                k += 1;
            }
        }
        pick.sort_unstable();
        let [p1, p2, p3] = pick;
        let at = |k: usize| t[k % n];
        // A = the rest, B = p1+1..=p2, C = p2+1..=p3.
        let (a1, b0, b1, c0, c1, a0) = (at(p1), at(p1 + 1), at(p2), at(p2 + 1), at(p3), at(p3 + 1));
        let removed = d(a1, b0) + d(b1, c0) + d(c1, a0);
        // The four reconnections that replace all three edges: A C B, A C' B, A C B', A B' C'.
        let deltas = [
            d(a1, c0) + d(c1, b0) + d(b1, a0),
            d(a1, c1) + d(c0, b0) + d(b1, a0),
            d(a1, c0) + d(c1, b1) + d(b0, a0),
            d(a1, b1) + d(b0, c1) + d(c0, a0),
        ]
        .map(|x| x - removed);
        let kind = (0..4).min_by(|&x, &y| deltas[x].total_cmp(&deltas[y])).unwrap();
        let delta = deltas[kind];
        if !delta.is_finite() {
            return false;
        }
        let (start, lb, lc) = (p1 + 1, p2 - p1, p3 - p2);
        if kind == 3 {
            self.tour.reverse_positions(start, lb);
            self.tour.reverse_positions(start + lb, lc);
        } else {
            // Swap: B C → C B.
            self.tour.reverse_positions(start, lb + lc);
            self.tour.reverse_positions(start, lc);
            self.tour.reverse_positions(start + lc, lb);
            // Now C occupies start..start+lc, B the next lb.
            match kind {
                1 => self.tour.reverse_positions(start, lc),
                2 => self.tour.reverse_positions(start + lc, lb),
                _ => {}
            }
        }
        self.len += delta;
        for v in [a1, b0, b1, c0, c1, a0] {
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
            // Lin–Kernighan chains on top, and all three kinds of kick.
            e.lk = true;
            e.push_all();
            let (moves, _) = e.run(&Deadline::never());
            assert!(moves > 0, "{ends:?}: no LK chain improved the 2-opt + Or-opt optimum");
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            for it in 0..300 {
                e.tour.journal.clear();
                e.tour.record = true;
                let before = e.len;
                let kicked = match it % 3 {
                    0 => e.kick_close(&mut rng),
                    1 => e.kick_long(&mut rng),
                    _ => e.kick(&mut rng, 10),
                };
                if kicked {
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
            for (k, &v) in e.tour.t.iter().enumerate() {
                assert_eq!(e.tour.pos[v as usize] as usize, k);
            }
        }
    }

    #[test]
    fn the_long_kick_cuts_three_of_the_longest_edges_and_tracks_its_change() {
        let m = random_points(300, 5);
        let p = TourProblem { metric: &m, ends: Ends::Closed };
        let aug = Aug::new(&p);
        let nb = Neighbours::new(&aug, 8);
        let mut e = nn_engine(&aug, &nb);
        e.descend(true, &Deadline::never());
        let edges = |t: &[u32]| {
            let n = t.len();
            let mut v: Vec<(u32, u32)> =
                (0..n).map(|k| (t[k].min(t[(k + 1) % n]), t[k].max(t[(k + 1) % n]))).collect();
            v.sort_unstable();
            v
        };
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..50 {
            let before = edges(&e.tour.t);
            let mut by_length: Vec<f64> = before.iter().map(|&(a, b)| aug.d(a, b)).collect();
            by_length.sort_unstable_by(|a, b| b.total_cmp(a));
            let sixteenth = by_length[LONG_EDGES - 1];
            assert!(e.kick_long(&mut rng));
            let after = edges(&e.tour.t);
            let removed: Vec<_> = before.iter().filter(|x| after.binary_search(x).is_err()).collect();
            // Three, or two where a one-node segment makes a reconnection re-add an edge.
            assert!((2..=3).contains(&removed.len()), "{removed:?}");
            for &&(a, b) in &removed {
                assert!(aug.d(a, b) >= sixteenth, "({a}, {b}) is not among the {LONG_EDGES} longest");
            }
            let exact: f64 = (0..300).map(|k| aug.d(e.tour.t[k], e.tour.t[(k + 1) % 300])).sum();
            assert!((exact - e.len).abs() < 1e-6, "{exact} vs {}", e.len);
            e.run(&Deadline::never());
        }
    }

    #[test]
    fn a_failed_lk_chain_leaves_the_tour_and_the_journal_as_they_were() {
        let m = random_points(150, 8);
        let p = TourProblem { metric: &m, ends: Ends::Closed };
        let aug = Aug::new(&p);
        let nb = Neighbours::new(&aug, 8);
        let mut e = nn_engine(&aug, &nb);
        e.lk = true;
        e.descend(true, &Deadline::never());
        // Chains from every node until none improves (don't-look bits only approximate this).
        let mut passes = 0;
        while (0..150).map(|v| e.lk_move(v)).filter(|&improved| improved).count() > 0 {
            passes += 1;
            assert!(passes < 100, "LK keeps improving");
        }
        // At an LK local optimum no chain improves: each try must undo itself exactly.
        let (tour, len) = (e.tour.t.clone(), e.len);
        for record in [false, true] {
            e.tour.record = record;
            e.tour.journal.clear();
            for v in 0..150 {
                assert!(!e.lk_move(v), "node {v}: an improving chain at an LK optimum");
            }
            assert_eq!(e.tour.t, tour);
            assert_eq!(e.len, len);
            assert!(e.tour.journal.is_empty(), "record {record}: {} reversals left", e.tour.journal.len());
            assert_eq!(e.tour.record, record);
        }
    }
}
