//! Device setup: a headless wgpu instance (no window, no surface), the first adapter the
//! platform offers (Vulkan on Linux: an NVIDIA/AMD/Intel GPU, or Mesa's lavapipe, a
//! software Vulkan driver shown as `llvmpipe`), and a device with the adapter's own limits
//! (large frames need more than WebGPU's defaults).

use crate::error::{Error, Result};

/// An open device and its queue.
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter says about itself (name, backend, driver).
    pub info: wgpu::AdapterInfo,
    /// The limits the device was opened with (the adapter's).
    pub limits: wgpu::Limits,
}

impl Gpu {
    /// Opens the first adapter of the Vulkan, Metal or DX12 backends (`WGPU_BACKEND`, for
    /// example `vulkan`, overrides the list), preferring a discrete GPU.
    ///
    /// # Errors
    ///
    /// [`Error::NoAdapter`] when there is no adapter (no Vulkan driver installed: on Debian
    /// `apt-get install mesa-vulkan-drivers` gives lavapipe); [`Error::Gpu`] when the
    /// device cannot be opened.
    pub fn open() -> Result<Gpu> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::PRIMARY.with_env();
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| {
            Error::NoAdapter(format!(
                "{e} (backends {:?}; on Linux install a Vulkan driver, e.g. Debian's \
                 mesa-vulkan-drivers for the lavapipe software device)",
                desc_backends()
            ))
        })?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("rsm-gpu"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..wgpu::DeviceDescriptor::default()
        }))
        .map_err(|e| Error::Gpu(format!("cannot open {}: {e}", info.name)))?;
        Ok(Gpu {
            device,
            queue,
            info,
            limits,
        })
    }

    /// One line naming the adapter: `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu, llvmpipe Mesa 22.3.6)`.
    pub fn describe(&self) -> String {
        let i = &self.info;
        format!(
            "{} ({:?}, {:?}, {} {})",
            i.name, i.backend, i.device_type, i.driver, i.driver_info
        )
    }
}

fn desc_backends() -> wgpu::Backends {
    wgpu::Backends::PRIMARY.with_env()
}
