//! Mesh file formats: round trips of every volume and surface format,
//! what readers keep and ignore, and robustness — random bytes and every
//! truncation of a valid file fed to every parser give an error, never a
//! panic.

use crate::common;

use common::Rng;
use piola::io::vtk::VtuEncoding;
use piola::io::{
    read_medit, read_msh, read_obj, read_stl, read_tetgen, read_vtk, read_vtu, write_medit,
    write_msh, write_obj, write_stl_ascii, write_stl_binary, write_tetgen, write_vtk,
    write_vtu_mesh, FileEncoding, MshVersion, VolumeMesh,
};
use piola::mesh_gen::{icosphere, structured_grid, GridSpec};
use piola::Vector;

/// A Kuhn-split box with positions perturbed off the binary grid, so the
/// round trip exercises the decimal representation of the coordinates.
fn volume_mesh<const D: usize>() -> VolumeMesh
where
    piola::Dim<D>: piola::Spatial<D>,
{
    let mut mesh = structured_grid(&GridSpec::<D> {
        origin: Vector::<D>::zeros(),
        size: Vector::<D>::repeat(1.0),
        cells: [2; D],
    })
    .unwrap();
    let mut rng = Rng::new(9);
    for p in &mut mesh.positions {
        // 0.01 of a cell of 0.5 keeps every element positively oriented.
        *p += 0.01 * rng.vector::<D>();
    }
    VolumeMesh::from_simplex_mesh(&mesh)
}

type Reader = fn(&[u8]) -> piola::Result<VolumeMesh>;
type Writer = fn(&VolumeMesh) -> Vec<u8>;

/// Each volume format as (name, writer to bytes, reader of bytes); TetGen's
/// two files travel as one buffer split at a NUL byte for the table.
fn formats() -> Vec<(&'static str, Writer, Reader)> {
    vec![
        (
            "msh 4.1",
            |m| bytes(|w| write_msh(w, m, MshVersion::V41, FileEncoding::Ascii)),
            |b| read_msh(b, "t.msh"),
        ),
        (
            "msh 2.2",
            |m| bytes(|w| write_msh(w, m, MshVersion::V22, FileEncoding::Ascii)),
            |b| read_msh(b, "t.msh"),
        ),
        (
            "msh 2.2 binary",
            |m| bytes(|w| write_msh(w, m, MshVersion::V22, FileEncoding::Binary)),
            |b| read_msh(b, "t.msh"),
        ),
        (
            "vtu",
            |m| bytes(|w| write_vtu_mesh(w, m, VtuEncoding::Ascii)),
            |b| read_vtu(b, "t.vtu"),
        ),
        (
            "vtu compressed",
            |m| bytes(|w| write_vtu_mesh(w, m, VtuEncoding::Compressed)),
            |b| read_vtu(b, "t.vtu"),
        ),
        (
            "msh 4.1 binary",
            |m| bytes(|w| write_msh(w, m, MshVersion::V41, FileEncoding::Binary)),
            |b| read_msh(b, "t.msh"),
        ),
        ("msh 4.1 binary with entities", binary_msh_41, |b| {
            read_msh(b, "t.msh")
        }),
        (
            "vtk",
            |m| bytes(|w| write_vtk(w, m, FileEncoding::Ascii)),
            |b| read_vtk(b, "t.vtk"),
        ),
        (
            "vtk binary",
            |m| bytes(|w| write_vtk(w, m, FileEncoding::Binary)),
            |b| read_vtk(b, "t.vtk"),
        ),
        (
            "medit",
            |m| bytes(|w| write_medit(w, m)),
            |b| read_medit(b, "t.mesh"),
        ),
        (
            "tetgen",
            |m| {
                let (mut node, mut ele) = (Vec::new(), Vec::new());
                write_tetgen(&mut node, &mut ele, m).unwrap();
                node.push(0);
                node.extend(ele);
                node
            },
            |b| {
                let split = b.iter().position(|&c| c == 0).unwrap_or(b.len());
                let ele = b.get(split + 1..).unwrap_or(&[]);
                read_tetgen(&b[..split], "t.node", ele, "t.ele")
            },
        ),
    ]
}

/// A binary Gmsh 4.1 file of `mesh` as Gmsh itself writes one (8-byte
/// size_t), with an `$Entities` section (which `write_msh` leaves out): one
/// volume or surface entity, with its bounding box, holding every node and
/// element.
fn binary_msh_41(mesh: &VolumeMesh) -> Vec<u8> {
    let size = |out: &mut Vec<u8>, v: usize| out.extend((v as u64).to_le_bytes());
    let int = |out: &mut Vec<u8>, v: i32| out.extend(v.to_le_bytes());
    let (dim, kind) = match mesh.dimension {
        3 => (3, 4),
        _ => (2, 2),
    };
    let mut out = b"$MeshFormat\n4.1 1 8\n".to_vec();
    int(&mut out, 1);
    out.extend(b"\n$EndMeshFormat\n$Entities\n");
    for n in [0, 0, usize::from(dim == 2), usize::from(dim == 3)] {
        size(&mut out, n);
    }
    int(&mut out, 1);
    for v in [0.0f64, 0.0, 0.0, 1.0, 1.0, 1.0] {
        out.extend(v.to_le_bytes());
    }
    size(&mut out, 0);
    size(&mut out, 0);
    out.extend(b"\n$EndEntities\n$Nodes\n");
    let n = mesh.points.len();
    for v in [1, n, 1, n] {
        size(&mut out, v);
    }
    int(&mut out, dim);
    int(&mut out, 1);
    int(&mut out, 0);
    size(&mut out, n);
    (1..=n).for_each(|t| size(&mut out, t));
    for p in &mesh.points {
        p.iter().for_each(|v| out.extend(v.to_le_bytes()));
    }
    out.extend(b"\n$EndNodes\n$Elements\n");
    let k = mesh.dimension + 1;
    let cells = mesh.simplices.len() / k;
    for v in [1, cells, 1, cells] {
        size(&mut out, v);
    }
    int(&mut out, dim);
    int(&mut out, 1);
    int(&mut out, kind);
    size(&mut out, cells);
    for (c, element) in mesh.simplices.chunks(k).enumerate() {
        size(&mut out, c + 1);
        element.iter().for_each(|&v| size(&mut out, v as usize + 1));
    }
    out.extend(b"\n$EndElements\n");
    out
}

fn bytes(f: impl FnOnce(&mut Vec<u8>) -> std::io::Result<()>) -> Vec<u8> {
    let mut out = Vec::new();
    f(&mut out).unwrap();
    out
}

#[test]
fn volume_formats_round_trip_exactly_in_2d_and_3d() {
    for mesh in [volume_mesh::<3>(), volume_mesh::<2>()] {
        for (name, write, read) in formats() {
            // Writers print the shortest decimal that reads back to the same
            // double, so the round trip is bit-exact.
            let back = read(&write(&mesh)).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(back, mesh, "{name} {}D", mesh.dimension);
        }
    }
    let mesh = volume_mesh::<3>();
    assert_eq!(mesh.element_count(), 48);
    let simplex = mesh.to_simplex_mesh::<3>().unwrap();
    assert_eq!(simplex.element_count(), 48);
    assert!(mesh.to_simplex_mesh::<2>().is_err());
}

#[test]
fn surface_formats_round_trip() {
    let sphere = icosphere(0.7, 2).unwrap();
    let obj = read_obj(&bytes(|w| write_obj(w, &sphere)), "s.obj").unwrap();
    let ascii = read_stl(&bytes(|w| write_stl_ascii(w, &sphere)), "s.stl").unwrap();
    let binary = read_stl(&bytes(|w| write_stl_binary(w, &sphere)), "s.stl").unwrap();
    for (name, s, tolerance) in [
        ("obj", &obj, 0.0),
        ("ascii stl", &ascii, 0.0),
        // Binary STL stores f32: coordinates below 0.7 round by at most
        // 2^-25, a corner by at most sqrt(3) 2^-25 = 5.2e-8.
        ("binary stl", &binary, 6e-8),
    ] {
        // STL welds corners in order of appearance: compare face corners.
        assert_eq!(s.face_count(), sphere.face_count(), "{name}");
        for f in 0..s.face_count() {
            for (&a, &b) in s.face(f).iter().zip(sphere.face(f)) {
                let (a, b) = (s.vertices()[a as usize], sphere.vertices()[b as usize]);
                assert!((a - b).norm() <= tolerance, "{name}");
            }
        }
    }
}

#[test]
fn readers_keep_the_volume_elements_and_ignore_boundary_markup() {
    // Gmsh 4.1 with a point, a boundary triangle and a tetrahedron block.
    let msh = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n1\n3 1 \"solid\"\n$EndPhysicalNames\n\
$Nodes\n2 4 1 4\n0 1 0 1\n1\n0 0 0\n3 1 0 3\n2\n3\n4\n1 0 0\n0 1 0\n0 0 1\n$EndNodes\n\
$Elements\n3 3 1 3\n0 1 15 1\n1 1\n2 1 2 1\n2 1 3 2\n3 1 4 1\n3 1 2 3 4\n$EndElements\n";
    let m = read_msh(msh.as_bytes(), "t.msh").unwrap();
    assert_eq!((m.dimension, m.element_count(), m.points.len()), (3, 1, 4));
    // Exactly 1/6: the unit corner tetrahedron.
    assert_eq!(m.signed_measure(0), 1.0 / 6.0);
    // TetGen files whose every element is mirrored are flipped as a whole.
    let node = "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n";
    let m = read_tetgen(node.as_bytes(), "t.node", b"1 4 0\n0 0 2 1 3\n", "t.ele").unwrap();
    assert_eq!(m.signed_measure(0), 1.0 / 6.0);
    // Legacy VTK 5.1 offsets and connectivity.
    let vtk = "# vtk DataFile Version 5.1\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\n\
CELLS 2 4\nOFFSETS vtktypeint64\n0 4\nCONNECTIVITY vtktypeint64\n0 1 2 3\nCELL_TYPES 1\n10\n";
    let m = read_vtk(vtk.as_bytes(), "t.vtk").unwrap();
    assert_eq!(m.signed_measure(0), 1.0 / 6.0);
    // MEDIT with skipped sections.
    let medit =
        "MeshVersionFormatted 2\nDimension 3\nVertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n\
Edges\n1\n1 2 0\nCorners\n1\n1\nTetrahedra\n1\n1 2 3 4 7\nEnd\n";
    let m = read_medit(medit.as_bytes(), "t.mesh").unwrap();
    assert_eq!(m.signed_measure(0), 1.0 / 6.0);
    // OBJ quads are split into fans; texture/normal indices are ignored.
    let cube = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nvn 0 0 1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1/1 2/1 6/1 5/1\nf 2//1 3//1 7//1 6//1\nf 3 4 8 7\nf -8 -4 -1 -5\n";
    let s = read_obj(cube.as_bytes(), "cube.obj").unwrap();
    assert_eq!(s.face_count(), 12);
    assert!((s.enclosed_measure() - 1.0).abs() < 1e-15);
}

/// Feeds `bytes` to a parser: it must return, Ok or Err, without panicking.
fn parses(read: Reader, bytes: &[u8]) -> bool {
    read(bytes).is_ok()
}

#[test]
fn random_bytes_and_truncations_are_errors_never_panics() {
    let mut rng = Rng::new(31);
    let random = |rng: &mut Rng, n: usize| -> Vec<u8> {
        (0..n)
            .map(|_| ((rng.uniform() + 1.0) * 128.0) as u8)
            .collect()
    };
    let mesh = volume_mesh::<3>();
    let sphere = icosphere(1.0, 1).unwrap();
    let mut all: Vec<(&str, Vec<u8>, Reader)> = formats()
        .into_iter()
        .map(|(name, write, read)| (name, write(&mesh), read))
        .collect();
    let surface = |b: &[u8]| read_obj(b, "t.obj").map(|_| volume_mesh::<2>());
    all.push(("obj", bytes(|w| write_obj(w, &sphere)), surface));
    let stl: Reader = |b| read_stl(b, "t.stl").map(|_| volume_mesh::<2>());
    all.push(("ascii stl", bytes(|w| write_stl_ascii(w, &sphere)), stl));
    all.push(("binary stl", bytes(|w| write_stl_binary(w, &sphere)), stl));
    for (name, valid, read) in &all {
        assert!(parses(*read, valid), "{name}: the valid file");
        for n in [0, 1, 10, 84, 134, 300, 1000] {
            assert!(
                !parses(*read, &random(&mut rng, n)),
                "{name}: {n} random bytes"
            );
        }
        // Random bytes after a valid first line reach deeper code.
        let first_line = valid.iter().position(|&b| b == b'\n').unwrap_or(0) + 1;
        for _ in 0..50 {
            let mut b = valid[..first_line].to_vec();
            b.extend(random(&mut rng, 200));
            assert!(!parses(*read, &b), "{name}: header + random bytes");
        }
        // Every truncation that drops content. Formats without an end
        // marker (TetGen, OBJ, legacy VTK) cannot tell a cut inside the
        // last number from a shorter number, so cuts on their last line
        // are only required not to panic; binary STL checks its length,
        // and ASCII STL ends with a free-text solid name.
        let content = valid
            .iter()
            .rposition(|b| !b.is_ascii_whitespace())
            .unwrap()
            + 1;
        let last_line = valid[..content]
            .iter()
            .rposition(|&b| b == b'\n')
            .unwrap_or(0);
        let no_end_marker = matches!(*name, "tetgen" | "obj" | "vtk" | "ascii stl");
        for cut in 0..content {
            let ok = parses(*read, &valid[..cut]);
            if !(no_end_marker && cut > last_line) {
                assert!(!ok, "{name}: truncated to {cut} of {} bytes", valid.len());
            }
        }
        // Random single-byte changes: any outcome but a panic.
        for _ in 0..300 {
            let mut b = valid.clone();
            let at = ((rng.uniform() + 1.0) * 0.5 * b.len() as f64) as usize % b.len();
            b[at] = random(&mut rng, 1)[0];
            let _ = parses(*read, &b);
        }
    }
}

#[test]
fn a_file_of_another_kind_is_refused_from_its_first_bytes() {
    // A zip archive, a PNG and an empty file under mesh and scene names:
    // each refused, naming the format expected, before being read whole.
    let dir = std::env::temp_dir().join(format!("piola-first-bytes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let zip = b"PK\x03\x04\x14\x00\x00\x00\x08\x00 not a mesh".repeat(100);
    let cases: [(&str, &[u8], &str); 6] = [
        ("a.msh", &zip, "not a Gmsh file ($MeshFormat)"),
        ("a.vtu", b"\x89PNG\r\n\x1a\n", "not a VTK XML file"),
        ("a.vtk", b"", "not a legacy VTK file"),
        ("a.mesh", b"# comment\nVertices\n", "not a MEDIT file"),
        ("a.stl", &zip, "not an STL file"),
        ("a.obj", &zip[..40], "not an OBJ text file"),
    ];
    for (name, bytes, expected) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let message = match name.ends_with(".stl") || name.ends_with(".obj") {
            true => piola::io::mesh_file::read_surface_mesh(&path).map(|_| ()),
            false => piola::io::mesh_file::read_volume_mesh(&path).map(|_| ()),
        }
        .unwrap_err()
        .to_string();
        assert!(
            message.starts_with(&format!("{}: {expected}", path.display())),
            "{name}: {message}"
        );
    }
    let scene = dir.join("scene.json");
    std::fs::write(&scene, &zip).unwrap();
    let message = piola::scene::SceneFile::load(&scene)
        .unwrap_err()
        .to_string();
    assert!(message.contains("not a JSON scene"), "{message}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gmsh_physical_groups_become_named_sets() {
    // Gmsh 4.1 as Gmsh 4.15 writes it (scenes/meshes/cook_membrane.py):
    // groups through $Entities, named by $PhysicalNames.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes/meshes/cook-membrane-4.msh");
    let m = read_msh(&std::fs::read(path).unwrap(), "cook.msh").unwrap();
    assert_eq!(
        (m.dimension, m.element_count(), m.points.len()),
        (2, 32, 25)
    );
    let set = |name: &str| m.sets.iter().find(|s| s.name == name).unwrap();
    let names: Vec<&str> = m.sets.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["C", "clamp", "load", "membrane"]);
    let (clamp, load, c, membrane) = (set("clamp"), set("load"), set("C"), set("membrane"));
    assert_eq!(
        (clamp.dimension, clamp.nodes.len(), clamp.facets.len()),
        (1, 5, 8)
    );
    assert!(clamp.nodes.iter().all(|&n| m.points[n as usize][0] == 0.0));
    assert_eq!((load.nodes.len(), load.facets.len()), (5, 8));
    assert_eq!((c.dimension, c.nodes.len()), (0, 1));
    assert_eq!(m.points[c.nodes[0] as usize], [48.0, 52.0, 0.0]);
    assert_eq!((membrane.elements.len(), membrane.nodes.len()), (32, 25));
    // Gmsh 2.2: an element's first tag is its group; an unnamed group is
    // named by its number.
    let msh = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n1\n2 5 \"top face\"\n$EndPhysicalNames\n\
$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n\
$Elements\n3\n1 15 2 7 1 4\n2 2 2 5 1 2 3 4\n3 4 2 1 1 1 2 3 4\n$EndElements\n";
    let m = read_msh(msh.as_bytes(), "t.msh").unwrap();
    let names: Vec<(&str, usize)> = m
        .sets
        .iter()
        .map(|s| (s.name.as_str(), s.dimension))
        .collect();
    assert_eq!(names, [("7", 0), ("top face", 2), ("1", 3)]);
    assert_eq!(m.sets[1].facets, [1, 2, 3]);
    assert_eq!(m.sets[2].elements, [0]);
    // One name for two groups is ambiguous.
    let twice = msh.replace(
        "1\n2 5 \"top face\"",
        "2\n2 5 \"top face\"\n3 1 \"top face\"",
    );
    let error = read_msh(twice.as_bytes(), "t.msh").unwrap_err().to_string();
    assert!(error.contains("the name 'top face' is given to a group of dimension 2 (line 6) and one of dimension 3"), "{error}");
}

/// A set as (name, dimension, nodes, facets, elements).
type SetRow<'a> = (&'a str, usize, Vec<u32>, Vec<u32>, Vec<u32>);

/// The sets of `m` as rows.
fn sets_of(m: &VolumeMesh) -> Vec<SetRow<'_>> {
    m.sets
        .iter()
        .map(|s| {
            (
                s.name.as_str(),
                s.dimension,
                s.nodes.clone(),
                s.facets.clone(),
                s.elements.clone(),
            )
        })
        .collect()
}

#[test]
fn medit_references_become_named_sets_per_kind_of_entity() {
    // Reference 0 is none; the same number on two kinds is two sets.
    let text =
        "MeshVersionFormatted 2\nDimension 3\nVertices\n4\n0 0 0 1\n1 0 0 0\n0 1 0 1\n0 0 1 0\n\
Triangles\n2\n1 2 3 5\n1 2 4 0\nEdges\n1\n1 2 9\nTetrahedra\n1\n1 2 3 4 1\nEnd\n";
    let m = read_medit(text.as_bytes(), "t.mesh").unwrap();
    assert_eq!(
        sets_of(&m),
        [
            ("vertices 1", 0, vec![0, 2], vec![], vec![]),
            ("edges 9", 1, vec![0, 1], vec![], vec![]),
            ("triangles 5", 2, vec![0, 1, 2], vec![0, 1, 2], vec![]),
            ("tetrahedra 1", 3, vec![0, 1, 2, 3], vec![], vec![0]),
        ]
    );
    // In 2D the triangles are the elements and the edges the facets.
    let text = "MeshVersionFormatted 2\nDimension 2\nVertices\n3\n0 0 0\n1 0 0\n0 1 3\n\
Edges\n1\n1 2 4\nTriangles\n1\n1 2 3 6\nEnd\n";
    let m = read_medit(text.as_bytes(), "t.mesh").unwrap();
    assert_eq!(
        sets_of(&m),
        [
            ("vertices 3", 0, vec![2], vec![], vec![]),
            ("edges 4", 1, vec![0, 1], vec![0, 1], vec![]),
            ("triangles 6", 2, vec![0, 1, 2], vec![], vec![0]),
        ]
    );
    let bad = read_medit(text.replace("1 2 4", "1 2 x").as_bytes(), "t.mesh")
        .unwrap_err()
        .to_string();
    assert!(
        bad.contains("t.mesh:10: expected element reference (an integer), found 'x'"),
        "{bad}"
    );
}

#[test]
fn tetgen_and_triangle_markers_and_regions_become_named_sets() {
    let dir = std::env::temp_dir().join(format!("piola-tetgen-sets-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| std::fs::write(dir.join(name), text).unwrap();
    // TetGen: node markers, the region attribute, .face markers (0: none).
    write(
        "t.node",
        "4 3 0 1\n1 0 0 0 1\n2 1 0 0 1\n3 0 1 0 0\n4 0 0 1 2\n",
    );
    write("t.ele", "1 4 1\n1 1 2 3 4 5\n");
    write("t.face", "# faces\n2 1\n1 1 2 3 3\n2 1 2 4 0\n");
    let m = piola::io::mesh_file::read_volume_mesh(&dir.join("t.node")).unwrap();
    assert_eq!(
        sets_of(&m),
        [
            ("node marker 1", 0, vec![0, 1], vec![], vec![]),
            ("node marker 2", 0, vec![3], vec![], vec![]),
            ("boundary marker 3", 2, vec![0, 1, 2], vec![0, 1, 2], vec![]),
            ("region 5", 3, vec![0, 1, 2, 3], vec![], vec![0]),
        ]
    );
    // Triangle (2D): .edge markers are the boundary facets.
    write("r.node", "3 2 0 1\n1 0 0 1\n2 1 0 1\n3 0 1 0\n");
    write("r.ele", "1 3 1\n1 1 2 3 2\n");
    write("r.edge", "1 1\n1 1 2 7\n");
    let m = piola::io::mesh_file::read_volume_mesh(&dir.join("r.ele")).unwrap();
    assert_eq!(
        sets_of(&m),
        [
            ("node marker 1", 0, vec![0, 1], vec![], vec![]),
            ("boundary marker 7", 1, vec![0, 1], vec![0, 1], vec![]),
            ("region 2", 2, vec![0, 1, 2], vec![], vec![0]),
        ]
    );
    // A boundary facet naming a point that does not exist.
    write("r.edge", "1 1\n1 1 9 7\n");
    let bad = piola::io::mesh_file::read_volume_mesh(&dir.join("r.ele"))
        .unwrap_err()
        .to_string();
    assert!(
        bad.ends_with(
            "r.edge:2: point index 9 out of range (the file has 3 points, numbered from 1)"
        ),
        "{bad}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn vtu_integer_point_and_cell_data_become_named_sets() {
    // As meshio writes a Gmsh mesh: the boundary triangle and the
    // tetrahedron in one piece, group numbers reused across dimensions;
    // float arrays and 0 are no sets.
    let vtu = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1">
<UnstructuredGrid><Piece NumberOfPoints="4" NumberOfCells="2">
<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>
<Cells>
<DataArray type="Int64" Name="connectivity" format="ascii">0 1 2 0 1 2 3</DataArray>
<DataArray type="Int64" Name="offsets" format="ascii">3 7</DataArray>
<DataArray type="UInt8" Name="types" format="ascii">5 10</DataArray>
</Cells>
<PointData><DataArray type="Int32" Name="marker" format="ascii">4 0 4 0</DataArray>
<DataArray type="Float64" Name="temperature" format="ascii">1 2 3 4</DataArray></PointData>
<CellData><DataArray type="Int32" Name="gmsh:physical" format="ascii">1 1</DataArray></CellData>
</Piece></UnstructuredGrid></VTKFile>
"#;
    let m = read_vtu(vtu.as_bytes(), "t.vtu").unwrap();
    assert_eq!(
        sets_of(&m),
        [
            ("marker 4", 0, vec![0, 2], vec![], vec![]),
            (
                "gmsh:physical triangles 1",
                2,
                vec![0, 1, 2],
                vec![0, 1, 2],
                vec![]
            ),
            (
                "gmsh:physical tetrahedra 1",
                3,
                vec![0, 1, 2, 3],
                vec![],
                vec![0]
            ),
        ]
    );
    let short = vtu.replace(">4 0 4 0<", ">4 0 4<");
    let bad = read_vtu(short.as_bytes(), "t.vtu").unwrap_err().to_string();
    assert!(
        bad.contains("t.vtu:10: point data 'marker': expected 4 values, found 3"),
        "{bad}"
    );
}

/// A `format="binary"` array: base64 of a big-endian UInt32 size header
/// and the values' big-endian bytes.
fn big_endian_array(kind: &str, name: &str, values: &[u8]) -> String {
    use base64::Engine;
    let mut bytes = (values.len() as u32).to_be_bytes().to_vec();
    bytes.extend_from_slice(values);
    let text = base64::engine::general_purpose::STANDARD.encode(bytes);
    format!(r#"<DataArray type="{kind}" {name}format="binary">{text}</DataArray>"#)
}

#[test]
fn big_endian_binary_vtu_reads_as_its_values() {
    // The unit tetrahedron with UInt32 headers, no compression, every
    // array big-endian and of another type than our writer's.
    let points: Vec<u8> = [0.0f32, 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1.]
        .iter()
        .flat_map(|v| v.to_be_bytes())
        .collect();
    let connectivity: Vec<u8> = [0i32, 1, 2, 3]
        .iter()
        .flat_map(|v| v.to_be_bytes())
        .collect();
    let vtu = format!(
        r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="BigEndian">
<UnstructuredGrid><Piece NumberOfPoints="4" NumberOfCells="1">
<Points>{}</Points>
<Cells>{}{}{}</Cells>
</Piece></UnstructuredGrid></VTKFile>
"#,
        big_endian_array("Float32", r#"NumberOfComponents="3" "#, &points),
        big_endian_array("Int32", r#"Name="connectivity" "#, &connectivity),
        big_endian_array("UInt16", r#"Name="offsets" "#, &4u16.to_be_bytes()),
        big_endian_array("UInt8", r#"Name="types" "#, &[10]),
    );
    let m = read_vtu(vtu.as_bytes(), "be.vtu").unwrap();
    assert_eq!(m.dimension, 3);
    assert_eq!(m.simplices, [0, 1, 2, 3]);
    assert_eq!(m.points[3], [0.0, 0.0, 1.0]);
}

#[test]
fn a_corrupt_compressed_block_is_an_error_naming_its_array() {
    use base64::engine::general_purpose::STANDARD;
    use base64::Engine;
    let valid = bytes(|w| write_vtu_mesh(w, &volume_mesh::<3>(), VtuEncoding::Compressed));
    let text = String::from_utf8(valid).unwrap();
    // The points array: a UInt64 header of 4 words (one block), then zlib.
    let start = text.find(r#"format="binary">"#).unwrap() + 16;
    let start = start + text[start..].find(|c: char| !c.is_whitespace()).unwrap();
    let end = start + text[start..].find('<').unwrap();
    // The header (4 UInt64 words, one block) and the zlib data are
    // encoded separately, as VTK does.
    let (header, data) = text[start..end].trim().split_at(44);
    let header = STANDARD.decode(header).unwrap();
    assert_eq!(u64::from_le_bytes(header[..8].try_into().unwrap()), 1);
    let mut data = STANDARD.decode(data).unwrap();
    // One bit of the deflate stream: its Huffman codes or its Adler-32
    // checksum no longer agree.
    data[10] ^= 0x10;
    let corrupt = format!(
        "{}{}{}{}",
        &text[..start],
        STANDARD.encode(&header),
        STANDARD.encode(&data),
        &text[end..]
    );
    let e = read_vtu(corrupt.as_bytes(), "c.vtu")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.vtu:") && e.contains("points: compressed block 0"),
        "{e}"
    );
}

#[test]
fn a_legacy_cell_list_longer_than_its_cells_is_refused_in_both_encodings() {
    let mesh = volume_mesh::<3>();
    let cells = mesh.simplices.len() / 4;
    // Declare one list entry more than the cells use (and, in binary, give it).
    let declared = format!("CELLS {cells} {}", cells * 5);
    let longer = format!("CELLS {cells} {}", cells * 5 + 1);
    let mut binary = bytes(|w| write_vtk(w, &mesh, FileEncoding::Binary));
    let at = binary
        .windows(declared.len())
        .position(|w| w == declared.as_bytes())
        .unwrap();
    binary.splice(at..at + declared.len(), longer.bytes());
    let types = binary
        .windows(11)
        .position(|w| w == b"\nCELL_TYPES")
        .unwrap();
    binary.splice(types..types, 0i32.to_be_bytes());
    let ascii = String::from_utf8(bytes(|w| write_vtk(w, &mesh, FileEncoding::Ascii))).unwrap();
    let ascii = ascii
        .replace(&declared, &longer)
        .replace("\nCELL_TYPES", " 0\nCELL_TYPES");
    for (name, file) in [("binary", binary), ("ascii", ascii.into_bytes())] {
        let e = read_vtk(&file, "long.vtk").unwrap_err().to_string();
        // Lines count newline bytes, as editors do, binary data included.
        let line = 6 + mesh.points.len();
        assert!(
            (name == "binary" || e.contains(&format!("long.vtk:{line}:")))
                && e.contains(&format!(
                    "use {} list entries, not the declared {}",
                    cells * 5,
                    cells * 5 + 1
                )),
            "{name}: {e}"
        );
    }
}

#[test]
fn binary_msh_22_keeps_its_physical_groups_and_errors_name_the_byte() {
    // The unit tetrahedron and one boundary triangle, as Gmsh writes a
    // binary 2.2 file: text counts, then runs of (type, count, tags).
    let int = |out: &mut Vec<u8>, v: i32| out.extend(v.to_le_bytes());
    let mut msh = b"$MeshFormat\n2.2 1 8\n".to_vec();
    int(&mut msh, 1);
    msh.extend(b"\n$EndMeshFormat\n$PhysicalNames\n2\n2 5 \"base\"\n3 9 \"solid\"\n$EndPhysicalNames\n$Nodes\n4\n");
    for (tag, p) in [
        (1, [0.0f64, 0., 0.]),
        (2, [1., 0., 0.]),
        (3, [0., 1., 0.]),
        (4, [0., 0., 1.]),
    ] {
        int(&mut msh, tag);
        p.iter().for_each(|v| msh.extend(v.to_le_bytes()));
    }
    msh.extend(b"\n$EndNodes\n$Elements\n2\n");
    // (type, count, tags), then number, the tags, the nodes.
    for v in [2, 1, 2, 1, 5, 1, 1, 3, 2, 4, 1, 2, 2, 9, 1, 1, 2, 3, 4] {
        int(&mut msh, v);
    }
    msh.extend(b"\n$EndElements\n");
    let m = read_msh(&msh, "b.msh").unwrap();
    let ascii = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 5 \"base\"\n\
        3 9 \"solid\"\n$EndPhysicalNames\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n\
        $EndNodes\n$Elements\n2\n1 2 2 5 1 1 3 2\n2 4 2 9 1 1 2 3 4\n$EndElements\n";
    assert_eq!(m, read_msh(ascii.as_bytes(), "a.msh").unwrap());
    assert_eq!((m.dimension, m.simplices.clone()), (3, vec![0, 1, 2, 3]));
    assert_eq!(
        sets_of(&m),
        [
            ("base", 2, vec![0, 1, 2], vec![0, 1, 2], vec![]),
            ("solid", 3, vec![0, 1, 2, 3], vec![], vec![0]),
        ]
    );
    // A node tag that is no node: named with its byte offset.
    let last_node = msh.len() - b"\n$EndElements\n".len() - 4;
    let mut bad = msh.clone();
    bad[last_node..last_node + 4].copy_from_slice(&7i32.to_le_bytes());
    let e = read_msh(&bad, "b.msh").unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "b.msh: byte {last_node}: element node tag '7' is not a node of the $Nodes section"
        )
    );
    // Big-endian files are refused at the byte-order integer.
    let mut big = msh.clone();
    big[20..24].copy_from_slice(&1i32.to_be_bytes());
    let e = read_msh(&big, "b.msh").unwrap_err().to_string();
    assert!(
        e.contains("b.msh: byte 20: a big-endian binary .msh is not supported"),
        "{e}"
    );
}

#[test]
fn second_order_gmsh_elements_are_refused_with_the_setting_for_linear_ones() {
    // A 10-node tetrahedron, and a 6-node triangle of a 2D mesh.
    let nodes: String = (1..=10)
        .map(|t| format!("{t} {} {} {}\n", t % 2, t % 3, t % 5))
        .collect();
    for (element, line) in [
        ("11 2 0 1 1 2 3 4 5 6 7 8 9 10", 19),
        ("9 2 0 1 1 2 3 4 5 6", 19),
    ] {
        let msh = format!(
            "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n10\n{nodes}$EndNodes\n$Elements\n1\n1 {element}\n$EndElements\n"
        );
        let e = read_msh(msh.as_bytes(), "q.msh").unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("q.msh:{line}: second-order"))
                && e.ends_with("export first-order elements from Gmsh (Mesh.ElementOrder = 1, or gmsh -order 1)"),
            "{e}"
        );
    }
}
