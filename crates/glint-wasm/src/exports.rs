//! The module's exports: plain `extern "C"` functions on numbers and pointers into the
//! module's memory (no wasm-bindgen). Structured answers are JSON, left in an output
//! buffer that JavaScript reads with [`glint_out_ptr`] and the length each call returns.
//! Strings go in through [`glint_alloc`] / [`glint_free`].
//!
//! The module is single-threaded: the state is a `thread_local`, one renderer per
//! instance (the page's Web Worker has its own instance; the explainer uses another).

use crate::{explain, quadratic_json, Renderer};
use glam::Vec3;
use serde_json::{json, Value};
use std::cell::RefCell;

thread_local! {
    static OUT: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
    static RENDERER: RefCell<Option<Renderer>> = const { RefCell::new(None) };
}

fn put(v: &Value) -> usize {
    let bytes = v.to_string().into_bytes();
    let n = bytes.len();
    OUT.with(|o| *o.borrow_mut() = bytes);
    n
}

/// # Safety
/// `ptr` must point at `len` readable bytes of this module's memory.
unsafe fn read_str(ptr: *const u8, len: usize) -> String {
    if len == 0 || ptr.is_null() {
        return String::new();
    }
    String::from_utf8_lossy(unsafe { std::slice::from_raw_parts(ptr, len) }).into_owned()
}

/// `len` bytes of memory for the caller to fill; give them back with [`glint_free`].
#[no_mangle]
pub extern "C" fn glint_alloc(len: usize) -> *mut u8 {
    let mut v = Vec::<u8>::with_capacity(len.max(1));
    let p = v.as_mut_ptr();
    std::mem::forget(v);
    p
}

/// # Safety
/// `ptr` and `len` must come from one [`glint_alloc`] call.
#[no_mangle]
pub unsafe extern "C" fn glint_free(ptr: *mut u8, len: usize) {
    drop(unsafe { Vec::from_raw_parts(ptr, 0, len.max(1)) });
}

/// The output buffer of the last call that returned a length.
#[no_mangle]
pub extern "C" fn glint_out_ptr() -> *const u8 {
    OUT.with(|o| o.borrow().as_ptr())
}

/// [`quadratic_json`] for one 3D ray and sphere; returns the JSON's length.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn glint_quadratic(
    ox: f32,
    oy: f32,
    oz: f32,
    dx: f32,
    dy: f32,
    dz: f32,
    cx: f32,
    cy: f32,
    cz: f32,
    r: f32,
) -> usize {
    put(&quadratic_json(
        Vec3::new(ox, oy, oz),
        Vec3::new(dx, dy, dz),
        Vec3::new(cx, cy, cz),
        r,
    ))
}

/// [`explain`] with two spheres in the z = 0 plane; returns the JSON's length.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn glint_explain(
    ox: f32,
    oy: f32,
    dx: f32,
    dy: f32,
    c1x: f32,
    c1y: f32,
    r1: f32,
    c2x: f32,
    c2y: f32,
    r2: f32,
    max_segments: u32,
) -> usize {
    put(&explain(
        [ox, oy],
        [dx, dy],
        &[[c1x, c1y, r1], [c2x, c2y, r2]],
        max_segments.min(64),
    ))
}

/// Loads a scene: TOML source and file name (UTF-8, in memory from [`glint_alloc`]),
/// width and height (0: the scene's, or keep its aspect ratio when only one is given), the
/// seed (negative: the scene's; an integer below 2^53) and the integrator's name (empty:
/// the scene's). Leaves the scene's info as JSON in the output buffer, or `{"error": ...}`,
/// and returns its length.
///
/// # Safety
/// The pointers must point at the given number of readable bytes.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn glint_load(
    src: *const u8,
    src_len: usize,
    name: *const u8,
    name_len: usize,
    width: u32,
    height: u32,
    seed: f64,
    integrator: *const u8,
    integrator_len: usize,
) -> usize {
    let source = unsafe { read_str(src, src_len) };
    let name = unsafe { read_str(name, name_len) };
    let integrator = unsafe { read_str(integrator, integrator_len) };
    let opt = |v: u32| (v > 0).then_some(v);
    let seed = (seed >= 0.0 && seed.is_finite()).then_some(seed as u64);
    let integrator = (!integrator.is_empty()).then_some(integrator.as_str());
    match Renderer::with_integrator(&source, &name, opt(width), opt(height), seed, integrator) {
        Ok(r) => {
            let n = put(&r.info());
            RENDERER.with(|s| *s.borrow_mut() = Some(r));
            n
        }
        Err(e) => put(&json!({ "error": e })),
    }
}

/// The built-in showcase scene's TOML; returns its length (in the output buffer).
#[no_mangle]
pub extern "C" fn glint_showcase() -> usize {
    let bytes = glint_io::scene_file::SHOWCASE_TOML.as_bytes().to_vec();
    let n = bytes.len();
    OUT.with(|o| *o.borrow_mut() = bytes);
    n
}

fn with_renderer<T>(default: T, f: impl FnOnce(&mut Renderer) -> T) -> T {
    RENDERER.with(|s| s.borrow_mut().as_mut().map_or(default, f))
}

#[no_mangle]
pub extern "C" fn glint_width() -> u32 {
    with_renderer(0, |r| r.width())
}

#[no_mangle]
pub extern "C" fn glint_height() -> u32 {
    with_renderer(0, |r| r.height())
}

/// Renders rows y0..y1 of the pass in progress.
#[no_mangle]
pub extern "C" fn glint_render_rows(y0: u32, y1: u32) {
    with_renderer((), |r| r.render_rows(y0, y1))
}

/// Ends the pass in progress; returns the number of finished passes.
#[no_mangle]
pub extern "C" fn glint_finish_pass() -> u32 {
    with_renderer(0, |r| r.finish_pass())
}

/// The mean linear RGB image (width x height x 3 f32), valid until the next call that
/// renders or loads.
#[no_mangle]
pub extern "C" fn glint_mean_ptr() -> *const f32 {
    with_renderer(std::ptr::null(), |r| r.mean.as_ptr())
}

/// The displayed image (width x height x 4 bytes, RGBA, sRGB).
#[no_mangle]
pub extern "C" fn glint_rgba_ptr() -> *const u8 {
    with_renderer(std::ptr::null(), |r| r.rgba.as_ptr())
}

/// The path of pixel (x, y) as JSON (see [`Renderer::trace_pixel`]); returns its length.
#[no_mangle]
pub extern "C" fn glint_trace(x: u32, y: u32) -> usize {
    let v = with_renderer(Err("no scene is loaded".to_string()), |r| r.trace_pixel(x, y));
    put(&v.unwrap_or_else(|e| json!({ "error": e })))
}

// ---------------------------------------------------------------------------------------
// The GPU renderer's side (web/js/gpu.js runs glint-gpu's kernel through WebGPU): the
// kernel's WGSL, the loaded scene's buffer list and each pass's parameters, all from
// glint-gpu's `Kernel`, the code `glint render --device gpu` binds. The JavaScript creates
// and binds whatever buffers the list holds, by binding number and kind.

fn put_bytes(bytes: Vec<u8>) -> usize {
    let n = bytes.len();
    OUT.with(|o| *o.borrow_mut() = bytes);
    n
}

/// The kernel's WGSL source (glint-gpu's path.wgsl, compiled in); returns its length.
#[no_mangle]
pub extern "C" fn glint_gpu_kernel() -> usize {
    put_bytes(glint_gpu::kernel::KERNEL_WGSL.as_bytes().to_vec())
}

/// Lays the loaded scene out for the kernel. Leaves JSON in the output buffer:
/// `{"entry_point", "workgroups": [x, y], "storage_buffers": n, "buffers": [{"binding",
/// "kind": "uniform" | "storage" | "output", "name", "size"}]}` (buffer `i`'s bytes at
/// [`glint_gpu_buffer_ptr`]`(i)`), or `{"error": what the kernel does not implement}`.
#[no_mangle]
pub extern "C" fn glint_gpu_prepare() -> usize {
    let v = with_renderer(Err("no scene is loaded".to_string()), |r| {
        r.gpu_kernel().map(|k| {
            let buffers: Vec<Value> = k
                .buffers
                .iter()
                .map(|b| json!({"binding": b.binding, "kind": b.kind.name(), "name": b.name, "size": b.bytes.len()}))
                .collect();
            json!({
                "entry_point": k.entry_point(),
                "workgroups": k.workgroups(),
                "storage_buffers": k.storage_buffers(),
                "accum": glint_gpu::kernel::ACCUM,
                "buffers": buffers,
            })
        })
    });
    put(&v.unwrap_or_else(|e| json!({ "error": e })))
}

/// The initial bytes of buffer `index` of [`glint_gpu_prepare`]'s list (null if none),
/// valid until the next load or prepare.
#[no_mangle]
pub extern "C" fn glint_gpu_buffer_ptr(index: u32) -> *const u8 {
    with_renderer(std::ptr::null(), |r| {
        r.gpu
            .as_ref()
            .and_then(|k| k.buffers.get(index as usize))
            .map_or(std::ptr::null(), |b| b.bytes.as_ptr())
    })
}

/// The uniform buffer's bytes for the pass that takes sample `index` of every pixel, in the
/// output buffer; returns their length (0 before [`glint_gpu_prepare`]).
#[no_mangle]
pub extern "C" fn glint_gpu_params(index: u32) -> usize {
    let bytes = with_renderer(None, |r| r.gpu.as_ref().map(|k| k.params(index)));
    put_bytes(bytes.unwrap_or_default())
}

/// Shows the GPU's accumulation after `passes` passes: `len` bytes at `ptr` (from
/// [`glint_alloc`]) are the kernel's accum output as read back. Updates the images of
/// [`glint_mean_ptr`] and [`glint_rgba_ptr`]; returns `passes`, or 0 if the bytes do not fit
/// the image (or nothing is laid out).
///
/// # Safety
/// `ptr` must point at `len` readable bytes of this module's memory.
#[no_mangle]
pub unsafe extern "C" fn glint_gpu_show(ptr: *const u8, len: usize, passes: u32) -> u32 {
    let bytes = if ptr.is_null() || len == 0 {
        &[][..]
    } else {
        unsafe { std::slice::from_raw_parts(ptr, len) }
    };
    with_renderer(0, |r| r.show_accumulated(bytes, passes).unwrap_or(0))
}
