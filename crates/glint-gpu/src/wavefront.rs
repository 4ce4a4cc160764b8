//! The wavefront driver of the path tracer (native only; docs/gpu.md, "The wavefront"): the
//! same WGSL functions as the megakernel, one compute stage per dispatch (`wf_*` in
//! path.wgsl) over queues of live paths, with the path state in storage buffers and each
//! stage's workgroup count made on the GPU (`dispatch_workgroups_indirect`).
//!
//! Bind groups: 0 is the kernel's buffer list (`Kernel::buffers`, the same buffers as the
//! megakernel, under an explicit layout shared by every stage); 1 the wave's state (a
//! uniform with the wave's first pixel and size, the paths, their hits and shadow rays, the
//! queues); 2 the indirect arguments, apart because a dispatch may not bind as storage the
//! buffer it reads its arguments from.

use crate::device::{read_start, Gpu, Job};
use crate::kernel::BufferKind;
use crate::GpuError;
use wgpu::util::DeviceExt;

/// Bytes per path of each per-path buffer: the WGSL sizes of `Path` (five vec3 + u32 rows,
/// then pixel, dimension, the PCG state, alive, the filter weight, the auxiliary images'
/// state: 144),
/// `HitRec` (8 words) and `Shadow` (four vec3 + u32 rows) in path.wgsl; a unit test computes them from path.wgsl's structs
/// (a buffer sized too small would not fail validation: the last paths' writes would be lost).
pub(crate) const PATH_BYTES: u64 = 144;
pub(crate) const HIT_BYTES: u64 = 32;
pub(crate) const SHADOW_BYTES: u64 = 64;
/// The stages' `@workgroup_size`.
const GROUP: u32 = 64;
/// Bounces encoded per submission. With `max_depth` above it, the host reads the live count
/// back (16 bytes) after each batch and stops once no path is alive, rather than encoding
/// thousands of empty dispatches for a scene of max depth 1000; at or below it (the usual
/// case), a wave is one submission with no read-back at all.
const BOUNCES_PER_SUBMIT: u32 = 16;
/// The indirect arguments' offsets: the ray queue's, then the shadow queue's.
const RAYS_ARGS: u64 = 0;
const SHADOW_ARGS: u64 = 12;

/// The wavefront's compiled stages and their layouts, made once per device.
pub(crate) struct Pipelines {
    /// Group 0's explicit layout, the megakernel's bindings.
    pub(crate) scene_layout: wgpu::BindGroupLayout,
    wave_layout: wgpu::BindGroupLayout,
    args_layout: wgpu::BindGroupLayout,
    /// Group 0 of the argument kernels.
    empty: wgpu::BindGroup,
    generate: wgpu::ComputePipeline,
    rays_args: wgpu::ComputePipeline,
    extend: wgpu::ComputePipeline,
    shade: wgpu::ComputePipeline,
    shadow_args: wgpu::ComputePipeline,
    connect: wgpu::ComputePipeline,
    accumulate: wgpu::ComputePipeline,
}

fn buffer_entry(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

const STORAGE_RW: wgpu::BufferBindingType = wgpu::BufferBindingType::Storage { read_only: false };

impl Pipelines {
    pub(crate) fn new(gpu: &Gpu) -> Result<Pipelines, String> {
        let d = gpu.device();
        // The stages bind group 0's storage buffers and group 1's four: say so rather than
        // fail in validation on an adapter with fewer (WebGPU's default is 8).
        let scene_storage = crate::kernel::layout()
            .iter()
            .filter(|(_, k)| *k != BufferKind::Uniform)
            .count() as u32;
        let need = scene_storage + 4;
        let have = d.limits().max_storage_buffers_per_shader_stage;
        if have < need {
            return Err(format!(
                "it binds {need} storage buffers per shader stage, this adapter allows {have}; use the megakernel (--gpu-kernel megakernel)"
            ));
        }
        let scope = d.push_error_scope(wgpu::ErrorFilter::Validation);
        let scene_entries: Vec<wgpu::BindGroupLayoutEntry> = crate::kernel::layout()
            .iter()
            .map(|&(binding, kind)| {
                buffer_entry(
                    binding,
                    match kind {
                        BufferKind::Uniform => wgpu::BufferBindingType::Uniform,
                        BufferKind::Storage => wgpu::BufferBindingType::Storage { read_only: true },
                        BufferKind::Output => STORAGE_RW,
                    },
                )
            })
            .collect();
        let scene_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("wavefront scene"),
            entries: &scene_entries,
        });
        let wave_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("wavefront state"),
            entries: &[
                buffer_entry(0, wgpu::BufferBindingType::Uniform),
                buffer_entry(1, STORAGE_RW),
                buffer_entry(2, STORAGE_RW),
                buffer_entry(3, STORAGE_RW),
                buffer_entry(4, STORAGE_RW),
            ],
        });
        let args_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("wavefront arguments"),
            entries: &[buffer_entry(0, STORAGE_RW)],
        });
        let stage_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("wavefront stage"),
            bind_group_layouts: &[Some(&scene_layout), Some(&wave_layout)],
            immediate_size: 0,
        });
        // The argument kernels read the queues' counts only: no scene bindings (group 0
        // empty), so they stay within any adapter's storage-buffer limit. An empty layout
        // rather than `None` there: with `None`, on lavapipe, their group 1 did not reach the
        // shader (its reads gave 0 and its writes were lost).
        let empty_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("wavefront empty"),
            entries: &[],
        });
        let empty = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("wavefront empty"),
            layout: &empty_layout,
            entries: &[],
        });
        let args_pipeline_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("wavefront arguments"),
            bind_group_layouts: &[Some(&empty_layout), Some(&wave_layout), Some(&args_layout)],
            immediate_size: 0,
        });
        let pipeline = |entry: &str, layout: &wgpu::PipelineLayout| {
            d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(layout),
                module: gpu.module(),
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let p = Pipelines {
            generate: pipeline("wf_generate", &stage_layout),
            rays_args: pipeline("wf_rays_args", &args_pipeline_layout),
            extend: pipeline("wf_extend", &stage_layout),
            shade: pipeline("wf_shade", &stage_layout),
            shadow_args: pipeline("wf_shadow_args", &args_pipeline_layout),
            connect: pipeline("wf_connect", &stage_layout),
            accumulate: pipeline("wf_accumulate", &stage_layout),
            scene_layout,
            wave_layout,
            args_layout,
            empty,
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(format!("it does not compile: {e}"));
        }
        Ok(p)
    }
}

/// The largest wave the adapter's limits allow: each per-path buffer within one binding and
/// one buffer, the queues (three lists of u32 and 16 bytes of counts) too, and each stage's
/// workgroups within one dispatch dimension; at most `crate::WAVE_PATHS`.
pub(crate) fn wave_limit(limits: &wgpu::Limits) -> u32 {
    let binding = (limits.max_storage_buffer_binding_size).min(limits.max_buffer_size);
    let by_binding = [
        binding / PATH_BYTES,
        binding / HIT_BYTES,
        binding / SHADOW_BYTES,
        binding.saturating_sub(16) / 12,
    ]
    .into_iter()
    .min()
    .unwrap_or(0);
    let by_dispatch = limits.max_compute_workgroups_per_dimension as u64 * GROUP as u64;
    by_binding.min(by_dispatch).min(crate::WAVE_PATHS as u64).max(1) as u32
}

/// One render's wavefront state: the buffers of the largest wave, reused by every wave.
pub(crate) struct WaveJob<'a> {
    p: &'a Pipelines,
    pixels: u32,
    /// The wave size: paths per wave (the last wave of a pass may be smaller).
    capacity: u32,
    bounces: u32,
    wave: wgpu::Buffer,
    queues: wgpu::Buffer,
    wave_bind: wgpu::BindGroup,
    args: wgpu::Buffer,
    args_bind: wgpu::BindGroup,
}

impl<'a> WaveJob<'a> {
    /// `wave_paths`: a smaller wave than the adapter allows (tests of the chunking).
    pub(crate) fn new(gpu: &Gpu, p: &'a Pipelines, job: &Job, wave_paths: Option<u32>) -> WaveJob<'a> {
        let d = gpu.device();
        let pixels = job.kernel.width.saturating_mul(job.kernel.height).max(1);
        let limit = wave_limit(&d.limits());
        let capacity = wave_paths.unwrap_or(limit).clamp(1, limit).min(pixels);
        let n = capacity as u64;
        let storage = |label: &str, size: u64, extra: wgpu::BufferUsages| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE | extra,
                mapped_at_creation: false,
            })
        };
        let wave = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("wave"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let paths = storage("paths", n * PATH_BYTES, wgpu::BufferUsages::empty());
        let hits = storage("hits", n * HIT_BYTES, wgpu::BufferUsages::empty());
        let shadows = storage("shadow rays", n * SHADOW_BYTES, wgpu::BufferUsages::empty());
        // Read back (its first 16 bytes, the counts) between batches of bounces.
        let queues = storage("queues", 16 + 3 * 4 * n, wgpu::BufferUsages::COPY_SRC);
        let args = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indirect arguments"),
            contents: bytemuck::cast_slice(&[0u32; 6]),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT,
        });
        let wave_bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("wavefront state"),
            layout: &p.wave_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wave.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: paths.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: hits.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: shadows.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: queues.as_entire_binding(),
                },
            ],
        });
        let args_bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("wavefront arguments"),
            layout: &p.args_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: args.as_entire_binding(),
            }],
        });
        WaveJob {
            p,
            pixels,
            capacity,
            // The megakernel's loop runs at least one segment (max_depth 0 still adds what
            // the camera ray sees), and a path ends by max_depth segments at the latest.
            bounces: job.kernel.max_depth().max(1),
            wave,
            queues,
            wave_bind,
            args,
            args_bind,
        }
    }

    /// Submits the pass that takes sample `index` of every pixel, wave by wave.
    pub(crate) fn pass(&self, gpu: &Gpu, job: &Job, index: u32) -> Result<(), GpuError> {
        job.write_params(gpu, index);
        let mut first = 0;
        while first < self.pixels {
            let count = self.capacity.min(self.pixels - first);
            // Each wave is its own submission: the write lands between the previous wave's
            // commands and this one's.
            gpu.queue()
                .write_buffer(&self.wave, 0, bytemuck::cast_slice(&[first, count, self.capacity, 0]));
            self.wave_pass(gpu, job, count)?;
            first += count;
        }
        Ok(())
    }

    fn wave_pass(&self, gpu: &Gpu, job: &Job, count: u32) -> Result<(), GpuError> {
        let d = gpu.device();
        let mut enc = d.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.stage(&mut pass, job, &self.p.generate);
            pass.dispatch_workgroups(count.div_ceil(GROUP), 1, 1);
        }
        let mut done = 0;
        loop {
            let batch = BOUNCES_PER_SUBMIT.min(self.bounces - done);
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                for _ in 0..batch {
                    self.args_stage(&mut pass, &self.p.rays_args);
                    self.stage(&mut pass, job, &self.p.extend);
                    pass.dispatch_workgroups_indirect(&self.args, RAYS_ARGS);
                    self.stage(&mut pass, job, &self.p.shade);
                    pass.dispatch_workgroups_indirect(&self.args, RAYS_ARGS);
                    self.args_stage(&mut pass, &self.p.shadow_args);
                    self.stage(&mut pass, job, &self.p.connect);
                    pass.dispatch_workgroups_indirect(&self.args, SHADOW_ARGS);
                }
            }
            done += batch;
            if done >= self.bounces {
                break;
            }
            gpu.queue().submit([enc.finish()]);
            enc = d.create_command_encoder(&Default::default());
            if self.live(gpu)? == 0 {
                break;
            }
        }
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.stage(&mut pass, job, &self.p.accumulate);
            pass.dispatch_workgroups(count.div_ceil(GROUP), 1, 1);
        }
        gpu.queue().submit([enc.finish()]);
        Ok(())
    }

    fn stage(&self, pass: &mut wgpu::ComputePass, job: &Job, pipeline: &wgpu::ComputePipeline) {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &job.bind, &[]);
        pass.set_bind_group(1, &self.wave_bind, &[]);
    }

    fn args_stage(&self, pass: &mut wgpu::ComputePass, pipeline: &wgpu::ComputePipeline) {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.p.empty, &[]);
        pass.set_bind_group(1, &self.wave_bind, &[]);
        pass.set_bind_group(2, &self.args_bind, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// The paths still alive (the current ray queue's count), read back between batches.
    fn live(&self, gpu: &Gpu) -> Result<u32, GpuError> {
        let b = read_start(gpu, &self.queues, 16)?;
        let w = |i: usize| u32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]]);
        let current = (w(3) & 1) as usize;
        Ok(w(current))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wave_is_sized_from_the_adapters_limits() {
        // WebGPU's (and lavapipe's) 128 MiB bindings hold 932,067 of the 144-byte paths,
        // under the 2^20 cap; a 256 MiB binding holds 1.86 M: the cap decides.
        let lavapipe = wgpu::Limits::default();
        assert_eq!(wave_limit(&lavapipe), (128 << 20) / PATH_BYTES as u32);
        let large = wgpu::Limits {
            max_storage_buffer_binding_size: 256 << 20,
            max_buffer_size: 256 << 20,
            ..wgpu::Limits::default()
        };
        assert_eq!(wave_limit(&large), crate::WAVE_PATHS);
        // A 1 MiB binding: the 144-byte paths decide (7281 paths).
        let small = wgpu::Limits {
            max_storage_buffer_binding_size: 1 << 20,
            ..wgpu::Limits::default()
        };
        assert_eq!(wave_limit(&small), (1 << 20) / PATH_BYTES as u32);
        // Few workgroups per dispatch: 100 x 64 paths.
        let narrow = wgpu::Limits {
            max_compute_workgroups_per_dimension: 100,
            ..wgpu::Limits::default()
        };
        assert_eq!(wave_limit(&narrow), 6400);
    }

    /// The size of `struct name` in path.wgsl by WGSL's layout rules (each member at a
    /// multiple of its alignment, the size a multiple of the largest), for the member types
    /// the per-path structs use.
    fn wgsl_struct_size(name: &str) -> u64 {
        let src = crate::kernel::KERNEL_WGSL;
        let start = src
            .find(&format!("struct {name} {{"))
            .unwrap_or_else(|| panic!("path.wgsl has no struct {name}"));
        let body = &src[start..];
        let body = &body[body.find('{').expect("a brace") + 1..body.find('}').expect("a brace")];
        let (mut offset, mut align_max) = (0u64, 1u64);
        for line in body.lines() {
            let code = line.split("//").next().unwrap_or("").trim();
            let Some((_, ty)) = code.split_once(':') else {
                continue;
            };
            let (size, align) = match ty.trim().trim_end_matches(',') {
                "u32" | "f32" => (4, 4),
                "vec2<u32>" | "vec2<f32>" => (8, 8),
                "vec3<f32>" | "vec3<u32>" => (12, 16),
                "vec4<f32>" | "vec4<u32>" => (16, 16),
                other => panic!("struct {name}: a member of type {other}, unknown to this test"),
            };
            offset = offset.div_ceil(align) * align + size;
            align_max = align_max.max(align);
        }
        offset.div_ceil(align_max) * align_max
    }

    #[test]
    fn the_per_path_strides_are_the_wgsl_structs_sizes() {
        assert_eq!(wgsl_struct_size("Path"), PATH_BYTES);
        assert_eq!(wgsl_struct_size("HitRec"), HIT_BYTES);
        assert_eq!(wgsl_struct_size("Shadow"), SHADOW_BYTES);
        // The rule itself, on a struct of the kernel with a known size: Wave, 4 u32.
        assert_eq!(wgsl_struct_size("Wave"), 16);
    }
}
