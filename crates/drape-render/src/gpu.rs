//! A headless GPU device for offscreen rendering (any adapter wgpu finds, software included).

/// Device and queue with the adapter's description.
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter is (name, backend), for messages.
    pub adapter: String,
}

/// No usable GPU or software adapter.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter at all.
    #[error("no graphics adapter found: {0} (on Linux without a GPU, install Mesa: `apt-get install mesa-vulkan-drivers`)")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the graphics adapter {adapter} refused a device: {message}")]
    NoDevice {
        /// Adapter description.
        adapter: String,
        /// Cause.
        message: String,
    },
}

impl Gpu {
    /// Opens the default adapter (honouring `WGPU_BACKEND` and friends) without a window.
    pub fn headless() -> Result<Gpu, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let name = format!("{} ({:?})", info.name, info.backend);
        let limits = wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits());
        let descriptor = wgpu::DeviceDescriptor { label: Some("drape offscreen"), required_limits: limits, ..Default::default() };
        let (device, queue) = pollster::block_on(adapter.request_device(&descriptor))
            .map_err(|e| GpuError::NoDevice { adapter: name.clone(), message: e.to_string() })?;
        Ok(Gpu { device, queue, adapter: name })
    }
}
