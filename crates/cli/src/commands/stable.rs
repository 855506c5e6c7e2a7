//! `isoscope stable X Y`: the stable regions of two poses (the paper's eq. stable) under the map
//! found by `correspond` or a given one, and a local distortion field, as PLY fields on X.

use std::path::PathBuf;

use anyhow::Result;
use isoscope_analysis::stable::STABLE_RADIUS;
use isoscope_analysis::{
    CorrespondenceOptions, StableOptions, stability_under_map, stable_regions,
};
use isoscope_mesh::io::PlyOptions;
use isoscope_mesh::{SaveOptions, VertexField};
use serde::Serialize;

use super::{Context, RepairArgs, UsageError};
use crate::analysed::analyse_pair;

/// Arguments of `isoscope stable`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The first pose X (mesh or builtin:…).
    x: PathBuf,
    /// The second pose Y.
    y: PathBuf,
    /// Output PLY of X with fields `stability`, `stable` (1 in S_XY) and `local_distortion`.
    #[arg(short, long)]
    output: PathBuf,
    /// A map X → Y to use (one 0-based Y vertex per vertex of X: `.npy` or text, one per line)
    /// instead of computing one.
    #[arg(long)]
    map: Option<PathBuf>,
    /// ε of S_XY (default: from Y's spectrum, the stability a displacement of the image by
    /// the radius would cause).
    #[arg(long)]
    epsilon: Option<f64>,
    /// Scale of the stable regions as a fraction of √area(X): the local distortion compares
    /// distances between half of it and it, and the default ε is a displacement by it.
    #[arg(long, default_value_t = STABLE_RADIUS)]
    radius: f64,
    /// Cached distance matrix of X.
    #[arg(long)]
    distances_x: Option<PathBuf>,
    /// Cached distance matrix of Y.
    #[arg(long)]
    distances_y: Option<PathBuf>,
    /// Eigenpairs per shape.
    #[arg(short, default_value_t = 20)]
    k: usize,
    /// Print a JSON report.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    repair: RepairArgs,
}

#[derive(Serialize)]
struct Report {
    epsilon: f64,
    stable_share: f64,
    stable_sum: f64,
    mean_local_distortion: f64,
}

/// Runs `isoscope stable`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    if args.radius.is_nan() || args.radius <= 0.0 {
        return Err(UsageError("--radius: a positive fraction of √area".into()).into());
    }
    let quiet = ctx.quiet || args.json;
    let repair = args.repair.options();
    let (x, y) = analyse_pair(
        "the stable regions",
        (&args.x, args.distances_x.as_deref()),
        (&args.y, args.distances_y.as_deref()),
        args.k,
        &repair,
        quiet,
    )?;
    let (nx, ny) = (x.shape.mesh.vertex_count(), y.shape.mesh.vertex_count());
    let (map, stability) = match &args.map {
        Some(path) => {
            let map = super::read_id_list(path, ny, Some(nx))?;
            let s = stability_under_map(&x.spectrum, &y.spectrum, &map, 10);
            (map, s)
        }
        None => {
            let c = isoscope::correspond(
                &x.shape,
                &y.shape,
                args.k,
                CorrespondenceOptions::default(),
                &isoscope::Unattended,
            )?;
            (c.map, c.stability)
        }
    };
    let options = StableOptions {
        epsilon: args.epsilon,
        radius: args.radius * x.shape.mesh.total_area().sqrt(),
        ..StableOptions::for_areas(x.shape.mesh.total_area(), y.shape.mesh.total_area())
    };
    let s = stable_regions(
        x.shape.distances(&isoscope::Unattended)?.as_slice(),
        y.shape.distances(&isoscope::Unattended)?.as_slice(),
        &y.spectrum,
        &map,
        &stability,
        options,
    );
    let opts = SaveOptions {
        fields: vec![
            VertexField {
                name: "stability".into(),
                values: stability.iter().map(|&v| v as f32).collect(),
            },
            VertexField {
                name: "stable".into(),
                values: s.mask.iter().map(|&m| if m { 1.0 } else { 0.0 }).collect(),
            },
            VertexField {
                name: "local_distortion".into(),
                values: s.local_distortion.iter().map(|&v| v as f32).collect(),
            },
        ],
        ply: PlyOptions {
            ascii: false,
            double: false,
        },
        ..Default::default()
    };
    isoscope_mesh::save(&args.output, &x.shape.mesh, &opts)?;
    let report = Report {
        epsilon: s.epsilon,
        stable_share: s.share,
        stable_sum: s.sum,
        mean_local_distortion: s.local_distortion.iter().sum::<f64>() / nx as f64,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("epsilon            {:.4}", report.epsilon);
        println!(
            "S_XY               {:.1} % of X's vertices",
            100.0 * report.stable_share
        );
        println!("S̄_XY               {:.4}", report.stable_sum);
        println!(
            "local distortion   {:.4} (mean over X)",
            report.mean_local_distortion
        );
        if !ctx.quiet {
            eprintln!("wrote {}", args.output.display());
        }
    }
    Ok(())
}
