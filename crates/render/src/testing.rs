//! For test suites: a headless renderer, or a skip with a message — a failure where an adapter is
//! required (CI, where lavapipe is installed; the same rule as `isoscope_gpu::testing`).

use crate::Headless;

/// A headless renderer for a test, or `None` after printing why when no adapter opens and none
/// is required. Panics when one is required and none opens.
pub fn headless() -> Option<Headless> {
    match Headless::new() {
        Ok(h) => {
            eprintln!(
                "rendering on {} ({:?})",
                h.adapter.name, h.adapter.device_type
            );
            Some(h)
        }
        Err(e) if !isoscope_gpu::testing::adapter_required() => {
            eprintln!("SKIPPED: {e}; set CI=1 or ISOSCOPE_REQUIRE_GPU=1 to fail instead");
            None
        }
        Err(e) => panic!("an adapter is required (CI / ISOSCOPE_REQUIRE_GPU): {e}"),
    }
}
