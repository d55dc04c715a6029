//! Cell grid for neighbour search, periodic in x (and in y for periodic boxes).
//!
//! Cells are at least one diameter (times 1 + 10⁻⁶) on a side, so a disk can only touch disks
//! in the 3×3 block of cells around its own. Each cell keeps its members in a small fixed array
//! (cache-friendly, no linked lists): a cell of side < 2d can hold at most 9 non-overlapping
//! centres, and cells are sized below 2d whenever the box allows.

/// Members a cell can hold.
pub const CELL_CAP: usize = 16;

/// The grid.
#[derive(Debug, Clone)]
pub struct Cells {
    pub nx: i32,
    pub ny: i32,
    /// Cell width and height (m), and the y of the grid's lower edge.
    pub cw: f64,
    pub ch: f64,
    pub y0: f64,
    pub periodic_y: bool,
    members: Vec<u32>,
    count: Vec<u8>,
    /// Per particle: its cell and its slot in that cell.
    cell_of: Vec<u32>,
    slot_of: Vec<u8>,
}

/// A cell had no room: only possible if disks overlap badly (an engine bug).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellOverflow {
    pub cell: u32,
}

impl Cells {
    /// A grid over `[0, width) × [y0, y0 + height)` for disks of diameter `d`.
    pub fn new(width: f64, y0: f64, height: f64, d: f64, periodic_y: bool, n: usize) -> Cells {
        let min = d * (1.0 + 1e-6);
        let nx = ((width / min).floor() as i32).max(1);
        let ny = ((height / min).floor() as i32).max(1);
        let ncell = (nx as usize) * (ny as usize);
        Cells {
            nx,
            ny,
            cw: width / nx as f64,
            ch: height / ny as f64,
            y0,
            periodic_y,
            members: vec![u32::MAX; ncell * CELL_CAP],
            count: vec![0; ncell],
            cell_of: vec![u32::MAX; n],
            slot_of: vec![0; n],
        }
    }

    /// Cell coordinates of a point (clamped into the grid).
    #[inline]
    pub fn coords(&self, x: f64, y: f64) -> (i32, i32) {
        let cx = ((x / self.cw).floor() as i32).clamp(0, self.nx - 1);
        let cy = (((y - self.y0) / self.ch).floor() as i32).clamp(0, self.ny - 1);
        (cx, cy)
    }

    /// Linear index of (possibly out-of-range, periodic) cell coordinates.
    #[inline(always)]
    pub fn index(&self, cx: i32, cy: i32) -> u32 {
        let x = cx.rem_euclid(self.nx);
        let y = if self.periodic_y { cy.rem_euclid(self.ny) } else { cy };
        (y * self.nx + x) as u32
    }

    /// Put particle `i` in cell `c`.
    #[inline]
    pub fn insert(&mut self, i: u32, c: u32) -> Result<(), CellOverflow> {
        let n = self.count[c as usize] as usize;
        if n >= CELL_CAP {
            return Err(CellOverflow { cell: c });
        }
        self.members[c as usize * CELL_CAP + n] = i;
        self.count[c as usize] = n as u8 + 1;
        self.cell_of[i as usize] = c;
        self.slot_of[i as usize] = n as u8;
        Ok(())
    }

    /// Take particle `i` out of its cell.
    #[inline]
    pub fn remove(&mut self, i: u32) {
        let c = self.cell_of[i as usize] as usize;
        let s = self.slot_of[i as usize] as usize;
        let last = self.count[c] as usize - 1;
        let moved = self.members[c * CELL_CAP + last];
        self.members[c * CELL_CAP + s] = moved;
        self.slot_of[moved as usize] = s as u8;
        self.members[c * CELL_CAP + last] = u32::MAX;
        self.count[c] = last as u8;
        self.cell_of[i as usize] = u32::MAX;
    }

    /// Move particle `i` to cell `c`.
    #[inline]
    pub fn relocate(&mut self, i: u32, c: u32) -> Result<(), CellOverflow> {
        if self.cell_of[i as usize] != c {
            self.remove(i);
            self.insert(i, c)?;
        }
        Ok(())
    }

    /// The cell particle `i` is listed in.
    #[inline(always)]
    pub fn cell_of(&self, i: u32) -> u32 {
        self.cell_of[i as usize]
    }

    /// Members of cell `c`.
    #[inline(always)]
    pub fn members(&self, c: u32) -> &[u32] {
        let n = self.count[c as usize] as usize;
        &self.members[c as usize * CELL_CAP..c as usize * CELL_CAP + n]
    }

    /// Call `f` with every cell of the 3×3 block around (cx, cy), each cell once (boxes with
    /// walls skip rows outside the grid).
    #[inline(always)]
    pub fn for_block(&self, cx: i32, cy: i32, mut f: impl FnMut(u32)) {
        for dy in -1..=1 {
            let y = cy + dy;
            if !self.periodic_y && (y < 0 || y >= self.ny) {
                continue;
            }
            if self.periodic_y && self.ny < 3 && dy != -1 && (cy + dy).rem_euclid(self.ny) == (cy - 1).rem_euclid(self.ny) {
                continue;
            }
            for dx in -1..=1 {
                if self.nx < 3 && dx != -1 && (cx + dx).rem_euclid(self.nx) == (cx - 1).rem_euclid(self.nx) {
                    continue;
                }
                f(self.index(cx + dx, y));
            }
        }
    }
}
