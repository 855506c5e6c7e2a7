//! Decimation with meshoptimizer's edge-collapse simplifier to a target vertex count, keeping a
//! subset of the original vertices (so their ids are ground truth), and shared-topology decimation
//! of several meshes with identical triangles (all poses of a TOSCA class, all FAUST registrations).

use crate::error::{MeshError, Result};
use crate::trimesh::TriMesh;

/// A decimated mesh and where its vertices came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Decimation {
    /// The decimated mesh.
    pub mesh: TriMesh,
    /// For each vertex of `mesh`, its index in the input mesh (new → old), increasing.
    pub kept: Vec<u32>,
    /// meshoptimizer's reported error, relative to the mesh extent.
    pub relative_error: f32,
}

/// Runs the simplifier once for a target index count; returns triangles in original ids.
fn simplify_once(
    indices: &[u32],
    positions: &[[f32; 3]],
    locks: &[bool],
    target_indices: usize,
) -> (Vec<u32>, f32) {
    let mut err = 0.0f32;
    let out = meshopt::simplify_with_locks_decoder(
        indices,
        positions,
        locks,
        target_indices,
        f32::MAX,
        meshopt::SimplifyOptions::Regularize | meshopt::SimplifyOptions::LockBorder,
        Some(&mut err),
    );
    (out, err)
}

/// Vertices of a simplifier result that sit on a defect the input did not have: duplicate
/// triangles (a thin part collapsed into a "pillow") or edges with more than two triangles.
fn defect_vertices(out: &[u32]) -> Vec<u32> {
    let mut tris: Vec<[u32; 3]> = out
        .chunks_exact(3)
        .map(|c| {
            let mut k = [c[0], c[1], c[2]];
            k.sort_unstable();
            k
        })
        .collect();
    tris.sort_unstable();
    let mut bad = Vec::new();
    for w in tris.windows(2) {
        if w[0] == w[1] {
            bad.extend_from_slice(&w[0]);
        }
    }
    let mut edges: Vec<(u32, u32)> = tris
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[0], t[2])])
        .collect();
    edges.sort_unstable();
    for w in edges.windows(3) {
        if w[0] == w[2] {
            bad.extend([w[0].0, w[0].1]);
        }
    }
    bad.sort_unstable();
    bad.dedup();
    bad
}

/// Simplifies to about `target_vertices`, adjusting the index target from the vertex count that
/// comes back; returns (count, triangles in original ids, error).
fn simplify_to(
    indices: &[u32],
    positions: &[[f32; 3]],
    locks: &[bool],
    target_vertices: usize,
) -> (usize, Vec<u32>, f32) {
    let n = positions.len();
    let tolerance = (target_vertices / 100).max(1);
    // Triangles ≈ 2 × vertices on a closed surface; refine the index target from what comes back.
    let mut target_indices = (6 * target_vertices).min(indices.len());
    let mut best: Option<(usize, Vec<u32>, f32)> = None;
    for _ in 0..10 {
        let (out, err) = simplify_once(indices, positions, locks, target_indices);
        let mut used = vec![false; n];
        for &v in &out {
            used[v as usize] = true;
        }
        let count = used.iter().filter(|&&u| u).count();
        let miss = count.abs_diff(target_vertices);
        if best
            .as_ref()
            .is_none_or(|b| miss < b.0.abs_diff(target_vertices))
        {
            best = Some((count, out, err));
        }
        if miss <= tolerance || count == 0 {
            break;
        }
        let scaled =
            (target_indices as f64 * target_vertices as f64 / count as f64).round() as usize;
        let next = scaled.clamp(3, indices.len());
        if next == target_indices {
            break;
        }
        target_indices = next;
    }
    best.expect("at least one simplification ran")
}

/// Compacts a triangle list in original ids to a mesh over the referenced vertices only.
fn compact(source: &TriMesh, indices: &[u32]) -> (TriMesh, Vec<u32>) {
    let mut new_id = vec![u32::MAX; source.positions.len()];
    for &v in indices {
        new_id[v as usize] = 0;
    }
    let mut kept = Vec::new();
    for (old, slot) in new_id.iter_mut().enumerate() {
        if *slot == 0 {
            *slot = kept.len() as u32;
            kept.push(old as u32);
        }
    }
    let positions = kept.iter().map(|&o| source.positions[o as usize]).collect();
    let triangles = indices
        .chunks_exact(3)
        .map(|c| {
            [
                new_id[c[0] as usize],
                new_id[c[1] as usize],
                new_id[c[2] as usize],
            ]
        })
        .collect();
    (TriMesh::new(positions, triangles), kept)
}

/// Decimates `mesh` to about `target_vertices` vertices (within 1 %, or the closest reached).
pub fn decimate(mesh: &TriMesh, target_vertices: usize) -> Result<Decimation> {
    if target_vertices < 4 {
        return Err(MeshError::invalid(format!(
            "target of {target_vertices} vertices is too small (at least 4)"
        )));
    }
    let n = mesh.positions.len();
    if target_vertices >= n {
        return Ok(Decimation {
            mesh: mesh.clone(),
            kept: (0..n as u32).collect(),
            relative_error: 0.0,
        });
    }
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.map(|c| c as f32)).collect();
    let topo = crate::topology::Topology::build(mesh);
    // Where the simplifier collapses a thin part into duplicate triangles or a non-manifold edge,
    // lock a growing neighbourhood of the defect in the input and simplify again.
    let mut locks = vec![false; n];
    let mut rounds = 0;
    let (out, err) = loop {
        let (_, out, err) = simplify_to(&indices, &positions, &locks, target_vertices);
        let bad = defect_vertices(&out);
        if bad.is_empty() || rounds == 12 {
            if !bad.is_empty() {
                tracing::warn!(
                    defects = bad.len(),
                    "decimation left non-manifold or duplicate triangles"
                );
            }
            break (out, err);
        }
        rounds += 1;
        let mut frontier = bad;
        for _ in 0..rounds {
            let mut next = Vec::new();
            for &v in &frontier {
                if !locks[v as usize] {
                    locks[v as usize] = true;
                }
                next.extend_from_slice(topo.vertex_vertices.row(v as usize));
            }
            next.retain(|&w| !locks[w as usize]);
            next.sort_unstable();
            next.dedup();
            frontier = next;
        }
        for &v in &frontier {
            locks[v as usize] = true;
        }
        tracing::debug!(
            round = rounds,
            locked = locks.iter().filter(|&&l| l).count(),
            "re-simplifying around defects"
        );
    };
    if out.is_empty() {
        return Err(MeshError::invalid("decimation removed every triangle"));
    }
    let (decimated, kept) = compact(mesh, &out);
    Ok(Decimation {
        mesh: decimated,
        kept,
        relative_error: err,
    })
}

/// Decimates the first mesh and gives every other the same kept vertices and triangles, so that
/// vertex `i` of every output is the same point (identity ground truth survives). The meshes must
/// have the same vertex count and the same triangles (as vertex sets: a triangle wound the other
/// way in one pose, as in TOSCA's centaur3, is the same connectivity; the outputs take the first
/// mesh's winding); `names` label them in errors.
pub fn decimate_shared(
    meshes: &[&TriMesh],
    names: &[String],
    target_vertices: usize,
) -> Result<Vec<Decimation>> {
    let Some(first) = meshes.first() else {
        return Ok(Vec::new());
    };
    let name = |i: usize| names.get(i).cloned().unwrap_or_else(|| format!("mesh {i}"));
    for (i, m) in meshes.iter().enumerate().skip(1) {
        if m.positions.len() != first.positions.len() {
            return Err(MeshError::invalid(format!(
                "{} has {} vertices but {} has {}: shared-topology decimation needs identical connectivity",
                name(i),
                m.positions.len(),
                name(0),
                first.positions.len()
            )));
        }
        if m.triangles.len() != first.triangles.len() {
            return Err(MeshError::invalid(format!(
                "{} has {} triangles but {} has {}: shared-topology decimation needs identical connectivity",
                name(i),
                m.triangles.len(),
                name(0),
                first.triangles.len()
            )));
        }
        let same = |a: [u32; 3], b: [u32; 3]| {
            let (mut a, mut b) = (a, b);
            a.sort_unstable();
            b.sort_unstable();
            a == b
        };
        if let Some(t) = (0..m.triangles.len()).find(|&t| !same(m.triangles[t], first.triangles[t]))
        {
            return Err(MeshError::invalid(format!(
                "{} triangle {t} is {:?} but {} has {:?}: shared-topology decimation needs identical connectivity",
                name(i),
                m.triangles[t],
                name(0),
                first.triangles[t]
            )));
        }
    }
    let base = decimate(first, target_vertices)?;
    let mut out = Vec::with_capacity(meshes.len());
    for m in meshes.iter().skip(1) {
        let positions = base.kept.iter().map(|&o| m.positions[o as usize]).collect();
        out.push(Decimation {
            mesh: TriMesh::new(positions, base.mesh.triangles.clone()),
            kept: base.kept.clone(),
            relative_error: base.relative_error,
        });
    }
    out.insert(0, base);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    #[test]
    fn hits_target_and_keeps_original_positions() {
        let m = shapes::icosphere(1.0, 16).mesh;
        let d = decimate(&m, 500).unwrap();
        assert!(
            d.mesh.vertex_count().abs_diff(500) <= 5,
            "{}",
            d.mesh.vertex_count()
        );
        for (new, &old) in d.kept.iter().enumerate() {
            assert_eq!(d.mesh.positions[new], m.positions[old as usize]);
        }
        assert!(d.kept.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn shared_topology_and_mismatch() {
        let a = shapes::icosphere(1.0, 10).mesh;
        let mut b = a.clone();
        for p in &mut b.positions {
            p[0] *= 2.0;
        }
        let names = vec!["a".to_string(), "b".to_string()];
        let d = decimate_shared(&[&a, &b], &names, 200).unwrap();
        assert_eq!(d[0].mesh.triangles, d[1].mesh.triangles);
        assert_eq!(d[1].mesh.positions[3][0], 2.0 * d[0].mesh.positions[3][0]);
        // The same triangle wound the other way is the same connectivity (TOSCA's centaur3)…
        let mut c = a.clone();
        c.triangles[5].swap(0, 1);
        let d = decimate_shared(&[&a, &c], &names, 200).unwrap();
        assert_eq!(d[0].mesh.triangles, d[1].mesh.triangles);
        // … a triangle on other vertices is not.
        let mut c = a.clone();
        c.triangles[5] = c.triangles[6];
        let e = decimate_shared(&[&a, &c], &names, 200)
            .unwrap_err()
            .to_string();
        assert!(e.contains("b triangle 5"), "{e}");
    }
}
