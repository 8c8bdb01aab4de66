//! Library side of the `craneplan` binary: the 3D renderer (usable headless) and the egui
//! workbench, so that tests can drive both; Rerun recordings and the zenoh publisher.

pub mod export;
pub mod gui;
#[cfg(all(feature = "publish", not(target_arch = "wasm32")))]
pub mod publish;
#[cfg(not(target_arch = "wasm32"))]
pub mod record;
pub mod render;
#[cfg(target_arch = "wasm32")]
pub mod web;
