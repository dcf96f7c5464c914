//! The wgpu renderer: long-lived pipelines, meshes and buffers created once; each frame only
//! uploads the instances and globals of a [`Scene`] and records one render pass into a
//! `&wgpu::TextureView`. The app reaches it through an egui paint callback; offscreen
//! snapshots call [`Renderer::render`] directly.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt as _;

use super::mesh::{MeshData, Vertex, unit_box, unit_cone, unit_cylinder, unit_sphere};
use super::scene::{Scene, Shape, normal_matrix};

/// Format of every scene target: plain 8-bit RGBA holding sRGB-encoded values (the shaders
/// encode), so PNG files and the egui blit take the bytes as they are.
pub const SCENE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Multisample count for antialiasing.
pub const MSAA_SAMPLES: u32 = 4;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Globals {
    clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    light_dir: [f32; 4],
    ground: [f32; 4],
    ground_center: [f32; 4],
    ground_color: [f32; 4],
    background: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct InstanceRaw {
    world_from_local: [[f32; 4]; 4],
    normal_from_local: [[f32; 4]; 3],
    color: [f32; 4],
}

struct Mesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// Per-size textures: the multisampled colour and depth buffers, and (for the app) the
/// resolved texture the blit samples.
struct Targets {
    size: [u32; 2],
    msaa: wgpu::TextureView,
    depth: wgpu::TextureView,
    resolved: Option<(wgpu::TextureView, wgpu::BindGroup)>,
}

struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

/// A draw: which mesh, which pass, which instances.
#[derive(Clone, Copy, Debug)]
struct Batch {
    shape: Shape,
    transparent: bool,
    start: u32,
    end: u32,
}

pub struct Renderer {
    opaque: wgpu::RenderPipeline,
    transparent: wgpu::RenderPipeline,
    ground: wgpu::RenderPipeline,
    meshes: Vec<Mesh>,
    globals: wgpu::Buffer,
    globals_bind: wgpu::BindGroup,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    staging: Vec<InstanceRaw>,
    batches: Vec<Batch>,
    targets: Option<Targets>,
    blit: Option<Blit>,
}

fn instance_layout() -> wgpu::VertexBufferLayout<'static> {
    const ATTRIBUTES: [wgpu::VertexAttribute; 8] = wgpu::vertex_attr_array![
        2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4,
        6 => Float32x4, 7 => Float32x4, 8 => Float32x4, 9 => Float32x4,
    ];
    wgpu::VertexBufferLayout {
        array_stride: size_of::<InstanceRaw>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &ATTRIBUTES,
    }
}

fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
    const ATTRIBUTES: [wgpu::VertexAttribute; 2] = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
    wgpu::VertexBufferLayout {
        array_stride: size_of::<Vertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &ATTRIBUTES,
    }
}

impl Renderer {
    /// Creates pipelines and meshes. `blit_format`: the format of egui's render target when the
    /// scene is shown inside egui (`None` for offscreen use only).
    pub fn new(device: &wgpu::Device, blit_format: Option<wgpu::TextureFormat>) -> Self {
        let mesh_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mesh.wgsl"),
            source: wgpu::ShaderSource::Wgsl(
                concat!(include_str!("../../shaders/common.wgsl"), include_str!("../../shaders/mesh.wgsl"))
                    .into(),
            ),
        });
        let ground_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("ground.wgsl"),
            source: wgpu::ShaderSource::Wgsl(
                concat!(include_str!("../../shaders/common.wgsl"), include_str!("../../shaders/ground.wgsl"))
                    .into(),
            ),
        });
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&globals_layout)],
            immediate_size: 0,
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let globals_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &globals_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() }],
        });

        let mesh_pipeline = |transparent: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(if transparent { "mesh transparent" } else { "mesh opaque" }),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &mesh_shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout()), Some(instance_layout())],
                },
                primitive: wgpu::PrimitiveState {
                    // Transparent shapes show their inside too (a disc seen edge-on, a trail).
                    cull_mode: if transparent { None } else { Some(wgpu::Face::Back) },
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(!transparent),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState { count: MSAA_SAMPLES, ..Default::default() },
                fragment: Some(wgpu::FragmentState {
                    module: &mesh_shader,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: SCENE_FORMAT,
                        blend: Some(if transparent {
                            wgpu::BlendState::ALPHA_BLENDING
                        } else {
                            wgpu::BlendState::REPLACE
                        }),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let opaque = mesh_pipeline(false);
        let transparent = mesh_pipeline(true);
        let ground = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("ground"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &ground_shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState { count: MSAA_SAMPLES, ..Default::default() },
            fragment: Some(wgpu::FragmentState {
                module: &ground_shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(SCENE_FORMAT.into())],
            }),
            multiview_mask: None,
            cache: None,
        });

        let upload = |data: MeshData| Mesh {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("mesh vertices"),
                contents: bytemuck::cast_slice(&data.vertices),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("mesh indices"),
                contents: bytemuck::cast_slice(&data.indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            index_count: data.indices.len() as u32,
        };
        // In `Shape` order.
        let meshes =
            vec![upload(unit_box()), upload(unit_cylinder()), upload(unit_sphere()), upload(unit_cone())];

        let instance_capacity = 1024;
        let instances = Self::instance_buffer(device, instance_capacity);
        let blit = blit_format.map(|format| Self::blit_pipeline(device, format));
        Self {
            opaque,
            transparent,
            ground,
            meshes,
            globals,
            globals_bind,
            instances,
            instance_capacity,
            staging: Vec::new(),
            batches: Vec::new(),
            targets: None,
            blit,
        }
    }

    fn instance_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("instances"),
            size: (capacity * size_of::<InstanceRaw>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    fn blit_pipeline(device: &wgpu::Device, format: wgpu::TextureFormat) -> Blit {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/blit.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("blit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            // egui's own pass: single-sampled, no depth (eframe's defaults, which the app keeps).
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some(if format.is_srgb() { "fs_decode" } else { "fs_copy" }),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("blit"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Blit { pipeline, layout, sampler }
    }

    fn ensure_targets(&mut self, device: &wgpu::Device, size: [u32; 2], with_resolved: bool) {
        let fits =
            self.targets.as_ref().is_some_and(|t| t.size == size && (t.resolved.is_some() || !with_resolved));
        if fits {
            return;
        }
        let extent = wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 };
        let texture = |label, format, samples, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let msaa = texture("scene msaa", SCENE_FORMAT, MSAA_SAMPLES, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let depth =
            texture("scene depth", DEPTH_FORMAT, MSAA_SAMPLES, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let resolved = match (&self.blit, with_resolved) {
            (Some(blit), true) => {
                let view = texture(
                    "scene resolved",
                    SCENE_FORMAT,
                    1,
                    wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                );
                let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("blit"),
                    layout: &blit.layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&view),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::Sampler(&blit.sampler),
                        },
                    ],
                });
                Some((view, bind))
            }
            _ => None,
        };
        self.targets = Some(Targets { size, msaa, depth, resolved });
    }

    fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, scene: &Scene, aspect: f32) {
        // Opaque first, then transparent; each grouped by mesh so every group is one draw.
        self.staging.clear();
        self.batches.clear();
        for transparent in [false, true] {
            for shape in Shape::ALL {
                let start = self.staging.len() as u32;
                for inst in
                    scene.instances.iter().filter(|i| i.shape == shape && (i.color[3] < 1.0) == transparent)
                {
                    let n = normal_matrix(&inst.world_from_local);
                    if !inst.world_from_local.is_finite() || !n.is_finite() {
                        continue;
                    }
                    self.staging.push(InstanceRaw {
                        world_from_local: inst.world_from_local.to_cols_array_2d(),
                        normal_from_local: [
                            n.x_axis.extend(0.0).into(),
                            n.y_axis.extend(0.0).into(),
                            n.z_axis.extend(0.0).into(),
                        ],
                        color: inst.color,
                    });
                }
                let end = self.staging.len() as u32;
                if end > start {
                    self.batches.push(Batch { shape, transparent, start, end });
                }
            }
        }
        if self.staging.len() > self.instance_capacity {
            self.instance_capacity = self.staging.len().next_power_of_two();
            self.instances = Self::instance_buffer(device, self.instance_capacity);
        }
        if !self.staging.is_empty() {
            queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(&self.staging));
        }
        let cam = &scene.camera;
        let eye = cam.eye();
        let g = scene.ground;
        let bg = scene.background;
        let globals = Globals {
            clip_from_world: cam.clip_from_world(aspect).to_cols_array_2d(),
            eye: eye.extend(1.0).into(),
            light_dir: scene.light_dir.normalize().extend(0.0).into(),
            ground: g.map_or([0.0; 4], |g| [g.height, g.spacing, g.extent, g.major_every]),
            ground_center: g.map_or([0.0; 4], |g| [g.center[0], g.center[1], g.extent, 0.0]),
            ground_color: g.map_or([0.0; 4], |g| g.color),
            background: [bg[0], bg[1], bg[2], 1.0],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
    }

    /// Draws `scene` into `target` (a [`SCENE_FORMAT`] view of `size` pixels), through the
    /// multisampled buffers.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size: [u32; 2],
        scene: &Scene,
    ) {
        self.ensure_targets(device, size, false);
        self.draw(device, queue, encoder, Some(target), size, scene);
    }

    /// Draws `scene` into the renderer's own texture of `size` pixels, which [`Self::blit`]
    /// then copies into egui's pass.
    pub fn render_for_blit(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        size: [u32; 2],
        scene: &Scene,
    ) {
        self.ensure_targets(device, size, true);
        self.draw(device, queue, encoder, None, size, scene);
    }

    fn draw(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: Option<&wgpu::TextureView>,
        size: [u32; 2],
        scene: &Scene,
    ) {
        let aspect = size[0] as f32 / size[1].max(1) as f32;
        self.upload(device, queue, scene, aspect);
        let Some(targets) = &self.targets else { return };
        let Some(resolve) = target.or(targets.resolved.as_ref().map(|(v, _)| v)) else { return };
        let bg = scene.background;
        let srgb = |c: f32| if c <= 0.0031308 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.msaa,
                depth_slice: None,
                resolve_target: Some(resolve),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: f64::from(srgb(bg[0])),
                        g: f64::from(srgb(bg[1])),
                        b: f64::from(srgb(bg[2])),
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Discard,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.globals_bind, &[]);
        let draw_batches = |pass: &mut wgpu::RenderPass<'_>, transparent: bool| {
            for b in self.batches.iter().filter(|b| b.transparent == transparent) {
                let mesh = &self.meshes[b.shape.index()];
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_vertex_buffer(1, self.instances.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint16);
                pass.draw_indexed(0..mesh.index_count, 0, b.start..b.end);
            }
        };
        pass.set_pipeline(&self.opaque);
        draw_batches(&mut pass, false);
        if scene.ground.is_some() {
            pass.set_pipeline(&self.ground);
            pass.draw(0..6, 0..1);
        }
        pass.set_pipeline(&self.transparent);
        draw_batches(&mut pass, true);
    }

    /// Copies the last [`Self::render_for_blit`] result into egui's pass (its viewport is the
    /// paint callback's rectangle).
    pub fn blit(&self, pass: &mut wgpu::RenderPass<'_>) {
        let (Some(blit), Some(Targets { resolved: Some((_, bind)), .. })) = (&self.blit, &self.targets)
        else {
            return;
        };
        pass.set_pipeline(&blit.pipeline);
        pass.set_bind_group(0, bind, &[]);
        pass.draw(0..3, 0..1);
    }
}
