//! `isoscope demo`: the whole chain on two poses of the built-in creature — distance matrices,
//! spectra, the rest pose's symmetry map, the correspondence rest → bent pose with the bent
//! pose's vertices shuffled — evaluated against the known truths, written as PLYs and a JSON
//! report, with a short summary on stdout.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope::{CorrespondenceOptions, DEFAULT_K, Shape, SymmetryOptions, Unattended};
use isoscope_analysis::map_error;
use isoscope_mesh::io::PlyOptions;
use isoscope_mesh::{SaveOptions, TriMesh, VertexField, shapes};
use serde::Serialize;

use super::{Context, UsageError, write_id_list};
use crate::progress::BarControl;

/// Arguments of `isoscope demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (created): rest.ply, bent.ply, map.txt, report.json.
    #[arg(short, long, default_value = "isoscope-demo")]
    output: PathBuf,
    /// Vertices of the creature.
    #[arg(long, default_value_t = 2000)]
    vertices: usize,
    /// Pose of the second shape (0 rest, 1 full bend).
    #[arg(long, default_value_t = 1.0)]
    pose: f64,
    /// Print the report as JSON instead of the summary.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Report {
    vertices: usize,
    pose: f64,
    distance_seconds: f64,
    eigen_seconds: f64,
    symmetry_mean_error: f64,
    symmetry_epsilon: f64,
    correspondence_mean_error: f64,
    correspondence_within_quarter: f64,
    correspondence_flipped: bool,
    c_xy: f64,
    distortion: f64,
    seconds: f64,
}

fn ply(fields: Vec<(&str, Vec<f32>)>) -> SaveOptions {
    SaveOptions {
        fields: fields
            .into_iter()
            .map(|(name, values)| VertexField {
                name: name.into(),
                values,
            })
            .collect(),
        ply: PlyOptions {
            ascii: false,
            double: false,
        },
        ..Default::default()
    }
}

/// Runs `isoscope demo`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    if !(200..=20000).contains(&args.vertices) {
        return Err(UsageError("--vertices: between 200 and 20000".into()).into());
    }
    let start = Instant::now();
    let quiet = ctx.quiet || args.json;
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create the folder", args.output.display()))?;
    let rest = shapes::creature_with_vertices(args.vertices, 0.0);
    let bent0 = shapes::creature_with_vertices(args.vertices, args.pose);
    let n = rest.mesh.vertex_count();
    // Shuffle the bent pose's vertices so that vertex order cannot help: new id of old i.
    let mut perm: Vec<u32> = (0..n as u32).collect();
    let mut state = 0x5eed_u64;
    for i in (1..n).rev() {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        perm.swap(i, (state >> 33) as usize % (i + 1));
    }
    let mut positions = vec![[0.0; 3]; n];
    for (old, &new) in perm.iter().enumerate() {
        positions[new as usize] = bent0.mesh.positions[old];
    }
    let bent = TriMesh::new(
        positions,
        bent0
            .mesh
            .triangles
            .iter()
            .map(|t| t.map(|v| perm[v as usize]))
            .collect(),
    );
    let mut inverse = vec![0u32; n];
    for (old, &new) in perm.iter().enumerate() {
        inverse[new as usize] = old as u32;
    }
    let bent_mirror: Vec<u32> = (0..n)
        .map(|q| perm[bent0.symmetry[inverse[q] as usize] as usize])
        .collect();

    let rest_shape = Shape::from_mesh("the rest pose", rest.mesh.clone());
    let bent_shape = Shape::from_mesh("the bent pose", bent.clone());
    let t = Instant::now();
    for s in [&rest_shape, &bent_shape] {
        s.distances(&BarControl::new(quiet))
            .with_context(|| format!("distances of {}", s.name))?;
    }
    let distance_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let sx = rest_shape.spectrum(DEFAULT_K, &Unattended)?;
    let sy = bent_shape.spectrum(DEFAULT_K, &Unattended)?;
    let eigen_seconds = t.elapsed().as_secs_f64();

    let sym = isoscope::symmetry(
        &rest_shape,
        DEFAULT_K,
        SymmetryOptions::for_symmetry(),
        &Unattended,
    )?;
    let dx = rest_shape.distances(&Unattended)?.as_slice();
    let dy = bent_shape.distances(&Unattended)?.as_slice();
    let sym_err = map_error(
        dx,
        n,
        rest.mesh.total_area(),
        &sym.map,
        &rest.symmetry,
        None,
    )?;
    let c = isoscope::correspond(
        &rest_shape,
        &bent_shape,
        DEFAULT_K,
        CorrespondenceOptions::default(),
        &Unattended,
    )?;
    let corr_err = map_error(dy, n, bent.total_area(), &c.map, &perm, Some(&bent_mirror))?;

    let out = |name: &str| args.output.join(name);
    isoscope_mesh::save(
        &out("rest.ply"),
        &rest.mesh,
        &ply(vec![
            (
                "symmetry_partner",
                sym.map.iter().map(|&s| s as f32).collect(),
            ),
            (
                "symmetry_measure",
                sym.measure.iter().map(|&m| m as f32).collect(),
            ),
            ("phi_2", sx.vector(1).iter().map(|&v| v as f32).collect()),
            ("stability", c.stability.iter().map(|&s| s as f32).collect()),
            (
                "error",
                corr_err.per_point.iter().map(|&e| e as f32).collect(),
            ),
        ]),
    )?;
    isoscope_mesh::save(
        &out("bent.ply"),
        &bent,
        &ply(vec![(
            "phi_2",
            sy.vector(1).iter().map(|&v| v as f32).collect(),
        )]),
    )?;
    write_id_list(&out("map.txt"), &c.map)?;
    let report = Report {
        vertices: n,
        pose: args.pose,
        distance_seconds,
        eigen_seconds,
        symmetry_mean_error: sym_err.mean,
        symmetry_epsilon: sym.epsilon,
        correspondence_mean_error: corr_err.mean,
        correspondence_within_quarter: corr_err.within_quarter,
        correspondence_flipped: corr_err.flipped,
        c_xy: c.c_xy,
        distortion: c.distortion,
        seconds: start.elapsed().as_secs_f64(),
    };
    let json = serde_json::to_string_pretty(&report)?;
    isoscope_mesh::io::atomic_write(&out("report.json"), |w| writeln!(w, "{json}"))?;
    if args.json {
        println!("{json}");
    } else {
        println!(
            "creature, {n} vertices: rest pose and pose {} (vertices shuffled)",
            args.pose
        );
        println!(
            "  distances      2 × {n}² in {distance_seconds:.2} s; top-20 eigenpairs in {eigen_seconds:.2} s"
        );
        println!(
            "  symmetry map   mean geodesic error {:.4} (÷ √area), ε {:.4}",
            sym_err.mean, sym.epsilon
        );
        println!(
            "  rest → bent    mean geodesic error {:.4}, {:.1} % within 0.25{}, C_XY {:.3}",
            corr_err.mean,
            100.0 * corr_err.within_quarter,
            if corr_err.flipped {
                " (left/right flip forgiven)"
            } else {
                ""
            },
            c.c_xy
        );
        println!(
            "  wrote {}/rest.ply, bent.ply, map.txt, report.json",
            args.output.display()
        );
    }
    Ok(())
}
