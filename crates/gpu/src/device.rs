//! Device setup in one place: which adapter, which limits, how much memory a batch may use.

use std::sync::{Arc, Mutex};

use crate::error::{GpuError, Result};

/// Which kind of adapter to open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdapterChoice {
    /// A real GPU when present (discrete first), a software rasteriser (lavapipe) otherwise.
    Any,
    /// Only a real (hardware) GPU.
    Hardware,
    /// Only a software adapter (lavapipe), as in CI.
    Software,
}

/// An opened device with what the engine needs to know about it.
#[derive(Debug, Clone)]
pub struct GpuContext {
    /// The wgpu device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter it was opened on.
    pub info: wgpu::AdapterInfo,
    /// The limits it was opened with (the adapter's own, raised from the defaults).
    pub limits: wgpu::Limits,
    /// The features the device was opened with (subgroup operations where the adapter has them).
    pub features: wgpu::Features,
    /// Bytes the engine may allocate on the device for one batch.
    pub memory_budget: u64,
    failure: Arc<Mutex<Option<GpuError>>>,
}

/// Rank of an adapter type for [`AdapterChoice::Any`]: lower is preferred.
fn rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// Whether an adapter type is a software implementation.
pub fn is_software(t: wgpu::DeviceType) -> bool {
    t == wgpu::DeviceType::Cpu
}

impl GpuContext {
    /// Opens a Vulkan device of the chosen kind, with the adapter's limits.
    ///
    /// The per-batch memory budget is `ISOSCOPE_GPU_MEMORY_MIB` when set; otherwise half the
    /// available host memory for a software adapter (its "device memory" is host memory) and
    /// 2 GiB on a hardware GPU (wgpu does not report device memory; raise it for big GPUs).
    pub fn new(choice: AdapterChoice) -> Result<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN));
        let seen: Vec<String> = adapters
            .iter()
            .map(|a| {
                let i = a.get_info();
                format!("{} ({:?})", i.name, i.device_type)
            })
            .collect();
        let adapter = adapters
            .into_iter()
            .filter(|a| {
                let t = a.get_info().device_type;
                match choice {
                    AdapterChoice::Any => true,
                    AdapterChoice::Hardware => !is_software(t),
                    AdapterChoice::Software => is_software(t),
                }
            })
            .min_by_key(|a| rank(a.get_info().device_type))
            .ok_or_else(|| {
                GpuError::NoAdapter(if seen.is_empty() {
                    "no Vulkan adapter at all".to_string()
                } else {
                    format!("wanted {choice:?}, found {}", seen.join(", "))
                })
            })?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        // Subgroup operations, where the adapter has them, for the lanes kernel.
        let features = adapter.features() & wgpu::Features::SUBGROUP;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("isoscope"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::RequestDevice {
            adapter: info.name.clone(),
            message: e.to_string(),
        })?;
        Ok(Self::wrap(info, limits, device, queue, true))
    }

    /// Wraps a device opened elsewhere (the viewer's, shared with its renderer) so the engine can
    /// run on it; the device's error handlers are left to their owner.
    pub fn from_device(adapter: &wgpu::Adapter, device: wgpu::Device, queue: wgpu::Queue) -> Self {
        let limits = device.limits();
        Self::wrap(adapter.get_info(), limits, device, queue, false)
    }

    fn wrap(
        info: wgpu::AdapterInfo,
        limits: wgpu::Limits,
        device: wgpu::Device,
        queue: wgpu::Queue,
        handlers: bool,
    ) -> Self {
        let failure: Arc<Mutex<Option<GpuError>>> = Arc::new(Mutex::new(None));
        if handlers {
            let f = failure.clone();
            device.set_device_lost_callback(move |reason, msg| {
                let mut slot = f.lock().unwrap_or_else(|p| p.into_inner());
                slot.get_or_insert(GpuError::DeviceLost(format!("{reason:?}: {msg}")));
            });
            let f = failure.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                let err = match &e {
                    wgpu::Error::OutOfMemory { .. } => GpuError::OutOfMemory(e.to_string()),
                    _ => GpuError::Wgpu(e.to_string()),
                };
                let mut slot = f.lock().unwrap_or_else(|p| p.into_inner());
                slot.get_or_insert(err);
            }));
        }
        let memory_budget = std::env::var("ISOSCOPE_GPU_MEMORY_MIB")
            .ok()
            .and_then(|s| s.trim().parse::<u64>().ok())
            .map(|mib| mib << 20)
            .unwrap_or_else(|| {
                if is_software(info.device_type) {
                    host_available_bytes().map_or(1 << 30, |b| b / 2)
                } else {
                    2 << 30
                }
            });
        tracing::info!(
            adapter = %info.name,
            kind = ?info.device_type,
            driver = %info.driver,
            max_binding_mib = limits.max_storage_buffer_binding_size >> 20,
            max_buffer_mib = limits.max_buffer_size >> 20,
            budget_mib = memory_budget >> 20,
            "GPU device opened"
        );
        let features = device.features();
        GpuContext {
            device,
            queue,
            info,
            limits,
            features,
            memory_budget,
            failure,
        }
    }

    /// Whether this is a software adapter (lavapipe).
    pub fn is_software(&self) -> bool {
        is_software(self.info.device_type)
    }

    /// One line naming the adapter, its kind and driver.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {}, {})",
            self.info.name, self.info.device_type, self.info.driver, self.info.driver_info
        )
    }

    /// The first device failure (loss, out of memory, other error) recorded so far, taken.
    pub fn take_failure(&self) -> Option<GpuError> {
        self.failure
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
    }
}

/// `MemAvailable` of /proc/meminfo, where there is one.
fn host_available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
