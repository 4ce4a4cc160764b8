//! glint-core: the heart of the glint ray tracer.
//!
//! The layout follows pbrt's separation of concerns, one module per concept:
//! geometry ([`ray`], [`shape`]), [`camera`], [`sampling`], [`texture`], [`material`],
//! [`light`], [`sky`], [`scene`] (with its acceleration structure, [`bvh`]), [`integrator`],
//! [`film`] and [`render`].
//! This crate knows nothing of files or terminals: loaders and front ends sit at the edge
//! (`glint-io`, `glint-cli`) and talk to it through plain values and callbacks.

pub mod bsdf;
pub mod bvh;
pub mod bvh8;
pub mod camera;
pub mod distribution;
pub mod envmap;
pub mod film;
pub mod filter;
pub mod image_texture;
pub mod integrator;
pub mod light;
pub mod material;
pub mod math;
pub mod mesh;
pub mod microfacet;
pub mod path;
pub mod ray;
pub mod render;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod shape;
pub mod sky;
pub mod texture;
pub mod triangle;

pub use glam::Vec3;
