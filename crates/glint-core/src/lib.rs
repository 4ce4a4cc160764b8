//! glint-core: the heart of the glint ray tracer.
//!
//! The layout follows pbrt-v4's separation of concerns: one module per concept, and a folder
//! where a concept has several files (tests sit beside each file):
//!
//! - [`geometry`]: rays ([`geometry::ray`]), shapes ([`geometry::shape`]), triangles and
//!   meshes, and the hit records ([`geometry::hit`]);
//! - [`accel`]: the bounding volume hierarchy (SAH build, 8-wide traversal, statistics);
//! - [`sampling`]: random numbers, warps, the pixel samplers (Owen-scrambled Sobol) and
//!   tabulated distributions;
//! - [`bsdf`]: scattering models (Fresnel, GGX microfacets, one file per lobe family);
//! - [`texture`], [`image_texture`], [`material`] (what a scene says a surface is made of,
//!   turned into a BSDF at each hit), [`light`], [`sky`], [`envmap`];
//! - [`scene`] (objects, lights, sky and the acceleration structure over them), [`camera`];
//! - [`integrator`]: path tracing, Whitted ray tracing, debug views and the observer that
//!   explains a pixel;
//! - [`film`], [`filter`] and [`render`] (the parallel, progressive render loop);
//! - [`animation`]: keyframe tracks and animated transforms, evaluated at a time t;
//! - [`math`]: reflect, refract, orthonormal basis and luminance, one implementation each.
//!
//! This crate knows nothing of files or terminals: loaders and front ends sit at the edge
//! (`glint-io`, `glint-cli`) and talk to it through plain values and callbacks.
//!
//! # The flat facade
//!
//! Modules that moved into a folder stay reachable at their old, flat paths
//! (`glint_core::shape::Sphere`, `glint_core::bvh::Bvh`, `glint_core::path::radiance`,
//! `glint_core::sampler::SamplerKind`, ...): the re-exports below are the crate's flat facade,
//! so front ends need not follow the internal layout.

pub mod accel;
pub mod animation;
pub mod bsdf;
pub mod camera;
pub mod envmap;
pub mod film;
pub mod filter;
pub mod geometry;
pub mod image_texture;
pub mod integrator;
pub mod light;
pub mod material;
pub mod math;
pub mod motion;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod sky;
#[cfg(test)]
pub(crate) mod testing;
pub mod texture;

pub use accel as bvh;
pub use accel::bvh8;
pub use bsdf::microfacet;
pub use geometry::{mesh, ray, shape, triangle};
pub use integrator::path;
pub use sampling::{distribution, sampler};

pub use glam::Vec3;
