//! Fetches three.js (the version pinned in viewer/package-lock.json) from
//! the npm registry with `npm ci` into OUT_DIR, so `src/view/assets.rs`
//! can bundle it into the binary: `piola view` needs no network at run time.

use std::path::Path;
use std::process::Command;

fn main() {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("viewer");
    println!("cargo:rerun-if-changed=viewer/package.json");
    println!("cargo:rerun-if-changed=viewer/package-lock.json");
    let out = Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("npm");
    let three = out.join("node_modules/three/package.json");
    let lock = manifest.join("package-lock.json");
    let locked = std::fs::read(&lock).expect("viewer/package-lock.json");
    // npm ci again only when the lock file changed since the last fetch.
    if three.exists() && std::fs::read(out.join("package-lock.json")).ok() == Some(locked.clone()) {
        return;
    }
    std::fs::create_dir_all(&out).expect("OUT_DIR/npm");
    std::fs::copy(manifest.join("package.json"), out.join("package.json")).expect("package.json");
    std::fs::write(out.join("package-lock.json"), &locked).expect("package-lock.json");
    let npm = if cfg!(windows) { "npm.cmd" } else { "npm" };
    let status = Command::new(npm)
        .args([
            "ci",
            "--omit=dev",
            "--ignore-scripts",
            "--no-audit",
            "--no-fund",
            "--loglevel=error",
        ])
        .current_dir(&out)
        .status();
    match status {
        Ok(s) if s.success() && three.exists() => {}
        Ok(s) => panic!(
            "`npm ci` in {} failed ({s}): `piola view` bundles three.js from the npm registry, \
             which must be reachable when piola-cli is built",
            out.display()
        ),
        Err(e) => panic!(
            "could not run npm ({e}): building piola-cli needs Node.js and npm to fetch three.js \
             for `piola view` (https://nodejs.org)"
        ),
    }
}
