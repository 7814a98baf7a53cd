//! A bucket grid over fixed points (a placed shape's cell centres): the points sorted into square buckets,
//! for queries that look at the buckets near a point only (the nearest cell, the cells under a disc).

/// The bounding box of `points` (lowest and highest coordinates; infinite when there are none).
pub fn bounds(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Points sorted into square buckets (compressed rows: `start[b]..start[b + 1]` indexes `items`).
#[derive(Debug, Clone)]
pub struct BucketGrid {
    /// The lower left corner of bucket (0, 0).
    pub origin: [f64; 2],
    /// The side of a bucket.
    pub size: f64,
    /// Buckets along x.
    pub nx: usize,
    /// Buckets along y.
    pub ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl BucketGrid {
    /// The cells' buckets: square buckets of side `l_cell` (doubled until there are at most about four
    /// per cell) over the cells' bounding box.
    pub fn new(cells: &[[f64; 2]], l_cell: f64) -> BucketGrid {
        let (lo, hi) = bounds(cells);
        if cells.is_empty() || !lo.iter().chain(&hi).all(|v| v.is_finite()) {
            // One bucket holding every cell (only for shapes that no loader makes).
            return BucketGrid {
                origin: [0.0, 0.0],
                size: 1.0,
                nx: 1,
                ny: 1,
                start: vec![0, cells.len() as u32],
                items: (0..cells.len() as u32).collect(),
            };
        }
        let mut size = if l_cell.is_finite() && l_cell > 0.0 {
            l_cell
        } else {
            1.0
        };
        let limit = 4 * cells.len() + 16;
        let dims = |size: f64| {
            let nx = ((hi[0] - lo[0]) / size).floor() + 1.0;
            let ny = ((hi[1] - lo[1]) / size).floor() + 1.0;
            (nx, ny)
        };
        loop {
            let (nx, ny) = dims(size);
            if nx * ny <= limit as f64 {
                break;
            }
            size *= 2.0;
        }
        let (nx, ny) = dims(size);
        let (nx, ny) = (nx as usize, ny as usize);
        let mut grid = BucketGrid {
            origin: lo,
            size,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: vec![0; cells.len()],
        };
        let keys: Vec<usize> = cells
            .iter()
            .map(|c| {
                let (bx, by) = grid.bucket_of(*c);
                by * nx + bx
            })
            .collect();
        for &k in &keys {
            grid.start[k + 1] += 1;
        }
        for b in 0..nx * ny {
            grid.start[b + 1] += grid.start[b];
        }
        let mut fill = grid.start.clone();
        for (i, &k) in keys.iter().enumerate() {
            grid.items[fill[k] as usize] = i as u32;
            fill[k] += 1;
        }
        grid
    }

    /// Bucket coordinates of `p`, clamped into the grid.
    pub fn bucket_of(&self, p: [f64; 2]) -> (usize, usize) {
        let f = |v: f64, o: f64, n: usize| {
            let b = ((v - o) / self.size).floor();
            if b.is_nan() || b < 0.0 {
                0
            } else {
                (b as usize).min(n - 1)
            }
        };
        (
            f(p[0], self.origin[0], self.nx),
            f(p[1], self.origin[1], self.ny),
        )
    }

    /// The cells of bucket `(bx, by)`.
    pub fn bucket(&self, bx: usize, by: usize) -> &[u32] {
        let b = by * self.nx + bx;
        &self.items[self.start[b] as usize..self.start[b + 1] as usize]
    }
}
