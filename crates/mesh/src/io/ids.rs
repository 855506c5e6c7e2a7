//! Vertex id lists, one id per line (partner lists, kept-vertex lists, BCICP `.vts` files, which
//! are 1-based): read with each id checked against the mesh and the count against what is expected.

use std::path::Path;

use crate::error::{MeshError, Result};

/// Reads 0-based vertex ids, one per line, each below `n`; `count` ids when given.
pub fn read_ids(path: &Path, n: usize, count: Option<usize>, one_based: bool) -> Result<Vec<u32>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| MeshError::invalid(format!("{}: cannot read ({e})", path.display())))?;
    let mut ids = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.split_whitespace().next().unwrap_or("");
        if t.is_empty() {
            continue;
        }
        let v: usize = t.parse().map_err(|_| {
            MeshError::invalid(format!(
                "{}:{}: expected a vertex id, found {t:?}",
                path.display(),
                i + 1
            ))
        })?;
        let v = if one_based {
            v.checked_sub(1).ok_or_else(|| {
                MeshError::invalid(format!(
                    "{}:{}: id 0 in a 1-based list",
                    path.display(),
                    i + 1
                ))
            })?
        } else {
            v
        };
        if v >= n {
            return Err(MeshError::invalid(format!(
                "{}:{}: vertex id {t} out of range (the mesh has {n} vertices)",
                path.display(),
                i + 1
            )));
        }
        ids.push(v as u32);
    }
    counted(path, ids, count)
}

/// Vertex ids read from `path` in another format (a numpy array), checked as [`read_ids`]
/// checks a text list's: each below `n` (an error names the entry), `count` of them when
/// given, at least one.
pub fn check_ids(path: &Path, ids: Vec<u32>, n: usize, count: Option<usize>) -> Result<Vec<u32>> {
    if let Some((i, v)) = ids.iter().enumerate().find(|(_, v)| **v as usize >= n) {
        return Err(MeshError::invalid(format!(
            "{}: entry {i} is vertex {v}, out of range (the mesh has {n} vertices)",
            path.display()
        )));
    }
    counted(path, ids, count)
}

/// `ids` where there are `count` of them (when given) and at least one.
fn counted(path: &Path, ids: Vec<u32>, count: Option<usize>) -> Result<Vec<u32>> {
    if let Some(c) = count
        && ids.len() != c
    {
        return Err(MeshError::invalid(format!(
            "{}: {} ids, expected {c}",
            path.display(),
            ids.len()
        )));
    }
    if ids.is_empty() {
        return Err(MeshError::invalid(format!(
            "{}: no vertex ids",
            path.display()
        )));
    }
    Ok(ids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_based_lists_and_their_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.vts");
        std::fs::write(&p, "1\n3\n\n2 extra\n").unwrap();
        assert_eq!(read_ids(&p, 3, Some(3), true).unwrap(), vec![0, 2, 1]);
        assert_eq!(read_ids(&p, 4, None, false).unwrap(), vec![1, 3, 2]);
        let e = read_ids(&p, 2, None, true).unwrap_err().to_string();
        assert!(e.contains("a.vts:2") && e.contains("out of range"), "{e}");
        let e = read_ids(&p, 3, Some(4), true).unwrap_err().to_string();
        assert!(e.contains("3 ids, expected 4"), "{e}");
        let e = check_ids(&p, vec![0, 3], 3, None).unwrap_err().to_string();
        assert!(e.contains("a.vts: entry 1 is vertex 3"), "{e}");
        let e = check_ids(&p, vec![0], 3, Some(2)).unwrap_err().to_string();
        assert!(e.contains("1 ids, expected 2"), "{e}");
        assert!(check_ids(&p, vec![], 3, None).is_err());
        assert_eq!(check_ids(&p, vec![2, 0], 3, Some(2)).unwrap(), [2, 0]);
        std::fs::write(&p, "0\n").unwrap();
        assert!(
            read_ids(&p, 3, None, true)
                .unwrap_err()
                .to_string()
                .contains("id 0")
        );
    }
}
