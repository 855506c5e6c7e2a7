//! An exact nearest-neighbour search under the L1 cost through a ball tree: the distance
//! refinement's descriptors (a vertex's geodesic distances to 64 anchors) lie near a 2-manifold
//! in 64 dimensions, where a k-d tree's per-axis bounds prune little and a ball's bound, from
//! the triangle inequality over every coordinate at once, prunes most of the shape.
//!
//! It returns the brute-force search's result bit for bit, as [`crate::kd_tree`] does: the cost
//! is [`crate::kd_tree::l1`], summed the same way, ties go to the lower index, and a ball is left
//! out only when its bound clears the best cost by more than the rounding of the sums.

use crate::kd_tree::{consider, l1};

/// Targets per leaf.
const LEAF: usize = 8;

/// A node: the targets `order[start..end]`, all within `radius` of the centre `centre`
/// (coordinates in [`BallTree::centres`]); `children` where it is split.
#[derive(Debug, Clone, Copy)]
struct Ball {
    start: usize,
    end: usize,
    radius: f32,
    children: Option<(usize, usize)>,
}

/// A ball tree over n points of k coordinates (row-major), each ball centred on its points'
/// coordinate-wise median (the point least far from them in L1) and split in two halves by
/// which of two far-apart points each is nearer.
pub struct BallTree<'a> {
    points: &'a [f32],
    k: usize,
    order: Vec<u32>,
    balls: Vec<Ball>,
    /// Each ball's centre, k coordinates per ball.
    centres: Vec<f32>,
    /// Relative margin covering the rounding of a k-term sum (see [`BallTree::new`]).
    slack: f32,
}

impl<'a> BallTree<'a> {
    /// The tree over `points` (n × k, row-major, n ≥ 1).
    pub fn new(points: &'a [f32], k: usize) -> Self {
        assert!(
            k > 0 && points.len().is_multiple_of(k) && !points.is_empty(),
            "points are not n × k"
        );
        let n = points.len() / k;
        // A sum of k non-negative f32 terms is within k·2⁻²⁴ of its value, relatively; each
        // bound combines three such sums.
        let slack = (1e-4f64).max(8.0 * k as f64 * f64::powi(2.0, -24)) as f32;
        let mut tree = BallTree {
            points,
            k,
            order: (0..n as u32).collect(),
            balls: Vec::new(),
            centres: Vec::new(),
            slack,
        };
        tree.build(0, n);
        tree
    }

    fn point(&self, q: usize) -> &[f32] {
        &self.points[q * self.k..(q + 1) * self.k]
    }

    fn centre(&self, ball: usize) -> &[f32] {
        &self.centres[ball * self.k..(ball + 1) * self.k]
    }

    /// Builds the ball over `order[start..end]`; returns its index.
    fn build(&mut self, start: usize, end: usize) -> usize {
        let (points, k) = (self.points, self.k);
        let at = self.balls.len();
        // The coordinate-wise median.
        let mut column: Vec<f32> = Vec::with_capacity(end - start);
        let mut centre = vec![0.0f32; k];
        for (j, c) in centre.iter_mut().enumerate() {
            column.clear();
            column.extend(
                self.order[start..end]
                    .iter()
                    .map(|&q| points[q as usize * k + j]),
            );
            let mid = column.len() / 2;
            column.select_nth_unstable_by(mid, f32::total_cmp);
            *c = column[mid];
        }
        let point = |q: u32| &points[q as usize * k..(q as usize + 1) * k];
        // Each point's cost from the centre gives the radius and the first far point.
        let from_centre: Vec<f32> = self.order[start..end]
            .iter()
            .map(|&q| l1(&centre, point(q), f32::INFINITY))
            .collect();
        let radius = from_centre.iter().copied().fold(0.0f32, f32::max);
        self.centres.extend_from_slice(&centre);
        self.balls.push(Ball {
            start,
            end,
            radius,
            children: None,
        });
        if end - start <= LEAF {
            return at;
        }
        let ids = &mut self.order[start..end];
        let farthest = |costs: &[f32]| {
            (0..costs.len())
                .max_by(|&i, &j| costs[i].total_cmp(&costs[j]))
                .expect("a non-empty ball")
        };
        let a = ids[farthest(&from_centre)];
        let from_a: Vec<f32> = ids
            .iter()
            .map(|&q| l1(point(a), point(q), f32::INFINITY))
            .collect();
        let b = ids[farthest(&from_a)];
        // Halves by d(·, a) − d(·, b): the half nearer a, the half nearer b.
        let mut sides: Vec<(f32, u32)> = ids
            .iter()
            .zip(&from_a)
            .map(|(&q, &to_a)| (to_a - l1(point(b), point(q), f32::INFINITY), q))
            .collect();
        let mid = ids.len() / 2;
        sides.select_nth_unstable_by(mid, |x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        for (id, (_, q)) in ids.iter_mut().zip(sides) {
            *id = q;
        }
        let left = self.build(start, start + mid);
        let right = self.build(start + mid, end);
        self.balls[at].children = Some((left, right));
        at
    }

    /// The index of the target of least L1 cost from `x` (ties: the lower index), the search
    /// starting from the guess `hint` (its cost prunes from the first ball on).
    pub fn nearest_from(&self, x: &[f32], hint: u32) -> u32 {
        let d = l1(x, self.point(hint as usize), f32::INFINITY);
        // A NaN cost prunes nothing and is beaten by nothing: start from scratch instead.
        let mut best = if d.is_nan() {
            (f32::INFINITY, u32::MAX)
        } else {
            (d, hint)
        };
        self.search(0, x, &mut best);
        if best.1 == u32::MAX { 0 } else { best.1 }
    }

    /// The least cost from `x` to a point of `ball` (whose centre is `to_centre` from `x`) that
    /// the rounding of the sums allows: below it no target of the ball can be.
    fn below(&self, ball: usize, to_centre: f32) -> f32 {
        to_centre * (1.0 - self.slack) - self.balls[ball].radius * (1.0 + self.slack)
    }

    /// Searches `ball` (the best so far in `best`: (cost, index)).
    fn search(&self, ball: usize, x: &[f32], best: &mut (f32, u32)) {
        let b = self.balls[ball];
        match b.children {
            None => {
                for &q in &self.order[b.start..b.end] {
                    consider(best, l1(x, self.point(q as usize), best.0), q);
                }
            }
            Some((left, right)) => {
                let dl = l1(x, self.centre(left), f32::INFINITY);
                let dr = l1(x, self.centre(right), f32::INFINITY);
                let (bl, br) = (self.below(left, dl), self.below(right, dr));
                let near_first = if bl <= br {
                    [(left, bl), (right, br)]
                } else {
                    [(right, br), (left, bl)]
                };
                for (child, lower) in near_first {
                    // Left out only if every target in it costs more than the best: no tie
                    // (which a lower index would win) is lost.
                    if lower <= best.0 * (1.0 + self.slack) {
                        self.search(child, x, best);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kd_tree::{L1, brute_force};

    /// Points near a curved 2-manifold in k dimensions (distances to k fixed points of a
    /// plane patch, as the distance refinement's descriptors are), every third point a copy of
    /// the one before (exact ties), and a little noise.
    fn descriptors(n: usize, k: usize, seed: u64) -> Vec<f32> {
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) as f32
        };
        let anchors: Vec<(f32, f32)> = (0..k).map(|j| ((j % 8) as f32, (j / 8) as f32)).collect();
        let mut out = Vec::with_capacity(n * k);
        for p in 0..n {
            if p % 3 == 0 && p > 0 {
                let from = out[(p - 1) * k..p * k].to_vec();
                out.extend(from);
                continue;
            }
            let (u, v) = (8.0 * next(), 8.0 * next());
            for &(a, b) in &anchors {
                out.push(((u - a).powi(2) + (v - b).powi(2)).sqrt() + 0.01 * next());
            }
        }
        out
    }

    #[test]
    fn agrees_with_brute_force_bit_for_bit_from_any_guess() {
        for (n, m, k) in [(1, 1, 3), (20, 5, 4), (300, 2000, 64), (200, 1500, 17)] {
            let targets = descriptors(m, k, 7 + m as u64);
            let queries = descriptors(n, k, 3 + n as u64);
            let tree = BallTree::new(&targets, k);
            for (i, x) in queries
                .chunks_exact(k)
                .chain(targets.chunks_exact(k))
                .enumerate()
            {
                let truth = brute_force(&targets, k, L1, x);
                for hint in [0, (i * 7 % m) as u32, truth, (m - 1) as u32] {
                    assert_eq!(tree.nearest_from(x, hint), truth, "query {i}, guess {hint}");
                }
            }
        }
    }
}
