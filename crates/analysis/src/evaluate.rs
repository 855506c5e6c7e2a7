//! Evaluation of a vertex map against ground truth: the geodesic error of each point,
//! d_Y(π(p), π_gt(p)) / √area(Y), measured with Y's distance matrix, as correspondence
//! benchmarks report it; a map that is the symmetric flip of the truth (left ↔ right) can be
//! forgiven and is then counted.

use crate::error::{AnalysisError, check_ids};

/// Errors of one map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapError {
    /// Per point of the source, d_Y(π(p), π_gt(p)) / √area(Y).
    pub per_point: Vec<f64>,
    /// Their mean.
    pub mean: f64,
    /// Share of points with error ≤ 0.25.
    pub within_quarter: f64,
    /// The cumulative curve: (threshold, share of points within it) for thresholds 0, 0.01, …, 0.25.
    pub curve: Vec<(f64, f64)>,
    /// Whether the map was measured against the symmetric flip of the truth (it was closer).
    pub flipped: bool,
}

/// The errors of `map` (source vertex → Y vertex) against `truth` (the same), with distances of
/// Y from `d_y` (n_y × n_y) and Y's surface area. With `symmetry` (Y's symmetry map), a map
/// closer to `symmetry ∘ truth` is measured against that instead and marked `flipped`.
pub fn map_error(
    d_y: &[f32],
    n_y: usize,
    area_y: f64,
    map: &[u32],
    truth: &[u32],
    symmetry: Option<&[u32]>,
) -> Result<MapError, AnalysisError> {
    if map.len() != truth.len() {
        return Err(AnalysisError::Input(format!(
            "a map of {} vertices and a truth of {}",
            map.len(),
            truth.len()
        )));
    }
    check_ids("the truth", truth, n_y)?;
    if let Some(s) = symmetry {
        if s.len() != n_y {
            return Err(AnalysisError::Input(format!(
                "a symmetry of {} vertices for a shape of {n_y}",
                s.len()
            )));
        }
        check_ids("the symmetry", s, n_y)?;
    }
    let points: Vec<u32> = (0..map.len() as u32).collect();
    let flipped: Option<Vec<u32>> =
        symmetry.map(|s| truth.iter().map(|&t| s[t as usize]).collect());
    map_error_at(d_y, n_y, area_y, map, &points, truth, flipped.as_deref())
}

/// The errors of `map` at the source vertices `points` only, whose true images are `truth` (and,
/// for the symmetric ground truth, `flipped_truth`): the form of benchmark ground truth that
/// lists corresponding points (BCICP `.vts`). The whole map counts as flipped when it is closer
/// to the flipped truth on average.
pub fn map_error_at(
    d_y: &[f32],
    n_y: usize,
    area_y: f64,
    map: &[u32],
    points: &[u32],
    truth: &[u32],
    flipped_truth: Option<&[u32]>,
) -> Result<MapError, AnalysisError> {
    if d_y.len() != n_y * n_y {
        return Err(AnalysisError::Input(format!(
            "{} distances for a target of {n_y} vertices ({n_y}² needed)",
            d_y.len()
        )));
    }
    if !(area_y.is_finite() && area_y > 0.0) {
        return Err(AnalysisError::Input(format!(
            "target surface area {area_y}"
        )));
    }
    for (what, list) in [
        ("the truth", Some(truth)),
        ("the flipped truth", flipped_truth),
    ] {
        if let Some(list) = list {
            if list.len() != points.len() {
                return Err(AnalysisError::Input(format!(
                    "{} points and {} entries in {what}",
                    points.len(),
                    list.len()
                )));
            }
            check_ids(what, list, n_y)?;
        }
    }
    check_ids("the map", map, n_y)?;
    check_ids("the points", points, map.len())?;
    let scale = area_y.sqrt();
    let errors = |t: &[u32]| -> Vec<f64> {
        points
            .iter()
            .zip(t)
            .map(|(&p, &q)| d_y[map[p as usize] as usize * n_y + q as usize] as f64 / scale)
            .collect()
    };
    Ok(summarise_errors(errors(truth), flipped_truth.map(errors)))
}

/// A map's [`MapError`] from its per-point errors against the truth and, where known, against
/// the flipped truth (the whole map counts as flipped when that is smaller on average): for
/// errors measured elsewhere, as from distance rows of the truth points at full resolution.
pub fn summarise_errors(direct: Vec<f64>, flipped: Option<Vec<f64>>) -> MapError {
    let mean_of = |e: &[f64]| e.iter().sum::<f64>() / e.len().max(1) as f64;
    let mut per_point = direct;
    let mut is_flipped = false;
    if let Some(alt) = flipped
        && alt.len() == per_point.len()
        && mean_of(&alt) < mean_of(&per_point)
    {
        per_point = alt;
        is_flipped = true;
    }
    let count = per_point.len().max(1) as f64;
    let share = |t: f64| per_point.iter().filter(|&&e| e <= t).count() as f64 / count;
    let curve = (0..=25)
        .map(|i| i as f64 / 100.0)
        .map(|t| (t, share(t)))
        .collect();
    MapError {
        mean: mean_of(&per_point),
        within_quarter: share(0.25),
        curve,
        flipped: is_flipped,
        per_point,
    }
}

/// ROC AUC of `scores` as a detector of `positive`: the probability that a positive item scores
/// above a negative one, ties counting half (the Mann–Whitney U over P·N). None where either
/// class is empty.
pub fn roc_auc(scores: &[f64], positive: &[bool]) -> Option<f64> {
    assert_eq!(scores.len(), positive.len(), "a label per score");
    let pos = positive.iter().filter(|&&p| p).count();
    let neg = positive.len() - pos;
    if pos == 0 || neg == 0 {
        return None;
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    // Sum of the positives' ranks (1-based), tied scores sharing their mean rank.
    let mut rank_sum = 0.0f64;
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && scores[order[j + 1]] == scores[order[i]] {
            j += 1;
        }
        let mean_rank = (i + j) as f64 / 2.0 + 1.0;
        rank_sum += mean_rank * order[i..=j].iter().filter(|&&o| positive[o]).count() as f64;
        i = j + 1;
    }
    let (p, n) = (pos as f64, neg as f64);
    Some((rank_sum - p * (p + 1.0) / 2.0) / (p * n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_maps_score_zero_and_symmetric_flips_are_forgiven_and_counted() {
        // Four points on a line 0-1-2-3 (unit spacing), mirror 0↔3, 1↔2.
        let n = 4;
        let d: Vec<f32> = (0..16)
            .map(|i| ((i / 4) as f32 - (i % 4) as f32).abs())
            .collect();
        let truth = [0u32, 1, 2, 3];
        let sym = [3u32, 2, 1, 0];
        let e = map_error(&d, n, 1.0, &truth, &truth, Some(&sym)).unwrap();
        assert_eq!((e.mean, e.flipped), (0.0, false));
        let e = map_error(&d, n, 1.0, &sym, &truth, Some(&sym)).unwrap();
        assert_eq!((e.mean, e.flipped), (0.0, true));
        let e = map_error(&d, n, 1.0, &sym, &truth, None).unwrap();
        assert_eq!(e.mean, 2.0);
        assert_eq!(e.within_quarter, 0.0);
        // Area 4: errors are divided by √4.
        let e = map_error(&d, n, 4.0, &[1, 1, 2, 3], &truth, None).unwrap();
        assert_eq!(e.per_point, vec![0.5, 0.0, 0.0, 0.0]);
        assert_eq!(e.curve.len(), 26);
    }

    #[test]
    fn roc_auc_counts_ordered_pairs_and_ties_half() {
        let pos = [false, false, true, true];
        assert_eq!(roc_auc(&[0.1, 0.2, 0.3, 0.4], &pos), Some(1.0));
        assert_eq!(roc_auc(&[0.4, 0.3, 0.2, 0.1], &pos), Some(0.0));
        // Of the four (positive, negative) pairs two ordered, one inverted, one tied.
        assert_eq!(roc_auc(&[0.1, 0.3, 0.3, 0.2], &pos), Some(0.625));
        assert_eq!(roc_auc(&[1.0; 4], &pos), Some(0.5));
        assert_eq!(roc_auc(&[0.1, 0.2], &[true, true]), None);
    }
}
