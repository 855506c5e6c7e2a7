//! The orbit camera: a target point, a distance, yaw and pitch; fit to a bounding box, orbit,
//! pan, zoom, and the ray under a pixel for picking.

use glam::{Mat4, Vec2, Vec3};

/// An orbit camera looking at `target` from `distance` away, y up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// The point orbited around.
    pub target: Vec3,
    /// Distance from the eye to the target.
    pub distance: f32,
    /// Rotation about the up axis, radians.
    pub yaw: f32,
    /// Elevation, radians, within (−π/2, π/2).
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Radius of the scene (sets the clipping planes).
    pub scene_radius: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            target: Vec3::ZERO,
            distance: 3.0,
            yaw: 0.6,
            pitch: 0.3,
            fov_y: 40f32.to_radians(),
            scene_radius: 1.0,
        }
    }
}

impl OrbitCamera {
    /// A camera that frames the box `[min, max]`, seen from front-right and above.
    pub fn fit(min: Vec3, max: Vec3) -> Self {
        let mut c = OrbitCamera::default();
        c.fit_to(min, max);
        c
    }

    /// Re-frames the box `[min, max]` keeping the viewing direction.
    pub fn fit_to(&mut self, min: Vec3, max: Vec3) {
        self.fit_sphere((min + max) * 0.5, (max - min).length() * 0.5);
    }

    /// Re-frames the ball of `radius` about `center` keeping the viewing direction.
    pub fn fit_sphere(&mut self, center: Vec3, radius: f32) {
        let radius = radius.max(1e-6);
        self.target = center;
        self.scene_radius = radius;
        self.distance = radius / (self.fov_y * 0.5).sin() * 1.02;
    }

    /// A camera framing the points tightly (their bounding ball about the box centre).
    pub fn fit_points(points: impl Iterator<Item = Vec3> + Clone) -> Self {
        let (lo, hi) = points.clone().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
        let center = (lo + hi) * 0.5;
        let radius = points.map(|p| p.distance(center)).fold(0.0, f32::max);
        let mut c = OrbitCamera::default();
        c.fit_sphere(center, radius);
        c
    }

    /// Where the eye is.
    pub fn eye(&self) -> Vec3 {
        let dir = Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        );
        self.target + dir * self.distance
    }

    /// World → view matrix.
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// Vertical field of view for a viewport of `aspect` (width / height): `fov_y`, widened on a
    /// portrait viewport so that `fov_y` is the narrower of the two angles and a fit stays in view.
    pub fn vertical_fov(&self, aspect: f32) -> f32 {
        if aspect >= 1.0 {
            self.fov_y
        } else {
            2.0 * ((self.fov_y * 0.5).tan() / aspect.max(1e-3)).atan()
        }
    }

    /// View → clip matrix (depth in [0, 1], as wgpu expects).
    pub fn projection(&self, aspect: f32) -> Mat4 {
        let near = (self.distance - self.scene_radius * 2.0).max(self.scene_radius * 0.01);
        let far = self.distance + self.scene_radius * 4.0;
        glam::camera::rh::proj::directx::perspective(
            self.vertical_fov(aspect),
            aspect.max(1e-3),
            near,
            far,
        )
    }

    /// World → clip matrix.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection(aspect) * self.view()
    }

    /// Rotates by a drag of `delta` pixels (a full drag across 600 px is about half a turn).
    pub fn orbit(&mut self, delta: Vec2) {
        self.yaw -= delta.x * 0.005;
        self.pitch = (self.pitch + delta.y * 0.005).clamp(-1.55, 1.55);
    }

    /// Moves the target in the view plane by a drag of `delta` pixels in a `size` view.
    pub fn pan(&mut self, delta: Vec2, size: Vec2) {
        let view = self.view();
        let right = view.row(0).truncate();
        let up = view.row(1).truncate();
        let fov = self.vertical_fov(size.x / size.y.max(1.0));
        let per_pixel = 2.0 * self.distance * (fov * 0.5).tan() / size.y.max(1.0);
        self.target += (-right * delta.x + up * delta.y) * per_pixel;
    }

    /// Multiplies the distance by `factor` (below 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        self.distance =
            (self.distance * factor).clamp(self.scene_radius * 0.05, self.scene_radius * 50.0);
    }

    /// The ray (origin, unit direction) through pixel `pixel` of a `size` viewport (origin top left).
    pub fn ray(&self, pixel: Vec2, size: Vec2) -> (Vec3, Vec3) {
        let ndc = Vec2::new(
            2.0 * pixel.x / size.x.max(1.0) - 1.0,
            1.0 - 2.0 * pixel.y / size.y.max(1.0),
        );
        let inv = self.view_projection(size.x / size.y.max(1.0)).inverse();
        let near = inv.project_point3(ndc.extend(0.0));
        let far = inv.project_point3(ndc.extend(1.0));
        (near, (far - near).normalize())
    }

    /// The pixel where world point `p` appears in a `size` viewport, if in front of the eye.
    pub fn project(&self, p: Vec3, size: Vec2) -> Option<Vec2> {
        let clip = self.view_projection(size.x / size.y.max(1.0)) * p.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        Some(Vec2::new(
            (ndc.x + 1.0) * 0.5 * size.x,
            (1.0 - ndc.y) * 0.5 * size.y,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ray_through_a_projected_point_passes_through_it() {
        let mut c = OrbitCamera::fit(Vec3::splat(-1.0), Vec3::splat(1.0));
        c.orbit(Vec2::new(120.0, -40.0));
        c.pan(Vec2::new(10.0, 5.0), Vec2::new(640.0, 400.0));
        let size = Vec2::new(640.0, 400.0);
        let p = Vec3::new(0.3, -0.2, 0.5);
        let px = c.project(p, size).unwrap();
        let (o, d) = c.ray(px, size);
        let closest = o + d * (p - o).dot(d);
        assert!((closest - p).length() < 2e-3, "{closest} vs {p}");
    }

    #[test]
    fn fit_sees_the_whole_box() {
        let c = OrbitCamera::fit(Vec3::new(-2.0, 0.0, -1.0), Vec3::new(2.0, 1.0, 1.0));
        let size = Vec2::new(300.0, 500.0);
        for corner in [
            Vec3::new(-2.0, 0.0, -1.0),
            Vec3::new(2.0, 1.0, 1.0),
            Vec3::new(2.0, 0.0, 1.0),
        ] {
            let px = c.project(corner, size).unwrap();
            assert!(
                px.x >= 0.0 && px.x <= 300.0 && px.y >= 0.0 && px.y <= 500.0,
                "{px}"
            );
        }
    }
}
