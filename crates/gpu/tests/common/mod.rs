//! Shared by the GPU tests: the device, or a skip — a failure where a device is required.

use isoscope_gpu::{AdapterChoice, GpuContext};

/// Whether a missing adapter must fail the test (CI, where lavapipe is installed).
pub fn adapter_required() -> bool {
    let set = |k: &str| std::env::var(k).is_ok_and(|v| !v.is_empty() && v != "0" && v != "false");
    set("CI") || set("ISOSCOPE_REQUIRE_GPU")
}

/// A device for tests (any adapter: lavapipe in CI), or `None` with a message when there is
/// none and none is required.
pub fn context() -> Option<GpuContext> {
    match GpuContext::new(AdapterChoice::Any) {
        Ok(ctx) => {
            eprintln!("GPU tests on {}", ctx.describe());
            Some(ctx)
        }
        Err(e) if !adapter_required() => {
            eprintln!(
                "SKIPPED: no GPU adapter ({e}); set CI=1 or ISOSCOPE_REQUIRE_GPU=1 to fail instead"
            );
            None
        }
        Err(e) => panic!("no GPU adapter but one is required (CI / ISOSCOPE_REQUIRE_GPU): {e}"),
    }
}
