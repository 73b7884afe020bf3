//! The 3-D view's bodies drawn by wgpu inside egui: a paint callback
//! ([`egui_wgpu::CallbackTrait`]) that renders [`crisp_env::perspective::mesh`] through the
//! camera's [`OrbitCamera::clip_matrix`] with a depth test, in egui's own render pass. The
//! overlays (paths, subgoals, attempts, labels) are egui shapes painted after it, on top.
//!
//! The desktop app asks eframe for a depth buffer ([`DEPTH_BITS`]) and installs the pipeline
//! at start ([`install`]). Where no wgpu renderer with that depth buffer draws the frame (the web
//! build, which draws with glow; the snapshot tests, whose render pass has no depth attachment),
//! [`available`] is false and the view fills the painter's polygons
//! ([`crisp_env::perspective::faces`]) instead.

use std::collections::HashMap;
use std::sync::Arc;

use crisp_env::perspective::{OrbitCamera, SceneMesh};
use eframe::egui_wgpu::{self, wgpu};

/// The depth buffer's bits the app asks eframe for (`NativeOptions::depth_buffer`).
pub const DEPTH_BITS: u8 = 32;

/// The depth format eframe makes of [`DEPTH_BITS`] (`egui_wgpu::depth_format_from_bits`).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Where egui's memory keeps whether [`install`] succeeded for this context.
const INSTALLED: &str = "crisp_scene_gpu_installed";

/// Bytes per vertex: position and normal (3 x f32 each), colour (4 x u8).
const VERTEX_BYTES: u64 = 28;

/// Bytes of the uniform block: the clip matrix, then forward, light and params (a vec4 each).
const UNIFORM_BYTES: u64 = 112;

/// A view slot unused for this many frames gives its buffers back.
const STALE_FRAMES: u64 = 600;

/// Installs the pipeline into the wgpu renderer of `cc`, whose render pass has a depth buffer of
/// `depth` (the format [`DEPTH_BITS`] gives; `None` when eframe was asked for none, and then
/// nothing is installed). Returns whether the 3-D view will render through it.
pub fn install(cc: &eframe::CreationContext<'_>, depth: Option<wgpu::TextureFormat>) -> bool {
    let (Some(render_state), Some(depth)) = (cc.wgpu_render_state.as_ref(), depth) else { return false };
    let pipeline = ScenePipeline::new(&render_state.device, render_state.target_format, depth);
    render_state.renderer.write().callback_resources.insert(pipeline);
    cc.egui_ctx.data_mut(|d| d.insert_temp(egui::Id::unique(INSTALLED), true));
    true
}

/// Whether the 3-D view of `ctx` renders through wgpu ([`install`] succeeded).
pub fn available(ctx: &egui::Context) -> bool {
    ctx.data(|d| d.get_temp::<bool>(egui::Id::unique(INSTALLED))).unwrap_or(false)
}

/// Paints `scene`'s bodies seen by `camera` into `rect` through wgpu, as a paint callback on
/// `painter` (whose clip it keeps), when [`available`]; returns whether it did.
pub fn paint_bodies(ctx: &egui::Context, painter: &egui::Painter, rect: egui::Rect, view: egui::Id, scene: &crisp_env::Scene, camera: &OrbitCamera) -> bool {
    if !available(ctx) {
        return false;
    }
    let mesh = Arc::new(crisp_env::perspective::mesh(scene));
    let draw = SceneCallback::new(view, mesh, camera, rect.aspect_ratio(), ctx.cumulative_frame_nr());
    painter.add(egui_wgpu::Callback::new_paint_callback(rect, draw));
    true
}

/// One frame's draw of one 3-D view: its scene's mesh and its camera.
pub struct SceneCallback {
    /// The view's slot (its egui id): each view keeps its own buffers.
    view: u64,
    mesh: Arc<SceneMesh>,
    clip: [[f32; 4]; 4],
    forward: [f32; 3],
    frame: u64,
}

impl SceneCallback {
    /// The draw of `mesh` seen by `camera` in a view `aspect` (width / height) wide, for the view
    /// with egui id `view` in frame `frame`.
    pub fn new(view: egui::Id, mesh: Arc<SceneMesh>, camera: &OrbitCamera, aspect: f32, frame: u64) -> Self {
        Self { view: view.value(), mesh, clip: camera.clip_matrix(aspect), forward: camera.forward(), frame }
    }

    /// The uniform block, as `scene_gpu.wgsl` reads it.
    fn uniforms(&self, srgb_target: bool) -> Vec<u8> {
        let mut out: Vec<f32> = self.clip.iter().flatten().copied().collect();
        out.extend(self.forward);
        out.push(0.0);
        out.extend(crisp_env::perspective::light());
        out.push(0.0);
        out.extend([if srgb_target { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0]);
        out.iter().flat_map(|v| v.to_le_bytes()).collect()
    }
}

impl egui_wgpu::CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(pipeline) = resources.get_mut::<ScenePipeline>() {
            pipeline.upload(device, queue, self);
        }
        Vec::new()
    }

    fn paint(&self, _info: egui::PaintCallbackInfo, pass: &mut wgpu::RenderPass<'static>, resources: &egui_wgpu::CallbackResources) {
        if let Some(pipeline) = resources.get::<ScenePipeline>() {
            pipeline.draw(pass, self.view);
        }
    }
}

/// A view's buffers on the device.
struct ViewBuffers {
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    last_frame: u64,
}

/// The render pipeline and each view's buffers, kept in egui's
/// [`egui_wgpu::CallbackResources`].
pub struct ScenePipeline {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    srgb_target: bool,
    views: HashMap<u64, ViewBuffers>,
}

impl ScenePipeline {
    /// The pipeline for a render pass onto `target` colour with a `depth` depth buffer, one
    /// sample per pixel (the app leaves eframe's multisampling off).
    pub fn new(device: &wgpu::Device, target: wgpu::TextureFormat, depth: wgpu::TextureFormat) -> Self {
        let module =
            device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some("crisp_scene"), source: wgpu::ShaderSource::Wgsl(include_str!("scene_gpu.wgsl").into()) });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("crisp_scene_uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: wgpu::BufferSize::new(UNIFORM_BYTES) },
                count: None,
            }],
        });
        let pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some("crisp_scene"), bind_group_layouts: &[Some(&layout)], immediate_size: 0 });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("crisp_scene"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: VERTEX_BYTES,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Unorm8x4],
                })],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            },
            primitive: wgpu::PrimitiveState { topology: wgpu::PrimitiveTopology::TriangleList, cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: depth,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                targets: &[Some(wgpu::ColorTargetState { format: target, blend: None, write_mask: wgpu::ColorWrites::ALL })],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            multiview_mask: None,
            cache: None,
        });
        Self { pipeline, layout, srgb_target: target.is_srgb(), views: HashMap::new() }
    }

    /// Writes `draw`'s mesh and camera into its view's buffers, growing them as needed.
    fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, draw: &SceneCallback) {
        self.views.retain(|_, v| v.last_frame + STALE_FRAMES >= draw.frame);
        let vertex_bytes: Vec<u8> =
            draw.mesh.vertices.iter().flat_map(|v| v.position.into_iter().chain(v.normal).flat_map(f32::to_le_bytes).chain([v.rgb[0], v.rgb[1], v.rgb[2], 255])).collect();
        let index_bytes: Vec<u8> = draw.mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let buffer = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16).next_multiple_of(16),
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let view = self.views.entry(draw.view).or_insert_with(|| {
            let uniform = buffer("crisp_scene_uniforms", UNIFORM_BYTES, wgpu::BufferUsages::UNIFORM);
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("crisp_scene_uniforms"),
                layout: &self.layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() }],
            });
            // The smallest buffers; they grow to the mesh below.
            ViewBuffers {
                uniform,
                bind_group,
                vertices: buffer("crisp_scene_vertices", 0, wgpu::BufferUsages::VERTEX),
                indices: buffer("crisp_scene_indices", 0, wgpu::BufferUsages::INDEX),
                index_count: 0,
                last_frame: draw.frame,
            }
        });
        if view.vertices.size() < vertex_bytes.len() as u64 {
            view.vertices = buffer("crisp_scene_vertices", vertex_bytes.len() as u64, wgpu::BufferUsages::VERTEX);
        }
        if view.indices.size() < index_bytes.len() as u64 {
            view.indices = buffer("crisp_scene_indices", index_bytes.len() as u64, wgpu::BufferUsages::INDEX);
        }
        queue.write_buffer(&view.uniform, 0, &draw.uniforms(self.srgb_target));
        // Writes are in multiples of 4 bytes, as wgpu asks: vertices are 28 bytes, indices 4.
        if !vertex_bytes.is_empty() {
            queue.write_buffer(&view.vertices, 0, &vertex_bytes);
        }
        if !index_bytes.is_empty() {
            queue.write_buffer(&view.indices, 0, &index_bytes);
        }
        view.index_count = u32::try_from(draw.mesh.indices.len()).unwrap_or(0);
        view.last_frame = draw.frame;
    }

    /// Draws the view `view`'s triangles into egui's render pass (egui has set the viewport to
    /// the view's rectangle and the scissor to its clip).
    fn draw(&self, pass: &mut wgpu::RenderPass<'static>, view: u64) {
        let Some(v) = self.views.get(&view) else { return };
        if v.index_count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &v.bind_group, &[]);
        pass.set_vertex_buffer(0, v.vertices.slice(..));
        pass.set_index_buffer(v.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..v.index_count, 0, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crisp_env::perspective::shade;
    use crisp_env::{BodyKind, Scene, SceneBody, SceneShape, projection::palette};

    /// Renders one egui frame with the 3-D callback filling the screen, through egui's own
    /// renderer into a render pass with a depth buffer (as eframe's is), and reads it back as
    /// sRGB bytes.
    fn render(scene: &Scene, camera: &OrbitCamera, size: u32) -> (Vec<[u8; 4]>, [u8; 4]) {
        let options = egui_wgpu::RendererOptions { depth_stencil_format: Some(DEPTH_FORMAT), ..egui_wgpu::RendererOptions::PREDICTABLE };
        let state = egui_kittest::wgpu::create_render_state(egui_kittest::wgpu::default_wgpu_setup(), options);
        let (device, queue) = (&state.device, &state.queue);
        state.renderer.write().callback_resources.insert(ScenePipeline::new(device, state.target_format, DEPTH_FORMAT));
        let ctx = egui::Context::default();
        let input = egui::RawInput { screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(size as f32, size as f32))), ..Default::default() };
        let mesh = Arc::new(crisp_env::perspective::mesh(scene));
        let mut fill = egui::Color32::TRANSPARENT;
        let mut output = ctx.run_ui(input, |ui| {
            fill = ui.visuals().panel_fill;
            let rect = ui.max_rect();
            let draw = SceneCallback::new(egui::Id::unique("view"), mesh.clone(), camera, rect.aspect_ratio(), 0);
            ui.painter().rect_filled(ui.ctx().content_rect(), 0.0, fill);
            ui.painter().add(egui_wgpu::Callback::new_paint_callback(ui.ctx().content_rect(), draw));
        });
        let mut textures = std::mem::take(&mut output.textures_delta);
        let primitives = ctx.tessellate(output.shapes, output.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor { size_in_pixels: [size, size], pixels_per_point: output.pixels_per_point };
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        let mut renderer = state.renderer.write();
        for (id, images) in &textures.set {
            for image in images {
                renderer.update_texture(device, queue, *id, image);
            }
        }
        textures.clear();
        let user = renderer.update_buffers(device, queue, &mut encoder, &primitives, &screen);
        let texture_of = |format: wgpu::TextureFormat, usage: wgpu::TextureUsages| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color = texture_of(state.target_format, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
        let depth = texture_of(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let (color_view, depth_view) = (color.create_view(&wgpu::TextureViewDescriptor::default()), depth.create_view(&wgpu::TextureViewDescriptor::default()));
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: None,
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &color_view,
                        resolve_target: None,
                        ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
                        depth_slice: None,
                    })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &depth_view,
                        depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                        stencil_ops: None,
                    }),
                    ..Default::default()
                })
                .forget_lifetime();
            renderer.render(&mut pass, &primitives, &screen);
        }
        // Read back, rows padded to 256 bytes.
        let row = (4 * size).next_multiple_of(256);
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: u64::from(row * size),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            color.as_image_copy(),
            wgpu::TexelCopyBufferInfo { buffer: &readback, layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(size) } },
            wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 1 },
        );
        queue.submit(user.into_iter().chain([encoder.finish()]));
        readback.slice(..).map_async(wgpu::MapMode::Read, |r| r.expect("mapped"));
        device.poll(wgpu::PollType::Wait { submission_index: None, timeout: Some(std::time::Duration::from_secs(30)) }).expect("the device finishes");
        let bytes = readback.slice(..).get_mapped_range().expect("the mapped buffer").to_vec();
        let bgra = matches!(state.target_format, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb);
        let pixels = (0..size)
            .flat_map(|y| (0..size).map(move |x| (y * row + 4 * x) as usize))
            .map(|i| if bgra { [bytes[i + 2], bytes[i + 1], bytes[i], bytes[i + 3]] } else { [bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]] })
            .collect();
        (pixels, fill.to_array())
    }

    fn cuboid(kind: BodyKind, translation: [f32; 3], half: f32) -> SceneBody {
        SceneBody { name: format!("{kind:?}"), kind, shape: SceneShape::Cuboid { half_extents: [half; 3] }, translation, rotation: [0.0, 0.0, 0.0, 1.0] }
    }

    #[test]
    fn the_depth_format_is_the_one_eframe_makes_of_the_bits_asked_for() {
        assert_eq!(egui_wgpu::depth_format_from_bits(DEPTH_BITS, 0), Some(DEPTH_FORMAT));
    }

    #[test]
    fn the_callback_draws_the_nearer_body_over_the_farther_inside_egui_render_pass() {
        // Seen from -y, level: a small object in front of a large wall. The near one comes
        // first in the list, so without the depth test the far one would be drawn over it.
        let scene =
            Scene { bodies: vec![cuboid(BodyKind::Object, [0.0, -0.3, 0.0], 0.05), cuboid(BodyKind::Wall, [0.0, 0.3, 0.0], 0.2)], markers: vec![], bounds: [[-0.5; 3], [0.5; 3]] };
        let camera = OrbitCamera { target: [0.0; 3], yaw: -std::f32::consts::FRAC_PI_2, pitch: 0.0, distance: 1.5, fov_y: 45f32.to_radians() };
        let size = 64;
        let (pixels, fill) = render(&scene, &camera, size);
        let at = |x: u32, y: u32| pixels[(y * size + x) as usize];
        let lit = |kind: BodyKind| palette::body(kind).map(|c| (f32::from(c) * shade([0.0, -1.0, 0.0], camera.forward())).round() as u8);
        let close = |a: [u8; 4], b: [u8; 3]| (0..3).all(|i| a[i].abs_diff(b[i]) <= 3);
        let centre = at(size / 2, size / 2);
        assert!(close(centre, lit(BodyKind::Object)), "the centre shows the near object {:?}, got {centre:?}", lit(BodyKind::Object));
        // Beside the object, inside the wall's outline: the wall's front face.
        let beside = at(size / 2 + size / 8, size / 2);
        assert!(close(beside, lit(BodyKind::Wall)), "beside it the wall {:?}, got {beside:?}", lit(BodyKind::Wall));
        // The corner is egui's panel, painted before the callback: nothing drew over it.
        let corner = at(1, 1);
        assert!(close(corner, [fill[0], fill[1], fill[2]]), "the corner keeps egui's fill {fill:?}, got {corner:?}");
    }
}
