//! The pair list (BCICP `test_pairs.txt` style: two shape names per line) and where each
//! shape's mesh and ground truth lie in the data folder.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Mesh extensions looked for, in order, for a shape name.
const EXTENSIONS: [&str; 4] = ["off", "ply", "obj", "glb"];

/// Reads the pairs: lines of two names separated by whitespace; `#` comments and blank lines skipped.
pub fn read_pairs(path: &Path) -> Result<Vec<(String, String)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, "cannot read", e))?;
    let mut pairs = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_whitespace();
        match (it.next(), it.next(), it.next()) {
            (Some(a), Some(b), None) => pairs.push((a.to_string(), b.to_string())),
            _ => {
                return Err(Error::Usage(format!(
                    "{}:{}: expected two shape names, found {line:?}",
                    path.display(),
                    i + 1
                )));
            }
        }
    }
    if pairs.is_empty() {
        return Err(Error::Usage(format!("{}: no pairs", path.display())));
    }
    Ok(pairs)
}

/// The mesh file of shape `name` in `dir`.
pub fn mesh_path(dir: &Path, name: &str) -> Result<PathBuf> {
    EXTENSIONS
        .iter()
        .map(|e| dir.join(format!("{name}.{e}")))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            Error::Usage(format!(
                "{}: no mesh for shape {name:?} ({})",
                dir.display(),
                EXTENSIONS.map(|e| format!("{name}.{e}")).join(", ")
            ))
        })
}

/// The class of a shape: its name without trailing digits and separators (`cat10` → `cat`,
/// `tr_reg_003` → `tr_reg`).
pub fn class_of(name: &str) -> String {
    name.trim_end_matches(|c: char| c.is_ascii_digit())
        .trim_end_matches(['_', '-'])
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_and_pair_lines() {
        assert_eq!(class_of("cat10"), "cat");
        assert_eq!(class_of("tr_reg_003"), "tr_reg");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("pairs.txt");
        std::fs::write(&p, "cat0\tcat1\n# comment\n\nwolf0 wolf2\n").unwrap();
        assert_eq!(read_pairs(&p).unwrap().len(), 2);
        std::fs::write(&p, "cat0 cat1 cat2\n").unwrap();
        let e = read_pairs(&p).unwrap_err().to_string();
        assert!(e.contains("pairs.txt:1"), "{e}");
    }
}
