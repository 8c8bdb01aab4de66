//! The 3D view of the workbench, usable without a window: CPU meshes of what is shown
//! ([`scene`]), an orbit camera ([`camera`]), the wgpu renderer ([`gpu`]) and headless
//! rendering to an RGBA image ([`offscreen`]).

pub mod camera;
pub mod gpu;
pub mod mesh;
#[cfg(not(target_arch = "wasm32"))]
pub mod offscreen;
pub mod scene;

pub use camera::{Camera, ViewPreset};
pub use scene::{Path, SceneMesh, SceneSpec};
