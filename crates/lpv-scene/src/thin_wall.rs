//! The built-in `thin-wall` scene: two closed 2 x 2 x 2 m rooms side by side that share a wall
//! a tenth of a default (32^3) cell thick. Only room A (x < 0) is lit: a 10 W/m^2 sun shines
//! through an opening in its roof onto its floor. Camera 0 stands in room A, camera 1 in
//! room B, each looking at the shared wall. Whatever indirect light room B shows has leaked
//! through the wall: leak = mean indirect luminance seen by camera 1 / by camera 0.

use crate::{push_box, push_union_of_boxes, Camera, Light, Material, Mesh, Scene};
use glam::Vec3;

/// Outer walls, floor and roof.
const SHELL: f32 = 0.1;
/// Interior: x in [-2, 2] (A: x < 0, B: x > 0), y in [0, 2], z in [-1, 1].
const HALF_LENGTH: f32 = 2.0;
const HEIGHT: f32 = 2.0;
const HALF_DEPTH: f32 = 1.0;
/// The grid this scene is made for.
const DEFAULT_GRID: f32 = 32.0;

/// The shared wall's thickness: a tenth of a cell of the default volume fitted to the scene.
pub fn shared_wall_thickness() -> f32 {
    let extent = 2.0 * (HALF_LENGTH + SHELL);
    0.1 * extent / DEFAULT_GRID
}

fn slab(mesh: &mut Mesh, min: [f32; 3], max: [f32; 3]) {
    push_box(mesh, Vec3::from(min), Vec3::from(max));
}

pub(crate) fn thin_wall() -> Scene {
    let (l, h, d, t) = (HALF_LENGTH, HEIGHT, HALF_DEPTH, SHELL);
    // One solid (`push_union_of_boxes`), watertight where its slabs meet: separate slabs made
    // T-junctions along the roof opening's edges and where the walls meet the floor and the
    // roof, through which the camera sees a slab's side face or inside (issue 23).
    let (ox, hw) = (-0.5 * l, 0.3);
    let slabs = [
        ([-l - t, -t, -d - t], [l + t, 0.0, d + t]), // floor
        ([-l - t, 0.0, -d - t], [-l, h, d + t]),     // room A's end wall
        ([l, 0.0, -d - t], [l + t, h, d + t]),       // room B's end wall
        ([-l, 0.0, -d - t], [l, h, -d]),             // back
        ([-l, 0.0, d], [l, h, d + t]),               // front
        // Roof: closed over room B, a 0.6 m square opening over the middle of room A.
        ([0.0, h, -d - t], [l + t, h + t, d + t]),
        ([-l - t, h, -d - t], [ox - hw, h + t, d + t]),
        ([ox + hw, h, -d - t], [0.0, h + t, d + t]),
        ([ox - hw, h, -d - t], [ox + hw, h + t, -hw]),
        ([ox - hw, h, hw], [ox + hw, h + t, d + t]),
    ]
    .map(|(lo, hi)| (Vec3::from(lo), Vec3::from(hi), 0));
    let mut parts = [Mesh::new("walls", 0)];
    push_union_of_boxes(&mut parts, &slabs);
    let [walls] = parts;
    let mut shared = Mesh::new("shared_wall", 0);
    let w = 0.5 * shared_wall_thickness();
    slab(&mut shared, [-w, 0.0, -d], [w, h, d]);
    let camera = |name: &str, x: f32| Camera {
        name: name.into(),
        eye: Vec3::new(x, 1.0, 0.0),
        target: Vec3::new(0.0, 0.8, 0.0),
        up: Vec3::Y,
        yfov: 70f32.to_radians(),
        znear: 0.02,
        zfar: 20.0,
    };
    let e = 80f32.to_radians();
    Scene {
        name: "thin-wall".into(),
        meshes: vec![walls, shared],
        materials: vec![Material::diffuse("white", Vec3::splat(0.7), true)],
        cameras: vec![Some(camera("room_a", -1.9)), Some(camera("room_b", 1.9))],
        // Nearly overhead, tilted away from the shared wall: the patch falls on room A's floor.
        lights: vec![Light::Directional {
            name: "sun".into(),
            direction: -Vec3::new(e.cos(), e.sin(), 0.0),
            irradiance: Vec3::splat(10.0),
        }],
        textures: vec![],
        probes: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shared_wall_is_a_tenth_of_a_default_cell() {
        let s = thin_wall();
        s.validate().unwrap();
        let (lo, hi) = s.bounds().unwrap();
        let cell = (hi - lo).max_element() / DEFAULT_GRID;
        assert!((shared_wall_thickness() - 0.1 * cell).abs() < 1e-6, "{} vs cell {cell}", shared_wall_thickness());
    }

    #[test]
    fn sunlight_through_the_opening_lands_in_room_a() {
        let (dir, _) = thin_wall().lights[0].as_directional().unwrap();
        for x in [-1.3f32, -0.7] {
            let t = HEIGHT / -dir.y;
            let hit = Vec3::new(x, HEIGHT, 0.0) + dir * t;
            assert!(hit.x > -HALF_LENGTH && hit.x < 0.0, "the sun from x = {x} lands at {hit}");
        }
    }
}
