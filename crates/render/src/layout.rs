//! Placing several meshes in one view: each centred, then laid side by side along an axis.

use glam::{Mat4, Vec3};
use isoscope_mesh::TriMesh;

/// Bounding box of a mesh, f32.
pub fn bounds(mesh: &TriMesh) -> (Vec3, Vec3) {
    let b = mesh.bbox();
    (
        crate::gpu_mesh::to_vec3(b.min),
        crate::gpu_mesh::to_vec3(b.max),
    )
}

/// The rotation that brings a model whose up axis is z (as TOSCA's) to the y-up view.
pub fn z_up_to_y_up() -> Mat4 {
    Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2)
}

/// Bounding box of the points `p` of a mesh seen through `model`.
pub fn transformed_bounds(model: Mat4, points: impl Iterator<Item = Vec3>) -> (Vec3, Vec3) {
    points.fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| {
            let q = model.transform_point3(p);
            (lo.min(q), hi.max(q))
        },
    )
}

/// The view of a shape's broad side (y up): the camera yaw and the screen's horizontal axis to
/// lay several shapes along. From +z when the box is thinner in z than in x, from +x otherwise.
pub fn broadside(b: (Vec3, Vec3)) -> (f32, Vec3) {
    let (lo, hi) = b;
    if (hi.z - lo.z) > (hi.x - lo.x) {
        (std::f32::consts::FRAC_PI_2, -Vec3::Z)
    } else {
        (0.0, Vec3::X)
    }
}

/// A camera on the broad side of the placed shapes (a little from the right and above),
/// framing all their points.
pub fn framing(
    first: (Vec3, Vec3),
    points: impl Iterator<Item = Vec3> + Clone,
) -> crate::OrbitCamera {
    let mut camera = crate::OrbitCamera::fit_points(points);
    camera.yaw = broadside(first).0 + 0.3;
    camera.pitch = 0.25;
    camera
}

/// Model matrices that put the boxes side by side along +x (`gap` × the widest box apart) and
/// the bounding box of the result.
pub fn side_by_side(boxes: &[(Vec3, Vec3)], gap: f32) -> (Vec<Mat4>, (Vec3, Vec3)) {
    side_by_side_along(boxes, gap, Vec3::X)
}

/// [`side_by_side`] along the axis-aligned unit vector `dir` (±x or ±z): the first box at the
/// negative end.
pub fn side_by_side_along(
    boxes: &[(Vec3, Vec3)],
    gap: f32,
    dir: Vec3,
) -> (Vec<Mat4>, (Vec3, Vec3)) {
    let axis = if dir.x.abs() > dir.z.abs() { 0 } else { 2 };
    let sign = if dir[axis] < 0.0 { -1.0 } else { 1.0 };
    let extent = |(lo, hi): &(Vec3, Vec3)| hi[axis] - lo[axis];
    let widest = boxes.iter().map(extent).fold(0.0, f32::max);
    let width: f32 =
        boxes.iter().map(extent).sum::<f32>() + gap * widest * (boxes.len().max(1) - 1) as f32;
    let mut x = -width * 0.5;
    let mut lo_all = Vec3::splat(f32::INFINITY);
    let mut hi_all = Vec3::splat(f32::NEG_INFINITY);
    let models = boxes
        .iter()
        .map(|(lo, hi)| {
            let centre = (*lo + *hi) * 0.5;
            let half = (*hi - *lo) * 0.5;
            let mut along = Vec3::ZERO;
            along[axis] = sign * (x + half[axis]);
            let offset = along - centre;
            x += 2.0 * half[axis] + gap * widest;
            lo_all = lo_all.min(*lo + offset);
            hi_all = hi_all.max(*hi + offset);
            Mat4::from_translation(offset)
        })
        .collect();
    (models, (lo_all, hi_all))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_unit_boxes_do_not_overlap() {
        let b = (Vec3::ZERO, Vec3::ONE);
        let (m, (lo, hi)) = side_by_side(&[b, b], 0.5);
        let a = m[0].transform_point3(Vec3::ONE).x;
        let c = m[1].transform_point3(Vec3::ZERO).x;
        assert!((c - a - 0.5).abs() < 1e-6);
        assert!((lo.x + 1.25).abs() < 1e-6 && (hi.x - 1.25).abs() < 1e-6);
        let (m, _) = side_by_side_along(&[b, b], 0.5, -Vec3::Z);
        assert!(m[0].transform_point3(Vec3::ZERO).z > m[1].transform_point3(Vec3::ZERO).z);
    }
}
