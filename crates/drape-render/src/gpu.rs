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
    /// Reading a rendered image back failed (typically: the device was lost).
    #[error("reading the rendered image back from the GPU failed: {0}")]
    Readback(String),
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

/// Notices when a wgpu device is lost (driver reset, GPU removed, `destroy`), so that the app
/// can stop drawing, say why and exit instead of hanging or drawing on a dead device.
/// Cloning shares the same watch.
#[derive(Clone, Debug, Default)]
pub struct DeviceWatch {
    lost: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    device: std::sync::Arc<std::sync::Mutex<Option<wgpu::Device>>>,
}

impl DeviceWatch {
    /// Starts watching `device` (replacing any earlier lost-device callback on it).
    pub fn arm(&self, device: &wgpu::Device) {
        if let Ok(mut slot) = self.device.lock() {
            *slot = Some(device.clone());
        }
        let lost = self.lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            let why = match reason {
                wgpu::DeviceLostReason::Destroyed => "the device was destroyed",
                wgpu::DeviceLostReason::Unknown => "the driver reported it lost",
            };
            let text = if message.is_empty() { why.to_string() } else { format!("{why}: {message}") };
            if let Ok(mut slot) = lost.lock() {
                slot.get_or_insert(text);
            }
        });
    }

    /// Why the device was lost, once it has been and wgpu has said so.
    pub fn lost(&self) -> Option<String> {
        self.lost.lock().ok().and_then(|slot| slot.clone())
    }

    /// Lets wgpu deliver a pending loss (it reports one only while the device is polled),
    /// then answers as [`DeviceWatch::lost`]. Never blocks.
    pub fn check(&self) -> Option<String> {
        if let Ok(slot) = self.device.lock()
            && let Some(device) = slot.as_ref()
        {
            let _ = device.poll(wgpu::PollType::Poll);
        }
        self.lost()
    }
}
