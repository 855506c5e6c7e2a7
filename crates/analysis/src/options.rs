//! The options of each analysis as a user sets them — [`CorrespondenceOptions`] and
//! [`SymmetryOptions`], each with only the fields its algorithm reads, (de)serialisable as JSON
//! (`isoscope … --config options.json`) — and their translation into the sign search's internal
//! settings ([`SearchOptions`]).

use serde::{Deserialize, Serialize};

use crate::balance::BalanceOptions;
use crate::ball_area::BallWeights;
use crate::coverage::CoverageOptions;
use crate::distance_refine::DistanceRefineOptions;
use crate::lift::MultiresolutionOptions;
use crate::local_refine::LocalRefineOptions;
use crate::refine::SearchOptions;
use crate::zoomout::ZoomOutOptions;

/// Settings of the correspondence X → Y ([`crate::correspond`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CorrespondenceOptions {
    /// Eigenvectors of the sign search (the paper's k0 ≤ 20).
    pub k0: usize,
    /// How many of them take both signs (2^free patterns are scored).
    pub free: usize,
    /// Vertex pairs sampled to score a pattern.
    pub sample_pairs: usize,
    /// Functional-map refinement rounds per basis size.
    pub rounds: usize,
    /// Patterns given a first refinement round.
    pub candidates: usize,
    /// The best of those refined to the end; the least distorted result wins.
    pub finalists: usize,
    /// Where the meshes are given, repair the patches of the map that reverse the orientation.
    pub orientation: bool,
    /// The refinement by geodesic distances to anchors ([`crate::distance_refine`]).
    pub distances: DistanceRefineOptions,
    /// Filling the parts of Y the map leaves uncovered ([`crate::coverage`]).
    pub coverage: CoverageOptions,
    /// The local refinement (`crate::local_refine`).
    pub local: LocalRefineOptions,
    /// The balanced refinement (`crate::balance`).
    pub balance: BalanceOptions,
    /// The last step, with the meshes: ZoomOut in their Laplace–Beltrami eigenbases
    /// ([`crate::zoomout`]).
    pub zoomout: ZoomOutOptions,
    /// The sign search run from Y to X as well, its best map inverted and sharpened beside the
    /// finalists.
    pub reverse: bool,
    /// The reverse search's candidates refined to the end before its best is inverted.
    pub reverse_finalists: usize,
    /// Local geometry (geodesic ball areas) in the scores and the refinement.
    pub balls: BallWeights,
    /// Shapes above a size are analysed on a decimation and the map lifted to every vertex
    /// (the facade's `isoscope::correspond`; this crate's `correspond` takes what it is given).
    pub multiresolution: MultiresolutionOptions,
}

impl Default for CorrespondenceOptions {
    fn default() -> Self {
        let s = SearchOptions::default();
        CorrespondenceOptions {
            k0: s.k0,
            free: s.free,
            sample_pairs: s.sample_pairs,
            rounds: s.rounds,
            candidates: s.candidates,
            finalists: s.finalists,
            orientation: s.orientation,
            distances: s.distances,
            coverage: s.coverage,
            local: s.local,
            balance: s.balance,
            zoomout: s.zoomout,
            reverse: s.reverse,
            reverse_finalists: s.reverse_finalists,
            balls: s.balls,
            multiresolution: MultiresolutionOptions::default(),
        }
    }
}

impl CorrespondenceOptions {
    /// The sign search's settings for these options.
    pub fn search(&self) -> SearchOptions {
        SearchOptions {
            k0: self.k0,
            free: self.free,
            sample_pairs: self.sample_pairs,
            rounds: self.rounds,
            candidates: self.candidates,
            finalists: self.finalists,
            coarse_search: None,
            partial_search: None,
            involution: false,
            orientation: self.orientation,
            distances: self.distances,
            coverage: self.coverage,
            local: self.local,
            balance: self.balance,
            zoomout: self.zoomout,
            reverse: self.reverse,
            reverse_finalists: self.reverse_finalists,
            balls: self.balls,
        }
    }
}

/// Settings of the intrinsic symmetry map ([`crate::symmetry_map`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SymmetryOptions {
    /// Eigenvectors of the main sign search.
    pub k0: usize,
    /// How many of them take both signs.
    pub free: usize,
    /// Vertex pairs sampled to score a pattern.
    pub sample_pairs: usize,
    /// Functional-map refinement rounds per basis size.
    pub rounds: usize,
    /// Patterns given a first refinement round.
    pub candidates: usize,
    /// The best of those refined to the end.
    pub finalists: usize,
    /// A second sign search on fewer eigenvectors, (k0, free); None: not run.
    pub coarse_search: Option<(usize, usize)>,
    /// A third search on this many eigenvectors, each but the first +1, −1 or left out; None:
    /// not run.
    pub partial_search: Option<usize>,
    /// Refine the map as an order-2 symmetry (each C projected onto the nearest orthogonal
    /// involution).
    pub involution: bool,
    /// Where the mesh is given, prefer maps that reverse its orientation, as a reflection does.
    pub orientation: bool,
    /// The last, local refinement.
    pub local: LocalRefineOptions,
    /// Local geometry (geodesic ball areas) in the scores and the refinement.
    pub balls: BallWeights,
    /// Shapes above a size are analysed on a decimation and the map lifted to every vertex
    /// (the facade's `isoscope::symmetry`).
    pub multiresolution: MultiresolutionOptions,
}

impl Default for SymmetryOptions {
    fn default() -> Self {
        SymmetryOptions::from_search(&SearchOptions::for_symmetry())
    }
}

impl SymmetryOptions {
    /// The symmetry options of `s` (its correspondence-only fields dropped).
    pub(crate) fn from_search(s: &SearchOptions) -> Self {
        SymmetryOptions {
            k0: s.k0,
            free: s.free,
            sample_pairs: s.sample_pairs,
            rounds: s.rounds,
            candidates: s.candidates,
            finalists: s.finalists,
            coarse_search: s.coarse_search,
            partial_search: s.partial_search,
            involution: s.involution,
            orientation: s.orientation,
            local: s.local,
            balls: s.balls,
            multiresolution: MultiresolutionOptions::default(),
        }
    }

    /// The defaults of a symmetry map (three searches, involutions, no orientation preference).
    pub fn for_symmetry() -> Self {
        SymmetryOptions::default()
    }

    /// The sign search's settings for these options.
    pub fn search(&self) -> SearchOptions {
        SearchOptions {
            k0: self.k0,
            free: self.free,
            sample_pairs: self.sample_pairs,
            rounds: self.rounds,
            candidates: self.candidates,
            finalists: self.finalists,
            coarse_search: self.coarse_search,
            partial_search: self.partial_search,
            involution: self.involution,
            orientation: self.orientation,
            local: self.local,
            balls: self.balls,
            ..SearchOptions::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_options_translate_to_the_search_they_were_taken_from() {
        assert_eq!(
            CorrespondenceOptions::default().search(),
            SearchOptions::default()
        );
        assert_eq!(
            SymmetryOptions::default().search(),
            SearchOptions::for_symmetry()
        );
    }

    #[test]
    fn json_round_trips_partial_files_fill_in_defaults_and_unknown_fields_are_refused() {
        let c = CorrespondenceOptions::default();
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(
            serde_json::from_str::<CorrespondenceOptions>(&json).unwrap(),
            c
        );
        let partial: CorrespondenceOptions =
            serde_json::from_str(r#"{"k0": 8, "local": {"anchors": 256}}"#).unwrap();
        assert_eq!(partial.k0, 8);
        assert_eq!(partial.local.anchors, 256);
        assert_eq!(partial.local.nearest, c.local.nearest);
        assert_eq!(partial.free, c.free);
        let e = serde_json::from_str::<SymmetryOptions>(r#"{"distances": {"anchors": 64}}"#)
            .unwrap_err();
        assert!(e.to_string().contains("unknown field `distances`"), "{e}");
    }
}
