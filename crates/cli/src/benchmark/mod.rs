//! `isoscope benchmark`: correspondence (and optionally symmetry) over a list of shape pairs
//! with the standard protocol — per-pair geodesic errors on the ground-truth points, flips
//! counted and forgiven — resumable, with cached distance matrices, CSV, JSON, plots and an
//! HTML report.

pub mod pairs;
pub mod plots;
pub mod report;
pub mod results;
pub mod split;
