//! Where the cells lie on the table top, and which cell a point is over. Geometry goes through
//! parry3d, rapier's own geometry library.

use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::parry::query::PointQuery;
use rapier3d::parry::shape::Cuboid;

use crate::config::TableConfig;

/// The W×H grid of square cells on the table top. Cells are numbered row-major from 0
/// (x = i mod W, y = i div W); grid x runs along world −y, grid y along world +x.
#[derive(Clone, Debug)]
pub struct TableLayout {
    width: usize,
    height: usize,
    cell_size: Real,
    /// The grid's frame: origin at its centre on the table top, x and y along the grid's.
    frame: Pose,
    /// One cell as a thin box around the table top, in its own frame.
    cell: Cuboid,
    /// The whole table top (grid and margin), in the grid's frame.
    top: Cuboid,
}

impl TableLayout {
    pub fn new(width: usize, height: usize, table: &TableConfig) -> TableLayout {
        let c = table.cell_size;
        let frame = Pose::from_parts(
            Vector::new(table.grid_center[0], table.grid_center[1], table.top_height),
            Rotation::from_rotation_z(-std::f32::consts::FRAC_PI_2),
        );
        TableLayout {
            width,
            height,
            cell_size: c,
            frame,
            cell: Cuboid::new(Vector::new(c / 2.0, c / 2.0, c / 2.0)),
            top: Cuboid::new(Vector::new(
                width as Real * c / 2.0 + table.margin,
                height as Real * c / 2.0 + table.margin,
                table.thickness / 2.0,
            )),
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    pub fn cell_size(&self) -> Real {
        self.cell_size
    }

    /// World z of the table top.
    pub fn top_height(&self) -> Real {
        self.frame.translation.z
    }

    /// The grid's frame: origin at its centre on the table top, x and y along the grid's axes.
    pub fn frame(&self) -> &Pose {
        &self.frame
    }

    /// Half extents of the table top (grid and margin), along the grid's x and y.
    pub fn top_half_extents(&self) -> [Real; 2] {
        [self.top.half_extents.x, self.top.half_extents.y]
    }

    fn local_center(&self, cell: usize) -> Vector {
        let (x, y) = (cell % self.width, cell / self.width);
        Vector::new(
            (x as Real - (self.width as Real - 1.0) / 2.0) * self.cell_size,
            (y as Real - (self.height as Real - 1.0) / 2.0) * self.cell_size,
            0.0,
        )
    }

    /// World position of a cell's centre on the table top.
    pub fn cell_center(&self, cell: usize) -> Vector {
        self.frame.transform_point(self.local_center(cell))
    }

    /// The cell's frame: at its centre on the table top, axes along the grid's.
    pub fn cell_pose(&self, cell: usize) -> Pose {
        Pose::from_parts(self.cell_center(cell), self.frame.rotation)
    }

    /// The cell whose square contains `point`'s vertical projection, if any.
    pub fn cell_under(&self, point: Vector) -> Option<usize> {
        let on_top = Vector::new(point.x, point.y, self.top_height());
        (0..self.cells()).find(|&cell| self.cell.contains_point(&self.cell_pose(cell), on_top))
    }

    /// The cell whose centre is nearest `point` horizontally, and that distance.
    pub fn nearest_cell(&self, point: Vector) -> (usize, Real) {
        let on_top = Vector::new(point.x, point.y, self.top_height());
        (0..self.cells())
            .map(|cell| (cell, (self.cell_center(cell) - on_top).length()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("a grid has cells")
    }

    /// Whether `point`'s vertical projection falls on the table top (grid and margin).
    pub fn over_table(&self, point: Vector) -> bool {
        let top_pose =
            self.frame
                .prepend_translation(Vector::new(0.0, 0.0, -self.top.half_extents.z));
        let on_top = Vector::new(
            point.x,
            point.y,
            self.top_height() - self.top.half_extents.z,
        );
        self.top.contains_point(&top_pose, on_top)
    }

    /// Centres of a cell's `n × n` dirt patches on the table top, row-major in the cell's frame.
    pub fn patch_centers(&self, cell: usize, n: usize) -> impl Iterator<Item = Vector> + '_ {
        let local = self.local_center(cell);
        let step = self.cell_size / n as Real;
        (0..n * n).map(move |k| {
            let (i, j) = ((k % n) as Real, (k / n) as Real);
            let offset = Vector::new(
                (i + 0.5) * step - self.cell_size / 2.0,
                (j + 0.5) * step - self.cell_size / 2.0,
                0.0,
            );
            self.frame.transform_point(local + offset)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_follow_the_grid_convention() {
        let layout = TableLayout::new(3, 2, &TableConfig::default());
        // Grid x along world −y, grid y along world +x, centred at (0.45, 0).
        let c0 = layout.cell_center(0);
        let c1 = layout.cell_center(1);
        let c3 = layout.cell_center(3);
        assert!(
            (c0 - Vector::new(0.39, 0.12, 0.0)).length() < 1e-5,
            "{c0:?}"
        );
        assert!((c1 - c0 - Vector::new(0.0, -0.12, 0.0)).length() < 1e-5);
        assert!((c3 - c0 - Vector::new(0.12, 0.0, 0.0)).length() < 1e-5);
        for cell in 0..6 {
            let center = layout.cell_center(cell);
            assert_eq!(
                layout.cell_under(center + Vector::new(0.05, 0.05, 0.3)),
                Some(cell)
            );
            assert_eq!(layout.nearest_cell(center).0, cell);
        }
        assert_eq!(layout.cell_under(Vector::new(2.0, 0.0, 0.0)), None);
        assert!(layout.over_table(c0 + Vector::new(0.0, 0.1, 0.0)));
        assert!(!layout.over_table(c0 + Vector::new(0.0, 0.2, 0.0)));
    }

    #[test]
    fn patches_tile_the_cell() {
        let layout = TableLayout::new(2, 2, &TableConfig::default());
        let patches: Vec<_> = layout.patch_centers(3, 8).collect();
        assert_eq!(patches.len(), 64);
        assert!(patches.iter().all(|&p| layout.cell_under(p) == Some(3)));
    }
}
