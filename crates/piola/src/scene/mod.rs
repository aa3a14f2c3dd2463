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
mod render;
mod rigid;
mod run;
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
pub use render::{CameraSpec, RenderOptions, RenderSpec};
pub use rigid::{
    AngularSpec, BallSpec, BoxShapeSpec, KindSpec, MeshShapeSpec, OrientationSpec, PlaneSpec,
    PolygonShapeSpec, RigidBodySpec, RoundSpec, ShapeSpec,
};
pub use run::{equal_steps, FrameSchedule, Run};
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
    /// Reads and parses a scene file.
    /// Its first bytes must open a JSON object, so that another kind of
    /// file is refused before it is read whole.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        use std::io::Read;
        let fail =
            |e: std::io::Error| SceneError::new(path, "", format!("cannot read the scene: {e}"));
        let mut file = std::fs::File::open(path).map_err(fail)?;
        let mut head = Vec::new();
        (&mut file).take(512).read_to_end(&mut head).map_err(fail)?;
        let first = head.iter().find(|b| !b.is_ascii_whitespace());
        if first != Some(&b'{') {
            let shown = String::from_utf8_lossy(&head[..head.len().min(24)]).into_owned();
            return Err(SceneError::new(
                path,
                "",
                format!("not a JSON scene (a scene is one JSON object, '{{ ... }}'): it begins with {shown:?}"),
            ));
        }
        let mut bytes = head;
        file.read_to_end(&mut bytes).map_err(fail)?;
        let text = String::from_utf8(bytes).map_err(|e| {
            SceneError::new(
                path,
                "",
                format!("cannot read the scene: not UTF-8 text ({e})"),
            )
        })?;
        Self::parse(&text, path)
    }

    /// Parses scene text as if read from `path`. Syntax and type errors name
    /// the JSON path, line and column; `settings.dimension` is checked here
    /// because everything else is built for one dimension.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SceneError> {
        let mut de = serde_json::Deserializer::from_str(text);
        let scene: Scene = serde_path_to_error::deserialize(&mut de).map_err(|e| {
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
        })?;
        // Trailing characters after the document are an error too.
        de.end()
            .map_err(|e| SceneError::new(path, "", e.to_string()))?;
        if !matches!(scene.settings.dimension, 2 | 3) {
            return Err(located_error(
                path,
                text,
                "settings.dimension",
                format!("dimension {} must be 2 or 3", scene.settings.dimension),
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            scene,
            text: text.to_string(),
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
