//! Picking: the vertex under a pixel, by casting the camera ray against the triangles.

use glam::{Mat4, Vec3};

/// Where a ray hits a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// The triangle hit.
    pub triangle: usize,
    /// Its corner nearest to the hit point.
    pub vertex: u32,
    /// The hit point in model coordinates.
    pub point: Vec3,
    /// Distance along the ray (world units).
    pub t: f32,
}

/// The nearest hit of the ray (`origin`, unit `dir`, world space) on a mesh placed by `model`.
pub fn pick(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    model: Mat4,
    origin: Vec3,
    dir: Vec3,
) -> Option<Hit> {
    let inv = model.inverse();
    let o = inv.transform_point3(origin);
    let far = inv.transform_point3(origin + dir);
    let d = far - o;
    let mut best: Option<(f32, usize, Vec3)> = None;
    for (ti, t) in triangles.iter().enumerate() {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let inv_det = 1.0 / det;
        let s = o - a;
        let u = s.dot(p) * inv_det;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(e1);
        let v = d.dot(q) * inv_det;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let dist = e2.dot(q) * inv_det;
        if dist > 0.0 && best.is_none_or(|(bd, _, _)| dist < bd) {
            best = Some((dist, ti, o + d * dist));
        }
    }
    let (t, triangle, point) = best?;
    let corners = triangles[triangle];
    let vertex = *corners
        .iter()
        .min_by(|&&x, &&y| {
            let dx = positions[x as usize].distance_squared(point);
            let dy = positions[y as usize].distance_squared(point);
            dx.total_cmp(&dy)
        })
        .expect("three corners");
    Some(Hit {
        triangle,
        vertex,
        point,
        t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_of_two_layers_and_its_nearest_corner() {
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ];
        let t = vec![[0, 1, 2], [3, 4, 5]];
        let hit = pick(&p, &t, Mat4::IDENTITY, Vec3::new(0.8, 0.1, 5.0), -Vec3::Z).unwrap();
        assert_eq!((hit.triangle, hit.vertex), (1, 4));
        assert!((hit.t - 4.0).abs() < 1e-5);
        let moved = Mat4::from_translation(Vec3::new(10.0, 0.0, 0.0));
        let hit = pick(&p, &t, moved, Vec3::new(10.1, 0.8, 5.0), -Vec3::Z).unwrap();
        assert_eq!(hit.vertex, 5);
        assert!(pick(&p, &t, Mat4::IDENTITY, Vec3::new(3.0, 3.0, 5.0), -Vec3::Z).is_none());
    }
}
