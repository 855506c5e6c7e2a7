//! `isoscope symmetry`: the intrinsic self-symmetry map of a mesh from the spectrum of its
//! geodesic distance matrix, as a PLY with per-vertex fields, a partner list and a JSON report.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use isoscope_analysis::map_error;
use isoscope_mesh::io::PlyOptions;
use isoscope_mesh::{SaveOptions, VertexField};
use serde::Serialize;

use super::{Context, RepairArgs, SearchArgs, UsageError, write_id_list};

/// Arguments of `isoscope symmetry`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Input mesh (or builtin:NAME[:RES[:POSE]]).
    mesh: PathBuf,
    /// Output PLY with fields `partner` (the symmetric vertex), `measure` (the paper's symmetry
    /// measure) and `displacement` (geodesic distance to the partner).
    #[arg(short, long)]
    output: PathBuf,
    /// Also write the map as a partner list: line p holds the 0-based vertex symmetric to p.
    #[arg(long)]
    partners: Option<PathBuf>,
    /// A cached square distance matrix of this mesh (`isoscope distances --symmetrize`).
    #[arg(long)]
    distances: Option<PathBuf>,
    /// Eigenpairs computed (the refinement grows the basis up to this).
    #[arg(short, default_value_t = 20)]
    k: usize,
    #[command(flatten)]
    search: SearchArgs,
    /// Eigenvectors of the partial sign search, whose patterns give each but the Perron vector
    /// +1, −1 or leave it out (3^(K−1) patterns; for poses that mix eigenvectors under the
    /// symmetry; 0: no partial search; default 8).
    #[arg(long)]
    partial_search: Option<usize>,
    /// Refine the map as an order-2 symmetry (a reflection): each functional map projected onto
    /// the nearest orthogonal involution (the default).
    #[arg(long, overrides_with = "no_involution")]
    involution: bool,
    /// A plain functional-map refinement.
    #[arg(long)]
    no_involution: bool,
    /// Ground truth to evaluate against: a file of partner ids, one per line (as `isoscope
    /// shapes --symmetry` writes).
    #[arg(long, alias = "truth")]
    gt: Option<PathBuf>,
    /// Print a JSON report.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    repair: RepairArgs,
}

#[derive(Serialize)]
struct Report {
    mesh: String,
    vertices: usize,
    epsilon: f64,
    distortion: f64,
    signs: Vec<f64>,
    mean_error: Option<f64>,
    within_quarter: Option<f64>,
    /// Vertices of the decimation the map was found on (None: found on the mesh itself).
    #[serde(skip_serializing_if = "Option::is_none")]
    analysed_vertices: Option<usize>,
    /// Wall seconds of each stage, in the order they ran.
    stages: Vec<(String, f64)>,
    seconds: f64,
}

/// Runs `isoscope symmetry`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    if args
        .output
        .extension()
        .is_none_or(|e| !e.eq_ignore_ascii_case("ply"))
    {
        return Err(UsageError("the symmetry fields are written as .ply".into()).into());
    }
    let mut options = args.search.symmetry()?;
    if let Some(p) = args.partial_search {
        options.partial_search = (p > 0).then_some(p);
    }
    match (args.involution, args.no_involution) {
        (true, _) => options.involution = true,
        (_, true) => options.involution = false,
        _ => {}
    }
    if args.search.print_config {
        println!("{}", serde_json::to_string_pretty(&options)?);
        return Ok(());
    }
    let start = Instant::now();
    let (m, loaded) = {
        let t = Instant::now();
        let m = crate::analysed::load(&args.mesh, &args.repair.options())?;
        (m, t.elapsed().as_secs_f64())
    };
    let n = m.vertex_count();
    let truth = args
        .gt
        .as_deref()
        .map(|p| super::read_id_list(p, n, Some(n)))
        .transpose()?;
    if args.k == 0 || args.k > n || options.k0 == 0 || options.k0 > args.k {
        return Err(UsageError(format!(
            "-k {} k0 = {}: need 1 ≤ k0 ≤ k ≤ {n}",
            args.k, options.k0
        ))
        .into());
    }
    if options.partial_search.is_some_and(|p| p > 12) {
        return Err(UsageError(format!(
            "partial search on {} eigenvectors: at most 12 (177,147 sign patterns)",
            options.partial_search.unwrap_or(0)
        ))
        .into());
    }
    let quiet = ctx.quiet || args.json;
    let mr = options.multiresolution;
    let multires = mr.decimates(n);
    if multires && args.distances.is_some() {
        return Err(UsageError(format!(
            "--distances: {} has {n} vertices, above --multires-above {}, so it is analysed on a \
             decimation and its full matrix is not read; pass --multires-above 0 to use the matrix",
            m.name, mr.above
        ))
        .into());
    }
    // Each stage timed: loading, the distances and the spectrum (on the mesh itself), then the
    // symmetry map's own stages.
    let (m, mut stages) = if multires {
        (m, vec![("load".to_string(), loaded)])
    } else {
        let cached = args.distances.as_deref();
        let a = crate::analysed::analyse_one(
            "the symmetry map",
            (m, loaded, &args.mesh, cached),
            args.k,
            quiet,
        )?;
        let stages = ["load", "distances", "spectrum"]
            .into_iter()
            .zip(a.seconds)
            .map(|(stage, s)| (stage.to_string(), s))
            .collect();
        (a.shape, stages)
    };
    let control = crate::progress::BarControl::new(quiet);
    let clock = crate::progress::StageClock::new(&control);
    let sym = isoscope::symmetry(&m, args.k, options, &clock)?;
    stages.extend(clock.stages());
    // Geodesic distance to the partner: from the matrix, or above the size from the
    // decimation's matrix between the vertices standing for the two (within its vertex spacing).
    let (evaluation, displacement): (Option<isoscope_analysis::MapError>, Vec<f32>) = if multires {
        let evaluation = match &truth {
            Some(t) => {
                let truth = isoscope::Truth {
                    points: (0..n as u32).collect(),
                    targets: t.clone(),
                    flipped: None,
                };
                isoscope::evaluate_by_rows(
                    &m,
                    &[&sym.map],
                    &truth,
                    isoscope::EVALUATION_POINTS,
                    &control,
                )?
                .pop()
                .map(|e| e.counted)
            }
            None => None,
        };
        let c = m.coarse(mr.vertices)?;
        let nc = c.shape.vertex_count();
        let dc = c.shape.distances(&isoscope::Unattended)?.as_slice();
        let displacement = (0..n)
            .map(|p| dc[c.label[p] as usize * nc + c.label[sym.map[p] as usize] as usize])
            .collect();
        (evaluation, displacement)
    } else {
        let d = m.distances(&isoscope::Unattended)?.as_slice();
        let evaluation = truth
            .as_ref()
            .map(|t| map_error(d, n, m.area(), &sym.map, t, None))
            .transpose()?;
        (
            evaluation,
            (0..n).map(|p| d[p * n + sym.map[p] as usize]).collect(),
        )
    };
    drop(control);
    let fields = vec![
        VertexField {
            name: "partner".into(),
            values: sym.map.iter().map(|&s| s as f32).collect(),
        },
        VertexField {
            name: "measure".into(),
            values: sym.measure.iter().map(|&x| x as f32).collect(),
        },
        VertexField {
            name: "displacement".into(),
            values: displacement,
        },
    ];
    let opts = SaveOptions {
        fields,
        ply: PlyOptions {
            ascii: false,
            double: false,
        },
        ..Default::default()
    };
    isoscope_mesh::save(&args.output, &m.mesh, &opts)?;
    if let Some(path) = &args.partners {
        write_id_list(path, &sym.map)?;
    }
    let report = Report {
        mesh: m.name.clone(),
        vertices: n,
        epsilon: sym.epsilon,
        distortion: sym.distortion,
        signs: sym.signs.clone(),
        mean_error: evaluation.as_ref().map(|e| e.mean),
        within_quarter: evaluation.as_ref().map(|e| e.within_quarter),
        analysed_vertices: multires.then(|| mr.vertices.min(n)),
        stages,
        seconds: start.elapsed().as_secs_f64(),
    };
    for (stage, s) in &report.stages {
        tracing::info!("{stage:<22} {s:>7.3} s");
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("vertices      {n}");
        if multires {
            println!(
                "analysed on   a decimation of {} vertices, lifted to every vertex",
                mr.vertices.min(n)
            );
        }
        println!(
            "epsilon       {:.6}  (95th percentile of the symmetry measure)",
            sym.epsilon
        );
        println!(
            "distortion    {:.6}  (mean |D(p,q) − D(s(p),s(q))| / mean D)",
            sym.distortion
        );
        if let Some(e) = &evaluation {
            println!(
                "vs truth      mean error {:.6} (÷ √area), {:.1} % within 0.25",
                e.mean,
                100.0 * e.within_quarter
            );
        }
        if !ctx.quiet {
            eprintln!("wrote {} ({:.2} s)", args.output.display(), report.seconds);
        }
    }
    Ok(())
}
