//! `piola info SCENE`: what a scene contains, the explicit step it allows
//! and the work of its run (steps, frames, memory, output), after the same
//! validation as `piola run`; the limits that `run` would hold the work to
//! are reported, not enforced (except the memory of generating meshes).

use std::path::Path;

use piola::integrator::{stable_time_step, LinearSolver};
use piola::material::MaterialModel;
use piola::rigid::BodyKind;
use piola::scene::{BuiltScene, IntegratorChoice, Limits, SceneFile};
use piola::{Dim, Spatial};

/// CFL fraction quoted for implicit scenes, which have none of their own.
const DEFAULT_CFL: f64 = 0.5;

pub fn run(scene: &Path) -> Result<String, String> {
    let mut file = SceneFile::load(scene).map_err(|e| e.to_string())?;
    file.limits.steps = None;
    file.limits.frames = None;
    match file.dimension() {
        2 => describe(&file, &file.build::<2>().map_err(|e| e.to_string())?),
        3 => describe(&file, &file.build::<3>().map_err(|e| e.to_string())?),
        d => Err(format!("{}: dimension {d} must be 2 or 3", scene.display())),
    }
}

fn describe<const D: usize>(file: &SceneFile, built: &BuiltScene<D>) -> Result<String, String>
where
    Dim<D>: Spatial<D>,
{
    let model = &built.model;
    let mut lines = vec![format!("scene: {} ({D}D)", file.path.display())];
    let unit = if D == 2 { "kg/m" } else { "kg" };
    let (mut nodes, mut elements, mut mass) = (0, 0, 0.0);
    for body in &model.deformables {
        let m: f64 = body.mass.iter().sum();
        lines.push(format!(
            "  body '{}': {} nodes, {} elements, mass {m:.6e} {unit}, {}",
            body.name,
            body.node_count(),
            body.element_count(),
            model_name(&body.material)
        ));
        for set in &body.mesh.sets {
            let what = if !set.facets.is_empty() {
                format!(", {} facets", set.facets.len() / D)
            } else if !set.elements.is_empty() {
                format!(", {} elements", set.elements.len())
            } else {
                String::new()
            };
            let plural = if set.nodes.len() == 1 { "" } else { "s" };
            lines.push(format!(
                "    set '{}' (dimension {}): {} node{plural}{what}",
                set.name,
                set.dimension,
                set.nodes.len()
            ));
        }
        nodes += body.node_count();
        elements += body.element_count();
        mass += m;
    }
    lines.insert(
        1,
        format!(
            "bodies: {}, nodes: {nodes}, elements: {elements}, total mass: {mass:.6e} {unit}",
            model.deformables.len()
        ),
    );
    if !model.rigid_bodies.is_empty() {
        lines.push(format!(
            "rigid bodies: {}, joints: {}",
            model.rigid_bodies.len(),
            model.joints.len()
        ));
        for body in &model.rigid_bodies {
            let kind = match body.model.kind {
                BodyKind::Dynamic => format!("dynamic, mass {:.6e} {unit}", body.model.mass),
                BodyKind::Static => "static".to_string(),
                BodyKind::Kinematic { .. } => "kinematic".to_string(),
            };
            lines.push(format!("  rigid body '{}': {kind}", body.name));
        }
    }
    let contact = model
        .deformable_contact
        .iter()
        .filter(|c| c.is_some())
        .count();
    if contact > 0 {
        lines.push(format!(
            "deformable bodies in contact: {contact} (surface intersections at the start: {})",
            model.surface_intersections(&built.state)
        ));
    }
    if let Some(c) = &model.soft_contact {
        let stiffness = c
            .stiffness
            .map_or("adaptive".to_string(), |k| format!("{k}"));
        lines.push(format!(
            "barrier contact between deformable surfaces: dhat {:.3e} m, stiffness {stiffness}",
            c.dhat
        ));
        let mesh = model.collision_mesh();
        lines.push(format!(
            "barrier surface: {} vertices, {} edges, {} faces",
            mesh.vertices.len(),
            mesh.edges.len(),
            mesh.face_count()
        ));
    }
    let (integrator, cfl) = match built.integrator {
        IntegratorChoice::Explicit { cfl, max_dt } if max_dt.is_finite() => {
            (format!("explicit (cfl {cfl}, dt at most {max_dt} s)"), cfl)
        }
        IntegratorChoice::Explicit { cfl, .. } => (format!("explicit (cfl {cfl})"), cfl),
        IntegratorChoice::Implicit { dt, newton } => (
            format!(
                "implicit (dt {dt} s, Newton tolerance {}, at most {} iterations)",
                newton.tolerance, newton.max_iterations
            ),
            DEFAULT_CFL,
        ),
        IntegratorChoice::Static { dt, ramp, newton } => (
            format!(
                "static (loads ramped over {ramp} s in increments of at most {dt} s, Newton tolerance {}, at most {} iterations)",
                newton.tolerance, newton.max_iterations
            ),
            DEFAULT_CFL,
        ),
    };
    lines.push(format!("integrator: {integrator}"));
    if let IntegratorChoice::Implicit { newton, .. } | IntegratorChoice::Static { newton, .. } =
        &built.integrator
    {
        let dofs = model.free_dofs();
        let method = if newton.linear_solver.iterative(dofs) {
            "iterative: CG with smoothed-aggregation multigrid"
        } else {
            "direct: sparse Cholesky"
        };
        let chosen = match newton.linear_solver {
            LinearSolver::Auto => "auto",
            LinearSolver::Direct => "direct",
            LinearSolver::Iterative => "iterative",
        };
        lines.push(format!(
            "linear solver: {method} ({chosen}, {dofs} free DOFs of the deformable bodies)"
        ));
    }
    lines.push(format!(
        "stable explicit dt: {:.6e} s (cfl {cfl})",
        stable_time_step(model, cfl)
    ));
    lines.push(format!(
        "frames: {:.0} over {} s at {} frames/s",
        built.work.frames, built.schedule.duration, built.schedule.frame_rate
    ));
    lines.push(built.work.describe());
    for (setting, message) in built.work.excesses(&Limits::of_machine()) {
        lines.push(format!("over the limits ({setting}): {message}"));
    }
    Ok(lines.join("\n"))
}

pub(crate) fn model_name(model: &MaterialModel) -> &'static str {
    match model {
        MaterialModel::LinearIsotropic(_) => "linear",
        MaterialModel::LinearAnisotropic(_) => "linear_anisotropic",
        MaterialModel::StVenantKirchhoff(_) => "st_venant_kirchhoff",
        MaterialModel::Corotated(_) => "corotated",
        MaterialModel::NeoHookean(_) => "neo_hookean",
        MaterialModel::StableNeoHookean(_) => "stable_neo_hookean",
        MaterialModel::Muscle(_) => "muscle",
    }
}
