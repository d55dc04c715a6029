//! Payload layouts of the binary channels, in bincode's legacy wire format (fixed-width
//! little-endian; `Vec<T>` = u64 count + elements), encoded with `wincode`. The layouts are
//! specified in `schemas/*.md`, whose text each channel's MCAP schema record carries; the
//! golden-bytes tests below pin them so an encoder upgrade can never change a byte.

use wincode::{SchemaRead, SchemaWrite};

/// Layout version of the `/collisions` messages the writer emits (see [`encode_collisions`]).
pub const COLLISIONS_VERSION: u16 = 2;
/// The first layout, which stored the impact speed and the restitution of every collision.
/// Still read; no longer written.
pub const COLLISIONS_V1: u16 = 1;
/// Layout version of [`Snapshot`].
pub const SNAPSHOT_VERSION: u16 = 1;

/// Kind byte: low 7 bits the kind, bit 7 the collapse-guard flag.
pub const KIND_GUARDED: u8 = 0x80;

/// A batch of consecutive collisions, as columns: the in-memory form of both layouts. Version 1
/// wrote this struct as it is; version 2 ([`CollisionBatchV2`]) stores only what the reader
/// cannot recompute bit for bit, and decodes to this struct with `impact_speed` and
/// `restitution` empty (the rebuild recomputes them).
#[derive(Debug, Clone, Default, PartialEq, SchemaWrite, SchemaRead)]
pub struct CollisionBatch {
    pub version: u16,
    pub first_index: u64,
    pub time: Vec<f64>,
    pub kind: Vec<u8>,
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub impact_speed: Vec<f64>,
    pub restitution: Vec<f64>,
}

impl CollisionBatch {
    pub fn len(&self) -> usize {
        self.time.len()
    }
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
    pub fn clear(&mut self) {
        self.time.clear();
        self.kind.clear();
        self.i.clear();
        self.j.clear();
        self.impact_speed.clear();
        self.restitution.clear();
    }
    /// True when every column has the same length (version 2: the two recomputed columns
    /// empty).
    pub fn is_consistent(&self) -> bool {
        let n = self.time.len();
        let stored = if self.version == COLLISIONS_V1 { n } else { 0 };
        self.kind.len() == n
            && self.i.len() == n
            && self.j.len() == n
            && self.impact_speed.len() == stored
            && self.restitution.len() == stored
    }
}

/// The wire layout of `/collisions` version 2 (`schemas/collisions.md`): the times as
/// differences of their IEEE-754 bit patterns, and the disk ids, each column split into byte
/// planes (byte 0 of every value, then byte 1, ...), so that the chunk's zstd sees the
/// constant high bytes as long runs; the partner id only for disk–disk collisions.
#[derive(Debug, Clone, Default, PartialEq, SchemaWrite, SchemaRead)]
pub struct CollisionBatchV2 {
    pub version: u16,
    pub first_index: u64,
    pub count: u32,
    /// Bit pattern of the first collision's time.
    pub first_time: u64,
    /// Bytes per time difference (1–8) and per disk id (1–4).
    pub time_width: u8,
    pub id_width: u8,
    /// `count × time_width` bytes: plane b holds byte b of each difference
    /// `bits(t_k) − bits(t_{k−1})` (wrapping, little-endian bytes; 0 for k = 0).
    pub time: Vec<u8>,
    pub kind: Vec<u8>,
    /// `count × id_width` bytes, planes as for `time`.
    pub i: Vec<u8>,
    /// `disk–disk count × id_width` bytes: the partners of the disk–disk collisions, in order.
    pub j: Vec<u8>,
}

/// Bytes needed for every value up to `max` (at least 1).
fn width_of(max: u64) -> u8 {
    (((64 - max.leading_zeros()) as u8).div_ceil(8)).max(1)
}

/// The id width of a recording of `count` disks.
pub fn id_width(count: usize) -> u8 {
    width_of(count.saturating_sub(1) as u64).min(4)
}

/// Append the byte planes of `values` (`width` bytes each) to `out`.
fn put_planes(values: &[u64], width: u8, out: &mut Vec<u8>) {
    let n = values.len();
    let at = out.len();
    out.resize(at + n * width as usize, 0);
    for b in 0..width as usize {
        let plane = &mut out[at + b * n..at + (b + 1) * n];
        for (o, v) in plane.iter_mut().zip(values) {
            *o = (v >> (8 * b)) as u8;
        }
    }
}

/// Value `k` of `n` in byte planes of `width` bytes.
#[inline]
fn plane_value(planes: &[u8], n: usize, width: usize, k: usize) -> u64 {
    let mut v = 0u64;
    for b in 0..width {
        v |= (planes[b * n + k] as u64) << (8 * b);
    }
    v
}

/// Encode a batch in layout version 2, for a recording whose disk ids need `id_width` bytes.
/// The impact speeds and restitutions are not written: they are recomputed on reading.
pub fn encode_collisions(b: &CollisionBatch, id_width: u8) -> Result<Vec<u8>, CodecError> {
    let n = b.time.len();
    if b.kind.len() != n || b.i.len() != n || b.j.len() != n {
        return Err(CodecError::Encode("columns of different lengths".into()));
    }
    let count = u32::try_from(n).map_err(|_| CodecError::Encode("batch too long".into()))?;
    let bits: Vec<u64> = b.time.iter().map(|t| t.to_bits()).collect();
    let mut deltas = Vec::with_capacity(n);
    let mut last = bits.first().copied().unwrap_or(0);
    for &x in &bits {
        deltas.push(x.wrapping_sub(last));
        last = x;
    }
    let time_width = width_of(deltas.iter().copied().max().unwrap_or(0));
    let mut time = Vec::with_capacity(n * time_width as usize);
    put_planes(&deltas, time_width, &mut time);
    let ids: Vec<u64> = b.i.iter().map(|&i| i as u64).collect();
    let partners: Vec<u64> = b
        .kind
        .iter()
        .zip(&b.j)
        .filter(|(k, _)| *k & !KIND_GUARDED == 0)
        .map(|(_, &j)| j as u64)
        .collect();
    let limit = 1u64 << (8 * id_width as u32);
    if ids.iter().chain(&partners).any(|&v| v >= limit) {
        return Err(CodecError::Encode(format!(
            "a disk id does not fit in {id_width} bytes"
        )));
    }
    let mut i = Vec::with_capacity(n * id_width as usize);
    put_planes(&ids, id_width, &mut i);
    let mut j = Vec::with_capacity(partners.len() * id_width as usize);
    put_planes(&partners, id_width, &mut j);
    encode(&CollisionBatchV2 {
        version: COLLISIONS_VERSION,
        first_index: b.first_index,
        count,
        first_time: bits.first().copied().unwrap_or(0),
        time_width,
        id_width,
        time,
        kind: b.kind.clone(),
        i,
        j,
    })
}

/// Every disk at one instant.
#[derive(Debug, Clone, Default, PartialEq, SchemaWrite, SchemaRead)]
pub struct Snapshot {
    pub version: u16,
    pub sample: u64,
    pub is_final: u8,
    pub time: f64,
    pub collisions_before: u64,
    pub piston_y: f64,
    pub piston_v: f64,
    pub phase: f64,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
}

/// Layout version of [`CheckpointRecord`].
pub const CHECKPOINT_VERSION: u16 = 1;

/// `role` of a [`CheckpointRecord`]: the state at this file's end (written before the final
/// snapshot), or the state this file's run started from (a continuation's first message).
pub const CHECKPOINT_END: u8 = 0;
pub const CHECKPOINT_START: u8 = 1;

/// The `/checkpoint` message (`schemas/checkpoint.md`): the engine's [`Checkpoint`], every
/// per-disk vector by disk id, as columns.
///
/// [`Checkpoint`]: crate::model::state::Checkpoint
#[derive(Debug, Clone, Default, PartialEq, SchemaWrite, SchemaRead)]
pub struct CheckpointRecord {
    pub version: u16,
    pub role: u8,
    pub time: f64,
    pub next_sample: u64,
    pub next_index: u64,
    pub stall_anchor: f64,
    pub stall_events: u64,
    /// The public state: position, velocity and local time.
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub t: Vec<f64>,
    /// The flight origins.
    pub ox: Vec<f64>,
    pub oy: Vec<f64>,
    pub ovx: Vec<f64>,
    pub ovy: Vec<f64>,
    pub ot: Vec<f64>,
    /// 1 where a sample advanced the public state since the origin, else 0.
    pub synced: Vec<u8>,
    /// The TC collapse guard's last-collision times (empty under the other guards).
    pub last_collision: Vec<f64>,
    /// The recorder's open `/stats` block (the cycle the run ended in, not yet written): its
    /// number and sums, so that a continuation's first `/stats` record is the one run's
    /// (the fields of [`super::cycle::CycleStats`]).
    pub open_cycle: u64,
    pub open_lid_momentum: f64,
    pub open_piston_momentum: f64,
    pub open_lid_hits: u64,
    pub open_piston_hits: u64,
    pub open_disk_collisions: u64,
    pub open_virial: f64,
    pub open_energy_injected: f64,
    pub open_energy_dissipated: f64,
    pub open_kinetic_energy_sum: f64,
    pub open_samples: u64,
}

impl CheckpointRecord {
    /// The record of checkpoint `c` in role `role`.
    pub fn new(c: &crate::model::state::Checkpoint, role: u8) -> CheckpointRecord {
        let col = |d: &[crate::model::state::Disk], f: fn(&crate::model::state::Disk) -> f64| {
            d.iter().map(f).collect::<Vec<f64>>()
        };
        CheckpointRecord {
            version: CHECKPOINT_VERSION,
            role,
            time: c.time,
            next_sample: c.next_sample,
            next_index: c.next_index,
            stall_anchor: c.stall_anchor,
            stall_events: c.stall_events,
            x: col(&c.public, |d| d.pos.x),
            y: col(&c.public, |d| d.pos.y),
            vx: col(&c.public, |d| d.vel.x),
            vy: col(&c.public, |d| d.vel.y),
            t: col(&c.public, |d| d.t),
            ox: col(&c.origin, |d| d.pos.x),
            oy: col(&c.origin, |d| d.pos.y),
            ovx: col(&c.origin, |d| d.vel.x),
            ovy: col(&c.origin, |d| d.vel.y),
            ot: col(&c.origin, |d| d.t),
            synced: c.synced.iter().map(|&s| s as u8).collect(),
            last_collision: c.last_collision.clone(),
            ..Default::default()
        }
    }

    /// The engine's checkpoint this record holds.
    pub fn checkpoint(&self) -> crate::model::state::Checkpoint {
        use crate::math::Vec2;
        use crate::model::state::Disk;
        let disks = |x: &[f64], y: &[f64], vx: &[f64], vy: &[f64], t: &[f64]| -> Vec<Disk> {
            (0..x.len())
                .map(|k| Disk {
                    pos: Vec2::new(x[k], y[k]),
                    vel: Vec2::new(vx[k], vy[k]),
                    t: t[k],
                })
                .collect()
        };
        crate::model::state::Checkpoint {
            time: self.time,
            next_sample: self.next_sample,
            next_index: self.next_index,
            stall_anchor: self.stall_anchor,
            stall_events: self.stall_events,
            public: disks(&self.x, &self.y, &self.vx, &self.vy, &self.t),
            origin: disks(&self.ox, &self.oy, &self.ovx, &self.ovy, &self.ot),
            synced: self.synced.iter().map(|&s| s == 1).collect(),
            last_collision: self.last_collision.clone(),
        }
    }

    /// Number of disks.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True for a record of no disks.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// Decode a `/checkpoint` message, checking its version, role, flags and column lengths.
pub fn decode_checkpoint(bytes: &[u8]) -> Result<CheckpointRecord, CodecError> {
    let bad = |why: String| CodecError::Decode {
        what: "checkpoint",
        why,
    };
    check_trailer(bytes, 11 * 8)?;
    let c: CheckpointRecord =
        wincode::config::deserialize(bytes, config()).map_err(|e| bad(e.to_string()))?;
    if c.version != CHECKPOINT_VERSION || c.role > CHECKPOINT_START {
        return Err(bad(format!(
            "version {} (this build reads {CHECKPOINT_VERSION}), role {} (0 or 1)",
            c.version, c.role
        )));
    }
    let n = c.x.len();
    let columns = [
        c.y.len(),
        c.vx.len(),
        c.vy.len(),
        c.t.len(),
        c.ox.len(),
        c.oy.len(),
        c.ovx.len(),
        c.ovy.len(),
        c.ot.len(),
        c.synced.len(),
    ];
    if columns.iter().any(|&l| l != n)
        || !(c.last_collision.is_empty() || c.last_collision.len() == n)
    {
        return Err(bad("columns of different lengths".into()));
    }
    if c.synced.iter().any(|&s| s > 1) {
        return Err(bad("a synced flag that is not 0 or 1".into()));
    }
    Ok(c)
}

/// Largest sequence the decoder preallocates for (bytes). A corrupted length prefix can never
/// make the reader allocate more than this before the decode fails at the end of the message.
pub const PREALLOCATION_LIMIT: usize = 1 << 30;

fn config() -> impl wincode::config::Config {
    wincode::config::Configuration::default().with_preallocation_size_limit::<PREALLOCATION_LIMIT>()
}

/// Encoding or decoding failed.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    #[error("cannot encode payload: {0}")]
    Encode(String),
    #[error("cannot decode {what}: {why}")]
    Decode { what: &'static str, why: String },
}

/// Encode a payload.
pub fn encode<T: SchemaWrite<wincode::config::DefaultConfig, Src = T>>(
    value: &T,
) -> Result<Vec<u8>, CodecError> {
    wincode::serialize(value).map_err(|e| CodecError::Encode(e.to_string()))
}

/// Decode a collision batch of either layout (by its leading version), checking its columns
/// and that the message is used exactly.
pub fn decode_collisions(bytes: &[u8]) -> Result<CollisionBatch, CodecError> {
    let bad = |why: String| CodecError::Decode {
        what: "collision batch",
        why,
    };
    match bytes.get(..2).map(|v| u16::from_le_bytes([v[0], v[1]])) {
        Some(COLLISIONS_V1) => decode_collisions_v1(bytes),
        Some(COLLISIONS_VERSION) => decode_collisions_v2(bytes),
        Some(v) => Err(bad(format!("unknown layout version {v}"))),
        None => Err(bad("message shorter than its version".into())),
    }
}

fn decode_collisions_v2(bytes: &[u8]) -> Result<CollisionBatch, CodecError> {
    let bad = |why: String| CodecError::Decode {
        what: "collision batch",
        why,
    };
    check_lengths(bytes, &[2, 8, 4, 8, 1, 1], &[1, 1, 1, 1], "collision batch")?;
    let w: CollisionBatchV2 =
        wincode::config::deserialize(bytes, config()).map_err(|e| bad(e.to_string()))?;
    let n = w.count as usize;
    let (tw, iw) = (w.time_width as usize, w.id_width as usize);
    if !(1..=8).contains(&tw) || !(1..=4).contains(&iw) {
        return Err(bad(format!("widths {tw} and {iw} out of range")));
    }
    if w.time.len() != n * tw || w.kind.len() != n || w.i.len() != n * iw {
        return Err(bad("columns of different lengths".into()));
    }
    let pairs = w.kind.iter().filter(|&&k| k & !KIND_GUARDED == 0).count();
    if w.j.len() != pairs * iw {
        return Err(bad(format!(
            "{} partner bytes for {pairs} disk–disk collisions",
            w.j.len()
        )));
    }
    if let Some(k) = w.kind.iter().find(|&&k| k & !KIND_GUARDED > 2) {
        return Err(bad(format!("unknown collision kind {k}")));
    }
    let mut time = Vec::with_capacity(n);
    let mut bits = w.first_time;
    for k in 0..n {
        bits = bits.wrapping_add(plane_value(&w.time, n, tw, k));
        time.push(f64::from_bits(bits));
    }
    let i = (0..n).map(|k| plane_value(&w.i, n, iw, k) as u32).collect();
    let mut p = 0usize;
    let j = w
        .kind
        .iter()
        .map(|&k| {
            if k & !KIND_GUARDED == 0 {
                p += 1;
                plane_value(&w.j, pairs, iw, p - 1) as u32
            } else {
                crate::model::event::WALL
            }
        })
        .collect();
    Ok(CollisionBatch {
        version: w.version,
        first_index: w.first_index,
        time,
        kind: w.kind,
        i,
        j,
        impact_speed: Vec::new(),
        restitution: Vec::new(),
    })
}

fn decode_collisions_v1(bytes: &[u8]) -> Result<CollisionBatch, CodecError> {
    // A length prefix larger than the message is corruption: refuse before allocating.
    check_lengths(bytes, &[2, 8], &[8, 1, 4, 4, 8, 8], "collision batch")?;
    let b: CollisionBatch =
        wincode::config::deserialize(bytes, config()).map_err(|e| CodecError::Decode {
            what: "collision batch",
            why: e.to_string(),
        })?;
    if !b.is_consistent() {
        return Err(CodecError::Decode {
            what: "collision batch",
            why: "columns of different lengths".into(),
        });
    }
    Ok(b)
}

/// Decode a snapshot.
pub fn decode_snapshot(bytes: &[u8]) -> Result<Snapshot, CodecError> {
    check_lengths(bytes, &[2, 8, 1, 8, 8, 8, 8, 8], &[8, 8, 8, 8], "snapshot")?;
    let s: Snapshot =
        wincode::config::deserialize(bytes, config()).map_err(|e| CodecError::Decode {
            what: "snapshot",
            why: e.to_string(),
        })?;
    let n = s.x.len();
    if s.y.len() != n || s.vx.len() != n || s.vy.len() != n {
        return Err(CodecError::Decode {
            what: "snapshot",
            why: "columns of different lengths".into(),
        });
    }
    // Every field is read as the schema states it, the two flags included (a foreign file
    // with `final = 255` is not a snapshot of this layout).
    if s.version != SNAPSHOT_VERSION || s.is_final > 1 {
        return Err(CodecError::Decode {
            what: "snapshot",
            why: format!(
                "version {} (this build reads {SNAPSHOT_VERSION}), final {} (0 or 1)",
                s.version, s.is_final
            ),
        });
    }
    Ok(s)
}

/// [`check_lengths`] of a checkpoint followed by a fixed trailer of `trailer` bytes (the open
/// `/stats` block): the same walk on the message without its trailer.
fn check_trailer(bytes: &[u8], trailer: usize) -> Result<(), CodecError> {
    let Some(head) = bytes.len().checked_sub(trailer).map(|n| &bytes[..n]) else {
        return Err(CodecError::Decode {
            what: "checkpoint",
            why: "message shorter than its fields".into(),
        });
    };
    check_lengths(
        head,
        &[2, 1, 8, 8, 8, 8, 8],
        &[8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 1, 8],
        "checkpoint",
    )
}

/// Walk the fixed header fields and the length-prefixed columns without allocating, and refuse
/// any column whose declared length runs past the end of the message.
fn check_lengths(
    bytes: &[u8],
    fixed: &[usize],
    columns: &[usize],
    what: &'static str,
) -> Result<(), CodecError> {
    let mut at: usize = fixed.iter().sum();
    for (k, &width) in columns.iter().enumerate() {
        let Some(len) = bytes.get(at..at + 8) else {
            return Err(CodecError::Decode {
                what,
                why: format!("message ends inside column {k}'s length"),
            });
        };
        let n = u64::from_le_bytes(len.try_into().expect("8 bytes"));
        at += 8;
        let need = (n as u128) * width as u128;
        if need > (bytes.len() - at) as u128 {
            return Err(CodecError::Decode {
                what,
                why: format!(
                    "column {k} claims {n} elements but only {} bytes remain",
                    bytes.len() - at
                ),
            });
        }
        at += need as usize;
    }
    if at != bytes.len() {
        return Err(CodecError::Decode {
            what,
            why: format!("{} trailing bytes", bytes.len() - at),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    const WALL_ID: u32 = crate::model::event::WALL;

    /// Golden bytes: the layout of `schemas/collisions.md`, written out by hand. If this fails,
    /// the on-disk format changed: never fix the expected bytes, fix the encoder (or add a new
    /// version).
    #[test]
    fn collision_batch_golden_bytes() {
        let b = CollisionBatch {
            version: 1,
            first_index: 0x0102_0304_0506_0708,
            time: vec![1.5],
            kind: vec![0x81],
            i: vec![7],
            j: vec![u32::MAX],
            impact_speed: vec![0.25],
            restitution: vec![-2.0],
        };
        let mut want = vec![0x01, 0x00];
        want.extend_from_slice(&[0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01]);
        let one = [1u8, 0, 0, 0, 0, 0, 0, 0];
        want.extend_from_slice(&one);
        want.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0xf8, 0x3f]); // 1.5
        want.extend_from_slice(&one);
        want.push(0x81);
        want.extend_from_slice(&one);
        want.extend_from_slice(&[7, 0, 0, 0]);
        want.extend_from_slice(&one);
        want.extend_from_slice(&[0xff, 0xff, 0xff, 0xff]);
        want.extend_from_slice(&one);
        want.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0xd0, 0x3f]); // 0.25
        want.extend_from_slice(&one);
        want.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0, 0xc0]); // -2.0
        let got = encode(&b).unwrap();
        assert_eq!(got, want);
        assert_eq!(decode_collisions(&got).unwrap(), b);
    }

    /// Golden bytes of layout version 2 (`schemas/collisions.md`), written out by hand: two
    /// collisions, a disk–disk one and a guarded lid hit, in a recording of 300 disks (ids of
    /// two bytes).
    #[test]
    fn collision_batch_v2_golden_bytes() {
        let t0 = 1.5f64;
        let t1 = f64::from_bits(t0.to_bits() + 300); // 300 ulps later: two bytes
        let b = CollisionBatch {
            version: COLLISIONS_VERSION,
            first_index: 7,
            time: vec![t0, t1],
            kind: vec![0x00, 0x81],
            i: vec![0x0102, 3],
            j: vec![299, WALL_ID],
            ..Default::default()
        };
        let mut want = vec![0x02, 0x00];
        want.extend_from_slice(&7u64.to_le_bytes());
        want.extend_from_slice(&2u32.to_le_bytes());
        want.extend_from_slice(&t0.to_bits().to_le_bytes());
        want.extend_from_slice(&[2, 2]); // time width 2, id width 2
        want.extend_from_slice(&4u64.to_le_bytes());
        want.extend_from_slice(&[0, 0x2c, 0, 0x01]); // δ = 0, 300 = 0x012c: low plane, high plane
        want.extend_from_slice(&2u64.to_le_bytes());
        want.extend_from_slice(&[0x00, 0x81]);
        want.extend_from_slice(&4u64.to_le_bytes());
        want.extend_from_slice(&[0x02, 0x03, 0x01, 0x00]); // low plane, then high plane
        want.extend_from_slice(&2u64.to_le_bytes());
        want.extend_from_slice(&[0x2b, 0x01]); // 299 = 0x012b; the wall has no partner
        let got = encode_collisions(&b, id_width(300)).unwrap();
        assert_eq!(got, want);
        assert_eq!(decode_collisions(&got).unwrap(), b);
        // Every truncation and every length change fails cleanly.
        for cut in 0..got.len() {
            assert!(decode_collisions(&got[..cut]).is_err(), "cut at {cut}");
        }
        let mut bad = got.clone();
        bad[22] = 9; // time width 9
        assert!(decode_collisions(&bad).is_err());
        let mut bad = got.clone();
        bad[24 + 8 + 4 + 8] = 0x83; // the first kind byte (after the header and the times): kind 3
        assert!(decode_collisions(&bad).is_err());
        let mut bad = got.clone();
        bad[24 + 8 + 4 + 8] = 0x01; // a lid hit instead: the partner column is then too long
        assert!(decode_collisions(&bad).is_err());
    }

    #[test]
    fn id_width_is_the_fewest_bytes_for_the_largest_id() {
        assert_eq!(id_width(1), 1);
        assert_eq!(id_width(256), 1);
        assert_eq!(id_width(257), 2);
        assert_eq!(id_width(65_536), 2);
        assert_eq!(id_width(65_537), 3);
        assert_eq!(id_width(1 << 24), 3);
        assert_eq!(id_width((1 << 24) + 1), 4);
    }

    #[test]
    fn snapshot_golden_bytes() {
        let s = Snapshot {
            version: 1,
            sample: 3,
            is_final: 1,
            time: 0.5,
            collisions_before: 9,
            piston_y: -1.0,
            piston_v: 2.0,
            phase: 0.25,
            x: vec![0.125],
            y: vec![0.25],
            vx: vec![0.5],
            vy: vec![-0.5],
        };
        let mut want = vec![0x01, 0x00];
        want.extend_from_slice(&3u64.to_le_bytes());
        want.push(1);
        want.extend_from_slice(&0.5f64.to_le_bytes());
        want.extend_from_slice(&9u64.to_le_bytes());
        for v in [-1.0f64, 2.0, 0.25] {
            want.extend_from_slice(&v.to_le_bytes());
        }
        for v in [0.125f64, 0.25, 0.5, -0.5] {
            want.extend_from_slice(&1u64.to_le_bytes());
            want.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(encode(&s).unwrap(), want);
        assert_eq!(decode_snapshot(&want).unwrap(), s);
    }

    /// Golden bytes of `schemas/checkpoint.md`, written out by hand: one disk, the TC guard's
    /// time present. Every truncation fails cleanly, and a flag of 2 is refused.
    #[test]
    fn checkpoint_golden_bytes() {
        let c = CheckpointRecord {
            version: 1,
            role: CHECKPOINT_START,
            time: 0.5,
            next_sample: 21,
            next_index: 9,
            stall_anchor: 0.25,
            stall_events: 3,
            x: vec![0.125],
            y: vec![0.25],
            vx: vec![0.5],
            vy: vec![-0.5],
            t: vec![0.5],
            ox: vec![1.0],
            oy: vec![2.0],
            ovx: vec![0.5],
            ovy: vec![-0.5],
            ot: vec![0.375],
            synced: vec![1],
            last_collision: vec![0.375],
            open_cycle: 10,
            open_lid_momentum: 1.5,
            open_piston_momentum: 2.5,
            open_lid_hits: 3,
            open_piston_hits: 4,
            open_disk_collisions: 5,
            open_virial: 0.125,
            open_energy_injected: 6.0,
            open_energy_dissipated: 7.0,
            open_kinetic_energy_sum: 8.0,
            open_samples: 9,
        };
        let mut want = vec![0x01, 0x00, 0x01];
        want.extend_from_slice(&0.5f64.to_le_bytes());
        want.extend_from_slice(&21u64.to_le_bytes());
        want.extend_from_slice(&9u64.to_le_bytes());
        want.extend_from_slice(&0.25f64.to_le_bytes());
        want.extend_from_slice(&3u64.to_le_bytes());
        for v in [0.125f64, 0.25, 0.5, -0.5, 0.5, 1.0, 2.0, 0.5, -0.5, 0.375] {
            want.extend_from_slice(&1u64.to_le_bytes());
            want.extend_from_slice(&v.to_le_bytes());
        }
        want.extend_from_slice(&1u64.to_le_bytes());
        want.push(1);
        want.extend_from_slice(&1u64.to_le_bytes());
        want.extend_from_slice(&0.375f64.to_le_bytes());
        // The open /stats block.
        want.extend_from_slice(&10u64.to_le_bytes());
        for v in [1.5f64, 2.5] {
            want.extend_from_slice(&v.to_le_bytes());
        }
        for v in [3u64, 4, 5] {
            want.extend_from_slice(&v.to_le_bytes());
        }
        for v in [0.125f64, 6.0, 7.0, 8.0] {
            want.extend_from_slice(&v.to_le_bytes());
        }
        want.extend_from_slice(&9u64.to_le_bytes());
        let got = encode(&c).unwrap();
        assert_eq!(got, want);
        assert_eq!(decode_checkpoint(&got).unwrap(), c);
        let back = c.checkpoint();
        let again = CheckpointRecord::new(&back, CHECKPOINT_START);
        assert_eq!(
            encode(&again).unwrap()[..got.len() - 88],
            got[..got.len() - 88]
        );
        for cut in 0..got.len() {
            assert!(decode_checkpoint(&got[..cut]).is_err(), "cut at {cut}");
        }
        let mut bad = got.clone();
        let flag = got.len() - 88 - 8 - 8 - 1;
        assert_eq!(bad[flag], 1);
        bad[flag] = 2;
        assert!(decode_checkpoint(&bad).is_err());
        let mut bad = got.clone();
        bad[2] = 2; // role 2
        assert!(decode_checkpoint(&bad).is_err());
    }

    #[test]
    fn corrupted_lengths_are_refused_without_allocating() {
        let b = CollisionBatch {
            version: 1,
            first_index: 0,
            time: vec![1.0, 2.0],
            kind: vec![0, 0],
            i: vec![0, 1],
            j: vec![1, 0],
            impact_speed: vec![0.1, 0.2],
            restitution: vec![0.9, 0.9],
        };
        let good = encode(&b).unwrap();
        // Blow up the first column's length to 2^60.
        let mut bad = good.clone();
        bad[10..18].copy_from_slice(&(1u64 << 60).to_le_bytes());
        assert!(decode_collisions(&bad).is_err());
        // Every truncation fails cleanly.
        for cut in 0..good.len() {
            assert!(decode_collisions(&good[..cut]).is_err(), "cut at {cut}");
        }
        // Mismatched columns.
        let mut odd = b.clone();
        odd.kind.pop();
        assert!(decode_collisions(&encode(&odd).unwrap()).is_err());
    }
}
