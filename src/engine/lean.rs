//! The lean pair check of the hot loop: [`super::pair_contact`] specialised to gravity 0 and
//! [`super::Images::Nearest`], with everything that does not depend on the partner hoisted
//! into [`Lean`] (σ², `now`, box sizes and half sizes), no `Option`, no closure, no nalgebra.
//!
//! It must return bit for bit what `pair_contact` returns (the test below compares them on
//! random and adversarial inputs). It differs in one way that cannot change a result: the
//! later-origin disk is also "advanced" by a zero interval (`p + v·0`) instead of being taken
//! as is, which turns the branch on `t_i ≥ t_j` (unpredictable, half the partners) into a
//! select. `p + v·0 = p` except that a −0 coordinate may become +0; a signed zero only reaches
//! `b = dx·v_x + dy·v_y`, and a pair with `b = ±0` is rejected either way (`!(b < 0)`), while
//! `dx²`, `dy²` and every later quantity ignore the sign.

use crate::math::image_shift;
use crate::math::Real;
use crate::model::state::Disk;

/// Invariants of one prediction (the same for every partner).
#[derive(Debug, Clone, Copy)]
pub(super) struct Lean {
    pub now: Real,
    pub sigma2: Real,
    pub w: Real,
    /// Height of a periodic-in-y box (unused without periodic y).
    pub h: Real,
    /// `0.5·w` and `0.5·h`, as `image_shift` computes them.
    pub hw: Real,
    pub hh: Real,
}

/// The padding partner: the gathered scans end an odd list with it (its index is the last of
/// `origin`, one past the disks), so every partner goes through the two-lane check and no
/// scan ends in a lone scalar one. It never collides, bit for bit: its NaN coordinates make
/// `b` NaN, and `!(b < 0)` rejects the pair; NaN also fails the `|e| > half` test, so the
/// shifted (periodic image) path is never taken for it. Its time, 0, is no later than any
/// disk's. (`gathered_scan_is_the_plain_scan` would catch a pad that ever won: its reference
/// scan has no pad.) Measured: +2.7% instructions (half a two-lane check against a scalar one
/// half the time), but 3.5% and 1.8% faster in interleaved runs at N = 4096 and 16384: the
/// odd last partner was a branch on a coin flip.
pub(super) const PAD: Disk = Disk {
    pos: crate::math::Vec2::new(Real::NAN, Real::NAN),
    vel: crate::math::Vec2::new(Real::NAN, Real::NAN),
    t: 0.0,
};

impl Lean {
    /// Contact time of `di` and `dj` (absolute, s), or +∞: `pair_contact(.., Nearest, ..)` with
    /// gravity 0 and `None` mapped to +∞. `PY`: the box is periodic in y.
    ///
    /// The hot path covers partners whose nearest image is the stored one (separation at
    /// `now` within half a box on each periodic axis: every pair except those straddling a
    /// periodic edge), where `pair_contact`'s shift is 0 and `r − 0 = r` exactly. The rest
    /// take [`Lean::contact_shifted`], out of line: its `round` is a libm call, which made the
    /// compiler spill the hot path's registers around it (~70 → ~45 instructions a pair).
    #[inline(always)]
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))] // the scan uses `sse` there
    pub fn contact<const PY: bool>(&self, di: &Disk, dj: &Disk) -> Real {
        let (ti, tj) = (di.t, dj.t);
        // `ti >= tj ? ti : tj` of `pair_contact`, written so it compiles to one `maxsd`
        // (equal for every non-NaN pair of times; local times are never NaN).
        let t0 = if tj > ti { tj } else { ti };
        let (dti, dtj) = (t0 - ti, t0 - tj);
        let vx = di.vel.x - dj.vel.x;
        let vy = di.vel.y - dj.vel.y;
        let rx = (di.pos.x + di.vel.x * dti) - (dj.pos.x + dj.vel.x * dtj);
        let ry = (di.pos.y + di.vel.y * dti) - (dj.pos.y + dj.vel.y * dtj);
        let s = self.now - t0;
        let ex = rx + vx * s;
        // `image_shift` is 0 exactly when neither `ex > half` nor `ex < −half`.
        let shifted_x = ex > self.hw || ex < -self.hw;
        let shifted_y = PY && {
            let ey = ry + vy * s;
            ey > self.hh || ey < -self.hh
        };
        if shifted_x || shifted_y {
            return self.contact_shifted::<PY>(t0, rx, ry, vx, vy);
        }
        self.solve(t0, rx, ry, vx, vy)
    }

    /// The end of `pair_contact`'s `solve` for the chosen image (dx, dy), without branches:
    /// whether a pair approaches (`b < 0`) and whether it meets (`disc ≥ 0`) are coin flips the
    /// branch predictor loses, while the square root and division of a rejected pair cost
    /// little next to a misprediction. The selects pick exactly what the branches picked
    /// (values computed for a rejected pair, NaN included, are discarded).
    #[inline(always)]
    fn solve(&self, t0: Real, dx: Real, dy: Real, vx: Real, vy: Real) -> Real {
        let b = dx * vx + dy * vy;
        let c0 = (dx * dx + dy * dy) - self.sigma2;
        let v2 = vx * vx + vy * vy;
        let disc = b * b - v2 * c0;
        let t = (t0 + c0 / (disc.sqrt() - b)).max(self.now);
        let overlapped = t0.max(self.now);
        let hit = if c0 <= 0.0 {
            overlapped
        } else if disc < 0.0 {
            Real::INFINITY
        } else {
            t
        };
        if b < 0.0 {
            hit
        } else {
            Real::INFINITY
        }
    }

    /// A pair straddling a periodic edge: `pair_contact`'s shifts, then `solve`.
    #[cold]
    #[inline(never)]
    pub(super) fn contact_shifted<const PY: bool>(
        &self,
        t0: Real,
        rx: Real,
        ry: Real,
        vx: Real,
        vy: Real,
    ) -> Real {
        let s = self.now - t0;
        let dx = rx - image_shift(rx + vx * s, self.w);
        let dy = if PY {
            ry - image_shift(ry + vy * s, self.h)
        } else {
            ry - 0.0
        };
        self.solve(t0, dx, dy, vx, vy)
    }
}

/// The scan of the hot loop: the earliest contact of disk `i` (`di`) with the members of
/// `cells` that beats `bt` (strictly; ties keep the first found, in cell order then slot
/// order), as `(time, partner)` (`u32::MAX` if none beats `bt`). Every pair is
/// [`Lean::contact`], computed with SSE2 on (x, y) lanes: each lane does the scalar code's
/// operations in the same order (IEEE per lane, no fused multiply–add), so every result is bit
/// for bit the scalar one (the test below compares them).
///
/// `members`, `counts`, `cap`: the cell store ([`super::cells::Cells::raw`]); every index in
/// `cells` is a valid cell and every member a valid index into `origin` (checked in debug
/// builds; the engine maintains both).
#[inline(always)]
pub(super) fn scan<const PY: bool>(
    k: &Lean,
    i: u32,
    di: &Disk,
    cells: &[u32],
    (members, counts, cap): (&[u32], &[u8], usize),
    origin: &[Disk],
    mut bt: Real,
) -> (Real, u32) {
    let mut bj = u32::MAX;
    #[cfg(target_arch = "x86_64")]
    let pre = sse::Pre::new::<PY>(k, di);
    for &c in cells {
        debug_assert!((c as usize) < counts.len());
        // SAFETY: `c` is a cell of the store (see above).
        let n = unsafe { *counts.get_unchecked(c as usize) } as usize;
        if n == 0 {
            continue;
        }
        debug_assert!(n <= cap && c as usize * cap + n <= members.len());
        let base = c as usize * cap;
        for s in 0..n {
            // SAFETY: `n ≤ cap` members are stored from `base`.
            let j = unsafe { *members.get_unchecked(base + s) };
            // Skipping self costs a compare; letting it through (it is rejected at b = 0)
            // costs half a pair check.
            if j == i {
                continue;
            }
            debug_assert!((j as usize) < origin.len());
            // SAFETY: members are disk indices.
            let dj = unsafe { origin.get_unchecked(j as usize) };
            #[cfg(target_arch = "x86_64")]
            let t = pre.contact::<PY>(k, dj);
            #[cfg(not(target_arch = "x86_64"))]
            let t = k.contact::<PY>(di, dj);
            if t < bt {
                bt = t;
                bj = j;
            }
        }
    }
    (bt, bj)
}

/// Cells a gathered scan takes at most (a full 3×3 block).
const GATHER_CELLS: usize = 9;

/// [`scan`] for a store of 4 slots a cell (every lean grid: its cells are under 1.2·d a side),
/// without a branch per cell or per member: the members of `cells` are first copied, in scan
/// order (cell order, then slot order), into one list (each cell's 4 slots are copied whole and
/// the list grows by the cell's count), then checked in one loop. Which cells are empty and
/// how many members each holds are coin flips a branch predictor loses (they were ~15
/// mispredictions a collision). `own`: the position in `cells` of disk `i`'s own cell and
/// `i`'s slot there; that cell's copy leaves `i` out (the later slots move down one, keeping
/// the order). `origin` ends with [`PAD`], which pads an odd list.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn scan_gathered<const PY: bool>(
    k: &Lean,
    i: u32,
    di: &Disk,
    cells: &[u32],
    own: Option<(usize, usize)>,
    (members, counts, cap): (&[u32], &[u8], usize),
    origin: &[Disk],
    bt: Real,
) -> (Real, u32) {
    debug_assert_eq!(cap, 4);
    assert!(cells.len() <= GATHER_CELLS);
    // Only `list[..len]` is ever read, and every entry below `len` has been written: no
    // initialisation (zeroing the 160 bytes cost 10 instructions a scan).
    let mut list = std::mem::MaybeUninit::<[u32; 4 * GATHER_CELLS + 4]>::uninit();
    let base = list.as_mut_ptr() as *mut u32;
    let mut len = 0usize;
    for (r, &c) in cells.iter().enumerate() {
        let c = c as usize;
        debug_assert!(c < counts.len() && 4 * c + 4 <= members.len());
        // SAFETY: `c` is a cell of the store; the store holds one extra (empty) cell, so the
        // 4 slots after any real cell are readable too; `len ≤ 4·r` leaves room for 4 + 4.
        unsafe {
            let from = members.as_ptr().add(4 * c);
            let to = base.add(len);
            std::ptr::copy_nonoverlapping(from, to, 4);
            let n = *counts.get_unchecked(c) as usize;
            match own {
                Some((at, s)) if at == r => {
                    // Drop `i` (slot `s`): slots s+1.. move down to s.. (one copy).
                    debug_assert!(s < n && *from.add(s) == i && 4 * c + 8 <= members.len());
                    std::ptr::copy_nonoverlapping(from.add(s + 1), to.add(s), 4);
                    len += n - 1;
                }
                _ => len += n,
            }
        }
    }
    // An odd list ends with the padding partner (always written, counted only if odd).
    // SAFETY: `len ≤ 4·9` and the list has room for 4·9 + 4.
    unsafe { *base.add(len) = (origin.len() - 1) as u32 };
    len += len & 1;
    // SAFETY: the first `len` entries were written above.
    let list = unsafe { std::slice::from_raw_parts(base as *const u32, len) };
    check_list::<PY>(k, i, di, list, origin, bt)
}

/// [`scan_gathered`] for a full 3×3 block away from every edge: three runs of three adjacent
/// cells, run `r` starting at cell `rows[r]`, disk `i` at slot `own_slot` of the centre cell.
/// The same list in the same order as `scan_gathered` over the nine cells (the test below
/// compares them), gathered with constant offsets from one pointer per run instead of nine
/// cell indices.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn scan_block<const PY: bool>(
    k: &Lean,
    i: u32,
    di: &Disk,
    rows: [u32; 3],
    own_slot: usize,
    (members, counts, cap): (&[u32], &[u8], usize),
    origin: &[Disk],
    bt: Real,
) -> (Real, u32) {
    debug_assert_eq!(cap, 4);
    let mut list = std::mem::MaybeUninit::<[u32; 4 * GATHER_CELLS + 4]>::uninit();
    let base = list.as_mut_ptr() as *mut u32;
    let mut len = 0usize;
    for (r, &row) in rows.iter().enumerate() {
        let row = row as usize;
        debug_assert!(row + 3 <= counts.len() && 4 * row + 12 <= members.len());
        // SAFETY: cells `row..row + 3` are cells of the store (the engine passes the runs of
        // an interior block), so the centre cell's next 4 slots are readable too; `len ≤
        // 4·(3r + q)` leaves room for 4 + 4 in the list.
        unsafe {
            let from = members.as_ptr().add(4 * row);
            let n = counts.as_ptr().add(row);
            for q in 0..3 {
                let to = base.add(len);
                let from = from.add(4 * q);
                std::ptr::copy_nonoverlapping(from, to, 4);
                let n = *n.add(q) as usize;
                if r == 1 && q == 1 {
                    // Drop `i`, as `scan_gathered` does.
                    let s = own_slot;
                    debug_assert!(s < n && *from.add(s) == i);
                    std::ptr::copy_nonoverlapping(from.add(s + 1), to.add(s), 4);
                    len += n - 1;
                } else {
                    len += n;
                }
            }
        }
    }
    // An odd list ends with the padding partner (always written, counted only if odd).
    // SAFETY: `len ≤ 4·9` and the list has room for 4·9 + 4.
    unsafe { *base.add(len) = (origin.len() - 1) as u32 };
    len += len & 1;
    // SAFETY: the first `len` entries were written above.
    let list = unsafe { std::slice::from_raw_parts(base as *const u32, len) };
    check_list::<PY>(k, i, di, list, origin, bt)
}

/// The pair loop of the gathered scans: the earliest contact of `di` with the disks of `list`
/// that beats `bt` (strictly; ties keep the first found).
#[inline(always)]
fn check_list<const PY: bool>(
    k: &Lean,
    i: u32,
    di: &Disk,
    list: &[u32],
    origin: &[Disk],
    mut bt: Real,
) -> (Real, u32) {
    let mut bj = u32::MAX;
    #[cfg(target_arch = "x86_64")]
    {
        // Partners two at a time, one per SSE2 lane (see `sse::Pair`), then an odd last one
        // alone.
        let pre = sse::Pre::new::<PY>(k, di);
        let pair = sse::Pair::new::<PY>(k, di);
        let mut js = list.chunks_exact(2);
        for two in &mut js {
            let (ja, jb) = (two[0], two[1]);
            debug_assert!((ja as usize) < origin.len() && (jb as usize) < origin.len());
            debug_assert!(ja != i && jb != i);
            // SAFETY: members are disk indices.
            let (da, db) = unsafe {
                (
                    origin.get_unchecked(ja as usize),
                    origin.get_unchecked(jb as usize),
                )
            };
            // Either pair straddling a periodic edge: both one by one (rare).
            let (ta, tb) = pair
                .contact2::<PY>(da, db)
                .unwrap_or_else(|| (pre.contact::<PY>(k, da), pre.contact::<PY>(k, db)));
            // In list order, strictly earlier: ties keep the first found.
            if ta < bt {
                bt = ta;
                bj = ja;
            }
            if tb < bt {
                bt = tb;
                bj = jb;
            }
        }
        if let &[j] = js.remainder() {
            debug_assert!((j as usize) < origin.len());
            // SAFETY: members are disk indices.
            let t = pre.contact::<PY>(k, unsafe { origin.get_unchecked(j as usize) });
            if t < bt {
                bt = t;
                bj = j;
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    for &j in list {
        debug_assert!((j as usize) < origin.len() && j != i);
        // SAFETY: members are disk indices.
        let dj = unsafe { origin.get_unchecked(j as usize) };
        let t = k.contact::<PY>(di, dj);
        if t < bt {
            bt = t;
            bj = j;
        }
    }
    (bt, bj)
}

#[cfg(target_arch = "x86_64")]
mod sse {
    //! [`Lean::contact`] on SSE2 (x86-64's baseline): lane 0 is x, lane 1 is y.
    use super::Lean;
    use crate::math::Real;
    use crate::model::state::Disk;
    use std::arch::x86_64::*;

    /// The scanning disk and the box, in registers.
    pub(super) struct Pre {
        pi: __m128d,
        vi: __m128d,
        ti: Real,
        /// Half box (x, y); +∞ in y without periodic y (never shifted there).
        half: __m128d,
    }

    #[inline(always)]
    fn load(v: &crate::math::Vec2) -> __m128d {
        // SAFETY: a Vec2 is two contiguous f64 (x, y); SSE2 is always there on x86-64.
        unsafe { _mm_loadu_pd(v.as_ptr()) }
    }

    #[inline(always)]
    fn lo(v: __m128d) -> Real {
        unsafe { _mm_cvtsd_f64(v) }
    }

    #[inline(always)]
    fn hi(v: __m128d) -> Real {
        unsafe { _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)) }
    }

    impl Pre {
        #[inline(always)]
        pub(super) fn new<const PY: bool>(k: &Lean, di: &Disk) -> Pre {
            let hh = if PY { k.hh } else { Real::INFINITY };
            Pre {
                pi: load(&di.pos),
                vi: load(&di.vel),
                ti: di.t,
                // SAFETY: SSE2.
                half: unsafe { _mm_set_pd(hh, k.hw) },
            }
        }

        /// `k.contact::<PY>(di, dj)`, bit for bit.
        #[inline(always)]
        pub(super) fn contact<const PY: bool>(&self, k: &Lean, dj: &Disk) -> Real {
            // SAFETY (all intrinsics): SSE2 is part of x86-64.
            unsafe {
                let (ti, tj) = (self.ti, dj.t);
                let t0 = if tj > ti { tj } else { ti };
                let (dti, dtj) = (t0 - ti, t0 - tj);
                let pj = load(&dj.pos);
                let vj = load(&dj.vel);
                // r = (p_i + v_i·dt_i) − (p_j + v_j·dt_j), v = v_i − v_j, lane by lane.
                let ai = _mm_add_pd(self.pi, _mm_mul_pd(self.vi, _mm_set1_pd(dti)));
                let aj = _mm_add_pd(pj, _mm_mul_pd(vj, _mm_set1_pd(dtj)));
                let r = _mm_sub_pd(ai, aj);
                let v = _mm_sub_pd(self.vi, vj);
                let e = _mm_add_pd(r, _mm_mul_pd(v, _mm_set1_pd(k.now - t0)));
                // |e| > half on either axis ⇔ `e > half || e < −half` (false for NaN alike).
                let abs = _mm_and_pd(e, _mm_castsi128_pd(_mm_set1_epi64x(i64::MAX)));
                if _mm_movemask_pd(_mm_cmpgt_pd(abs, self.half)) != 0 {
                    return k.contact_shifted::<PY>(t0, lo(r), hi(r), lo(v), hi(v));
                }
                // b = rx·vx + ry·vy; (rx² + ry²) − σ²; vx² + vy²: the scalar sums, in order.
                let m = _mm_mul_pd(r, v);
                let b = lo(_mm_add_sd(m, _mm_unpackhi_pd(m, m)));
                let q = _mm_mul_pd(r, r);
                let w = _mm_mul_pd(v, v);
                let sums = _mm_add_pd(_mm_unpacklo_pd(q, w), _mm_unpackhi_pd(q, w));
                let c0 = lo(sums) - k.sigma2;
                let v2 = hi(sums);
                let disc = b * b - v2 * c0;
                let t = t0 + c0 / (disc.sqrt() - b);
                // `max(now)`: a chosen `t` is never NaN (b < 0, c0 > 0, disc ≥ 0 make the
                // denominator positive), and for non-NaN values this is `f64::max`.
                let now = _mm_set_sd(k.now);
                let t = _mm_max_sd(_mm_set_sd(t), now);
                let overlapped = _mm_max_sd(_mm_set_sd(t0), now);
                // The selects of the scalar code, as bit masks: whether a pair approaches and
                // whether it meets are coin flips a branch predictor loses.
                let (b, c0, disc) = (_mm_set_sd(b), _mm_set_sd(c0), _mm_set_sd(disc));
                let zero = _mm_setzero_pd();
                let inf = _mm_set_sd(Real::INFINITY);
                let select = |m: __m128d, a: __m128d, b: __m128d| {
                    _mm_or_pd(_mm_and_pd(m, a), _mm_andnot_pd(m, b))
                };
                let meets = select(_mm_cmplt_sd(disc, zero), inf, t);
                let hit = select(_mm_cmple_sd(c0, zero), overlapped, meets);
                lo(select(_mm_cmplt_sd(b, zero), hit, inf))
            }
        }
    }

    /// The scanning disk and the box for two partners at once: every quantity splatted over
    /// both lanes, lane k computing the pair with partner k. Each lane does
    /// [`Lean::contact`]'s operations in the same order (IEEE per lane, no fused
    /// multiply–add), so each lane is bit for bit the scalar result; partners side by side
    /// instead of x and y side by side needs no horizontal sums and halves the instructions
    /// per pair.
    pub(super) struct Pair {
        pix: __m128d,
        piy: __m128d,
        vix: __m128d,
        viy: __m128d,
        ti: __m128d,
        now: __m128d,
        sigma2: __m128d,
        hw: __m128d,
        hh: __m128d,
    }

    impl Pair {
        #[inline(always)]
        pub(super) fn new<const PY: bool>(k: &Lean, di: &Disk) -> Pair {
            // SAFETY: SSE2.
            unsafe {
                Pair {
                    pix: _mm_set1_pd(di.pos.x),
                    piy: _mm_set1_pd(di.pos.y),
                    vix: _mm_set1_pd(di.vel.x),
                    viy: _mm_set1_pd(di.vel.y),
                    ti: _mm_set1_pd(di.t),
                    now: _mm_set1_pd(k.now),
                    sigma2: _mm_set1_pd(k.sigma2),
                    hw: _mm_set1_pd(k.hw),
                    hh: _mm_set1_pd(if PY { k.hh } else { Real::INFINITY }),
                }
            }
        }

        /// `(k.contact::<PY>(di, a), k.contact::<PY>(di, b))` bit for bit, or `None` when
        /// either pair straddles a periodic edge (its nearest image is not the stored one;
        /// then [`Pre::contact`] takes both).
        #[inline(always)]
        pub(super) fn contact2<const PY: bool>(&self, a: &Disk, b: &Disk) -> Option<(Real, Real)> {
            // SAFETY (all intrinsics): SSE2 is part of x86-64.
            unsafe {
                let (pa, pb) = (load(&a.pos), load(&b.pos));
                let (va, vb) = (load(&a.vel), load(&b.vel));
                let (pjx, pjy) = (_mm_unpacklo_pd(pa, pb), _mm_unpackhi_pd(pa, pb));
                let (vjx, vjy) = (_mm_unpacklo_pd(va, vb), _mm_unpackhi_pd(va, vb));
                let tj = _mm_loadh_pd(_mm_load_sd(&a.t), &b.t);
                // `if tj > ti { tj } else { ti }` per lane (one `maxpd`).
                let t0 = _mm_max_pd(tj, self.ti);
                let dti = _mm_sub_pd(t0, self.ti);
                let dtj = _mm_sub_pd(t0, tj);
                // r = (p_i + v_i·dt_i) − (p_j + v_j·dt_j), v = v_i − v_j, per axis.
                let rx = _mm_sub_pd(
                    _mm_add_pd(self.pix, _mm_mul_pd(self.vix, dti)),
                    _mm_add_pd(pjx, _mm_mul_pd(vjx, dtj)),
                );
                let ry = _mm_sub_pd(
                    _mm_add_pd(self.piy, _mm_mul_pd(self.viy, dti)),
                    _mm_add_pd(pjy, _mm_mul_pd(vjy, dtj)),
                );
                let vx = _mm_sub_pd(self.vix, vjx);
                let vy = _mm_sub_pd(self.viy, vjy);
                let s = _mm_sub_pd(self.now, t0);
                let abs = _mm_castsi128_pd(_mm_set1_epi64x(i64::MAX));
                let ex = _mm_and_pd(_mm_add_pd(rx, _mm_mul_pd(vx, s)), abs);
                let mut out = _mm_cmpgt_pd(ex, self.hw);
                if PY {
                    let ey = _mm_and_pd(_mm_add_pd(ry, _mm_mul_pd(vy, s)), abs);
                    out = _mm_or_pd(out, _mm_cmpgt_pd(ey, self.hh));
                }
                if _mm_movemask_pd(out) != 0 {
                    return None;
                }
                let b = _mm_add_pd(_mm_mul_pd(rx, vx), _mm_mul_pd(ry, vy));
                let c0 = _mm_sub_pd(
                    _mm_add_pd(_mm_mul_pd(rx, rx), _mm_mul_pd(ry, ry)),
                    self.sigma2,
                );
                let v2 = _mm_add_pd(_mm_mul_pd(vx, vx), _mm_mul_pd(vy, vy));
                let disc = _mm_sub_pd(_mm_mul_pd(b, b), _mm_mul_pd(v2, c0));
                let t = _mm_add_pd(t0, _mm_div_pd(c0, _mm_sub_pd(_mm_sqrt_pd(disc), b)));
                // `max(now)` as `Pre::contact` does it (`maxsd` semantics per lane).
                let t = _mm_max_pd(t, self.now);
                let overlapped = _mm_max_pd(t0, self.now);
                // b < 0 ? (c0 ≤ 0 ? overlapped : (disc < 0 ? ∞ : t)) : ∞, as bit masks:
                // approaching and overlapped → overlapped; else approaching and meeting → t;
                // else ∞.
                let zero = _mm_setzero_pd();
                let inf = _mm_set1_pd(Real::INFINITY);
                let approach = _mm_cmplt_pd(b, zero);
                let over = _mm_and_pd(approach, _mm_cmple_pd(c0, zero));
                let meets = _mm_and_pd(approach, _mm_cmpnlt_pd(disc, zero));
                let chosen = _mm_or_pd(_mm_and_pd(meets, t), _mm_andnot_pd(meets, inf));
                let r = _mm_or_pd(_mm_and_pd(over, overlapped), _mm_andnot_pd(over, chosen));
                Some((lo(r), hi(r)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{pair_contact, Images};
    use crate::math::Vec2;
    use crate::model::state::Geometry;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn geometry(periodic_y: bool) -> Geometry {
        Geometry {
            width: 0.2,
            periodic_height: periodic_y.then_some(0.15),
            diameter: 0.002,
            mass: 3e-5,
            gravity: 0.0,
        }
    }

    /// A coordinate: mostly uniform, sometimes on special values (0, −0, near the box edge,
    /// one image away, a diameter away).
    fn coord(rng: &mut ChaCha8Rng, l: Real) -> Real {
        match rng.random_range(0..10) {
            0 => 0.0,
            1 => -0.0,
            2 => l - 1e-12,
            3 => l * rng.random::<Real>() - l, // one image below
            4 => l + l * rng.random::<Real>(), // one image above
            _ => l * rng.random::<Real>(),
        }
    }

    fn speed(rng: &mut ChaCha8Rng) -> Real {
        match rng.random_range(0..8) {
            0 => 0.0,
            1 => -0.0,
            _ => rng.random::<Real>() * 4.0 - 2.0,
        }
    }

    /// The invariants of a prediction at `now` in box `g` (height `h` if periodic in y).
    fn lean_at(g: &Geometry, h: Real, now: Real) -> Lean {
        let sigma = g.diameter;
        Lean {
            now,
            sigma2: sigma * sigma,
            w: g.width,
            h,
            hw: 0.5 * g.width,
            hh: 0.5 * h,
        }
    }

    /// The lean check returns exactly what `pair_contact` returns, bit for bit.
    #[test]
    fn lean_contact_is_pair_contact_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let mut hits = 0u64;
        for case in 0..2_000_000u64 {
            let py = case % 2 == 0;
            let g = geometry(py);
            let h = g.periodic_height.unwrap_or(0.12);
            let sigma = g.diameter;
            let di = Disk {
                pos: Vec2::new(coord(&mut rng, g.width), coord(&mut rng, h)),
                vel: Vec2::new(speed(&mut rng), speed(&mut rng)),
                t: rng.random::<Real>() * 0.01,
            };
            // Partners mostly near di (so contacts happen), sometimes anywhere, sometimes
            // equal times, sometimes the same disk, sometimes touching.
            let near = rng.random_range(0..4) != 0;
            let mut pos = if near {
                di.pos
                    + Vec2::new(
                        (rng.random::<Real>() * 2.0 - 1.0) * 3.0 * sigma,
                        (rng.random::<Real>() * 2.0 - 1.0) * 3.0 * sigma,
                    )
            } else {
                Vec2::new(coord(&mut rng, g.width), coord(&mut rng, h))
            };
            let mut t = match rng.random_range(0..4) {
                0 => di.t,
                _ => rng.random::<Real>() * 0.01,
            };
            let mut vel = Vec2::new(speed(&mut rng), speed(&mut rng));
            match rng.random_range(0..20) {
                0 => {
                    pos = di.pos;
                    vel = di.vel;
                    t = di.t;
                }
                1 => {
                    let a = rng.random::<Real>() * std::f64::consts::TAU;
                    pos = di.pos + Vec2::new(a.cos(), a.sin()) * sigma;
                    t = di.t;
                }
                _ => {}
            }
            let dj = Disk { pos, vel, t };
            let now =
                di.t.max(dj.t) + rng.random::<Real>() * 0.001 * rng.random_range(0..2) as Real;
            let lean = lean_at(&g, h, now);
            let want = pair_contact(&g, Images::Nearest, &di, &dj, sigma * sigma, now)
                .unwrap_or(Real::INFINITY);
            let got = if py {
                lean.contact::<true>(&di, &dj)
            } else {
                lean.contact::<false>(&di, &dj)
            };
            // The scan's pair check (SSE2 on x86-64) agrees too, and keeps the earliest.
            let origin = [dj, di];
            let members = [0u32, 1, u32::MAX, u32::MAX];
            let counts = [2u8];
            let store = (&members[..], &counts[..], 4);
            let (st, sj) = if py {
                scan::<true>(&lean, 1, &di, &[0], store, &origin, Real::INFINITY)
            } else {
                scan::<false>(&lean, 1, &di, &[0], store, &origin, Real::INFINITY)
            };
            if want.is_finite() {
                assert_eq!((st.to_bits(), sj), (want.to_bits(), 0), "scan, case {case}");
            } else {
                assert_eq!(sj, u32::MAX, "scan, case {case}");
            }
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "case {case}: di {di:?} dj {dj:?} now {now} py {py}"
            );
            hits += want.is_finite() as u64;
        }
        assert!(hits > 100_000, "only {hits} contacts");
    }

    /// The gathered scan (partners two by two, an odd last one alone, `i` dropped from its
    /// own cell by slot) finds exactly what a plain loop of `pair_contact` over the same
    /// members in the same order finds: the same time bits and the same (first found) partner.
    #[test]
    fn gathered_scan_is_the_plain_scan() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (mut found, mut blocks) = (0u64, 0u64);
        for case in 0..100_000u64 {
            let py = case % 2 == 0;
            let g = geometry(py);
            let h = g.periodic_height.unwrap_or(0.12);
            let sigma = g.diameter;
            let now = rng.random::<Real>() * 0.01;
            let disk = |rng: &mut ChaCha8Rng, near: Option<Vec2>| {
                let pos = match near {
                    Some(p) if rng.random_range(0..4) != 0 => {
                        p + Vec2::new(
                            (rng.random::<Real>() * 2.0 - 1.0) * 3.0 * sigma,
                            (rng.random::<Real>() * 2.0 - 1.0) * 3.0 * sigma,
                        )
                    }
                    _ => Vec2::new(coord(rng, g.width), coord(rng, h)),
                };
                Disk {
                    pos,
                    vel: Vec2::new(speed(rng), speed(rng)),
                    t: now * rng.random::<Real>() * rng.random_range(0..2) as Real,
                }
            };
            let di = disk(&mut rng, None);
            // Up to 9 cells of up to 4 members each, then one empty cell; disk 0 is `i`.
            let ncells = rng.random_range(1..=9);
            let mut origin = vec![di];
            let mut members = vec![u32::MAX; 4 * (ncells + 1)];
            let mut counts = vec![0u8; ncells + 1];
            // Nine cells: the centre one is `i`'s, so `scan_block` can take them too.
            let own_at = if ncells == 9 {
                4
            } else {
                rng.random_range(0..ncells)
            };
            let mut own_slot = 0;
            for c in 0..ncells {
                let n = rng.random_range((c == own_at) as usize..=4);
                let slot_i = rng.random_range(0..n.max(1));
                for s in 0..n {
                    members[4 * c + s] = if c == own_at && s == slot_i {
                        own_slot = s;
                        0
                    } else {
                        // Sometimes a tie: a copy of an earlier partner.
                        let d = if origin.len() > 1 && rng.random_range(0..10) == 0 {
                            origin[rng.random_range(1..origin.len())]
                        } else {
                            disk(&mut rng, Some(di.pos))
                        };
                        origin.push(d);
                        (origin.len() - 1) as u32
                    };
                }
                counts[c] = n as u8;
            }
            origin.push(PAD);
            let lean = lean_at(&g, h, now);
            let cells: Vec<u32> = (0..ncells as u32).collect();
            let bt0 = if rng.random_range(0..4) == 0 {
                now + rng.random::<Real>() * 0.001
            } else {
                Real::INFINITY
            };
            let (mut want_t, mut want_j) = (bt0, u32::MAX);
            for c in 0..ncells {
                for &j in &members[4 * c..4 * c + counts[c] as usize] {
                    if j == 0 {
                        continue;
                    }
                    let t = pair_contact(
                        &g,
                        Images::Nearest,
                        &di,
                        &origin[j as usize],
                        sigma * sigma,
                        now,
                    )
                    .unwrap_or(Real::INFINITY);
                    if t < want_t {
                        (want_t, want_j) = (t, j);
                    }
                }
            }
            let store = (&members[..], &counts[..], 4);
            let own = Some((own_at, own_slot));
            let got = if py {
                scan_gathered::<true>(&lean, 0, &di, &cells, own, store, &origin, bt0)
            } else {
                scan_gathered::<false>(&lean, 0, &di, &cells, own, store, &origin, bt0)
            };
            assert_eq!(
                (got.0.to_bits(), got.1),
                (want_t.to_bits(), want_j),
                "case {case}"
            );
            if ncells == 9 {
                let rows = [0, 3, 6];
                let block = if py {
                    scan_block::<true>(&lean, 0, &di, rows, own_slot, store, &origin, bt0)
                } else {
                    scan_block::<false>(&lean, 0, &di, rows, own_slot, store, &origin, bt0)
                };
                assert_eq!((block.0.to_bits(), block.1), (got.0.to_bits(), got.1));
                blocks += 1;
            }
            found += (want_j != u32::MAX) as u64;
        }
        assert!(found > 10_000, "only {found} partners found");
        assert!(blocks > 5_000, "only {blocks} full blocks");
    }
}
