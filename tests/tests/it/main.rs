//! End-to-end tests of the library on the built-in demo data, one binary: the demo model is
//! trained once for all of them ([`facegen_demo::trained`]).

mod gltf_validator;
mod pipeline;
mod python_reads_model;
mod transitions;
