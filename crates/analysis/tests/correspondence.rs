//! Pose-to-pose correspondence of the procedural creature with no prior map: Y's vertices are
//! renumbered at random, so vertex order cannot help; the truth is the renumbering.

use isoscope_analysis::{
    CorrespondenceOptions, Shape, ZoomOutOptions, correspond, map_error, refine_locally,
};
use isoscope_mesh::{TriMesh, shapes};
use isoscope_spectral::{DistanceOperator, Kernel, Spectrum, top_k};

mod common;

use common::distances;

fn spectrum(d: &[f32], n: usize) -> Spectrum {
    top_k(
        &DistanceOperator::new(d, n, Kernel::Raw).unwrap(),
        20,
        1e-10,
    )
    .unwrap()
}

/// One side of a correspondence, with its mesh (the orientation test).
fn shape<'a>(d: &'a [f32], s: &'a Spectrum, mesh: &'a TriMesh) -> Shape<'a> {
    Shape {
        distances: d,
        spectrum: s,
        area: mesh.total_area(),
        surface: Some(mesh),
        symmetry: None,
        turn: None,
        laplace: None,
    }
}

/// `mesh` with vertex i moved to position perm[i] (new id of old vertex i).
fn renumbered(mesh: &TriMesh, perm: &[u32]) -> TriMesh {
    let mut positions = vec![[0.0; 3]; mesh.vertex_count()];
    for (old, &new) in perm.iter().enumerate() {
        positions[new as usize] = mesh.positions[old];
    }
    let triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|v| perm[v as usize]))
        .collect();
    TriMesh::new(positions, triangles)
}

#[test]
fn rest_pose_to_bent_pose_of_the_creature_with_shuffled_vertices() {
    let x = shapes::creature_with_vertices(1500, 0.0);
    let y0 = shapes::creature_with_vertices(1500, 1.0);
    let n = x.mesh.vertex_count();
    assert_eq!(n, y0.mesh.vertex_count());
    // A fixed shuffle: new id of old vertex i.
    let mut perm: Vec<u32> = (0..n as u32).collect();
    let mut state = 12345u64;
    for i in (1..n).rev() {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
        perm.swap(i, (state >> 33) as usize % (i + 1));
    }
    let y = renumbered(&y0.mesh, &perm);
    let (dx, dy) = (distances(&x.mesh), distances(&y));
    let (sx, sy) = (spectrum(&dx, n), spectrum(&dy, n));
    let c = correspond(
        shape(&dx, &sx, &x.mesh),
        shape(&dy, &sy, &y),
        CorrespondenceOptions::default(),
    )
    .unwrap();
    // Truth: vertex p of X is vertex perm[p] of Y; Y's mirror: perm ∘ mirror ∘ perm⁻¹.
    let mut inverse = vec![0u32; n];
    for (old, &new) in perm.iter().enumerate() {
        inverse[new as usize] = old as u32;
    }
    let sym_y: Vec<u32> = (0..n)
        .map(|q| perm[y0.symmetry[inverse[q] as usize] as usize])
        .collect();
    let err = map_error(&dy, n, y.total_area(), &c.map, &perm, Some(&sym_y)).unwrap();
    eprintln!(
        "creature pose 0 → 1 ({n} v, Y shuffled): mean error {:.4} (flipped: {}), {:.1} % within 0.25, distortion {:.4}, C_XY {:.3}",
        err.mean,
        err.flipped,
        100.0 * err.within_quarter,
        c.distortion,
        c.c_xy
    );
    assert!(err.mean <= 0.02, "mean error {}", err.mean);
    // With the meshes, the orientation tells the map from its mirror image: no flip.
    assert!(!err.flipped, "the map came out mirrored");
    let counted = map_error(&dy, n, y.total_area(), &c.map, &perm, None).unwrap();
    assert!(
        counted.mean <= 0.02,
        "mean error, flips counted {}",
        counted.mean
    );
    // Renumbering Y renumbers the result and nothing else (up to the eigensolver's rounding,
    // which may flip a near-tie of the nearest-neighbour search).
    let dy0 = distances(&y0.mesh);
    let sy0 = spectrum(&dy0, n);
    let c0 = correspond(
        shape(&dx, &sx, &x.mesh),
        shape(&dy0, &sy0, &y0.mesh),
        CorrespondenceOptions::default(),
    )
    .unwrap();
    let same = (0..n)
        .filter(|&p| c.map[p] == perm[c0.map[p] as usize])
        .count();
    assert!(
        same * 100 >= n * 99,
        "{same} of {n} agree after renumbering Y"
    );
}

#[test]
fn zoomouts_map_is_sharpened_by_the_local_refinement_last() {
    let x = shapes::creature_with_vertices(1200, 0.0);
    let y = shapes::creature_with_vertices(1200, 0.7);
    let n = x.mesh.vertex_count();
    let (dx, dy) = (distances(&x.mesh), distances(&y.mesh));
    let (sx, sy) = (spectrum(&dx, n), spectrum(&dy, n));
    let on = CorrespondenceOptions::default();
    let off = CorrespondenceOptions {
        zoomout: ZoomOutOptions {
            sharpen: false,
            ..on.zoomout
        },
        ..on
    };
    let run =
        |options| correspond(shape(&dx, &sx, &x.mesh), shape(&dy, &sy, &y.mesh), options).unwrap();
    let (sharpened, zoomed) = (run(on), run(off));
    let has = |c: &isoscope_analysis::Correspondence| {
        c.stages
            .entries
            .iter()
            .any(|(name, _)| name == "sharpened after ZoomOut")
    };
    assert!(
        has(&sharpened) && !has(&zoomed),
        "the stage runs where asked only"
    );
    // The last map is where the local refinement stops; ZoomOut's own is not.
    let refine = |map: &[u32]| refine_locally(&dx, n, &dy, n, map.to_vec(), on.local);
    assert_eq!(refine(&sharpened.map), sharpened.map);
    assert_ne!(refine(&zoomed.map), zoomed.map);
}

#[test]
fn a_cancelled_correspondence_stops_between_stages() {
    use isoscope_analysis::{AnalysisError, Control, correspond_with};
    use std::sync::Mutex;
    /// Records the stages and cancels once the search has begun.
    struct CancelAfterSearch(Mutex<Vec<String>>);
    impl Control for CancelAfterSearch {
        fn stage(&self, name: &str) {
            self.0.lock().unwrap().push(name.into());
        }
        fn cancelled(&self) -> bool {
            self.0.lock().unwrap().iter().any(|s| s == "search")
        }
    }
    let x = shapes::creature_with_vertices(600, 0.0);
    let y = shapes::creature_with_vertices(600, 1.0);
    let n = x.mesh.vertex_count();
    let (dx, dy) = (distances(&x.mesh), distances(&y.mesh));
    let (sx, sy) = (spectrum(&dx, n), spectrum(&dy, n));
    let control = CancelAfterSearch(Mutex::new(Vec::new()));
    let c = correspond_with(
        shape(&dx, &sx, &x.mesh),
        shape(&dy, &sy, &y.mesh),
        CorrespondenceOptions::default(),
        &control,
    );
    assert_eq!(c, Err(AnalysisError::Cancelled));
    assert_eq!(
        *control.0.lock().unwrap(),
        ["ball areas", "bulges", "local neighbourhoods", "search"]
    );
    // Not cancelled, the same call finishes and reports every stage it ran.
    let c = correspond_with(
        shape(&dx, &sx, &x.mesh),
        shape(&dy, &sy, &y.mesh),
        CorrespondenceOptions::default(),
        &isoscope_analysis::Unattended,
    )
    .unwrap();
    assert!(c.stages.total("search") > 0.0);
}

#[test]
fn inputs_that_disagree_in_size_are_errors_not_panics() {
    use isoscope_analysis::{AnalysisError, map_error_at};
    let x = shapes::creature_with_vertices(400, 0.0);
    let n = x.mesh.vertex_count();
    let dx = distances(&x.mesh);
    let sx = spectrum(&dx, n);
    let short = &dx[..dx.len() - 1];
    let bad = correspond(
        shape(short, &sx, &x.mesh),
        shape(&dx, &sx, &x.mesh),
        CorrespondenceOptions::default(),
    );
    match bad {
        Err(AnalysisError::Input(m)) => assert!(m.starts_with("X:"), "{m}"),
        other => panic!("{other:?}"),
    }
    let other = shapes::creature_with_vertices(900, 0.0);
    let bad = correspond(
        shape(&dx, &sx, &x.mesh),
        shape(&dx, &sx, &other.mesh),
        CorrespondenceOptions::default(),
    );
    assert!(matches!(bad, Err(AnalysisError::Input(m)) if m.contains("Y: a mesh of")));
    let map: Vec<u32> = (0..n as u32).collect();
    let points = [0u32, 1, 2];
    let area = x.mesh.total_area();
    let out_of_range = [0u32, 1, n as u32];
    let e = map_error_at(&dx, n, area, &map, &points, &out_of_range, None);
    assert!(matches!(e, Err(AnalysisError::Input(m)) if m.contains("out of range")));
    let e = map_error_at(&dx, n, area, &map, &points, &[0, 1], None);
    assert!(matches!(e, Err(AnalysisError::Input(m)) if m.contains("3 points and 2")));
    assert!(map_error_at(&dx, n, area, &map, &points, &points, None).is_ok());
    // The stable regions' validation: an image out of range is an error, not a panic.
    let stability = vec![0.0; n];
    let regions = isoscope_analysis::stable_regions(
        &dx,
        &dx,
        &sx,
        &map,
        &stability,
        isoscope_analysis::StableOptions::for_areas(area, area),
    );
    let validate = |truth: &[u32]| {
        isoscope_analysis::validate_stable(
            &dx,
            &dx,
            (n, n),
            (&points, truth),
            (&stability, &regions),
            (area, area),
        )
    };
    assert!(
        matches!(validate(&out_of_range), Err(AnalysisError::Input(m)) if m.contains("out of range"))
    );
    assert!(validate(&points).is_ok());
}
