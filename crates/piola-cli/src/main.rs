//! The `piola` command-line tool.

use clap::{Parser, Subcommand};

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
    /// Print the engine version.
    Info,
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::Info => println!("piola {}", env!("CARGO_PKG_VERSION")),
    }
}
