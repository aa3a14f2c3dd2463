//! JSON scene files (SI units): settings, named materials, deformable and
//! rigid bodies, joints and contact materials, parsed with serde (`deny_unknown_fields` everywhere), validated
//! with errors that name the file and the JSON path, and built into a
//! [`crate::world::Model`] and its initial [`crate::world::State`].
//!
//! The format is documented in `docs/scene-format.md`; its JSON Schema
//! (`schema/scene.schema.json`) is generated from these types by
//! [`schema_json`].

mod attachment;
mod body;
mod boundary;
mod build;
mod contact;
mod error;
mod joint;
mod locate;
mod material;
mod mesh;
mod outputs;
mod probe;
mod render;
mod rigid;
mod run;
mod set;
mod settings;
mod vector;
mod work;

pub use attachment::AttachmentSpec;
pub use body::{BodySpec, DampingSpec, RotationSpec, TransformSpec};
pub use boundary::{Axis, ConstraintSpec, LoadSpec, MotionSpec, RegionSpec};
pub use build::{BuiltScene, IntegratorChoice};
pub use contact::{ContactMaterialSpec, ContactRef, SolverSpec};
pub use error::SceneError;
pub use joint::{HingeSpec, JointKindSpec, JointSpec, NoOptions};
pub use material::{
    AnisotropicSpec, Isotropic, MaterialRef, MaterialSpec, ModelSpec, MuscleSpec, NeoHookeanSpec,
    PlaneModeSpec,
};
pub use mesh::{CylinderSpec, GridMeshSpec, InlineMesh, MeshSpec, SphereSpec, SurfaceSpec};
pub use outputs::OutputsSpec;
pub use probe::ProbeSpec;
pub use render::{CameraSpec, RenderOptions, RenderSpec};
pub use rigid::{
    AngularSpec, BallSpec, BoxShapeSpec, KindSpec, MeshShapeSpec, OrientationSpec, PlaneSpec,
    PolygonShapeSpec, RigidBodySpec, RoundSpec, ShapeSpec,
};
pub use run::{equal_steps, FrameSchedule, Run};
pub use set::SetSpec;
pub use settings::{
    ExplicitSpec, ImplicitSpec, IntegratorSpec, Settings, SoftContactSpec, StaticSpec,
};
pub use vector::VectorSpec;
pub use work::{bytes, free_disk, Limits, Work, MAX_FRAMES, MAX_STEPS};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use schemars::JsonSchema;
use serde::Deserialize;

/// A whole scene file.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Optional reference to the JSON Schema, for editors; ignored.
    #[serde(rename = "$schema", default)]
    pub schema: Option<String>,
    pub settings: Settings,
    /// Materials by name, referenced from `bodies[i].material`.
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialSpec>,
    /// Contact materials by name, referenced from rigid bodies'
    /// `contact_material` and deformable bodies' `contact`.
    #[serde(default)]
    pub contact_materials: BTreeMap<String, ContactMaterialSpec>,
    /// Deformable bodies (the scene needs at least one body, deformable or rigid).
    #[serde(default)]
    pub bodies: Vec<BodySpec>,
    #[serde(default)]
    pub rigid_bodies: Vec<RigidBodySpec>,
    /// Joints between named rigid bodies.
    #[serde(default)]
    pub joints: Vec<JointSpec>,
    /// Nodes of deformable bodies held to rigid bodies.
    #[serde(default)]
    pub attachments: Vec<AttachmentSpec>,
    #[serde(default)]
    pub render: Option<RenderSpec>,
    /// Which arrays the frames write (default: the stress tensor and its
    /// principal values besides J, von Mises, activation and body).
    #[serde(default)]
    pub outputs: Option<OutputsSpec>,
    /// Output fields read at points or over regions of deformable bodies,
    /// per frame into `probes.csv`.
    #[serde(default)]
    pub probes: Vec<ProbeSpec>,
}

/// A parsed scene and the file it came from (relative paths inside it
/// resolve against the file's directory).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneFile {
    pub path: PathBuf,
    pub scene: Scene,
    /// The JSON text, kept to give validation errors their line.
    pub text: String,
    /// What building and running it may ask of the machine (its own by
    /// default; [`Limits::none`] lifts them).
    pub limits: Limits,
}

impl SceneFile {
    /// Reads and parses a scene file as it streams: its first bytes must
    /// open a JSON object, so that another kind of file is refused at once,
    /// and a syntax error stops the reading where it is.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let fail =
            |e: std::io::Error| SceneError::new(path, "", format!("cannot read the scene: {e}"));
        let file = std::fs::File::open(path).map_err(fail)?;
        Self::read(std::io::BufReader::new(file), path)
    }

    /// Reads and parses scene text from `reader` as if read from `path`.
    pub fn read(mut reader: impl std::io::BufRead, path: &Path) -> Result<Self, SceneError> {
        let fail =
            |e: std::io::Error| SceneError::new(path, "", format!("cannot read the scene: {e}"));
        let head = reader.fill_buf().map_err(fail)?;
        let head = &head[..head.len().min(512)];
        if head.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
            let shown = String::from_utf8_lossy(&head[..head.len().min(24)]).into_owned();
            return Err(SceneError::new(
                path,
                "",
                format!("not a JSON scene (a scene is one JSON object, '{{ ... }}'): it begins with {shown:?}"),
            ));
        }
        let mut keeping = Keeping {
            inner: reader,
            kept: Vec::new(),
        };
        let mut de = serde_json::Deserializer::from_reader(&mut keeping);
        let scene = deserialize(&mut de, path)?;
        drop(de);
        // What follows the document may only be whitespace; it is not kept.
        let kept = &keeping.kept;
        let mut line = 1 + kept.iter().filter(|&&b| b == b'\n').count();
        let mut column = kept.len() - kept.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        for byte in keeping.inner.bytes() {
            match byte.map_err(fail)? {
                b'\n' => (line, column) = (line + 1, 0),
                b' ' | b'\t' | b'\r' => column += 1,
                _ => {
                    return Err(SceneError::new(
                        path,
                        "",
                        format!("trailing characters at line {line} column {}", column + 1),
                    ))
                }
            }
        }
        let text = String::from_utf8(keeping.kept).map_err(|e| {
            SceneError::new(
                path,
                "",
                format!("cannot read the scene: not UTF-8 text ({e})"),
            )
        })?;
        Self::validated(scene, text, path)
    }

    /// Parses scene text as if read from `path`. Syntax and type errors name
    /// the JSON path, line and column; `settings.dimension` is checked here
    /// because everything else is built for one dimension.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SceneError> {
        let mut de = serde_json::Deserializer::from_str(text);
        let scene = deserialize(&mut de, path)?;
        // Trailing characters after the document are an error too.
        de.end()
            .map_err(|e| SceneError::new(path, "", e.to_string()))?;
        Self::validated(scene, text.to_string(), path)
    }

    fn validated(scene: Scene, text: String, path: &Path) -> Result<Self, SceneError> {
        if !matches!(scene.settings.dimension, 2 | 3) {
            return Err(located_error(
                path,
                &text,
                "settings.dimension",
                format!("dimension {} must be 2 or 3", scene.settings.dimension),
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            scene,
            text,
            limits: Limits::of_machine(),
        })
    }

    pub fn dimension(&self) -> usize {
        self.scene.settings.dimension as usize
    }

    /// The directory that relative paths in the scene resolve against.
    pub fn directory(&self) -> PathBuf {
        match self.path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }
}

/// A reader that keeps a copy of the bytes read through it.
struct Keeping<R> {
    inner: R,
    kept: Vec<u8>,
}

impl<R: std::io::Read> std::io::Read for Keeping<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.kept.extend_from_slice(&buf[..n]);
        Ok(n)
    }
}

/// The scene of one JSON document; a syntax or type error names its JSON
/// path (and, for a file, its line and column).
fn deserialize<'de, R: serde_json::de::Read<'de>>(
    de: &mut serde_json::Deserializer<R>,
    path: &Path,
) -> Result<Scene, SceneError> {
    serde_path_to_error::deserialize(de).map_err(|e| {
        let json_path = e.path().to_string();
        let json_path = if json_path == "." {
            String::new()
        } else {
            json_path
        };
        let inner = e.inner();
        let message = if is_file(path) {
            inner.to_string()
        } else {
            let position = format!(" at line {} column {}", inner.line(), inner.column());
            inner.to_string().replace(&position, "")
        };
        SceneError::new(path, json_path, message)
    })
}

/// A validation error at `json_path`, with the line of that path in `text`
/// when `file` is a file.
fn located_error(file: &Path, text: &str, json_path: &str, message: String) -> SceneError {
    let message = match locate::line_of(text, json_path).filter(|_| is_file(file)) {
        Some(line) => format!("{message} (line {line})"),
        None => message,
    };
    SceneError::new(file, json_path, message)
}

/// Whether scene text came from a file. Text from elsewhere is named in
/// angle brackets (`<dict>`, `<model>` from Python, as Python names
/// `<string>`): its line numbers mean nothing to the user.
fn is_file(path: &Path) -> bool {
    !path.to_string_lossy().starts_with('<')
}

/// `value` as the type `U`, which is `T` itself: a 3D-only value built in
/// 3D handed to code generic over D once D is known to be 3.
fn same_type<T: 'static, U: 'static>(value: T) -> U {
    *(Box::new(value) as Box<dyn std::any::Any>)
        .downcast::<U>()
        .expect("called only when the two types are one")
}

/// The JSON Schema of scene files, pretty-printed with a final newline.
pub fn schema_json() -> String {
    let schema = schemars::schema_for!(Scene);
    let mut text = serde_json::to_string_pretty(&schema).expect("a JSON Schema serialises to JSON");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::SceneFile;
    use crate::io::text::stream::{gigabyte, NEAR_THE_START};

    #[test]
    fn a_syntax_error_near_the_start_of_a_gigabyte_scene_is_found_after_reading_its_start() {
        let (reader, _, taken) = gigabyte(b"{\n  \"settings\": {\"dimension\": 3,,\n", b' ');
        let e = SceneFile::read(reader, Path::new("big.json"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("key must be a string at line 2 column 31"),
            "{e}"
        );
        assert!(taken.get() <= NEAR_THE_START, "read {} bytes", taken.get());
    }

    #[test]
    fn a_streamed_scene_keeps_its_text_and_refuses_what_follows_it() {
        let text = include_str!("../../../../scenes/patch-test.json").trim_end();
        let read = |s: &str| SceneFile::read(s.as_bytes(), Path::new("s.json"));
        let file = read(&format!("{text} \n\t")).unwrap();
        assert_eq!(file, SceneFile::parse(text, Path::new("s.json")).unwrap());
        let (lines, last) = (text.lines().count(), text.lines().last().unwrap().len());
        for (tail, line, column) in [("x", lines, last + 1), ("\n  {}", lines + 1, 3)] {
            let e = read(&format!("{text}{tail}")).unwrap_err().to_string();
            let at = format!("trailing characters at line {line} column {column}");
            assert!(e.contains(&at), "{e}");
        }
    }
}
