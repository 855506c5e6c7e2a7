//! The units of work of a benchmark — a shape's D_g and spectrum, a pair's correspondence, a
//! shape's symmetry map — each a function of a [`Job`] (what every unit of one run shares) and
//! names, reading meshes, ground truth and cached matrices from folders every worker sees.

use std::path::{Path, PathBuf};
use std::time::Instant;

use isoscope::{SelfMap, Shape, Truth, Unattended};
use isoscope_mesh::RepairOptions;
use isoscope_mesh::io::read_ids;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::pairs;
use crate::results::{Row, Stable};
use crate::run::{GroundTruth, Options};

/// What every unit of one run shares: where the data and the cache are, the eigenpairs per
/// shape, the ground truth and the analyses' options. Serialisable (JSON), so a cluster's
/// workers get it as one string.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// Folder of the meshes and of `corres/NAME.vts`.
    pub data: PathBuf,
    /// Folder of the cached distance matrices and spectra.
    pub cache: PathBuf,
    /// Eigenpairs per shape.
    pub k: usize,
    /// The ground truth of the pairs.
    pub gt: GroundTruth,
    /// Whether the run also takes each shape's symmetry map.
    pub symmetry: bool,
    /// Both analyses' options.
    pub options: Options,
}

/// Seconds a shape's unit spent: computing D_g (None: it was in the cache) and its spectrum
/// (None: in the cache, or not needed).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ShapeTimes {
    /// D_g computed now.
    pub distances: Option<f64>,
    /// The spectrum computed now.
    pub spectrum: Option<f64>,
}

/// A shape as [`Job::shape`] loaded it, with its mesh file's content hash (the key of everything
/// cached for it), read once with the file.
#[derive(Debug)]
pub struct Loaded {
    /// The shape.
    pub shape: Shape,
    /// The mesh file's content hash.
    pub content: u64,
}

/// `corres/NAME.EXT` in the data folder.
pub(crate) fn gt_file(data: &Path, name: &str, ext: &str) -> PathBuf {
    data.join("corres").join(format!("{name}.{ext}"))
}

impl Job {
    /// The job as JSON (for workers).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a job serialises")
    }

    /// A job from [`Job::to_json`]'s text.
    pub fn from_json(text: &str) -> Result<Job> {
        serde_json::from_str(text).map_err(|e| Error::Usage(format!("benchmark job: {e}")))
    }

    /// Whether every analysis of the run takes a shape of `n` vertices on a decimation (so it
    /// needs no matrix of its own).
    pub fn decimates(&self, n: usize) -> bool {
        self.options.correspond.multiresolution.decimates(n)
            && (!self.symmetry || self.options.symmetry.multiresolution.decimates(n))
    }

    /// The mesh file of shape `name`.
    pub fn mesh_path(&self, name: &str) -> Result<PathBuf> {
        pairs::mesh_path(&self.data, name)
    }

    /// Shape `name` with its D_g and spectrum from the cache (computed and written there first,
    /// atomically, when absent), or bare when the run takes it on decimations only.
    pub fn shape(&self, name: &str) -> Result<(Loaded, ShapeTimes)> {
        let path = self.mesh_path(name)?;
        let shape = Shape::load(&path, &RepairOptions::default())?;
        let content = isoscope::cache::file_key(&path)?;
        let n = shape.vertex_count();
        if self.decimates(n) {
            return Ok((Loaded { shape, content }, ShapeTimes::default()));
        }
        let distances =
            isoscope::cache::cached_distances(&shape, &self.cache, name, content, &Unattended)?;
        let spectrum = isoscope::cache::cached_spectrum(
            &shape,
            &self.cache,
            name,
            content,
            self.k.min(n),
            &Unattended,
        )?;
        Ok((
            Loaded { shape, content },
            ShapeTimes {
                distances,
                spectrum,
            },
        ))
    }

    /// The correspondence `a` → `b`, evaluated: loads both shapes ([`Job::shape`]).
    pub fn pair(&self, a: &str, b: &str) -> Result<Row> {
        let x = self
            .shape(a)
            .map_err(|e| e.context(format!("shape {a}")))?
            .0;
        let y = self
            .shape(b)
            .map_err(|e| e.context(format!("shape {b}")))?
            .0;
        self.pair_with(a, b, &x, &y)
    }

    /// The correspondence `a` → `b` of shapes already loaded, evaluated. The self-maps (the
    /// orientation repair's symmetry maps, the turns) are shared through the cache folder: read
    /// from it when an earlier pair left them, written there when this pair computed them.
    pub fn pair_with(&self, a: &str, b: &str, lx: &Loaded, ly: &Loaded) -> Result<Row> {
        let t = Instant::now();
        let (x, y) = (&lx.shape, &ly.shape);
        let k = self.k.min(x.vertex_count()).min(y.vertex_count());
        let shapes = [(a, lx), (b, ly)];
        // ZoomOut's Laplace–Beltrami bases are shared the same way.
        let zoomout = self.options.correspond.zoomout;
        let lb = |l: &Loaded| {
            zoomout
                .enabled()
                .then(|| zoomout.basis_size(l.shape.vertex_count()))
        };
        for (name, l) in shapes {
            for kind in SelfMap::ALL {
                isoscope::cache::load_self_map(&l.shape, &self.cache, name, l.content, kind)?;
            }
            if let Some(k) = lb(l) {
                isoscope::cache::load_laplace(&l.shape, &self.cache, name, l.content, k)?;
            }
        }
        let (c, multires) =
            isoscope::correspond_detailed(x, y, k, self.options.correspond, &Unattended)?;
        for (name, l) in shapes {
            for kind in SelfMap::ALL {
                isoscope::cache::store_self_map(&l.shape, &self.cache, name, l.content, kind)?;
            }
            if let Some(k) = lb(l) {
                isoscope::cache::store_laplace(&l.shape, &self.cache, name, l.content, k)?;
            }
        }
        let truth = self.truth(a, b, x, y)?;
        // Stable regions validated against the truth on full matrices only (the validation
        // reads local distances at every truth point); on decimations the row leaves them empty.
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

    /// The symmetry map of shape `a` against `corres/a.vts` ↔ `corres/a.sym.vts`.
    pub fn symmetry(&self, a: &str) -> Result<Row> {
        let x = self
            .shape(a)
            .map_err(|e| e.context(format!("shape {a}")))?
            .0;
        self.symmetry_with(a, &x)
    }

    /// The symmetry map of shape `a` already loaded, evaluated.
    pub fn symmetry_with(&self, a: &str, loaded: &Loaded) -> Result<Row> {
        let t = Instant::now();
        let x = &loaded.shape;
        let n = x.vertex_count();
        let s = isoscope::symmetry(x, self.k.min(n), self.options.symmetry, &Unattended)?;
        let points = read_ids(&gt_file(&self.data, a, "vts"), n, None, true)?;
        let targets = read_ids(
            &gt_file(&self.data, a, "sym.vts"),
            n,
            Some(points.len()),
            true,
        )?;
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

    /// The ground truth of the pair `a` → `b`: the identity, or the listed points with their
    /// true and (where `corres/b.sym.vts` exists) mirrored images.
    fn truth(&self, a: &str, b: &str, x: &Shape, y: &Shape) -> Result<Truth> {
        let (nx, ny) = (x.vertex_count(), y.vertex_count());
        if self.gt == GroundTruth::Identity {
            if nx != ny {
                return Err(Error::Usage(format!(
                    "ground truth identity: {a} has {nx} vertices and {b} {ny}"
                )));
            }
            return Ok(Truth::identity(nx, None));
        }
        let points = read_ids(&gt_file(&self.data, a, "vts"), nx, None, true)?;
        let targets = read_ids(&gt_file(&self.data, b, "vts"), ny, Some(points.len()), true)?;
        let sym = gt_file(&self.data, b, "sym.vts");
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_job_goes_through_json_unchanged_and_unknown_fields_are_refused() {
        let mut job = Job {
            data: "data".into(),
            cache: "out/cache".into(),
            k: 12,
            gt: GroundTruth::Identity,
            symmetry: true,
            options: Options::default(),
        };
        job.options.correspond.multiresolution.above = 0;
        let back = Job::from_json(&job.to_json()).unwrap();
        assert_eq!(back, job);
        assert!(!back.decimates(100_000), "above = 0: never decimated");
        let e = Job::from_json(r#"{"data": "d", "cache": "c", "k": 1, "gt": "vts", "symmetry": false, "options": {}, "extra": 1}"#)
            .unwrap_err();
        assert!(e.to_string().contains("extra"), "{e}");
    }
}
