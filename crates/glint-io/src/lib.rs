//! glint's edge: scene files in, image files out. The core crate knows nothing of files;
//! everything that touches the file system lives here.

pub mod cameras;
pub mod convert;
pub mod formats;
pub mod gltf_scene;
pub mod image_in;
pub mod image_out;
pub mod mesh_file;
pub mod mitsuba;
pub mod obj;
pub mod pbrt;
pub mod ply;
pub mod render_settings;
pub mod scene;
pub mod scene_file;
pub mod suggest;
pub mod trace_json;
