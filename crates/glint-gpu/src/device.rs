//! The wgpu side: adapters, the device, the kernel's pipeline, the buffers, the passes and
//! reading the film back.

use crate::flatten::FlatScene;
use crate::GpuError;
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use glint_core::camera::Camera;
use glint_core::film::Film;
use glint_core::filter::Filter;
use glint_core::integrator::Integrator;
use glint_core::render::{Progress, RenderSettings, RenderStats};
use glint_core::sampling::sampler::SamplerKind;
use glint_core::scene::Scene;
use std::time::Instant;
use wgpu::util::DeviceExt;

/// An adapter wgpu finds, as `glint info --devices` lists it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterSummary {
    pub name: String,
    /// "vulkan", "metal", "dx12", ...
    pub backend: String,
    /// "discrete GPU", "integrated GPU", "virtual GPU", "CPU", "other".
    pub device_type: String,
    pub driver: String,
}

fn summary(info: &wgpu::AdapterInfo) -> AdapterSummary {
    let device_type = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => "discrete GPU",
        wgpu::DeviceType::IntegratedGpu => "integrated GPU",
        wgpu::DeviceType::VirtualGpu => "virtual GPU",
        wgpu::DeviceType::Cpu => "CPU",
        wgpu::DeviceType::Other => "other",
    };
    AdapterSummary {
        name: info.name.clone(),
        backend: info.backend.to_str().to_string(),
        device_type: device_type.to_string(),
        driver: format!("{} {}", info.driver, info.driver_info).trim().to_string(),
    }
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::PRIMARY,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    })
}

/// Every adapter wgpu finds on the primary backends (Vulkan, Metal, DirectX 12).
pub fn adapters() -> Vec<AdapterSummary> {
    pollster::block_on(instance().enumerate_adapters(wgpu::Backends::PRIMARY))
        .iter()
        .map(|a| summary(&a.get_info()))
        .collect()
}

/// An open device with the kernel compiled: render many images with one.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    /// The kernel's module, for the sampler test's entry point (compiled when first asked).
    module: wgpu::ShaderModule,
    info: AdapterSummary,
}

/// The kernel's storage buffers: one per binding 1..=10 (see path.wgsl).
const STORAGE_BUFFERS: u32 = 10;

impl Gpu {
    /// Opens the default adapter (high performance where there is a choice) and compiles the
    /// kernel.
    pub fn new() -> Result<Gpu, GpuError> {
        let instance = instance();
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let limits = adapter.limits();
        if limits.max_storage_buffers_per_shader_stage < STORAGE_BUFFERS {
            return Err(GpuError::Device(format!(
                "the adapter allows {} storage buffers per shader stage; the kernel needs {STORAGE_BUFFERS}",
                limits.max_storage_buffers_per_shader_stage
            )));
        }
        // The adapter's own limits: the scene's buffers may be as large as it allows.
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("glint"),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("path.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("path.wgsl").into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("path tracer"),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Kernel(format!("the kernel does not compile: {e}")));
        }
        Ok(Gpu {
            device,
            queue,
            pipeline,
            module,
            info: summary(&adapter.get_info()),
        })
    }

    /// The adapter this device runs on.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.info
    }

    /// Renders `settings.spp` samples per pixel (or until `settings.time_limit`), one pass
    /// per sample index; `progress` is called after each pass.
    pub fn render(
        &self,
        scene: &Scene,
        camera: &Camera,
        settings: &RenderSettings,
        progress: &dyn Fn(Progress),
    ) -> Result<(Film, RenderStats), GpuError> {
        self.render_with_bug(scene, camera, settings, progress, 0)
    }

    /// [`Gpu::render`] with a deliberate bug in the kernel (`bug` > 0, see [`bug`]): the
    /// wrong renders that the agreement tests must reject (their negative controls). 0 is
    /// [`Gpu::render`] itself.
    #[doc(hidden)]
    pub fn render_with_bug(
        &self,
        scene: &Scene,
        camera: &Camera,
        settings: &RenderSettings,
        progress: &dyn Fn(Progress),
        bug: u32,
    ) -> Result<(Film, RenderStats), GpuError> {
        check_settings(settings)?;
        let flat = FlatScene::new(scene)?;
        // Textures are stored as f32 RGBA (the CPU's own texels): large ones can pass what
        // one binding may hold; say so rather than fail in wgpu's validation.
        let limits = self.device.limits();
        let bytes = flat.data.len() as u64 * 4;
        if bytes > limits.max_storage_buffer_binding_size.min(limits.max_buffer_size) {
            return Err(GpuError::Unsupported(crate::Unsupported {
                feature: format!(
                    "textures and tables of {} MiB in one buffer (this adapter binds at most {} MiB)",
                    bytes >> 20,
                    limits.max_storage_buffer_binding_size.min(limits.max_buffer_size) >> 20
                ),
                user: "the scene".to_string(),
            }));
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut job = Job::new(self, &flat, camera, settings);
        job.params.misc[1] = bug;
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Kernel(format!("could not set up the scene's buffers: {e}")));
        }
        let start = Instant::now();
        let pixels = camera.width as u64 * camera.height as u64;
        let mut passes = 0;
        while passes < settings.spp {
            job.pass(self, passes);
            passes += 1;
            self.wait()?;
            progress(Progress {
                samples_done: passes as u64 * pixels,
                samples_total: settings.spp as u64 * pixels,
                rays: 0,
                pass: passes - 1,
            });
            if settings.time_limit.is_some_and(|t| start.elapsed().as_secs_f32() >= t) {
                break;
            }
        }
        let (film, rays, non_finite) = job.read_back(self)?;
        let stats = RenderStats {
            rays,
            non_finite_samples: non_finite,
            samples: passes as u64 * pixels,
            passes,
        };
        Ok((film, stats))
    }

    fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Kernel(format!("waiting for the GPU: {e}")))
    }
}

/// Deliberate bugs of [`Gpu::render_with_bug`] (`P.misc.y` in path.wgsl): only negative
/// controls of tests use them.
#[doc(hidden)]
pub mod bug {
    /// The environment map's light samples report 1.3 times their true density.
    pub const ENV_PDF: u32 = 1;
    /// Rough plastic's coat lets everything through (its table read as transmittance 1).
    pub const PLASTIC_TABLE: u32 = 2;
    /// Image textures looked up with v flipped (1 - v).
    pub const TEXTURE_FLIP: u32 = 3;
}

/// Refuses the settings the kernel does not implement.
pub(crate) fn check_settings(s: &RenderSettings) -> Result<(), GpuError> {
    let refuse = |feature: &str| {
        Err(GpuError::Unsupported(crate::Unsupported {
            feature: feature.to_string(),
            user: "the render settings".to_string(),
        }))
    };
    if s.spp == 0 {
        return Err(GpuError::Settings("samples per pixel must be at least 1".into()));
    }
    match s.integrator {
        Integrator::Path => {}
        other => return refuse(&format!("the {} integrator (only path)", other.name())),
    }
    match s.filter {
        Filter::Box { .. } => {}
        other => return refuse(&format!("the {} pixel filter (only box)", other.name())),
    }
    if s.noise_threshold.is_some() {
        return refuse("adaptive sampling (--noise-threshold)");
    }
    Ok(())
}

/// The kernel's uniform block (`Params` in path.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Params {
    dims: [u32; 4],
    seeds: [u32; 4],
    opts: [u32; 4],
    fopts: [f32; 4],
    eye: [f32; 4],
    forward: [f32; 4],
    right: [f32; 4],
    up: [f32; 4],
    lens: [f32; 4],
    sky_a: [f32; 4],
    sky_b: [f32; 4],
    sky_c: [f32; 4],
    misc: [u32; 4],
    sun_d: [f32; 4],
    sun_l: [f32; 4],
}

impl Params {
    fn new(flat: &FlatScene, camera: &Camera, settings: &RenderSettings) -> Params {
        // The camera's frame, derived as Camera::new derives it (those fields are private).
        let forward = camera.forward();
        let right = forward.cross(camera.up).normalize();
        let true_up = right.cross(forward);
        let half_height = (camera.vfov_degrees.to_radians() * 0.5).tan();
        let half_width = half_height * camera.width as f32 / camera.height as f32;
        let radius = match settings.filter {
            Filter::Box { radius } => radius,
            _ => 0.5,
        };
        let centre_only = settings.spp == 1;
        let v4 = |v: Vec3, w: f32| v.extend(w).to_array();
        Params {
            dims: [camera.width, camera.height, 0, settings.trace.max_depth],
            seeds: [
                settings.seed as u32,
                (settings.seed >> 32) as u32,
                flat.picks,
                flat.unbounded,
            ],
            opts: [
                centre_only as u32,
                flat.sky.kind,
                settings.clamp.is_some() as u32,
                flat.top_nodes,
            ],
            fopts: [
                radius,
                settings.clamp.unwrap_or(0.0),
                settings.trace.ray_epsilon,
                flat.sky.pmf,
            ],
            eye: v4(camera.eye, 0.0),
            forward: v4(forward, 0.0),
            right: v4(right, half_width),
            up: v4(true_up, half_height),
            lens: [camera.aperture_radius, camera.focus_distance, 0.0, 0.0],
            sky_a: v4(flat.sky.colours[0], 0.0),
            sky_b: v4(flat.sky.colours[1], 0.0),
            sky_c: v4(flat.sky.colours[2], 0.0),
            misc: [flat.first_unbounded, 0, sampler_code(settings.sampler), 0],
            sun_d: flat.sky.sun_d,
            sun_l: flat.sky.sun_l,
        }
    }
}

/// The kernel's sampler (`P.misc.z`): the CPU's two, value for value.
fn sampler_code(kind: SamplerKind) -> u32 {
    match kind {
        SamplerKind::Sobol => 0,
        SamplerKind::Independent => 1,
    }
}

impl Gpu {
    /// The kernel's random numbers: for pixels `0..pixels` (pixel index as the render
    /// counts it, y * width + x), sample `sample`, the first `draws` 2D draws (each
    /// `PixelSampler::next_2d`), pixel-major. For the test that they are the CPU's.
    #[doc(hidden)]
    pub fn sampler_values(
        &self,
        kind: SamplerKind,
        seed: u64,
        pixels: u32,
        sample: u32,
        draws: u32,
    ) -> Result<Vec<[f32; 2]>, GpuError> {
        let d = &self.device;
        let scope = d.push_error_scope(wgpu::ErrorFilter::Validation);
        let pipeline = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("sampler values"),
            layout: None,
            module: &self.module,
            entry_point: Some("sampler_values"),
            compilation_options: Default::default(),
            cache: None,
        });
        let mut params = Params::zeroed();
        params.dims = [pixels, 1, sample, draws];
        params.seeds = [seed as u32, (seed >> 32) as u32, 0, 0];
        params.misc = [0, 0, sampler_code(kind), 0];
        let params_buf = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let out = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sampler values"),
            size: pixels.max(1) as u64 * draws.max(1) as u64 * 16,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sampler values"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 8,
                    resource: out.as_entire_binding(),
                },
            ],
        });
        let mut enc = d.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(pixels.div_ceil(64), 1, 1);
        }
        self.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Kernel(format!("the sampler test: {e}")));
        }
        let values: Vec<[f32; 4]> = read(self, &out)?;
        Ok(values.iter().map(|v| [v[0], v[1]]).collect())
    }
}

/// One render's buffers on the device.
struct Job {
    params: Params,
    params_buf: wgpu::Buffer,
    accum: wgpu::Buffer,
    stats: wgpu::Buffer,
    bind: wgpu::BindGroup,
    width: u32,
    height: u32,
}

impl Job {
    fn new(gpu: &Gpu, flat: &FlatScene, camera: &Camera, settings: &RenderSettings) -> Job {
        let d = &gpu.device;
        let params = Params::new(flat, camera, settings);
        let storage = |label: &str, bytes: &[u8]| {
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let params_buf = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let pixels = camera.width as u64 * camera.height as u64;
        let out = |label: &str, bytes_per_pixel: u64| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: pixels * bytes_per_pixel,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                // Created zeroed: wgpu clears new buffers.
                mapped_at_creation: false,
            })
        };
        let buffers = [
            storage("nodes", bytemuck::cast_slice(&flat.nodes)),
            storage("indices", bytemuck::cast_slice(&flat.indices)),
            storage("objects", bytemuck::cast_slice(&flat.objects)),
            storage("triangles", bytemuck::cast_slice(&flat.tris)),
            storage("materials", bytemuck::cast_slice(&flat.materials)),
            storage("lights", bytemuck::cast_slice(&flat.lights)),
            storage("emitter triangles", bytemuck::cast_slice(&flat.emtris)),
        ];
        let accum = out("accumulated radiance", 16);
        let stats = out("ray counts", 8);
        // Binding 10, after the film's two: the variable-size tables (environment map, coat
        // tables), `data` in path.wgsl.
        let data = storage("data", bytemuck::cast_slice(&flat.data));
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: params_buf.as_entire_binding(),
        }];
        for (i, b) in buffers.iter().chain([&accum, &stats, &data]).enumerate() {
            entries.push(wgpu::BindGroupEntry {
                binding: i as u32 + 1,
                resource: b.as_entire_binding(),
            });
        }
        let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &gpu.pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        Job {
            params,
            params_buf,
            accum,
            stats,
            bind,
            width: camera.width,
            height: camera.height,
        }
    }

    /// Submits the pass that takes sample `index` of every pixel.
    fn pass(&self, gpu: &Gpu, index: u32) {
        let mut p = self.params;
        p.dims[2] = index;
        gpu.queue.write_buffer(&self.params_buf, 0, bytemuck::bytes_of(&p));
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&gpu.pipeline);
            pass.set_bind_group(0, &self.bind, &[]);
            pass.dispatch_workgroups(self.width.div_ceil(8), self.height.div_ceil(8), 1);
        }
        gpu.queue.submit([enc.finish()]);
    }

    /// The film (the mean of each pixel's finite samples), the rays traced and the samples
    /// dropped as not finite.
    fn read_back(&self, gpu: &Gpu) -> Result<(Film, u64, u64), GpuError> {
        let sums: Vec<[f32; 4]> = read(gpu, &self.accum)?;
        let counts: Vec<[u32; 2]> = read(gpu, &self.stats)?;
        let mut film = Film::new(self.width, self.height);
        for (p, s) in film.pixels.iter_mut().zip(&sums) {
            if s[3] > 0.0 {
                *p = [s[0] / s[3], s[1] / s[3], s[2] / s[3]];
            }
        }
        let rays = counts.iter().map(|c| c[0] as u64).sum();
        let non_finite = counts.iter().map(|c| c[1] as u64).sum();
        Ok((film, rays, non_finite))
    }
}

/// Copies a storage buffer into a mappable one and reads it.
fn read<T: Pod>(gpu: &Gpu, buffer: &wgpu::Buffer) -> Result<Vec<T>, GpuError> {
    let size = buffer.size();
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("read back"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
    gpu.queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        // The receiver waits below; a send can only fail if it is gone, and then no one
        // needs the answer.
        let _ = tx.send(r);
    });
    gpu.wait()?;
    match rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(GpuError::Kernel(format!("reading the film back: {e}"))),
        Err(_) => return Err(GpuError::Kernel("reading the film back: no answer from the GPU".into())),
    }
    let data = match staging.get_mapped_range(..) {
        Ok(view) => bytemuck::cast_slice::<u8, T>(&view).to_vec(),
        Err(e) => return Err(GpuError::Kernel(format!("reading the film back: {e}"))),
    };
    staging.unmap();
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel's camera_ray (pinhole), in Rust, from the parameters it reads.
    fn kernel_ray(p: &Params, x: f32, y: f32) -> Vec3 {
        let v = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
        let sx = (2.0 * x / p.dims[0] as f32 - 1.0) * p.right[3];
        let sy = (1.0 - 2.0 * y / p.dims[1] as f32) * p.up[3];
        (v(p.forward) + sx * v(p.right) + sy * v(p.up)).normalize()
    }

    #[test]
    fn the_kernel_camera_frame_is_the_cpu_camera_frame() {
        // The camera's frame is private to glint-core; Params derives it again: they must agree.
        let cam = Camera::new(
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(-0.5, 0.2, 0.1),
            Vec3::Y,
            50.0,
            40,
            30,
        )
        .unwrap();
        let flat = FlatScene::new(&Scene::new()).unwrap();
        let p = Params::new(&flat, &cam, &RenderSettings::default());
        for (x, y) in [(0.0, 0.0), (20.0, 15.0), (39.5, 3.25), (7.0, 29.9)] {
            let (a, b) = (kernel_ray(&p, x, y), cam.ray(x, y).dir);
            assert!((a - b).abs().max_element() < 1e-6, "({x}, {y}): {a} vs {b}");
        }
    }

    #[test]
    fn settings_the_kernel_lacks_are_refused_by_name() {
        let path = RenderSettings {
            integrator: Integrator::Path,
            ..RenderSettings::default()
        };
        assert!(check_settings(&path).is_ok());
        let adaptive = RenderSettings {
            noise_threshold: Some(0.01),
            ..path
        };
        let e = check_settings(&adaptive).unwrap_err().to_string();
        assert!(e.contains("adaptive sampling"), "{e}");
        let zero = RenderSettings { spp: 0, ..path };
        assert!(matches!(check_settings(&zero), Err(GpuError::Settings(_))));
    }
}
