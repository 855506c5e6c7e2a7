//! Per-pair results, appended to a CSV as each pair finishes (a rerun reads it back and skips the
//! pairs already done), and the summary over all of them and per class.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use serde::Serialize;

/// Thresholds of the cumulative curves: 0, 0.01, …, 0.25.
pub const CURVE_POINTS: usize = 26;

/// One evaluated map: a correspondence pair (`b` the target) or a symmetry map (`b` empty).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Source shape.
    pub a: String,
    /// Target shape (empty for a symmetry map).
    pub b: String,
    /// Class of the source.
    pub class: String,
    /// Ground-truth points evaluated.
    pub points: usize,
    /// Mean geodesic error ÷ √area, flips counted as errors.
    pub mean_counted: f64,
    /// Share within 0.25, flips counted.
    pub within_counted: f64,
    /// Mean error with a symmetric flip forgiven.
    pub mean_forgiven: f64,
    /// Share within 0.25, flips forgiven.
    pub within_forgiven: f64,
    /// The map was the flip of the truth (and forgiven).
    pub flipped: bool,
    /// The paper's C_XY (correspondence only; 0 for symmetry).
    pub c_xy: f64,
    /// Geodesic distortion of the map on its sample.
    pub distortion: f64,
    /// Wall time of this map (not counting distance matrices), s.
    pub seconds: f64,
    /// Cumulative curve, flips counted.
    pub curve_counted: Vec<f64>,
    /// Cumulative curve, flips forgiven.
    pub curve_forgiven: Vec<f64>,
    /// The shape's symmetry bound ε (symmetry maps; `None` for a correspondence and for rows
    /// written before the column existed).
    pub epsilon: Option<f64>,
    /// The correspondence's stable regions against the truth (`None` for a symmetry map and for
    /// rows written before the columns existed).
    pub stable: Option<Stable>,
}

/// A correspondence's stable regions (S_XY at the default ε) validated against the true map
/// ([`isoscope_analysis::validate_stable`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stable {
    /// Share of X in S_XY.
    pub share: f64,
    /// Share of the listed points that the true map distorts.
    pub distorted: f64,
    /// ROC AUC of the spectral stability field as a detector of the distorted points.
    pub auc_stability: Option<f64>,
    /// ROC AUC of the local distortion under the map found.
    pub auc_local_distortion: Option<f64>,
    /// Share of the points in S_XY that the truth keeps undistorted.
    pub precision: Option<f64>,
    /// Share of the undistorted points that are in S_XY.
    pub recall: Option<f64>,
}

/// The stable-region columns, after ε.
const STABLE_COLUMNS: [&str; 6] = [
    "stable_share",
    "distorted",
    "auc_stability",
    "auc_local_distortion",
    "stable_precision",
    "stable_recall",
];

impl Stable {
    fn fields(&self) -> [Option<f64>; 6] {
        [
            Some(self.share),
            Some(self.distorted),
            self.auc_stability,
            self.auc_local_distortion,
            self.precision,
            self.recall,
        ]
    }

    fn from_fields(f: &[&str]) -> Option<Option<Stable>> {
        let v: Vec<Option<f64>> = f
            .iter()
            .map(|s| {
                if s.is_empty() {
                    Ok(None)
                } else {
                    s.parse().map(Some)
                }
            })
            .collect::<Result<_, _>>()
            .ok()?;
        Some(match (v[0], v[1]) {
            (Some(share), Some(distorted)) => Some(Stable {
                share,
                distorted,
                auc_stability: v[2],
                auc_local_distortion: v[3],
                precision: v[4],
                recall: v[5],
            }),
            _ => None,
        })
    }
}

/// `v` as a CSV field (empty for None).
fn field(v: Option<f64>) -> String {
    v.map_or_else(String::new, |e| e.to_string())
}

/// Columns before the two curves.
const FIXED: usize = 12;

fn header() -> String {
    let mut h = vec![
        "a",
        "b",
        "class",
        "points",
        "mean_counted",
        "within_counted",
        "mean_forgiven",
        "within_forgiven",
        "flipped",
        "c_xy",
        "distortion",
        "seconds",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    h.extend((0..CURVE_POINTS).map(|i| format!("counted_{i:02}")));
    h.extend((0..CURVE_POINTS).map(|i| format!("forgiven_{i:02}")));
    h.push("epsilon".into());
    h.extend(STABLE_COLUMNS.iter().map(|c| c.to_string()));
    h.join(",")
}

impl Row {
    /// The row as one CSV line (no newline), in the columns of `pairs.csv`.
    pub fn to_csv(&self) -> String {
        let mut f = vec![
            self.a.clone(),
            self.b.clone(),
            self.class.clone(),
            self.points.to_string(),
            self.mean_counted.to_string(),
            self.within_counted.to_string(),
            self.mean_forgiven.to_string(),
            self.within_forgiven.to_string(),
            (self.flipped as u8).to_string(),
            self.c_xy.to_string(),
            self.distortion.to_string(),
            self.seconds.to_string(),
        ];
        f.extend(self.curve_counted.iter().map(|v| v.to_string()));
        f.extend(self.curve_forgiven.iter().map(|v| v.to_string()));
        f.push(field(self.epsilon));
        match &self.stable {
            Some(st) => f.extend(st.fields().into_iter().map(field)),
            None => f.extend(STABLE_COLUMNS.iter().map(|_| String::new())),
        }
        f.join(",")
    }

    /// A row from one CSV line of `pairs.csv`; None when the line is damaged.
    pub fn from_csv(line: &str) -> Option<Row> {
        let f: Vec<&str> = line.split(',').collect();
        // Rows of earlier builds end with the curves or with ε; later ones add the stable
        // regions (empty fields: none).
        let base = FIXED + 2 * CURVE_POINTS;
        let full = base + 1 + STABLE_COLUMNS.len();
        if f.len() != base && f.len() != base + 1 && f.len() != full {
            return None;
        }
        let epsilon = match f.get(base) {
            None | Some(&"") => None,
            Some(e) => Some(e.parse::<f64>().ok()?),
        };
        let stable = match f.len() == full {
            true => Stable::from_fields(&f[base + 1..])?,
            false => None,
        };
        let num = |i: usize| f[i].parse::<f64>().ok();
        let curve = |from: usize| {
            (from..from + CURVE_POINTS)
                .map(num)
                .collect::<Option<Vec<f64>>>()
        };
        Some(Row {
            a: f[0].to_string(),
            b: f[1].to_string(),
            class: f[2].to_string(),
            points: f[3].parse().ok()?,
            mean_counted: num(4)?,
            within_counted: num(5)?,
            mean_forgiven: num(6)?,
            within_forgiven: num(7)?,
            flipped: f[8] == "1",
            c_xy: num(9)?,
            distortion: num(10)?,
            seconds: num(11)?,
            curve_counted: curve(FIXED)?,
            curve_forgiven: curve(FIXED + CURVE_POINTS)?,
            epsilon,
            stable,
        })
    }
}

/// Rows already in `path` (none when it does not exist); a damaged line (an interrupted write)
/// is skipped with a warning and its pair computed again.
pub fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(Vec::new());
    };
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        match Row::from_csv(line) {
            Some(r) => rows.push(r),
            None if line.trim().is_empty() => {}
            None => tracing::warn!(
                "{}:{}: damaged row skipped (recomputed)",
                path.display(),
                i + 1
            ),
        }
    }
    Ok(rows)
}

/// Appends rows to a CSV, writing the header first when the file is new, flushing each row.
pub struct Appender {
    file: std::fs::File,
    path: std::path::PathBuf,
}

impl Appender {
    /// Opens `path` for appending; `existing` rows (already validated) are rewritten first, so a
    /// damaged tail line never stays in the file.
    pub fn open(path: &Path, existing: &[Row]) -> Result<Self> {
        let tmp = path.with_extension("csv.tmp");
        {
            let write = |e| Error::file(&tmp, "cannot write", e);
            let mut f = std::fs::File::create(&tmp).map_err(write)?;
            writeln!(f, "{}", header()).map_err(write)?;
            for r in existing {
                writeln!(f, "{}", r.to_csv()).map_err(write)?;
            }
            f.sync_all().map_err(write)?;
        }
        std::fs::rename(&tmp, path).map_err(|e| Error::file(path, "cannot write", e))?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| Error::file(path, "cannot append", e))?;
        Ok(Appender {
            file,
            path: path.to_path_buf(),
        })
    }

    /// Appends one row and flushes it.
    pub fn push(&mut self, row: &Row) -> Result<()> {
        let append = |e| Error::file(&self.path, "cannot append", e);
        writeln!(self.file, "{}", row.to_csv()).map_err(append)?;
        self.file.flush().map_err(append)
    }
}

/// Means over a set of rows.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Aggregate {
    /// Rows aggregated.
    pub maps: usize,
    /// Mean error, flips counted.
    pub mean_counted: f64,
    /// Share within 0.25, flips counted.
    pub within_counted: f64,
    /// Mean error, flips forgiven.
    pub mean_forgiven: f64,
    /// Share within 0.25, flips forgiven.
    pub within_forgiven: f64,
    /// Maps that were flips of the truth.
    pub flips: usize,
    /// Mean C_XY.
    pub c_xy: f64,
    /// Median wall time of a map, s.
    pub seconds_median: f64,
    /// Mean curve, flips counted.
    pub curve_counted: Vec<f64>,
    /// Mean curve, flips forgiven.
    pub curve_forgiven: Vec<f64>,
    /// Mean ε over the rows that have one (symmetry maps), `None` when none has.
    pub epsilon: Option<f64>,
    /// Means of the stable-region columns over the rows that have them (each AUC, precision and
    /// recall over the rows where it is defined), `None` when none has.
    pub stable: Option<Stable>,
}

/// Headings of a stable-region table's columns after the row name, and
/// [`Aggregate::stable_cells`] their cells: the one layout of stdout's and the HTML report's table.
pub const STABLE_HEADINGS: [&str; 7] = [
    "maps",
    "S_XY",
    "distorted by the truth",
    "AUC stability",
    "AUC local distortion",
    "precision",
    "recall",
];

impl Aggregate {
    /// The cells of this aggregate's row in a stable-region table ([`STABLE_HEADINGS`]); None
    /// where its rows have no stable regions.
    pub fn stable_cells(&self) -> Option<[String; 7]> {
        let s = self.stable.as_ref()?;
        let opt = |v: Option<f64>| v.map_or_else(|| "–".into(), |v| format!("{v:.3}"));
        Some([
            self.maps.to_string(),
            format!("{:.1} %", 100.0 * s.share),
            format!("{:.1} %", 100.0 * s.distorted),
            opt(s.auc_stability),
            opt(s.auc_local_distortion),
            opt(s.precision),
            opt(s.recall),
        ])
    }
}

/// The means of the rows' stable-region columns (see [`Aggregate::stable`]).
fn stable_means(rows: &[&Row]) -> Option<Stable> {
    let st: Vec<&Stable> = rows.iter().filter_map(|r| r.stable.as_ref()).collect();
    let mean = |f: &dyn Fn(&Stable) -> Option<f64>| {
        let v: Vec<f64> = st.iter().filter_map(|s| f(s)).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    Some(Stable {
        share: mean(&|s| Some(s.share))?,
        distorted: mean(&|s| Some(s.distorted))?,
        auc_stability: mean(&|s| s.auc_stability),
        auc_local_distortion: mean(&|s| s.auc_local_distortion),
        precision: mean(&|s| s.precision),
        recall: mean(&|s| s.recall),
    })
}

/// The aggregate of `rows` (every map weighs the same, as benchmark tables report).
pub fn aggregate(rows: &[&Row]) -> Aggregate {
    let n = rows.len().max(1) as f64;
    let mean = |f: &dyn Fn(&Row) -> f64| rows.iter().map(|r| f(r)).sum::<f64>() / n;
    let curve = |f: &dyn Fn(&Row) -> &Vec<f64>| {
        (0..CURVE_POINTS)
            .map(|i| rows.iter().map(|r| f(r)[i]).sum::<f64>() / n)
            .collect()
    };
    Aggregate {
        maps: rows.len(),
        mean_counted: mean(&|r| r.mean_counted),
        within_counted: mean(&|r| r.within_counted),
        mean_forgiven: mean(&|r| r.mean_forgiven),
        within_forgiven: mean(&|r| r.within_forgiven),
        flips: rows.iter().filter(|r| r.flipped).count(),
        c_xy: mean(&|r| r.c_xy),
        seconds_median: {
            let mut s: Vec<f64> = rows.iter().map(|r| r.seconds).collect();
            s.sort_by(f64::total_cmp);
            match s.len() {
                0 => 0.0,
                n if n % 2 == 1 => s[n / 2],
                n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
            }
        },
        curve_counted: curve(&|r| &r.curve_counted),
        curve_forgiven: curve(&|r| &r.curve_forgiven),
        epsilon: {
            let e: Vec<f64> = rows.iter().filter_map(|r| r.epsilon).collect();
            (!e.is_empty()).then(|| e.iter().sum::<f64>() / e.len() as f64)
        },
        stable: stable_means(rows),
    }
}

/// The aggregate over all rows and per class (sorted by class name).
pub fn by_class(rows: &[Row]) -> (Aggregate, BTreeMap<String, Aggregate>) {
    let all: Vec<&Row> = rows.iter().collect();
    let mut classes: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        classes.entry(r.class.clone()).or_default().push(r);
    }
    (
        aggregate(&all),
        classes
            .into_iter()
            .map(|(c, v)| (c, aggregate(&v)))
            .collect(),
    )
}

/// The aggregate per half of the split (`tuning`, `report`), halves without rows left out.
pub fn by_half(
    rows: &[Row],
    half: impl Fn(&Row) -> super::split::Half,
) -> BTreeMap<String, Aggregate> {
    let mut halves: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        halves
            .entry(half(r).name().to_string())
            .or_default()
            .push(r);
    }
    halves
        .into_iter()
        .map(|(h, v)| (h, aggregate(&v)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(a: &str, m: f64) -> Row {
        Row {
            a: a.into(),
            b: "y".into(),
            class: crate::pairs::class_of(a),
            points: 10,
            mean_counted: m,
            within_counted: 0.9,
            mean_forgiven: m / 2.0,
            within_forgiven: 1.0,
            flipped: m > 0.1,
            c_xy: 1.0,
            distortion: 0.01,
            seconds: 0.5,
            curve_counted: vec![0.5; CURVE_POINTS],
            curve_forgiven: vec![1.0; CURVE_POINTS],
            epsilon: (m < 0.1).then_some(m),
            stable: (m > 0.1).then_some(Stable {
                share: 0.4,
                distorted: 0.2,
                auc_stability: Some(0.7),
                auc_local_distortion: None,
                precision: Some(0.9),
                recall: Some(0.5),
            }),
        }
    }

    #[test]
    fn csv_round_trip_resume_and_aggregate() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("pairs.csv");
        let mut w = Appender::open(&p, &[]).unwrap();
        w.push(&row("cat0", 0.2)).unwrap();
        w.push(&row("wolf0", 0.05)).unwrap();
        drop(w);
        // An interrupted write leaves half a line: it is dropped on the next open.
        let mut text = std::fs::read_to_string(&p).unwrap();
        text.push_str("cat1,y,cat,10,0.1");
        std::fs::write(&p, text).unwrap();
        let rows = read_rows(&p).unwrap();
        assert_eq!(rows, vec![row("cat0", 0.2), row("wolf0", 0.05)]);
        Appender::open(&p, &rows).unwrap();
        assert_eq!(read_rows(&p).unwrap().len(), 2);
        let (all, classes) = by_class(&rows);
        assert!((all.mean_counted - 0.125).abs() < 1e-12);
        assert_eq!(all.flips, 1);
        assert_eq!(classes.len(), 2);
        assert_eq!(classes["cat"].maps, 1);
        // ε: the mean over the rows that carry one (wolf0's 0.05; cat0's is None).
        assert_eq!(all.epsilon, Some(0.05));
        assert_eq!(classes["cat"].epsilon, None);
        // The stable regions: cat0's alone, AUC of the local distortion undefined.
        let st = all.stable.unwrap();
        assert_eq!(
            (st.share, st.auc_stability, st.auc_local_distortion),
            (0.4, Some(0.7), None)
        );
        assert_eq!(classes["wolf"].stable, None);
        // Rows of earlier builds (no stable columns; no ε column either) still read, without.
        let line = row("cat0", 0.2).to_csv();
        let fields: Vec<&str> = line.split(',').collect();
        let n = fields.len();
        let earlier = Row {
            stable: None,
            ..row("cat0", 0.2)
        };
        assert_eq!(
            Row::from_csv(&fields[..n - 6].join(",")),
            Some(earlier.clone())
        );
        let oldest = fields[..n - 7].join(",");
        assert_eq!(Row::from_csv(&oldest), Some(earlier));
        assert_eq!(Row::from_csv(&format!("{oldest},0.1,x")), None);
    }
}
