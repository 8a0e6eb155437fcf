//! Where the volume sits in the world: an axis-aligned cube of `resolution^3` cubic cells.

use glam::{DVec3, IVec3, Vec3};

/// Placement of one volume (one cascade, when cascades come) in world space.
///
/// Cell `(i, j, k)` spans `origin + [i, i+1] x [j, j+1] x [k, k+1] * cell_size`; its centre is the
/// texel centre `(i + 0.5) / resolution` of the volume textures. Linear cell index
/// `i + resolution * (j + resolution * k)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridPlacement {
    /// World position of the cube's minimum corner (m).
    pub origin: Vec3,
    /// Edge length of one cell (m).
    pub cell_size: f32,
    /// Cells along each axis.
    pub resolution: u32,
}

impl GridPlacement {
    /// A cube of `resolution^3` cells that contains the box `[min, max]`, centred on it, with
    /// `margin_cells` empty cells of slack on each side of the box's longest axis so that the
    /// half-cell injection shift and trilinear lookups near walls stay inside the volume.
    pub fn fit_bounds(min: Vec3, max: Vec3, resolution: u32, margin_cells: f32) -> Self {
        let extent = (max - min).max_element().max(1e-6);
        let usable = (resolution as f32 - 2.0 * margin_cells).max(1.0);
        let cell_size = extent / usable;
        let centre = 0.5 * (min + max);
        let origin = centre - Vec3::splat(0.5 * cell_size * resolution as f32);
        Self { origin, cell_size, resolution }
    }

    /// A cube of `resolution^3` cells of `cell_size` around `centre`, its origin snapped to a
    /// whole multiple of the cell size so that moving the centre by less than a cell moves
    /// nothing (a volume that follows the camera does not swim).
    pub fn centred_snapped(centre: Vec3, cell_size: f32, resolution: u32) -> Self {
        let half = 0.5 * cell_size * resolution as f32;
        let origin = ((centre - Vec3::splat(half)) / cell_size).round() * cell_size;
        Self { origin, cell_size, resolution }
    }

    /// Edge length of the whole cube (m).
    pub fn extent(&self) -> f32 {
        self.cell_size * self.resolution as f32
    }

    pub fn centre(&self) -> Vec3 {
        self.origin + Vec3::splat(0.5 * self.extent())
    }

    pub fn max(&self) -> Vec3 {
        self.origin + Vec3::splat(self.extent())
    }

    pub fn cell_count(&self) -> u64 {
        (self.resolution as u64).pow(3)
    }

    /// Continuous grid coordinates: cell `(i, j, k)` spans `[i, i + 1)` on each axis.
    pub fn grid_from_world(&self, p: DVec3) -> DVec3 {
        (p - self.origin.as_dvec3()) / self.cell_size as f64
    }

    /// The cell that contains `p`, which may lie outside the volume.
    pub fn cell_of(&self, p: DVec3) -> IVec3 {
        let g = self.grid_from_world(p).floor();
        IVec3::new(g.x as i32, g.y as i32, g.z as i32)
    }

    /// Whether the box of its cells holds the point `p` (the lowest faces in, the highest out).
    pub fn holds(&self, p: Vec3) -> bool {
        let g = (p - self.origin) / self.cell_size;
        g.min_element() >= 0.0 && g.max_element() < self.resolution as f32
    }

    pub fn contains_cell(&self, c: IVec3) -> bool {
        let n = self.resolution as i32;
        c.cmpge(IVec3::ZERO).all() && c.cmplt(IVec3::splat(n)).all()
    }

    pub fn cell_index(&self, c: IVec3) -> usize {
        let n = self.resolution as usize;
        c.x as usize + n * (c.y as usize + n * c.z as usize)
    }

    pub fn cell_centre(&self, c: IVec3) -> DVec3 {
        self.origin.as_dvec3() + (c.as_dvec3() + DVec3::splat(0.5)) * self.cell_size as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_contains_bounds_with_margin() {
        let g = GridPlacement::fit_bounds(Vec3::new(-1.0, 0.0, -0.5), Vec3::new(1.0, 0.5, 0.5), 32, 1.0);
        assert!((g.extent() - 2.0 * 32.0 / 30.0).abs() < 1e-5, "extent {}", g.extent());
        assert!(g.origin.cmple(Vec3::new(-1.0, 0.0, -0.5) - g.cell_size * 0.99).all());
        assert!(g.max().cmpge(Vec3::new(1.0, 0.5, 0.5) + g.cell_size * 0.99).all());
    }

    #[test]
    fn snapped_placement_moves_in_whole_cells() {
        let a = GridPlacement::centred_snapped(Vec3::new(10.2, 1.7, -3.3), 0.5, 32);
        let b = GridPlacement::centred_snapped(Vec3::new(10.22, 1.6, -3.31), 0.5, 32);
        assert_eq!(a, b, "sub-cell moves keep the placement");
        let c = GridPlacement::centred_snapped(Vec3::new(10.8, 1.7, -3.3), 0.5, 32);
        assert!(((c.origin - a.origin) / 0.5 - ((c.origin - a.origin) / 0.5).round()).abs().max_element() < 1e-5);
        assert!((c.origin - a.origin).length() > 0.4);
        for g in [a, c] {
            let k = g.origin / 0.5;
            assert!((k - k.round()).abs().max_element() < 1e-4, "origin {} is not on the cell lattice", g.origin);
            assert!((g.centre() - Vec3::new(10.5, 1.7, -3.3)).abs().max_element() <= 0.5 + 0.26);
        }
    }

    #[test]
    fn cell_round_trip() {
        let g = GridPlacement { origin: Vec3::new(-1.0, 2.0, 0.5), cell_size: 0.25, resolution: 8 };
        for c in [IVec3::ZERO, IVec3::new(7, 3, 5), IVec3::new(1, 7, 0)] {
            assert_eq!(g.cell_of(g.cell_centre(c)), c);
        }
        assert!(!g.contains_cell(IVec3::new(8, 0, 0)));
        assert!(!g.contains_cell(IVec3::new(0, -1, 0)));
    }
}

/// The GPU copy of a [`GridPlacement`]: WGSL `struct Grid` in `sh.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GridUniform {
    pub origin: [f32; 3],
    pub cell_size: f32,
    pub resolution: u32,
    pub cell_count: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

impl GridUniform {
    pub fn new(g: &GridPlacement) -> Self {
        Self {
            origin: g.origin.to_array(),
            cell_size: g.cell_size,
            resolution: g.resolution,
            cell_count: g.resolution.pow(3),
            _pad0: 0,
            _pad1: 0,
        }
    }
}

#[cfg(test)]
mod layout_tests {
    use super::*;
    use std::mem::offset_of;

    #[test]
    fn grid_uniform_matches_wgsl_layout() {
        crate::util::assert_wgsl_layout(
            crate::util::SH_WGSL,
            "Grid",
            std::mem::size_of::<GridUniform>(),
            &[
                ("origin", offset_of!(GridUniform, origin)),
                ("cell_size", offset_of!(GridUniform, cell_size)),
                ("resolution", offset_of!(GridUniform, resolution)),
                ("cell_count", offset_of!(GridUniform, cell_count)),
                ("_pad0", offset_of!(GridUniform, _pad0)),
                ("_pad1", offset_of!(GridUniform, _pad1)),
            ],
        );
    }
}
