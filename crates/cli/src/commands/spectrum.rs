//! `isoscope spectrum`: the top-k eigenpairs of a geodesic distance matrix (from a mesh, computed
//! with the CPU FIM and symmetrised, or from a cached square `D.npy`) to `.npz`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope_geodesic::{FimOptions, FimSolver, MappedMatrix, check_fits};
use isoscope_spectral::{DistanceOperator, Kernel, Spectrum, top_k};
use serde::Serialize;

use super::{Context, RepairArgs, UsageError};
use crate::input;

/// The matrix decomposed.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum KernelArg {
    /// D_g itself (the paper).
    Raw,
    /// D_g ∘ D_g.
    Squared,
    /// −½ J (D_g ∘ D_g) J: classical multidimensional scaling.
    Mds,
}

impl From<KernelArg> for Kernel {
    fn from(k: KernelArg) -> Kernel {
        match k {
            KernelArg::Raw => Kernel::Raw,
            KernelArg::Squared => Kernel::Squared,
            KernelArg::Mds => Kernel::Mds,
        }
    }
}

/// Arguments of `isoscope spectrum`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A mesh (or builtin:NAME[:RES[:POSE]]) or a square float32 distance matrix `.npy`.
    input: PathBuf,
    /// Number of eigenpairs (largest |eigenvalue| first).
    #[arg(short, default_value_t = 20)]
    k: usize,
    /// Which kernel of the distances.
    #[arg(long, value_enum, default_value_t = KernelArg::Raw)]
    kernel: KernelArg,
    /// Approximate from this many landmark rows (geodesic farthest-point samples, Nyström)
    /// instead of the full matrix: for meshes whose n² does not fit (mesh input only).
    #[arg(long)]
    landmarks: Option<usize>,
    /// Output `.npz`: `values` (k,) and `vectors` (n, k), float64.
    #[arg(short, long)]
    output: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    repair: RepairArgs,
}

#[derive(Serialize)]
struct Summary {
    input: String,
    output: String,
    kernel: &'static str,
    n: usize,
    k: usize,
    values: Vec<f64>,
    /// Landmark rows of a Nyström spectrum (None: the exact spectrum of the whole matrix).
    #[serde(skip_serializing_if = "Option::is_none")]
    landmarks: Option<usize>,
    distance_seconds: f64,
    eigen_seconds: f64,
}

/// Runs `isoscope spectrum`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    if args
        .output
        .extension()
        .is_none_or(|e| !e.eq_ignore_ascii_case("npz"))
    {
        return Err(UsageError("the spectrum is written as .npz".into()).into());
    }
    let start = Instant::now();
    if let Some(m) = args.landmarks {
        return run_landmarks(&args, m, ctx, start);
    }
    let is_npy = args
        .input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"));
    // A cached matrix is memory-mapped, not read: the eigensolver streams it from the page cache.
    let mapped;
    let computed;
    let (data, n) = if is_npy {
        mapped = MappedMatrix::open(&args.input)?;
        if mapped.rows() != mapped.cols() {
            return Err(UsageError(format!(
                "{}: a {}×{} matrix is not square (the spectrum needs all pairs)",
                args.input.display(),
                mapped.rows(),
                mapped.cols()
            ))
            .into());
        }
        (mapped.as_slice(), mapped.rows())
    } else {
        computed = crate::analysed::load(&args.input, &args.repair.options())?;
        let n = computed.vertex_count();
        // A matrix that will not fit: Nyström from landmark rows instead of a refusal.
        let need = isoscope_geodesic::matrix_bytes(n, n)
            + n as u64 * isoscope::budget::WORKING_BYTES_PER_VERTEX;
        if let Some((room, limit)) = isoscope_geodesic::memory_room()
            && need > room
        {
            let m = AUTO_LANDMARKS.min(n);
            if !ctx.quiet {
                eprintln!(
                    "note: the {n}×{n} distance matrix needs {} MiB but only {} MiB are free \
                     ({limit}): Nyström from {m} landmark rows instead (`--landmarks M` to \
                     choose how many)",
                    need.div_ceil(1 << 20),
                    room >> 20
                );
            }
            return run_landmarks(&args, m, ctx, start);
        }
        crate::analysed::ensure_distances(&computed, None, ctx.quiet || args.json)?;
        let n = computed.vertex_count();
        (computed.distances(&isoscope::Unattended)?.as_slice(), n)
    };
    let distance_seconds = start.elapsed().as_secs_f64();
    let kernel: Kernel = args.kernel.into();
    let op = DistanceOperator::new(data, n, kernel)
        .map_err(|e| UsageError(format!("{}: {e}", args.input.display())))?;
    if args.k == 0 || args.k > n {
        return Err(UsageError(format!("-k {}: between 1 and {n}", args.k)).into());
    }
    let t = Instant::now();
    let spectrum = top_k(&op, args.k, 1e-10).context("eigensolver")?;
    let eigen_seconds = t.elapsed().as_secs_f64();
    finish(
        &args,
        ctx,
        &spectrum,
        kernel,
        String::new(),
        distance_seconds,
        eigen_seconds,
    )
}

/// Writes the `.npz` and reports it (JSON or a table); `how` follows "n = …" in the table head.
fn finish(
    args: &Args,
    ctx: &Context,
    spectrum: &Spectrum,
    kernel: Kernel,
    how: String,
    distance_seconds: f64,
    eigen_seconds: f64,
) -> Result<()> {
    isoscope_spectral::npz::write_spectrum(&args.output, spectrum)?;
    let n = spectrum.n;
    let summary = Summary {
        input: args.input.display().to_string(),
        output: args.output.display().to_string(),
        kernel: kernel.name(),
        n,
        k: spectrum.k(),
        values: spectrum.values.clone(),
        landmarks: how
            .strip_prefix(", Nyström from ")
            .and_then(|r| r.split(' ').next())
            .and_then(|m| m.parse().ok()),
        distance_seconds,
        eigen_seconds,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("  k  eigenvalue ({} kernel, n = {n}{how})", kernel.name());
        for (j, v) in spectrum.values.iter().enumerate() {
            println!("{:>3}  {v:>16.6}", j + 1);
        }
        if !ctx.quiet {
            eprintln!(
                "wrote {} ({} eigenpairs; distances {distance_seconds:.2} s, eigensolver {eigen_seconds:.2} s)",
                summary.output,
                spectrum.k()
            );
        }
    }
    Ok(())
}

/// Landmarks of the Nyström spectrum taken when the n × n matrix does not fit.
const AUTO_LANDMARKS: usize = 1000;

/// `spectrum --landmarks M`: Nyström eigenpairs from M farthest-point landmark rows.
fn run_landmarks(args: &Args, m: usize, ctx: &Context, start: Instant) -> Result<()> {
    let kernel: Kernel = args.kernel.into();
    let mesh = input::load(&args.input, &args.repair.options())?;
    let n = mesh.mesh.vertex_count();
    if m == 0 || m > n || args.k == 0 || args.k > m {
        return Err(UsageError(format!(
            "--landmarks {m} -k {}: need 1 ≤ k ≤ landmarks ≤ {n}",
            args.k
        ))
        .into());
    }
    check_fits(m, n, 0)?;
    let solver = FimSolver::new(&mesh.mesh, &mesh.topology, FimOptions::default());
    // The farthest-point sampling's own distance fields are the landmark rows.
    let pb = crate::progress::rows_bar(m as u64, ctx.quiet || args.json);
    let (landmarks, rows) =
        isoscope_geodesic::geodesic_fps_rows(&solver, m, 0, &|k| pb.inc(k as u64));
    pb.finish_and_clear();
    let distance_seconds = start.elapsed().as_secs_f64();
    let t = Instant::now();
    let spectrum = isoscope_spectral::nystrom(&rows, &landmarks, n, kernel, args.k)
        .map_err(|e| UsageError(format!("{}: {e}", args.input.display())))?;
    let eigen_seconds = t.elapsed().as_secs_f64();
    finish(
        args,
        ctx,
        &spectrum,
        kernel,
        format!(", Nyström from {m} landmarks"),
        distance_seconds,
        eigen_seconds,
    )
}
