//! The egui paint callback that puts a [`Scene`] on screen: `prepare` renders it into the
//! renderer's texture, `paint` copies that into egui's pass. Per-frame data only: the long-lived
//! [`Renderer`] sits in egui-wgpu's callback resources.

use super::renderer::Renderer;
use super::scene::Scene;

pub struct SceneCallback {
    pub scene: Scene,
    /// Size of the view in physical pixels.
    pub size_px: [u32; 2],
}

impl egui_wgpu::CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(renderer) = resources.get_mut::<Renderer>() {
            renderer.render_for_blit(device, queue, encoder, self.size_px, &self.scene);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(renderer) = resources.get::<Renderer>() {
            renderer.blit(pass);
        }
    }
}
