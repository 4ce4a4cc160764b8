//! The wgpu side: adapters, the device, the kernel's pipeline, the buffers, the passes and
//! reading the film back.

use crate::kernel::{BufferKind, Kernel, ACCUM, ENTRY_POINT, KERNEL_WGSL, STATS};
use crate::{GpuError, GpuKernel, GpuOptions};
use glint_core::camera::Camera;
use glint_core::film::{Accumulator, Film};
use glint_core::render::{Progress, RenderControl, RenderSettings, RenderStats, StopReason};
use glint_core::sampling::sampler::SamplerKind;
use glint_core::scene::Scene;
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// The wavefront's pipelines, compiled on its first render (seconds on lavapipe, so
    /// megakernel-only users never pay for them).
    wavefront: std::sync::OnceLock<Result<crate::wavefront::Pipelines, String>>,
    /// The other integrators' pipeline (`classic` in path.wgsl), compiled on their first
    /// render.
    classic: std::sync::OnceLock<Result<wgpu::ComputePipeline, String>>,
}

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
        let storage = crate::kernel::layout()
            .iter()
            .filter(|(_, kind)| *kind != BufferKind::Uniform)
            .count() as u32;
        if limits.max_storage_buffers_per_shader_stage < storage {
            return Err(GpuError::Device(format!(
                "the adapter allows {} storage buffers per shader stage; the kernel needs {storage}",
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
            source: wgpu::ShaderSource::Wgsl(KERNEL_WGSL.into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("path tracer"),
            layout: None,
            module: &module,
            entry_point: Some(ENTRY_POINT),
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
            wavefront: std::sync::OnceLock::new(),
            classic: std::sync::OnceLock::new(),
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
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<(Film, RenderStats), GpuError> {
        let (acc, stats) = self.render_fresh(scene, camera, settings, &GpuOptions::default(), progress, None, 0)?;
        Ok((acc.film(), stats))
    }

    /// [`Gpu::render`] with a choice of kernel and wave size ([`GpuOptions`]), stopping after
    /// the pass during which `cancel` (if any) becomes true; the whole result, as the CPU's
    /// renderer gathers it: the pixels' sums and the auxiliary images' ([`Accumulator`]:
    /// `film()` is the image; the front ends write the auxiliary images and denoise from it).
    pub fn render_with(
        &self,
        scene: &Scene,
        camera: &Camera,
        settings: &RenderSettings,
        options: &GpuOptions,
        progress: &(dyn Fn(Progress) + Sync),
        cancel: Option<&AtomicBool>,
    ) -> Result<(Accumulator, RenderStats), GpuError> {
        self.render_fresh(scene, camera, settings, options, progress, cancel, 0)
    }

    /// [`Gpu::render`] with a deliberate bug in the kernel (`bug` > 0, see [`crate::bug`]):
    /// the wrong renders that the agreement tests must reject (their negative controls). 0
    /// is [`Gpu::render`] itself.
    #[doc(hidden)]
    pub fn render_with_bug(
        &self,
        scene: &Scene,
        camera: &Camera,
        settings: &RenderSettings,
        progress: &(dyn Fn(Progress) + Sync),
        bug: u32,
    ) -> Result<(Film, RenderStats), GpuError> {
        let (acc, stats) = self.render_fresh(scene, camera, settings, &GpuOptions::default(), progress, None, bug)?;
        Ok((acc.film(), stats))
    }

    /// [`Gpu::render_with_bug`] with a choice of kernel: the negative controls on the wavefront.
    #[doc(hidden)]
    pub fn render_with_options_and_bug(
        &self,
        scene: &Scene,
        camera: &Camera,
        settings: &RenderSettings,
        options: &GpuOptions,
        bug: u32,
    ) -> Result<(Film, RenderStats), GpuError> {
        let (acc, stats) = self.render_fresh(scene, camera, settings, options, &|_| {}, None, bug)?;
        Ok((acc.film(), stats))
    }

    /// Continues the render in `acc` as the CPU's `glint_core::render::render_progressive`
    /// does: from nothing (a fresh accumulator) or from the state of an earlier GPU render of
    /// the same scene and settings (a checkpoint: every pixel has the same number of samples,
    /// the passes done), until `settings.spp` passes, the time limit or `control.cancel`;
    /// `control.checkpoint` sees the state between passes at most that often (each look reads
    /// the outputs back). A resumed render's image is the uninterrupted one's bit for bit:
    /// the sums go back to the GPU as the f32 they were.
    pub fn render_progressive(
        &self,
        scene: &Scene,
        camera: &Camera,
        settings: &RenderSettings,
        options: &GpuOptions,
        acc: &mut Accumulator,
        control: &RenderControl,
    ) -> Result<(RenderStats, StopReason), GpuError> {
        self.render_kernel(Kernel::new(scene, camera, settings)?, settings, options, acc, control)
    }

    /// A fresh render: [`Gpu::render_progressive`] from nothing, the state returned.
    #[allow(clippy::too_many_arguments)]
    fn render_fresh(
        &self,
        scene: &Scene,
        camera: &Camera,
        settings: &RenderSettings,
        options: &GpuOptions,
        progress: &(dyn Fn(Progress) + Sync),
        cancel: Option<&AtomicBool>,
        bug: u32,
    ) -> Result<(Accumulator, RenderStats), GpuError> {
        let mut acc = Accumulator::new(camera.width, camera.height);
        let control = RenderControl {
            progress,
            cancel,
            checkpoint: None,
        };
        let mut kernel = Kernel::new(scene, camera, settings)?;
        kernel.set_bug(bug);
        let (stats, _) = self.render_kernel(kernel, settings, options, &mut acc, &control)?;
        Ok((acc, stats))
    }

    /// [`Gpu::render_progressive`] of a scene already laid out for the kernel (`kernel`, made
    /// by [`Kernel::new`] with the same `settings`): what a front end calls when it has made
    /// the kernel itself, to refuse what it lacks before opening a device.
    pub fn render_kernel(
        &self,
        mut kernel: Kernel,
        settings: &RenderSettings,
        options: &GpuOptions,
        acc: &mut Accumulator,
        control: &RenderControl,
    ) -> Result<(RenderStats, StopReason), GpuError> {
        crate::check_options(settings, options)?;
        let first = resumed_passes(acc, kernel.width, kernel.height)?;
        if first > 0 {
            kernel.restore(acc)?;
        }
        self.check_sizes(&kernel)?;
        let wave = match options.kernel {
            GpuKernel::Megakernel => None,
            GpuKernel::Wavefront => Some(self.wavefront_pipelines()?),
        };
        let mega = self.megakernel(&kernel)?;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let layout = match wave {
            None => mega.get_bind_group_layout(0),
            Some(w) => w.scene_layout.clone(),
        };
        let job = Job::new(self, kernel, &layout);
        let wave_job = wave.map(|w| crate::wavefront::WaveJob::new(self, w, &job, options.wave_paths));
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Kernel(format!("could not set up the scene's buffers: {e}")));
        }
        let start = Instant::now();
        let mut last_look = Instant::now();
        let pixels = job.kernel.width as u64 * job.kernel.height as u64;
        let mut passes = first;
        let cancelled = || control.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
        while passes < settings.spp {
            match &wave_job {
                None => job.pass(self, mega, passes),
                Some(w) => w.pass(self, &job, passes)?,
            }
            passes += 1;
            self.wait()?;
            (control.progress)(Progress {
                samples_done: passes as u64 * pixels,
                samples_total: settings.spp as u64 * pixels,
                rays: 0,
                pass: passes - 1,
            });
            if settings.time_limit.is_some_and(|t| start.elapsed().as_secs_f32() >= t) || cancelled() {
                break;
            }
            // Adaptive sampling: every pixel may have converged at the end of a round.
            if settings.noise_threshold.is_some()
                && passes < settings.spp
                && glint_core::render::round_end(passes - 1, settings.spp) == passes
                && job.read_back(self)?.0.pixels.iter().all(|p| p.converged)
            {
                break;
            }
            if let Some((every, look)) = control.checkpoint {
                if passes < settings.spp && last_look.elapsed() >= every {
                    *acc = job.read_back(self)?.0;
                    look(acc);
                    last_look = Instant::now();
                }
            }
        }
        let (state, rays, non_finite) = job.read_back(self)?;
        let taken = state.total_samples() - acc.total_samples();
        *acc = state;
        let stats = RenderStats {
            rays,
            non_finite_samples: non_finite,
            samples: taken,
            passes: passes - first,
        };
        let reason = if passes >= settings.spp || acc.pixels.iter().all(|p| p.converged) {
            StopReason::Finished
        } else if cancelled() {
            StopReason::Cancelled
        } else {
            StopReason::TimeLimit
        };
        Ok((stats, reason))
    }

    /// Textures are the CPU's own texels (palettised from 8-bit sources, 4 bytes a texel; else
    /// f32 RGBA, 16): large ones can pass what one binding may hold; say so rather than fail
    /// in wgpu's validation.
    fn check_sizes(&self, kernel: &Kernel) -> Result<(), GpuError> {
        let limits = self.device.limits();
        let most = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
        match kernel.buffers.iter().find(|b| b.bytes.len() as u64 > most) {
            Some(b) => Err(GpuError::Unsupported(crate::Unsupported {
                feature: format!(
                    "a {} buffer of {} MiB (this adapter binds at most {} MiB)",
                    b.name,
                    b.bytes.len() >> 20,
                    most >> 20
                ),
                user: "the scene".to_string(),
            })),
            None => Ok(()),
        }
    }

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
        let params = crate::kernel::sampler_params(kind, seed, pixels, sample, draws);
        let params_buf = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: &params,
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
        let bytes = read(self, &out)?;
        let f = |c: &[u8]| f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        Ok(bytes.chunks_exact(16).map(|v| [f(&v[..4]), f(&v[4..8])]).collect())
    }

    /// The megakernel pipeline of `kernel`'s entry point: the path tracer's, compiled with
    /// the device, or the other integrators' (compiled on first use, then kept).
    fn megakernel(&self, kernel: &Kernel) -> Result<&wgpu::ComputePipeline, GpuError> {
        if kernel.entry_point() == ENTRY_POINT {
            return Ok(&self.pipeline);
        }
        self.classic
            .get_or_init(|| {
                let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
                let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("classic integrators"),
                    layout: None,
                    module: &self.module,
                    entry_point: Some(crate::kernel::CLASSIC_ENTRY_POINT),
                    compilation_options: Default::default(),
                    cache: None,
                });
                match pollster::block_on(scope.pop()) {
                    Some(e) => Err(e.to_string()),
                    None => Ok(pipeline),
                }
            })
            .as_ref()
            .map_err(|e| GpuError::Kernel(format!("the kernel's {} entry point: {e}", kernel.entry_point())))
    }

    /// The wavefront's pipelines (compiled on first use, then kept).
    fn wavefront_pipelines(&self) -> Result<&crate::wavefront::Pipelines, GpuError> {
        self.wavefront
            .get_or_init(|| crate::wavefront::Pipelines::new(self).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| GpuError::Kernel(format!("the wavefront kernel: {e}")))
    }

    pub(crate) fn device(&self) -> &wgpu::Device {
        &self.device
    }

    pub(crate) fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    pub(crate) fn module(&self) -> &wgpu::ShaderModule {
        &self.module
    }

    pub(crate) fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Kernel(format!("waiting for the GPU: {e}")))
    }
}

/// One render's buffers on the device, created and bound by walking the kernel's buffer
/// list ([`Kernel::buffers`]): a buffer added there is bound here without a change.
pub(crate) struct Job {
    pub(crate) kernel: Kernel,
    buffers: Vec<wgpu::Buffer>,
    pub(crate) bind: wgpu::BindGroup,
}

impl Job {
    /// `layout`: the megakernel pipeline's own (auto) layout of group 0, or the wavefront's
    /// explicit one (the same bindings; its stages share one layout).
    fn new(gpu: &Gpu, kernel: Kernel, layout: &wgpu::BindGroupLayout) -> Job {
        let d = &gpu.device;
        let buffers: Vec<wgpu::Buffer> = kernel
            .buffers
            .iter()
            .map(|b| {
                let usage = match b.kind {
                    BufferKind::Uniform => wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    BufferKind::Storage => wgpu::BufferUsages::STORAGE,
                    BufferKind::Output => wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                };
                d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(b.name),
                    contents: &b.bytes,
                    usage,
                })
            })
            .collect();
        let entries: Vec<wgpu::BindGroupEntry> = kernel
            .buffers
            .iter()
            .zip(&buffers)
            .map(|(b, buf)| wgpu::BindGroupEntry {
                binding: b.binding,
                resource: buf.as_entire_binding(),
            })
            .collect();
        let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout,
            entries: &entries,
        });
        Job { kernel, buffers, bind }
    }

    /// Writes the parameters of the pass that takes sample `index` of every pixel.
    pub(crate) fn write_params(&self, gpu: &Gpu, index: u32) {
        for (b, buf) in self.kernel.buffers.iter().zip(&self.buffers) {
            if b.kind == BufferKind::Uniform {
                gpu.queue.write_buffer(buf, 0, &self.kernel.params(index));
            }
        }
    }

    fn named(&self, name: &str) -> Result<&wgpu::Buffer, GpuError> {
        self.kernel
            .buffers
            .iter()
            .position(|b| b.name == name)
            .map(|i| &self.buffers[i])
            .ok_or_else(|| GpuError::Kernel(format!("the kernel has no buffer '{name}'")))
    }

    /// Submits the pass that takes sample `index` of every pixel.
    fn pass(&self, gpu: &Gpu, pipeline: &wgpu::ComputePipeline, index: u32) {
        self.write_params(gpu, index);
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &self.bind, &[]);
            let [x, y] = self.kernel.workgroups();
            pass.dispatch_workgroups(x, y, 1);
        }
        gpu.queue.submit([enc.finish()]);
    }

    /// The state so far ([`Kernel::accumulator`]), the rays traced and the samples dropped
    /// as not finite.
    fn read_back(&self, gpu: &Gpu) -> Result<(Accumulator, u64, u64), GpuError> {
        let stats = read(gpu, self.named(STATS)?)?;
        let acc = self.kernel.accumulator(&read(gpu, self.named(ACCUM)?)?, &stats)?;
        let (rays, non_finite) = Kernel::counts(&stats);
        Ok((acc, rays, non_finite))
    }
}

/// Copies a storage buffer into a mappable one and reads it.
fn read(gpu: &Gpu, buffer: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
    read_start(gpu, buffer, buffer.size())
}

/// Reads the first `size` bytes of a buffer (a multiple of 4).
pub(crate) fn read_start(gpu: &Gpu, buffer: &wgpu::Buffer, size: u64) -> Result<Vec<u8>, GpuError> {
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
        Ok(view) => view.to_vec(),
        Err(e) => return Err(GpuError::Kernel(format!("reading the film back: {e}"))),
    };
    staging.unmap();
    Ok(data)
}

/// The passes an accumulator to continue from has done: 0 for a fresh one; for a checkpoint
/// of a GPU render, the samples of every pixel still sampling, which must be the same (one
/// per pass; pixels adaptive sampling stopped have at most as many), and the image's size.
/// A CPU render's checkpoint cannot reach here (its fingerprint differs:
/// `glint_gpu::checkpoint_fingerprint`), but an accumulator from elsewhere is refused too.
fn resumed_passes(acc: &Accumulator, width: u32, height: u32) -> Result<u32, GpuError> {
    if (acc.width, acc.height) != (width, height) {
        return Err(GpuError::Settings(format!(
            "the state to continue from is {}x{}, the image {width}x{height}",
            acc.width, acc.height
        )));
    }
    let first = acc.pixels.iter().map(|p| p.samples).max().unwrap_or(0);
    if acc.pixels.iter().any(|p| {
        if p.converged {
            p.samples > first
        } else {
            p.samples != first
        }
    }) {
        return Err(GpuError::Settings(
            "the state to continue from was not made on the GPU (its pixels have different sample counts)".into(),
        ));
    }
    Ok(first)
}
