//! The wgpu renderer: draws a [`SceneMesh`] with a [`Camera`] into its own multisampled
//! colour + `Depth32Float` target and resolves it into an `Rgba8Unorm` texture (sRGB
//! values). The workbench copies that texture into egui's pass ([`Blit`]); the headless
//! `render` command reads it back ([`Renderer::read_rgba`]). Same code, same pixels.

use super::camera::Camera;
use super::mesh::VERTEX_FLOATS;
use super::scene::SceneMesh;
use egui_wgpu::wgpu;
use std::time::Duration;
use wgpu::util::DeviceExt;

/// Resolved colour format (sRGB-encoded values in a non-sRGB format, see scene.wgsl).
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Multisample anti-aliasing.
pub const MSAA: u32 = 4;
/// Sky colour behind the scene, sRGB.
const SKY: wgpu::Color = wgpu::Color { r: 0.78, g: 0.84, b: 0.90, a: 1.0 };
/// Direction towards the sun, world.
const LIGHT: [f32; 3] = [0.45, 0.75, 0.85];

struct Target {
    size: [u32; 2],
    msaa: wgpu::TextureView,
    depth: wgpu::TextureView,
    resolved: wgpu::Texture,
    resolved_view: wgpu::TextureView,
}

struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    opaque: u32,
    translucent: u32,
}

/// Pipelines, buffers and the render target of the 3D view.
pub struct Renderer {
    opaque: wgpu::RenderPipeline,
    translucent: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    mesh: Option<GpuMesh>,
    target: Option<Target>,
    /// Incremented whenever the target texture is re-created (the blit re-binds it).
    pub target_generation: u64,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer").field("target_generation", &self.target_generation).finish()
    }
}

impl Renderer {
    pub fn new(device: &wgpu::Device) -> Renderer {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("craneplan scene"),
            source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()),
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("craneplan globals"),
            size: GLOBALS_BYTES,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("craneplan globals"),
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
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("craneplan globals"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("craneplan scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4];
        let pipeline = |fragment: &str, blend: Option<wgpu::BlendState>, depth_write: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(fragment),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: (VERTEX_FLOATS * 4) as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: if depth_write { Some(wgpu::Face::Back) } else { None },
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState { count: MSAA, ..Default::default() },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fragment),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let opaque = pipeline("fs_main", None, true);
        let translucent = pipeline("fs_translucent", Some(wgpu::BlendState::ALPHA_BLENDING), false);
        Renderer { opaque, translucent, globals, bind_group, mesh: None, target: None, target_generation: 0 }
    }

    /// Upload the scene geometry (replaces the previous one).
    pub fn set_mesh(&mut self, device: &wgpu::Device, mesh: &SceneMesh) {
        let mut all = mesh.opaque.clone();
        all.append(&mesh.translucent);
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("craneplan vertices"),
            contents: bytemuck::cast_slice(&all.vertex_floats()),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("craneplan indices"),
            contents: bytemuck::cast_slice(&all.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        self.mesh = Some(GpuMesh {
            vertices,
            indices,
            opaque: mesh.opaque.indices.len() as u32,
            translucent: mesh.translucent.indices.len() as u32,
        });
    }

    fn ensure_target(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        if self.target.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let extent = wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 };
        let texture = |label, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let msaa = texture("craneplan msaa", COLOR_FORMAT, MSAA, attach).create_view(&Default::default());
        let depth = texture("craneplan depth", DEPTH_FORMAT, MSAA, attach).create_view(&Default::default());
        let resolved = texture(
            "craneplan colour",
            COLOR_FORMAT,
            1,
            attach | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC,
        );
        let resolved_view = resolved.create_view(&Default::default());
        self.target = Some(Target { size, msaa, depth, resolved, resolved_view });
        self.target_generation += 1;
    }

    /// Record the drawing of the scene at `size` pixels into `encoder`.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        size: [u32; 2],
        camera: &Camera,
    ) {
        let size = [size[0].max(1), size[1].max(1)];
        self.ensure_target(device, size);
        let aspect = size[0] as f64 / size[1] as f64;
        queue.write_buffer(&self.globals, 0, bytemuck::cast_slice(&globals(camera, aspect)));
        let Some(target) = &self.target else { return };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("craneplan scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.msaa,
                depth_slice: None,
                resolve_target: Some(&target.resolved_view),
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(SKY), store: wgpu::StoreOp::Discard },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth,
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
        if let Some(mesh) = &self.mesh {
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.set_pipeline(&self.opaque);
            pass.draw_indexed(0..mesh.opaque, 0, 0..1);
            if mesh.translucent > 0 {
                pass.set_pipeline(&self.translucent);
                pass.draw_indexed(mesh.opaque..mesh.opaque + mesh.translucent, 0, 0..1);
            }
        }
    }

    /// The resolved colour of the last [`Renderer::render`].
    pub fn color_view(&self) -> Option<&wgpu::TextureView> {
        self.target.as_ref().map(|t| &t.resolved_view)
    }

    /// Read the resolved colour back: RGBA, 8 bit per channel, sRGB, rows top to bottom.
    pub fn read_rgba(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<u8>, String> {
        let target = self.target.as_ref().ok_or("nothing rendered yet")?;
        let [w, h] = target.size;
        let row = w as usize * 4;
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as usize;
        let padded = row.div_ceil(align) * align;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("craneplan readback"),
            size: (padded * h as usize) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            target.resolved.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded as u32),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        );
        let submission = queue.submit([encoder.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| drop(tx.send(r)));
        device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: Some(Duration::from_secs(30)),
            })
            .map_err(|e| format!("GPU did not finish: {e}"))?;
        rx.recv().map_err(|e| e.to_string())?.map_err(|e| format!("cannot read the image back: {e}"))?;
        let slice = buffer.slice(..);
        let data = slice.get_mapped_range().map_err(|e| format!("cannot map the image: {e:?}"))?;
        Ok(data.chunks_exact(padded).flat_map(|r| r[..row].iter().copied()).collect())
    }
}

const GLOBALS_BYTES: u64 = (16 + 4 + 4) * 4;

fn globals(camera: &Camera, aspect: f64) -> [f32; 24] {
    let mut out = [0.0f32; 24];
    let vp = camera.view_projection(aspect);
    // Column-major, as WGSL expects.
    for (i, v) in vp.as_slice().iter().enumerate() {
        out[i] = *v as f32;
    }
    let eye = camera.eye();
    out[16..19].copy_from_slice(&[eye.x as f32, eye.y as f32, eye.z as f32]);
    out[20..23].copy_from_slice(&LIGHT);
    out
}

/// Copies the renderer's colour texture into egui's render pass (any target format).
pub struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    bind_group: Option<(u64, wgpu::BindGroup)>,
}

impl std::fmt::Debug for Blit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Blit").finish_non_exhaustive()
    }
}

impl Blit {
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Blit {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("craneplan blit"),
            source: wgpu::ShaderSource::Wgsl(include_str!("blit.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("craneplan blit"),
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
            label: Some("craneplan blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let fragment = if target_format.is_srgb() { "fs_blit_to_srgb" } else { "fs_blit" };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("craneplan blit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_blit"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some(fragment),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Blit { pipeline, layout, sampler, bind_group: None }
    }

    /// Bind the renderer's current target (after [`Renderer::render`]).
    pub fn bind(&mut self, device: &wgpu::Device, renderer: &Renderer) {
        if self.bind_group.as_ref().is_some_and(|(g, _)| *g == renderer.target_generation) {
            return;
        }
        let Some(view) = renderer.color_view() else { return };
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("craneplan blit"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(view) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&self.sampler) },
            ],
        });
        self.bind_group = Some((renderer.target_generation, group));
    }

    pub fn draw(&self, pass: &mut wgpu::RenderPass<'static>) {
        if let Some((_, group)) = &self.bind_group {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}
