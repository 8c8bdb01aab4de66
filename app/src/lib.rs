//! Library side of the `craneplan` binary: the 3D renderer (usable headless) and the egui
//! workbench, so that tests can drive both.

pub mod export;
pub mod gui;
pub mod models;
pub mod planning;
pub mod render;
#[cfg(target_arch = "wasm32")]
pub mod web;
