//! The few functions of OIDN 1.x's C API (`OpenImageDenoise/oidn.h`) that a denoise needs,
//! looked up in the library [`find`](crate::find) opens, and the one filter glint runs.
//!
//! Handles are released by guards, so that every early return (an OIDN error) frees them.

use crate::find::{self, Opened};
use crate::{DenoiseError, Inputs};
use std::ffi::{c_char, c_int, c_void, CStr};
use std::sync::OnceLock;

type Device = *mut c_void;
type Filter = *mut c_void;

/// `OIDN_DEVICE_TYPE_CPU`: the CPU device (1.x also has only that).
const DEVICE_TYPE_CPU: c_int = 1;
/// `OIDN_FORMAT_FLOAT3`: three 32-bit floats per pixel, as glint's films hold them.
const FORMAT_FLOAT3: c_int = 3;
/// `OIDN_ERROR_NONE`.
const ERROR_NONE: c_int = 0;

/// OIDN's entry points, valid while `_lib` is open (for the life of the process: see
/// [`library`]).
pub struct Api {
    new_device: unsafe extern "C" fn(c_int) -> Device,
    set_device_1i: unsafe extern "C" fn(Device, *const c_char, c_int),
    commit_device: unsafe extern "C" fn(Device),
    get_device_error: unsafe extern "C" fn(Device, *mut *const c_char) -> c_int,
    release_device: unsafe extern "C" fn(Device),
    new_filter: unsafe extern "C" fn(Device, *const c_char) -> Filter,
    #[allow(clippy::type_complexity)]
    set_shared_filter_image:
        unsafe extern "C" fn(Filter, *const c_char, *mut c_void, c_int, usize, usize, usize, usize, usize),
    set_filter_1b: unsafe extern "C" fn(Filter, *const c_char, bool),
    commit_filter: unsafe extern "C" fn(Filter),
    execute_filter: unsafe extern "C" fn(Filter),
    release_filter: unsafe extern "C" fn(Filter),
    _lib: Opened,
}

/// The process's OIDN, opened on first use as `GLINT_OIDN_LIB` says. Never closed: OIDN
/// keeps worker threads, and unloading code that threads may still run would crash.
pub fn library() -> Result<&'static Api, DenoiseError> {
    static API: OnceLock<Result<Api, DenoiseError>> = OnceLock::new();
    API.get_or_init(|| Api::new(find::open(std::env::var_os(find::ENV).as_deref())?))
        .as_ref()
        .map_err(Clone::clone)
}

impl Api {
    fn new(opened: Opened) -> Result<Api, DenoiseError> {
        let lib = &opened.lib;
        let from = opened.from.clone();
        // Copies a function pointer out of the library; the library outlives it (see `_lib`).
        macro_rules! sym {
            ($name:literal) => {
                // SAFETY: the declared type is the function's signature in OIDN 1.x's oidn.h.
                *unsafe { lib.get(concat!($name, "\0").as_bytes()) }.map_err(|e| {
                    DenoiseError::Missing(format!(
                        "{from} is not Open Image Denoise 1.x: it has no {} ({e}).\n{}",
                        $name,
                        find::HOW_TO_GET
                    ))
                })?
            };
        }
        Ok(Api {
            new_device: sym!("oidnNewDevice"),
            set_device_1i: sym!("oidnSetDevice1i"),
            commit_device: sym!("oidnCommitDevice"),
            get_device_error: sym!("oidnGetDeviceError"),
            release_device: sym!("oidnReleaseDevice"),
            new_filter: sym!("oidnNewFilter"),
            set_shared_filter_image: sym!("oidnSetSharedFilterImage"),
            set_filter_1b: sym!("oidnSetFilter1b"),
            commit_filter: sym!("oidnCommitFilter"),
            execute_filter: sym!("oidnExecuteFilter"),
            release_filter: sym!("oidnReleaseFilter"),
            _lib: opened,
        })
    }

    /// Runs the "RT" filter on `inputs` (already checked: sizes match, values finite).
    pub fn run_rt_filter(&self, inputs: &Inputs) -> Result<Vec<[f32; 3]>, DenoiseError> {
        let device = DeviceGuard::new(self)?;
        let filter = FilterGuard::new(&device)?;
        let mut out = vec![[0.0f32; 3]; inputs.color.len()];
        let images = [
            (c"color", Some(inputs.color)),
            (c"albedo", inputs.albedo),
            (c"normal", inputs.normal),
        ];
        for (name, img) in images {
            if let Some(img) = img {
                // OIDN only reads inputs; its C signature is not const.
                filter.set_image(name, img.as_ptr() as *mut c_void, inputs.width, inputs.height);
            }
        }
        filter.set_image(c"output", out.as_mut_ptr() as *mut c_void, inputs.width, inputs.height);
        // SAFETY: a live filter handle and a NUL-terminated name.
        unsafe { (self.set_filter_1b)(filter.0, c"hdr".as_ptr(), true) };
        unsafe { (self.commit_filter)(filter.0) };
        device.check("setting up the filter")?;
        // SAFETY: every image set above outlives this call (they are borrowed or local).
        unsafe { (self.execute_filter)(filter.0) };
        device.check("denoising")?;
        Ok(out)
    }
}

/// A committed CPU device, released on drop.
struct DeviceGuard<'a> {
    api: &'a Api,
    handle: Device,
}

impl<'a> DeviceGuard<'a> {
    /// A CPU device on one thread: with more, OIDN 1.4.3's output varies in its last bits
    /// from run to run (measured: 3 of 5 two-thread runs of one input differed), and glint's
    /// images are the same for a seed whatever runs them.
    fn new(api: &'a Api) -> Result<DeviceGuard<'a>, DenoiseError> {
        // SAFETY: plain constructor call; a null handle is checked.
        let handle = unsafe { (api.new_device)(DEVICE_TYPE_CPU) };
        if handle.is_null() {
            return Err(DenoiseError::Oidn("could not create a CPU device".into()));
        }
        let device = DeviceGuard { api, handle };
        // SAFETY: a live device and a NUL-terminated parameter name.
        unsafe { (api.set_device_1i)(handle, c"numThreads".as_ptr(), 1 as c_int) };
        unsafe { (api.commit_device)(handle) };
        device.check("starting the CPU device")?;
        Ok(device)
    }

    /// OIDN's first error since the last check, with its message.
    fn check(&self, doing: &str) -> Result<(), DenoiseError> {
        let mut message: *const c_char = std::ptr::null();
        // SAFETY: a live device; OIDN sets `message` to a string it owns, or leaves it null.
        let code = unsafe { (self.api.get_device_error)(self.handle, &mut message) };
        if code == ERROR_NONE {
            return Ok(());
        }
        let text = if message.is_null() {
            String::from("(no message)")
        } else {
            // SAFETY: non-null, NUL-terminated, valid until the next OIDN call on this device.
            unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned()
        };
        Err(DenoiseError::Oidn(format!("{doing}: {text} ({})", error_name(code))))
    }
}

impl Drop for DeviceGuard<'_> {
    fn drop(&mut self) {
        // SAFETY: the handle is live and released once.
        unsafe { (self.api.release_device)(self.handle) }
    }
}

/// An "RT" filter on a device, released on drop (before its device: declared after it).
struct FilterGuard<'a>(Filter, &'a DeviceGuard<'a>);

impl<'a> FilterGuard<'a> {
    fn new(device: &'a DeviceGuard<'a>) -> Result<FilterGuard<'a>, DenoiseError> {
        // SAFETY: a live device and a NUL-terminated filter type.
        let handle = unsafe { (device.api.new_filter)(device.handle, c"RT".as_ptr()) };
        device.check("creating the RT filter")?;
        if handle.is_null() {
            return Err(DenoiseError::Oidn("could not create the RT filter".into()));
        }
        Ok(FilterGuard(handle, device))
    }

    /// Shares a `width` x `height` image of three floats per pixel, packed row by row.
    fn set_image(&self, name: &CStr, ptr: *mut c_void, width: u32, height: u32) {
        let (w, h) = (width as usize, height as usize);
        // SAFETY: `ptr` holds w*h*3 floats (checked by the caller); strides 0 mean packed.
        unsafe { (self.1.api.set_shared_filter_image)(self.0, name.as_ptr(), ptr, FORMAT_FLOAT3, w, h, 0, 0, 0) }
    }
}

impl Drop for FilterGuard<'_> {
    fn drop(&mut self) {
        // SAFETY: the handle is live and released once.
        unsafe { (self.1.api.release_filter)(self.0) }
    }
}

/// OIDN's name for an error code.
fn error_name(code: c_int) -> &'static str {
    match code {
        1 => "OIDN_ERROR_UNKNOWN",
        2 => "OIDN_ERROR_INVALID_ARGUMENT",
        3 => "OIDN_ERROR_INVALID_OPERATION",
        4 => "OIDN_ERROR_OUT_OF_MEMORY",
        5 => "OIDN_ERROR_UNSUPPORTED_HARDWARE",
        6 => "OIDN_ERROR_CANCELLED",
        _ => "unknown OIDN error code",
    }
}
