//! glint's path tracer on the GPU: a WGSL compute kernel (`src/path.wgsl`) run through
//! `wgpu`, on any adapter wgpu finds (Vulkan, Metal, DirectX 12; on machines without a GPU,
//! Mesa's lavapipe, a CPU Vulkan driver). It takes the same [`Scene`], [`Camera`] and
//! [`RenderSettings`] as [`glint_core::render::render`] and returns the same [`Film`] and
//! [`RenderStats`].
//!
//! What it implements, and what it refuses (the scene is never rendered with a feature
//! silently dropped: [`GpuError::Unsupported`] names the feature and who uses it): see
//! docs/gpu.md. In short: the path integrator with next-event estimation and MIS, Russian
//! roulette (and, in the megakernel, Whitted's ray tracer and the normals and depth views:
//! the entry point `classic`, the CPU's rays from the CPU's random numbers); spheres, quads, planes, triangle meshes (smooth normals too) and instances of
//! them (two-level BVH), vertex colours, back-face culling; diffuse, mirror, smooth and rough
//! (GGX) conductor, smooth and rough dielectric, smooth and rough plastic and glTF
//! metallic-roughness materials (normal maps too), with constant, checker and image textures;
//! point, spot, directional, sphere, quad and mesh lights (textured emission too); constant,
//! gradient and sun skies and importance-sampled environment maps; every pixel filter; pinhole
//! and thin-lens cameras.
//!
//! Two drivers of one path tracer ([`GpuKernel`]): the megakernel (one invocation follows one
//! sample's whole path; the default, and what the browser runs) and, natively, a wavefront
//! (generate / extend / shade / connect stages over queues of live paths, in waves of at most
//! a few million paths). Both call the same WGSL functions and give the same image bit for
//! bit. One pass takes one sample of every pixel; passes accumulate into the film on the GPU
//! (progressive).
//!
//! Random numbers: the CPU's samplers (Owen-scrambled Sobol, independent PCG32), value for
//! value; images still agree with the CPU's statistically, not bit for bit (f32 arithmetic
//! in another order). They are deterministic for a seed on one adapter (each pixel adds its
//! samples in order).
//!
//! Dependencies, and why: `wgpu` (pinned to 30.0.2, the newest that resolves from the index
//! on the development machines) is the one portable GPU compute API for Rust, native and in
//! browsers (WebGPU), with WGSL as its shading language; `pollster` blocks on wgpu's futures
//! (adapter and device requests, buffer mapping) without pulling an async runtime into a
//! synchronous renderer; `bytemuck` turns the `#[repr(C)]` scene structs into the bytes of
//! the storage buffers without `unsafe`.
//!
//! Cargo feature `device` (on by default): the wgpu host (`Gpu`, `adapters`, `render`).
//! Without it (`default-features = false`) the crate is the kernel's source and the scene's
//! layout only ([`kernel`]: [`Kernel`], its buffer list and parameters), with no wgpu: that is
//! what `crates/glint-wasm` builds for the browser, whose WebGPU runs the same kernel on the
//! same buffers.

mod bvh;
#[cfg(feature = "device")]
mod device;
mod flatten;
pub mod kernel;
#[cfg(test)]
#[path = "../../glint-io/tests/common/skip.rs"]
mod skip;
#[cfg(feature = "device")]
mod wavefront;

#[cfg(feature = "device")]
pub use device::{adapters, AdapterSummary, Gpu};
pub use flatten::Unsupported;
pub use kernel::bug;
pub use kernel::{BufferKind, Kernel, KernelBuffer};

#[cfg(feature = "device")]
use glint_core::camera::Camera;
#[cfg(feature = "device")]
use glint_core::film::Film;
use glint_core::render::RenderSettings;
#[cfg(feature = "device")]
use glint_core::render::RenderStats;
use glint_core::scene::Scene;

/// Which driver of the path tracer runs on the device (`--gpu-kernel`). Both run the same
/// WGSL functions and give the same image bit for bit; they differ in speed only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum GpuKernel {
    /// One invocation per pixel follows its sample's whole path (`main` in path.wgsl). The
    /// default until the wavefront has been timed on a real GPU (docs/perf-gpu.md).
    #[default]
    Megakernel,
    /// The wavefront: one dispatch per stage over queues of live paths (docs/gpu.md). Native
    /// only (the browser runs the megakernel).
    Wavefront,
}

impl GpuKernel {
    /// Both, in the order `glint bench gpu --gpu-kernel both` times them.
    pub const ALL: [GpuKernel; 2] = [GpuKernel::Megakernel, GpuKernel::Wavefront];

    /// The name on the command line and in Python ("megakernel", "wavefront").
    pub fn name(self) -> &'static str {
        match self {
            GpuKernel::Megakernel => "megakernel",
            GpuKernel::Wavefront => "wavefront",
        }
    }
}

impl std::str::FromStr for GpuKernel {
    type Err = String;
    fn from_str(s: &str) -> Result<GpuKernel, String> {
        GpuKernel::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown GPU kernel '{s}' (choose megakernel or wavefront)"))
    }
}

/// How the device renders, beyond the scene's [`RenderSettings`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuOptions {
    pub kernel: GpuKernel,
    /// The wavefront's wave: at most this many paths (pixels) in flight per dispatch. `None`:
    /// the largest the adapter's limits allow, up to [`WAVE_PATHS`]. Smaller is for tests.
    pub wave_paths: Option<u32>,
}

/// The wavefront's default largest wave, in paths: 2^20 (a 1024x1024 film in one wave),
/// about 250 MiB of path state; the adapter's binding limit may make it smaller (lavapipe's
/// and WebGPU's default 128 MiB hold 932,067 of the 144-byte paths).
pub const WAVE_PATHS: u32 = 1 << 20;

/// Why the GPU could not render.
#[derive(Debug)]
pub enum GpuError {
    /// No adapter: wgpu found no GPU driver.
    NoAdapter(String),
    /// The adapter would not give a device, or lacks a limit the kernel needs.
    Device(String),
    /// The scene or the settings use what the kernel does not implement.
    Unsupported(Unsupported),
    /// The settings are invalid (zero samples per pixel).
    Settings(String),
    /// The kernel failed to compile or run, or its results could not be read back.
    Kernel(String),
}

/// What to tell a person on a machine without an adapter.
pub const NO_ADAPTER_HINT: &str = "no GPU adapter found: install a Vulkan driver for your GPU, or Mesa's CPU \
     Vulkan driver lavapipe (Debian/Ubuntu: apt-get install mesa-vulkan-drivers), or use --device cpu";

impl std::fmt::Display for GpuError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GpuError::NoAdapter(e) => write!(f, "{NO_ADAPTER_HINT} ({e})"),
            GpuError::Device(e) => write!(f, "GPU device: {e}"),
            GpuError::Unsupported(u) => u.fmt(f),
            GpuError::Settings(e) => f.write_str(e),
            GpuError::Kernel(e) => write!(f, "GPU kernel: {e}"),
        }
    }
}

impl std::error::Error for GpuError {}

impl From<Unsupported> for GpuError {
    fn from(u: Unsupported) -> GpuError {
        GpuError::Unsupported(u)
    }
}

/// Renders on the default adapter (a high-performance one where there is a choice): opens
/// it, renders, closes it. To render several images, keep a [`Gpu`].
#[cfg(feature = "device")]
pub fn render(scene: &Scene, camera: &Camera, settings: &RenderSettings) -> Result<(Film, RenderStats), GpuError> {
    Gpu::new()?.render(scene, camera, settings, &|_| {})
}

/// Refuses a choice of kernel the settings cannot use: the wavefront's stages are the path
/// tracer's; the other integrators run in the megakernel.
#[cfg(feature = "device")]
pub(crate) fn check_options(settings: &RenderSettings, options: &GpuOptions) -> Result<(), GpuError> {
    match (options.kernel, settings.integrator) {
        (GpuKernel::Wavefront, i) if i != glint_core::integrator::Integrator::Path => {
            Err(GpuError::Unsupported(Unsupported {
                feature: format!(
                    "the {} integrator in the wavefront kernel (its stages are the path tracer's; the megakernel runs it)",
                    i.name()
                ),
                user: "the render settings".into(),
            }))
        }
        _ => Ok(()),
    }
}

/// Refuses what the kernel lacks before looking for an adapter (so that a refusal reads
/// the same on a machine without one), then renders on the process's shared device (opened,
/// and the kernel compiled, on first use). Returns the film, the stats and the adapter.
#[cfg(feature = "device")]
pub fn render_checked(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &(dyn Fn(glint_core::render::Progress) + Sync),
) -> Result<(Film, RenderStats, AdapterSummary), GpuError> {
    let mut acc = glint_core::film::Accumulator::new(camera.width, camera.height);
    let control = glint_core::render::RenderControl::new(progress);
    let (stats, _, adapter) = render_checked_with(scene, camera, settings, &GpuOptions::default(), &mut acc, &control)?;
    Ok((acc.film(), stats, adapter))
}

/// What every front end (`glint render --device gpu [--gpu-kernel ...]`, Python's
/// `glint.render(device="gpu")`) calls: [`render_checked`] with a choice of kernel
/// ([`GpuOptions`]), continuing the render in `acc` (fresh, or a GPU checkpoint's state)
/// under `control` (progress, cancel, checkpoints between passes) as
/// [`Gpu::render_progressive`] does.
#[cfg(feature = "device")]
pub fn render_checked_with(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    options: &GpuOptions,
    acc: &mut glint_core::film::Accumulator,
    control: &glint_core::render::RenderControl,
) -> Result<(RenderStats, glint_core::render::StopReason, AdapterSummary), GpuError> {
    // Laid out (and so refused, by name) before an adapter is looked for; once.
    let kernel = Kernel::new(scene, camera, settings)?;
    check_options(settings, options)?;
    let gpu = shared()?;
    let (stats, reason) = gpu.render_kernel(kernel, settings, options, acc, control)?;
    Ok((stats, reason, gpu.adapter().clone()))
}

/// The fingerprint a GPU render's checkpoints carry, from the CPU's for the same scene and
/// settings (`glint_io::render_settings::fingerprint`): a different one, so that a CPU render
/// never resumes a GPU checkpoint nor the other way round (their sums are each device's
/// own; a resumed render is the uninterrupted one bit for bit only on the device that began
/// it). Both kernels give the same bits, so they share it.
pub fn checkpoint_fingerprint(cpu: u64) -> u64 {
    glint_core::sampling::mix64(cpu ^ 0x6770_755f_636b_7074)
}

/// The process's device, opened once: opening compiles the kernel, which takes seconds on
/// lavapipe, and Python renders many images in one process. A failure is not kept, so that
/// a driver installed meanwhile is found by the next call.
#[cfg(feature = "device")]
pub fn shared() -> Result<std::sync::Arc<Gpu>, GpuError> {
    use std::sync::{Arc, Mutex};
    static SHARED: Mutex<Option<Arc<Gpu>>> = Mutex::new(None);
    let mut slot = SHARED.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(g) = slot.as_ref() {
        return Ok(g.clone());
    }
    let g = Arc::new(Gpu::new()?);
    *slot = Some(g.clone());
    Ok(g)
}

/// The error for an option of a front end that the GPU path does not take, in one wording:
/// `device` is how that front end names the GPU (`--device gpu`, `device="gpu"`), `option`
/// the option as it is written there, `cpu` how to choose the CPU.
pub fn option_refusal(device: &str, option: &str, cpu: &str) -> String {
    format!("{device} does not support {option} yet (docs/gpu.md); use {cpu}")
}

/// Checks that the kernel can render `scene` with `settings`, without a GPU: the refusal it
/// would give, if any.
pub fn check(scene: &Scene, settings: &RenderSettings) -> Result<(), GpuError> {
    kernel::check_settings(settings)?;
    flatten::FlatScene::new(scene)?;
    Ok(())
}
