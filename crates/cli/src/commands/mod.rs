//! The subcommands, one module each.

pub mod benchmark;
pub mod convert;
pub mod correspond;
pub mod decimate;
pub mod demo;
pub mod distances;
pub mod info;
pub mod render;
pub mod reproduce;
pub mod shapes;
pub mod spectrum;
pub mod stable;
pub mod symmetry;
pub mod view;

use isoscope_mesh::MeshError;

/// What every command may need from the global flags.
pub struct Context {
    /// No progress bars.
    pub quiet: bool,
}

/// Usage and bad-input errors exit with 2, everything else with 1.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    for cause in e.chain() {
        if let Some(p) = cause.downcast_ref::<isoscope::Error>() {
            return pipeline_code(p);
        }
        if let Some(b) = cause.downcast_ref::<isoscope_benchmark::Error>() {
            return match b.root() {
                isoscope_benchmark::Error::Pipeline(p) => pipeline_code(p),
                isoscope_benchmark::Error::Mesh(m) => mesh_code(m),
                isoscope_benchmark::Error::Usage(_) => 2,
                _ => 1,
            };
        }
        if let Some(m) = cause.downcast_ref::<MeshError>() {
            return mesh_code(m);
        }
        if cause.downcast_ref::<UsageError>().is_some() {
            return 2;
        }
        if let Some(isoscope_render::RenderError::Field(_)) = cause.downcast_ref() {
            return 2;
        }
        if let Some(g) = cause.downcast_ref::<isoscope_geodesic::GeodesicError>() {
            return geodesic_code(g);
        }
    }
    1
}

fn pipeline_code(p: &isoscope::Error) -> u8 {
    match p {
        isoscope::Error::Mesh(m) => mesh_code(m),
        isoscope::Error::Geodesic(g) => geodesic_code(g),
        isoscope::Error::Invalid(_)
        | isoscope::Error::Analysis(isoscope::AnalysisError::Input(_)) => 2,
        _ => 1,
    }
}

fn mesh_code(m: &MeshError) -> u8 {
    if m.is_bad_input() { 2 } else { 1 }
}

fn geodesic_code(g: &isoscope_geodesic::GeodesicError) -> u8 {
    match g {
        isoscope_geodesic::GeodesicError::Io { .. } => 1,
        _ => 2,
    }
}

/// A bad argument combination found after parsing.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Whether `path` names a `.npy` file (a vertex map or id list goes out as a numpy array).
fn is_npy(path: &std::path::Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

/// Writes vertex ids atomically (maps, kept-id lists, symmetry maps): a 1-D `uint32` numpy
/// array where the path ends in `.npy`, else text, one id per line.
pub fn write_id_list(path: &std::path::Path, ids: &[u32]) -> Result<(), isoscope_mesh::MeshError> {
    let npy = is_npy(path);
    isoscope_mesh::io::atomic_write(path, |w| {
        if npy {
            w.write_all(&isoscope_geodesic::npy::header_of("<u4", &[ids.len()]))?;
            let bytes: Vec<u8> = ids.iter().flat_map(|id| id.to_le_bytes()).collect();
            return w.write_all(&bytes);
        }
        for id in ids {
            writeln!(w, "{id}")?;
        }
        Ok(())
    })
}

/// Reads 0-based vertex ids, each below `n`, `count` of them when given: a 1-D integer numpy
/// array where the path ends in `.npy`, else text as [`isoscope_mesh::io::read_ids`] reads it.
pub fn read_id_list(
    path: &std::path::Path,
    n: usize,
    count: Option<usize>,
) -> anyhow::Result<Vec<u32>> {
    if !is_npy(path) {
        return Ok(isoscope_mesh::io::read_ids(path, n, count, false)?);
    }
    let ids = isoscope_geodesic::npy::read_ids(path)?;
    Ok(isoscope_mesh::io::check_ids(path, ids, n, count)?)
}

/// A `--x` / `--no-x` flag pair as an override: Some(true), Some(false) or None (neither given).
fn flag_pair(yes: bool, no: bool) -> Option<bool> {
    match (yes, no) {
        (true, _) => Some(true),
        (_, true) => Some(false),
        _ => None,
    }
}

/// Options read from a JSON file (the analysis's options type, every field optional) or the
/// library's defaults without one.
fn read_config<T: serde::de::DeserializeOwned + Default>(
    path: Option<&std::path::Path>,
) -> Result<T, UsageError> {
    let Some(path) = path else {
        return Ok(T::default());
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| UsageError(format!("{}: cannot read: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| UsageError(format!("{}: {e}", path.display())))
}

/// The sign-search flags shared by `symmetry` and `correspond`: each overrides only the option
/// it names, over `--config` or the library's defaults (which `--print-config` shows).
#[derive(clap::Args, Debug, Clone)]
pub struct SearchArgs {
    /// Options as JSON: the fields of the analysis's options (any subset; unknown fields are
    /// refused). The flags override what they name.
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
    /// Print the options this run would use as JSON and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Eigenvectors of the sign search (k0 ≤ 20 in the paper; default 10).
    #[arg(long)]
    pub k0: Option<usize>,
    /// Eigenvectors taking both signs in the search (2^free sign patterns; default 8).
    #[arg(long)]
    pub free: Option<usize>,
    /// Sign patterns given a first refinement round (default 16).
    #[arg(long)]
    pub candidates: Option<usize>,
    /// The best of those refined to the end, the least distorted result winning (default 2 for
    /// `correspond`, 8 for `symmetry`).
    #[arg(long)]
    pub finalists: Option<usize>,
    /// Anchors of the last, local refinement (each vertex to the nearby vertex whose distances
    /// to its nearest anchors' images match best; 0: none; default 512).
    #[arg(long)]
    pub local_anchors: Option<usize>,
    /// Let the vertices' geodesic ball areas (local geometry from D_g) score and guide the map
    /// beside the distortion (the default).
    #[arg(long, overrides_with = "no_ball_areas")]
    pub ball_areas: bool,
    /// Distances and spectrum alone.
    #[arg(long)]
    pub no_ball_areas: bool,
    /// Use the meshes' orientation to tell a map from its mirror image: a correspondence keeps
    /// it, a symmetry map reverses it (default: on for `correspond`, off for `symmetry`).
    #[arg(long, overrides_with = "no_orientation")]
    pub orientation: bool,
    /// Ignore the orientation.
    #[arg(long)]
    pub no_orientation: bool,
    /// Shapes with more vertices than this are analysed on a decimation and the map lifted to
    /// every vertex by distances to anchors (0: never; default 6000).
    #[arg(long)]
    pub multires_above: Option<usize>,
    /// Vertices of that decimation (default 5000).
    #[arg(long)]
    pub coarse_vertices: Option<usize>,
}

/// The search settings both analyses have, borrowed from either options type.
struct Common<'a> {
    k0: &'a mut usize,
    free: &'a mut usize,
    candidates: &'a mut usize,
    finalists: &'a mut usize,
    local: &'a mut isoscope_analysis::LocalRefineOptions,
    balls: &'a mut isoscope_analysis::BallWeights,
    orientation: &'a mut bool,
    multiresolution: &'a mut isoscope_analysis::MultiresolutionOptions,
}

impl SearchArgs {
    fn apply(&self, c: Common<'_>) -> Result<(), UsageError> {
        let set = |field: &mut usize, v: Option<usize>| {
            if let Some(v) = v {
                *field = v;
            }
        };
        set(c.k0, self.k0);
        set(c.free, self.free);
        set(c.candidates, self.candidates);
        set(c.finalists, self.finalists);
        set(&mut c.local.anchors, self.local_anchors);
        match flag_pair(self.ball_areas, self.no_ball_areas) {
            Some(false) => *c.balls = isoscope_analysis::BallWeights::OFF,
            Some(true) if *c.balls == isoscope_analysis::BallWeights::OFF => {
                *c.balls = isoscope_analysis::BallWeights::default()
            }
            _ => {}
        }
        if let Some(o) = flag_pair(self.orientation, self.no_orientation) {
            *c.orientation = o;
        }
        set(&mut c.multiresolution.above, self.multires_above);
        set(&mut c.multiresolution.vertices, self.coarse_vertices);
        if c.multiresolution.vertices < 100 {
            return Err(UsageError(format!(
                "coarse vertices = {}: at least 100",
                c.multiresolution.vertices
            )));
        }
        if *c.free > 12 {
            return Err(UsageError(format!(
                "free = {}: at most 12 (4096 sign patterns)",
                c.free
            )));
        }
        Ok(())
    }

    /// The correspondence's options: `--config` or the defaults, then these flags.
    pub fn correspondence(&self) -> Result<isoscope_analysis::CorrespondenceOptions, UsageError> {
        let mut o: isoscope_analysis::CorrespondenceOptions = read_config(self.config.as_deref())?;
        self.apply(Common {
            k0: &mut o.k0,
            free: &mut o.free,
            candidates: &mut o.candidates,
            finalists: &mut o.finalists,
            local: &mut o.local,
            balls: &mut o.balls,
            orientation: &mut o.orientation,
            multiresolution: &mut o.multiresolution,
        })?;
        Ok(o)
    }

    /// The symmetry map's options: `--config` or the defaults, then these flags.
    pub fn symmetry(&self) -> Result<isoscope_analysis::SymmetryOptions, UsageError> {
        let mut o: isoscope_analysis::SymmetryOptions = read_config(self.config.as_deref())?;
        self.apply(Common {
            k0: &mut o.k0,
            free: &mut o.free,
            candidates: &mut o.candidates,
            finalists: &mut o.finalists,
            local: &mut o.local,
            balls: &mut o.balls,
            orientation: &mut o.orientation,
            multiresolution: &mut o.multiresolution,
        })?;
        Ok(o)
    }
}

/// Repair options shared by the commands that load meshes.
#[derive(clap::Args, Debug, Clone)]
pub struct RepairArgs {
    /// Make face orientation consistent (and closed components face outward).
    #[arg(long)]
    pub fix_orientation: bool,
    /// Keep only the largest connected component.
    #[arg(long)]
    pub largest_component: bool,
}

impl RepairArgs {
    /// The mesh crate's options.
    pub fn options(&self) -> isoscope_mesh::RepairOptions {
        isoscope_mesh::RepairOptions {
            fix_orientation: self.fix_orientation,
            largest_component: self.largest_component,
            ..Default::default()
        }
    }
}
