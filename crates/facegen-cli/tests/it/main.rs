//! The real `facegen` binary, end to end, in temporary folders, on the built-in demo data: one
//! test binary, so the demo data and the model trained on it ([`common::demo`]) are made once.

mod common;

mod analysis;
mod capture;
mod cells;
mod cli;
mod export_gltf;
mod rig;
mod units_fps;
mod view;
