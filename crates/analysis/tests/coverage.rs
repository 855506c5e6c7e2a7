//! Filling the parts of Y a map leaves uncovered: a map of the creature's rest pose to its bent
//! pose (truth: identity) that sends one quarter of the body onto its mirror twin — so two
//! quarters of X land on one of Y and the other is left bare — gets the quarter back; the true
//! map covers Y and is left alone.

use isoscope_analysis::coverage::uncovered;
use isoscope_analysis::distance_refine::mean;
use isoscope_analysis::{
    CoverageOptions, LocalRefineOptions, fill_uncovered, map_error, refine_locally,
};

mod common;

use common::{quarter, rest_and_bent};

#[test]
fn a_quarter_doubled_onto_its_twin_is_moved_back_to_the_bare_part() {
    let (x, y, n, dx, dy) = rest_and_bent();
    let truth: Vec<u32> = (0..n as u32).collect();
    let options = CoverageOptions::default();
    let radius = (options.radius * mean(&dy)) as f32;
    assert!(
        fill_uncovered(&dx, n, &dy, n, &truth, options).is_none(),
        "the true map leaves {} vertices of Y uncovered",
        uncovered(&dy, n, &truth, radius).len()
    );
    let wrong = quarter(&x.mesh);
    let start: Vec<u32> = (0..n)
        .map(|p| if wrong[p] { x.symmetry[p] } else { p as u32 })
        .collect();
    let bare = uncovered(&dy, n, &start, radius).len();
    let area = y.mesh.total_area();
    let before = map_error(&dy, n, area, &start, &truth, Some(&y.symmetry)).unwrap();
    let filled = fill_uncovered(&dx, n, &dy, n, &start, options).expect("a bare quarter");
    // Sharpened as the correspondence does after filling: tethered to the filled images.
    let tethered = LocalRefineOptions {
        tethered: true,
        ..Default::default()
    };
    let filled = refine_locally(&dx, n, &dy, n, filled, tethered);
    let after = map_error(&dy, n, area, &filled, &truth, Some(&y.symmetry)).unwrap();
    let left = uncovered(&dy, n, &filled, radius).len();
    eprintln!(
        "creature 0 → 1, {} of {n} vertices on their twins: {bare} of Y uncovered → {left}, mean error {:.4} → {:.4} ({:.1} % → {:.1} % within 0.25)",
        wrong.iter().filter(|&&w| w).count(),
        before.mean,
        after.mean,
        100.0 * before.within_quarter,
        100.0 * after.within_quarter
    );
    assert!(bare > n / 20, "only {bare} vertices of Y uncovered");
    assert!(before.mean > 0.03, "the damaged map is not damaged");
    assert_eq!(left, 0, "vertices of Y still uncovered");
    assert!(
        !after.flipped,
        "the filled map followed the damaged quarter"
    );
    assert!(
        after.mean <= 0.02,
        "mean error after filling {}",
        after.mean
    );
    assert!(
        after.within_quarter >= 0.999,
        "{} within 0.25",
        after.within_quarter
    );
}
