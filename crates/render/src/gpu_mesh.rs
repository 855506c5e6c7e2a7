//! A mesh on the GPU for drawing: positions and normals, one scalar and one colour per vertex
//! (each in its own buffer, so changing the shown field rewrites 4 bytes per vertex), triangle
//! and edge index buffers.

use glam::Vec3;
use isoscope_mesh::TriMesh;
use wgpu::util::DeviceExt;

/// Position and normal of a vertex, as the vertex shader reads them.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct VertexPn {
    /// Position.
    pub position: [f32; 3],
    /// Unit normal (area-weighted mean of the incident faces).
    pub normal: [f32; 3],
}

/// Area-weighted vertex normals (zero for isolated vertices).
pub fn vertex_normals(mesh: &TriMesh) -> Vec<Vec3> {
    let p: Vec<Vec3> = mesh.positions.iter().map(|q| to_vec3(*q)).collect();
    let mut n = vec![Vec3::ZERO; p.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i as usize);
        let f = (p[b] - p[a]).cross(p[c] - p[a]);
        n[a] += f;
        n[b] += f;
        n[c] += f;
    }
    n.iter().map(|v| v.normalize_or_zero()).collect()
}

/// f64 point to f32 vector.
pub fn to_vec3(p: [f64; 3]) -> Vec3 {
    Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

/// The unique undirected edges of a mesh, as a line-list index buffer wants them.
pub fn edge_indices(mesh: &TriMesh) -> Vec<u32> {
    let mut edges: Vec<(u32, u32)> = mesh
        .triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges.into_iter().flat_map(|(a, b)| [a, b]).collect()
}

/// Vertex and index buffers of one mesh.
#[derive(Debug)]
pub struct GpuMesh {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) scalars: wgpu::Buffer,
    pub(crate) colors: wgpu::Buffer,
    pub(crate) triangles: wgpu::Buffer,
    pub(crate) edges: wgpu::Buffer,
    pub(crate) triangle_indices: u32,
    pub(crate) edge_indices: u32,
    vertex_count: usize,
}

impl GpuMesh {
    /// Uploads `mesh` with all scalars zero and all colours white.
    pub fn new(device: &wgpu::Device, mesh: &TriMesh) -> Self {
        let normals = vertex_normals(mesh);
        let vertices: Vec<VertexPn> = mesh
            .positions
            .iter()
            .zip(&normals)
            .map(|(p, n)| VertexPn {
                position: to_vec3(*p).to_array(),
                normal: n.to_array(),
            })
            .collect();
        let n = vertices.len();
        let buffer = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let vertex = wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST;
        let tris: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        let edges = edge_indices(mesh);
        GpuMesh {
            vertices: buffer("mesh vertices", bytemuck::cast_slice(&vertices), vertex),
            scalars: buffer("mesh scalars", &vec![0u8; n * 4], vertex),
            colors: buffer("mesh colours", &vec![255u8; n * 4], vertex),
            triangles: buffer(
                "mesh triangles",
                bytemuck::cast_slice(&tris),
                wgpu::BufferUsages::INDEX,
            ),
            edges: buffer(
                "mesh edges",
                bytemuck::cast_slice(&edges),
                wgpu::BufferUsages::INDEX,
            ),
            triangle_indices: tris.len() as u32,
            edge_indices: edges.len() as u32,
            vertex_count: n,
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Replaces the per-vertex scalars (one per vertex; extra or missing entries are an error).
    pub fn set_scalars(
        &self,
        queue: &wgpu::Queue,
        values: &[f32],
    ) -> Result<(), crate::RenderError> {
        self.check(values.len())?;
        queue.write_buffer(&self.scalars, 0, bytemuck::cast_slice(values));
        Ok(())
    }

    /// Replaces the per-vertex colours (sRGB bytes).
    pub fn set_colors(
        &self,
        queue: &wgpu::Queue,
        colors: &[[u8; 3]],
    ) -> Result<(), crate::RenderError> {
        self.check(colors.len())?;
        let rgba: Vec<[u8; 4]> = colors.iter().map(|c| [c[0], c[1], c[2], 255]).collect();
        queue.write_buffer(&self.colors, 0, bytemuck::cast_slice(&rgba));
        Ok(())
    }

    fn check(&self, len: usize) -> Result<(), crate::RenderError> {
        if len != self.vertex_count {
            return Err(crate::RenderError::FieldLength {
                values: len,
                vertices: self.vertex_count,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_of_a_quad() {
        let m = TriMesh::new(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        );
        assert_eq!(edge_indices(&m), vec![0, 1, 0, 2, 0, 3, 1, 2, 2, 3]);
        let n = vertex_normals(&m);
        assert!(n.iter().all(|v| (*v - Vec3::Z).length() < 1e-6));
    }
}
