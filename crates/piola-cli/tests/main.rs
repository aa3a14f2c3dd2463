//! The CLI's integration tests in one test binary, one module per command
//! or concern; each runs the built `piola`.

mod common;

mod bad_input_scene;
mod bench_cli;
mod hunt;
mod mesh_cli;
mod output_text;
mod pictures;
mod resume;
mod scenes;
mod view;
