//! The `piola` command-line tool.

mod bench;
mod demo;
mod info;
mod materials;
mod mesh;
mod progress;
mod render_command;
mod run;
mod view;

use clap::{Parser, Subcommand};
use std::io::Write;

#[derive(Parser)]
#[command(
    name = "piola",
    version,
    about = "Deformable solids and rigid bodies in one world"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the built-in demo scene and write its outputs.
    Demo {
        /// Output directory.
        #[arg(long, default_value = "out/demo")]
        out: std::path::PathBuf,
        /// Replace another run's outputs in the output directory (an
        /// earlier demo's are always replaced).
        #[arg(long)]
        overwrite: bool,
    },
    /// Run a benchmark and print its numbers.
    Bench(bench::BenchArgs),
    /// Simulate a scene file and write its outputs.
    Run(run::RunArgs),
    /// Describe a scene file: bodies, nodes, elements, mass, stable explicit step.
    Info {
        /// The scene file (JSON).
        scene: std::path::PathBuf,
    },
    /// Draw preview.png and preview.gif of the run in DIR.
    Render {
        /// Output directory of `piola run`.
        dir: std::path::PathBuf,
    },
    /// Watch a run in the browser: an output directory, or a scene file
    /// simulated live (a page served on 127.0.0.1 only).
    View(view::ViewArgs),
    /// Print the JSON Schema of scene files.
    Schema,
    /// Convert a volume mesh, or tetrahedralise a closed surface, and
    /// print its quality report.
    Mesh(mesh::MeshArgs),
}

fn main() {
    let cli = Cli::parse();
    let mut interrupted = false;
    let result = match cli.command {
        Command::Bench(args) => bench::run(&args),
        Command::Demo { out, overwrite } => demo::run(&out, overwrite).map(|outcome| {
            interrupted = outcome.interrupted;
            outcome.text
        }),
        Command::Run(args) => run::run(&args).map(|outcome| {
            interrupted = outcome.interrupted;
            outcome.text
        }),
        Command::Info { scene } => info::run(&scene),
        Command::Render { dir } => render_command::run(&dir),
        Command::View(args) => view::run(&args),
        Command::Schema => Ok(piola::scene::schema_json().trim_end().to_string()),
        Command::Mesh(args) => mesh::run(&args),
    };
    match result {
        Ok(text) => {
            // A reader that closed the pipe (`piola schema | head`) ends the
            // output quietly, as other Unix tools do.
            let mut stdout = std::io::stdout().lock();
            if let Err(e) = writeln!(stdout, "{text}").and_then(|()| stdout.flush()) {
                if e.kind() != std::io::ErrorKind::BrokenPipe {
                    eprintln!("error: writing the output: {e}");
                    std::process::exit(2);
                }
            }
            // 128 + SIGINT, the shell's code for a run stopped by Ctrl-C.
            if interrupted {
                std::process::exit(130);
            }
        }
        Err(message) => {
            eprintln!("error: {message}");
            std::process::exit(2);
        }
    }
}
