//! An exact nearest-neighbour search through a k-d tree, for any cost that is a sum of
//! per-coordinate terms growing with the coordinate gap (squared Euclidean, L1). It returns the
//! brute-force search's result bit for bit: the same cost, summed the same way, and ties to the
//! lower index. Spectral embeddings and distance-to-anchor descriptors of a surface lie near a
//! 2-manifold, so the tree prunes well even in 20–60 dimensions.

use std::cmp::Ordering;
use std::ops::{Add, Sub};

/// Targets per leaf.
const LEAF: usize = 8;

/// A coordinate type of [`KdTree`] (f32, f64).
pub trait Coordinate:
    Copy + PartialOrd + Add<Output = Self> + Sub<Output = Self> + Send + Sync
{
    /// Larger than every cost.
    const INFINITY: Self;
    /// Zero.
    const ZERO: Self;
    /// The value raised by `SLACK` (relative), above the rounding of a sum of bounds.
    fn widened(self) -> Self;
}

/// Relative margin a cell's lower bound must clear before the cell is left out: the bound is a
/// running sum with subtractions (rounding error ~ 1e-7 relative in f32), the costs plain sums.
const SLACK: f64 = 1e-4;

impl Coordinate for f32 {
    const INFINITY: Self = f32::INFINITY;
    const ZERO: Self = 0.0;
    fn widened(self) -> Self {
        self * (1.0 + SLACK as f32)
    }
}

impl Coordinate for f64 {
    const INFINITY: Self = f64::INFINITY;
    const ZERO: Self = 0.0;
    fn widened(self) -> Self {
        self * (1.0 + SLACK)
    }
}

/// A search cost: `cost(x, y, limit)` between two points, summed in a fixed order, which may stop
/// and return the partial sum once that exceeds `limit` (it only grows, so the point is out);
/// and `bound(gap)`, a lower bound of the cost between points whose coordinates on one axis
/// differ by at least |gap| (that axis' term, computed as `cost` computes it: rounding keeps the
/// order, so the bound is exact in floats).
#[derive(Clone, Copy)]
pub struct Cost<C> {
    /// The cost between two points, or a partial sum above the limit.
    pub cost: fn(&[C], &[C], C) -> C,
    /// Its lower bound from one axis' gap.
    pub bound: fn(C) -> C,
}

/// Lanes of the running sum: the terms j, j + LANES, j + 2·LANES, … add up in lane j (which
/// the compiler vectorises), and the lanes are added in a fixed order.
const LANES: usize = 8;

/// Terms summed between two looks at the limit.
const CHUNK: usize = 2 * LANES;

/// The lanes' total, always in the same order.
#[inline(always)]
fn total<C: Coordinate>(l: &[C; LANES]) -> C {
    ((l[0] + l[4]) + (l[1] + l[5])) + ((l[2] + l[6]) + (l[3] + l[7]))
}

/// Σ term(x_j, y_j) in [`LANES`] lanes, stopping once above `limit` (checked every [`CHUNK`]
/// terms). Every term is ≥ 0, so a partial sum only grows.
#[inline(always)]
fn sum_terms<C: Coordinate>(x: &[C], y: &[C], limit: C, term: impl Fn(C, C) -> C) -> C {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut lanes = [C::ZERO; LANES];
    let whole = n / CHUNK * CHUNK;
    for (xs, ys) in x[..whole]
        .chunks_exact(CHUNK)
        .zip(y[..whole].chunks_exact(CHUNK))
    {
        for half in 0..CHUNK / LANES {
            for l in 0..LANES {
                let j = half * LANES + l;
                lanes[l] = lanes[l] + term(xs[j], ys[j]);
            }
        }
        let sum = total(&lanes);
        if sum > limit {
            return sum;
        }
    }
    for (j, (&a, &b)) in x[whole..].iter().zip(&y[whole..]).enumerate() {
        lanes[j % LANES] = lanes[j % LANES] + term(a, b);
    }
    total(&lanes)
}

/// |x − y|², summed in lanes (stopping once above `limit`).
pub fn squared_euclidean(x: &[f64], y: &[f64], limit: f64) -> f64 {
    sum_terms(x, y, limit, |a, b| (a - b) * (a - b))
}

/// The squared Euclidean cost.
pub const SQUARED_EUCLIDEAN: Cost<f64> = Cost {
    cost: squared_euclidean,
    bound: |g| g * g,
};

/// Σ|x − y|, summed in lanes (stopping once above `limit`).
pub fn l1(x: &[f32], y: &[f32], limit: f32) -> f32 {
    sum_terms(x, y, limit, |a, b| (a - b).abs())
}

/// The L1 cost, for the tests of both trees (the ball tree calls [`l1`] itself).
#[cfg(test)]
pub const L1: Cost<f32> = Cost {
    cost: l1,
    bound: |g| g.abs(),
};

/// Makes target `q`, at cost `d`, the `best` (cost, index) where it beats it: a lower cost, or
/// the same cost at a lower index (the brute-force search's tie rule).
#[inline(always)]
pub(crate) fn consider<C: Coordinate>(best: &mut (C, u32), d: C, q: u32) {
    if d < best.0 || (d == best.0 && q < best.1) {
        *best = (d, q);
    }
}

/// The search the trees must agree with: every target, ties by lower index.
#[cfg(test)]
pub(crate) fn brute_force<C: Coordinate>(points: &[C], k: usize, cost: Cost<C>, x: &[C]) -> u32 {
    let mut best = (C::INFINITY, 0u32);
    for (q, y) in points.chunks_exact(k).enumerate() {
        let d = (cost.cost)(x, y, C::INFINITY);
        if d < best.0 {
            best = (d, q as u32);
        }
    }
    best.1
}

/// A node: a leaf holds the targets `order[start..end]`; a split has those with coordinate
/// `dim` ≤ `value` under `left`, those ≥ `value` under `right` (node indices).
#[derive(Debug, Clone, Copy)]
enum Node<C> {
    Leaf {
        start: usize,
        end: usize,
    },
    Split {
        dim: usize,
        value: C,
        left: usize,
        right: usize,
    },
}

/// A k-d tree over n points of k coordinates (row-major), split at the median of the widest
/// coordinate.
pub struct KdTree<'a, C> {
    points: &'a [C],
    k: usize,
    cost: Cost<C>,
    order: Vec<u32>,
    nodes: Vec<Node<C>>,
}

fn order<C: PartialOrd>(a: &C, b: &C) -> Ordering {
    a.partial_cmp(b).unwrap_or(Ordering::Equal)
}

impl<'a, C: Coordinate> KdTree<'a, C> {
    /// The tree over `points` (n × k, row-major) for `cost`.
    pub fn new(points: &'a [C], k: usize, cost: Cost<C>) -> Self {
        assert!(
            k > 0 && points.len().is_multiple_of(k),
            "points are not n × k"
        );
        let n = points.len() / k;
        let mut tree = KdTree {
            points,
            k,
            cost,
            order: (0..n as u32).collect(),
            nodes: Vec::new(),
        };
        tree.build(0, n);
        tree
    }

    fn point(&self, q: usize) -> &[C] {
        &self.points[q * self.k..(q + 1) * self.k]
    }

    /// Builds the subtree over `order[start..end]`; returns its node index.
    fn build(&mut self, start: usize, end: usize) -> usize {
        let at = self.nodes.len();
        self.nodes.push(Node::Leaf { start, end });
        if end - start <= LEAF {
            return at;
        }
        let (points, k) = (self.points, self.k);
        let coordinate = |q: u32, j: usize| points[q as usize * k + j];
        let ids = &mut self.order[start..end];
        let widest = (0..k)
            .map(|j| {
                let first = coordinate(ids[0], j);
                let (lo, hi) = ids.iter().fold((first, first), |(lo, hi), &q| {
                    let v = coordinate(q, j);
                    (if v < lo { v } else { lo }, if v > hi { v } else { hi })
                });
                (j, hi - lo)
            })
            .max_by(|a, b| order(&a.1, &b.1))
            .map_or(0, |(j, _)| j);
        let mid = ids.len() / 2;
        ids.select_nth_unstable_by(mid, |&a, &b| {
            order(&coordinate(a, widest), &coordinate(b, widest))
        });
        let value = coordinate(ids[mid], widest);
        let left = self.build(start, start + mid);
        let right = self.build(start + mid, end);
        self.nodes[at] = Node::Split {
            dim: widest,
            value,
            left,
            right,
        };
        at
    }

    /// The index of the target of least cost from `x` (ties: the lower index; 0 if every cost
    /// is NaN).
    pub fn nearest(&self, x: &[C]) -> u32 {
        let mut best = (C::INFINITY, u32::MAX);
        let mut gaps = vec![C::ZERO; self.k];
        self.search(0, x, &mut best, C::ZERO, &mut gaps);
        if best.1 == u32::MAX { 0 } else { best.1 }
    }

    /// Searches the subtree `node`, whose cell is at least `below` = Σ `gaps` (each axis' bound
    /// term of x's gap to the cell) from `x` (incremental distance, Arya & Mount).
    fn search(&self, node: usize, x: &[C], best: &mut (C, u32), below: C, gaps: &mut [C]) {
        match self.nodes[node] {
            Node::Leaf { start, end } => {
                for &q in &self.order[start..end] {
                    consider(best, (self.cost.cost)(x, self.point(q as usize), best.0), q);
                }
            }
            Node::Split {
                dim,
                value,
                left,
                right,
            } => {
                let (near, far) = if x[dim] < value {
                    (left, right)
                } else {
                    (right, left)
                };
                self.search(near, x, best, below, gaps);
                // The far cell is at least |x[dim] − value| away on this axis. Cells left out
                // clear the best cost by the slack: no tie (which a lower index would win) is lost.
                let (old, new) = (gaps[dim], (self.cost.bound)(x[dim] - value));
                let far_below = below - old + new;
                if far_below <= best.0.widened() {
                    gaps[dim] = new;
                    self.search(far, x, best, far_below, gaps);
                    gaps[dim] = old;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible cloud of `n` points in `k` dimensions, coordinate j scaled by 1/(1 + j)
    /// like a spectral embedding, every third point a copy of the one before (exact ties).
    fn cloud(n: usize, k: usize, seed: u64) -> Vec<f64> {
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut coords: Vec<f64> = (0..n * k).map(|i| next() / (1 + i % k) as f64).collect();
        for p in (3..n).step_by(3) {
            let from = coords[(p - 1) * k..p * k].to_vec();
            coords[p * k..(p + 1) * k].copy_from_slice(&from);
        }
        coords
    }

    #[test]
    fn agrees_with_brute_force_bit_for_bit() {
        for (n, m, k) in [(1, 5, 3), (7, 12, 2), (300, 2000, 10), (400, 1500, 25)] {
            let targets = cloud(m, k, 7 + m as u64);
            let queries = cloud(n, k, 3 + n as u64);
            let tree = KdTree::new(&targets, k, SQUARED_EUCLIDEAN);
            for x in queries.chunks_exact(k).chain(targets.chunks_exact(k)) {
                assert_eq!(
                    tree.nearest(x),
                    brute_force(&targets, k, SQUARED_EUCLIDEAN, x)
                );
            }
            let (targets, queries): (Vec<f32>, Vec<f32>) = (
                targets.iter().map(|&v| v as f32).collect(),
                queries.iter().map(|&v| v as f32).collect(),
            );
            let tree = KdTree::new(&targets, k, L1);
            for x in queries.chunks_exact(k).chain(targets.chunks_exact(k)) {
                assert_eq!(tree.nearest(x), brute_force(&targets, k, L1, x));
            }
        }
    }

    #[test]
    fn a_copy_finds_the_lower_index() {
        let k = 4;
        let targets = cloud(60, k, 11);
        let tree = KdTree::new(&targets, k, SQUARED_EUCLIDEAN);
        for (p, x) in targets.chunks_exact(k).enumerate() {
            let q = tree.nearest(x) as usize;
            assert!(q == p || (p % 3 == 0 && q == p - 1), "point {p} found {q}");
        }
    }
}
