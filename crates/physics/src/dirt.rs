//! Dirt: a coverage map of patches per cell, wiped by the sponge's underside.

use rapier3d::math::{Pose, Real};
use rapier3d::parry::query::PointQuery;
use rapier3d::parry::shape::Cuboid;

use crate::layout::TableLayout;

/// Which patches of each cell are wiped.
#[derive(Clone, Debug, PartialEq)]
pub struct Dirt {
    patches_per_side: usize,
    clean_fraction: Real,
    /// Per cell, per patch (row-major in the cell), wiped or not.
    wiped: Vec<bool>,
}

impl Dirt {
    /// Every cell dirty.
    pub fn new(cells: usize, patches_per_side: usize, clean_fraction: Real) -> Dirt {
        Dirt {
            patches_per_side,
            clean_fraction,
            wiped: vec![false; cells * patches_per_side * patches_per_side],
        }
    }

    fn patches(&self) -> usize {
        self.patches_per_side * self.patches_per_side
    }

    pub fn patches_per_side(&self) -> usize {
        self.patches_per_side
    }

    /// A cell's patches, wiped or not.
    pub fn cell_patches(&self, cell: usize) -> &[bool] {
        &self.wiped[cell * self.patches()..(cell + 1) * self.patches()]
    }

    /// Share of a cell's patches wiped.
    pub fn wiped_fraction(&self, cell: usize) -> Real {
        let patches = self.cell_patches(cell);
        patches.iter().filter(|&&w| w).count() as Real / patches.len() as Real
    }

    /// A cell is clean when at least the clean fraction of its patches is wiped.
    pub fn is_clean(&self, cell: usize) -> bool {
        self.wiped_fraction(cell) >= self.clean_fraction - 1e-6
    }

    /// Makes a cell all dirty or all clean.
    pub fn set_dirty(&mut self, cell: usize, dirty: bool) {
        let n = self.patches();
        self.wiped[cell * n..(cell + 1) * n].fill(!dirty);
    }

    /// Wipes the patches whose centres lie under `footprint` (a box at `pose`, its z half extent
    /// reaching the table top); returns how many were newly wiped.
    pub(crate) fn wipe_under(
        &mut self,
        layout: &TableLayout,
        footprint: &Cuboid,
        pose: &Pose,
    ) -> usize {
        let n = self.patches_per_side;
        // Only cells the footprint can reach: their centres within half a cell's diagonal plus
        // the footprint's own.
        let reach = layout.cell_size() * std::f32::consts::FRAC_1_SQRT_2
            + footprint.half_extents.x.hypot(footprint.half_extents.y);
        let mut newly = 0;
        for cell in 0..layout.cells() {
            let offset = layout.cell_center(cell) - pose.translation;
            if offset.x.hypot(offset.y) > reach {
                continue;
            }
            for (k, center) in layout.patch_centers(cell, n).enumerate() {
                let slot = &mut self.wiped[cell * n * n + k];
                if !*slot && footprint.contains_point(pose, center) {
                    *slot = true;
                    newly += 1;
                }
            }
        }
        newly
    }
}
