//! The built-in `atrium` scene: a Sponza-like courtyard, 30 x 12 x 15 m, open to the sky.
//!
//! Galleries of columns on two floors run along both long sides (z = +-4.5 .. +-7.5 m) under a
//! roof; red, green and blue cloth banners (a third of the length each) hang in front of the
//! -z gallery. The sun
//! (1000 W/m^2, 45 degrees up) comes from the +z side over the 12 m wall: it lights the -z
//! gallery's front and the banners, while the courtyard floor lies in the wall's shadow and
//! the +z gallery faces away from the sun: both receive only indirect light, much of it
//! coloured by the banners.

use crate::{push_box, push_union_of_boxes, Camera, Light, Material, Mesh, Scene};
use glam::Vec3;

const LENGTH: f32 = 30.0;
const HEIGHT: f32 = 12.0;
const WIDTH: f32 = 15.0;
/// Distance of the gallery fronts (the column lines) from the centre line.
const GALLERY_FRONT: f32 = 4.5;
const FLOOR_1: f32 = 5.0;
const FLOOR_2: f32 = 10.0;
const SLAB: f32 = 0.3;
const COLUMN: f32 = 0.6;
const BAY: f32 = 3.0;
/// Low enough that the courtyard floor lies in the +z wall's shadow and the light that reaches
/// the shaded gallery comes mostly from the sunlit banners and the -z gallery's front.
const SUN_ELEVATION_DEG: f32 = 45.0;

fn slab(mesh: &mut Mesh, min: [f32; 3], max: [f32; 3]) {
    push_box(mesh, Vec3::from(min), Vec3::from(max));
}

/// The courtyard's one solid: boxes `(min, max, part)`, the part `STONE` or `PAVING` (the
/// meshes `push_union_of_boxes` fills).
#[derive(Default)]
struct Masonry {
    boxes: Vec<(Vec3, Vec3, usize)>,
}

impl Masonry {
    const STONE: usize = 0;
    const PAVING: usize = 1;

    fn add(&mut self, part: usize, min: [f32; 3], max: [f32; 3]) {
        self.boxes.push((Vec3::from(min), Vec3::from(max), part));
    }
}

pub(crate) fn atrium() -> Scene {
    let materials = vec![
        Material::diffuse("sandstone", Vec3::new(0.6, 0.55, 0.45), true),
        Material::diffuse("paving", Vec3::new(0.5, 0.48, 0.42), true),
        Material::diffuse("banner_red", Vec3::new(0.7, 0.05, 0.04), true),
        Material::diffuse("banner_green", Vec3::new(0.05, 0.5, 0.1), true),
        Material::diffuse("banner_blue", Vec3::new(0.05, 0.1, 0.6), true),
    ];
    let (hl, hw) = (0.5 * LENGTH, 0.5 * WIDTH);
    // The courtyard is one solid (`push_union_of_boxes`): as separate boxes, the columns'
    // tops sat on the lintels' lower edges and the balustrades' top faces ran inside the
    // columns up to their fronts, lines through which the camera saw a lintel's underside or
    // a balustrade's top on a column's face (issue 23).
    let mut masonry = Masonry::default();
    masonry.add(Masonry::PAVING, [-hl, -0.2, -hw], [hl, 0.0, hw]);
    // Outer walls, 0.3 m thick.
    for s in [-1.0f32, 1.0] {
        let z = s * hw;
        masonry.add(Masonry::STONE, [-hl, 0.0, z.min(z + 0.3 * s)], [hl, HEIGHT, z.max(z + 0.3 * s)]);
        let x = s * hl;
        masonry.add(Masonry::STONE, [x.min(x + 0.3 * s), 0.0, -hw], [x.max(x + 0.3 * s), HEIGHT, hw]);
    }
    let mut banners = [Mesh::new("banners_red", 2), Mesh::new("banners_green", 3), Mesh::new("banners_blue", 4)];
    for s in [-1.0f32, 1.0] {
        let (front, back) = (s * GALLERY_FRONT, s * hw);
        let (zlo, zhi) = (front.min(back), front.max(back));
        // Gallery floors and roof.
        for y in [FLOOR_1, FLOOR_2] {
            masonry.add(Masonry::STONE, [-hl, y, zlo], [hl, y + SLAB, zhi]);
        }
        // Lintels along the column line, a balustrade on the upper floor.
        let (flo, fhi) = (front - 0.5 * COLUMN, front + 0.5 * COLUMN);
        for y in [FLOOR_1 - 0.6, FLOOR_2 - 0.6] {
            masonry.add(Masonry::STONE, [-hl, y, flo], [hl, y + 0.6, fhi]);
        }
        masonry.add(Masonry::STONE, [-hl, FLOOR_1 + SLAB, flo], [hl, FLOOR_1 + SLAB + 1.0, fhi]);
        // Columns on both floors, one per bay.
        let bays = (LENGTH / BAY) as i32;
        for i in 1..bays {
            let x = -hl + i as f32 * BAY;
            let (xlo, xhi) = (x - 0.5 * COLUMN, x + 0.5 * COLUMN);
            masonry.add(Masonry::STONE, [xlo, 0.0, flo], [xhi, FLOOR_1 - 0.6, fhi]);
            masonry.add(Masonry::STONE, [xlo, FLOOR_1 + SLAB, flo], [xhi, FLOOR_2 - 0.6, fhi]);
            // Banners in every bay of the sunlit (-z) side, hanging in front of the upper
            // gallery, red, green and blue along the courtyard: their light crosses it into
            // the shaded gallery.
            if s < 0.0 && i + 1 < bays {
                let z = front - s * 0.5;
                // A third of the courtyard each, so that each colour dominates a stretch.
                let colour = ((3 * i) / bays).min(2) as usize;
                slab(&mut banners[colour], [x + 0.35, 3.0, z - 0.03], [x + BAY - 0.35, FLOOR_2 - 0.7, z + 0.03]);
            }
        }
    }
    let mut parts = [Mesh::new("stone", 0), Mesh::new("floor", 1)];
    push_union_of_boxes(&mut parts, &masonry.boxes);
    let mut meshes = Vec::from(parts);
    meshes.extend(banners);
    let e = SUN_ELEVATION_DEG.to_radians();
    Scene {
        name: "atrium".into(),
        meshes,
        materials,
        cameras: vec![
            Some(Camera {
                name: "courtyard".into(),
                eye: Vec3::new(-13.0, 1.7, 0.0),
                target: Vec3::new(10.0, 4.5, 0.0),
                up: Vec3::Y,
                yfov: 60f32.to_radians(),
                znear: 0.05,
                zfar: 100.0,
            }),
            Some(Camera {
                name: "shaded_gallery".into(),
                eye: Vec3::new(-13.0, 2.0, 6.0),
                target: Vec3::new(10.0, 2.5, 4.0),
                up: Vec3::Y,
                yfov: 60f32.to_radians(),
                znear: 0.05,
                zfar: 100.0,
            }),
        ],
        lights: vec![Light::Directional {
            name: "sun".into(),
            direction: -Vec3::new(0.0, e.sin(), e.cos()),
            irradiance: Vec3::splat(1000.0),
        }],
        textures: vec![],
        probes: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atrium_has_the_stated_size_and_is_valid() {
        let s = atrium();
        s.validate().unwrap();
        let (lo, hi) = s.bounds().unwrap();
        let size = hi - lo;
        assert!((size.x - 30.6).abs() < 0.01 && (size.y - 12.2).abs() < 0.01 && (size.z - 15.6).abs() < 0.01, "{size}");
        assert!(s.meshes.iter().filter(|m| m.name.starts_with("banners")).all(|m| !m.indices.is_empty()));
    }

    #[test]
    fn the_far_gallery_gets_no_direct_sun() {
        // Rays towards the sun from the +z gallery's ground floor hit its own upper floor or
        // the outer wall: the ray leaves through z > 7.5 before reaching the gallery roof.
        let (d, _) = atrium().lights[0].as_directional().unwrap();
        let p = Vec3::new(0.0, 1.0, 6.0);
        let t_up = (FLOOR_1 - p.y) / -d.y;
        let at_floor_1 = p - d * t_up;
        assert!(at_floor_1.z > GALLERY_FRONT, "towards the sun the ray meets the upper floor at {at_floor_1}");
    }
}
