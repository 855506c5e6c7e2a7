//! The end of a run: the rows in list order, the aggregates (all, per half, per class, the
//! symmetry maps), `summary.json`, the plots and the HTML report — the same files whoever ran
//! the units.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::Result;
use crate::plots;
use crate::report;
use crate::results::{Aggregate, Row, by_class, by_half};
use crate::run::{Failure, Plan, Recorder};
use crate::split;

/// Seconds a run spent, for the report.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// Distance matrices computed now.
    pub distances: f64,
    /// Spectra computed now.
    pub spectra: f64,
    /// Maps and their evaluation (wall time).
    pub maps: f64,
}

/// What `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The pairs file.
    pub pairs_file: PathBuf,
    /// The ground truth (`vts` or `identity`).
    pub gt: String,
    /// Over every pair.
    pub all: Aggregate,
    /// Per class of the source shape.
    pub classes: BTreeMap<String, Aggregate>,
    /// The tuning and the report half of the split (docs/PROTOCOL.md), apart.
    pub halves: BTreeMap<String, Aggregate>,
    /// Over the symmetry maps.
    pub symmetry: Option<Aggregate>,
    /// The symmetry maps per class.
    pub symmetry_classes: Option<BTreeMap<String, Aggregate>>,
    /// Pairs computed by this run.
    pub computed_now: usize,
    /// Pairs whose rows an earlier run left.
    pub reused: usize,
    /// Units that failed (their pairs have no row; a rerun tries them again).
    pub failed: Vec<Failure>,
    /// Wall time of the run, s.
    pub seconds: f64,
    /// The rows, in list order (not written to summary.json: pairs.csv has them).
    #[serde(skip)]
    pub rows: Vec<Row>,
    /// The symmetry rows, by shape (not in summary.json: symmetry.csv has them).
    #[serde(skip)]
    pub symmetry_rows: Vec<Row>,
}

impl Summary {
    /// The summary as pretty JSON (summary.json's text).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary serialises")
    }
}

/// `folder/pairs.txt` from the pairs file's last two components: the benchmark's title.
pub fn title(pairs: &Path) -> String {
    let mut parts: Vec<String> = pairs
        .components()
        .rev()
        .take(2)
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    parts.reverse();
    parts.join("/")
}

fn curve(label: impl Into<String>, values: &[f64], dashed: bool) -> plots::Curve {
    plots::Curve {
        label: label.into(),
        values: values.to_vec(),
        dashed,
    }
}

impl Recorder {
    /// Writes `summary.json`, the plots and (with `report`) the HTML report; `jobs` is how many
    /// units ran at once (for the report).
    pub fn finish(
        self,
        plan: &Plan,
        timings: Timings,
        report: Option<&Path>,
        jobs: usize,
    ) -> Result<Summary> {
        let s = &plan.settings;
        let out = &s.output;
        let mut rows = self.rows;
        let mut sym_rows = self.symmetry_rows;
        // The list's order, whatever order the units finished in.
        let order = |a: &str, b: &str| {
            plan.list
                .iter()
                .position(|(x, y)| x == a && y == b)
                .unwrap_or(usize::MAX)
        };
        rows.sort_by_key(|r| order(&r.a, &r.b));
        sym_rows.sort_by(|x, y| x.a.cmp(&y.a));
        let (all, classes) = by_class(&rows);
        let halves = by_half(&rows, |r| split::pair_half(&r.a, &r.b));
        let (sym_all, sym_classes) = match sym_rows.is_empty() {
            true => (None, None),
            false => {
                let (all, classes) = by_class(&sym_rows);
                (Some(all), Some(classes))
            }
        };
        let title = title(&s.pairs);
        let mut curves = vec![
            curve("all pairs, flips forgiven", &all.curve_forgiven, false),
            curve("all pairs, flips counted", &all.curve_counted, true),
        ];
        if let Some(a) = &sym_all {
            curves.push(curve("symmetry maps", &a.curve_forgiven, false));
        }
        let svg_curves = plots::curves(
            &out.join("curves"),
            &format!("cumulative geodesic error — {title}"),
            &curves,
        )?;
        let class_curves: Vec<plots::Curve> = classes
            .iter()
            .flat_map(|(c, a)| {
                [
                    curve(format!("{c}, forgiven"), &a.curve_forgiven, false),
                    curve(format!("{c}, counted"), &a.curve_counted, true),
                ]
            })
            .collect();
        let svg_class_curves =
            plots::curves(&out.join("class_curves"), "per class", &class_curves)?;
        let bars: Vec<(String, f64, f64)> = classes
            .iter()
            .map(|(c, a)| (c.clone(), a.mean_counted, a.mean_forgiven))
            .collect();
        let svg_bars = plots::bars(&out.join("classes"), "mean geodesic error per class", &bars)?;
        let seconds = plan.started.elapsed().as_secs_f64();
        let summary = Summary {
            pairs_file: s.pairs.clone(),
            gt: s.gt.name().to_string(),
            all,
            classes,
            halves,
            symmetry: sym_all,
            symmetry_classes: sym_classes,
            computed_now: self.computed,
            reused: plan.list.len() - plan.todo.len(),
            failed: self.failures,
            seconds,
            rows,
            symmetry_rows: sym_rows,
        };
        let json = summary.to_json();
        isoscope_mesh::io::atomic_write(&out.join("summary.json"), |w| {
            w.write_all(json.as_bytes())
        })?;
        if let Some(path) = report {
            let r = report::Report {
                title: title.clone(),
                settings: vec![
                    ("pairs".into(), title.clone()),
                    ("data".into(), plan.data.display().to_string()),
                    ("ground truth".into(), s.gt.name().into()),
                    ("eigenpairs per shape".into(), s.k.to_string()),
                    ("parallel pairs".into(), jobs.to_string()),
                    (
                        "correspondence options".into(),
                        format!("{:?}", s.options.correspond),
                    ),
                ],
                timings: vec![
                    ("distance matrices computed now".into(), timings.distances),
                    ("spectra".into(), timings.spectra),
                    ("maps and evaluation".into(), timings.maps),
                    ("total".into(), seconds),
                ],
                rows: &summary.rows,
                all: &summary.all,
                classes: &summary.classes,
                symmetry: summary
                    .symmetry
                    .as_ref()
                    .zip(summary.symmetry_classes.as_ref())
                    .map(|(a, c)| (&summary.symmetry_rows[..], a, c)),
                plots: vec![
                    (
                        "Cumulative geodesic error over all pairs (solid: flips forgiven, dashed: counted).".into(),
                        svg_curves,
                    ),
                    ("Per class.".into(), svg_class_curves),
                    ("Mean geodesic error per class.".into(), svg_bars),
                ],
            };
            let html = report::html(&r);
            isoscope_mesh::io::atomic_write(path, |w| w.write_all(html.as_bytes()))?;
        }
        Ok(summary)
    }
}
