//! Prediction: when a disk next meets another disk (the cell block's lean or reference
//! scan), the lid or the piston, or crosses into another cell; and the pure contact functions
//! (parry's naming: `predict_<shape>_<shape>`).

use super::*;

impl Engine {
    /// Earliest collision of disk `i` with a disk in cell `c` that beats `best`.
    #[inline(always)]
    pub(super) fn scan_cell(&self, i: usize, di: &Disk, c: u32, best: &mut Pending) {
        let now = self.now;
        let geometry = &self.state.geometry;
        let images = self.images;
        for &j in self.cells.members(c) {
            let j = j as usize;
            if j == i {
                continue;
            }
            if let Some(t) = pair_contact(geometry, images, di, &self.origin[j], self.sigma2, now) {
                if t < best.t {
                    *best = Pending {
                        t,
                        kind: Kind::Disk,
                        partner: j as u32,
                        pcount: 0,
                    };
                }
            }
        }
    }

    /// Column indices around `cx` (periodic) and row indices around `cy` (periodic, or cut at
    /// the walls: `-1` marks a row outside the grid).
    #[inline(always)]
    pub(super) fn block(&self, cx: i32, cy: i32) -> ([i32; 3], [i32; 3]) {
        let (nx, ny) = (self.cells.nx, self.cells.ny);
        let x = wrap_cell(cx, nx);
        let xs = [
            if x == 0 { nx - 1 } else { x - 1 },
            x,
            if x + 1 == nx { 0 } else { x + 1 },
        ];
        let ys = if self.cells.periodic_y {
            let y = wrap_cell(cy, ny);
            [
                if y == 0 { ny - 1 } else { y - 1 },
                y,
                if y + 1 == ny { 0 } else { y + 1 },
            ]
        } else {
            [
                if cy >= 1 { cy - 1 } else { -1 },
                cy,
                if cy + 1 < ny { cy + 1 } else { -1 },
            ]
        };
        (xs, ys)
    }

    /// The 9 cells of the block around (cx, cy) in scan order (rows, then columns), rows
    /// outside a walled grid replaced by the empty cell. Only for grids ≥ 3 cells a side
    /// (the lean path: ≥ 5), where the 9 are distinct.
    #[inline(always)]
    pub(super) fn block_cells(&self, cx: i32, cy: i32) -> [u32; 9] {
        let (nx, ny) = (self.cells.nx, self.cells.ny);
        if cx >= 1 && cx + 1 < nx && cy >= 1 && cy + 1 < ny {
            // Away from every edge (most disks): no wrap, no cut.
            let c = (cy * nx + cx) as u32;
            let (s, n) = (c - nx as u32, c + nx as u32);
            return [s - 1, s, s + 1, c - 1, c, c + 1, n - 1, n, n + 1];
        }
        let (xs, ys) = self.block(cx, cy);
        let nx = self.cells.nx;
        let empty = self.cells.empty();
        let mut out = [empty; 9];
        for (r, &y) in ys.iter().enumerate() {
            if y >= 0 {
                for (k, &x) in xs.iter().enumerate() {
                    out[3 * r + k] = (y * nx + x) as u32;
                }
            }
        }
        out
    }

    /// The invariants of a lean pair check now.
    #[inline(always)]
    pub(super) fn lean_params(&self) -> lean::Lean {
        let w = self.state.geometry.width;
        let h = self.state.geometry.periodic_height.unwrap_or(0.0);
        lean::Lean {
            now: self.now,
            sigma2: self.sigma2,
            w,
            h,
            hw: 0.5 * w,
            hh: 0.5 * h,
        }
    }

    /// [`Engine::scan_lean`] over the full block of an interior cell (away from every edge, a
    /// store of 4 slots a cell), given as three runs of three adjacent cells starting at
    /// `rows`; disk `i` is in the centre cell.
    #[inline(always)]
    pub(super) fn scan_lean_block(
        &self,
        i: usize,
        di: &Disk,
        rows: [u32; 3],
        best: Pending,
    ) -> Pending {
        let k = self.lean_params();
        let store = self.cells.raw();
        let own = self.cells.slot_of(i as u32);
        let (i, o, bt) = (i as u32, &self.origin[..], best.t);
        let (bt, bj) = if self.cells.periodic_y {
            lean::scan_block::<true>(&k, i, di, rows, own, store, o, bt)
        } else {
            lean::scan_block::<false>(&k, i, di, rows, own, store, o, bt)
        };
        best.or_disk(bt, bj)
    }

    /// The lean scan: the earliest disk contact in `cells` that beats `best` (ties keep the
    /// first found, as the generic scan does).
    #[inline(always)]
    pub(super) fn scan_lean(
        &self,
        i: usize,
        di: &Disk,
        cells: &[u32],
        own: Option<usize>,
        best: Pending,
    ) -> Pending {
        let k = self.lean_params();
        let store = self.cells.raw();
        let (i, o, bt) = (i as u32, &self.origin[..], best.t);
        // Disk i's own cell (at `own` in `cells`) and its slot there.
        let own = own.map(|at| (at, self.cells.slot_of(i)));
        let (bt, bj) = match (store.2 == 4, self.cells.periodic_y) {
            (true, true) => lean::scan_gathered::<true>(&k, i, di, cells, own, store, o, bt),
            (true, false) => lean::scan_gathered::<false>(&k, i, di, cells, own, store, o, bt),
            (false, true) => lean::scan::<true>(&k, i, di, cells, store, o, bt),
            (false, false) => lean::scan::<false>(&k, i, di, cells, store, o, bt),
        };
        best.or_disk(bt, bj)
    }

    /// Full prediction: the earliest collision of disk `i` (disks in its 3×3 block, lid,
    /// piston), kept as its candidate, then its next cell crossing; schedule the earlier.
    pub(super) fn predict(&mut self, i: usize) {
        let now = self.now;
        let di = self.origin[i];
        let mut best = NO_EVENT;
        match self.search {
            NeighbourSearch::Cells if self.lean => {
                let (cx, cy) = (self.hot[i].cx, self.hot[i].cy);
                let (nx, ny) = (self.cells.nx, self.cells.ny);
                if cx >= 1 && cx + 1 < nx && cy >= 1 && cy + 1 < ny && self.cells.cap == 4 {
                    // Away from every edge (most disks): three runs of adjacent cells.
                    let c = (cy * nx + cx) as u32;
                    let rows = [c - nx as u32 - 1, c - 1, c + nx as u32 - 1];
                    best = self.scan_lean_block(i, &di, rows, best);
                } else {
                    let cells = self.block_cells(cx, cy);
                    // Disk i's own cell is the block's centre.
                    best = self.scan_lean(i, &di, &cells, Some(4), best);
                }
            }
            NeighbourSearch::Cells => {
                let (xs, ys) = self.block(self.hot[i].cx, self.hot[i].cy);
                let nx = self.cells.nx;
                for &y in &ys {
                    if y < 0 {
                        continue;
                    }
                    for &x in &xs {
                        self.scan_cell(i, &di, (y * nx + x) as u32, &mut best);
                    }
                }
            }
            NeighbourSearch::AllPairs => {
                for j in 0..self.state.len() {
                    if j == i {
                        continue;
                    }
                    if let Some(t) = pair_contact(
                        &self.state.geometry,
                        Images::Three,
                        &di,
                        &self.origin[j],
                        self.sigma2,
                        now,
                    ) {
                        if t < best.t {
                            best = Pending {
                                t,
                                kind: Kind::Disk,
                                partner: j as u32,
                                pcount: 0,
                            };
                        }
                    }
                }
            }
        }
        if best.kind == Kind::Disk {
            best.pcount = self.hot[best.partner as usize].counter;
        }
        if let Some(lid) = self.lid {
            if let Some(t) = predict_disk_lid(&di, self.gravity, lid, self.sigma) {
                let t = t.max(now);
                if t < best.t {
                    best = Pending {
                        t,
                        kind: Kind::Lid,
                        partner: WALL,
                        pcount: 0,
                    };
                }
            }
        }
        if let Some(drive) = self.drive {
            if let Some((t, recheck)) =
                predict_disk_piston(&di, self.gravity, &drive, self.sigma, now, best.t)
            {
                let t = t.max(now);
                if t < best.t {
                    best = Pending {
                        t,
                        kind: if recheck { Kind::Recheck } else { Kind::Piston },
                        partner: WALL,
                        pcount: 0,
                    };
                }
            }
        }
        self.hot[i].set_candidate(best);
        self.schedule(i, best);
    }

    /// Schedule the earlier of `candidate` and the next cell crossing.
    #[inline(always)]
    pub(super) fn schedule(&mut self, i: usize, candidate: Pending) {
        let (tc, kc) = if self.straight {
            self.predict_crossing_straight(i)
        } else {
            self.predict_crossing(i)
        };
        let (t, kind) = if tc < candidate.t {
            (tc, kc)
        } else {
            (candidate.t, candidate.kind)
        };
        self.hot[i].pending = kind;
        self.queue.set(i as u32, t);
    }

    /// After disk `i` entered a new cell moving along `kind`: scan only the three cells that
    /// came into its block, against its kept candidate. A kept candidate whose partner has
    /// changed since means a full prediction.
    pub(super) fn predict_after_crossing(&mut self, i: usize, kind: Kind) {
        let mut best = self.hot[i].candidate();
        if best.kind == Kind::Disk && self.hot[best.partner as usize].counter != best.pcount {
            self.predict(i);
            return;
        }
        let di = self.origin[i];
        let before = best;
        if self.lean {
            let cells = self.block_cells(self.hot[i].cx, self.hot[i].cy);
            // The entered column (x: cells 2, 5, 8 or 0, 3, 6) or row (y: 6..9 or 0..3), in the
            // generic scan's order.
            let entered: [u32; 3] = match kind {
                Kind::Xp => [cells[2], cells[5], cells[8]],
                Kind::Xm => [cells[0], cells[3], cells[6]],
                Kind::Yp => [cells[6], cells[7], cells[8]],
                // Only crossings come here; −y is the bottom row.
                Kind::Ym | Kind::None | Kind::Disk | Kind::Lid | Kind::Piston | Kind::Recheck => {
                    [cells[0], cells[1], cells[2]]
                }
            };
            best = self.scan_lean(i, &di, &entered, None, best);
        } else {
            self.scan_entered(i, &di, kind, &mut best);
        }
        if best.kind == Kind::Disk && (best.partner != before.partner || before.kind != Kind::Disk)
        {
            best.pcount = self.hot[best.partner as usize].counter;
        }
        self.hot[i].set_candidate(best);
        self.schedule(i, best);
    }

    /// The generic partial scan after a crossing: the three cells that entered the block.
    pub(super) fn scan_entered(&self, i: usize, di: &Disk, kind: Kind, best: &mut Pending) {
        let (xs, ys) = self.block(self.hot[i].cx, self.hot[i].cy);
        let nx = self.cells.nx;
        match kind {
            Kind::Xp | Kind::Xm => {
                let x = if kind == Kind::Xp { xs[2] } else { xs[0] };
                for &y in &ys {
                    if y >= 0 {
                        self.scan_cell(i, di, (y * nx + x) as u32, best);
                    }
                }
            }
            // Only crossings come here: the other kinds take the −y row, as `Ym` does.
            Kind::Yp
            | Kind::Ym
            | Kind::None
            | Kind::Disk
            | Kind::Lid
            | Kind::Piston
            | Kind::Recheck => {
                let y = if kind == Kind::Yp { ys[2] } else { ys[0] };
                if y >= 0 {
                    for &x in &xs {
                        self.scan_cell(i, di, (y * nx + x) as u32, best);
                    }
                }
            }
        }
    }

    /// [`Engine::predict_crossing`] without gravity, with selects instead of branches (the
    /// signs of a velocity are coin flips a branch predictor loses): the same expressions, so
    /// the same times bit for bit. `.max(now)` is [`later`] (one `maxsd`; `f64::max` adds a
    /// NaN fix-up of five instructions, and a NaN time here belongs to an axis the disk does
    /// not move along, which the selects discard).
    #[inline(always)]
    pub(super) fn predict_crossing_straight(&self, i: usize) -> (Real, Kind) {
        let now = self.now;
        let Disk {
            pos: p,
            vel: v,
            t: ti,
        } = self.origin[i];
        let c = &self.cells;
        let (cx, cy) = (self.hot[i].cx, self.hot[i].cy);
        let right = v.x > 0.0;
        let moves_x = right | (v.x < 0.0);
        let bx = (cx + right as i32) as Real * c.cw;
        let tx = later(ti + (bx - p.x) / v.x, now);
        let tx = pick(moves_x, tx, Real::INFINITY);
        let kx = pick_kind(moves_x, pick_kind(right, Kind::Xp, Kind::Xm), Kind::None);
        let up = c.periodic_y | (cy + 1 < c.ny);
        let down = c.periodic_y | (cy > 0);
        let y_lo = c.y0 + cy as Real * c.ch;
        let y_hi = y_lo + c.ch;
        let rising = v.y > 0.0;
        // `&` and `|`, not `&&` and `||`: no short-circuit branches.
        let moves_y = (rising & up) | ((v.y < 0.0) & down);
        let by = pick(rising, y_hi, y_lo);
        let ty = later(ti + (by - p.y) / v.y, now);
        let ky = pick_kind(rising, Kind::Yp, Kind::Ym);
        let take_y = moves_y & (ty < tx);
        (pick(take_y, ty, tx), pick_kind(take_y, ky, kx))
    }

    /// Next cell crossing of disk `i` (time, kind), or (∞, none).
    pub(super) fn predict_crossing(&self, i: usize) -> (Real, Kind) {
        if self.search == NeighbourSearch::AllPairs {
            return (Real::INFINITY, Kind::None);
        }
        let now = self.now;
        let Disk {
            pos: p,
            vel: v,
            t: ti,
        } = self.origin[i];
        let c = &self.cells;
        if self.gravity == 0.0 {
            return self.predict_crossing_straight(i);
        }
        let mut best = (Real::INFINITY, Kind::None);
        if v.x > 0.0 {
            let t = ti + ((self.hot[i].cx + 1) as Real * c.cw - p.x) / v.x;
            best = (t.max(now), Kind::Xp);
        } else if v.x < 0.0 {
            let t = ti + (self.hot[i].cx as Real * c.cw - p.x) / v.x;
            best = (t.max(now), Kind::Xm);
        }
        let cy = self.hot[i].cy;
        let up = c.periodic_y || cy + 1 < c.ny;
        let down = c.periodic_y || cy > 0;
        let y_lo = c.y0 + cy as Real * c.ch;
        let y_hi = y_lo + c.ch;
        // (Without gravity the straight-line form above has returned.)
        // A parabola crosses a row boundary twice: solving from the flight origin finds the
        // first crossing, which may be long past (an origin just above the boundary, a disk
        // falling back through it later swaps cells forever at one instant). Crossings do
        // not touch the physics, so they are solved from the disk's state *now*.
        let g = self.gravity;
        let (p, v) = self.origin[i].at(now, g);
        let ti = now;
        if up {
            if let Some(s) = first_contact(y_hi - p.y, -v.y, 0.5 * g) {
                let t = (ti + s).max(now);
                if t < best.0 {
                    best = (t, Kind::Yp);
                }
            }
        }
        if down {
            if let Some(s) = first_contact(p.y - y_lo, v.y, -0.5 * g) {
                let t = (ti + s).max(now);
                if t < best.0 {
                    best = (t, Kind::Ym);
                }
            }
        }
        best
    }
}

/// Contact time of disk `di` (a copy of disk i) and disk `j` (absolute, s), from the later of
/// their local times; `None` if they never touch on their current flights.
#[inline]
pub fn predict_disk_disk(
    state: &State,
    sigma2: Real,
    di: &Disk,
    j: usize,
    now: Real,
) -> Option<Real> {
    pair_contact(
        &state.geometry,
        Images::Three,
        di,
        &state.disks[j],
        sigma2,
        now,
    )
}

/// Which periodic images of a partner a pair prediction tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Images {
    /// The image nearest at `now` only: enough when partners come from the 3×3 cell block of
    /// a grid at least 5 cells across (their separation is then below half the box).
    Nearest,
    /// The nearest image and its two neighbours along each periodic axis, earliest contact
    /// wins: small grids and the all-pairs reference search.
    Three,
}

/// Contact time (absolute, s, ≥ `now`) of disk `di` with partner `dj`, both given by their
/// flight origins, or `None`.
///
/// The relative motion is solved from `t0 = max(t_i, t_j)` (a real instant of both flights,
/// never a virtual past of one), so the answer depends on the two flights only, not on when it
/// is asked. The periodic image is the one nearest at `now` (a pair that can touch soon is
/// then unambiguous), offset by an exact multiple of the box. Bit for bit the generic
/// [`first_contact`] with `c0 = |d|² − σ²`, `c1 = 2b`, `c2 = |v|²` (the factors 2 and 4 are
/// exact in binary), rejections ordered cheapest first: a receding pair (`b ≥ 0`) needs no
/// norm, a miss (negative discriminant) no square root or division.
#[inline(always)]
pub fn pair_contact(
    geometry: &Geometry,
    images: Images,
    di: &Disk,
    dj: &Disk,
    sigma2: Real,
    now: Real,
) -> Option<Real> {
    let g = geometry.gravity;
    let t0 = if di.t >= dj.t { di.t } else { dj.t };
    let (pi, vi) = if di.t == t0 {
        (di.pos, di.vel)
    } else {
        di.at(t0, g)
    };
    let (pj, vj) = if dj.t == t0 {
        (dj.pos, dj.vel)
    } else {
        dj.at(t0, g)
    };
    let v = vi - vj;
    let raw = pi - pj;
    // Nearest image at `now` (relative motion is straight even under gravity).
    let s = now - t0;
    let w = geometry.width;
    let sx = crate::math::image_shift(raw.x + v.x * s, w);
    let (h, sy) = match geometry.periodic_height {
        Some(h) => (h, crate::math::image_shift(raw.y + v.y * s, h)),
        None => (0.0, 0.0),
    };
    let solve = |dx: Real, dy: Real| -> Option<Real> {
        let b = dx * v.x + dy * v.y;
        if !(b < 0.0) {
            return None;
        }
        let c0 = (dx * dx + dy * dy) - sigma2;
        if c0 <= 0.0 {
            // Overlapped (by round-off) and approaching: now.
            return Some(t0.max(now));
        }
        let v2 = v.x * v.x + v.y * v.y;
        let disc = b * b - v2 * c0;
        if disc < 0.0 {
            return None;
        }
        Some((t0 + c0 / (disc.sqrt() - b)).max(now))
    };
    match images {
        Images::Nearest => solve(raw.x - sx, raw.y - sy),
        Images::Three => {
            let mut best: Option<Real> = None;
            let ys: &[Real] = if geometry.periodic_height.is_some() {
                &[-1.0, 0.0, 1.0]
            } else {
                &[0.0]
            };
            for kx in [-1.0, 0.0, 1.0] {
                for &ky in ys {
                    if let Some(t) = solve(raw.x - (sx + kx * w), raw.y - (sy + ky * h)) {
                        if best.is_none_or(|b| t < b) {
                            best = Some(t);
                        }
                    }
                }
            }
            best
        }
    }
}

/// Contact time of a disk with the lid at height `lid` (absolute, s).
#[inline]
pub fn predict_disk_lid(di: &Disk, g: Real, lid: Real, sigma: Real) -> Option<Real> {
    // Gap h − (y + d/2) ≥ 0: c0 = gap, c1 = −v_y, c2 = g/2.
    first_contact(lid - (di.pos.y + 0.5 * sigma), -di.vel.y, 0.5 * g).map(|s| di.t + s)
}

/// Contact time of a disk with the piston: the first root, piece by parabola piece, of the gap
/// between the disk's lower edge and the piston. Scans at most `PISTON_PIECES` pieces and
/// stops at `limit` (the disk's earliest other event). Returns `(t, true)` when it gave up and
/// asks to be called again at `t` (never in practice: a falling disk meets the piston within
/// one period).
#[inline]
pub fn predict_disk_piston(
    di: &Disk,
    g: Real,
    drive: &Drive,
    sigma: Real,
    now: Real,
    limit: Real,
) -> Option<(Real, bool)> {
    let Disk {
        pos: p,
        vel: v,
        t: ti,
    } = *di;
    let yb = p.y - 0.5 * sigma;
    // The piston never rises above y = 0: skip to when the lower edge gets there.
    let mut start = ti;
    if yb > 0.0 {
        // yb + v_y s − g s²/2 = 0, falling through 0.
        let s = first_contact(yb, v.y, -0.5 * g)?;
        start = ti + s;
    }
    if start >= limit {
        return None;
    }
    let mut m = drive.piece_index(start.max(now));
    for _ in 0..PISTON_PIECES {
        let piece = drive.piece(m);
        if piece.start >= limit {
            return None;
        }
        let s0 = if piece.start > start {
            piece.start
        } else {
            start
        };
        let dt = s0 - ti;
        let y = yb + v.y * dt - 0.5 * g * dt * dt;
        let vy = v.y - g * dt;
        let (yw, vw) = piece.state(s0);
        if let Some(s) = first_contact(y - yw, vy - vw, 0.5 * (-g - piece.accel)) {
            let t = s0 + s;
            if t <= piece.end {
                return Some((t, false));
            }
        }
        m += 1;
    }
    let t = drive.piece(m).start;
    if t >= limit {
        None
    } else {
        Some((t, true))
    }
}
