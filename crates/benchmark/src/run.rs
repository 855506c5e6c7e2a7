//! A run's plan and its record: what the list asks, what an earlier run in the same output
//! folder already did (kept when its [`RunKey`] still holds), what is left; then each row
//! appended to the CSV as it comes, and the failures.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use isoscope::{CorrespondenceOptions, SymmetryOptions};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::pairs;
use crate::results::{Appender, Row, read_rows};
use crate::split;
use crate::units::{Job, gt_file};

/// The ground truth a pair is evaluated against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GroundTruth {
    /// `corres/A.vts` ↔ `corres/B.vts`, flips from `corres/B.sym.vts`.
    Vts,
    /// The same vertex numbering on both shapes.
    Identity,
}

impl GroundTruth {
    /// `vts` or `identity`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "vts" => Ok(GroundTruth::Vts),
            "identity" => Ok(GroundTruth::Identity),
            _ => Err(Error::Usage(format!(
                "ground truth {s:?}: expected \"vts\" or \"identity\""
            ))),
        }
    }

    /// Its name, as the command line writes it.
    pub fn name(self) -> &'static str {
        match self {
            GroundTruth::Vts => "vts",
            GroundTruth::Identity => "identity",
        }
    }
}

/// The options of both analyses a benchmark runs (`--config`).
#[derive(Serialize, Deserialize, Default, Debug, Clone, Copy, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct Options {
    /// The correspondence's.
    pub correspond: CorrespondenceOptions,
    /// The symmetry map's.
    pub symmetry: SymmetryOptions,
}

impl Options {
    /// Options from JSON (any subset of either analysis's fields; unknown fields refused).
    pub fn from_json(text: &str) -> Result<Options> {
        serde_json::from_str(text).map_err(|e| Error::Usage(format!("benchmark options: {e}")))
    }
}

/// What a benchmark is asked to do.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Pairs of shape names, two per line (BCICP `test_pairs.txt`).
    pub pairs: PathBuf,
    /// Folder of the meshes and of `corres/` (None: the pairs file's folder).
    pub data: Option<PathBuf>,
    /// Output folder: pairs.csv, symmetry.csv, summary.json, plots, run-key.json.
    pub output: PathBuf,
    /// Folder of cached matrices and spectra (None: OUTPUT/cache).
    pub cache: Option<PathBuf>,
    /// The ground truth.
    pub gt: GroundTruth,
    /// Also each shape's symmetry map.
    pub symmetry: bool,
    /// Eigenpairs per shape.
    pub k: usize,
    /// Only the pairs of one half of the split: "tuning", "report" or "all".
    pub half: String,
    /// Both analyses' options.
    pub options: Options,
}

/// A unit of work that failed: what it was ("cat0 → cat1", "symmetry of cat0") and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// The pair or shape.
    pub what: String,
    /// The error.
    pub error: String,
}

/// What decides a benchmark's rows: the code version, the settings (k, the ground truth, both
/// analyses' options) and each mesh's content. Stored beside the rows (`run-key.json`): a rerun
/// keeps only the rows whose key still holds and recomputes the others.
#[derive(Serialize, Deserialize, PartialEq, Debug)]
pub struct RunKey {
    code: String,
    settings: serde_json::Value,
    meshes: BTreeMap<String, String>,
}

impl RunKey {
    fn new(s: &Settings, contents: &BTreeMap<String, u64>) -> Self {
        let settings = serde_json::json!({
            "k": s.k,
            "gt": s.gt.name(),
            "correspond": s.options.correspond,
            "symmetry": s.options.symmetry,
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
    fn keep_valid(&self, out: &Path, rows: &mut Vec<Row>, sym: &mut Vec<Row>) -> Result<()> {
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
        if dropped > 0 {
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
        let json = serde_json::to_string_pretty(&key).expect("a run key serialises");
        isoscope_mesh::io::atomic_write(&path, |w| writeln!(w, "{json}"))?;
        Ok(())
    }
}

/// A benchmark's plan: the list, the rows kept from an earlier run and the work left.
#[derive(Debug)]
pub struct Plan {
    /// The settings, with the data and cache folders resolved.
    pub settings: Settings,
    /// Data folder.
    pub data: PathBuf,
    /// Cache folder.
    pub cache: PathBuf,
    /// The pairs of the list (of the half asked for), in order.
    pub list: Vec<(String, String)>,
    /// Every shape of the list, sorted.
    pub names: Vec<String>,
    /// Rows kept from an earlier run.
    pub kept: Vec<Row>,
    /// Symmetry rows kept from an earlier run.
    pub kept_symmetry: Vec<Row>,
    /// Pairs still to compute, in list order.
    pub todo: Vec<(String, String)>,
    /// Shapes whose symmetry map is still to compute.
    pub symmetry_todo: Vec<String>,
    /// Shapes the work left reads (each a [`Job::shape`] unit before its pairs).
    pub shapes: Vec<String>,
    /// When the plan was made (the summary's seconds count from it).
    pub started: Instant,
}

impl Plan {
    /// Reads the list and checks every input up front (a missing mesh or ground-truth file
    /// fails before any work); keeps an earlier run's rows whose key holds; lists the rest.
    pub fn new(settings: Settings) -> Result<Plan> {
        let started = Instant::now();
        let s = settings;
        if !["all", "tuning", "report"].contains(&s.half.as_str()) {
            return Err(Error::Usage(format!(
                "half {:?}: expected \"all\", \"tuning\" or \"report\"",
                s.half
            )));
        }
        if s.k == 0 {
            return Err(Error::Usage("k = 0 eigenpairs: at least 1".into()));
        }
        let mut list = pairs::read_pairs(&s.pairs)?;
        if s.half != "all" {
            list.retain(|(a, b)| split::pair_half(a, b).name() == s.half);
            if list.is_empty() {
                return Err(Error::Usage(format!(
                    "{}: no pairs in the {} half",
                    s.pairs.display(),
                    s.half
                )));
            }
        }
        let data = s
            .data
            .clone()
            .or_else(|| s.pairs.parent().map(Path::to_path_buf))
            .unwrap_or_else(|| PathBuf::from("."));
        let create =
            |d: &Path| std::fs::create_dir_all(d).map_err(|e| Error::file(d, "cannot create", e));
        create(&s.output)?;
        let cache = s.cache.clone().unwrap_or_else(|| s.output.join("cache"));
        create(&cache)?;
        let mut names: Vec<String> = list
            .iter()
            .flat_map(|(a, b)| [a.clone(), b.clone()])
            .collect();
        names.sort();
        names.dedup();
        let missing = |f: PathBuf, what: &str| {
            if f.is_file() {
                Ok(())
            } else {
                Err(Error::Usage(format!("{}: {what} missing", f.display())))
            }
        };
        // Each mesh file's content hash, read once: the run key's.
        let mut contents = BTreeMap::new();
        for n in &names {
            let path = pairs::mesh_path(&data, n)?;
            contents.insert(n.clone(), isoscope::cache::file_key(&path)?);
            if s.gt == GroundTruth::Vts || s.symmetry {
                missing(gt_file(&data, n, "vts"), "ground truth")?;
            }
            if s.symmetry {
                missing(gt_file(&data, n, "sym.vts"), "symmetric ground truth")?;
            }
        }
        let mut kept = read_rows(&s.output.join("pairs.csv"))?;
        kept.retain(|r| list.iter().any(|(a, b)| *a == r.a && *b == r.b));
        let mut kept_symmetry = if s.symmetry {
            read_rows(&s.output.join("symmetry.csv"))?
        } else {
            Vec::new()
        };
        kept_symmetry.retain(|r| names.contains(&r.a));
        RunKey::new(&s, &contents).keep_valid(&s.output, &mut kept, &mut kept_symmetry)?;
        let todo: Vec<(String, String)> = list
            .iter()
            .filter(|(a, b)| !kept.iter().any(|r| r.a == *a && r.b == *b))
            .cloned()
            .collect();
        let symmetry_todo: Vec<String> = match s.symmetry {
            true => names
                .iter()
                .filter(|n| !kept_symmetry.iter().any(|r| &r.a == *n))
                .cloned()
                .collect(),
            false => Vec::new(),
        };
        let mut shapes: Vec<String> = todo
            .iter()
            .flat_map(|(a, b)| [a.clone(), b.clone()])
            .chain(symmetry_todo.iter().cloned())
            .collect();
        shapes.sort();
        shapes.dedup();
        Ok(Plan {
            settings: s,
            data,
            cache,
            list,
            names,
            kept,
            kept_symmetry,
            todo,
            symmetry_todo,
            shapes,
            started,
        })
    }

    /// What every unit of the run shares.
    pub fn job(&self) -> Job {
        Job {
            data: self.data.clone(),
            cache: self.cache.clone(),
            k: self.settings.k,
            gt: self.settings.gt,
            symmetry: self.settings.symmetry,
            options: self.settings.options,
        }
    }

    /// Opens the CSVs for appending (the kept rows rewritten first).
    pub fn recorder(&self) -> Result<Recorder> {
        let out = &self.settings.output;
        let symmetry = match self.settings.symmetry {
            true => Some(Appender::open(
                &out.join("symmetry.csv"),
                &self.kept_symmetry,
            )?),
            false => None,
        };
        Ok(Recorder {
            pairs_csv: Appender::open(&out.join("pairs.csv"), &self.kept)?,
            symmetry_csv: symmetry,
            rows: self.kept.clone(),
            symmetry_rows: self.kept_symmetry.clone(),
            computed: 0,
            failures: Vec::new(),
        })
    }
}

/// The rows of a run as they come (each appended to its CSV and flushed at once, so a run
/// killed at any moment keeps every finished row) and the units that failed.
pub struct Recorder {
    pairs_csv: Appender,
    symmetry_csv: Option<Appender>,
    /// Every correspondence row: kept ones, then new ones as they came.
    pub rows: Vec<Row>,
    /// Every symmetry row.
    pub symmetry_rows: Vec<Row>,
    /// Pairs computed by this run.
    pub computed: usize,
    /// Units that failed.
    pub failures: Vec<Failure>,
}

impl Recorder {
    /// A pair's row.
    pub fn pair(&mut self, row: Row) -> Result<()> {
        self.pairs_csv.push(&row)?;
        self.rows.push(row);
        self.computed += 1;
        Ok(())
    }

    /// A symmetry map's row.
    pub fn symmetry(&mut self, row: Row) -> Result<()> {
        let csv = self.symmetry_csv.as_mut().ok_or_else(|| {
            Error::Usage("a symmetry row in a run without --symmetry".to_string())
        })?;
        csv.push(&row)?;
        self.symmetry_rows.push(row);
        Ok(())
    }

    /// A unit that failed (logged; the run goes on).
    pub fn failure(&mut self, what: impl Into<String>, error: impl Into<String>) {
        let f = Failure {
            what: what.into(),
            error: error.into(),
        };
        tracing::error!("{}: {}", f.what, f.error);
        self.failures.push(f);
    }
}

/// "a → b", as failures and messages name a pair.
pub fn pair_name(a: &str, b: &str) -> String {
    format!("{a} → {b}")
}

/// "symmetry of a".
pub fn symmetry_name(a: &str) -> String {
    format!("symmetry of {a}")
}
