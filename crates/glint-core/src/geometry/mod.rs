//! Geometry: rays, the shapes they hit (analytic shapes, triangles, meshes) and the records
//! of a hit.

pub mod hit;
pub mod mesh;
pub mod motion;
pub mod ray;
pub mod shape;
pub mod triangle;
