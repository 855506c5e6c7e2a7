//! `isoscope benchmark`: the correspondence (and with `--symmetry` the symmetry map) of every
//! pair in a BCICP-style pair list, evaluated with the standard protocol, in parallel and
//! resumable; per-pair CSV, summary JSON, plots (SVG and PNG), an optional HTML report.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope_benchmark::results::{Aggregate, STABLE_HEADINGS};
use isoscope_benchmark::run::{pair_name, symmetry_name};
use isoscope_benchmark::{
    GroundTruth, Job, Loaded, Options, Plan, Recorder, Row, Settings, Timings,
};
use rayon::prelude::*;

use super::{Context, UsageError};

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
    /// Run the units as Ray tasks instead (`python3 -m isoscope.cluster`, or $ISOSCOPE_PYTHON):
    /// `local` for a Ray on this machine, or a cluster's address (`auto`, `ray://HOST:10001`).
    #[arg(long, value_name = "ADDRESS")]
    cluster: Option<String>,
}

/// `isoscope benchmark --cluster`: the same run through the Python package's Ray driver, which
/// writes the same files; its exit status is this command's.
fn run_on_cluster(args: &Args, address: &str) -> Result<()> {
    let python = std::env::var_os("ISOSCOPE_PYTHON").unwrap_or_else(|| "python3".into());
    let mut cmd = std::process::Command::new(&python);
    cmd.args(["-m", "isoscope.cluster", "benchmark"])
        .arg(&args.pairs)
        .arg("-o")
        .arg(&args.output)
        .args([
            "--gt",
            &args.gt,
            "--half",
            &args.half,
            "-k",
            &args.k.to_string(),
        ]);
    let paths = [
        ("--data", &args.data),
        ("--config", &args.config),
        ("--cache", &args.cache),
        ("--report", &args.report),
    ];
    for (flag, path) in paths {
        if let Some(p) = path {
            cmd.arg(flag).arg(p);
        }
    }
    if args.symmetry {
        cmd.arg("--symmetry");
    }
    if args.json {
        cmd.arg("--json");
    }
    if address != "local" {
        cmd.args(["--address", address]);
    }
    let status = cmd.status().with_context(|| {
        format!(
            "--cluster: cannot start {} (the Python package with Ray: pip install \"./python[cluster]\"; $ISOSCOPE_PYTHON names the interpreter)",
            python.to_string_lossy()
        )
    })?;
    match status.code() {
        Some(0) => Ok(()),
        Some(2) => {
            Err(UsageError("--cluster: the cluster run refused its input (above)".into()).into())
        }
        _ => Err(anyhow::anyhow!(
            "--cluster: the cluster run failed ({status})"
        )),
    }
}

/// Each shape's D_g and spectrum (from the cache, or computed into it), one shape at a time
/// (each uses every thread); a shape that fails is recorded, and so are the pairs that need it.
fn prepare(
    plan: &Plan,
    job: &Job,
    quiet: bool,
) -> (HashMap<String, Loaded>, HashMap<String, String>, Timings) {
    let mut timings = Timings::default();
    let (mut shapes, mut failed) = (HashMap::new(), HashMap::new());
    let pb = crate::progress::bar(plan.shapes.len(), "shapes", quiet);
    for name in &plan.shapes {
        match job.shape(name) {
            Ok((shape, t)) => {
                timings.distances += t.distances.unwrap_or(0.0);
                timings.spectra += t.spectrum.unwrap_or(0.0);
                shapes.insert(name.clone(), shape);
            }
            Err(e) => {
                tracing::error!("shape {name}: {e}");
                failed.insert(name.clone(), e.to_string());
            }
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    (shapes, failed, timings)
}

/// Runs `work` on every item, `jobs` at a time, handing each result to `record` as it finishes.
fn run_all<T: Sync>(
    items: &[T],
    jobs: usize,
    what: &str,
    quiet: bool,
    work: impl Fn(&T) -> std::result::Result<Row, String> + Sync,
    record: impl Fn(&T, std::result::Result<Row, String>) -> Result<()> + Sync,
) -> Result<()> {
    let pb = crate::progress::bar(items.len(), what, quiet);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .context("thread pool")?;
    pool.install(|| {
        items.par_iter().try_for_each(|item| -> Result<()> {
            record(item, work(item))?;
            pb.inc(1);
            Ok(())
        })
    })?;
    pb.finish_and_clear();
    Ok(())
}

/// Runs `isoscope benchmark`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    if let Some(address) = &args.cluster {
        return run_on_cluster(&args, address);
    }
    let quiet = ctx.quiet || args.json;
    let options: Options = super::read_config(args.config.as_deref())?;
    let settings = Settings {
        pairs: args.pairs.clone(),
        data: args.data.clone(),
        output: args.output.clone(),
        cache: args.cache.clone(),
        gt: GroundTruth::parse(&args.gt)?,
        symmetry: args.symmetry,
        k: args.k,
        half: args.half.clone(),
        options,
    };
    let plan = Plan::new(settings)?;
    let job = plan.job();
    let recorder = Mutex::new(plan.recorder()?);
    let (shapes, failed, mut timings) = prepare(&plan, &job, quiet);
    let lookup = |name: &str| {
        shapes
            .get(name)
            .ok_or_else(|| format!("shape {name}: {}", failed[name]))
    };
    let jobs = args.jobs.unwrap_or_else(rayon::current_num_threads);
    let t = Instant::now();
    let lock = || recorder.lock().unwrap_or_else(|p| p.into_inner());
    run_all(
        &plan.todo,
        jobs,
        "pairs",
        quiet,
        |(a, b)| {
            let (x, y) = (lookup(a)?, lookup(b)?);
            job.pair_with(a, b, x, y).map_err(|e| e.to_string())
        },
        |(a, b), result| match result {
            Ok(row) => Ok(lock().pair(row)?),
            Err(e) => {
                lock().failure(pair_name(a, b), e);
                Ok(())
            }
        },
    )?;
    run_all(
        &plan.symmetry_todo,
        jobs,
        "symmetry",
        quiet,
        |a| job.symmetry_with(a, lookup(a)?).map_err(|e| e.to_string()),
        |a, result| match result {
            Ok(row) => Ok(lock().symmetry(row)?),
            Err(e) => {
                lock().failure(symmetry_name(a), e);
                Ok(())
            }
        },
    )?;
    timings.maps = t.elapsed().as_secs_f64();
    let recorder: Recorder = recorder.into_inner().unwrap_or_else(|p| p.into_inner());
    let summary = recorder.finish(&plan, timings, args.report.as_deref(), jobs)?;
    let failures = failure_error(&summary.failed, plan.todo.len() + plan.symmetry_todo.len());
    if args.json {
        println!("{}", summary.to_json());
        return failures;
    }
    print_tables(&args, &plan, &summary);
    failures
}

/// An error naming the units that failed (after every other unit ran and the summary was
/// written), or Ok when none did.
fn failure_error(failed: &[isoscope_benchmark::Failure], of: usize) -> Result<()> {
    match failed.first() {
        None => Ok(()),
        Some(f) => Err(anyhow::anyhow!(
            "{} of {of} maps failed (listed in summary.json; a rerun tries them again), the first: {}: {}",
            failed.len(),
            f.what,
            f.error
        )),
    }
}

/// The human tables on stdout.
fn print_tables(args: &Args, plan: &Plan, summary: &isoscope_benchmark::Summary) {
    let title = isoscope_benchmark::summary::title(&args.pairs);
    let (all, halves, classes) = (&summary.all, &summary.halves, &summary.classes);
    let pairs_csv = args.output.join("pairs.csv");
    println!(
        "{title}: {} pairs ({} computed now, {} from {}), {:.1} s",
        plan.list.len(),
        summary.computed_now,
        summary.reused,
        pairs_csv.display(),
        summary.seconds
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
    line("all", all);
    for (h, a) in halves {
        line(&format!("{h} half"), a);
    }
    for (c, a) in classes {
        line(c, a);
    }
    if all.stable.is_some() {
        println!("\n{}", stable_table(all, halves, classes));
    }
    if let (Some(all), Some(classes)) = (&summary.symmetry, &summary.symmetry_classes) {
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
