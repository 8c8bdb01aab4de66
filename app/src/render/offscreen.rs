//! Rendering without a window: a GPU device of its own (any adapter, software ones
//! included: on CI Mesa's lavapipe), one frame, read back as RGBA.

use super::camera::Camera;
use super::gpu::Renderer;
use super::scene::SceneMesh;
use egui_wgpu::wgpu;
use std::time::{Duration, Instant};

/// Why no image could be made.
#[derive(Debug)]
pub enum OffscreenError {
    /// No GPU adapter at all (not even a software one).
    NoAdapter(String),
    Device(String),
    Readback(String),
}

impl std::fmt::Display for OffscreenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OffscreenError::NoAdapter(e) => write!(
                f,
                "no GPU adapter found ({e}); install a Vulkan or OpenGL driver, e.g. Mesa's software \
                 renderer: apt-get install mesa-vulkan-drivers"
            ),
            OffscreenError::Device(e) => write!(f, "cannot open the GPU device: {e}"),
            OffscreenError::Readback(e) => write!(f, "cannot read the rendered image: {e}"),
        }
    }
}

impl std::error::Error for OffscreenError {}

/// A headless GPU device with the scene renderer on it.
pub struct Offscreen {
    device: wgpu::Device,
    queue: wgpu::Queue,
    renderer: Renderer,
    /// Adapter name and backend, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) / Vulkan".
    pub adapter: String,
}

impl std::fmt::Debug for Offscreen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Offscreen").field("adapter", &self.adapter).finish_non_exhaustive()
    }
}

/// One rendered frame.
#[derive(Debug)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// RGBA8, sRGB, top row first.
    pub rgba: Vec<u8>,
    /// Wall time of drawing and reading back (not device creation nor mesh upload).
    pub render_time: Duration,
}

impl Offscreen {
    pub fn new() -> Result<Offscreen, OffscreenError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| OffscreenError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("craneplan offscreen"),
            ..Default::default()
        }))
        .map_err(|e| OffscreenError::Device(e.to_string()))?;
        let renderer = Renderer::new(&device);
        Ok(Offscreen { device, queue, renderer, adapter: format!("{} / {:?}", info.name, info.backend) })
    }

    /// Draw `mesh` seen by `camera` at `width` × `height` pixels.
    pub fn render(
        &mut self,
        mesh: &SceneMesh,
        camera: &Camera,
        width: u32,
        height: u32,
    ) -> Result<Frame, OffscreenError> {
        self.renderer.set_mesh(&self.device, mesh);
        let t0 = Instant::now();
        let mut encoder = self.device.create_command_encoder(&Default::default());
        self.renderer.render(&self.device, &self.queue, &mut encoder, [width, height], camera);
        self.queue.submit([encoder.finish()]);
        let rgba = self.renderer.read_rgba(&self.device, &self.queue).map_err(OffscreenError::Readback)?;
        Ok(Frame { width, height, rgba, render_time: t0.elapsed() })
    }
}

/// PNG bytes of an RGBA8 image.
pub fn encode_png(frame: &Frame) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, frame.width, frame.height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc.write_header()?;
        w.write_image_data(&frame.rgba)?;
    }
    Ok(out)
}
