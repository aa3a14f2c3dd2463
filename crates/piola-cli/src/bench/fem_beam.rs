//! The standard beam of issue 2 (see `piola::scenarios::standard_beam`),
//! at another resolution with `--cells NX NY NZ`.

use std::time::Instant;

use piola::integrator::{
    stable_time_step, ExplicitIntegrator, ImplicitIntegrator, LinearSolver, NewtonSettings,
};
use piola::scenarios::{beam, beam_tip_nodes, mean_y_displacement, STANDARD_BEAM_CELLS};

use super::{checked_steps, peak_rss_bytes, BenchArgs, JsonLine};
use crate::materials::material_by_name;

/// Fraction of the CFL estimate used by `--dt auto` for explicit runs.
const EXPLICIT_CFL: f64 = 0.5;

pub fn run(args: &BenchArgs, threads: usize) -> Result<JsonLine, String> {
    let material = material_by_name(&args.material, args.youngs, 0.3).map_err(|e| e.to_string())?;
    let cells = match args.cells.as_deref() {
        None => STANDARD_BEAM_CELLS,
        Some(&[nx, ny, nz]) if nx > 0 && ny > 0 && nz > 0 => [nx, ny, nz],
        Some(c) => {
            return Err(format!(
                "--cells {c:?}: expected three positive cell counts NX NY NZ"
            ))
        }
    };
    let model = beam(material, cells).map_err(|e| e.to_string())?;
    let body = &model.deformables[0];
    let (tets, nodes) = (body.element_count(), body.node_count());
    let free_dofs = model.free_dofs();
    let implicit = match args.integrator.as_str() {
        "explicit" => false,
        "implicit" => true,
        other => {
            return Err(format!(
                "--integrator {other}: expected explicit or implicit"
            ))
        }
    };
    let dt = match args.dt.as_deref() {
        None if implicit => 1.0 / 60.0,
        None => 1e-5,
        Some("auto") if implicit => 1.0 / 60.0,
        Some("auto") => stable_time_step(&model, EXPLICIT_CFL),
        Some(s) => s
            .parse::<f64>()
            .map_err(|_| format!("--dt {s}: expected a number of seconds or auto"))?,
    };
    if !(dt.is_finite() && dt > 0.0) {
        return Err(format!("--dt {dt}: must be positive"));
    }
    // Symplectic Euler beyond the CFL limit grows without bound: its numbers mean nothing.
    let stable = stable_time_step(&model, 1.0);
    if !implicit && dt > stable {
        return Err(format!(
            "--dt {dt} exceeds the explicit stable step {stable:.3e} s of this beam: use --dt auto or --integrator implicit"
        ));
    }
    let steps = match (args.duration, args.steps) {
        (Some(t), _) => checked_steps(t, dt)?,
        (None, Some(n)) => n,
        (None, None) if implicit => 6,
        (None, None) => 1000,
    };
    let linear_solver = match args.linear_solver.as_str() {
        "auto" => LinearSolver::Auto,
        "direct" => LinearSolver::Direct,
        "iterative" => LinearSolver::Iterative,
        other => {
            return Err(format!(
                "--linear-solver {other}: expected auto, direct or iterative"
            ))
        }
    };
    let mut state = model.initial_state();
    let mut newton_iterations = 0usize;
    let mut newton_max = 0usize;
    let mut factorisations = 0usize;
    let mut cg_iterations = 0usize;
    let mut step_seconds = Vec::with_capacity(steps);
    let start = Instant::now();
    if implicit {
        let settings = NewtonSettings {
            linear_solver,
            ..NewtonSettings::default()
        };
        let mut integrator =
            ImplicitIntegrator::new(&model, settings).map_err(|e| e.to_string())?;
        for _ in 0..steps {
            let step_start = Instant::now();
            let reports = integrator
                .step(&model, &mut state, dt)
                .map_err(|e| e.to_string())?;
            newton_iterations += reports[0].iterations;
            newton_max = newton_max.max(reports[0].iterations);
            factorisations += reports[0].factorisations;
            cg_iterations += reports[0].cg_iterations;
            step_seconds.push(step_start.elapsed().as_secs_f64());
        }
    } else {
        let mut integrator = ExplicitIntegrator::new(&model);
        for _ in 0..steps {
            integrator
                .step(&model, &mut state, dt)
                .map_err(|e| e.to_string())?;
        }
        model.check_finite(&state).map_err(|e| e.to_string())?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let tip = mean_y_displacement(
        &model,
        &state.deformables[0].positions,
        &beam_tip_nodes(&model),
    );
    let mut line = JsonLine::default()
        .text("bench", "fem-beam")
        .text("material", &args.material)
        .text("integrator", &args.integrator)
        .number("youngs", args.youngs)
        .text("cells", &format!("{}x{}x{}", cells[0], cells[1], cells[2]))
        .integer("tets", tets as i64)
        .integer("nodes", nodes as i64)
        .integer("free_dofs", free_dofs as i64)
        .integer("steps", steps as i64)
        .integer("threads", threads as i64)
        .number("dt", dt)
        .number("seconds", seconds)
        .number("tet_evals_per_s", (tets * steps) as f64 / seconds)
        .number("sim_time", state.time)
        .number("tip_mean_y", tip);
    if implicit {
        line = line
            .integer("newton_iterations", newton_iterations as i64)
            .integer("newton_iterations_max", newton_max as i64)
            .integer("factorisations", factorisations as i64)
            .integer("cg_iterations", cg_iterations as i64)
            .number(
                "cg_iterations_per_newton",
                cg_iterations as f64 / newton_iterations.max(1) as f64,
            )
            .number(
                "seconds_per_step_max",
                step_seconds.iter().copied().fold(0.0, f64::max),
            )
            .text(
                "linear_solver",
                if linear_solver.iterative(free_dofs) {
                    "iterative"
                } else {
                    "direct"
                },
            );
    }
    Ok(line.integer("peak_rss_bytes", peak_rss_bytes().map_or(-1, |b| b as i64)))
}
