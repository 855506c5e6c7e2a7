//! `isoscope render`: a mesh with a per-vertex field drawn offscreen to a PNG (for papers and
//! CI), with the viewer's pipelines: colormap, range, isolines, wireframe, flat shading.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_render::{ColorMode, Colormap, Field, FieldKind, Headless, Style, read_fields};
use serde::Serialize;

use super::{Context, RepairArgs, UsageError};
use crate::input;

/// Arguments of `isoscope render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The mesh (.off .obj .ply .gltf .glb) or builtin:NAME[:RES[:POSE]].
    mesh: PathBuf,
    /// The field to show: a scalar property of the mesh's PLY or of `--fields`, or an array
    /// of an `.npz` (`vectors_3` is column 3 of `vectors`). Without it (and `--from`), plain grey.
    #[arg(long)]
    field: Option<String>,
    /// A file of per-vertex fields (.npz arrays or PLY scalar properties).
    #[arg(long)]
    fields: Option<PathBuf>,
    /// Show the geodesic distance field from this vertex (CPU engine) instead.
    #[arg(long, conflicts_with = "field")]
    from: Option<u32>,
    /// Colormap: viridis, diverging or categorical (default: by the field's values).
    #[arg(long)]
    colormap: Option<String>,
    /// Colour range MIN,MAX (default: the field's range; ±max|v| for a signed field).
    #[arg(long, allow_hyphen_values = true)]
    range: Option<String>,
    /// Isolines across the colour range.
    #[arg(long, default_value_t = 0)]
    isolines: u32,
    /// Draw the edges.
    #[arg(long)]
    wireframe: bool,
    /// Flat shading.
    #[arg(long)]
    flat: bool,
    /// The mesh's up axis: y (FAUST, most tools) or z (TOSCA).
    #[arg(long, default_value = "y", value_parser = ["y", "z"])]
    up: String,
    /// Image size WIDTHxHEIGHT.
    #[arg(long, default_value = "1200x900")]
    size: String,
    /// Output PNG.
    #[arg(short, long)]
    output: PathBuf,
    /// Print a JSON report instead of the line.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    repair: RepairArgs,
}

#[derive(Serialize)]
struct Report {
    output: PathBuf,
    width: u32,
    height: u32,
    field: Option<String>,
    range: Option<(f32, f32)>,
    colormap: Option<&'static str>,
    adapter: String,
    non_blank: f64,
    seconds: f64,
}

/// Runs `isoscope render`.
pub fn run(args: Args, _ctx: &Context) -> Result<()> {
    let start = Instant::now();
    if args
        .output
        .extension()
        .is_none_or(|e| !e.eq_ignore_ascii_case("png"))
    {
        return Err(UsageError("render writes a .png".into()).into());
    }
    let size = isoscope_render::image::parse_size(&args.size).ok_or_else(|| {
        UsageError(format!(
            "--size {}: WIDTHxHEIGHT, sides 16 to 8192",
            args.size
        ))
    })?;
    let m = input::load(&args.mesh, &args.repair.options())?;
    let n = m.mesh.vertex_count();
    let field: Option<Field> = if let Some(v) = args.from {
        if v as usize >= n {
            return Err(UsageError(format!("--from {v}: the mesh has {n} vertices")).into());
        }
        let solver = FimSolver::new(&m.mesh, &m.topology, FimOptions::default());
        let mut row = vec![0.0f32; n];
        solver.solve_marching(v, &mut row);
        Some(Field::with_kind(
            format!("distance from {v}"),
            row,
            FieldKind::Sequential,
        ))
    } else if let Some(name) = &args.field {
        let is_ply = args
            .mesh
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("ply"));
        if args.fields.is_none() && !is_ply {
            return Err(UsageError(format!(
                "--field {name}: {} has no fields of its own; give --fields FILE (.npz or .ply)",
                args.mesh.display()
            ))
            .into());
        }
        let source = args.fields.clone().unwrap_or_else(|| args.mesh.clone());
        let fields = read_fields(&source, n)?;
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        let found = fields.iter().find(|f| &f.name == name).cloned();
        Some(found.ok_or_else(|| {
            UsageError(format!(
                "{}: no field {name:?} (it has: {})",
                source.display(),
                names.join(", ")
            ))
        })?)
    } else {
        if args.fields.is_some() {
            return Err(UsageError("--fields needs --field NAME".into()).into());
        }
        None
    };
    let mut style = Style {
        wireframe: args.wireframe,
        flat: args.flat,
        isolines: (args.isolines > 0).then_some(args.isolines),
        ..Style::default()
    };
    if let Some(f) = &field {
        style.colormap = match &args.colormap {
            Some(c) => Colormap::from_name(c).ok_or_else(|| {
                UsageError(format!("--colormap {c}: viridis, diverging or categorical"))
            })?,
            None => f.default_colormap(),
        };
        style.range = match &args.range {
            Some(r) => {
                let bad = || UsageError(format!("--range {r}: MIN,MAX with MIN < MAX"));
                let (a, b) = r.split_once(',').ok_or_else(bad)?;
                let (a, b): (f32, f32) = (
                    a.trim().parse().map_err(|_| bad())?,
                    b.trim().parse().map_err(|_| bad())?,
                );
                if a.partial_cmp(&b) != Some(std::cmp::Ordering::Less) {
                    return Err(bad().into());
                }
                (a, b)
            }
            None => f.default_range(),
        };
    } else {
        style.mode = ColorMode::Plain;
    }
    let mut h = Headless::new().context("render needs a GPU adapter (lavapipe will do)")?;
    let model = if args.up == "z" {
        isoscope_render::layout::z_up_to_y_up()
    } else {
        glam::Mat4::IDENTITY
    };
    let rgba = h.render_png(
        &m.mesh,
        model,
        field.as_ref().map(|f| &f.values[..]),
        style,
        size,
        &args.output,
    )?;
    let report = Report {
        output: args.output.clone(),
        width: size.0,
        height: size.1,
        field: field.as_ref().map(|f| f.name.clone()),
        range: field.as_ref().map(|_| style.range),
        colormap: field.as_ref().map(|_| style.colormap.name()),
        adapter: h.adapter.name.clone(),
        non_blank: isoscope_render::image::non_blank_fraction(&rgba),
        seconds: start.elapsed().as_secs_f64(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "wrote {} ({}×{}{}, {})",
            args.output.display(),
            size.0,
            size.1,
            report
                .field
                .as_ref()
                .map(|f| format!(", field {f}"))
                .unwrap_or_default(),
            report.adapter
        );
    }
    Ok(())
}
