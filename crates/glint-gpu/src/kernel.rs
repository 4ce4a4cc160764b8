//! The kernel's interface, for any host: the WGSL source, and every buffer it binds as one
//! list of (binding, kind, bytes). The native host (`device.rs`, through wgpu) and the
//! browser (`crates/glint-wasm` hands the same list to `web/js/gpu.js`, through WebGPU) both
//! create and bind the buffers by walking that list, so a buffer added here (with its
//! `@binding` in path.wgsl) reaches both without a change to either host. Nothing here needs
//! wgpu: it builds for wasm32-unknown-unknown with `default-features = false`.
//!
//! A render is: create every buffer of [`Kernel::buffers`] with its bytes; then for each pass
//! `k` (one sample of every pixel), write [`Kernel::params`]`(k)` into the uniform buffer
//! and dispatch [`Kernel::workgroups`]; at the end (or after any pass) read the outputs back
//! and turn them into a film with [`Kernel::film`] and [`Kernel::counts`].

use crate::flatten::FlatScene;
use crate::{GpuError, Unsupported};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use glint_core::camera::Camera;
use glint_core::film::{Accumulator, Film};
use glint_core::filter::{AxisTable, Filter, FilterSampler};
use glint_core::integrator::Integrator;
use glint_core::render::RenderSettings;
use glint_core::sampling::sampler::SamplerKind;
use glint_core::scene::Scene;

/// The path tracer's WGSL source: the one kernel, run natively and in the browser.
pub const KERNEL_WGSL: &str = include_str!("path.wgsl");
/// The path tracer's entry point (the megakernel).
pub const ENTRY_POINT: &str = "main";
/// The entry point of the other integrators (Whitted's, the normals and depth views): the
/// same buffers and passes, its own pipeline ([`Kernel::entry_point`]).
pub const CLASSIC_ENTRY_POINT: &str = "classic";
/// `@workgroup_size` of the entry points (x, y): one invocation per pixel.
pub const WORKGROUP_SIZE: [u32; 2] = [8, 8];
/// The output the film is read from: per pixel, the sum of the finite samples' radiance
/// (xyz) and their number (w), as four f32.
pub const ACCUM: &str = "accum";
/// The storage buffer of the variable-size tables and textures.
pub const DATA: &str = "data";
/// The output of per-pixel counts and sums (`PixelStats` in path.wgsl): rays traced, samples
/// dropped as not finite, the sums over the finite samples of the auxiliary depth, albedo
/// and normal and of the luminance and its square, the samples taken, and whether adaptive
/// sampling stopped the pixel (see [`Kernel::accumulator`]).
pub const STATS: &str = "stats";
/// Bytes per pixel of [`STATS`].
pub const STATS_BYTES: usize = 64;

/// How the kernel declares a buffer, and so how a host creates it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BufferKind {
    /// `var<uniform>`: the parameters, rewritten before every pass ([`Kernel::params`]).
    Uniform,
    /// `var<storage, read>`: the scene, written once.
    Storage,
    /// `var<storage, read_write>`: starts zeroed (its bytes are zeros), the passes add to
    /// it, the host reads it back (copy source).
    Output,
}

impl BufferKind {
    /// The name the browser side reads ("uniform", "storage", "output").
    pub fn name(self) -> &'static str {
        match self {
            BufferKind::Uniform => "uniform",
            BufferKind::Storage => "storage",
            BufferKind::Output => "output",
        }
    }
}

/// One buffer of bind group 0.
#[derive(Clone, Debug)]
pub struct KernelBuffer {
    /// `@binding(n)` in path.wgsl.
    pub binding: u32,
    pub kind: BufferKind,
    /// A label for debuggers and errors; outputs are found by it ([`ACCUM`], [`STATS`]).
    pub name: &'static str,
    /// The initial contents (never empty: wgpu and WebGPU refuse empty bindings).
    pub bytes: Vec<u8>,
}

/// A scene, camera and settings laid out for the kernel.
pub struct Kernel {
    pub buffers: Vec<KernelBuffer>,
    pub width: u32,
    pub height: u32,
    params: Params,
    integrator: Integrator,
}

impl Kernel {
    /// Refuses, by name, what the kernel does not implement (settings, then the scene), and
    /// lays out the rest. The sample index of a pass is the only thing that changes between
    /// passes: the image after passes 0..n is the same whatever host runs them.
    pub fn new(scene: &Scene, camera: &Camera, settings: &RenderSettings) -> Result<Kernel, GpuError> {
        check_settings(settings)?;
        let mut flat = FlatScene::new(scene)?;
        let filter = flatten_filter(settings, &mut flat.data);
        let params = Params::new(&flat, camera, settings, filter);
        let pixels = camera.width as usize * camera.height as usize;
        let storage = |binding, name, bytes: &[u8]| KernelBuffer {
            binding,
            kind: BufferKind::Storage,
            name,
            bytes: bytes.to_vec(),
        };
        let output = |binding, name, bytes_per_pixel: usize| KernelBuffer {
            binding,
            kind: BufferKind::Output,
            name,
            bytes: vec![0; pixels.max(1) * bytes_per_pixel],
        };
        use bytemuck::cast_slice;
        // The one list of the kernel's bindings: each number is its `@binding` in path.wgsl.
        let buffers = vec![
            KernelBuffer {
                binding: 0,
                kind: BufferKind::Uniform,
                name: "params",
                bytes: bytemuck::bytes_of(&params).to_vec(),
            },
            storage(1, "nodes", cast_slice(&flat.nodes)),
            storage(2, "indices", cast_slice(&flat.indices)),
            storage(3, "objects", cast_slice(&flat.objects)),
            storage(4, "triangles", cast_slice(&flat.tris)),
            storage(5, "materials", cast_slice(&flat.materials)),
            storage(6, "lights", cast_slice(&flat.lights)),
            storage(7, "emitter triangles", cast_slice(&flat.emtris)),
            output(8, ACCUM, 16),
            output(9, STATS, STATS_BYTES),
            // The variable-size tables (environment map, coat tables, textures), `data` in
            // path.wgsl: one buffer, so the kernel stays within WebGPU's storage-buffer limit.
            storage(10, DATA, cast_slice(&flat.data)),
        ];
        Ok(Kernel {
            buffers,
            width: camera.width,
            height: camera.height,
            params,
            integrator: settings.integrator,
        })
    }

    /// The entry point that runs the settings' integrator: [`ENTRY_POINT`] for the path
    /// tracer, [`CLASSIC_ENTRY_POINT`] for the others.
    pub fn entry_point(&self) -> &'static str {
        match self.integrator {
            Integrator::Path => ENTRY_POINT,
            _ => CLASSIC_ENTRY_POINT,
        }
    }

    /// Turns on a deliberate bug of the kernel (see [`bug`]; 0 is none): the wrong renders
    /// the agreement tests must reject, as their negative controls. Nothing else sets it.
    #[doc(hidden)]
    pub fn set_bug(&mut self, bug: u32) {
        self.params.misc[1] = bug;
    }

    /// The uniform buffer's bytes for the pass that takes sample `index` of every pixel.
    pub fn params(&self, index: u32) -> Vec<u8> {
        let mut p = self.params;
        p.dims[2] = index;
        bytemuck::bytes_of(&p).to_vec()
    }

    /// The path's largest number of segments (`max_depth`): the wavefront's bounces.
    pub fn max_depth(&self) -> u32 {
        self.params.dims[3]
    }

    /// The workgroups of one pass (x, y): the image covered by 8x8 tiles.
    pub fn workgroups(&self) -> [u32; 2] {
        [
            self.width.div_ceil(WORKGROUP_SIZE[0]),
            self.height.div_ceil(WORKGROUP_SIZE[1]),
        ]
    }

    /// How many storage buffers (read-only and outputs) the kernel binds: an adapter must
    /// allow that many per shader stage.
    pub fn storage_buffers(&self) -> u32 {
        self.buffers.iter().filter(|b| b.kind != BufferKind::Uniform).count() as u32
    }

    /// The buffer named `name`.
    pub fn buffer(&self, name: &str) -> Option<&KernelBuffer> {
        self.buffers.iter().find(|b| b.name == name)
    }

    /// The film from the [`ACCUM`] output's bytes: each pixel's weighted mean of its finite
    /// samples (black where their weights sum to zero). Bytes are read little-endian whatever their alignment.
    pub fn film(&self, accum: &[u8]) -> Result<Film, GpuError> {
        Ok(self.sums(accum)?.film())
    }

    /// The pixels' sums of weighted radiance and of the weights from the [`ACCUM`] output.
    fn sums(&self, accum: &[u8]) -> Result<Accumulator, GpuError> {
        let pixels = self.width as usize * self.height as usize;
        if accum.len() < pixels * 16 {
            return Err(GpuError::Kernel(format!(
                "the accumulated film has {} bytes; {pixels} pixels need {}",
                accum.len(),
                pixels * 16
            )));
        }
        // The sum of the samples' filter weights: 1 each for box, triangle and Gaussian;
        // Mitchell's are signed, and the CPU's film divides by any sum but zero.
        let mut acc = Accumulator::new(self.width, self.height);
        for (p, a) in acc.pixels.iter_mut().zip(accum.chunks_exact(16)) {
            p.sum = [0, 1, 2].map(|c| word(a, c) as f64);
            p.weight = word(a, 3) as f64;
        }
        Ok(acc)
    }

    /// Starts the outputs from `acc` (a GPU render's state, [`Kernel::accumulator`]'s
    /// inverse): its sums back into [`ACCUM`] and [`STATS`] as the f32 they were, its sample
    /// counts and converged pixels, the counts of rays and dropped samples from zero.
    pub fn restore(&mut self, acc: &Accumulator) -> Result<(), GpuError> {
        if acc.pixels.len() != self.width as usize * self.height as usize {
            return Err(GpuError::Settings(format!(
                "the state to continue from has {} pixels, the image {}",
                acc.pixels.len(),
                self.width as usize * self.height as usize
            )));
        }
        let words = |f: &dyn Fn(&glint_core::film::PixelState) -> Vec<u32>| -> Vec<u8> {
            acc.pixels.iter().flat_map(f).flat_map(u32::to_le_bytes).collect()
        };
        let b = |v: f32| v.to_bits();
        let accum = words(&|p| {
            vec![
                b(p.sum[0] as f32),
                b(p.sum[1] as f32),
                b(p.sum[2] as f32),
                b(p.weight as f32),
            ]
        });
        let stats = words(&|p| {
            let [a, n] = [p.albedo, p.normal];
            let (ls, lq) = (b(p.lum_sum as f32), b(p.lum_sq as f32));
            let head = [0, 0, b(p.depth), p.samples, b(a[0]), b(a[1]), b(a[2]), ls];
            let tail = [b(n[0]), b(n[1]), b(n[2]), lq, p.converged as u32, 0, 0, 0];
            head.into_iter().chain(tail).collect()
        });
        for b in &mut self.buffers {
            match b.name {
                ACCUM => b.bytes = accum.clone(),
                STATS => b.bytes = stats.clone(),
                _ => {}
            }
        }
        Ok(())
    }

    /// The rays traced and the samples dropped as not finite, from the [`STATS`] output.
    pub fn counts(stats: &[u8]) -> (u64, u64) {
        let u = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64;
        stats
            .chunks_exact(STATS_BYTES)
            .fold((0, 0), |(r, n), c| (r + u(&c[..4]), n + u(&c[4..8])))
    }

    /// What the CPU's renderer gathers ([`Accumulator`]), from the [`ACCUM`] and [`STATS`]
    /// outputs: per pixel the sums of weighted radiance and of the weights, of the luminance
    /// and its square, the samples taken (the dropped non-finite ones too, as the CPU counts
    /// them), whether adaptive sampling stopped it, and the auxiliary images' sums; so that
    /// the front ends write the auxiliary images, denoise and checkpoint a GPU render as
    /// they do a CPU one.
    pub fn accumulator(&self, accum: &[u8], stats: &[u8]) -> Result<Accumulator, GpuError> {
        let mut acc = self.sums(accum)?;
        if stats.len() < acc.pixels.len() * STATS_BYTES {
            return Err(GpuError::Kernel(format!(
                "the stats output has {} bytes; {} pixels need {}",
                stats.len(),
                acc.pixels.len(),
                acc.pixels.len() * STATS_BYTES
            )));
        }
        let int = |b: &[u8], i: usize| u32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]]);
        for (p, s) in acc.pixels.iter_mut().zip(stats.chunks_exact(STATS_BYTES)) {
            p.depth = word(s, 2);
            p.samples = int(s, 3);
            p.albedo = [word(s, 4), word(s, 5), word(s, 6)];
            p.lum_sum = word(s, 7) as f64;
            p.normal = [word(s, 8), word(s, 9), word(s, 10)];
            p.lum_sq = word(s, 11) as f64;
            p.converged = int(s, 12) != 0;
        }
        Ok(acc)
    }
}

/// The bindings the kernel declares ((binding, kind), in the list's order), from an empty
/// scene's list: what a device must offer before any scene is loaded.
pub fn layout() -> Vec<(u32, BufferKind)> {
    let camera = Camera::new(Vec3::Z, Vec3::ZERO, Vec3::Y, 45.0, 1, 1);
    let settings = RenderSettings {
        integrator: Integrator::Path,
        ..RenderSettings::default()
    };
    match camera.map(|c| Kernel::new(&Scene::new(), &c, &settings)) {
        Ok(Ok(k)) => k.buffers.iter().map(|b| (b.binding, b.kind)).collect(),
        // An empty scene with the path integrator is always accepted (a unit test checks).
        _ => Vec::new(),
    }
}

/// Deliberate bugs of [`Kernel::set_bug`] (`P.misc.y` in path.wgsl): only negative
/// controls of tests use them.
#[doc(hidden)]
pub mod bug {
    /// The environment map's light samples report 1.3 times their true density.
    pub const ENV_PDF: u32 = 1;
    /// Rough plastic's coat lets everything through (its table read as transmittance 1).
    pub const PLASTIC_TABLE: u32 = 2;
    /// Image textures looked up with v flipped (1 - v).
    pub const TEXTURE_FLIP: u32 = 3;
    /// Emission that a BSDF sample finds on a light (an emitting shape or mesh, or the
    /// environment) counts with weight 1 instead of its MIS weight (the CPU's
    /// `mis_bug::NO_BSDF_SAMPLE_WEIGHT`).
    pub const NO_BSDF_SAMPLE_WEIGHT: u32 = 4;
    /// Palettised images decoded with their indices' bytes in reverse order (channel c
    /// indexed by byte 3 - c).
    pub const PALETTE: u32 = 5;
}

/// The uniform bytes of the `sampler_values` entry point (the test that the kernel's random
/// numbers are the CPU's): `draws` 2D draws of sample `sample` for pixels `0..pixels`.
#[cfg(feature = "device")]
pub(crate) fn sampler_params(kind: SamplerKind, seed: u64, pixels: u32, sample: u32, draws: u32) -> Vec<u8> {
    let mut p = Params::zeroed();
    p.dims = [pixels, 1, sample, draws];
    p.seeds = [seed as u32, (seed >> 32) as u32, 0, 0];
    p.misc = [0, 0, sampler_code(kind), 0];
    bytemuck::bytes_of(&p).to_vec()
}

/// The kernel's sampler (`P.misc.z`): the CPU's two, value for value.
pub(crate) fn sampler_code(kind: SamplerKind) -> u32 {
    match kind {
        SamplerKind::Sobol => 0,
        SamplerKind::Independent => 1,
    }
}

/// The deepest Whitted tree the kernel walks: its stack of pending rays (path.wgsl,
/// `WHITTED_STACK`) holds one ray per level.
pub const WHITTED_MAX_DEPTH: u32 = 32;

/// `Params.mode.x`: the integrator.
fn integrator_code(i: Integrator) -> u32 {
    match i {
        Integrator::Path => 0,
        Integrator::Whitted => 1,
        Integrator::Normals => 2,
        Integrator::Depth => 3,
    }
}

/// Refuses the settings the kernel does not implement.
pub(crate) fn check_settings(s: &RenderSettings) -> Result<(), GpuError> {
    let refuse = |feature: &str| {
        Err(GpuError::Unsupported(Unsupported {
            feature: feature.to_string(),
            user: "the render settings".to_string(),
        }))
    };
    if s.spp == 0 {
        return Err(GpuError::Settings("samples per pixel must be at least 1".into()));
    }
    if s.integrator == Integrator::Whitted && s.trace.max_depth > WHITTED_MAX_DEPTH {
        return refuse(&format!(
            "the whitted integrator deeper than {WHITTED_MAX_DEPTH} segments (max depth {})",
            s.trace.max_depth
        ));
    }
    s.filter
        .validate()
        .map_err(|e| GpuError::Settings(format!("the {} pixel filter: {e}", s.filter.name())))?;
    if let Some(t) = s.noise_threshold {
        if !(t.is_finite() && t > 0.0) {
            return Err(GpuError::Settings(format!(
                "the noise threshold must be a number > 0, not {t}"
            )));
        }
    }
    Ok(())
}

/// How the kernel draws a camera sample's offset in its pixel (`Params.opts.x`, and the
/// table's offset in `data`, `Params.misc.w`): as [`FilterSampler::sample`] does, box and
/// triangle by their closed forms, Gaussian and Mitchell by the [`AxisTable`] of their exact
/// inverse; at 1 spp with a box, the pixel centre, as the CPU.
#[derive(Clone, Copy, Debug, PartialEq)]
struct GpuFilter {
    mode: u32,
    table: u32,
}

/// Little-endian f32 number `i` of `bytes` (read back from the GPU, any alignment).
fn word(bytes: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([bytes[4 * i], bytes[4 * i + 1], bytes[4 * i + 2], bytes[4 * i + 3]])
}

/// `Params.opts.x`: box, the pixel centre, triangle, a table in `data`.
const FILTER_BOX: u32 = 0;
const FILTER_CENTRE: u32 = 1;
const FILTER_TRIANGLE: u32 = 2;
const FILTER_TABLE: u32 = 3;

/// The filter's mode, and for a tabulated filter its table appended to `data` (path.wgsl's
/// `filter_axis` reads it): cells, sign segments, weight and radius (as bits), then the
/// segments' starting CDF fractions, their signs, and the cells + 1 offsets.
fn flatten_filter(settings: &RenderSettings, data: &mut Vec<u32>) -> GpuFilter {
    let at = |mode| GpuFilter { mode, table: 0 };
    match settings.filter {
        Filter::Box { .. } if settings.spp == 1 => at(FILTER_CENTRE),
        Filter::Box { .. } => at(FILTER_BOX),
        Filter::Triangle { .. } => at(FILTER_TRIANGLE),
        f => {
            let t = FilterSampler::new(f)
                .axis_table(AxisTable::CELLS)
                .expect("Gaussian and Mitchell filters are tabulated");
            let table = data.len() as u32;
            data.extend([
                (t.offsets.len() - 1) as u32,
                t.signs.len() as u32,
                t.weight.to_bits(),
                t.radius.to_bits(),
            ]);
            data.extend(
                t.sign_starts
                    .iter()
                    .chain(&t.signs)
                    .chain(&t.offsets)
                    .map(|v| v.to_bits()),
            );
            GpuFilter {
                mode: FILTER_TABLE,
                table,
            }
        }
    }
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
    mode: [u32; 4],
    ambient: [f32; 4],
    adaptive: [f32; 4],
}

impl Params {
    fn new(flat: &FlatScene, camera: &Camera, settings: &RenderSettings, filter: GpuFilter) -> Params {
        // The camera's frame, derived as Camera::new derives it (those fields are private).
        let forward = camera.forward();
        let right = forward.cross(camera.up).normalize();
        let true_up = right.cross(forward);
        let half_height = (camera.vfov_degrees.to_radians() * 0.5).tan();
        let half_width = half_height * camera.width as f32 / camera.height as f32;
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
                filter.mode,
                flat.sky.kind,
                settings.clamp.is_some() as u32,
                flat.top_nodes,
            ],
            fopts: [
                settings.filter.radius(),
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
            misc: [flat.first_unbounded, 0, sampler_code(settings.sampler), filter.table],
            sun_d: flat.sky.sun_d,
            sun_l: flat.sky.sun_l,
            mode: [integrator_code(settings.integrator), settings.trace.light_samples, 0, 0],
            ambient: v4(flat.ambient, 0.0),
            adaptive: [
                settings.noise_threshold.unwrap_or(0.0).max(0.0),
                settings.min_spp as f32,
                settings.spp as f32,
                0.0,
            ],
        }
    }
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

    fn path() -> RenderSettings {
        RenderSettings {
            integrator: Integrator::Path,
            ..RenderSettings::default()
        }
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
        let filter = GpuFilter {
            mode: FILTER_BOX,
            table: 0,
        };
        let p = Params::new(&flat, &cam, &RenderSettings::default(), filter);
        for (x, y) in [(0.0, 0.0), (20.0, 15.0), (39.5, 3.25), (7.0, 29.9)] {
            let (a, b) = (kernel_ray(&p, x, y), cam.ray(x, y).dir);
            assert!((a - b).abs().max_element() < 1e-6, "({x}, {y}): {a} vs {b}");
        }
    }

    #[test]
    fn filters_are_laid_out_as_path_wgsl_reads_them() {
        let with = |filter: Filter, spp: u32| {
            let mut data = vec![7u32; 5];
            let g = flatten_filter(&RenderSettings { filter, spp, ..path() }, &mut data);
            (g, data)
        };
        // Box: the pixel centre at 1 spp (as the CPU), jittered otherwise; triangle: closed
        // form. None of them adds to `data`.
        assert_eq!(with(Filter::Box { radius: 0.5 }, 1).0.mode, FILTER_CENTRE);
        assert_eq!(with(Filter::Box { radius: 0.5 }, 4).0.mode, FILTER_BOX);
        assert_eq!(with(Filter::Triangle { radius: 1.0 }, 1).0.mode, FILTER_TRIANGLE);
        assert_eq!(with(Filter::Triangle { radius: 1.0 }, 1).1.len(), 5);
        // Mitchell: its table after what `data` held, word for word the core's AxisTable.
        let mitchell = Filter::from_name("mitchell").unwrap();
        let (g, data) = with(mitchell, 1);
        assert_eq!(
            g,
            GpuFilter {
                mode: FILTER_TABLE,
                table: 5
            }
        );
        let t = FilterSampler::new(mitchell).axis_table(AxisTable::CELLS).unwrap();
        let w = &data[5..];
        let f = |i: usize| f32::from_bits(w[i]);
        assert_eq!(w[0] as usize, AxisTable::CELLS);
        let segments = w[1] as usize;
        assert_eq!(segments, t.signs.len());
        assert!(segments >= 2, "Mitchell's negative lobe");
        assert_eq!((f(2), f(3)), (t.weight, t.radius));
        assert!(t.weight > 1.0);
        let starts: Vec<f32> = (0..segments).map(|j| f(4 + j)).collect();
        let signs: Vec<f32> = (0..segments).map(|j| f(4 + segments + j)).collect();
        assert_eq!((starts, signs), (t.sign_starts.clone(), t.signs.clone()));
        let offsets: Vec<f32> = (0..=AxisTable::CELLS).map(|i| f(4 + 2 * segments + i)).collect();
        assert_eq!(offsets, t.offsets);
        assert_eq!(w.len(), 4 + 2 * segments + AxisTable::CELLS + 1);
        // An invalid filter is a settings error, not a panic.
        let bad = RenderSettings {
            filter: Filter::Gaussian {
                radius: 1.0,
                sigma: 0.0,
            },
            ..path()
        };
        assert!(matches!(check_settings(&bad), Err(GpuError::Settings(_))));
    }

    #[test]
    fn settings_the_kernel_lacks_are_refused_by_name() {
        assert!(check_settings(&path()).is_ok());
        let adaptive = RenderSettings {
            noise_threshold: Some(0.01),
            ..path()
        };
        assert!(check_settings(&adaptive).is_ok());
        for bad in [0.0, -1.0, f32::NAN] {
            let s = RenderSettings {
                noise_threshold: Some(bad),
                ..path()
            };
            assert!(matches!(check_settings(&s), Err(GpuError::Settings(_))), "{bad}");
        }
        let deep = RenderSettings {
            integrator: Integrator::Whitted,
            ..path()
        };
        let mut deep = deep;
        deep.trace.max_depth = WHITTED_MAX_DEPTH + 1;
        assert!(check_settings(&deep).unwrap_err().to_string().contains("deeper than"));
        let zero = RenderSettings { spp: 0, ..path() };
        assert!(matches!(check_settings(&zero), Err(GpuError::Settings(_))));
    }

    #[test]
    fn the_buffer_list_matches_the_kernel_bindings() {
        // Every `@binding(n) var<...>` of path.wgsl is in the list once, with its kind, and
        // nothing else: a buffer added to one side only fails here, before any GPU runs.
        let mut declared = Vec::new();
        for line in KERNEL_WGSL.lines() {
            let Some(rest) = line.trim().strip_prefix("@group(0) @binding(") else {
                continue;
            };
            let (n, decl) = rest.split_once(')').expect("@binding(n)");
            let kind = if decl.contains("var<uniform>") {
                BufferKind::Uniform
            } else if decl.contains("read_write") {
                BufferKind::Output
            } else {
                BufferKind::Storage
            };
            declared.push((n.parse::<u32>().expect("a binding number"), kind));
        }
        let mut listed = layout();
        assert!(!listed.is_empty(), "an empty scene is accepted");
        listed.sort_by_key(|b| b.0);
        declared.sort_by_key(|b| b.0);
        assert_eq!(listed, declared);
    }

    #[test]
    fn params_change_only_by_the_sample_index_and_films_read_back() {
        let cam = Camera::new(Vec3::Z, Vec3::ZERO, Vec3::Y, 45.0, 3, 2).unwrap();
        let k = Kernel::new(&Scene::new(), &cam, &path()).unwrap();
        let (p0, p5) = (k.params(0), k.params(5));
        assert_eq!(p0.len(), std::mem::size_of::<Params>());
        let differ: Vec<usize> = (0..p0.len()).filter(|&i| p0[i] != p5[i]).collect();
        assert_eq!(differ, vec![8], "dims[2], the sample index, little-endian 5");
        assert_eq!(k.buffer(ACCUM).map(|b| b.bytes.len()), Some(6 * 16));
        assert_eq!(k.workgroups(), [1, 1]);
        assert_eq!(k.storage_buffers(), 10);
        // Two samples summing to (2, 4, 6) in pixel 1; none elsewhere.
        let mut accum = vec![0u8; 6 * 16];
        for (i, v) in [2.0f32, 4.0, 6.0, 2.0].iter().enumerate() {
            accum[16 + 4 * i..16 + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
        }
        let film = k.film(&accum).unwrap();
        assert_eq!(film.pixels[1], [1.0, 2.0, 3.0]);
        assert_eq!(film.pixels[0], [0.0; 3]);
        assert!(k.film(&accum[..20]).is_err());
        // PixelStats: rays, non-finite, depth sum, samples; albedo sums and the luminance sum;
        // normal sums and the squares' sum; converged, three pads.
        let pixel = |rays: u32, samples: u32, depth: f32, albedo: [f32; 4], normal: [f32; 4], converged: u32| {
            let mut w = vec![rays, samples / 3, depth.to_bits(), samples];
            w.extend(albedo.iter().chain(&normal).map(|v| v.to_bits()));
            w.extend([converged, 0, 0, 0]);
            w
        };
        let mut words = pixel(3, 3, 0.0, [0.0; 4], [0.0; 4], 0);
        words.extend(pixel(4, 2, 5.0, [0.5, 0.25, 1.0, 3.0], [0.0, -2.0, 0.5, 5.0], 1));
        words.extend((2..6).flat_map(|_| pixel(0, 0, 0.0, [0.0; 4], [0.0; 4], 0)));
        let stats: Vec<u8> = words.iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(stats.len(), 6 * STATS_BYTES);
        assert_eq!(k.buffer(STATS).map(|b| b.bytes.len()), Some(6 * STATS_BYTES));
        assert_eq!(Kernel::counts(&stats), (7, 1));
        // The accumulator: the film's sums, each pixel's samples and convergence, the
        // luminance sums, the aux sums (whose means the aux images are).
        let acc = k.accumulator(&accum, &stats).unwrap();
        assert_eq!(acc.film(), film);
        let p = acc.pixels[1];
        assert_eq!(
            (p.sum, p.weight, p.samples, p.converged),
            ([2.0, 4.0, 6.0], 2.0, 2, true)
        );
        assert_eq!((p.lum_sum, p.lum_sq), (3.0, 5.0));
        assert_eq!((p.depth, p.albedo, p.normal), (5.0, [0.5, 0.25, 1.0], [0.0, -2.0, 0.5]));
        assert_eq!((acc.pixels[0].samples, acc.pixels[0].converged), (3, false));
        let (albedo, normal, depth) = acc.aux_films();
        assert_eq!(
            (albedo.pixels[1], normal.pixels[1], depth.pixels[1]),
            ([0.25, 0.125, 0.5], [0.0, -1.0, 0.25], [2.5; 3])
        );
        assert!(k.accumulator(&accum, &stats[..STATS_BYTES]).is_err());
        // restore is accumulator's inverse (but for the counts of rays and dropped samples).
        let mut k2 = Kernel::new(&Scene::new(), &cam, &path()).unwrap();
        k2.restore(&acc).unwrap();
        let back = k2
            .accumulator(&k2.buffer(ACCUM).unwrap().bytes, &k2.buffer(STATS).unwrap().bytes)
            .unwrap();
        assert_eq!(back, acc);
        assert_eq!(Kernel::counts(&k2.buffer(STATS).unwrap().bytes), (0, 0));
    }
}
