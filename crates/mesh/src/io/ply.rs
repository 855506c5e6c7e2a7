//! PLY reader (ASCII, binary little and big endian) and writer (with named per-vertex scalars and
//! colours, as MeshLab, polyscope and trimesh read them).
//!
//! The reader takes vertex `x y z` of any scalar type and face lists named `vertex_indices` or
//! `vertex_index` with any integer count and item types; other properties and elements are
//! skipped. Declared element counts are checked against the body size before any allocation.

use std::io::Write;
use std::path::Path;

use super::text::{check_index, fan, show};
use crate::error::{Location, MeshError, Result};
use crate::repair::RawMesh;
use crate::trimesh::TriMesh;

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &[u8]) -> Option<Scalar> {
        Some(match name {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar {
        name: Vec<u8>,
        ty: Scalar,
    },
    List {
        name: Vec<u8>,
        count: Scalar,
        item: Scalar,
    },
}

#[derive(Debug, Clone)]
struct Element {
    name: Vec<u8>,
    count: usize,
    props: Vec<Property>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    Little,
    Big,
}

struct Header {
    format: Format,
    elements: Vec<Element>,
    body: usize,
}

fn header_err(path: &Path, line: usize, msg: impl Into<String>) -> MeshError {
    MeshError::parse(path, Location::Line(line), msg)
}

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header> {
    let mut pos = 0;
    let mut line_no = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= bytes.len() {
            return Err(header_err(
                path,
                line_no,
                "truncated header: no end_header line",
            ));
        }
        let rest = &bytes[pos..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| header_err(path, line_no + 1, "truncated header: no end_header line"))?;
        let line = rest[..end].trim_ascii();
        pos += end + 1;
        line_no += 1;
        let mut toks = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty());
        let first = toks.next().unwrap_or_default();
        if line_no == 1 {
            if first != b"ply" {
                return Err(header_err(
                    path,
                    1,
                    format!("expected \"ply\", found {:?}", show(line)),
                ));
            }
            continue;
        }
        match first {
            b"format" => {
                format = Some(match toks.next().unwrap_or_default() {
                    b"ascii" => Format::Ascii,
                    b"binary_little_endian" => Format::Little,
                    b"binary_big_endian" => Format::Big,
                    other => {
                        return Err(header_err(
                            path,
                            line_no,
                            format!("unknown PLY format {:?}", show(other)),
                        ));
                    }
                })
            }
            b"comment" | b"obj_info" | b"" => {}
            b"element" => {
                let name = toks.next().unwrap_or_default().to_vec();
                let count = toks
                    .next()
                    .and_then(|t| std::str::from_utf8(t).ok())
                    .and_then(|s| s.parse::<u64>().ok())
                    .and_then(|c| usize::try_from(c).ok())
                    .ok_or_else(|| {
                        header_err(
                            path,
                            line_no,
                            format!("element {:?}: bad count", show(&name)),
                        )
                    })?;
                elements.push(Element {
                    name,
                    count,
                    props: Vec::new(),
                });
            }
            b"property" => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| header_err(path, line_no, "property before any element"))?;
                let t = toks.next().unwrap_or_default();
                let prop = if t == b"list" {
                    let c = toks.next().unwrap_or_default();
                    let i = toks.next().unwrap_or_default();
                    let (count, item) = match (Scalar::parse(c), Scalar::parse(i)) {
                        (Some(c), Some(i)) if c.is_integer() => (c, i),
                        _ => {
                            return Err(header_err(
                                path,
                                line_no,
                                format!("bad list property types {:?} {:?}", show(c), show(i)),
                            ));
                        }
                    };
                    let name = toks.next().unwrap_or_default().to_vec();
                    Property::List { name, count, item }
                } else {
                    let ty = Scalar::parse(t).ok_or_else(|| {
                        header_err(
                            path,
                            line_no,
                            format!("unknown property type {:?}", show(t)),
                        )
                    })?;
                    Property::Scalar {
                        name: toks.next().unwrap_or_default().to_vec(),
                        ty,
                    }
                };
                el.props.push(prop);
            }
            b"end_header" => break,
            other => {
                return Err(header_err(
                    path,
                    line_no,
                    format!("unknown header line {:?}", show(other)),
                ));
            }
        }
    }
    let format = format.ok_or_else(|| header_err(path, line_no, "no format line in the header"))?;
    if let Some(e) = elements.iter().find(|e| e.props.is_empty() && e.count > 0) {
        return Err(header_err(
            path,
            line_no,
            format!(
                "element {:?} declares {} records but no properties",
                show(&e.name),
                e.count
            ),
        ));
    }
    Ok(Header {
        format,
        elements,
        body: pos,
    })
}

/// Reads scalars from the body, ASCII tokens or binary values, with positions for errors.
struct Body<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
    format: Format,
    start_line: usize,
}

impl<'a> Body<'a> {
    fn location(&self) -> Location {
        match self.format {
            Format::Ascii => Location::Line(self.start_line + self.line),
            _ => Location::Byte(self.pos as u64),
        }
    }

    fn token(&mut self) -> Option<&'a [u8]> {
        while self.pos < self.data.len() && self.data[self.pos].is_ascii_whitespace() {
            if self.data[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.data.len() && !self.data[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.data[start..self.pos])
    }

    /// Reads one scalar as f64; `None` at the end of data; `Err(token)` for a bad ASCII token.
    fn read(&mut self, ty: Scalar) -> std::result::Result<Option<f64>, String> {
        if self.format == Format::Ascii {
            let Some(tok) = self.token() else {
                return Ok(None);
            };
            let s = std::str::from_utf8(tok).map_err(|_| show(tok))?;
            let v = if ty.is_integer() {
                s.parse::<i64>().map(|v| v as f64).map_err(|_| show(tok))?
            } else {
                s.parse::<f64>().map_err(|_| show(tok))?
            };
            return Ok(Some(v));
        }
        let n = ty.size();
        if self.pos + n > self.data.len() {
            return Ok(None);
        }
        let b = &self.data[self.pos..self.pos + n];
        self.pos += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.format == Format::Big {
            a[..n].reverse();
        }
        Ok(Some(match ty {
            Scalar::I8 => a[0] as i8 as f64,
            Scalar::U8 => a[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a),
        }))
    }
}

/// Parses a PLY file.
pub fn read(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    read_with_fields(bytes, path).map(|(raw, _)| raw)
}

/// Vertex properties that are geometry or colour, not scalar fields.
const NOT_FIELDS: [&[u8]; 10] = [
    b"x", b"y", b"z", b"nx", b"ny", b"nz", b"red", b"green", b"blue", b"alpha",
];

/// Parses a PLY file and also returns every other scalar vertex property (not position, normal
/// or colour) as a named per-vertex field, in file vertex order.
pub fn read_with_fields(bytes: &[u8], path: &Path) -> Result<(RawMesh, Vec<VertexField>)> {
    let header = parse_header(bytes, path)?;
    let header_lines = bytes[..header.body].iter().filter(|&&b| b == b'\n').count();
    let body_len = (bytes.len() - header.body) as u128;
    let mut need: u128 = 0;
    for el in &header.elements {
        let per: u128 = el
            .props
            .iter()
            .map(|p| match (header.format, p) {
                (Format::Ascii, _) => 2,
                (_, Property::Scalar { ty, .. }) => ty.size() as u128,
                (_, Property::List { count, .. }) => count.size() as u128,
            })
            .sum();
        need += per * el.count as u128;
    }
    if need > body_len + 1 {
        let counts: Vec<String> = header
            .elements
            .iter()
            .map(|e| format!("{} {}", e.count, String::from_utf8_lossy(&e.name)))
            .collect();
        return Err(MeshError::parse(
            path,
            Location::Line(header_lines),
            format!(
                "header declares {}, which need at least {need} bytes, but the body has {body_len}",
                counts.join(", ")
            ),
        ));
    }
    let vertex_el = header
        .elements
        .iter()
        .position(|e| e.name == b"vertex")
        .ok_or_else(|| {
            MeshError::parse(path, Location::File, "no \"vertex\" element in the header")
        })?;
    let xyz: Vec<Option<usize>> = [b"x", b"y", b"z"]
        .iter()
        .map(|n| {
            header.elements[vertex_el]
                .props
                .iter()
                .position(|p| matches!(p, Property::Scalar { name, .. } if name == n))
        })
        .collect();
    if xyz.iter().any(Option::is_none) {
        return Err(MeshError::parse(
            path,
            Location::File,
            "vertex element lacks scalar x, y or z",
        ));
    }
    let xyz: Vec<usize> = xyz.into_iter().flatten().collect();
    let nv = header.elements[vertex_el].count;
    let field_props: Vec<(usize, String)> = header.elements[vertex_el]
        .props
        .iter()
        .enumerate()
        .filter_map(|(i, p)| match p {
            Property::Scalar { name, .. } if !NOT_FIELDS.contains(&name.as_slice()) => {
                Some((i, String::from_utf8_lossy(name).into_owned()))
            }
            _ => None,
        })
        .collect();
    let mut fields: Vec<VertexField> = field_props
        .iter()
        .map(|(_, name)| VertexField {
            name: name.clone(),
            values: Vec::with_capacity(nv.min(body_len as usize)),
        })
        .collect();

    let mut body = Body {
        data: &bytes[header.body..],
        pos: 0,
        line: 0,
        format: header.format,
        start_line: header_lines + 1,
    };
    let mut positions = Vec::with_capacity(nv);
    let mut triangles = Vec::new();
    let mut faces_seen = 0usize;
    let mut polygons = 0usize;
    let mut has_faces = false;
    let mut values: Vec<f64> = Vec::new();
    let mut corners: Vec<u32> = Vec::new();
    for (ei, el) in header.elements.iter().enumerate() {
        let ename = String::from_utf8_lossy(&el.name).into_owned();
        // A second element named "vertex" (found by fuzzing) is skipped like any other element.
        let is_vertex = ei == vertex_el;
        let face_list = (el.name == b"face")
            .then(|| {
                el.props.iter().position(|p| {
                    matches!(p, Property::List { name, .. } if name == b"vertex_indices" || name == b"vertex_index")
                })
            })
            .flatten();
        if el.name == b"face" && face_list.is_none() {
            return Err(MeshError::parse(
                path,
                Location::File,
                "face element has no vertex_indices (or vertex_index) list",
            ));
        }
        if face_list.is_some() {
            has_faces = true;
            triangles.reserve(el.count.min(body_len as usize / 4));
        }
        for r in 0..el.count {
            let loc = body.location();
            values.clear();
            for (pi, p) in el.props.iter().enumerate() {
                let bad = |body: &Body, what: String| {
                    MeshError::parse(path, body.location(), format!("{ename} {r}: {what}"))
                };
                let trunc = |body: &Body| {
                    MeshError::parse(
                        path,
                        body.location(),
                        format!(
                            "truncated: {ename} {r} of {} ends past the end of the file",
                            el.count
                        ),
                    )
                };
                match p {
                    Property::Scalar { ty, .. } => {
                        let v = body
                            .read(*ty)
                            .map_err(|t| bad(&body, format!("expected a number, found {t:?}")))?
                            .ok_or_else(|| trunc(&body))?;
                        values.push(v);
                    }
                    Property::List { count, item, .. } => {
                        let k = body
                            .read(*count)
                            .map_err(|t| {
                                bad(&body, format!("expected a list length, found {t:?}"))
                            })?
                            .ok_or_else(|| trunc(&body))?;
                        if k < 0.0 {
                            return Err(bad(&body, format!("negative list length {k}")));
                        }
                        let k = k as usize;
                        let remaining = body.data.len() - body.pos;
                        let min_item = if header.format == Format::Ascii {
                            2
                        } else {
                            item.size()
                        };
                        if k.saturating_mul(min_item) > remaining + 1 {
                            return Err(trunc(&body));
                        }
                        values.push(0.0); // keeps `values` aligned with property indices
                        let is_faces = Some(pi) == face_list;
                        if is_faces {
                            corners.clear();
                        }
                        for c in 0..k {
                            let loc = body.location();
                            let v = body
                                .read(*item)
                                .map_err(|t| bad(&body, format!("expected an index, found {t:?}")))?
                                .ok_or_else(|| trunc(&body))?;
                            if is_faces {
                                if !item.is_integer() && v.fract() != 0.0 {
                                    return Err(bad(
                                        &body,
                                        format!("corner {c}: index {v} is not an integer"),
                                    ));
                                }
                                corners.push(check_index(v as i64, nv, path, loc, faces_seen)?);
                            }
                        }
                        if is_faces {
                            if k < 3 {
                                return Err(MeshError::parse(
                                    path,
                                    loc,
                                    format!(
                                        "face {faces_seen}: {k} corners (a face needs at least 3)"
                                    ),
                                ));
                            }
                            if k > 3 {
                                polygons += 1;
                            }
                            fan(&corners, &mut triangles);
                            faces_seen += 1;
                        }
                    }
                }
            }
            if is_vertex {
                let p = [values[xyz[0]], values[xyz[1]], values[xyz[2]]];
                if let Some(k) = p.iter().position(|c| !c.is_finite()) {
                    return Err(MeshError::parse(
                        path,
                        loc,
                        format!("vertex {r}: coordinate {k} is not finite ({})", p[k]),
                    ));
                }
                positions.push(p);
                for ((i, _), f) in field_props.iter().zip(&mut fields) {
                    f.values.push(values[*i] as f32);
                }
            }
        }
    }
    if !has_faces {
        return Err(MeshError::parse(
            path,
            Location::File,
            "no \"face\" element: a point cloud, not a mesh",
        ));
    }
    Ok((
        RawMesh {
            positions,
            triangles,
            source_faces: faces_seen,
            polygons_triangulated: polygons,
        },
        fields,
    ))
}

/// A named per-vertex scalar written as a PLY `float` property (e.g. `dist`, `phi_2`, `sym_err`).
#[derive(Debug, Clone, PartialEq)]
pub struct VertexField {
    /// Property name (letters, digits and `_`).
    pub name: String,
    /// One value per vertex.
    pub values: Vec<f32>,
}

/// Options of the PLY writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlyOptions {
    /// Write ASCII instead of binary little endian.
    pub ascii: bool,
    /// Write positions as `double` instead of `float`.
    pub double: bool,
}

/// Writes `mesh` as PLY with optional named per-vertex fields and RGB colours.
pub fn write(
    mesh: &TriMesh,
    fields: &[VertexField],
    colors: Option<&[[u8; 3]]>,
    options: PlyOptions,
    w: &mut dyn Write,
) -> std::io::Result<()> {
    let n = mesh.positions.len();
    for f in fields {
        let ok_name = !f.name.is_empty()
            && f.name
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_')
            && !matches!(f.name.as_str(), "x" | "y" | "z" | "red" | "green" | "blue");
        if f.values.len() != n || !ok_name {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "field {:?}: {} values for {n} vertices (names: letters, digits, _; not x/y/z/red/green/blue)",
                    f.name,
                    f.values.len()
                ),
            ));
        }
    }
    if colors.is_some_and(|c| c.len() != n) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} colours for {n} vertices", colors.map_or(0, <[_]>::len)),
        ));
    }
    let ptype = if options.double { "double" } else { "float" };
    writeln!(w, "ply")?;
    writeln!(
        w,
        "format {} 1.0",
        if options.ascii {
            "ascii"
        } else {
            "binary_little_endian"
        }
    )?;
    writeln!(w, "comment written by isoscope")?;
    writeln!(w, "element vertex {n}")?;
    for c in ["x", "y", "z"] {
        writeln!(w, "property {ptype} {c}")?;
    }
    for f in fields {
        writeln!(w, "property float {}", f.name)?;
    }
    if colors.is_some() {
        for c in ["red", "green", "blue"] {
            writeln!(w, "property uchar {c}")?;
        }
    }
    writeln!(w, "element face {}", mesh.triangles.len())?;
    writeln!(w, "property list uchar int vertex_indices")?;
    writeln!(w, "end_header")?;
    if options.ascii {
        let mut line = String::new();
        for (i, p) in mesh.positions.iter().enumerate() {
            use std::fmt::Write as _;
            line.clear();
            for c in p {
                if options.double {
                    let _ = write!(line, "{c} ");
                } else {
                    let _ = write!(line, "{} ", *c as f32);
                }
            }
            for f in fields {
                let _ = write!(line, "{} ", f.values[i]);
            }
            if let Some(c) = colors {
                let _ = write!(line, "{} {} {} ", c[i][0], c[i][1], c[i][2]);
            }
            writeln!(w, "{}", line.trim_end())?;
        }
        for t in &mesh.triangles {
            writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?;
        }
    } else {
        let mut buf = Vec::with_capacity(64);
        for (i, p) in mesh.positions.iter().enumerate() {
            buf.clear();
            for c in p {
                if options.double {
                    buf.extend_from_slice(&c.to_le_bytes());
                } else {
                    buf.extend_from_slice(&(*c as f32).to_le_bytes());
                }
            }
            for f in fields {
                buf.extend_from_slice(&f.values[i].to_le_bytes());
            }
            if let Some(c) = colors {
                buf.extend_from_slice(&c[i]);
            }
            w.write_all(&buf)?;
        }
        for t in &mesh.triangles {
            buf.clear();
            buf.push(3);
            for &v in t {
                buf.extend_from_slice(&(v as i32).to_le_bytes());
            }
            w.write_all(&buf)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> TriMesh {
        TriMesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]],
            vec![[0, 1, 2]],
        )
    }

    #[test]
    fn binary_and_ascii_round_trip_with_fields() {
        let m = tri();
        let fields = vec![VertexField {
            name: "dist".into(),
            values: vec![0.0, 1.0, 2.5],
        }];
        for ascii in [false, true] {
            let mut buf = Vec::new();
            let opts = PlyOptions {
                ascii,
                double: false,
            };
            write(&m, &fields, Some(&[[255, 0, 0]; 3]), opts, &mut buf).unwrap();
            let (r, back) = read_with_fields(&buf, Path::new("t.ply")).unwrap();
            assert_eq!(r.positions, m.positions);
            assert_eq!(r.triangles, m.triangles);
            assert_eq!(back, fields, "scalars come back, colours are not fields");
        }
    }

    #[test]
    fn big_endian_double_and_vertex_index() {
        let mut buf = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uint8 uint16 vertex_index\nend_header\n".to_vec();
        for p in tri().positions {
            for c in p {
                buf.extend_from_slice(&c.to_be_bytes());
            }
        }
        buf.push(3);
        for v in [0u16, 1, 2] {
            buf.extend_from_slice(&v.to_be_bytes());
        }
        let r = read(&buf, Path::new("be.ply")).unwrap();
        assert_eq!(r.positions, tri().positions);
        assert_eq!(r.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn list_property_before_xyz() {
        let r = read(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty list uchar float tag\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n1 9 0 0 0\n0 1 0 0\n2 7 7 0 1 0\n3 0 1 2\n", Path::new("l.ply")).unwrap();
        assert_eq!(
            r.positions,
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        );
    }

    #[test]
    fn bad_inputs() {
        let mut buf = Vec::new();
        write(&tri(), &[], None, PlyOptions::default(), &mut buf).unwrap();
        let e = read(&buf[..buf.len() - 3], Path::new("t.ply"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated") && e.contains("face 0"), "{e}");
        let e = read(
            b"ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\nend_header\n0\n",
            Path::new("a.ply"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("99999999999 vertex") && e.contains("bytes"),
            "{e}"
        );
        let e = read(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", Path::new("a.ply"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.ply:13") && e.contains("index 3 out of range"),
            "{e}"
        );
        let e = read(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n", Path::new("a.ply"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("point cloud"), "{e}");
        let e = read(
            b"ply\nformat binary_little_endian 1.0\nelement junk 999999999999999\nend_header\n",
            Path::new("j.ply"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("no properties"), "{e}");
        let e = read(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n0 nan 0\n", Path::new("a.ply"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("vertex 0") && e.contains("not finite"), "{e}");
    }
}
