//! The engine's integration tests in one test binary (compiling and linking
//! ~30 of them was most of CI's test build), one module per concept.

mod common;

mod attachment;
mod checkpoint;
mod contact_ipc;
mod contact_nonconvex;
mod contact_rigid;
mod contact_soft;
mod fem_boundary;
mod fem_determinism;
mod fem_dynamics;
mod fem_elements;
mod fem_forces;
mod fem_linear_solvers;
mod fem_muscle;
mod fem_statics;
mod geometry_surface;
mod ipc_reference;
mod material_verification;
mod mesh_bcc;
mod mesh_io;
mod nodal_values;
mod output_guard;
mod probes;
mod render;
mod rigid_dynamics;
mod rigid_impulses;
mod rigid_joints;
mod rigid_mass_properties;
mod scene_build;
mod scene_docs;
mod scene_schema;
mod scene_sets;
mod static_solve;
mod verification_scenes;
