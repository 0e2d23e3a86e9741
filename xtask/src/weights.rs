//! `cargo xtask weights`: print a wall weight table (Harada et al. 2007 §4.4) as CSV
//! `distance,density,viscosity,pressure_gradient` on stdout, with its parameters and measured
//! interpolation error on stderr, so it can be plotted or checked.

use anyhow::{Context, Result};
use sph_kernels::{CubicSpline, Kernel, Poly6, Spiky, Viscosity, WendlandC2};
use std::io::Write;
use wall_weights::{WallWeightTable, WeightMethod};

/// Density kernel choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum KernelName {
    /// Poly6 (paper eq. 18).
    Poly6,
    /// Cubic B-spline (Monaghan 1992).
    Cubic,
    /// Wendland C2.
    Wendland,
}

/// How the virtual wall is summed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodName {
    /// The paper's lattice of virtual wall particles, averaged over lateral offsets.
    Lattice,
    /// The kernel integrated over the half-space behind the wall (calibrated offset).
    Continuous,
    /// The paper's lattice with a column of virtual particles right behind the particle.
    AlignedLattice,
}

/// Print a wall weight table as CSV: distance (m), density weight Σ W (1/m³), viscosity weight
/// Σ ∇²W_visc (1/m⁵), pressure-gradient weight G (Σ ∇W_spiky = −G n, 1/m⁴). The viscosity
/// weight always uses the viscosity kernel of eq. 20, the pressure-gradient weight the spiky
/// kernel of eq. 19.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Density kernel.
    #[arg(long, value_enum, default_value_t = KernelName::Poly6)]
    pub kernel: KernelName,
    /// Fluid particle spacing Δx, m.
    #[arg(long, default_value_t = 0.02, allow_negative_numbers = true)]
    pub spacing: f64,
    /// Kernel support radius r_e, m (2 to 4 spacings is usual).
    #[arg(long, default_value_t = 0.04, allow_negative_numbers = true)]
    pub support: f64,
    /// Wall construction.
    #[arg(long, value_enum, default_value_t = MethodName::Lattice)]
    pub method: MethodName,
    /// Number of table samples on [0, r_e] (at least 2).
    #[arg(long, default_value_t = 101)]
    pub samples: usize,
}

/// Runs `cargo xtask weights`: the CSV on stdout, a summary on stderr.
pub fn run(args: Args) -> Result<()> {
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let summary = write_csv(&args, &mut out)?;
    out.flush().context("writing the CSV to stdout")?;
    eprintln!("{summary}");
    Ok(())
}

/// Writes the table for `args` as CSV to `out`; returns a one-paragraph summary.
pub fn write_csv(args: &Args, out: &mut impl Write) -> Result<String> {
    let viscosity = Viscosity::try_new(args.support)
        .with_context(|| format!("invalid --support {}", args.support))?;
    match args.kernel {
        KernelName::Poly6 => write_table(args, &Poly6::try_new(args.support)?, &viscosity, out),
        KernelName::Cubic => {
            write_table(args, &CubicSpline::try_new(args.support)?, &viscosity, out)
        }
        KernelName::Wendland => {
            write_table(args, &WendlandC2::try_new(args.support)?, &viscosity, out)
        }
    }
}

fn write_table<K: Kernel>(
    args: &Args,
    density_kernel: &K,
    viscosity_kernel: &Viscosity,
    out: &mut impl Write,
) -> Result<String> {
    let method = match args.method {
        MethodName::Lattice => WeightMethod::Lattice,
        MethodName::Continuous => WeightMethod::Continuous,
        MethodName::AlignedLattice => WeightMethod::AlignedLattice,
    };
    let spiky = Spiky::try_new(args.support)
        .with_context(|| format!("invalid --support {}", args.support))?;
    let table = WallWeightTable::build_with_gradient(
        density_kernel,
        viscosity_kernel,
        &spiky,
        args.spacing,
        method,
        args.samples,
    )
    .with_context(|| {
        format!(
            "cannot build the table for --spacing {} --support {} --samples {}",
            args.spacing, args.support, args.samples
        )
    })?;
    writeln!(out, "distance,density,viscosity,pressure_gradient").context("writing the CSV")?;
    for sample in table.samples() {
        writeln!(
            out,
            "{},{},{},{}",
            sample.distance, sample.density, sample.viscosity, sample.pressure_gradient
        )
        .context("writing the CSV")?;
    }
    let accuracy = table.interpolation_accuracy();
    Ok(format!(
        "{:?} kernel, {method} method, spacing {} m, support {} m, {} samples: rest distance {} m, \
         interior density sum {:.6e} 1/m³ (mass = rest density / this), continuous wall offset \
         {:.3e} m; interpolation error {:.1e} (density), {:.1e} (viscosity) and {:.1e} (pressure \
         gradient) of the peak",
        args.kernel,
        args.spacing,
        args.support,
        args.samples,
        table.rest_distance(),
        table.interior_density_sum(),
        table.continuous_wall_offset(),
        accuracy.density_max_relative,
        accuracy.viscosity_max_relative,
        accuracy.pressure_gradient_max_relative,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(kernel: KernelName, method: MethodName, spacing: f64, support: f64) -> Args {
        Args {
            kernel,
            spacing,
            support,
            method,
            samples: 41,
        }
    }

    #[test]
    fn prints_one_row_per_sample_from_zero_to_the_support_radius() {
        for kernel in [KernelName::Poly6, KernelName::Cubic, KernelName::Wendland] {
            for method in [
                MethodName::Lattice,
                MethodName::Continuous,
                MethodName::AlignedLattice,
            ] {
                let mut csv = Vec::new();
                write_csv(&args(kernel, method, 0.02, 0.04), &mut csv).unwrap();
                let text = String::from_utf8(csv).unwrap();
                let mut lines = text.lines();
                assert_eq!(
                    lines.next(),
                    Some("distance,density,viscosity,pressure_gradient")
                );
                let rows: Vec<Vec<f64>> = lines
                    .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
                    .collect();
                assert_eq!(rows.len(), 41);
                assert_eq!(rows[0][0], 0.0);
                assert!((rows[40][0] - 0.04).abs() < 1e-9);
                assert!(rows.iter().all(|row| row.len() == 4));
                assert_eq!((rows[40][1], rows[40][2], rows[40][3]), (0.0, 0.0, 0.0));
                // Non-increasing density weight, as the kernel; the spiky gradient weight is
                // non-increasing too (wall-weights tests it), positive at the wall and never
                // negative (the lattice's reaches 0 at r_e − Δx/2, where the first layer leaves
                // the support).
                assert!(rows.windows(2).all(|w| w[1][1] <= w[0][1]));
                assert!(rows.windows(2).all(|w| w[1][3] <= w[0][3]));
                assert!(rows[0][3] > 0.0 && rows.iter().all(|row| row[3] >= 0.0));
            }
        }
    }

    #[test]
    fn negative_numbers_reach_the_validation() {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            args: Args,
        }
        let cli =
            Cli::try_parse_from(["weights", "--spacing", "-0.02", "--kernel", "cubic"]).unwrap();
        assert_eq!(cli.args.spacing, -0.02);
        assert_eq!(cli.args.kernel, KernelName::Cubic);
        assert!(Cli::try_parse_from(["weights", "--method", "nearest"]).is_err());
    }

    #[test]
    fn bad_values_name_the_option() {
        let mut sink = Vec::new();
        let e = write_csv(
            &args(KernelName::Poly6, MethodName::Lattice, -1.0, 0.04),
            &mut sink,
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("--spacing -1"), "{e:#}");
        let e = write_csv(
            &args(KernelName::Poly6, MethodName::Lattice, 0.02, 0.0),
            &mut sink,
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("--support 0"), "{e:#}");
        let e = write_csv(
            &args(KernelName::Cubic, MethodName::Lattice, 0.05, 0.04),
            &mut sink,
        )
        .unwrap_err();
        assert!(
            format!("{e:#}").contains("smaller than the particle spacing"),
            "{e:#}"
        );
        let mut few = args(KernelName::Wendland, MethodName::Continuous, 0.02, 0.04);
        few.samples = 1;
        let e = write_csv(&few, &mut sink).unwrap_err();
        assert!(format!("{e:#}").contains("--samples 1"), "{e:#}");
    }
}
