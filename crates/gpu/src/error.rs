//! Errors of the GPU engine.

/// What can go wrong setting up or running the GPU engine.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No Vulkan adapter of the requested kind.
    #[error(
        "no GPU adapter found ({0}); install a Vulkan driver (software: mesa-vulkan-drivers for lavapipe)"
    )]
    NoAdapter(String),
    /// The adapter refused to open a device.
    #[error("could not open a device on {adapter}: {message}")]
    RequestDevice {
        /// The adapter's name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// The device was lost while working (driver reset, watchdog, unplugged).
    #[error("the GPU device was lost: {0}")]
    DeviceLost(String),
    /// The device ran out of memory.
    #[error("the GPU ran out of memory: {0}")]
    OutOfMemory(String),
    /// The job does not fit the device even with the smallest batch.
    #[error("{0}")]
    TooLarge(String),
    /// Any other wgpu error (a validation error is a bug in isoscope: please report it).
    #[error("GPU error: {0}")]
    Wgpu(String),
}

/// Result with [`GpuError`].
pub type Result<T> = std::result::Result<T, GpuError>;
