//! Cell grid for neighbour search, periodic in x (and in y for periodic boxes).
//!
//! Cells are at least one diameter (times 1 + 10⁻⁶) on a side, so a disk can only touch disks
//! in the 3×3 block of cells around its own. Each cell keeps its members in a small fixed array
//! (cache-friendly, no linked lists), sized from the geometry: a square of side s split into
//! sub-squares of side d/√2 holds at most one non-overlapping centre per sub-square, so
//! `(⌊√2·s/d⌋ + 1)²` members always fit. Cells are as small as allowed, so from 3 cells a side
//! on their side is below √2·d and the capacity is 4: 16 bytes a cell instead of the 64 of the
//! former fixed capacity of 16 (cells outnumber disks 1.6 to 1 at φ = 0.5, so that was half
//! the engine's memory).

/// Wrap a cell coordinate into `0..n` (cheap when it is at most one grid away, as it always is
/// between commits except after very long flights).
#[inline(always)]
pub(super) fn wrap_cell(c: i32, n: i32) -> i32 {
    if c < 0 {
        if c >= -n {
            c + n
        } else {
            c.rem_euclid(n)
        }
    } else if c >= n {
        if c < 2 * n {
            c - n
        } else {
            c.rem_euclid(n)
        }
    } else {
        c
    }
}

/// Members a cell of side `s` can hold for disks of diameter `d` (see the module docs).
pub fn cell_capacity(s: f64, d: f64) -> usize {
    let k = (std::f64::consts::SQRT_2 * s / d).floor() as usize + 1;
    (k * k).clamp(4, 255)
}

/// Cells along x and y of a grid over `width × height` for disks of diameter `d`: as many as
/// fit at least one diameter (times 1 + 10⁻⁶) on a side, at least one. In floating point, so
/// that the memory check ([`super::init::check_memory`]) can size a box of 10¹⁰ m before
/// anything is allocated.
pub fn grid_size(width: f64, height: f64, d: f64) -> (f64, f64) {
    let min = d * (1.0 + 1e-6);
    (
        (width / min).floor().max(1.0),
        (height / min).floor().max(1.0),
    )
}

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
    /// Members a cell can hold.
    pub cap: usize,
    inv_cw: f64,
    inv_ch: f64,
    members: Vec<u32>,
    count: Vec<u8>,
    /// Per particle: its slot in its cell. Which cell that is the engine knows from the
    /// particle's cell coordinates ([`Cells::index`] of them), which it reads anyway, so the
    /// grid keeps no copy: a `cell_of` array here was one more cache miss an event at large N
    /// (its read, 27% of the event loop's wall-clock samples at N = 262144; the rate moved
    /// within the machine's noise without it) and 4 bytes a disk.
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
        let (nx, ny) = grid_size(width, height, d);
        let (nx, ny) = (nx as i32, ny as i32);
        let ncell = (nx as usize) * (ny as usize);
        let (cw, ch) = (width / nx as f64, height / ny as f64);
        let cap = cell_capacity(cw.max(ch), d);
        Cells {
            nx,
            ny,
            cw,
            ch,
            y0,
            periodic_y,
            cap,
            inv_cw: 1.0 / cw,
            inv_ch: 1.0 / ch,
            // One extra, always empty cell (`empty()`): the hot loop scans it for block rows
            // outside a walled grid instead of branching on them.
            members: super::huge::filled((ncell + 1) * cap, u32::MAX),
            count: super::huge::filled(ncell + 1, 0),
            slot_of: super::huge::filled(n, 0),
        }
    }

    /// Linear index of a point's cell (clamped into the grid), without divisions: a point on a
    /// boundary may land on either side, which the grid tolerates (cells are wider than d).
    #[inline(always)]
    pub fn cell_at(&self, x: f64, y: f64) -> (i32, i32, u32) {
        let cx = ((x * self.inv_cw) as i32).clamp(0, self.nx - 1);
        let cy = (((y - self.y0) * self.inv_ch) as i32).clamp(0, self.ny - 1);
        (cx, cy, (cy * self.nx + cx) as u32)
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
    /// (`wrap_cell`, not `rem_euclid`: no integer division on every crossing.)
    pub fn index(&self, cx: i32, cy: i32) -> u32 {
        let x = wrap_cell(cx, self.nx);
        let y = if self.periodic_y {
            wrap_cell(cy, self.ny)
        } else {
            cy
        };
        (y * self.nx + x) as u32
    }

    /// Put particle `i` in cell `c`.
    #[inline]
    pub fn insert(&mut self, i: u32, c: u32) -> Result<(), CellOverflow> {
        let n = self.count[c as usize] as usize;
        if n >= self.cap {
            return Err(CellOverflow { cell: c });
        }
        self.members[c as usize * self.cap + n] = i;
        self.count[c as usize] = n as u8 + 1;
        self.slot_of[i as usize] = n as u8;
        Ok(())
    }

    /// Take particle `i` out of its cell `c`.
    #[inline]
    pub fn remove(&mut self, i: u32, c: u32) {
        let c = c as usize;
        let s = self.slot_of[i as usize] as usize;
        debug_assert_eq!(
            self.members[c * self.cap + s],
            i,
            "particle {i} is not in cell {c}"
        );
        let last = self.count[c] as usize - 1;
        let moved = self.members[c * self.cap + last];
        self.members[c * self.cap + s] = moved;
        self.slot_of[moved as usize] = s as u8;
        self.members[c * self.cap + last] = u32::MAX;
        self.count[c] = last as u8;
    }

    /// Move particle `i` from its cell `from` to cell `to`. Inlined check, out-of-line move:
    /// after a collision the disk is nearly always still in the cell its crossings kept up to
    /// date.
    #[inline(always)]
    pub fn relocate(&mut self, i: u32, from: u32, to: u32) -> Result<(), CellOverflow> {
        if from != to {
            self.move_to(i, from, to)
        } else {
            Ok(())
        }
    }

    #[inline(never)]
    fn move_to(&mut self, i: u32, from: u32, to: u32) -> Result<(), CellOverflow> {
        self.remove(i, from);
        self.insert(i, to)
    }

    /// Rename the particles: particle `old` becomes `new_of_old[old]`. Every cell keeps its
    /// members in the same slots, so scans visit the same disks in the same order.
    pub fn renumber(&mut self, new_of_old: &[u32]) {
        for m in self.members.iter_mut() {
            if *m != u32::MAX {
                *m = new_of_old[*m as usize];
            }
        }
        let slot_of = self.slot_of.clone();
        for (old, &new) in new_of_old.iter().enumerate() {
            self.slot_of[new as usize] = slot_of[old];
        }
    }

    /// The particles in cell order (cells by index, members by slot): the renumbering that
    /// puts neighbours next to each other in memory. `order[k]` is the particle that becomes
    /// particle `k`.
    pub fn order(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity(self.slot_of.len());
        for c in 0..self.count.len() {
            out.extend_from_slice(self.members(c as u32));
        }
        out
    }

    /// A cell index that is never filled (lies outside the grid).
    #[inline(always)]
    pub fn empty(&self) -> u32 {
        (self.nx * self.ny) as u32
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.members.capacity() * 4 + self.count.capacity() + self.slot_of.capacity()
    }

    /// The slot particle `i` holds in its cell.
    #[inline(always)]
    pub fn slot_of(&self, i: u32) -> usize {
        self.slot_of[i as usize] as usize
    }

    /// The raw store for the hot loop: (members, counts, capacity); cell `c` lists
    /// `members[c·cap .. c·cap + counts[c]]`.
    #[inline(always)]
    pub fn raw(&self) -> (&[u32], &[u8], usize) {
        (&self.members, &self.count, self.cap)
    }

    /// Addresses of cell `c`'s count and first member slot, for prefetching (any `c`: an
    /// address outside the grid is only a useless hint).
    #[inline(always)]
    pub fn cell_ptrs(&self, c: isize) -> (*const u8, *const u8) {
        (
            self.count.as_ptr().wrapping_offset(c),
            self.members.as_ptr().wrapping_offset(c * self.cap as isize) as *const u8,
        )
    }

    /// Members of cell `c`.
    #[inline(always)]
    pub fn members(&self, c: u32) -> &[u32] {
        let n = self.count[c as usize] as usize;
        let base = c as usize * self.cap;
        // One bounds check for the whole cell (`n ≤ cap` always).
        let cell = &self.members[base..base + self.cap];
        &cell[..n.min(self.cap)]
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
            if self.periodic_y
                && self.ny < 3
                && dy != -1
                && (cy + dy).rem_euclid(self.ny) == (cy - 1).rem_euclid(self.ny)
            {
                continue;
            }
            for dx in -1..=1 {
                if self.nx < 3
                    && dx != -1
                    && (cx + dx).rem_euclid(self.nx) == (cx - 1).rem_euclid(self.nx)
                {
                    continue;
                }
                f(self.index(cx + dx, y));
            }
        }
    }
}
