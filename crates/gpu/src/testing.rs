//! For test suites: the device, or a skip with a message — a failure where a device is required
//! (CI, where lavapipe is installed), so a GPU test never passes silently without a GPU.

use crate::device::{AdapterChoice, GpuContext};

/// Whether a missing adapter must fail the test: `CI` or `ISOSCOPE_REQUIRE_GPU` set (not "0"/"false").
pub fn adapter_required() -> bool {
    let set = |k: &str| std::env::var(k).is_ok_and(|v| !v.is_empty() && v != "0" && v != "false");
    set("CI") || set("ISOSCOPE_REQUIRE_GPU")
}

/// A device for a test (any adapter: lavapipe in CI), or `None` after printing why when there is
/// none and none is required. Panics when one is required and none opens.
pub fn context() -> Option<GpuContext> {
    match GpuContext::new(AdapterChoice::Any) {
        Ok(ctx) => {
            eprintln!("GPU test on {}", ctx.describe());
            Some(ctx)
        }
        Err(e) if !adapter_required() => {
            eprintln!(
                "SKIPPED: no GPU adapter ({e}); set CI=1 or ISOSCOPE_REQUIRE_GPU=1 to fail instead"
            );
            None
        }
        Err(e) => panic!("no GPU adapter, but one is required (CI / ISOSCOPE_REQUIRE_GPU): {e}"),
    }
}
