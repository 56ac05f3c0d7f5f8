//! The gather pass: uploads an [`ExportedFrame`], compiles `gather.wgsl` into a compute
//! pipeline, dispatches one invocation per pixel and reads the radiance back.
//!
//! Textures: the RSMs are `rgba32float` 2D arrays (one layer per light; position, normal,
//! flux), the G-buffer three `rgba32float` 2D textures (position with coverage in `w`,
//! normal, albedo), all read with `textureLoad` (nearest, integer texel, like GLSL's
//! `texelFetch`). The pattern, the lights' matrices and the output are storage buffers.
//!
//! The result is deterministic on a given device and driver: no atomics, every pixel's sum
//! in a fixed order.

use std::time::{Duration, Instant};

use glam::Vec3;
use rsm_reference::image::Image;

use crate::device::Gpu;
use crate::error::{Error, Result};
use crate::export::{Estimator, ExportedFrame, LightMap};

/// The shader (WGSL), compiled into the binary.
pub const SHADER: &str = include_str!("gather.wgsl");

/// Pixels per workgroup side (`@workgroup_size(8, 8)` in the shader).
const WORKGROUP_SIDE: u32 = 8;

/// The RSMs: one layer per light.
const ARRAY: wgpu::TextureViewDimension = wgpu::TextureViewDimension::D2Array;
/// The G-buffer.
const FLAT: wgpu::TextureViewDimension = wgpu::TextureViewDimension::D2;

/// A deliberately wrong variant of the gather, to show that the comparison catches it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bug {
    /// The texel chosen by rounding, `floor(s N + o + 0.5)`: half a texel off.
    HalfTexel,
    /// The texel's `1/pi` left out: the image `pi` times too bright.
    NoInvPi,
}

impl Bug {
    /// Parses `half-texel` or `no-inv-pi`.
    pub fn from_name(name: &str) -> Option<Bug> {
        match name {
            "half-texel" => Some(Bug::HalfTexel),
            "no-inv-pi" => Some(Bug::NoInvPi),
            _ => None,
        }
    }
}

/// The order of each receiver's sum over the samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Order {
    /// One running sum in the pattern's order (the obvious loop). Default.
    #[default]
    Sequential,
    /// The reference's eight partial sums (docs/validation.md).
    Lanes8,
}

impl Order {
    /// Parses `sequential` or `lanes8`.
    pub fn from_name(name: &str) -> Option<Order> {
        match name {
            "sequential" => Some(Order::Sequential),
            "lanes8" => Some(Order::Lanes8),
            _ => None,
        }
    }
}

/// How to run the gather.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GatherOptions {
    /// `None` (default): the weights of `pattern.bin`, i.e. the export's estimator.
    /// `Some(e)`: the weights recomputed on the host for `e` from the exported `xi1`
    /// ([`ExportedFrame::pattern_with_weights`]).
    pub estimator: Option<Estimator>,
    /// A planted bug; `None` (default) is the correct gather.
    pub bug: Option<Bug>,
    /// The summation order (default [`Order::Sequential`]).
    pub order: Order,
    /// How many times to dispatch (at least 1, default 1 when 0 is given); the reported
    /// gather time is the minimum, the image the last one's (all are identical).
    pub repeat: u32,
    /// `Some(seed)`: the own-pattern mode (a per-pixel Cranley–Patterson rotation of the
    /// pattern from a hash of the pixel and `seed`, unbiased weights for the polar
    /// density; see `gather.wgsl`), judged by `rsm conform --density polar`; `None`
    /// (default): the exported pattern, shared by all pixels.
    pub own_pattern: Option<u32>,
}

/// Wall-clock times of the stages of [`gather`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GatherTimings {
    /// Creating the textures and buffers and uploading the frame.
    pub upload: Duration,
    /// Translating the shader, creating the pipeline and bind group, and waiting for the
    /// uploads to finish. (A driver may defer part of its shader compilation to the first
    /// dispatch; [`GatherTimings::all_dispatches`] shows it.)
    pub pipeline: Duration,
    /// One dispatch plus the readback of the image (submit to mapped bytes); the minimum
    /// over [`GatherOptions::repeat`] runs.
    pub dispatch_readback: Duration,
    /// Every dispatch, in order.
    pub all_dispatches: Vec<Duration>,
}

/// The pass's uniform block, laid out as the shader's `Params` (eight 4-byte fields).
fn params_bytes(frame: &ExportedFrame) -> Vec<u8> {
    let light_count = frame.lights.len() as u32;
    let d2 = frame.min_distance * frame.min_distance;
    let c2 = frame.coincident_distance * frame.coincident_distance;
    let words = [
        frame.width,
        frame.height,
        frame.map_size,
        frame.pattern.len() as u32,
        light_count,
        d2.to_bits(),
        c2.to_bits(),
        (frame.radius_texels as f32).to_bits(),
    ];
    words.iter().flat_map(|w| w.to_ne_bytes()).collect()
}

fn floats(v: &[[f32; 4]]) -> Vec<u8> {
    v.iter().flatten().flat_map(|f| f.to_ne_bytes()).collect()
}

/// Checks the frame against the device's limits before anything is allocated.
fn check_limits(gpu: &Gpu, frame: &ExportedFrame) -> Result<()> {
    let l = &gpu.limits;
    let side = frame.width.max(frame.height);
    if side > l.max_texture_dimension_2d || frame.map_size > l.max_texture_dimension_2d {
        return Err(Error::Gpu(format!(
            "{}: a {}x{} image with a {}^2 RSM exceeds the largest 2D texture ({}) of {}",
            frame.dir.display(),
            frame.width,
            frame.height,
            frame.map_size,
            l.max_texture_dimension_2d,
            gpu.info.name
        )));
    }
    if frame.lights.len() as u64 > u64::from(l.max_texture_array_layers) {
        return Err(Error::Gpu(format!(
            "{}: {} lights exceed the {} texture array layers of {}",
            frame.dir.display(),
            frame.lights.len(),
            l.max_texture_array_layers,
            gpu.info.name
        )));
    }
    let out = 16 * frame.width as u64 * frame.height as u64;
    let pattern = 16 * frame.pattern.len() as u64;
    let biggest = out.max(pattern);
    if biggest > l.max_storage_buffer_binding_size || biggest > l.max_buffer_size {
        return Err(Error::Gpu(format!(
            "{}: a {biggest}-byte buffer exceeds the limits of {}",
            frame.dir.display(),
            gpu.info.name
        )));
    }
    Ok(())
}

/// An `rgba32float` texture of `layers` layers of `width x height` texels, uploaded, and
/// its view as `dimension` (a one-layer array is still an array).
fn texture(
    gpu: &Gpu,
    label: &str,
    width: u32,
    height: u32,
    layers: &[&[[f32; 4]]],
    dimension: wgpu::TextureViewDimension,
) -> wgpu::TextureView {
    let size = wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: layers.len().max(1) as u32,
    };
    let tex = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (k, data) in layers.iter().enumerate() {
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &tex,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: 0,
                    y: 0,
                    z: k as u32,
                },
                aspect: wgpu::TextureAspect::All,
            },
            &floats(data),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(16 * width),
                rows_per_image: Some(height),
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
    }
    tex.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(dimension),
        ..wgpu::TextureViewDescriptor::default()
    })
}

fn view(v: &wgpu::TextureView) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::TextureView(v)
}

fn buffer_init(gpu: &Gpu, label: &str, bytes: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        // Never zero-sized (an empty pattern still binds a buffer).
        size: (bytes.len() as u64).max(16),
        usage: usage | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    gpu.queue.write_buffer(&buffer, 0, bytes);
    buffer
}

fn layout_entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty,
        count: None,
    }
}

fn storage(read_only: bool) -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only },
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}

fn texture_type(dimension: wgpu::TextureViewDimension) -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        // rgba32float is not filterable without an optional feature; textureLoad needs
        // no filtering.
        sample_type: wgpu::TextureSampleType::Float { filterable: false },
        view_dimension: dimension,
        multisampled: false,
    }
}

/// Waits for the device and turns a captured error into [`Error::Gpu`].
fn pop_scope(scope: wgpu::ErrorScopeGuard, stage: &str) -> Result<()> {
    match pollster::block_on(scope.pop()) {
        None => Ok(()),
        Some(e) => Err(Error::Gpu(format!("{stage}: {e}"))),
    }
}

/// Runs the gather of `frame` on `gpu` and returns the indirect radiance image `L`
/// (W/m^2/sr, row 0 at the top), with the stage timings.
///
/// # Errors
///
/// [`Error::Gpu`] when the frame exceeds the device's limits, the device reports a
/// validation or out-of-memory error, or the readback fails.
pub fn gather(
    gpu: &Gpu,
    frame: &ExportedFrame,
    options: &GatherOptions,
) -> Result<(Image, GatherTimings)> {
    check_limits(gpu, frame)?;
    let mut timings = GatherTimings::default();
    let device = &gpu.device;
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);

    let start = Instant::now();
    let mut pattern = match options.estimator {
        Some(e) => frame.pattern_with_weights(e),
        None => frame.pattern.clone(),
    };
    // The own-pattern mode reads each sample's xi1 from the fourth component.
    for (p, &xi1) in pattern.iter_mut().zip(&frame.xi1) {
        p[3] = xi1;
    }
    let (w, h, n) = (frame.width, frame.height, frame.map_size);
    let side = n.max(1);
    // A frame without lights still binds a (zero) one-layer array.
    let empty = vec![[0f32; 4]; (side * side) as usize];
    let layers = |f: fn(&LightMap) -> &[[f32; 4]]| -> Vec<&[[f32; 4]]> {
        let v: Vec<&[[f32; 4]]> = frame.lights.iter().map(f).collect();
        if v.is_empty() {
            vec![empty.as_slice()]
        } else {
            v
        }
    };
    let rsm_position = texture(
        gpu,
        "rsm position",
        side,
        side,
        &layers(|l| &l.position),
        ARRAY,
    );
    let rsm_normal = texture(gpu, "rsm normal", side, side, &layers(|l| &l.normal), ARRAY);
    let rsm_flux = texture(gpu, "rsm flux", side, side, &layers(|l| &l.flux), ARRAY);
    let g_position = texture(gpu, "gbuffer position", w, h, &[&frame.position], FLAT);
    let g_normal = texture(gpu, "gbuffer normal", w, h, &[&frame.normal], FLAT);
    let g_albedo = texture(gpu, "gbuffer albedo", w, h, &[&frame.albedo], FLAT);
    let uniforms = buffer_init(
        gpu,
        "params",
        &params_bytes(frame),
        wgpu::BufferUsages::UNIFORM,
    );
    let pattern_buffer = buffer_init(
        gpu,
        "pattern",
        &floats(&pattern),
        wgpu::BufferUsages::STORAGE,
    );
    let matrices: Vec<u8> = frame
        .lights
        .iter()
        .flat_map(|l| l.view_projection)
        .flat_map(f32::to_ne_bytes)
        .collect();
    let matrix_buffer = buffer_init(
        gpu,
        "light matrices",
        &matrices,
        wgpu::BufferUsages::STORAGE,
    );
    let out_size = 16 * u64::from(w) * u64::from(h);
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("radiance"),
        size: out_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("radiance readback"),
        size: out_size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    timings.upload = start.elapsed();

    let start = Instant::now();
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("gather.wgsl"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("gather"),
        entries: &[
            layout_entry(
                0,
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
            ),
            layout_entry(1, storage(true)),
            layout_entry(2, storage(true)),
            layout_entry(3, texture_type(ARRAY)),
            layout_entry(4, texture_type(ARRAY)),
            layout_entry(5, texture_type(ARRAY)),
            layout_entry(6, texture_type(FLAT)),
            layout_entry(7, texture_type(FLAT)),
            layout_entry(8, texture_type(FLAT)),
            layout_entry(9, storage(false)),
        ],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("gather"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let lanes = match options.order {
        Order::Sequential => 1.0,
        Order::Lanes8 => 8.0,
    };
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let constants = [
        ("LANES", lanes),
        ("BUG_HALF_TEXEL", flag(options.bug == Some(Bug::HalfTexel))),
        ("BUG_NO_INV_PI", flag(options.bug == Some(Bug::NoInvPi))),
        ("OWN_PATTERN", flag(options.own_pattern.is_some())),
        ("PATTERN_SEED", f64::from(options.own_pattern.unwrap_or(0))),
    ];
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("gather"),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some("gather"),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants: &constants,
            zero_initialize_workgroup_memory: false,
        },
        cache: None,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("gather"),
        layout: &layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: pattern_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: matrix_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: view(&rsm_position),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: view(&rsm_normal),
            },
            wgpu::BindGroupEntry {
                binding: 5,
                resource: view(&rsm_flux),
            },
            wgpu::BindGroupEntry {
                binding: 6,
                resource: view(&g_position),
            },
            wgpu::BindGroupEntry {
                binding: 7,
                resource: view(&g_normal),
            },
            wgpu::BindGroupEntry {
                binding: 8,
                resource: view(&g_albedo),
            },
            wgpu::BindGroupEntry {
                binding: 9,
                resource: output.as_entire_binding(),
            },
        ],
    });
    // Finish the uploads and the pipeline before the timed dispatches.
    gpu.queue.submit([]);
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Gpu(format!("waiting for the uploads: {e}")))?;
    pop_scope(validation, "creating the gather pipeline")?;
    pop_scope(oom, "allocating the frame's textures and buffers")?;
    timings.pipeline = start.elapsed();

    let mut bytes = Vec::new();
    for _ in 0..options.repeat.max(1) {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let start = Instant::now();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("gather"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("gather"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(w.div_ceil(WORKGROUP_SIDE), h.div_ceil(WORKGROUP_SIDE), 1);
        }
        encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, out_size);
        gpu.queue.submit([encoder.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        readback.map_async(wgpu::MapMode::Read, .., move |r| {
            // The receiver lives until after the poll below; a failed send cannot happen.
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("waiting for the gather: {e}")))?;
        rx.recv()
            .map_err(|e| Error::Gpu(format!("reading the result back: {e}")))?
            .map_err(|e| Error::Gpu(format!("reading the result back: {e}")))?;
        {
            let mapped = readback
                .get_mapped_range(..)
                .map_err(|e| Error::Gpu(format!("reading the result back: {e}")))?;
            bytes.clear();
            bytes.extend_from_slice(&mapped);
        }
        readback.unmap();
        let elapsed = start.elapsed();
        pop_scope(scope, "the gather dispatch")?;
        timings.all_dispatches.push(elapsed);
    }
    timings.dispatch_readback = timings
        .all_dispatches
        .iter()
        .copied()
        .min()
        .unwrap_or_default();

    let pixels = bytes
        .chunks_exact(16)
        .map(|p| {
            let f = |k: usize| f32::from_ne_bytes([p[k], p[k + 1], p[k + 2], p[k + 3]]);
            Vec3::new(f(0), f(4), f(8))
        })
        .collect();
    Ok((
        Image {
            width: w,
            height: h,
            pixels,
        },
        timings,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shaders_inv_pi_is_the_f32_the_reference_uses() {
        let line = SHADER
            .lines()
            .find(|l| l.starts_with("const INV_PI: f32 = "))
            .expect("the shader defines INV_PI");
        let value = line
            .trim_start_matches("const INV_PI: f32 = ")
            .trim_end_matches(';');
        let parsed: f32 = value.parse().expect("a number");
        assert_eq!(parsed.to_bits(), (1.0 / std::f32::consts::PI).to_bits());
    }

    /// The shader parses and validates without any GPU (naga, the translator wgpu uses),
    /// so a broken shader fails here even where the GPU tests are skipped.
    #[test]
    fn the_shader_is_valid_wgsl() {
        use wgpu::naga;
        let module = naga::front::wgsl::parse_str(SHADER)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(SHADER)));
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        );
        if let Err(e) = validator.validate(&module) {
            panic!("{}", e.emit_to_string(SHADER));
        }
        let entry: Vec<&str> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(entry, ["gather"]);
        assert_eq!(
            module.entry_points[0].workgroup_size,
            [WORKGROUP_SIDE, WORKGROUP_SIDE, 1]
        );
        let overrides: Vec<&str> = module
            .overrides
            .iter()
            .filter_map(|(_, o)| o.name.as_deref())
            .collect();
        assert_eq!(
            overrides,
            [
                "LANES",
                "BUG_HALF_TEXEL",
                "BUG_NO_INV_PI",
                "OWN_PATTERN",
                "PATTERN_SEED"
            ]
        );
        // The uniform block is the eight 4-byte words `params_bytes` writes.
        let params = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Params"))
            .expect("the shader declares Params");
        match &params.1.inner {
            naga::TypeInner::Struct { members, span } => {
                assert_eq!(*span, 32);
                assert_eq!(members.len(), 8);
            }
            other => panic!("Params is {other:?}"),
        }
    }

    #[test]
    fn names_parse() {
        assert_eq!(Bug::from_name("half-texel"), Some(Bug::HalfTexel));
        assert_eq!(Bug::from_name("no-inv-pi"), Some(Bug::NoInvPi));
        assert_eq!(Bug::from_name("pi"), None);
        assert_eq!(Order::from_name("lanes8"), Some(Order::Lanes8));
        assert_eq!(Order::from_name("sequential"), Some(Order::Sequential));
        assert_eq!(Order::from_name("8"), None);
    }
}
