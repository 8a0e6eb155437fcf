//! The built-in `cornell` scene.
//!
//! A closed Cornell box (interior x, z in [-0.5, 0.5], y in [0, 1] m, walls 5 cm thick, the
//! dimensions, blocks and albedos of `shared/scenes/cornell_sun`) whose only opening is a
//! 0.35 m square in the ceiling next to the red wall. A 10 W/m^2 sun at 72 degrees elevation
//! shines through it onto a strip of the floor and the red wall up to 0.85 m; the ceiling, the
//! green wall and the back wall see only indirect light.
//!
//! The sunlit red patch reaches within five cells of the ceiling at the default 32^3 volume, so
//! that the paper's 8 propagation iterations carry its red bounce light to the ceiling; light
//! travels one cell per iteration (docs/technique.md).
//!
//! The front wall closes the box for light but is one-sided, facing in: the camera outside
//! looks through its back face, which is culled, as in the classic Cornell box view.

use crate::{push_box, push_union_of_boxes, Camera, Light, Material, Mesh, Scene};
use glam::{Quat, Vec3};

const WHITE: Vec3 = Vec3::new(0.725, 0.71, 0.68);
const RED: Vec3 = Vec3::new(0.63, 0.065, 0.05);
const GREEN: Vec3 = Vec3::new(0.14, 0.45, 0.091);

/// The ceiling opening, x and z ranges (m).
const OPENING_X: (f32, f32) = (-0.45, -0.10);
const OPENING_Z: (f32, f32) = (-0.2, 0.15);
const SUN_ELEVATION_DEG: f32 = 72.0;

/// Travelling towards -x (from above the green wall towards the red wall).
fn sun_direction() -> Vec3 {
    let e = SUN_ELEVATION_DEG.to_radians();
    Vec3::new(-e.cos(), -e.sin(), 0.0)
}

fn mesh(name: &str, material: usize) -> Mesh {
    Mesh::new(name, material)
}

fn slab(name: &str, material: usize, min: [f32; 3], max: [f32; 3]) -> Mesh {
    let mut m = mesh(name, material);
    push_box(&mut m, Vec3::from(min), Vec3::from(max));
    m
}

/// A box of half extents `half` rotated about +Y by `angle` and moved to `centre`.
fn block(name: &str, half: Vec3, centre: Vec3, angle: f32) -> Mesh {
    let mut m = slab(name, 0, (-half).to_array(), half.to_array());
    let q = Quat::from_rotation_y(angle);
    for p in &mut m.positions {
        *p = q * *p + centre;
    }
    for n in &mut m.normals {
        *n = q * *n;
    }
    m
}

pub(crate) fn cornell() -> Scene {
    let materials = vec![
        Material::diffuse("white", WHITE, true),
        Material::diffuse("red", RED, true),
        Material::diffuse("green", GREEN, true),
        Material::diffuse("white_front", WHITE, false),
    ];
    let mut front = mesh("front_wall", 3);
    for p in [[0.5, 0.0], [-0.5, 0.0], [-0.5, 1.0], [0.5, 1.0]] {
        front.positions.push(Vec3::new(p[0], p[1], 0.5));
        front.normals.push(Vec3::NEG_Z);
        front.uvs.push(glam::Vec2::new(0.5 - p[0], 1.0 - p[1]));
    }
    front.indices = vec![0, 1, 2, 0, 2, 3];
    // Block orientation: 17 degrees about +Y, as in cornell_sun (quaternion y = +-0.147809).
    let tilt = 2.0 * 0.147_809_41_f32.asin();
    // The box is one solid of slabs (`push_union_of_boxes`): separate slabs meeting at
    // T-junctions left a dotted line of pixels along the ceiling opening's edges through which
    // the camera saw the slabs' side faces (issue 23). The visible surfaces are the slabs'.
    let shell = [
        ([-0.55, -0.05, -0.55], [0.55, 0.0, 0.55], 0),
        ([-0.55, 0.0, -0.55], [0.55, 1.0, -0.5], 0),
        ([-0.55, 0.0, -0.5], [-0.5, 1.0, 0.55], 1),
        ([0.5, 0.0, -0.5], [0.55, 1.0, 0.55], 2),
        ([-0.55, 1.0, -0.55], [OPENING_X.0, 1.05, 0.55], 0),
        ([OPENING_X.1, 1.0, -0.55], [0.55, 1.05, 0.55], 0),
        ([OPENING_X.0, 1.0, -0.55], [OPENING_X.1, 1.05, OPENING_Z.0], 0),
        ([OPENING_X.0, 1.0, OPENING_Z.1], [OPENING_X.1, 1.05, 0.55], 0),
    ]
    .map(|(lo, hi, part)| (Vec3::from(lo), Vec3::from(hi), part));
    let mut parts = [mesh("white_shell", 0), mesh("left_wall_red", 1), mesh("right_wall_green", 2)];
    push_union_of_boxes(&mut parts, &shell);
    let [white, red, green] = parts;
    let meshes = vec![
        white,
        red,
        green,
        front,
        block("short_block", Vec3::splat(0.15), Vec3::new(0.185, 0.15, 0.17), -tilt),
        block("tall_block", Vec3::new(0.15, 0.3, 0.15), Vec3::new(-0.17, 0.3, -0.28), tilt),
    ];
    Scene {
        textures: vec![],
        probes: vec![],
        name: "cornell".into(),
        meshes,
        materials,
        cameras: vec![Some(Camera {
            name: "front".into(),
            eye: Vec3::new(0.0, 0.5, 1.5),
            target: Vec3::new(0.0, 0.5, 0.0),
            up: Vec3::Y,
            yfov: 60f32.to_radians(),
            znear: 0.05,
            zfar: 20.0,
        })],
        lights: vec![Light::Directional {
            name: "sun".into(),
            direction: sun_direction(),
            irradiance: Vec3::splat(10.0),
        }],
    }
}

fn cornell_without_front() -> Scene {
    let mut s = cornell();
    s.meshes.retain(|m| m.name != "front_wall");
    s
}

/// The built-in `cornell-spot`: the same box lit by a spot light instead of the sun, hung under
/// the ceiling above the short block and aimed down at the floor beside the red wall (4 W/sr on
/// its axis, cones of 25 and 35 degrees): its bounce light is red on the floor and the tall
/// block, white elsewhere. The front wall is left out (the box is open towards the camera):
/// the path tracer, which cannot cull a face for the camera alone, sees the same box.
pub(crate) fn cornell_spot() -> Scene {
    let mut s = cornell_without_front();
    s.name = "cornell-spot".into();
    s.lights = vec![Light::Spot {
        name: "spot".into(),
        position: Vec3::new(0.2, 0.95, 0.1),
        direction: Vec3::new(-0.55, -1.0, -0.05).normalize(),
        intensity: Vec3::splat(4.0),
        inner_cone: 25f32.to_radians(),
        outer_cone: 35f32.to_radians(),
        range: f32::INFINITY,
    }];
    s
}

/// The built-in `cornell-point`: the same box lit by a point light of 1 W/sr (4 pi W) under the
/// middle of the ceiling; some of its light leaves through the ceiling opening and the open
/// front (as in `cornell-spot`).
pub(crate) fn cornell_point() -> Scene {
    let mut s = cornell_without_front();
    s.name = "cornell-point".into();
    s.lights = vec![Light::Point {
        name: "bulb".into(),
        position: Vec3::new(0.1, 0.85, 0.05),
        intensity: Vec3::ONE,
        range: f32::INFINITY,
    }];
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spot_and_point_variants_are_valid_and_lit_from_inside() {
        for s in [cornell_spot(), cornell_point()] {
            s.validate().unwrap();
            let (lo, hi) = s.bounds().unwrap();
            let p = match &s.lights[..] {
                [Light::Spot { position, .. }] | [Light::Point { position, .. }] => *position,
                other => panic!("{}: lights {other:?}", s.name),
            };
            assert!(p.cmpgt(lo).all() && p.cmplt(hi).all() && p.y < 1.0, "{}: light at {p}", s.name);
        }
    }

    #[test]
    fn cornell_is_valid_and_about_one_metre() {
        let s = cornell();
        s.validate().unwrap();
        let (lo, hi) = s.bounds().unwrap();
        assert!((hi - lo).max_element() < 1.2 && (hi - lo).min_element() > 1.0, "{lo} {hi}");
        assert_eq!(s.lights.len(), 1);
    }

    /// Where a ray from the opening at `x` first meets the floor (y = 0) or the red wall (x = -0.5).
    fn landing(x: f32) -> Vec3 {
        let d = sun_direction();
        let t_floor = 1.0 / -d.y;
        let t_wall = (x + 0.5) / -d.x;
        Vec3::new(x, 1.0, 0.0) + d * t_floor.min(t_wall)
    }

    #[test]
    fn sun_lights_a_floor_strip_and_the_red_wall_up_high() {
        let near_wall = landing(OPENING_X.0);
        assert!((near_wall.x + 0.5).abs() < 1e-5 && near_wall.y > 0.8, "top of the wall patch {near_wall}");
        let far = landing(OPENING_X.1);
        assert!(far.y.abs() < 1e-5 && far.x > -0.5 && far.x < -0.4, "floor strip edge {far}");
    }
}
