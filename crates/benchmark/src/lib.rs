//! Benchmarks over a BCICP-style pair list: the correspondence (and optionally the symmetry map)
//! of every pair, evaluated against the ground truth with flips counted and forgiven — split
//! into units of work so that the CLI runs them on its thread pool and `isoscope.cluster` runs
//! them as Ray tasks, with the same rows, summary, plots and report.
//!
//! A run: [`Plan::new`] reads the list, checks every input, keeps the rows of an earlier run
//! whose key still holds ([`RunKey`]) and lists what is left; each unit is a [`Job`] call —
//! [`Job::shape`] (a shape's D_g and spectrum, cached under its content key), [`Job::pair`] and
//! [`Job::symmetry`] (one row each); a [`Recorder`] appends each row as it comes and
//! [`Recorder::finish`] writes `summary.json`, the plots and the report.

pub mod error;
pub mod pairs;
pub mod plots;
pub mod report;
pub mod results;
pub mod run;
pub mod split;
pub mod summary;
mod units;

pub use error::{Error, Result};
pub use results::Row;
pub use run::{Failure, GroundTruth, Options, Plan, Recorder, RunKey, Settings};
pub use summary::{Summary, Timings};
pub use units::{Job, Loaded, ShapeTimes};
