//! `piola mesh` end to end: every file of the bad-input corpus is refused
//! with exit status 2 and one `error:` line naming the file; a sphere OBJ is
//! tetrahedralised and converted between formats.

use std::path::{Path, PathBuf};
use std::process::Command;

use piola::io::mesh_file::read_volume_mesh;
use piola::io::write_obj;
use piola::mesh_gen::{icosphere, mesh_quality};

fn piola(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_piola"))
        .args(args)
        .output()
        .expect("the piola binary runs")
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../piola/tests/bad_input/mesh")
}

#[test]
fn every_bad_mesh_is_refused_with_one_error_line() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 15, "corpus has {} files", files.len());
    for file in &files {
        let out = piola(&["mesh", file.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let name = file.display();
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{name}: {stderr}");
        assert!(lines[0].starts_with("error: "), "{name}: {stderr}");
        // The message names the file (a TetGen .node may name its .ele).
        let stem = file.file_stem().unwrap().to_str().unwrap();
        assert!(lines[0].contains(stem), "{name}: {stderr}");
    }
}

#[test]
fn sphere_obj_is_meshed_and_converted() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mesh_cli");
    std::fs::create_dir_all(&dir).unwrap();
    let obj = dir.join("sphere.obj");
    let mut bytes = Vec::new();
    write_obj(&mut bytes, &icosphere(1.0, 3).unwrap()).unwrap();
    std::fs::write(&obj, bytes).unwrap();
    let msh = dir.join("sphere.msh");
    let out = piola(&[
        "mesh",
        obj.to_str().unwrap(),
        "--out",
        msh.to_str().unwrap(),
        "--resolution",
        "0.25",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("dihedral angle: min")
            && stdout.contains("inverted or degenerate elements: 0")
    );
    let meshed = read_volume_mesh(&msh).unwrap();
    // The report's volume line is the written mesh's volume against the
    // surface's, to the three decimals it prints.
    let sphere = icosphere(1.0, 3).unwrap();
    let percent: f64 = stdout
        .split("the mesh's volume is ")
        .nth(1)
        .and_then(|rest| rest.split('%').next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no volume line in {stdout}"));
    let volume = mesh_quality(&meshed.to_simplex_mesh::<3>().unwrap()).total_measure;
    let enclosed = sphere.enclosed_measure();
    assert!((percent - 100.0 * (volume - enclosed) / enclosed).abs() < 1e-3);
    for ext in ["vtu", "vtk", "mesh", "node"] {
        let target = dir.join(format!("sphere.{ext}"));
        let out = piola(&[
            "mesh",
            msh.to_str().unwrap(),
            "--out",
            target.to_str().unwrap(),
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{ext}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        // Conversion writes shortest round-trip decimals: bit-identical.
        assert_eq!(read_volume_mesh(&target).unwrap(), meshed, "{ext}");
    }
    // Binary files hold the doubles themselves: bit-identical too.
    for ext in ["msh", "vtu", "vtk"] {
        let text = dir.join(format!("sphere-text.{ext}"));
        let binary = dir.join(format!("sphere-binary.{ext}"));
        for (target, flags) in [(&text, &[][..]), (&binary, &["--binary"][..])] {
            let mut args = vec![
                "mesh",
                msh.to_str().unwrap(),
                "--out",
                target.to_str().unwrap(),
            ];
            args.extend(flags);
            let out = piola(&args);
            assert_eq!(
                out.status.code(),
                Some(0),
                "{ext}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        assert_eq!(read_volume_mesh(&binary).unwrap(), meshed, "{ext}");
        assert_eq!(read_volume_mesh(&text).unwrap(), meshed, "{ext}");
    }
    let refused = piola(&[
        "mesh",
        msh.to_str().unwrap(),
        "--out",
        dir.join("sphere-binary.mesh").to_str().unwrap(),
        "--binary",
    ]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("written as text only"), "{stderr}");
}
