//! Named sets defined in scenes (a body's `sets`): their members counted
//! on a Kuhn-split box, the patch test with its constraints, load and
//! probe on scene sets, and the errors of bad set definitions.

use std::path::Path;

use piola::scene::{Run, SceneFile};
use serde_json::{json, Value};

fn patch() -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/patch-test.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn build(scene: &Value) -> Result<piola::scene::BuiltScene<3>, String> {
    SceneFile::parse(&scene.to_string(), Path::new("sets.json"))
        .and_then(|s| s.build::<3>())
        .map_err(|e| e.to_string())
}

fn half_space(point: [f64; 3], normal: [f64; 3]) -> Value {
    json!({ "half_space": { "point": point, "normal": normal } })
}

#[test]
fn scene_sets_hold_the_nodes_elements_and_facets_they_name() {
    // The unit cube in 3 x 3 x 3 cells of 6 tetrahedra each.
    let mut scene = patch();
    scene["bodies"][0]["sets"] = json!([
        { "name": "left", "nodes": half_space([0.0; 3], [-1.0, 0.0, 0.0]) },
        { "name": "listed", "nodes": { "nodes": [5, 3, 5, 0] } },
        { "name": "corner cell", "elements": { "box": { "min": [0, 0, 0], "max": [0.34, 0.34, 0.34] } } },
        { "name": "corner surface", "boundary": "corner cell" },
        { "name": "top", "facets": half_space([0.0, 1.0, 0.0], [0.0, 1.0, 0.0]) },
        { "name": "top again", "facets": { "set": "top" } },
        { "name": "cube surface", "boundary": "all cube" },
    ]);
    // A set may name a later one only after it: define "all cube" first.
    scene["bodies"][0]["sets"]
        .as_array_mut()
        .unwrap()
        .insert(0, json!({ "name": "all cube", "elements": "all" }));
    let built = build(&scene).unwrap();
    let mesh = &built.model.deformables[0].mesh;
    let set = |name: &str| mesh.set(name).unwrap();
    assert_eq!((set("left").dimension, set("left").nodes.len()), (0, 16));
    assert_eq!(set("listed").nodes, [0, 3, 5]);
    let cell = set("corner cell");
    assert_eq!(
        (cell.dimension, cell.elements.len(), cell.nodes.len()),
        (3, 6, 8)
    );
    // A cube cell's surface: 6 faces of 2 triangles, on its 8 corners.
    let surface = set("corner surface");
    assert_eq!((surface.dimension, surface.facets.len() / 3), (2, 12));
    assert_eq!(surface.nodes, cell.nodes);
    // The top face: 3 x 3 squares of 2 triangles on 16 nodes.
    let top = set("top");
    assert_eq!(
        (top.dimension, top.facets.len() / 3, top.nodes.len()),
        (2, 18, 16)
    );
    assert_eq!(set("top again").facets, top.facets);
    // The whole cube's surface is its 6 x 18 boundary facets.
    assert_eq!(set("cube surface").facets.len() / 3, 6 * 18);
}

#[test]
fn the_patch_test_on_scene_sets_reads_hookes_stress_and_balances_the_load() {
    // The patch test's rollers, traction and a probe, each on a scene set
    // instead of a region: the same exact solution (sigma_xx = 1000 Pa),
    // and the x rollers' reaction is the applied 1000 N. Tolerance 1e-12 as
    // in static_solve.rs.
    let mut scene = patch();
    let body = &mut scene["bodies"][0];
    body["sets"] = json!([
        { "name": "x0", "nodes": half_space([0.0; 3], [-1.0, 0.0, 0.0]) },
        { "name": "y0", "nodes": half_space([0.0; 3], [0.0, -1.0, 0.0]) },
        { "name": "z0", "nodes": half_space([0.0; 3], [0.0, 0.0, -1.0]) },
        { "name": "end", "facets": half_space([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]) },
        { "name": "solid", "elements": "all" },
    ]);
    body["constraints"] = json!([
        { "region": { "set": "x0" }, "axes": ["x"] },
        { "region": { "set": "y0" }, "axes": ["y"] },
        { "region": { "set": "z0" }, "axes": ["z"] },
    ]);
    body["loads"] =
        json!([{ "traction": { "region": { "set": "end" }, "traction": [1000, 0, 0] } }]);
    scene["probes"] = json!([
        { "name": "mean stress", "body": "cube", "field": "cauchy_stress", "region": { "set": "solid" }, "reduce": "mean" }
    ]);
    let mut run = Run::new(build(&scene).unwrap()).unwrap();
    for _ in 0..4 {
        run.advance_frame().unwrap();
    }
    let r = run.world().reactions().unwrap()[0][0];
    assert!((r.force[0] + 1000.0).abs() < 1e-12 * 1000.0, "{r:?}");
    let probes = piola::io::probe::probe_values(&run.model, &run.state);
    let sigma = &probes[0];
    assert!((sigma[0] - 1000.0).abs() < 1e-12 * 1000.0, "{sigma:?}");
    for k in 1..9 {
        assert!(sigma[k].abs() < 1e-12 * 1000.0, "{sigma:?}");
    }
}

#[test]
fn bad_set_definitions_are_refused_naming_the_set() {
    let cases = [
        (
            json!([{ "name": "a", "nodes": "all" }, { "name": "a", "elements": "all" }]),
            "bodies[0].sets[1].name: set 'a' already exists",
        ),
        (
            json!([{ "name": "a", "nodes": "all", "elements": "all" }]),
            "bodies[0].sets[0]: a set is exactly one of `nodes`, `elements`, `facets`",
        ),
        (
            json!([{ "name": "a" }]),
            "bodies[0].sets[0]: a set is exactly one of",
        ),
        (
            json!([{ "name": "a", "nodes": "all" }, { "name": "b", "boundary": "a" }]),
            "bodies[0].sets[1].boundary: set 'a' is of dimension 0: a boundary is that of a set of elements (dimension 3)",
        ),
        (
            json!([{ "name": "b", "boundary": "c" }, { "name": "c", "elements": "all" }]),
            "bodies[0].sets[0].boundary: no set 'c' (a set must be defined before its boundary)",
        ),
        (
            json!([{ "name": "far", "nodes": { "box": { "min": [5, 5, 5], "max": [6, 6, 6] } } }]),
            "bodies[0].sets[0]: set 'far' is empty: it holds no node of the body",
        ),
        (
            json!([{ "name": "inside", "facets": { "box": { "min": [0.2, 0.2, 0.2], "max": [0.8, 0.8, 0.8] } } }]),
            "set 'inside' is empty: it holds no facet of the body",
        ),
        (
            json!([{ "name": "", "nodes": "all" }]),
            "bodies[0].sets[0].name: name is empty",
        ),
        (
            json!([{ "name": "a", "nodes": { "nodes": [0, 64] } }]),
            "bodies[0].sets[0].nodes.nodes[1]: node 64 does not exist: the mesh has 64 nodes",
        ),
    ];
    for (sets, expected) in cases {
        let mut scene = patch();
        scene["bodies"][0]["sets"] = sets.clone();
        let message = build(&scene).map(|_| ()).unwrap_err();
        assert!(message.contains(expected), "{sets}: {message}");
    }
    // A constraint on a set that does not exist lists the scene's sets.
    let mut scene = patch();
    scene["bodies"][0]["sets"] = json!([{ "name": "x0", "nodes": "all" }]);
    scene["bodies"][0]["constraints"][0]["region"] = json!({ "set": "x1" });
    let message = build(&scene).map(|_| ()).unwrap_err();
    assert!(
        message.contains("no set 'x1' in the mesh; its sets are 'x0'"),
        "{message}"
    );
}
