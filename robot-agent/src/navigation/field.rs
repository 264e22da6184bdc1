//! Distance fields: for each cell of a costmap, the distance to the nearest blocked cell.
//! The local planner keeps clear of obstacles with it; scan matching uses it as its
//! likelihood field.

use schemas::common::Vec2;

use crate::navigation::arastar::Costmap;

/// Where a grid of per-cell values lies: corner, size in cells, cell side.
#[derive(Debug, Clone, Copy)]
pub struct CellGrid {
    pub origin: Vec2,
    pub width: i32,
    pub height: i32,
    pub resolution: f64,
}

/// `values` (row-major over `grid`) at `p` and their gradient, interpolated bilinearly
/// between cell centres; `None` outside the grid.
pub fn bilinear(grid: &CellGrid, values: &[f32], p: Vec2) -> Option<(f64, f64, f64)> {
    let fx = (p.x - grid.origin.x) / grid.resolution - 0.5;
    let fy = (p.y - grid.origin.y) / grid.resolution - 0.5;
    let (x0, y0) = (fx.floor() as i32, fy.floor() as i32);
    if x0 < 0 || y0 < 0 || x0 + 1 >= grid.width || y0 + 1 >= grid.height {
        return None;
    }
    let (tx, ty) = (fx - f64::from(x0), fy - f64::from(y0));
    let v = |x: i32, y: i32| f64::from(values[(y * grid.width + x) as usize]);
    let (d00, d10, d01, d11) = (v(x0, y0), v(x0 + 1, y0), v(x0, y0 + 1), v(x0 + 1, y0 + 1));
    let d = d00 * (1.0 - tx) * (1.0 - ty)
        + d10 * tx * (1.0 - ty)
        + d01 * (1.0 - tx) * ty
        + d11 * tx * ty;
    let gx = ((d10 - d00) * (1.0 - ty) + (d11 - d01) * ty) / grid.resolution;
    let gy = ((d01 - d00) * (1.0 - tx) + (d11 - d10) * tx) / grid.resolution;
    Some((d, gx, gy))
}

/// Distance from each cell to the nearest blocked cell of a costmap, m.
#[derive(Debug, Clone)]
pub struct DistanceField {
    origin: Vec2,
    width: i32,
    height: i32,
    resolution: f64,
    distance: Vec<f32>,
}

impl DistanceField {
    /// Two-pass chamfer distance transform of the costmap's blocked cells.
    pub fn new(map: &Costmap) -> Self {
        let (w, h) = (map.width, map.height);
        let far = 1e6f32;
        let mut d: Vec<f32> = map
            .cost
            .iter()
            .map(|c| if c.is_finite() { far } else { 0.0 })
            .collect();
        let idx = |x: i32, y: i32| (y * w + x) as usize;
        let (a, b) = (1.0f32, std::f32::consts::SQRT_2);
        for y in 0..h {
            for x in 0..w {
                let mut v = d[idx(x, y)];
                for (dx, dy, c) in [(-1, 0, a), (0, -1, a), (-1, -1, b), (1, -1, b)] {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && nx < w {
                        v = v.min(d[idx(nx, ny)] + c);
                    }
                }
                d[idx(x, y)] = v;
            }
        }
        for y in (0..h).rev() {
            for x in (0..w).rev() {
                let mut v = d[idx(x, y)];
                for (dx, dy, c) in [(1, 0, a), (0, 1, a), (1, 1, b), (-1, 1, b)] {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && nx < w && ny < h {
                        v = v.min(d[idx(nx, ny)] + c);
                    }
                }
                d[idx(x, y)] = v;
            }
        }
        let res = map.resolution as f32;
        Self {
            origin: map.origin,
            width: w,
            height: h,
            resolution: map.resolution,
            distance: d.into_iter().map(|v| v * res).collect(),
        }
    }

    /// Distance and its gradient at `p`, interpolated bilinearly between cell centres (for
    /// scan matching); 0 and no gradient outside the map.
    pub fn smooth(&self, p: Vec2) -> (f64, f64, f64) {
        let grid = CellGrid {
            origin: self.origin,
            width: self.width,
            height: self.height,
            resolution: self.resolution,
        };
        bilinear(&grid, &self.distance, p).unwrap_or((0.0, 0.0, 0.0))
    }

    /// Distance to the nearest obstacle at `p`; 0 outside the map.
    pub fn at(&self, p: Vec2) -> f64 {
        let x = ((p.x - self.origin.x) / self.resolution).floor() as i32;
        let y = ((p.y - self.origin.y) / self.resolution).floor() as i32;
        if x < 0 || y < 0 || x >= self.width || y >= self.height {
            return 0.0;
        }
        f64::from(self.distance[(y * self.width + x) as usize])
    }
}
