//! The wgpu device: any real GPU, else a software adapter (lavapipe, llvmpipe), with an override.

/// Why no device could be had, with what to install.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no graphics adapter found ({0}). Install a software renderer: Debian packages mesa-vulkan-drivers and libvulkan1 (Vulkan lavapipe) or libegl1, libegl-mesa0 and libgl1-mesa-dri (GL llvmpipe); KERATOPLAN_ADAPTER=software|hardware|vulkan|gl picks one"
    )]
    NoAdapter(String),
    #[error("the adapter {adapter} refused a device: {message}")]
    Device { adapter: String, message: String },
    #[error("KERATOPLAN_ADAPTER={0} is not one of software, hardware, vulkan, gl")]
    BadOverride(String),
    #[error("GPU read-back failed: {0}")]
    Readback(String),
}

/// A device and queue with a description of the adapter (shown on every picture's label).
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: String,
}

impl Gpu {
    /// The first adapter that works: hardware first, then software; `KERATOPLAN_ADAPTER` overrides.
    pub fn new() -> Result<Self, GpuError> {
        let choice = std::env::var("KERATOPLAN_ADAPTER").unwrap_or_default().to_ascii_lowercase();
        let (backends, tries): (wgpu::Backends, Vec<bool>) = match choice.as_str() {
            "" => (wgpu::Backends::VULKAN | wgpu::Backends::GL, vec![false, true]),
            "hardware" => (wgpu::Backends::VULKAN | wgpu::Backends::GL, vec![false]),
            "software" => (wgpu::Backends::VULKAN | wgpu::Backends::GL, vec![true]),
            "vulkan" => (wgpu::Backends::VULKAN, vec![false, true]),
            "gl" => (wgpu::Backends::GL, vec![false, true]),
            other => return Err(GpuError::BadOverride(other.into())),
        };
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
        descriptor.backends = backends;
        let instance = wgpu::Instance::new(descriptor);
        let mut last = String::from("none enumerated");
        for force_fallback_adapter in tries {
            let options = wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter,
                compatible_surface: None,
                ..Default::default()
            };
            let adapter = match pollster::block_on(instance.request_adapter(&options)) {
                Ok(a) => a,
                Err(e) => {
                    last = e.to_string();
                    continue;
                }
            };
            let info = adapter.get_info();
            let name = format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type);
            let descriptor = wgpu::DeviceDescriptor {
                label: Some("keratoplan"),
                required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
                ..wgpu::DeviceDescriptor::default()
            };
            match pollster::block_on(adapter.request_device(&descriptor)) {
                Ok((device, queue)) => return Ok(Gpu { device, queue, adapter: name }),
                Err(e) => last = format!("{name}: {e}"),
            }
        }
        Err(GpuError::NoAdapter(last))
    }
}
