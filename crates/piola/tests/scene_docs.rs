//! The examples of docs/scene-format.md are valid: the complete scene, the
//! material table, the body example and the polygon shape build, the mesh
//! examples parse.

use std::path::Path;

use piola::scene::{MeshSpec, SceneFile};

fn json_blocks() -> Vec<String> {
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scene-format.md");
    let text = std::fs::read_to_string(doc).unwrap();
    text.split("```json\n")
        .skip(1)
        .map(|b| b.split("```").next().unwrap().to_string())
        .collect()
}

fn build(text: &str) {
    let file = SceneFile::parse(text, Path::new("docs/scene-format.md")).unwrap();
    let result = match file.dimension() {
        2 => file.build::<2>().map(|_| ()),
        _ => file.build::<3>().map(|_| ()),
    };
    result.unwrap();
}

#[test]
fn the_complete_scene_builds() {
    let scenes: Vec<String> = json_blocks()
        .into_iter()
        .filter(|b| {
            b.contains("\"settings\"")
                && b.contains("\"bodies\"")
                && !b.contains("\"rigid_bodies\"")
        })
        .collect();
    assert_eq!(scenes.len(), 1);
    build(&scenes[0]);
}

#[test]
fn the_rigid_body_scenes_build_with_every_body_and_joint() {
    let scenes: Vec<String> = json_blocks()
        .into_iter()
        .filter(|b| b.contains("\"settings\"") && b.contains("\"rigid_bodies\""))
        .collect();
    // The 3D scene with every shape and joint kind, and the 2D one.
    assert_eq!(scenes.len(), 2);
    // Parsed as the document itself, so the mesh path resolves from docs/.
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scene-format.md");
    for text in &scenes {
        let file = SceneFile::parse(text, &doc).unwrap();
        let (bodies, joints) = match file.dimension() {
            2 => {
                let b = file.build::<2>().unwrap();
                (b.model.rigid_bodies.len(), b.model.joints.len())
            }
            _ => {
                let b = file.build::<3>().unwrap();
                (b.model.rigid_bodies.len(), b.model.joints.len())
            }
        };
        assert_eq!(bodies, file.scene.rigid_bodies.len());
        assert_eq!(joints, file.scene.joints.len());
    }
}

#[test]
fn every_documented_material_builds_in_2d() {
    let block = json_blocks()
        .into_iter()
        .find(|b| b.contains("\"stable_neo_hookean\""))
        .unwrap();
    let materials: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&block).unwrap();
    assert_eq!(materials.len(), 8);
    let bodies: Vec<String> = materials
        .keys()
        .map(|name| {
            format!(
                r#"{{ "material": "{name}", "mesh": {{ "rectangle": {{ "size": [1, 1], "cells": [1, 1] }} }} }}"#
            )
        })
        .collect();
    build(&format!(
        r#"{{ "settings": {{ "dimension": 2, "duration": 1, "frame_rate": 1, "dt": 0.1,
               "integrator": {{ "implicit": {{}} }} }},
             "materials": {block}, "bodies": [{}] }}"#,
        bodies.join(",")
    ));
}

#[test]
fn the_body_example_builds() {
    let body = json_blocks()
        .into_iter()
        .find(|b| b.contains("\"biceps\""))
        .unwrap();
    build(&format!(
        r#"{{ "settings": {{ "dimension": 3, "duration": 1, "frame_rate": 1, "dt": 0.1,
               "integrator": {{ "implicit": {{}} }} }},
             "materials": {{ "muscle": {{ "density": 1060, "model": {{ "muscle": {{
               "youngs_modulus": 3e4, "poisson_ratio": 0.45, "max_isometric_stress": 3e5 }} }} }} }},
             "bodies": [{body}] }}"#
    ));
}

#[test]
fn every_mesh_kind_has_an_example_that_parses() {
    let block = json_blocks()
        .into_iter()
        .find(|b| b.contains("\"cylinder\""))
        .unwrap();
    let mut documented: Vec<String> = block
        .lines()
        .map(|line| {
            serde_json::from_str::<MeshSpec>(line).unwrap_or_else(|e| panic!("{line}: {e}"));
            let value: serde_json::Value = serde_json::from_str(line).unwrap();
            value.as_object().unwrap().keys().next().unwrap().clone()
        })
        .collect();
    documented.dedup();
    // The kinds, in the order of the MeshSpec variants: each variant of the
    // schema's oneOf requires its one key.
    let schema: serde_json::Value = serde_json::from_str(&piola::scene::schema_json()).unwrap();
    let kinds: Vec<String> = schema["$defs"]["MeshSpec"]["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["required"][0].as_str().unwrap().to_string())
        .collect();
    assert_eq!(documented, kinds);
}

#[test]
fn the_attachment_example_parses() {
    let blocks: Vec<String> = json_blocks()
        .into_iter()
        .filter(|b| b.contains("\"attachments\"") && !b.contains("\"settings\""))
        .collect();
    assert_eq!(blocks.len(), 1);
    let value: serde_json::Value = serde_json::from_str(&blocks[0]).unwrap();
    let attachments: Vec<piola::scene::AttachmentSpec> =
        serde_json::from_value(value["attachments"].clone()).unwrap();
    assert_eq!(attachments.len(), 1);
    assert_eq!(attachments[0].rigid_body, "forearm");
}

#[test]
fn the_polygon_example_builds_a_body_of_its_area() {
    let blocks: Vec<String> = json_blocks()
        .into_iter()
        .filter(|b| b.contains("\"polygon\"") && !b.contains("\"settings\""))
        .collect();
    assert_eq!(blocks.len(), 1);
    let text = format!(
        r#"{{ "settings": {{ "dimension": 2, "duration": 1, "frame_rate": 1, "dt": 0.01,
               "integrator": {{ "explicit": {{}} }} }},
             "rigid_bodies": [ {{ "shape": {}, "density": 1 }} ] }}"#,
        blocks[0]
    );
    let file = SceneFile::parse(&text, Path::new("docs/scene-format.md")).unwrap();
    let built = file.build::<2>().unwrap();
    // The documented cup: a 0.4 x 0.15 block less its 0.3 x 0.11 hollow,
    // 0.027 m^2; at density 1 the mass is the area, to rounding.
    let mass = built.model.rigid_bodies[0].model.mass;
    assert!((mass - (0.4 * 0.15 - 0.3 * 0.11)).abs() < 1e-15, "{mass}");
}

#[test]
fn the_sets_example_builds_on_a_beam() {
    let block = json_blocks()
        .into_iter()
        .find(|b| b.starts_with("\"sets\""))
        .unwrap();
    // A 1 x 0.1 x 0.1 beam of 10 x 1 x 1 cells, 6 tetrahedra each.
    let text = format!(
        r#"{{ "settings": {{ "dimension": 3, "duration": 1, "frame_rate": 1, "integrator": {{ "static": {{}} }} }},
             "materials": {{ "steel": {{ "density": 7800, "model": {{ "linear": {{ "youngs_modulus": 2e11, "poisson_ratio": 0.3 }} }} }} }},
             "bodies": [ {{ "name": "beam", "material": "steel",
               "mesh": {{ "box": {{ "size": [1, 0.1, 0.1], "cells": [10, 1, 1] }} }},
               {block} }} ] }}"#
    );
    let file = SceneFile::parse(&text, Path::new("docs/scene-format.md")).unwrap();
    let built = file.build::<3>().unwrap();
    let mesh = &built.model.deformables[0].mesh;
    let count = |name: &str| {
        let s = mesh.set(name).unwrap();
        (s.nodes.len(), s.facets.len() / 3, s.elements.len())
    };
    assert_eq!(count("clamp"), (4, 0, 0));
    assert_eq!(count("pins"), (3, 0, 0));
    // The end face x = 1: one square of 2 triangles.
    assert_eq!(count("tip"), (4, 2, 0));
    // The 2 cells between x = 0.4 and 0.6, and their surface: 2 end
    // squares and 4 sides of 2 squares, 2 triangles per square.
    assert_eq!(count("core"), (12, 0, 12));
    assert_eq!(count("core surface"), (12, 20, 0));
}
