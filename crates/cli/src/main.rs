//! `isoscope`: the command-line tool. Argument parsing and wiring only; the work is in the crates.
//!
//! Exit codes: 0 success, 2 bad input or usage (a broken mesh file, a bad argument), 1 any other
//! failure. Errors print one line; `-v` adds the cause chain.

mod analysed;
mod commands;
mod input;
mod progress;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Spectral shape analysis of triangle meshes from all-pairs geodesic distances.
#[derive(Parser, Debug)]
#[command(name = "isoscope", version, about, long_about = None)]
struct Cli {
    /// More detail: debug logging and the full cause chain of errors.
    #[arg(short, long, global = true)]
    verbose: bool,
    /// No progress bars and no log lines (results are still printed).
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Counts, topology, defects and quality of meshes.
    Info(commands::info::Args),
    /// Decimate meshes to a vertex count (shared topology when given several).
    Decimate(commands::decimate::Args),
    /// Convert a mesh between formats (by extension), with optional repair and normalisation.
    Convert(commands::convert::Args),
    /// Generate a procedural shape with known geodesics and symmetry.
    Shapes(commands::shapes::Args),
    /// Geodesic distance matrices (.npy) or distance fields (.ply).
    Distances(commands::distances::Args),
    /// Top-k eigenpairs of the geodesic distance matrix (.npz).
    Spectrum(commands::spectrum::Args),
    /// Intrinsic self-symmetry map of a mesh (.ply fields, partner list, ε).
    Symmetry(commands::symmetry::Args),
    /// Vertex map X → Y with no prior map (map.txt, C_XY, distortion, evaluation).
    Correspond(commands::correspond::Args),
    /// Geodesic error of a map X → Y against ground truth.
    Evaluate(commands::correspond::EvaluateArgs),
    /// Stable regions of two poses (S_XY, S̄_XY) and a local distortion field.
    Stable(commands::stable::Args),
    /// The whole chain on two poses of the built-in creature, with a summary.
    Demo(commands::demo::Args),
    /// Correspondence over a list of pairs with the standard protocol: CSV, JSON, plots, report.
    Benchmark(commands::benchmark::Args),
    /// The paper's Tables 1–3 on the TOSCA meshes, with its published values beside ours.
    Reproduce(commands::reproduce::Args),
    /// A mesh with a per-vertex field rendered offscreen to a PNG.
    Render(commands::render::Args),
    /// Start the desktop viewer (isoscope-viewer) with these arguments.
    View(commands::view::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let level = if cli.quiet {
        "error"
    } else if cli.verbose {
        "debug"
    } else {
        "warn"
    };
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("ISOSCOPE_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level)),
        )
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .without_time()
        .init();
    let ctx = commands::Context { quiet: cli.quiet };
    let result = match cli.command {
        Command::Info(a) => commands::info::run(a, &ctx),
        Command::Decimate(a) => commands::decimate::run(a, &ctx),
        Command::Convert(a) => commands::convert::run(a, &ctx),
        Command::Shapes(a) => commands::shapes::run(a, &ctx),
        Command::Distances(a) => commands::distances::run(a, &ctx),
        Command::Spectrum(a) => commands::spectrum::run(a, &ctx),
        Command::Symmetry(a) => commands::symmetry::run(a, &ctx),
        Command::Correspond(a) => commands::correspond::run(a, &ctx),
        Command::Evaluate(a) => commands::correspond::run_evaluate(a, &ctx),
        Command::Demo(a) => commands::demo::run(a, &ctx),
        Command::Stable(a) => commands::stable::run(a, &ctx),
        Command::Render(a) => commands::render::run(a, &ctx),
        Command::Benchmark(a) => commands::benchmark::run(a, &ctx),
        Command::Reproduce(a) => commands::reproduce::run(a, &ctx),
        Command::View(a) => commands::view::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if cli.verbose {
                eprintln!("error: {e}");
                for cause in e.chain().skip(1) {
                    eprintln!("  caused by: {cause}");
                }
            } else {
                eprintln!("error: {e}");
            }
            ExitCode::from(commands::exit_code(&e))
        }
    }
}
