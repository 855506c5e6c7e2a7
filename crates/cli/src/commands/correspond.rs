//! `isoscope correspond X Y`: a vertex map X → Y with no prior map, from the two distance
//! matrices and spectra; `isoscope evaluate X Y --map`: its geodesic error against ground truth.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use isoscope_analysis::{MapError, map_error_at};
use isoscope_mesh::io::PlyOptions;
use isoscope_mesh::{SaveOptions, VertexField};
use serde::Serialize;

use super::{Context, RepairArgs, SearchArgs, UsageError, read_id_list, write_id_list};
use crate::analysed::{analyse_loaded, ensure_distances, load, load_checked};
use crate::progress::BarControl;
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
    /// Output map: entry p is the 0-based vertex of Y matched to vertex p of X (`.npy`: a uint32
    /// numpy array; any other name: text, one vertex per line).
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
    /// Rounds of the balanced refinement, the last step: the local refinement's anchors placed
    /// by an area-balanced transport (0: none; default 8).
    #[arg(long)]
    balance_rounds: Option<usize>,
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
    /// The map to evaluate (one 0-based Y vertex per vertex of X: `.npy` or text, as written).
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
    /// Where the shapes were analysed on decimations: what that path did.
    #[serde(skip_serializing_if = "Option::is_none")]
    multiresolution: Option<MultiresReport>,
    /// Wall seconds of each stage, in order: both shapes' loading, distances, spectra and
    /// Laplace–Beltrami bases (the two shapes prepared side by side, so their stages overlap),
    /// then the correspondence's steps.
    stages: Vec<(String, f64)>,
    seconds: f64,
}

/// The ground truth of the options for maps X (`nx` vertices) → Y (`ny`), or None without `--gt`.
fn truth_of(truth: &TruthArgs, nx: usize, ny: usize) -> Result<Option<isoscope::Truth>> {
    let Some(gt) = &truth.gt else {
        return Ok(None);
    };
    if gt == "identity" {
        if nx != ny {
            return Err(
                UsageError(format!("--gt identity: X has {nx} vertices and Y {ny}")).into(),
            );
        }
        let flipped = truth
            .flip
            .as_deref()
            .map(|p| read_id_list(p, ny, Some(ny)))
            .transpose()?;
        return Ok(Some(isoscope::Truth::identity(nx, flipped)));
    }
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
    Ok(Some(isoscope::Truth {
        points,
        targets,
        flipped,
    }))
}

/// Evaluates `map` (X → Y) against the ground truth options on Y's matrix `dy` (flips forgiven
/// where `--flip` gives the symmetric truth).
fn evaluate_map(
    truth: &TruthArgs,
    map: &[u32],
    nx: usize,
    y: &isoscope::Shape,
    dy: &[f32],
) -> Result<Option<MapError>> {
    let ny = y.vertex_count();
    let Some(t) = truth_of(truth, nx, ny)? else {
        return Ok(None);
    };
    Ok(Some(map_error_at(
        dy,
        ny,
        y.area(),
        map,
        &t.points,
        &t.targets,
        t.flipped.as_deref(),
    )?))
}

/// The errors of each of `maps` from distance rows of the truth's points on Y (at most
/// [`isoscope::EVALUATION_POINTS`] of them), flips forgiven where `--flip` is given.
fn evaluate_by_rows(
    truth: &TruthArgs,
    maps: &[&[u32]],
    nx: usize,
    y: &isoscope::Shape,
    control: &dyn isoscope::Control,
) -> Result<Option<Vec<MapError>>> {
    let Some(t) = truth_of(truth, nx, y.vertex_count())? else {
        return Ok(None);
    };
    let e = isoscope::evaluate_by_rows(y, maps, &t, isoscope::EVALUATION_POINTS, control)?;
    Ok(Some(
        e.into_iter()
            .map(|e| e.forgiven.unwrap_or(e.counted))
            .collect(),
    ))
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

/// What the multi-resolution path did, for the report.
#[derive(Serialize)]
struct MultiresReport {
    /// Vertices of the shapes the analysis ran on (the decimations).
    analysed_vertices: (usize, usize),
    /// The decimations' map carried up to every vertex, before the refinement at full
    /// resolution, against the same truth.
    evaluation_carried: Option<Evaluation>,
    /// Vertices moved by each round of each pass of the lift.
    moved: Vec<Vec<usize>>,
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
    if let Some(r) = args.balance_rounds {
        options.balance.rounds = r;
    }
    if args.search.print_config {
        println!("{}", serde_json::to_string_pretty(&options)?);
        return Ok(());
    }
    if options.k0 == 0 || options.k0 > args.k {
        return Err(UsageError(format!("k0 = {}: between 1 and -k {}", options.k0, args.k)).into());
    }
    let repair = args.repair.options();
    let (sx, lx) = load_checked(&args.x, args.k, &repair)?;
    let (sy, ly) = load_checked(&args.y, args.k, &repair)?;
    let mr = options.multiresolution;
    let ny = sy.vertex_count();
    let (c, evaluation, multires, stages, sx) = if isoscope::multires::decimates_pair(&sx, &sy, &mr)
    {
        for (s, cached, flag) in [
            (&sx, args.distances_x.as_deref(), "--distances-x"),
            (&sy, args.distances_y.as_deref(), "--distances-y"),
        ] {
            if cached.is_some() && mr.decimates(s.vertex_count()) {
                return Err(UsageError(format!(
                    "{flag}: {} has {} vertices, above --multires-above {}, so it is analysed on \
                     a decimation and its full matrix is not read; pass --multires-above 0 to \
                     use the matrix",
                    s.name,
                    s.vertex_count(),
                    mr.above
                ))
                .into());
            }
            if cached.is_some() {
                ensure_distances(s, cached, quiet)?;
            }
        }
        let control = BarControl::new(quiet);
        let (c, info) = isoscope::correspond_detailed(&sx, &sy, args.k, options, &control)?;
        let info = info.expect("the multi-resolution path ran");
        let errors = evaluate_by_rows(
            &args.truth,
            &[&c.map, &info.carried],
            sx.vertex_count(),
            &sy,
            &control,
        )?;
        let (evaluation, carried) = match errors {
            Some(mut e) => {
                let carried = e.pop();
                (e.pop(), carried)
            }
            None => (None, None),
        };
        let stages: Vec<(String, f64)> = [("load x", lx), ("load y", ly)]
            .into_iter()
            .map(|(n, s)| (n.to_string(), s))
            .chain(c.stages.merged())
            .collect();
        let report = MultiresReport {
            analysed_vertices: info.analysed_vertices,
            evaluation_carried: carried.as_ref().map(Evaluation::from),
            moved: info.moved,
        };
        (c, evaluation, Some(report), stages, sx)
    } else {
        // ZoomOut's bases, computed beside the distances (the size is capped at each mesh's).
        let laplace = if options.zoomout.enabled() {
            options.zoomout.basis_size(usize::MAX)
        } else {
            0
        };
        let (x, y) = analyse_loaded(
            "the correspondence",
            (sx, lx, &args.x, args.distances_x.as_deref()),
            (sy, ly, &args.y, args.distances_y.as_deref()),
            (args.k, laplace),
            quiet,
        )?;
        let c = isoscope::correspond(&x.shape, &y.shape, args.k, options, &isoscope::Unattended)?;
        let nx = x.shape.vertex_count();
        let dy = y.shape.distances(&isoscope::Unattended)?.as_slice();
        let evaluation = evaluate_map(&args.truth, &c.map, nx, &y.shape, dy)?;
        let stages = [("x", &x), ("y", &y)]
            .into_iter()
            .flat_map(|(side, a)| {
                ["load", "distances", "spectrum", "laplace-beltrami"]
                    .into_iter()
                    .zip(a.seconds)
                    .filter(|(stage, s)| *stage != "laplace-beltrami" || *s > 0.0)
                    .map(move |(stage, s)| (format!("{stage} {side}"), s))
            })
            .chain(c.stages.merged())
            .collect();
        (c, evaluation, None, stages, x.shape)
    };
    let nx = sx.vertex_count();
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
        isoscope_mesh::save(path, &sx.mesh, &opts)?;
    }
    let report = Report {
        x: sx.name.clone(),
        y: args.y.display().to_string(),
        vertices_x: nx,
        vertices_y: ny,
        c_xy: c.c_xy,
        distortion: c.distortion,
        evaluation: evaluation.as_ref().map(Evaluation::from),
        mirrored_patches: c.mirrored_patches,
        multiresolution: multires,
        stages,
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
        if let Some(m) = &report.multiresolution {
            println!(
                "analysed on   decimations of {} → {} vertices, lifted to every vertex",
                m.analysed_vertices.0, m.analysed_vertices.1
            );
        }
        println!("C_XY          {:.4}", c.c_xy);
        println!(
            "distortion    {:.4}  (mean |D_X(p,q) − D_Y(π(p),π(q))| / mean D_X)",
            c.distortion
        );
        if let Some(e) = &evaluation {
            print_evaluation(e);
        }
        if let Some(e) = report
            .multiresolution
            .as_ref()
            .and_then(|m| m.evaluation_carried.as_ref())
        {
            println!(
                "carried up    mean error {:.4}, {:.1} % within 0.25 (the decimations' map before \
                 the lift)",
                e.mean_error,
                100.0 * e.within_quarter
            );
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
    let map = read_id_list(&args.map, y.vertex_count(), Some(nx))?;
    let e = if args.distances_y.is_none() && y.vertex_count() > isoscope::DIRECT_EVALUATION_LIMIT {
        // No n² matrix above the limit: rows from the truth's points only.
        let control = BarControl::new(ctx.quiet || args.json);
        evaluate_by_rows(&args.truth, &[&map], nx, &y, &control)?
            .and_then(|mut e| e.pop())
            .expect("--gt given")
    } else {
        ensure_distances(&y, args.distances_y.as_deref(), ctx.quiet || args.json)?;
        let dy = y.distances(&isoscope::Unattended)?.as_slice();
        evaluate_map(&args.truth, &map, nx, &y, dy)?.expect("--gt given")
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&Evaluation::from(&e))?);
    } else {
        print_evaluation(&e);
    }
    Ok(())
}
