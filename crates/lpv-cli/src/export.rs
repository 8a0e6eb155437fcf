//! `lpv export`: the scene exactly as the renderer sees it, for an outside path tracer
//! (tools/reference/render_reference.py): world-space meshes as binary PLY, textures as PNG,
//! and scene.json with the camera, the lights (radiometric units) and the materials.

use anyhow::{Context, Result};
use lpv_scene::{Camera, Light, Scene};
use serde_json::json;
use std::io::Write;
use std::path::Path;

/// Binary little-endian PLY with positions, normals and texture coordinates.
fn write_ply(path: &Path, m: &lpv_scene::Mesh) -> Result<()> {
    let mut out = Vec::with_capacity(64 + m.positions.len() * 32 + m.indices.len() * 5);
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\nproperty float u\nproperty float v\n\
         element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        m.positions.len(),
        m.indices.len() / 3
    )?;
    for i in 0..m.positions.len() {
        // glTF's v runs down the image, Mitsuba's up.
        let uv = m.uvs[i];
        for v in m.positions[i].to_array().into_iter().chain(m.normals[i].to_array()).chain([uv.x, 1.0 - uv.y]) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    for t in m.indices.chunks_exact(3) {
        out.push(3);
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    std::fs::write(path, out).with_context(|| format!("cannot write {}", path.display()))
}

fn png(path: &Path, w: u32, h: u32, rgba: &[u8]) -> Result<()> {
    image::save_buffer_with_format(path, rgba, w, h, image::ExtendedColorType::Rgba8, image::ImageFormat::Png)
        .with_context(|| format!("cannot write {}", path.display()))
}

pub fn write(scene: &Scene, camera: Option<&Camera>, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create '{}'", dir.display()))?;
    let cam = camera.cloned().unwrap_or_else(|| scene.default_camera());
    let mut meshes = Vec::new();
    for (i, m) in scene.meshes.iter().enumerate() {
        if m.indices.is_empty() {
            continue;
        }
        let file = format!("mesh_{i}.ply");
        write_ply(&dir.join(&file), m)?;
        meshes.push(json!({ "name": m.name, "file": file, "material": m.material }));
    }
    let mut materials = Vec::new();
    for (i, mat) in scene.materials.iter().enumerate() {
        let mut texture = serde_json::Value::Null;
        let mut mask = serde_json::Value::Null;
        if let Some(t) = mat.base_color_texture.and_then(|t| scene.textures.get(t)) {
            let level = &t.mips[0];
            let file = format!("base_color_{i}.png");
            png(&dir.join(&file), level.width, level.height, &level.rgba8)?;
            texture = file.into();
            if let Some(cutoff) = mat.alpha_cutoff {
                // The mask as the renderer applies it: opaque where alpha x factor >= cutoff.
                let cut: Vec<u8> = level
                    .rgba8
                    .chunks_exact(4)
                    .flat_map(|p| {
                        let v = if p[3] as f32 / 255.0 * mat.alpha >= cutoff { 255 } else { 0 };
                        [v, v, v, 255]
                    })
                    .collect();
                let file = format!("mask_{i}.png");
                png(&dir.join(&file), level.width, level.height, &cut)?;
                mask = file.into();
            }
        }
        materials.push(json!({
            "name": mat.name,
            "albedo": mat.base_color.to_array(),
            "texture": texture,
            "mask": mask,
            "double_sided": mat.double_sided,
        }));
    }
    let lights: Vec<serde_json::Value> = scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Directional { direction, irradiance, .. } => {
                json!({ "type": "directional", "direction": direction.to_array(), "irradiance": irradiance.to_array() })
            }
            Light::Point { position, intensity, range, .. } => json!({
                "type": "point",
                "position": position.to_array(),
                "intensity": intensity.to_array(),
                "range": range.is_finite().then_some(*range),
            }),
            Light::Spot { position, direction, intensity, inner_cone, outer_cone, range, .. } => json!({
                "type": "spot",
                "range": range.is_finite().then_some(*range),
                "position": position.to_array(),
                "direction": direction.to_array(),
                "intensity": intensity.to_array(),
                "inner_cone_deg": inner_cone.to_degrees(),
                "outer_cone_deg": outer_cone.to_degrees(),
            }),
        })
        .collect();
    let doc = json!({
        "scene": scene.name,
        "units": "metres; directional irradiance W/m^2, point and spot intensity W/sr; albedo linear",
        "camera": {
            "eye": cam.eye.to_array(),
            "target": cam.target.to_array(),
            "up": cam.up.to_array(),
            "yfov_deg": cam.yfov.to_degrees(),
        },
        "lights": lights,
        "materials": materials,
        "meshes": meshes,
    });
    let path = dir.join("scene.json");
    std::fs::write(&path, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("wrote {} ({} meshes, {} materials)", path.display(), meshes.len(), materials.len());
    Ok(())
}
