//! `isoscope benchmark`: the correspondence (and with `--symmetry` the symmetry map) of every
//! pair in a BCICP-style pair list, evaluated with the standard protocol, in parallel and
//! resumable; per-pair CSV, summary JSON, plots (SVG and PNG), an optional HTML report.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope::{CorrespondenceOptions, Shape, SymmetryOptions, Truth, Unattended};
use isoscope_mesh::RepairOptions;
use isoscope_mesh::io::read_ids;
use rayon::prelude::*;
use serde::Serialize;

use super::{Context, UsageError};
use crate::benchmark::results::{
    Aggregate, Appender, Row, STABLE_HEADINGS, Stable, by_class, by_half, read_rows,
};
use crate::benchmark::{pairs, plots, report, split};

/// Arguments of `isoscope benchmark`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Pairs of shape names, two per line (BCICP `test_pairs.txt`).
    pairs: PathBuf,
    /// Folder of the meshes (`NAME.off|ply|obj|glb`) and of `corres/NAME.vts` (default: the
    /// pairs file's folder).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Ground truth: `vts` (`corres/A.vts` ↔ `corres/B.vts`, flips from `corres/B.sym.vts`)
    /// or `identity` (same vertex numbering).
    #[arg(long, default_value = "vts", value_parser = ["vts", "identity"])]
    gt: String,
    /// Also evaluate each shape's symmetry map against `corres/NAME.sym.vts`.
    #[arg(long)]
    symmetry: bool,
    /// Output folder: pairs.csv, symmetry.csv, summary.json, plots.
    #[arg(short, long)]
    output: PathBuf,
    /// Folder of cached distance matrices (default OUTPUT/cache), keyed by mesh content.
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Pairs evaluated at once (default: the number of threads).
    #[arg(long)]
    jobs: Option<usize>,
    /// Eigenpairs per shape.
    #[arg(short, default_value_t = 20)]
    k: usize,
    /// Also write one self-contained HTML report here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Only the pairs (and shapes) of one half of the fixed split (docs/PROTOCOL.md): `tuning`
    /// (FAUST tr_reg_000–024, TOSCA cat and horse), `report` (the rest), or `all`.
    #[arg(long, default_value = "all", value_parser = ["all", "tuning", "report"])]
    half: String,
    /// Options as JSON: `{"correspond": {…}, "symmetry": {…}}`, each any subset of that
    /// analysis's options (`isoscope correspond --print-config` shows them); unknown fields are
    /// refused.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// The options of both analyses a benchmark runs (`--config`).
#[derive(Serialize, serde::Deserialize, Default, Debug, Clone, Copy)]
#[serde(default, deny_unknown_fields)]
struct Options {
    correspond: CorrespondenceOptions,
    symmetry: SymmetryOptions,
}

#[derive(Serialize)]
struct Summary<'a> {
    pairs_file: &'a Path,
    gt: &'a str,
    all: &'a Aggregate,
    classes: &'a std::collections::BTreeMap<String, Aggregate>,
    /// The tuning and the report half of the split (docs/PROTOCOL.md), apart.
    halves: &'a std::collections::BTreeMap<String, Aggregate>,
    symmetry: Option<&'a Aggregate>,
    symmetry_classes: Option<&'a std::collections::BTreeMap<String, Aggregate>>,
    computed_now: usize,
    reused: usize,
    seconds: f64,
}

fn gt_file(data: &Path, name: &str, ext: &str) -> PathBuf {
    data.join("corres").join(format!("{name}.{ext}"))
}

/// Distances (cached under the file's content hash in `contents`, memory-mapped) and spectrum
/// of each shape in `names`; also the seconds spent on distances and on spectra. A shape that
/// `decimated` says is analysed on decimations only gets neither (its analyses never read them).
fn prepare(
    names: &[String],
    contents: &BTreeMap<String, u64>,
    (data, cache_dir): (&Path, &Path),
    k: usize,
    decimated: &dyn Fn(usize) -> bool,
    quiet: bool,
) -> Result<(HashMap<String, Shape>, f64, f64)> {
    let (mut t_dist, mut t_eig) = (0.0, 0.0);
    let mut out = HashMap::new();
    let pb = crate::progress::bar(names.len(), "shapes", quiet);
    for name in names {
        let path = pairs::mesh_path(data, name)?;
        let shape = Shape::load(&path, &RepairOptions::default())?;
        if decimated(shape.vertex_count()) {
            out.insert(name.clone(), shape);
            pb.inc(1);
            continue;
        }
        let t = Instant::now();
        let distances =
            isoscope::cache::cached_distances(&shape, cache_dir, name, contents[name], &Unattended)
                .with_context(|| format!("distances of {}", path.display()))?
                .unwrap_or(0.0);
        shape.spectrum(k.min(shape.vertex_count()), &Unattended)?;
        t_dist += distances;
        t_eig += t.elapsed().as_secs_f64() - distances;
        out.insert(name.clone(), shape);
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok((out, t_dist, t_eig))
}

/// The ground truth of the pair `a` → `b`: the identity, or the listed points with their true
/// and (where `corres/b.sym.vts` exists) mirrored images.
fn truth_of(a: &str, b: &str, x: &Shape, y: &Shape, data: &Path, gt: &str) -> Result<Truth> {
    let (nx, ny) = (x.vertex_count(), y.vertex_count());
    if gt == "identity" {
        if nx != ny {
            return Err(
                UsageError(format!("--gt identity: {a} has {nx} vertices and {b} {ny}")).into(),
            );
        }
        return Ok(Truth::identity(nx, None));
    }
    let points = read_ids(&gt_file(data, a, "vts"), nx, None, true)?;
    let targets = read_ids(&gt_file(data, b, "vts"), ny, Some(points.len()), true)?;
    let sym = gt_file(data, b, "sym.vts");
    let flipped = sym
        .is_file()
        .then(|| read_ids(&sym, ny, Some(points.len()), true))
        .transpose()?;
    Ok(Truth {
        points,
        targets,
        flipped,
    })
}

/// The correspondence of one pair, evaluated.
fn run_pair(
    a: &str,
    b: &str,
    shapes: &HashMap<String, Shape>,
    data: &Path,
    k: usize,
    gt: &str,
    options: &Options,
) -> Result<Row> {
    let t = Instant::now();
    let (x, y) = (&shapes[a], &shapes[b]);
    let k = k.min(x.vertex_count()).min(y.vertex_count());
    let (c, multires) = isoscope::correspond_detailed(x, y, k, options.correspond, &Unattended)?;
    let truth = truth_of(a, b, x, y, data, gt)?;
    // Stable regions validated against the truth on full matrices only (the validation reads
    // local distances at every truth point); on decimations the row leaves them empty.
    let stable = match &multires {
        None => {
            let stable = isoscope::stable(x, y, &c, k, None, &Unattended)?;
            let valid = isoscope::validate_stable(x, y, &c, &stable, &truth, &Unattended)?;
            Some(Stable {
                share: stable.share,
                distorted: valid.distorted,
                auc_stability: valid.auc_stability,
                auc_local_distortion: valid.auc_local_distortion,
                precision: valid.precision,
                recall: valid.recall,
            })
        }
        Some(_) => None,
    };
    let e = isoscope::evaluate(y, &c.map, &truth, &Unattended)?;
    let forgiven = e.forgiven.as_ref().unwrap_or(&e.counted);
    Ok(Row {
        a: a.into(),
        b: b.into(),
        class: pairs::class_of(a),
        points: e.counted.per_point.len(),
        mean_counted: e.counted.mean,
        within_counted: e.counted.within_quarter,
        mean_forgiven: forgiven.mean,
        within_forgiven: forgiven.within_quarter,
        flipped: forgiven.flipped,
        c_xy: c.c_xy,
        distortion: c.distortion,
        seconds: t.elapsed().as_secs_f64(),
        curve_counted: e.counted.curve.iter().map(|p| p.1).collect(),
        curve_forgiven: forgiven.curve.iter().map(|p| p.1).collect(),
        epsilon: None,
        stable,
    })
}

/// The symmetry map of one shape against `corres/NAME.vts` ↔ `corres/NAME.sym.vts`.
fn run_symmetry(
    a: &str,
    shapes: &HashMap<String, Shape>,
    data: &Path,
    k: usize,
    options: &Options,
) -> Result<Row> {
    let t = Instant::now();
    let x = &shapes[a];
    let n = x.vertex_count();
    let s = isoscope::symmetry(x, k.min(n), options.symmetry, &Unattended)?;
    let points = read_ids(&gt_file(data, a, "vts"), n, None, true)?;
    let targets = read_ids(&gt_file(data, a, "sym.vts"), n, Some(points.len()), true)?;
    let truth = Truth {
        points,
        targets,
        flipped: None,
    };
    let e = isoscope::evaluate(x, &s.map, &truth, &Unattended)?.counted;
    let curve: Vec<f64> = e.curve.iter().map(|p| p.1).collect();
    Ok(Row {
        a: a.into(),
        b: String::new(),
        class: pairs::class_of(a),
        points: e.per_point.len(),
        mean_counted: e.mean,
        within_counted: e.within_quarter,
        mean_forgiven: e.mean,
        within_forgiven: e.within_quarter,
        flipped: false,
        c_xy: 0.0,
        distortion: s.distortion,
        seconds: t.elapsed().as_secs_f64(),
        curve_counted: curve.clone(),
        curve_forgiven: curve,
        epsilon: Some(s.epsilon),
        stable: None,
    })
}

/// Runs `work` on every item not done yet, in parallel, appending each row as it finishes.
fn run_all<T: Sync>(
    items: &[T],
    jobs: usize,
    what: &str,
    quiet: bool,
    csv: &mut Appender,
    work: impl Fn(&T) -> Result<Row> + Sync,
) -> Result<Vec<Row>> {
    let pb = crate::progress::bar(items.len(), what, quiet);
    let sink = Mutex::new((csv, Vec::new()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .context("thread pool")?;
    pool.install(|| {
        items.par_iter().try_for_each(|item| -> Result<()> {
            let row = work(item)?;
            let mut s = sink.lock().unwrap_or_else(|p| p.into_inner());
            s.0.push(&row)?;
            s.1.push(row);
            pb.inc(1);
            Ok(())
        })
    })?;
    pb.finish_and_clear();
    Ok(sink.into_inner().unwrap_or_else(|p| p.into_inner()).1)
}

/// What decides a benchmark's rows: the code version, the settings (k, the ground truth, both
/// analyses' options) and each mesh's content. Stored beside the rows (`run-key.json`): a rerun
/// keeps only the rows whose key still holds and recomputes the others.
#[derive(Serialize, serde::Deserialize, PartialEq, Debug)]
struct RunKey {
    code: String,
    settings: serde_json::Value,
    meshes: std::collections::BTreeMap<String, String>,
}

impl RunKey {
    fn new(args: &Args, options: &Options, contents: &BTreeMap<String, u64>) -> Self {
        let settings = serde_json::json!({
            "k": args.k,
            "gt": args.gt,
            "correspond": options.correspond,
            "symmetry": options.symmetry,
        });
        let meshes = contents
            .iter()
            .map(|(n, key)| (n.clone(), format!("{key:016x}")))
            .collect();
        RunKey {
            code: isoscope::cache::code_version::ANALYSES.to_string(),
            settings,
            meshes,
        }
    }

    /// Drops the rows that other code, settings or mesh contents produced (with a warning), then
    /// records this key, merged with the meshes of earlier runs whose rows are kept.
    fn keep_valid(
        &self,
        out: &Path,
        rows: &mut Vec<Row>,
        sym: &mut Vec<Row>,
        quiet: bool,
    ) -> Result<()> {
        let path = out.join("run-key.json");
        let old: Option<RunKey> = std::fs::read(&path)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        let before = rows.len() + sym.len();
        let mut merged = self.meshes.clone();
        match &old {
            Some(o) if o.code == self.code && o.settings == self.settings => {
                let same =
                    |n: &str| o.meshes.contains_key(n) && o.meshes.get(n) == self.meshes.get(n);
                rows.retain(|r| same(&r.a) && same(&r.b));
                sym.retain(|r| same(&r.a));
                for (n, h) in &o.meshes {
                    merged.entry(n.clone()).or_insert_with(|| h.clone());
                }
            }
            _ => {
                rows.clear();
                sym.clear();
            }
        }
        let dropped = before - rows.len() - sym.len();
        if dropped > 0 && !quiet {
            let why = match &old {
                None => "no run-key.json (an older isoscope)",
                Some(o) if o.code != self.code => "the code changed",
                Some(o) if o.settings != self.settings => "the settings changed",
                Some(_) => "their meshes changed",
            };
            tracing::warn!(
                "{}: {dropped} earlier rows recomputed ({why})",
                out.display()
            );
        }
        let key = RunKey {
            code: self.code.clone(),
            settings: self.settings.clone(),
            meshes: merged,
        };
        let json = serde_json::to_string_pretty(&key)?;
        isoscope_mesh::io::atomic_write(&path, |w| writeln!(w, "{json}"))?;
        Ok(())
    }
}

/// Runs `isoscope benchmark`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    let start = Instant::now();
    let quiet = ctx.quiet || args.json;
    let mut list = pairs::read_pairs(&args.pairs)?;
    if args.half != "all" {
        list.retain(|(a, b)| split::pair_half(a, b).name() == args.half);
        if list.is_empty() {
            return Err(UsageError(format!(
                "{}: no pairs in the {} half",
                args.pairs.display(),
                args.half
            ))
            .into());
        }
    }
    let data = args
        .data
        .clone()
        .or_else(|| args.pairs.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."));
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create", args.output.display()))?;
    let cache_dir = args
        .cache
        .clone()
        .unwrap_or_else(|| args.output.join("cache"));
    std::fs::create_dir_all(&cache_dir)
        .with_context(|| format!("{}: cannot create", cache_dir.display()))?;
    // Check every input up front: a missing mesh or ground-truth file fails before any work.
    let mut names: Vec<String> = list
        .iter()
        .flat_map(|(a, b)| [a.clone(), b.clone()])
        .collect();
    names.sort();
    names.dedup();
    for n in &names {
        pairs::mesh_path(&data, n)?;
        if args.gt == "vts" || args.symmetry {
            let f = gt_file(&data, n, "vts");
            if !f.is_file() {
                return Err(UsageError(format!("{}: ground truth missing", f.display())).into());
            }
        }
        if args.symmetry && !gt_file(&data, n, "sym.vts").is_file() {
            return Err(UsageError(format!(
                "{}: symmetric ground truth missing",
                gt_file(&data, n, "sym.vts").display()
            ))
            .into());
        }
    }
    let pairs_csv = args.output.join("pairs.csv");
    let mut rows = read_rows(&pairs_csv)?;
    rows.retain(|r| list.iter().any(|(a, b)| *a == r.a && *b == r.b));
    let sym_csv = args.output.join("symmetry.csv");
    let mut sym_rows = if args.symmetry {
        read_rows(&sym_csv)?
    } else {
        Vec::new()
    };
    let options: Options = super::read_config(args.config.as_deref())?;
    // Each mesh file's content hash, read once: the run key's and the matrix cache's.
    let contents: BTreeMap<String, u64> = names
        .iter()
        .map(|n| {
            Ok((
                n.clone(),
                isoscope::cache::file_key(&pairs::mesh_path(&data, n)?)?,
            ))
        })
        .collect::<Result<_>>()?;
    let key = RunKey::new(&args, &options, &contents);
    key.keep_valid(&args.output, &mut rows, &mut sym_rows, quiet)?;
    let todo: Vec<(String, String)> = list
        .iter()
        .filter(|(a, b)| !rows.iter().any(|r| r.a == *a && r.b == *b))
        .cloned()
        .collect();
    let sym_todo: Vec<String> = if args.symmetry {
        names
            .iter()
            .filter(|n| !sym_rows.iter().any(|r| &r.a == *n))
            .cloned()
            .collect()
    } else {
        Vec::new()
    };
    let mut needed: Vec<String> = todo
        .iter()
        .flat_map(|(a, b)| [a.clone(), b.clone()])
        .chain(sym_todo.iter().cloned())
        .collect();
    needed.sort();
    needed.dedup();
    // A shape every analysis of the run takes on a decimation needs no matrix of its own.
    let decimated = |n: usize| {
        options.correspond.multiresolution.decimates(n)
            && (!args.symmetry || options.symmetry.multiresolution.decimates(n))
    };
    let (shapes, t_dist, t_eig) = prepare(
        &needed,
        &contents,
        (&data, &cache_dir),
        args.k,
        &decimated,
        quiet,
    )?;
    let jobs = args.jobs.unwrap_or_else(rayon::current_num_threads);
    let t = Instant::now();
    let mut csv = Appender::open(&pairs_csv, &rows)?;
    let computed = todo.len();
    rows.extend(run_all(&todo, jobs, "pairs", quiet, &mut csv, |(a, b)| {
        run_pair(a, b, &shapes, &data, args.k, &args.gt, &options)
            .with_context(|| format!("pair {a} → {b}"))
    })?);
    if args.symmetry {
        let mut csv = Appender::open(&sym_csv, &sym_rows)?;
        sym_rows.extend(run_all(
            &sym_todo,
            jobs,
            "symmetry",
            quiet,
            &mut csv,
            |a| {
                run_symmetry(a, &shapes, &data, args.k, &options)
                    .with_context(|| format!("symmetry of {a}"))
            },
        )?);
    }
    let t_pairs = t.elapsed().as_secs_f64();
    // The list's order, whatever order the threads finished in.
    let order = |a: &str, b: &str| {
        list.iter()
            .position(|(x, y)| x == a && y == b)
            .unwrap_or(usize::MAX)
    };
    rows.sort_by_key(|r| order(&r.a, &r.b));
    sym_rows.sort_by(|x, y| x.a.cmp(&y.a));
    let (all, classes) = by_class(&rows);
    let halves = by_half(&rows, |r| split::pair_half(&r.a, &r.b));
    let (sym_all, sym_classes) = if sym_rows.is_empty() {
        (None, None)
    } else {
        let (all, classes) = by_class(&sym_rows);
        (Some(all), Some(classes))
    };
    // Plots.
    let mut curves = vec![
        plots::Curve {
            label: "all pairs, flips forgiven".into(),
            values: all.curve_forgiven.clone(),
            dashed: false,
        },
        plots::Curve {
            label: "all pairs, flips counted".into(),
            values: all.curve_counted.clone(),
            dashed: true,
        },
    ];
    if let Some(s) = &sym_all {
        curves.push(plots::Curve {
            label: "symmetry maps".into(),
            values: s.curve_forgiven.clone(),
            dashed: false,
        });
    }
    // The pairs file with its folder (`tosca/test_pairs.txt`) names the benchmark.
    let title = {
        let mut parts: Vec<String> = args
            .pairs
            .components()
            .rev()
            .take(2)
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        parts.reverse();
        parts.join("/")
    };
    let svg_curves = plots::curves(
        &args.output.join("curves"),
        &format!("cumulative geodesic error — {title}"),
        &curves,
    )?;
    let class_curves: Vec<plots::Curve> = classes
        .iter()
        .flat_map(|(c, a)| {
            [
                plots::Curve {
                    label: format!("{c}, forgiven"),
                    values: a.curve_forgiven.clone(),
                    dashed: false,
                },
                plots::Curve {
                    label: format!("{c}, counted"),
                    values: a.curve_counted.clone(),
                    dashed: true,
                },
            ]
        })
        .collect();
    let svg_class_curves = plots::curves(
        &args.output.join("class_curves"),
        "per class",
        &class_curves,
    )?;
    let bars: Vec<(String, f64, f64)> = classes
        .iter()
        .map(|(c, a)| (c.clone(), a.mean_counted, a.mean_forgiven))
        .collect();
    let svg_bars = plots::bars(
        &args.output.join("classes"),
        "mean geodesic error per class",
        &bars,
    )?;
    let seconds = start.elapsed().as_secs_f64();
    let summary = Summary {
        pairs_file: &args.pairs,
        gt: &args.gt,
        all: &all,
        classes: &classes,
        halves: &halves,
        symmetry: sym_all.as_ref(),
        symmetry_classes: sym_classes.as_ref(),
        computed_now: computed,
        reused: list.len() - computed,
        seconds,
    };
    let json = serde_json::to_string_pretty(&summary)?;
    isoscope_mesh::io::atomic_write(&args.output.join("summary.json"), |w| {
        w.write_all(json.as_bytes())
    })?;
    if let Some(path) = &args.report {
        let r = report::Report {
            title: title.clone(),
            settings: vec![
                ("pairs".into(), title.clone()),
                ("data".into(), data.display().to_string()),
                ("ground truth".into(), args.gt.clone()),
                ("eigenpairs per shape".into(), args.k.to_string()),
                ("parallel pairs".into(), jobs.to_string()),
                ("correspondence options".into(), format!("{:?}", options.correspond)),
            ],
            timings: vec![
                ("distance matrices computed now".into(), t_dist),
                ("spectra".into(), t_eig),
                ("maps and evaluation".into(), t_pairs),
                ("total".into(), seconds),
            ],
            rows: &rows,
            all: &all,
            classes: &classes,
            symmetry: sym_all
                .as_ref()
                .zip(sym_classes.as_ref())
                .map(|(a, c)| (&sym_rows[..], a, c)),
            plots: vec![
                ("Cumulative geodesic error over all pairs (solid: flips forgiven, dashed: counted).".into(), svg_curves),
                ("Per class.".into(), svg_class_curves),
                ("Mean geodesic error per class.".into(), svg_bars),
            ],
        };
        let html = report::html(&r);
        isoscope_mesh::io::atomic_write(path, |w| w.write_all(html.as_bytes()))?;
    }
    if args.json {
        println!("{json}");
        return Ok(());
    }
    println!(
        "{title}: {} pairs ({computed} computed now, {} from {}), {seconds:.1} s",
        list.len(),
        list.len() - computed,
        pairs_csv.display()
    );
    println!(
        "| | maps | mean error (flips counted) | ≤ 0.25 | flips | mean error (flips forgiven) | ≤ 0.25 | s / pair (median) | C_XY |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let line = |name: &str, a: &Aggregate| {
        println!(
            "| {name} | {} | {:.4} | {:.1} % | {} | {:.4} | {:.1} % | {:.2} | {:.3} |",
            a.maps,
            a.mean_counted,
            a.within_counted * 100.0,
            a.flips,
            a.mean_forgiven,
            a.within_forgiven * 100.0,
            a.seconds_median,
            a.c_xy
        )
    };
    line("all", &all);
    for (h, a) in &halves {
        line(&format!("{h} half"), a);
    }
    for (c, a) in &classes {
        line(c, a);
    }
    if all.stable.is_some() {
        println!("\n{}", stable_table(&all, &halves, &classes));
    }
    if let (Some(all), Some(classes)) = (&sym_all, &sym_classes) {
        println!("\n| symmetry maps | shapes | mean error | ≤ 0.25 | mean ε |");
        println!("|---|---|---|---|---|");
        let line = |name: &str, a: &Aggregate| {
            println!(
                "| {name} | {} | {:.4} | {:.1} % | {} |",
                a.maps,
                a.mean_forgiven,
                a.within_forgiven * 100.0,
                a.epsilon.map_or_else(|| "–".into(), |e| format!("{e:.4}"))
            )
        };
        line("all", all);
        for (c, a) in classes {
            line(c, a);
        }
    }
    println!(
        "wrote {}/pairs.csv, summary.json, curves.svg|png, class_curves.svg|png, classes.svg|png",
        args.output.display()
    );
    Ok(())
}

/// The stable-region table (Markdown): S_XY's share and its validation against the truth, over
/// all maps, per half and per class.
fn stable_table(
    all: &Aggregate,
    halves: &std::collections::BTreeMap<String, Aggregate>,
    classes: &std::collections::BTreeMap<String, Aggregate>,
) -> String {
    let mut t = format!(
        "| stable regions | {} |\n|---|{}\n",
        STABLE_HEADINGS.join(" | "),
        "---|".repeat(STABLE_HEADINGS.len())
    );
    let rows = std::iter::once(("all".to_string(), all))
        .chain(halves.iter().map(|(h, a)| (format!("{h} half"), a)))
        .chain(classes.iter().map(|(c, a)| (c.clone(), a)));
    for (name, a) in rows {
        if let Some(cells) = a.stable_cells() {
            t.push_str(&format!("| {name} | {} |\n", cells.join(" | ")));
        }
    }
    t.trim_end().to_string()
}
