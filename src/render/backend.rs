//! Which graphics backend draws: reported by the app and the page's test hook.

/// A wgpu backend, as the app names it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// No GPU (UI tests).
    #[default]
    None,
    WebGpu,
    WebGl2,
    Vulkan,
    Gl,
    Metal,
    Dx12,
}

impl Backend {
    pub fn from_wgpu(b: wgpu::Backend) -> Self {
        match b {
            wgpu::Backend::BrowserWebGpu => Self::WebGpu,
            wgpu::Backend::Gl if cfg!(target_arch = "wasm32") => Self::WebGl2,
            wgpu::Backend::Gl => Self::Gl,
            wgpu::Backend::Vulkan => Self::Vulkan,
            wgpu::Backend::Metal => Self::Metal,
            wgpu::Backend::Dx12 => Self::Dx12,
            _ => Self::None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::WebGpu => "webgpu",
            Self::WebGl2 => "webgl2",
            Self::Vulkan => "vulkan",
            Self::Gl => "gl",
            Self::Metal => "metal",
            Self::Dx12 => "dx12",
        }
    }
}
