//! Scenes for `lpv`: what the renderer draws, in world space and physical units. CPU only.
//!
//! Units: metres, +Y up, right-handed. Light intensities are radiometric: a directional
//! light's `irradiance` is W/m^2 on a surface perpendicular to it.

mod atrium;
mod cornell;
mod texture;
mod thin_wall;

pub use texture::{MipLevel, Texture};
mod gltf_import;

pub use gltf_import::Warnings;

use glam::Vec3;

/// A Lambertian material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Linear diffuse albedo (the BRDF is `base_color / pi`).
    pub base_color: Vec3,
    /// Both faces shade (normals are flipped towards the viewer); otherwise back faces are culled.
    pub double_sided: bool,
    /// Index into `Scene::textures`: sRGB colour multiplied with `base_color`, alpha with
    /// `alpha`.
    pub base_color_texture: Option<usize>,
    /// Opacity factor (glTF baseColorFactor.a).
    pub alpha: f32,
    /// alphaMode MASK: texels whose alpha (times `alpha`) is below the cutoff are holes in
    /// every pass (G-buffer, shadow map, RSM).
    pub alpha_cutoff: Option<f32>,
    /// Index into `Scene::textures` of a tangent-space normal map (glTF convention: +Y up in
    /// texture space); used only on meshes with tangents.
    pub normal_texture: Option<usize>,
    /// glTF normalTexture.scale: scales the map's X and Y.
    pub normal_scale: f32,
    /// glTF metallicFactor (0 to 1): the specular reflectance at normal incidence is
    /// `mix(0.04, base_color, metallic)` (the glossy term, `render.glossy`). The diffuse term
    /// stays `base_color / pi` (see docs/technique.md 5d).
    pub metallic: f32,
    /// glTF roughnessFactor (0 to 1; GGX alpha = roughness^2): how wide the glossy lobe is.
    pub roughness: f32,
    /// Index into `Scene::textures` (linear data) of glTF's metallicRoughnessTexture: its green
    /// channel multiplies `roughness`, its blue `metallic`.
    pub metallic_roughness_texture: Option<usize>,
}

impl Material {
    /// An opaque, untextured Lambertian material.
    pub fn diffuse(name: &str, base_color: Vec3, double_sided: bool) -> Self {
        Self {
            name: name.into(),
            base_color,
            double_sided,
            base_color_texture: None,
            alpha: 1.0,
            alpha_cutoff: None,
            normal_texture: None,
            normal_scale: 1.0,
            metallic: 0.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
        }
    }
}

/// Triangles in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    /// Unit normals, one per position.
    pub normals: Vec<Vec3>,
    /// Texture coordinates, one per position (zero where the file has none).
    pub uvs: Vec<glam::Vec2>,
    /// Unit tangents (xyz) and bitangent sign (w), one per position, or empty: then the mesh
    /// is drawn without normal maps.
    pub tangents: Vec<glam::Vec4>,
    /// Triangle list, counter-clockwise seen from the side the normal points to.
    pub indices: Vec<u32>,
    pub material: usize,
}

impl Mesh {
    pub fn new(name: &str, material: usize) -> Self {
        Self {
            name: name.into(),
            positions: vec![],
            normals: vec![],
            uvs: vec![],
            tangents: vec![],
            indices: vec![],
            material,
        }
    }
}

/// A perspective camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Full vertical field of view (radians).
    pub yfov: f32,
    pub znear: f32,
    /// `f32::INFINITY` for an infinite far plane.
    pub zfar: f32,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// A sun. `direction` is the unit direction the light travels in; `irradiance` is
    /// intensity times colour, W/m^2 on a surface perpendicular to `direction`.
    Directional { name: String, direction: Vec3, irradiance: Vec3 },
    /// An isotropic point light; `intensity` is radiant intensity times colour (W/sr).
    /// `range` (m): KHR_lights_punctual's, where its window ends the light; infinite when the
    /// file gives none.
    Point { name: String, position: Vec3, intensity: Vec3, range: f32 },
    /// A spot light along `direction` with glTF's smooth falloff between the cone angles
    /// (radians from the axis); `intensity` on the axis, W/sr.
    Spot {
        name: String,
        position: Vec3,
        direction: Vec3,
        intensity: Vec3,
        inner_cone: f32,
        outer_cone: f32,
        range: f32,
    },
}

impl Light {
    /// `(direction, irradiance)` of a directional light.
    pub fn as_directional(&self) -> Option<(Vec3, Vec3)> {
        match self {
            Light::Directional { direction, irradiance, .. } => Some((*direction, *irradiance)),
            _ => None,
        }
    }

    pub fn name(&self) -> &str {
        match self {
            Light::Directional { name, .. } | Light::Point { name, .. } | Light::Spot { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    pub name: String,
    pub meshes: Vec<Mesh>,
    pub materials: Vec<Material>,
    /// The scene's cameras by number: a glTF file's `cameras[i]` is `cameras[i]`, placed by the
    /// first node in scene order (depth first, children in order) that references it; `None`
    /// where the file's camera is orthographic or no node of the scene places it.
    pub cameras: Vec<Option<Camera>>,
    pub lights: Vec<Light>,
    pub textures: Vec<Texture>,
    /// Irradiance probes: a glTF file's nodes whose `extras` hold `"lpv_probe": {"radius": R}`,
    /// at the node's world origin.
    pub probes: Vec<LightProbe>,
}

/// An irradiance probe (`render.probes`): where it is captured, and how far its light reaches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightProbe {
    pub position: Vec3,
    /// Its light replaces the volume's fully at the centre and not at all from this distance
    /// on (m), weighted `(1 - (d / r)^2)^2`.
    pub radius: f32,
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("unknown scene '{name}' (built-in scenes: {})", BUILTIN.join(", "))]
    Unknown { name: String },
    #[error("scene '{name}' is invalid: {reason}")]
    Invalid { name: String, reason: String },
    #[error("{path}: {reason}")]
    File { path: String, reason: String },
}

/// Names of the built-in procedural scenes.
pub const BUILTIN: &[&str] = &["cornell", "atrium", "thin-wall", "cornell-spot", "cornell-point"];

impl Scene {
    /// A glTF 2.0 file (.gltf or .glb), with the things it skipped.
    pub fn load_gltf(path: &std::path::Path) -> Result<(Scene, Warnings), SceneError> {
        gltf_import::import(path, &|_, _| {})
    }

    /// [`Scene::load_gltf`], calling `progress(done, total)` as textures finish decoding
    /// (from any thread).
    pub fn load_gltf_with_progress(
        path: &std::path::Path,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<(Scene, Warnings), SceneError> {
        gltf_import::import(path, progress)
    }

    /// A built-in scene by name.
    pub fn builtin(name: &str) -> Result<Scene, SceneError> {
        let scene = match name {
            "cornell" => cornell::cornell(),
            "atrium" => atrium::atrium(),
            "thin-wall" => thin_wall::thin_wall(),
            "cornell-spot" => cornell::cornell_spot(),
            "cornell-point" => cornell::cornell_point(),
            _ => return Err(SceneError::Unknown { name: name.to_string() }),
        };
        scene.validate()?;
        Ok(scene)
    }

    /// Axis-aligned bounds of all vertices; `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.meshes.iter().flat_map(|m| m.positions.iter());
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
    }

    /// The camera to use when none is given: the scene's first, or one in front of the
    /// bounds looking at their centre (50 degrees).
    pub fn default_camera(&self) -> Camera {
        if let Some(c) = self.cameras.iter().flatten().next() {
            return c.clone();
        }
        let (lo, hi) = self.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
        let e = (hi - lo).max_element().max(1e-3);
        Camera {
            name: "fitted".into(),
            eye: 0.5 * (lo + hi) + Vec3::new(0.0, 0.0, 1.5 * e),
            target: 0.5 * (lo + hi),
            up: Vec3::Y,
            yfov: 50f32.to_radians(),
            znear: 0.01 * e,
            zfar: 10.0 * e,
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.indices.len() / 3).sum()
    }

    /// Structural checks: indices in range, finite data, materials present, lights sane.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |reason: String| Err(SceneError::Invalid { name: self.name.clone(), reason });
        if self.meshes.is_empty() {
            return bad("no meshes".into());
        }
        for m in &self.meshes {
            if m.normals.len() != m.positions.len() {
                return bad(format!(
                    "mesh '{}' has {} normals for {} positions",
                    m.name,
                    m.normals.len(),
                    m.positions.len()
                ));
            }
            if !m.tangents.is_empty() && m.tangents.len() != m.positions.len() {
                return bad(format!(
                    "mesh '{}' has {} tangents for {} positions",
                    m.name,
                    m.tangents.len(),
                    m.positions.len()
                ));
            }
            if m.uvs.len() != m.positions.len() {
                return bad(format!(
                    "mesh '{}' has {} texture coordinates for {} positions",
                    m.name,
                    m.uvs.len(),
                    m.positions.len()
                ));
            }
            if let Some(t) = self.materials.get(m.material).and_then(|mat| mat.base_color_texture) {
                if t >= self.textures.len() {
                    return bad(format!("mesh '{}' uses texture {t} of {}", m.name, self.textures.len()));
                }
            }
            if m.indices.len() % 3 != 0 {
                return bad(format!("mesh '{}' has {} indices, not a multiple of 3", m.name, m.indices.len()));
            }
            if let Some(i) = m.indices.iter().find(|&&i| i as usize >= m.positions.len()) {
                return bad(format!("mesh '{}' index {i} is out of range ({} vertices)", m.name, m.positions.len()));
            }
            if m.positions.iter().chain(&m.normals).any(|v| !v.is_finite()) {
                return bad(format!("mesh '{}' has non-finite positions or normals", m.name));
            }
            if m.material >= self.materials.len() {
                return bad(format!("mesh '{}' uses material {} of {}", m.name, m.material, self.materials.len()));
            }
        }
        for l in &self.lights {
            let ok = match l {
                Light::Directional { direction, irradiance, .. } => unit(*direction) && non_negative(*irradiance),
                Light::Point { position, intensity, range, .. } => {
                    position.is_finite() && non_negative(*intensity) && *range > 0.0
                }
                Light::Spot { position, direction, intensity, inner_cone, outer_cone, range, .. } => {
                    *range > 0.0
                        && position.is_finite()
                        && unit(*direction)
                        && non_negative(*intensity)
                        && *inner_cone >= 0.0
                        && inner_cone <= outer_cone
                }
            };
            if !ok {
                return bad(format!(
                    "light '{}' has a non-unit direction, a negative or non-finite intensity, or bad cone angles",
                    l.name()
                ));
            }
        }
        Ok(())
    }
}

fn unit(v: Vec3) -> bool {
    v.is_finite() && (v.length() - 1.0).abs() < 1e-3
}

fn non_negative(v: Vec3) -> bool {
    v.is_finite() && v.min_element() >= 0.0
}

/// Appends a closed box `[min, max]` with flat outward normals to `mesh`.
///
/// Each corner takes its coordinates from `min` and `max` as they are, not through arithmetic
/// that rounds, so that boxes that meet share bit-identical vertices: only then does the
/// rasteriser draw the edge two of them share without a crack (see [`push_union_of_boxes`]).
pub fn push_box(mesh: &mut Mesh, min: Vec3, max: Vec3) {
    // Each face: outward normal and two tangent axes (u x v = normal, so corners run CCW).
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::Y, Vec3::X),
    ];
    for (n, u, v) in faces {
        let base = mesh.positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let corner = n + u * su + v * sv;
            mesh.positions.push(Vec3::select(corner.cmpgt(Vec3::ZERO), max, min));
            mesh.normals.push(n);
            mesh.uvs.push(glam::Vec2::new(0.5 * (su + 1.0), 0.5 * (1.0 - sv)));
        }
        mesh.indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
}

/// Appends the closed surface of the union of axis-aligned boxes `(min, max, part)` to
/// `parts[part]` (one mesh per material, say), with flat outward normals: the parts' boxes
/// make one solid, and only where it meets the open air is there a face.
///
/// Every face is a cell face of the grid that all the boxes' coordinates cut space into, so
/// neighbouring faces meet edge to edge with shared, bit-identical vertices: no T-junction
/// (a vertex of one face on the edge of another, where the rasteriser leaves pixels on the line
/// to neither face), and no face inside the solid whose edge lies on a visible face (where two
/// boxes overlap or touch, such a face ties with the visible one in depth on that line and
/// shows through it). Both left the camera seeing a slab's side face, its inside or the
/// background through the lines where separate boxes met (issue 23). Where boxes of two parts
/// overlap, the later box owns the cell.
pub fn push_union_of_boxes(parts: &mut [Mesh], boxes: &[(Vec3, Vec3, usize)]) {
    let axis = |k: usize| {
        let mut c: Vec<f32> = boxes.iter().flat_map(|(lo, hi, _)| [lo[k], hi[k]]).collect();
        c.sort_by(f32::total_cmp);
        c.dedup();
        c
    };
    let coords = [axis(0), axis(1), axis(2)];
    let n = coords.each_ref().map(|c| c.len().saturating_sub(1));
    let owner = |i: [usize; 3]| -> Option<usize> {
        let centre = Vec3::from_array(std::array::from_fn(|k| 0.5 * (coords[k][i[k]] + coords[k][i[k] + 1])));
        boxes.iter().rev().find(|(lo, hi, _)| centre.cmpgt(*lo).all() && centre.cmplt(*hi).all()).map(|b| b.2)
    };
    let mut cells = vec![None; n[0] * n[1] * n[2]];
    for x in 0..n[0] {
        for y in 0..n[1] {
            for z in 0..n[2] {
                cells[(x * n[1] + y) * n[2] + z] = owner([x, y, z]);
            }
        }
    }
    let solid = |i: [i64; 3]| {
        (0..3).all(|k| i[k] >= 0 && (i[k] as usize) < n[k])
            && cells[((i[0] as usize) * n[1] + i[1] as usize) * n[2] + i[2] as usize].is_some()
    };
    for x in 0..n[0] {
        for y in 0..n[1] {
            for z in 0..n[2] {
                let Some(part) = cells[(x * n[1] + y) * n[2] + z] else { continue };
                let cell = [x, y, z];
                // Each face: its axis, which side, and the two other axes in the order that
                // makes its corners run counter-clockwise seen from outside.
                for (k, side) in [(0, 1), (0, 0), (1, 1), (1, 0), (2, 1), (2, 0)] {
                    let mut neighbour = cell.map(|c| c as i64);
                    neighbour[k] += if side == 1 { 1 } else { -1 };
                    if solid(neighbour) {
                        continue;
                    }
                    let (u, v) = if side == 1 { ((k + 1) % 3, (k + 2) % 3) } else { ((k + 2) % 3, (k + 1) % 3) };
                    let mesh = &mut parts[part];
                    let base = mesh.positions.len() as u32;
                    let mut normal = Vec3::ZERO;
                    normal[k] = if side == 1 { 1.0 } else { -1.0 };
                    for (su, sv) in [(0, 0), (1, 0), (1, 1), (0, 1)] {
                        let mut p = Vec3::ZERO;
                        p[k] = coords[k][cell[k] + side];
                        p[u] = coords[u][cell[u] + su];
                        p[v] = coords[v][cell[v] + sv];
                        mesh.positions.push(p);
                        mesh.normals.push(normal);
                        mesh.uvs.push(glam::Vec2::new(su as f32, 1.0 - sv as f32));
                    }
                    mesh.indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The T-junctions inside the flat surfaces of `scene`: places where two coplanar triangles
    /// facing the same way have edges that overlap along part of a line without sharing both
    /// ends, and the surface goes on, in the open, at both sides of that line. There the
    /// rasteriser computes the two edges from different vertices and leaves pixels on the line
    /// to neither triangle: the camera sees through to what lies behind (a slab's side face, the
    /// background). Where the surface ends at the line (a silhouette) or goes on inside another
    /// box (where two boxes touch), nothing shows that would not show anyway.
    /// Returns the midpoints of the overlaps.
    fn t_junctions(scene: &Scene) -> Vec<DVec3> {
        let tris: Vec<[DVec3; 3]> = scene
            .meshes
            .iter()
            .flat_map(|m| m.indices.chunks_exact(3).map(|t| [0, 1, 2].map(|k| m.positions[t[k] as usize].as_dvec3())))
            .collect();
        let normal = |t: &[DVec3; 3]| (t[1] - t[0]).cross(t[2] - t[0]).normalize();
        let coplanar = |a: &[DVec3; 3], b: &[DVec3; 3]| {
            normal(a).dot(normal(b)) > 1.0 - 1e-9 && normal(a).dot(b[0] - a[0]).abs() < 1e-6
        };
        // Inside or on the boundary of `t` (`p` in its plane).
        let covers = |t: &[DVec3; 3], p: DVec3| {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            (0..3).all(|k| (t[(k + 1) % 3] - t[k]).cross(p - t[k]).dot(n) >= 0.0)
        };
        let mut found = vec![];
        for (i, a) in tris.iter().enumerate() {
            for b in &tris[i + 1..] {
                if !coplanar(a, b) {
                    continue;
                }
                for ka in 0..3 {
                    let (a0, a1) = (a[ka], a[(ka + 1) % 3]);
                    for kb in 0..3 {
                        let (b0, b1) = (b[kb], b[(kb + 1) % 3]);
                        if (a0 == b0 && a1 == b1) || (a0 == b1 && a1 == b0) {
                            continue;
                        }
                        let d = (a1 - a0).normalize();
                        let off_line = |p: DVec3| (p - a0 - d * d.dot(p - a0)).length();
                        if off_line(b0) > 1e-6 || off_line(b1) > 1e-6 {
                            continue;
                        }
                        let (s0, s1) = (d.dot(b0 - a0), d.dot(b1 - a0));
                        let (lo, hi) = (s0.min(s1).max(0.0), s0.max(s1).min((a1 - a0).length()));
                        if hi - lo < 1e-6 {
                            continue;
                        }
                        let mid = a0 + d * (0.5 * (lo + hi));
                        let side = normal(a).cross(d) * 1e-4;
                        let surface_at = |p: DVec3| tris.iter().any(|t| coplanar(a, t) && covers(t, p));
                        let shows = |p: DVec3| surface_at(p) && !inside_solid(&tris, p + 1e-4 * normal(a));
                        if shows(mid + side) && shows(mid - side) {
                            found.push(mid);
                        }
                    }
                }
            }
        }
        found
    }

    /// Whether `p` lies inside a closed box, boxes overlapping or not: along a ray from `p`,
    /// leaving a box (crossing a face from its back) counts +1 and entering one -1, so the sum
    /// is the number of boxes around `p`. The median over five directions, so that an open
    /// surface (cornell's one-sided front wall) that one ray crosses does not decide.
    fn inside_solid(tris: &[[DVec3; 3]], p: DVec3) -> bool {
        let dirs = [
            DVec3::new(0.31, 0.77, 0.55),
            DVec3::new(-0.62, 0.13, 0.77),
            DVec3::new(0.45, -0.71, -0.23),
            DVec3::new(-0.37, -0.29, -0.88),
            DVec3::new(0.91, 0.05, -0.41),
        ];
        let mut windings = dirs.map(|d| {
            let d = d.normalize();
            tris.iter()
                .map(|t| {
                    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
                    let q = d.cross(e2);
                    let det = e1.dot(q);
                    let s = p - t[0];
                    let (u, r) = (s.dot(q) / det, s.cross(e1));
                    let (v, t_hit) = (d.dot(r) / det, e2.dot(r) / det);
                    let crosses = det.abs() > 1e-300 && u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t_hit > 0.0;
                    match (crosses, e1.cross(e2).dot(d) > 0.0) {
                        (false, _) => 0,
                        (true, true) => 1,
                        (true, false) => -1,
                    }
                })
                .sum::<i32>()
        });
        windings.sort();
        windings[2] > 0
    }

    #[test]
    fn no_built_in_scene_has_a_t_junction_inside_a_surface() {
        let mut report = vec![];
        for name in BUILTIN {
            let s = Scene::builtin(name).unwrap();
            let found = t_junctions(&s);
            if !found.is_empty() {
                report.push(format!("{name}: {} T-junctions, at {:?}", found.len(), &found[..found.len().min(600)]));
            }
        }
        assert!(report.is_empty(), "{}", report.join("\n"));
    }

    /// A ceiling with an opening, from four slabs along the opening's sides as the built-in
    /// scenes had it.
    fn ceiling_slabs() -> Vec<(Vec3, Vec3, usize)> {
        vec![
            (Vec3::new(-1.0, 2.0, -1.0), Vec3::new(-0.6, 2.1, 1.0), 0),
            (Vec3::new(-0.2, 2.0, -1.0), Vec3::new(1.0, 2.1, 1.0), 0),
            (Vec3::new(-0.6, 2.0, -1.0), Vec3::new(-0.2, 2.1, 0.1), 0),
            (Vec3::new(-0.6, 2.0, 0.3), Vec3::new(-0.2, 2.1, 1.0), 0),
        ]
    }

    #[test]
    fn a_union_of_boxes_is_closed_without_t_junctions_and_keeps_its_opening() {
        let scene = |m: Mesh| Scene {
            name: "t".into(),
            meshes: vec![m],
            materials: vec![Material::diffuse("w", Vec3::ONE, true)],
            ..Default::default()
        };
        let mut separate = Mesh::new("ceiling", 0);
        for (lo, hi, _) in ceiling_slabs() {
            push_box(&mut separate, lo, hi);
        }
        assert!(!t_junctions(&scene(separate)).is_empty(), "the test finds the four slabs' T-junctions");
        let mut parts = [Mesh::new("ceiling", 0)];
        push_union_of_boxes(&mut parts, &ceiling_slabs());
        let [m] = parts;
        let s = scene(m);
        s.validate().unwrap();
        assert_eq!(t_junctions(&s), vec![]);
        let tris: Vec<[DVec3; 3]> = s.meshes[0]
            .indices
            .chunks(3)
            .map(|t| [0, 1, 2].map(|k| s.meshes[0].positions[t[k] as usize].as_dvec3()))
            .collect();
        for t in &tris {
            let n = s.meshes[0].normals[0];
            assert!((t[1] - t[0]).cross(t[2] - t[0]).length() > 0.0, "degenerate {t:?} {n}");
        }
        // Every edge is shared by exactly two triangles: closed, and no T-junction anywhere.
        let mut edges = std::collections::HashMap::new();
        for t in s.meshes[0].indices.chunks(3) {
            for k in 0..3 {
                let (a, b) = (s.meshes[0].positions[t[k] as usize], s.meshes[0].positions[t[(k + 1) % 3] as usize]);
                let key = if a.to_array() < b.to_array() {
                    (a.to_array().map(f32::to_bits), b.to_array().map(f32::to_bits))
                } else {
                    (b.to_array().map(f32::to_bits), a.to_array().map(f32::to_bits))
                };
                *edges.entry(key).or_insert(0) += 1;
            }
        }
        assert!(
            edges.values().all(|&c| c == 2),
            "edges used other than twice: {:?}",
            edges.values().filter(|&&c| c != 2).count()
        );
        assert!(!inside_solid(&tris, DVec3::new(-0.4, 2.05, 0.2)), "the opening is closed");
        assert!(inside_solid(&tris, DVec3::new(-0.4, 2.05, 0.5)) && inside_solid(&tris, DVec3::new(0.5, 2.05, 0.2)));
        assert!(!inside_solid(&tris, DVec3::new(0.5, 2.15, 0.2)) && !inside_solid(&tris, DVec3::new(0.5, 1.95, 0.2)));
    }

    #[test]
    fn a_light_range_must_be_positive() {
        for range in [0.0, -1.0, f32::NAN] {
            let mut s = Scene::builtin("cornell-point").unwrap();
            if let Light::Point { range: r, .. } = &mut s.lights[0] {
                *r = range;
            }
            assert!(s.validate().is_err(), "range {range} accepted");
        }
        let mut s = Scene::builtin("cornell-spot").unwrap();
        if let Light::Spot { range: r, .. } = &mut s.lights[0] {
            *r = 3.0;
        }
        s.validate().unwrap();
    }

    #[test]
    fn unknown_builtin_is_an_error_that_lists_the_names() {
        let e = Scene::builtin("nosuchscene").unwrap_err().to_string();
        assert!(e.contains("nosuchscene") && e.contains("cornell"), "{e}");
    }

    #[test]
    fn validation_catches_bad_indices() {
        let mut s = Scene::builtin("cornell").unwrap();
        s.meshes[0].indices[0] = 1_000_000;
        assert!(s.validate().unwrap_err().to_string().contains("out of range"));
    }
}
