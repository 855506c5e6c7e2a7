//! How a caller follows a long analysis and stops it: each stage is reported as it begins, and
//! a cancel request is honoured between stages (the viewer's Cancel button, Python's Ctrl-C).

use std::sync::atomic::{AtomicBool, Ordering};

/// Stage reports and cancel requests of a running analysis.
pub trait Control: Sync {
    /// A stage named as in `crate::stages::Stages` begins.
    fn stage(&self, _name: &str) {}
    /// The stage that just began has `total` steps (rows of a distance matrix, say).
    fn steps(&self, _total: u64) {}
    /// `done` more steps of the current stage are finished (called from worker threads).
    fn advance(&self, _done: u64) {}
    /// Whether the caller asked the analysis to stop.
    fn cancelled(&self) -> bool {
        false
    }
    /// Err once the caller asked the analysis to stop.
    fn check(&self) -> Result<(), Cancelled> {
        if self.cancelled() {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }
}

/// No reports, never cancelled: the control of [`crate::correspond`] and
/// [`crate::symmetry_map`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Unattended;

impl Control for Unattended {}

/// A flag set from another thread cancels.
impl Control for AtomicBool {
    fn cancelled(&self) -> bool {
        self.load(Ordering::Relaxed)
    }
}

/// Another control's cancel requests without its reports: for work done beside the reported
/// work (a second shape's distances while the first's show their progress).
pub struct CancelOnly<'a>(pub &'a dyn Control);

impl Control for CancelOnly<'_> {
    fn cancelled(&self) -> bool {
        self.0.cancelled()
    }
}

/// The analysis stopped because its caller asked it to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("analysis cancelled")]
pub struct Cancelled;
