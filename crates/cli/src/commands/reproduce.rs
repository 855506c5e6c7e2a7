//! `isoscope reproduce tosca DIR`: the paper's experiments on the TOSCA high-resolution meshes —
//! each class decimated with shared topology to the paper's coarseness (> 87 % reduction), D_g,
//! spectra, the symmetry map of every pose, the correspondence and stable regions of every pose
//! against pose 0 — printed as the analogues of the paper's Tables 1–3 with its published values
//! beside ours. Distance matrices and each class's results are cached by mesh content, so a
//! rerun only loads and decimates.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope::{CorrespondenceOptions, Shape, SymmetryOptions, Truth, Unattended};
use isoscope_mesh::{RepairOptions, TriMesh};
use serde::{Deserialize, Serialize};

use super::{Context, UsageError};

/// Arguments of `isoscope reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The dataset (only `tosca`).
    #[arg(value_parser = ["tosca"])]
    dataset: String,
    /// Folder of the TOSCA high-resolution OFF files (`cat0.off`, `cat1.off`, …).
    dir: PathBuf,
    /// Vertices per decimated mesh (default: 12 % of each class's, the paper's > 87 % reduction).
    #[arg(long)]
    vertices: Option<usize>,
    /// Folder of cached distance matrices (default: OUTPUT/cache).
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Output folder: results.json and the decimated meshes' kept-vertex lists.
    #[arg(short, long, default_value = "isoscope-reproduce")]
    output: PathBuf,
    /// Eigenpairs per shape (the paper uses 20).
    #[arg(short, default_value_t = 20)]
    k: usize,
    /// Print the results as JSON instead of the tables.
    #[arg(long)]
    json: bool,
}

/// The paper's published values per class: (ε, Table 1; average C_XY, Table 2).
const PAPER: [(&str, f64, f64); 6] = [
    ("victoria", 0.528, 0.069),
    ("dog", 0.462, 0.0624),
    ("cat", 0.282, 0.06),
    ("michael", 0.566, 0.057),
    ("horse", 0.815, 0.0559),
    ("centaur", 0.203, 0.052),
];

/// The TOSCA classes this command knows (the paper's ten categories' file names).
const CLASSES: [&str; 9] = [
    "cat", "centaur", "david", "dog", "gorilla", "horse", "michael", "victoria", "wolf",
];

#[derive(Debug, Serialize, Deserialize)]
struct PairResult {
    pose: String,
    c_xy: f64,
    mean_counted: f64,
    within_counted: f64,
    mean_forgiven: f64,
    within_forgiven: f64,
    flipped: bool,
    stable_share: f64,
    stable_sum: f64,
}

#[derive(Debug, Serialize, Deserialize)]
struct ClassResult {
    class: String,
    poses: usize,
    vertices_before: usize,
    vertices_after: usize,
    epsilon: f64,
    epsilon_per_pose: Vec<f64>,
    c_xy: f64,
    mean_counted: f64,
    within_counted: f64,
    mean_forgiven: f64,
    within_forgiven: f64,
    pairs: Vec<PairResult>,
    paper_epsilon: Option<f64>,
    paper_c_xy: Option<f64>,
}

/// Poses of each class in `dir`, pose 0 first, then by number.
fn discover(dir: &Path) -> Result<BTreeMap<String, Vec<(u32, PathBuf)>>> {
    let mut classes: BTreeMap<String, Vec<(u32, PathBuf)>> = BTreeMap::new();
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("{}: cannot list", dir.display()))?;
    for e in entries.flatten() {
        let p = e.path();
        let Some(stem) = p.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        if p.extension().is_none_or(|x| !x.eq_ignore_ascii_case("off")) {
            continue;
        }
        let class = stem.trim_end_matches(|c: char| c.is_ascii_digit());
        let Ok(pose) = stem[class.len()..].parse::<u32>() else {
            continue;
        };
        if CLASSES.contains(&class) {
            classes
                .entry(class.to_string())
                .or_default()
                .push((pose, p));
        }
    }
    for v in classes.values_mut() {
        v.sort();
    }
    classes.retain(|_, v| v.first().is_some_and(|(p, _)| *p == 0) && v.len() > 1);
    Ok(classes)
}

/// A decimated pose with its distances (cached by content, memory-mapped) and spectrum; true
/// when its matrix was computed now.
fn prepare(name: &str, mesh: TriMesh, cache: &Path, k: usize) -> Result<(Shape, bool)> {
    let key = isoscope::cache::mesh_key(&mesh);
    let shape = Shape::from_mesh(name, mesh);
    let computed = isoscope::cache::cached_distances(&shape, cache, name, key, &Unattended)
        .with_context(|| format!("distances of {name}"))?;
    shape.spectrum(k.min(shape.vertex_count()), &Unattended)?;
    Ok((shape, computed.is_some()))
}

/// Runs `isoscope reproduce`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    let start = Instant::now();
    let quiet = ctx.quiet || args.json;
    let classes = discover(&args.dir)?;
    if classes.is_empty() {
        return Err(UsageError(format!(
            "{}: no TOSCA class with pose 0 and another pose (cat0.off, cat1.off, …)",
            args.dir.display()
        ))
        .into());
    }
    for c in CLASSES {
        if !classes.contains_key(c) && !quiet {
            eprintln!("note: class {c} not in {}: skipped", args.dir.display());
        }
    }
    let cache = args
        .cache
        .clone()
        .unwrap_or_else(|| args.output.join("cache"));
    for dir in [&cache, &args.output] {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
    }
    let total_poses: usize = classes.values().map(Vec::len).sum();
    let pb = crate::progress::bar(total_poses, "poses", quiet);
    let (mut matrices, mut analysed, mut reused) = (0usize, 0usize, 0usize);
    let mut results = Vec::new();
    for (class, poses) in &classes {
        let loaded: Vec<TriMesh> = poses
            .iter()
            .map(|(_, p)| isoscope_mesh::load(p, &RepairOptions::default()).map(|m| m.mesh))
            .collect::<Result<_, _>>()?;
        let before = loaded[0].vertex_count();
        let target = args.vertices.unwrap_or(before * 12 / 100).max(100);
        let names: Vec<String> = poses.iter().map(|(p, _)| format!("{class}{p}")).collect();
        let refs: Vec<&TriMesh> = loaded.iter().collect();
        let decimated = isoscope_mesh::decimate_shared(&refs, &names, target)
            .with_context(|| format!("decimating {class}"))?;
        // A class whose decimated poses (by content), k and method are unchanged is read back
        // Keyed on the decimated meshes, k, both analyses' options and the code version.
        let key = {
            let options = serde_json::json!({
                "k": args.k,
                "correspond": CorrespondenceOptions::default(),
                "symmetry": SymmetryOptions::for_symmetry(),
            });
            let meshes: Vec<u64> = decimated
                .iter()
                .map(|d| isoscope::cache::mesh_key(&d.mesh))
                .collect();
            isoscope::cache::results_key(&options.to_string(), &meshes)
        };
        let class_cache = cache.join(format!("{class}-{key:016x}.json"));
        if let Some(r) = std::fs::read(&class_cache)
            .ok()
            .and_then(|b| serde_json::from_slice::<ClassResult>(&b).ok())
        {
            reused += r.poses;
            pb.inc(r.poses as u64);
            results.push(r);
            continue;
        }
        let mut prepared = Vec::new();
        for (name, d) in names.iter().zip(decimated) {
            let (pose, fresh) = prepare(name, d.mesh, &cache, args.k)?;
            matrices += fresh as usize;
            analysed += 1;
            prepared.push(pose);
            pb.inc(1);
        }
        let after = prepared[0].vertex_count();
        let k = args.k.min(after);
        // Table 1: ε of each pose's symmetry map; the symmetry maps also forgive flips below.
        let mut eps = Vec::new();
        let mut sym_maps = Vec::new();
        for p in &prepared {
            let s = isoscope::symmetry(p, k, SymmetryOptions::for_symmetry(), &Unattended)?;
            eps.push(s.epsilon);
            sym_maps.push(s.map);
        }
        // Tables 2 and 3: every pose against pose 0, identity ground truth (shared topology).
        let x = &prepared[0];
        let mut pairs = Vec::new();
        for (y, sym) in prepared.iter().zip(sym_maps).skip(1) {
            let c = isoscope::correspond(x, y, k, CorrespondenceOptions::default(), &Unattended)?;
            let truth = Truth::identity(y.vertex_count(), Some(sym));
            let e = isoscope::evaluate(y, &c.map, &truth, &Unattended)?;
            let forgiven = e.forgiven.as_ref().unwrap_or(&e.counted);
            let st = isoscope::stable(x, y, &c, k, None, &Unattended)?;
            pairs.push(PairResult {
                pose: y.name.clone(),
                c_xy: c.c_xy,
                mean_counted: e.counted.mean,
                within_counted: e.counted.within_quarter,
                mean_forgiven: forgiven.mean,
                within_forgiven: forgiven.within_quarter,
                flipped: forgiven.flipped,
                stable_share: st.share,
                stable_sum: st.sum,
            });
        }
        let mean = |f: &dyn Fn(&PairResult) -> f64| {
            pairs.iter().map(f).sum::<f64>() / pairs.len().max(1) as f64
        };
        let paper = PAPER.iter().find(|p| p.0 == class);
        let result = ClassResult {
            class: class.clone(),
            poses: prepared.len(),
            vertices_before: before,
            vertices_after: after,
            epsilon: eps.iter().sum::<f64>() / eps.len() as f64,
            epsilon_per_pose: eps,
            c_xy: mean(&|p| p.c_xy),
            mean_counted: mean(&|p| p.mean_counted),
            within_counted: mean(&|p| p.within_counted),
            mean_forgiven: mean(&|p| p.mean_forgiven),
            within_forgiven: mean(&|p| p.within_forgiven),
            pairs,
            paper_epsilon: paper.map(|p| p.1),
            paper_c_xy: paper.map(|p| p.2),
        };
        let bytes = serde_json::to_vec(&result)?;
        isoscope_mesh::io::atomic_write(&class_cache, |w| w.write_all(&bytes))?;
        results.push(result);
    }
    pb.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    #[derive(Serialize)]
    struct Out<'a> {
        classes: &'a [ClassResult],
        poses_analysed_now: usize,
        poses_from_cache: usize,
        distance_matrices_computed: usize,
        seconds: f64,
    }
    let json = serde_json::to_string_pretty(&Out {
        classes: &results,
        poses_analysed_now: analysed,
        distance_matrices_computed: matrices,
        poses_from_cache: reused,
        seconds,
    })?;
    isoscope_mesh::io::atomic_write(&args.output.join("results.json"), |w| {
        w.write_all(json.as_bytes())
    })?;
    if args.json {
        println!("{json}");
        return Ok(());
    }
    let paper = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v}"));
    println!(
        "TOSCA, {} classes, {total_poses} poses ({analysed} analysed now with {matrices} new distance matrices, {reused} from the cache), {seconds:.1} s",
        results.len()
    );
    println!(
        "\nTable 1 — self-symmetry bound ε (mean over the class's poses; ours: 95th percentile of the measure)"
    );
    println!("| class | vertices (before → after) | ε ours | ε paper |");
    println!("|---|---|---|---|");
    for r in &results {
        println!(
            "| {} | {} → {} | {:.4} | {} |",
            r.class,
            r.vertices_before,
            r.vertices_after,
            r.epsilon,
            paper(r.paper_epsilon)
        );
    }
    println!("\nTable 2 — average correspondence error C_XY (every pose against pose 0)");
    println!("| class | pairs | C_XY ours | C_XY paper |");
    println!("|---|---|---|---|");
    for r in &results {
        println!(
            "| {} | {} | {:.4} | {} |",
            r.class,
            r.pairs.len(),
            r.c_xy,
            paper(r.paper_c_xy)
        );
    }
    let all: Vec<&PairResult> = results.iter().flat_map(|r| &r.pairs).collect();
    let m = |f: &dyn Fn(&PairResult) -> f64| {
        all.iter().map(|p| f(p)).sum::<f64>() / all.len().max(1) as f64
    };
    println!(
        "\nTable 3 — mean geodesic error (÷ √area) and % of points within 0.25 ({} pairs)",
        all.len()
    );
    println!("| method | geodesic error | % correspondence |");
    println!("|---|---|---|");
    println!(
        "| isoscope, flips forgiven (by Y's symmetry map) | {:.3} | {:.1} |",
        m(&|p| p.mean_forgiven),
        100.0 * m(&|p| p.within_forgiven)
    );
    println!(
        "| isoscope, flips counted as errors | {:.3} | {:.1} |",
        m(&|p| p.mean_counted),
        100.0 * m(&|p| p.within_counted)
    );
    println!("| paper (proposed scheme) | 0.15 | ~94 |");
    println!("| Blended Intrinsic Maps (Kim et al. 2011) | 0.11 | ~95 |");
    println!("| BIM + functional maps | 0.06 | ~95 |");
    println!("\nwrote {}", args.output.join("results.json").display());
    Ok(())
}
