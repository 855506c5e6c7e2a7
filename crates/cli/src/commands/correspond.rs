//! `isoscope correspond X Y`: a vertex map X → Y with no prior map, from the two distance
//! matrices and spectra; `isoscope evaluate X Y --map`: its geodesic error against ground truth.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use isoscope_analysis::{MapError, map_error_at};
use isoscope_mesh::io::PlyOptions;
use isoscope_mesh::{SaveOptions, VertexField};
use serde::Serialize;

use super::{Context, RepairArgs, SearchArgs, UsageError, write_id_list};
use crate::analysed::{analyse_pair, ensure_distances, load};
use isoscope_mesh::io::read_ids;

/// Ground truth options shared by `correspond` and `evaluate`.
#[derive(clap::Args, Debug)]
pub struct TruthArgs {
    /// Ground truth: `identity` (same vertex numbering) or `A.vts,B.vts` (1-based lists of
    /// corresponding vertices, line k of one ↔ line k of the other, as in BCICP).
    #[arg(long)]
    gt: Option<String>,
    /// The symmetric ground truth, to forgive (and count) a left/right flip: a `B.sym.vts` list
    /// (with `--gt A.vts,B.vts`) or a partner list of Y's vertices, 0-based (with `identity`).
    #[arg(long, requires = "gt")]
    flip: Option<PathBuf>,
}

/// Arguments of `isoscope correspond`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The source shape X (mesh or builtin:…).
    x: PathBuf,
    /// The target shape Y.
    y: PathBuf,
    /// Output map: line p holds the 0-based vertex of Y matched to vertex p of X.
    #[arg(short, long)]
    output: PathBuf,
    /// Cached distance matrix of X (`isoscope distances --symmetrize`).
    #[arg(long)]
    distances_x: Option<PathBuf>,
    /// Cached distance matrix of Y.
    #[arg(long)]
    distances_y: Option<PathBuf>,
    /// Also write X with fields `stability` (|Φ̄_X(p) − Φ̄_Y(π(p))|) and `image` (π(p)) as PLY.
    #[arg(long)]
    fields: Option<PathBuf>,
    /// Eigenpairs per shape (the refinement grows the basis up to this).
    #[arg(short, default_value_t = 20)]
    k: usize,
    #[command(flatten)]
    search: SearchArgs,
    /// Anchors of the final refinement by geodesic distances (0: none; default 64).
    #[arg(long)]
    anchors: Option<usize>,
    /// Rounds filling the parts of Y that no vertex maps near, where X's vertices fit there
    /// better (kept if it covers at least 1 % more of Y within 1.1× the map's score; 0: none;
    /// default 2).
    #[arg(long)]
    fill_rounds: Option<usize>,
    #[command(flatten)]
    truth: TruthArgs,
    /// Print a JSON report.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    repair: RepairArgs,
}

/// Arguments of `isoscope evaluate`.
#[derive(clap::Args, Debug)]
pub struct EvaluateArgs {
    /// The source shape X.
    x: PathBuf,
    /// The target shape Y.
    y: PathBuf,
    /// The map to evaluate (one 0-based Y vertex per vertex of X).
    #[arg(long)]
    map: PathBuf,
    /// Cached distance matrix of Y.
    #[arg(long)]
    distances_y: Option<PathBuf>,
    #[command(flatten)]
    truth: TruthArgs,
    /// Print a JSON report.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    repair: RepairArgs,
}

#[derive(Serialize)]
struct Evaluation {
    mean_error: f64,
    within_quarter: f64,
    flipped: bool,
    points: usize,
    curve: Vec<(f64, f64)>,
}

impl From<&MapError> for Evaluation {
    fn from(e: &MapError) -> Self {
        Evaluation {
            mean_error: e.mean,
            within_quarter: e.within_quarter,
            flipped: e.flipped,
            points: e.per_point.len(),
            curve: e.curve.clone(),
        }
    }
}

#[derive(Serialize)]
struct Report {
    x: String,
    y: String,
    vertices_x: usize,
    vertices_y: usize,
    c_xy: f64,
    distortion: f64,
    evaluation: Option<Evaluation>,
    /// Patches of X carried over by Y's symmetry (mirrored parts of the map repaired).
    mirrored_patches: usize,
    /// Wall seconds of each stage, in order: both shapes' loading, distances and spectra, then
    /// the correspondence's steps.
    stages: Vec<(String, f64)>,
    seconds: f64,
}

/// Evaluates `map` (X → Y) against the ground truth options.
fn evaluate_map(
    truth: &TruthArgs,
    map: &[u32],
    nx: usize,
    y: &isoscope::Shape,
    dy: &[f32],
) -> Result<Option<MapError>> {
    let Some(gt) = &truth.gt else {
        return Ok(None);
    };
    let ny = y.vertex_count();
    let (points, targets, flipped) = if gt == "identity" {
        if nx != ny {
            return Err(
                UsageError(format!("--gt identity: X has {nx} vertices and Y {ny}")).into(),
            );
        }
        let points: Vec<u32> = (0..nx as u32).collect();
        let flipped = truth
            .flip
            .as_deref()
            .map(|p| read_ids(p, ny, Some(ny), false))
            .transpose()?;
        (points.clone(), points, flipped)
    } else {
        let (a, b) = gt
            .split_once(',')
            .ok_or_else(|| UsageError(format!("--gt {gt}: `identity` or `A.vts,B.vts`")))?;
        let points = read_ids(Path::new(a), nx, None, true)?;
        let targets = read_ids(Path::new(b), ny, Some(points.len()), true)?;
        let flipped = truth
            .flip
            .as_deref()
            .map(|p| read_ids(p, ny, Some(points.len()), true))
            .transpose()?;
        (points, targets, flipped)
    };
    Ok(Some(map_error_at(
        dy,
        ny,
        y.area(),
        map,
        &points,
        &targets,
        flipped.as_deref(),
    )?))
}

fn print_evaluation(e: &MapError) {
    println!(
        "vs truth      mean error {:.4} (÷ √area Y), {:.1} % within 0.25, {} points{}",
        e.mean,
        100.0 * e.within_quarter,
        e.per_point.len(),
        if e.flipped {
            ", symmetric flip forgiven"
        } else {
            ""
        }
    );
}

/// Runs `isoscope correspond`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    let start = Instant::now();
    let quiet = ctx.quiet || args.json;
    let mut options = args.search.correspondence()?;
    if let Some(a) = args.anchors {
        options.distances.anchors = a;
    }
    if let Some(r) = args.fill_rounds {
        options.coverage.rounds = r;
    }
    if args.search.print_config {
        println!("{}", serde_json::to_string_pretty(&options)?);
        return Ok(());
    }
    if options.k0 == 0 || options.k0 > args.k {
        return Err(UsageError(format!("k0 = {}: between 1 and -k {}", options.k0, args.k)).into());
    }
    let repair = args.repair.options();
    let (x, y) = analyse_pair(
        "the correspondence",
        (&args.x, args.distances_x.as_deref()),
        (&args.y, args.distances_y.as_deref()),
        args.k,
        &repair,
        quiet,
    )?;
    let c = isoscope::correspond(&x.shape, &y.shape, args.k, options, &isoscope::Unattended)?;
    let nx = x.shape.vertex_count();
    let dy = y.shape.distances(&isoscope::Unattended)?.as_slice();
    let evaluation = evaluate_map(&args.truth, &c.map, nx, &y.shape, dy)?;
    write_id_list(&args.output, &c.map)?;
    if let Some(path) = &args.fields {
        let opts = SaveOptions {
            fields: vec![
                VertexField {
                    name: "stability".into(),
                    values: c.stability.iter().map(|&s| s as f32).collect(),
                },
                VertexField {
                    name: "image".into(),
                    values: c.map.iter().map(|&q| q as f32).collect(),
                },
            ],
            ply: PlyOptions {
                ascii: false,
                double: false,
            },
            ..Default::default()
        };
        isoscope_mesh::save(path, &x.shape.mesh, &opts)?;
    }
    let report = Report {
        x: x.shape.name.clone(),
        y: y.shape.name.clone(),
        vertices_x: nx,
        vertices_y: y.shape.vertex_count(),
        c_xy: c.c_xy,
        distortion: c.distortion,
        evaluation: evaluation.as_ref().map(Evaluation::from),
        mirrored_patches: c.mirrored_patches,
        stages: [("x", &x), ("y", &y)]
            .into_iter()
            .flat_map(|(side, a)| {
                ["load", "distances", "spectrum"]
                    .into_iter()
                    .zip(a.seconds)
                    .map(move |(stage, s)| (format!("{stage} {side}"), s))
            })
            .chain(c.stages.merged())
            .collect(),
        seconds: start.elapsed().as_secs_f64(),
    };
    for (stage, s) in &report.stages {
        tracing::info!("{stage:<22} {s:>7.3} s");
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "vertices      {} → {}",
            report.vertices_x, report.vertices_y
        );
        println!("C_XY          {:.4}", c.c_xy);
        println!(
            "distortion    {:.4}  (mean |D_X(p,q) − D_Y(π(p),π(q))| / mean D_X)",
            c.distortion
        );
        if let Some(e) = &evaluation {
            print_evaluation(e);
        }
        if !ctx.quiet {
            eprintln!("wrote {} ({:.2} s)", args.output.display(), report.seconds);
        }
    }
    Ok(())
}

/// Runs `isoscope evaluate`.
pub fn run_evaluate(args: EvaluateArgs, ctx: &Context) -> Result<()> {
    if args.truth.gt.is_none() {
        return Err(UsageError("evaluate needs --gt identity|A.vts,B.vts".into()).into());
    }
    let repair = args.repair.options();
    let x = load(&args.x, &repair)?;
    let y = load(&args.y, &repair)?;
    let nx = x.vertex_count();
    let map = read_ids(&args.map, y.vertex_count(), Some(nx), false)?;
    ensure_distances(&y, args.distances_y.as_deref(), ctx.quiet || args.json)?;
    let dy = y.distances(&isoscope::Unattended)?.as_slice();
    let e = evaluate_map(&args.truth, &map, nx, &y, dy)?.expect("--gt given");
    if args.json {
        println!("{}", serde_json::to_string_pretty(&Evaluation::from(&e))?);
    } else {
        print_evaluation(&e);
    }
    Ok(())
}
