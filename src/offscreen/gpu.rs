//! A headless wgpu device and a render target that reads back to memory.

use crate::render::renderer::SCENE_FORMAT;
use crate::render::{Backend, Renderer, Scene};

/// An RGBA8 image (sRGB-encoded), row-major, tightly packed.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Frame {
    pub fn to_image(&self) -> Option<image::RgbaImage> {
        image::RgbaImage::from_raw(self.width, self.height, self.rgba.clone())
    }
}

/// A device without a window.
pub struct Gpu {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
}

impl Gpu {
    /// Finds an adapter (hardware first, else software) and opens a device. On failure the
    /// message says which package provides a software adapter.
    pub fn new() -> Result<Self, String> {
        pollster::block_on(async {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            if wgpu::Backends::from_env().is_none() {
                desc.backends = wgpu::Backends::PRIMARY | wgpu::Backends::GL;
            }
            let instance = wgpu::Instance::new(desc);
            // A hardware adapter if there is one, else whatever software adapter is installed.
            let mut last_error = String::new();
            let mut found = None;
            for (power_preference, force_fallback_adapter) in
                [(wgpu::PowerPreference::HighPerformance, false), (wgpu::PowerPreference::LowPower, true)]
            {
                let options = wgpu::RequestAdapterOptions {
                    power_preference,
                    force_fallback_adapter,
                    compatible_surface: None,
                    apply_limit_buckets: false,
                };
                match instance.request_adapter(&options).await {
                    Ok(a) => {
                        found = Some(a);
                        break;
                    }
                    Err(e) => last_error = e.to_string(),
                }
            }
            let adapter = found.ok_or_else(|| {
                format!(
                    "no graphics adapter found ({last_error}). On a machine without a GPU install Mesa's \
                     software Vulkan driver: `apt-get install mesa-vulkan-drivers` (Debian/Ubuntu), \
                     or the EGL/GL software renderer `libegl-mesa0`"
                )
            })?;
            let (device, queue) = adapter
                .request_device(&wgpu::DeviceDescriptor {
                    label: Some("lagrange-lab offscreen"),
                    required_limits: wgpu::Limits::downlevel_webgl2_defaults()
                        .using_resolution(adapter.limits()),
                    ..Default::default()
                })
                .await
                .map_err(|e| format!("cannot open the graphics device: {e}"))?;
            Ok(Self { adapter, device, queue })
        })
    }

    pub fn backend(&self) -> Backend {
        Backend::from_wgpu(self.adapter.get_info().backend)
    }

    /// Adapter name and backend, for messages.
    pub fn describe(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?})", info.name, info.backend)
    }
}

/// A render target of fixed size with a readback buffer.
pub struct Offscreen {
    pub gpu: Gpu,
    width: u32,
    height: u32,
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
    renderer: Renderer,
    /// Draws egui's output, with the 3D renderer in its callback resources.
    egui: Option<egui_wgpu::Renderer>,
}

impl Offscreen {
    pub fn new(gpu: Gpu, width: u32, height: u32) -> Result<Self, String> {
        let max = gpu.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(format!("--width and --height must be in [1, {max}] px, got {width} x {height}"));
        }
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: SCENE_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let padded_row =
            (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded_row) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let renderer = Renderer::new(&gpu.device, None);
        Ok(Self { gpu, width, height, texture, view, readback, padded_row, renderer, egui: None })
    }

    /// Renders a scene and reads it back.
    pub fn render_scene(&mut self, scene: &Scene) -> Result<Frame, String> {
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("snapshot") });
        self.renderer.render(
            &self.gpu.device,
            &self.gpu.queue,
            &mut encoder,
            &self.view,
            [self.width, self.height],
            scene,
        );
        self.read_back(encoder)
    }

    /// Renders what `draw` puts into a full-size `egui::Ui` (the app's panels and 3D view, say),
    /// at one pixel per point. `ctx` is the caller's, with its fonts and theme; paint callbacks
    /// for the 3D view find a [`Renderer`] in the callback resources.
    pub fn render_ui(
        &mut self,
        ctx: &egui::Context,
        mut draw: impl FnMut(&mut egui::Ui),
    ) -> Result<Frame, String> {
        let device = &self.gpu.device;
        let egui_renderer = self.egui.get_or_insert_with(|| {
            let mut r = egui_wgpu::Renderer::new(device, SCENE_FORMAT, egui_wgpu::RendererOptions::default());
            r.callback_resources.insert(Renderer::new(device, Some(SCENE_FORMAT)));
            r
        });
        let screen =
            egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(self.width as f32, self.height as f32));
        let mut output = None;
        // A few passes: egui sizes panels and text from the previous pass. Textures are
        // uploaded after every pass, or the font atlas of the first one is lost.
        for _ in 0..5 {
            let raw = egui::RawInput { screen_rect: Some(screen), ..Default::default() };
            let mut out = ctx.run_ui(raw, &mut draw);
            for (id, deltas) in &out.textures_delta.set {
                for delta in deltas {
                    egui_renderer.update_texture(device, &self.gpu.queue, *id, delta);
                }
            }
            for id in &out.textures_delta.free {
                egui_renderer.free_texture(id);
            }
            // Applied above; tell epaint so.
            out.textures_delta.clear();
            output = Some(out);
        }
        let Some(out) = output else { return Err("no egui output".into()) };
        let primitives = ctx.tessellate(out.shapes, out.pixels_per_point);
        let descriptor = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.width, self.height],
            pixels_per_point: out.pixels_per_point,
        };
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("snapshot ui") });
        let mut buffers =
            egui_renderer.update_buffers(device, &self.gpu.queue, &mut encoder, &primitives, &descriptor);
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &self.view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            egui_renderer.render(&mut pass, &primitives, &descriptor);
        }
        self.gpu.queue.submit(buffers.drain(..));
        self.read_back(encoder)
    }

    fn read_back(&self, mut encoder: wgpu::CommandEncoder) -> Result<Frame, String> {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d { width: self.width, height: self.height, depth_or_array_layers: 1 },
        );
        self.gpu.queue.submit([encoder.finish()]);
        let slice = self.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| format!("GPU wait failed: {e}"))?;
        rx.recv().map_err(|e| e.to_string())?.map_err(|e| format!("readback failed: {e}"))?;
        let mut rgba = Vec::with_capacity((self.width * self.height * 4) as usize);
        {
            let data = slice.get_mapped_range().map_err(|e| format!("readback failed: {e}"))?;
            for row in data.chunks(self.padded_row as usize).take(self.height as usize) {
                rgba.extend_from_slice(&row[..(self.width * 4) as usize]);
            }
        }
        self.readback.unmap();
        Ok(Frame { width: self.width, height: self.height, rgba })
    }
}
