//! facegen-core's integration tests, one binary: the public API on the demo data
//! (`facegen-demo`), with the demo model trained once for all of them ([`facegen_demo::trained`]).

mod capture;
mod cells;
mod crossval;
mod estimate;
mod fuzz_corpus;
mod gltf_conventions;
mod gltf_export;
mod gltf_import;
mod layering;
mod model_header;
mod rig;
mod streaming;
mod units_fps;
mod warnings;
