//! `cargo xtask`: the wallsph command-line runner. One module per subcommand.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod bake;
mod export;
mod inspect;
mod lobovsky;
mod render;
mod run;
mod surface;
mod weights;
// validate / bench (validation helper)
mod bench;
mod validate;
mod validate_data;
mod validate_lobovsky;
mod validate_plot;
mod validate_report;
mod validate_scenes;
mod validate_still;
mod validate_still_report;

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
    /// Bake OBJ meshes into a narrow-band signed distance field (`-o FIELD.sdf`), or check one.
    Bake(bake::Args),
    /// Simulate a scene and record it to MCAP (default: the embedded dam break → out/run.mcap).
    Run(run::Args),
    /// Summarise a recording: channels, frames, time span, particles, first/last stats.
    Inspect(inspect::Args),
    /// Write recorded frames as PLY or VTK particle files (ParaView, Blender).
    Export(export::Args),
    /// Reconstruct the fluid surface per frame (splashsurf_lib) and write OBJ meshes.
    Surface(surface::Args),
    /// Draw a recorded frame (or every Nth) to PNG: depth-shaded particles and wall outlines.
    Render(render::Args),
    /// Print a wall weight table (Z_rho, Z_nu of Harada et al. 2007) as CSV.
    Weights(weights::Args),
    /// Accuracy against experiment and analytic answers: writes VALIDATION.md and docs/plots/.
    Validate(validate::Args),
    /// Lobovský et al. 2014 dam break: run a scene, print its wall pressure against experiment.
    Lobovsky(lobovsky::Args),
    /// Speed with its error, beside the salva3d peer: writes BENCHMARKS.md and docs/plots/.
    Bench(bench::Args),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Bake(args) => bake::run(args)?,
        Command::Run(args) => run::run(args)?,
        Command::Inspect(args) => inspect::run(args)?,
        Command::Render(args) => render::run(args)?,
        Command::Export(args) => export::run(args)?,
        Command::Surface(args) => surface::run(args)?,
        Command::Weights(args) => weights::run(args)?,
        Command::Validate(args) => validate::run(args)?,
        Command::Bench(args) => bench::run(args)?,
        Command::Lobovsky(args) => lobovsky::run(args)?,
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
