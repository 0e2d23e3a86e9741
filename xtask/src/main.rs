//! `cargo xtask`: the wallsph command-line runner. One module per subcommand.

use anyhow::Result;
use clap::{Parser, Subcommand};

/// wallsph: SPH fluids with distance-field walls.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the workspace crates and their versions.
    Versions,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Versions => {
            for (name, version) in [
                ("sph-kernels", sph_kernels::VERSION),
                ("sph-grid", sph_grid::VERSION),
                ("wall-sdf", wall_sdf::VERSION),
                ("wall-weights", wall_weights::VERSION),
                ("sph-solver", sph_solver::VERSION),
                ("sph-io", sph_io::VERSION),
            ] {
                println!("{name} {version}");
            }
        }
    }
    Ok(())
}
