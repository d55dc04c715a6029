//! Reading recordings back: a linear reader that checks every chunk's CRC before using it,
//! skips a damaged chunk (saying which time span it lost) and goes on, and [`replay`], which turns a recording into the event stream
//! the engine emitted (collisions and samples), rebuilding every disk without the engine.

use super::schema::{self, CollisionBatch, Snapshot, KIND_GUARDED};
use super::{RecordError, RecordMode, RunInfo, MESSAGE_ENCODING};
use crate::math::Vec2;
use crate::model::drive::Drive;
use crate::model::event::{Collision, CollisionKind, Sample, WALL};
use crate::model::resolve::{collide_disk_disk, collide_disk_wall, Contact};
use crate::model::scene::Scene;
use crate::model::state::{Disk, Geometry, State};
use crate::sink::{Flow, Sink};
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

/// Largest MCAP record the reader accepts, so that a corrupted length never makes it allocate
/// more than this.
const RECORD_LIMIT: u64 = 256 << 20;

/// The record-length limit for a file of `size` bytes. Not the file's size: a message inside a
/// compressed chunk can be longer than the whole file (a collision batch of 7 000 collisions,
/// 223 kB, in an interrupted sweep point's 219 kB file), and such a file is not damaged.
fn record_limit(size: u64) -> usize {
    RECORD_LIMIT.min(size.max(64 << 20)) as usize
}

/// One decoded message.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Collisions(CollisionBatch),
    Snapshot(Box<Snapshot>),
    /// A `/stats` message (JSON, decoded) and its log time (ns).
    Stats(crate::observe::CycleRecord, u64),
}

/// The MCAP magic that opens (and closes) a file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

// Opcodes of the MCAP records the reader acts on (the others are skipped by their length).
const OP_FOOTER: u8 = 0x02;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_ATTACHMENT: u8 = 0x09;
const OP_METADATA: u8 = 0x0C;

/// Bytes from a chunk record's opcode to the first byte of its compression string: opcode,
/// record length, start and end time, uncompressed size, CRC, string length.
const CHUNK_COMPRESSION_AT: usize = 1 + 8 + 8 + 8 + 8 + 4 + 4;

/// The channels the vibrobox writer opens, with the ids it gives them (in this order, from 1).
/// A Channel record is written once, in the first chunk; when that chunk is lost, the reader
/// takes the channels from this table (the torture tests check that it holds).
const WRITER_CHANNELS: [(u16, &str, &str); 4] = [
    (1, "/run", "json"),
    (2, "/collisions", MESSAGE_ENCODING),
    (3, "/snapshots", MESSAGE_ENCODING),
    (4, "/stats", "json"),
];

/// A message of the current chunk, not yet decoded.
struct Raw {
    channel: u16,
    log_time: u64,
    data: Vec<u8>,
}

/// What broke at one place in a file, before it is turned into a [`RecordError::Damaged`].
struct Fault {
    offset: u64,
    why: String,
    /// The simulated time span whose messages were lost (s), where the file says.
    lost: Option<(f64, f64)>,
}

/// A linear reader over a recording that survives damage.
///
/// MCAP frames every record with its length, and every chunk carries the CRC-32 of its
/// uncompressed content. The reader walks the records itself: a chunk is decompressed whole
/// and its CRC checked **before** any of its messages is used, so a flipped bit never reaches
/// a replay; a damaged chunk is reported as a [`RecordError::Damaged`] naming the simulated
/// time span it held, and reading goes on with the next record; a record whose length cannot
/// be true (past the end of the file, or beyond the record-length limit) is resynchronised by
/// searching the bytes after it for the next chunk whose CRC holds. Records the reader does
/// not use (the attachment, metadata, indexes, summary) are skipped by their length, so a
/// damaged attachment costs nothing. A file cut short ends at its last complete record; a
/// chunk cut short is reported and lost.
///
/// The `/run` message (in the first chunk) gives the scene. If that chunk is lost, the scene
/// is taken from the `scene.toml` attachment (which has its own CRC) and the recording mode
/// from the `vibrobox.run` metadata, when the metadata's copy of the scene agrees with the
/// attachment's: the scene is stored three times, in two records with CRCs, so one flipped
/// bit cannot take the file with it.
pub struct Reader {
    path: PathBuf,
    size: u64,
    file: BufReader<std::fs::File>,
    /// Bytes of the file consumed.
    offset: u64,
    limit: usize,
    /// Channel id → (topic, message encoding).
    channels: std::collections::HashMap<u16, (String, String)>,
    /// Messages of the current chunk, in file order.
    pending: std::collections::VecDeque<Raw>,
    /// Simulated time of the last message handed out (s).
    last_time: f64,
    /// The `/run` message.
    pub info: RunInfo,
    messages: u64,
    done: bool,
    /// Damage found while opening, reported by the first `next_item`.
    held: Vec<Fault>,
    /// The scene attachment and the run metadata, kept while `/run` is missing.
    attachment_scene: Option<String>,
    metadata: Option<BTreeMap<String, String>>,
}

use std::collections::BTreeMap;

/// The little-endian readers of MCAP's fields.
fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}
fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}
fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}
/// A length-prefixed string at `at`, and the offset after it.
fn str_at(b: &[u8], at: usize) -> Option<(&str, usize)> {
    let n = u32_at(b, at)? as usize;
    let s = std::str::from_utf8(b.get(at + 4..(at + 4).checked_add(n)?)?).ok()?;
    Some((s, at + 4 + n))
}

fn ns_to_s(t: u64) -> f64 {
    t as f64 * 1e-9
}

impl Reader {
    /// Open a recording and read its `/run` message.
    pub fn open(path: &Path) -> Result<Reader, RecordError> {
        let file = std::fs::File::open(path).map_err(|e| RecordError::io(path, e))?;
        let size = file.metadata().map(|m| m.len()).unwrap_or(0);
        let mut r = Reader {
            path: path.into(),
            size,
            file: BufReader::with_capacity(1 << 20, file),
            offset: 0,
            limit: record_limit(size),
            channels: Default::default(),
            pending: Default::default(),
            last_time: 0.0,
            info: RunInfo::new(&Scene::default(), RecordMode::All),
            messages: 0,
            done: false,
            held: Vec::new(),
            attachment_scene: None,
            metadata: None,
        };
        let not = |why: String| RecordError::NotARecording {
            path: path.into(),
            why,
        };
        let mut magic = [0u8; 8];
        if r.read_exact(&mut magic).is_err() || &magic != MAGIC {
            return Err(not("no MCAP magic at the start".into()));
        }
        // Read up to the `/run` message (or, if its chunk is lost, the records that hold the
        // other copies of the scene).
        loop {
            if let Some(m) = r.pending.pop_front() {
                let Some((topic, _)) = r.channels.get(&m.channel) else {
                    continue;
                };
                if topic != "/run" {
                    return Err(not(format!("first message is on {topic}, not /run")));
                }
                r.messages = 1;
                r.info = serde_json::from_slice(&m.data)
                    .map_err(|e| not(format!("bad /run message: {e}")))?;
                if r.info.format != "vibrobox-recording" {
                    return Err(not(format!("format {:?}", r.info.format)));
                }
                break;
            }
            if let Some(info) = r.info_from_copies() {
                r.info = info;
                for (id, topic, encoding) in WRITER_CHANNELS {
                    r.channels
                        .entry(id)
                        .or_insert_with(|| (topic.to_string(), encoding.to_string()));
                }
                break;
            }
            if r.done {
                let why = match r.held.first() {
                    Some(f) => format!("damaged before its scene could be read: {}", f.why),
                    None => "no messages".into(),
                };
                return Err(not(why));
            }
            if let Err(f) = r.advance() {
                r.held.push(f);
            }
        }
        r.attachment_scene = None;
        r.metadata = None;
        Ok(r)
    }

    /// The run's description from the attachment and the metadata, once both are read and
    /// agree on the scene.
    fn info_from_copies(&self) -> Option<RunInfo> {
        let (scene_toml, meta) = (self.attachment_scene.as_ref()?, self.metadata.as_ref()?);
        if meta.get("scene_toml") != Some(scene_toml)
            || meta.get("format").map(String::as_str) != Some("vibrobox-recording")
        {
            return None;
        }
        let scene = Scene::from_toml(scene_toml).ok()?;
        let record = match meta.get("record")?.as_str() {
            "all" => RecordMode::All,
            "snapshots" => RecordMode::Snapshots,
            _ => return None,
        };
        let mut info = RunInfo::new(&scene, record);
        info.snapshot_every = meta.get("snapshot_every")?.parse().ok()?;
        info.program_version = meta.get("program_version")?.clone();
        info.git_revision = meta.get("git_revision")?.clone();
        Some(info)
    }

    /// File size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Messages read so far (including `/run`).
    pub fn messages(&self) -> u64 {
        self.messages
    }

    fn read_exact(&mut self, buf: &mut [u8]) -> std::io::Result<()> {
        self.file.read_exact(buf)?;
        self.offset += buf.len() as u64;
        Ok(())
    }

    /// Read the next record and queue its messages; `Err` describes damage (after which the
    /// reader stands at the next record it could find, or is done).
    fn advance(&mut self) -> Result<(), Fault> {
        let start = self.offset;
        let mut head = [0u8; 9];
        match self.file.read(&mut head[..1]) {
            Ok(0) => {
                // The end of a file cut at a record boundary (an interrupted run).
                self.done = true;
                return Ok(());
            }
            Ok(_) => self.offset += 1,
            Err(e) => return Err(self.fatal(start, format!("read error: {e}"))),
        }
        if self.read_exact(&mut head[1..]).is_err() {
            return Err(self.fatal(start, "the file ends inside a record's header".into()));
        }
        let op = head[0];
        let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
        let remaining = self.size.saturating_sub(self.offset);
        if len > self.limit as u64 || len > remaining {
            if len > remaining && op == OP_CHUNK && len <= self.limit as u64 {
                // A chunk cut short: the end of an interrupted or truncated file.
                let lost = self.lost_from_here(None);
                self.done = true;
                return Err(Fault {
                    offset: start,
                    why: format!(
                        "the file ends inside a chunk ({remaining} of its {len} bytes present)"
                    ),
                    lost,
                });
            }
            return Err(self.resync(
                start,
                format!("a record (opcode {op:#04x}) claims {len} bytes, which cannot be true"),
            ));
        }
        let mut body = vec![0u8; len as usize];
        if self.read_exact(&mut body).is_err() {
            return Err(self.fatal(start, "the file ends inside a record".into()));
        }
        match op {
            OP_FOOTER => {
                self.done = true;
                Ok(())
            }
            OP_CHANNEL => {
                self.channel(&body);
                Ok(())
            }
            OP_MESSAGE => {
                if let Some(m) = message(&body) {
                    self.pending.push_back(m);
                }
                Ok(())
            }
            OP_CHUNK => self.chunk(start, &body),
            OP_ATTACHMENT if self.info_pending() => {
                self.attachment(&body);
                Ok(())
            }
            OP_METADATA if self.info_pending() => {
                self.metadata = metadata(&body);
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// True while the run's description is still being looked for.
    fn info_pending(&self) -> bool {
        self.messages == 0
    }

    fn channel(&mut self, body: &[u8]) {
        let parsed = (|| {
            let id = u16_at(body, 0)?;
            let (topic, at) = str_at(body, 4)?;
            let (encoding, _) = str_at(body, at)?;
            Some((id, topic.to_string(), encoding.to_string()))
        })();
        if let Some((id, topic, encoding)) = parsed {
            self.channels.insert(id, (topic, encoding));
        }
    }

    /// The scene attachment, if its CRC holds.
    fn attachment(&mut self, body: &[u8]) {
        let parsed = (|| {
            let (name, at) = str_at(body, 16)?;
            let (_media, at) = str_at(body, at)?;
            let n = u64_at(body, at)? as usize;
            let data = body.get(at + 8..(at + 8).checked_add(n)?)?;
            let crc = u32_at(body, at + 8 + n)?;
            let whole = crc32fast::hash(&body[..at + 8 + n]);
            (name == "scene.toml" && (crc == 0 || crc == whole))
                .then(|| String::from_utf8(data.to_vec()).ok())
                .flatten()
        })();
        if parsed.is_some() {
            self.attachment_scene = parsed;
        }
    }

    /// Decompress a chunk, check its CRC, and queue its messages.
    fn chunk(&mut self, start: u64, body: &[u8]) -> Result<(), Fault> {
        let fault = |(why, span): (String, Option<(f64, f64)>)| Fault {
            offset: start,
            why,
            lost: span.or(Some((self.last_time, f64::INFINITY))),
        };
        let content = open_chunk(body, self.limit).map_err(fault)?;
        for (op, rec) in records(&content).map_err(fault)? {
            match op {
                OP_CHANNEL => self.channel(rec),
                OP_MESSAGE => {
                    if let Some(m) = message(rec) {
                        self.pending.push_back(m);
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The span lost from the last message read to `to` (or an unknown end).
    fn lost_from_here(&self, to: Option<f64>) -> Option<(f64, f64)> {
        Some((self.last_time, to.unwrap_or(f64::INFINITY)))
    }

    /// Damage past which nothing can be read.
    fn fatal(&mut self, offset: u64, why: String) -> Fault {
        self.done = true;
        Fault {
            offset,
            why,
            lost: self.lost_from_here(None),
        }
    }

    /// After a record whose length is impossible: search the bytes after `start` for the next
    /// chunk whose CRC holds, and stand there.
    fn resync(&mut self, start: u64, why: String) -> Fault {
        use std::io::{Seek, SeekFrom};
        const WINDOW: usize = 1 << 20;
        let mut from = start + 1;
        let mut buf = vec![0u8; WINDOW];
        while from < self.size {
            if self.file.seek(SeekFrom::Start(from)).is_err() {
                break;
            }
            let n = match read_full(&mut self.file, &mut buf) {
                Ok(n) => n,
                Err(_) => break,
            };
            if n <= CHUNK_COMPRESSION_AT {
                break;
            }
            // A chunk record has "zstd" at a fixed distance from its opcode.
            for k in 0..n - CHUNK_COMPRESSION_AT {
                if buf[k] == OP_CHUNK
                    && buf[k + CHUNK_COMPRESSION_AT - 4..k + CHUNK_COMPRESSION_AT] == [4, 0, 0, 0]
                    && buf.get(k + CHUNK_COMPRESSION_AT..k + CHUNK_COMPRESSION_AT + 4)
                        == Some(b"zstd".as_slice())
                    && self.chunk_is_whole(from + k as u64)
                {
                    let at = from + k as u64;
                    let next_t0 = u64_at(&buf, k + 9).map(ns_to_s);
                    let _ = self.file.seek(SeekFrom::Start(at));
                    self.offset = at;
                    return Fault {
                        offset: start,
                        why: format!("{why}; reading resumed at byte {at}"),
                        lost: self.lost_from_here(next_t0),
                    };
                }
            }
            from += (n - CHUNK_COMPRESSION_AT) as u64;
        }
        self.done = true;
        Fault {
            offset: start,
            why: format!("{why}; no intact chunk after it"),
            lost: self.lost_from_here(None),
        }
    }

    /// True when a chunk record starting at `at` reads whole with its CRC holding.
    fn chunk_is_whole(&mut self, at: u64) -> bool {
        use std::io::{Seek, SeekFrom};
        let Ok(mut f) = self.file.get_ref().try_clone() else {
            return false;
        };
        let mut head = [0u8; 9];
        if f.seek(SeekFrom::Start(at)).is_err() || f.read_exact(&mut head).is_err() {
            return false;
        }
        let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
        if len > self.limit as u64 || len > self.size.saturating_sub(at + 9) {
            return false;
        }
        let mut body = vec![0u8; len as usize];
        if f.read_exact(&mut body).is_err() {
            return false;
        }
        open_chunk(&body, self.limit).is_ok_and(|c| records(&c).is_ok())
    }

    fn damaged(&self, f: Fault) -> RecordError {
        RecordError::Damaged {
            path: self.path.clone(),
            offset: f.offset.min(self.size),
            size: self.size,
            messages: self.messages,
            why: f.why,
            lost: f.lost,
        }
    }

    /// The next message, decoded; `None` at the end. Damage is an `Err`, after which the
    /// reader goes on with the next intact chunk (callers that need every event up to some
    /// time stop at the first `Err`; see [`Reader`]).
    pub fn next_item(&mut self) -> Option<Result<Item, RecordError>> {
        if let Some(f) = (!self.held.is_empty()).then(|| self.held.remove(0)) {
            return Some(Err(self.damaged(f)));
        }
        loop {
            let m = match self.pending.pop_front() {
                Some(m) => m,
                None if self.done => return None,
                None => match self.advance() {
                    Ok(()) => continue,
                    Err(f) => return Some(Err(self.damaged(f))),
                },
            };
            let Some((topic, encoding)) = self.channels.get(&m.channel) else {
                continue;
            };
            self.messages += 1;
            let binary = encoding == MESSAGE_ENCODING;
            let item = match topic.as_str() {
                "/collisions" if binary => schema::decode_collisions(&m.data).map(Item::Collisions),
                "/snapshots" if binary => {
                    schema::decode_snapshot(&m.data).map(|s| Item::Snapshot(Box::new(s)))
                }
                "/stats" => match serde_json::from_slice::<crate::observe::CycleRecord>(&m.data) {
                    Ok(v) => Ok(Item::Stats(v, m.log_time)),
                    Err(e) => Err(schema::CodecError::Decode {
                        what: "stats",
                        why: e.to_string(),
                    }),
                },
                _ => continue, // unknown channels are skipped: files may gain channels
            };
            self.last_time = ns_to_s(m.log_time);
            return Some(item.map_err(|e| {
                self.damaged(Fault {
                    offset: self.offset,
                    why: format!("a message that passed its chunk's CRC does not decode: {e}"),
                    lost: None,
                })
            }));
        }
    }
}

/// Why a chunk cannot be used, and the time span its header gives (`None` when the header
/// itself is damaged).
type ChunkFault = (String, Option<(f64, f64)>);

/// A chunk record's content, decompressed, with its CRC-32 checked, before anything in it is
/// used.
fn open_chunk(body: &[u8], limit: usize) -> Result<Vec<u8>, ChunkFault> {
    let header = (|| {
        let t0 = u64_at(body, 0)?;
        let t1 = u64_at(body, 8)?;
        let size = u64_at(body, 16)?;
        let crc = u32_at(body, 24)?;
        let (compression, at) = str_at(body, 28)?;
        let n = usize::try_from(u64_at(body, at)?).ok()?;
        let data = body.get(at + 8..(at + 8).checked_add(n)?)?;
        Some((t0, t1, size, crc, compression, data))
    })();
    let Some((t0, t1, size, crc, compression, data)) = header else {
        return Err(("a chunk's header is damaged".into(), None));
    };
    let span = (t0 <= t1).then(|| (ns_to_s(t0), ns_to_s(t1)));
    let bad = |why: String| (why, span);
    if size > limit as u64 {
        return Err(bad(format!("a chunk claims {size} uncompressed bytes")));
    }
    let content = match compression {
        "zstd" => zstd::bulk::decompress(data, size as usize)
            .map_err(|e| bad(format!("a chunk does not decompress: {e}")))?,
        "" => data.to_vec(),
        other => return Err(bad(format!("a chunk has unknown compression {other:?}"))),
    };
    if content.len() as u64 != size {
        return Err(bad(format!(
            "a chunk decompresses to {} bytes, not the {size} it records",
            content.len()
        )));
    }
    let actual = crc32fast::hash(&content);
    if crc != 0 && actual != crc {
        return Err(bad(format!(
            "a chunk's CRC does not match (stored {crc:#010x}, computed {actual:#010x})"
        )));
    }
    Ok(content)
}

/// The records of a chunk's content: (opcode, body).
fn records(content: &[u8]) -> Result<Vec<(u8, &[u8])>, ChunkFault> {
    let mut out = Vec::new();
    let mut at = 0usize;
    while at < content.len() {
        let rec = (|| {
            let op = *content.get(at)?;
            let len = usize::try_from(u64_at(content, at + 1)?).ok()?;
            let from = at + 9;
            Some((op, content.get(from..from.checked_add(len)?)?))
        })();
        let Some((op, rec)) = rec else {
            return Err(("a chunk's records are malformed".into(), None));
        };
        at += 9 + rec.len();
        out.push((op, rec));
    }
    Ok(out)
}

/// A message record: channel, sequence, log time, publish time, data.
fn message(body: &[u8]) -> Option<Raw> {
    Some(Raw {
        channel: u16_at(body, 0)?,
        log_time: u64_at(body, 6)?,
        data: body.get(22..)?.to_vec(),
    })
}

/// A metadata record's name-value map, if it is the run's.
fn metadata(body: &[u8]) -> Option<BTreeMap<String, String>> {
    let (name, at) = str_at(body, 0)?;
    if name != "vibrobox.run" {
        return None;
    }
    let bytes = u32_at(body, at)? as usize;
    let end = (at + 4).checked_add(bytes)?;
    let mut k = at + 4;
    let mut map = BTreeMap::new();
    while k < end {
        let (key, next) = str_at(body, k)?;
        let (value, next) = str_at(body, next)?;
        map.insert(key.to_string(), value.to_string());
        k = next;
    }
    Some(map)
}

/// Read until `buf` is full or the file ends; the bytes read.
fn read_full(f: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

/// What a replay found.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Replay {
    pub collisions: u64,
    pub collision_messages: u64,
    pub snapshots: u64,
    pub stats: u64,
    /// Snapshots rebuilt from their predecessor and the collisions between, compared bit for bit.
    pub verified: u64,
    /// Snapshots whose rebuild differed (sample number, disks that differed).
    pub mismatches: Vec<(u64, usize)>,
    /// First and last snapshot time (s).
    pub start: f64,
    pub end: f64,
    /// True when the final (end-of-run) snapshot was read.
    pub complete: bool,
    /// Where the file broke, if it did (everything before was replayed).
    pub damage: Option<String>,
    /// True when a sink stopped the replay.
    pub stopped: bool,
}

/// The replay state: disks rebuilt from snapshots and collisions.
pub struct Rebuild {
    pub state: State,
    pub mass: f64,
    pub drive: Option<Drive>,
    pub lid: f64,
    pub next_index: u64,
}

impl Rebuild {
    /// Start from a snapshot.
    pub fn from_snapshot(
        geometry: Geometry,
        drive: Option<Drive>,
        lid: Option<f64>,
        s: &Snapshot,
    ) -> Rebuild {
        let disks = (0..s.x.len())
            .map(|k| Disk {
                pos: Vec2::new(s.x[k], s.y[k]),
                vel: Vec2::new(s.vx[k], s.vy[k]),
                t: s.time,
            })
            .collect();
        Rebuild {
            state: State { geometry, disks },
            mass: geometry.mass,
            drive,
            lid: lid.unwrap_or(f64::NAN),
            next_index: s.collisions_before,
        }
    }

    /// Apply collision `k` of a batch with the engine's own rules ([`crate::model::resolve`]; the
    /// layout and rule for other readers are in `schemas/collisions.md`), and return the event
    /// as the engine reported it.
    pub fn apply(&mut self, b: &CollisionBatch, k: usize) -> Result<Collision, String> {
        let t = b.time[k];
        let kind_byte = b.kind[k];
        let guarded = kind_byte & KIND_GUARDED != 0;
        let (i, j) = (b.i[k] as usize, b.j[k]);
        let n_disks = self.state.len();
        if i >= n_disks || (j != WALL && j as usize >= n_disks) {
            return Err(format!(
                "collision {} names disk {} or {} of {n_disks}",
                b.first_index + k as u64,
                i,
                j
            ));
        }
        let w = b.impact_speed[k];
        let r = b.restitution[k];
        let m = self.mass;
        let index = b.first_index + k as u64;
        let contact = |j: u32| Contact {
            index,
            time: t,
            i: i as u32,
            j,
            restitution: r,
            guarded,
            mass: m,
        };
        let c = match kind_byte & !KIND_GUARDED {
            0 => {
                let j = j as usize;
                self.state.advance(i, t);
                self.state.advance(j, t);
                let Disk {
                    pos: pi, vel: vi, ..
                } = self.state.disks[i];
                let Disk {
                    pos: pj, vel: vj, ..
                } = self.state.disks[j];
                let d = self.state.geometry.separation(pi, pj);
                let n = d / d.norm();
                let gn = -w;
                let c = collide_disk_disk(contact(j as u32), pi, vi, pj, vj, n, gn);
                self.state.disks[i].vel = c.vel_i;
                self.state.disks[j].vel = c.vel_j;
                c
            }
            kind @ (1 | 2) => {
                self.state.advance(i, t);
                let Disk { pos: p, vel: v, .. } = self.state.disks[i];
                let (kind, wall_y, wall_v) = if kind == 1 {
                    (CollisionKind::Lid, self.lid, 0.0)
                } else {
                    let (y, vw) = self.drive.map(|d| d.state(t)).unwrap_or((0.0, 0.0));
                    (CollisionKind::Piston, y, vw)
                };
                let c = collide_disk_wall(contact(WALL), kind, p, v, w, wall_y, wall_v);
                self.state.disks[i].vel = c.vel_i;
                c
            }
            other => return Err(format!("collision {index} has unknown kind {other}")),
        };
        self.next_index = index + 1;
        Ok(c)
    }

    /// Bring every disk to `t` (the engine's synchronisation at a sample).
    pub fn synchronise(&mut self, t: f64) {
        for i in 0..self.state.len() {
            self.state.advance(i, t);
        }
    }

    /// Number of disks whose position or velocity differs, bit for bit, from the snapshot.
    pub fn compare(&self, s: &Snapshot) -> usize {
        (0..self.state.len())
            .filter(|&k| {
                let d = &self.state.disks[k];
                d.pos.x.to_bits() != s.x[k].to_bits()
                    || d.pos.y.to_bits() != s.y[k].to_bits()
                    || d.vel.x.to_bits() != s.vx[k].to_bits()
                    || d.vel.y.to_bits() != s.vy[k].to_bits()
                    || d.t.to_bits() != s.time.to_bits()
            })
            .count()
    }
}

/// The geometry and drive a recording was made with.
pub fn geometry_of(info: &RunInfo) -> (Geometry, Option<Drive>) {
    let geometry = Geometry {
        width: info.width,
        periodic_height: info.periodic_height,
        diameter: info.diameter,
        mass: info.mass,
        gravity: info.gravity,
    };
    let drive = match (info.amplitude, info.frequency) {
        (Some(amplitude), Some(frequency)) => Some(Drive {
            amplitude,
            frequency,
        }),
        _ => None,
    };
    (geometry, drive)
}

/// Replay a recording into `sink`: every collision as the engine reported it and every
/// snapshot as a sample (the final one as `end`). Each snapshot after the first is first rebuilt
/// from its predecessor and the collisions in between and compared bit for bit. A damaged file
/// is replayed up to the damage, which the returned [`Replay`] describes.
pub fn replay<S: Sink>(path: &Path, sink: &mut S) -> Result<Replay, RecordError> {
    let mut reader = Reader::open(path)?;
    replay_reader(&mut reader, sink)
}

/// [`replay`] on an open reader.
pub fn replay_reader<S: Sink>(reader: &mut Reader, sink: &mut S) -> Result<Replay, RecordError> {
    replay_with_probes(reader, &[], sink)
}

/// [`replay_reader`], also handing `sink.probe` the exact state at each of `probes` (sorted
/// times, s): the state after every collision before that instant, disks not synchronised.
pub fn replay_with_probes<S: Sink>(
    reader: &mut Reader,
    probes: &[f64],
    sink: &mut S,
) -> Result<Replay, RecordError> {
    let (geometry, drive) = geometry_of(&reader.info);
    let mut next_probe = 0usize;
    let probe = |rb: &Rebuild, t: f64, sink: &mut S| {
        let s = Sample {
            index: u64::MAX,
            time: t,
            state: &rb.state,
            piston: drive.map(|d| d.state(t)),
            phase: drive.map(|d| d.phase(t)),
        };
        sink.probe(&s);
    };
    let lid = reader.info.lid;
    let dt = reader.info.sample_interval;
    let with_collisions = reader.info.record == RecordMode::All;
    let mut out = Replay::default();
    let mut rebuild: Option<Rebuild> = None;
    // The next sample the engine emitted (samples fall at k·Δt; the engine synchronised every
    // disk at each, so the replay does the same at the same instants, snapshot or not).
    let mut next_k: u64 = 0;
    let path = reader.path.clone();
    let inconsistent = |why: String| RecordError::Inconsistent {
        path: path.clone(),
        why,
    };
    let emit = |rb: &Rebuild, k: u64, t: f64, sink: &mut S| -> Flow {
        let sample = Sample {
            index: k,
            time: t,
            state: &rb.state,
            piston: drive.map(|d| d.state(t)),
            phase: drive.map(|d| d.phase(t)),
        };
        sink.sample(&sample)
    };
    // Emit the samples without a snapshot up to (and including) time `upto`, or those with
    // index < `below`.
    macro_rules! catch_up {
        ($rb:expr, $cond:expr) => {{
            let mut stop = false;
            while with_collisions {
                let k = next_k;
                let t = k as f64 * dt;
                if !$cond(k, t) {
                    break;
                }
                $rb.synchronise(t);
                next_k += 1;
                if emit($rb, k, t, sink) == Flow::Stop {
                    stop = true;
                    break;
                }
            }
            stop
        }};
    }
    // Decompression and decoding run on a second thread, one bounded channel ahead of the
    // rebuild (the two take about the same time, so the replay runs nearly twice as fast).
    let info_count = reader.info.count;
    std::thread::scope(|scope| -> Result<Replay, RecordError> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Result<Item, RecordError>>(32);
        let producer = &mut *reader;
        scope.spawn(move || {
            while let Some(item) = producer.next_item() {
                if tx.send(item).is_err() {
                    break;
                }
            }
        });
        for item in rx.iter() {
            let item = match item {
                Ok(i) => i,
                // Before the first snapshot the rebuild has not started, so damage there
                // (the first chunk, holding `/run` only) loses nothing: reported, read past.
                Err(e) if rebuild.is_none() => {
                    out.damage.get_or_insert(e.to_string());
                    continue;
                }
                Err(e) => {
                    out.damage = Some(e.to_string());
                    break;
                }
            };
            match item {
                Item::Snapshot(s) => {
                    if s.x.len() != info_count {
                        return Err(inconsistent(format!(
                            "snapshot {} has {} disks, not {}",
                            s.sample,
                            s.x.len(),
                            info_count
                        )));
                    }
                    let last_k = (s.time / dt * (1.0 + 1e-12)).floor() as u64;
                    match &mut rebuild {
                        Some(rb) if with_collisions => {
                            if rb.next_index != s.collisions_before {
                                return Err(inconsistent(format!(
                                    "snapshot {} follows collision {} but expects {}",
                                    s.sample, rb.next_index, s.collisions_before
                                )));
                            }
                            let below = if s.is_final == 1 {
                                last_k + 1
                            } else {
                                s.sample
                            };
                            if catch_up!(rb, |k: u64, _t: f64| k < below) {
                                out.stopped = true;
                                break;
                            }
                            rb.synchronise(s.time);
                            let bad = rb.compare(&s);
                            out.verified += 1;
                            if bad > 0 {
                                out.mismatches.push((s.sample, bad));
                                *rb = Rebuild::from_snapshot(geometry, drive, lid, &s);
                            }
                        }
                        _ => {
                            rebuild = Some(Rebuild::from_snapshot(geometry, drive, lid, &s));
                            if out.snapshots == 0 {
                                out.start = s.time;
                            }
                        }
                    }
                    out.snapshots += 1;
                    out.end = s.time;
                    let rb = rebuild.as_ref().expect("set above");
                    while next_probe < probes.len() && probes[next_probe] <= s.time {
                        if probes[next_probe] >= out.start {
                            probe(rb, probes[next_probe], sink);
                        }
                        next_probe += 1;
                    }
                    if s.is_final == 1 {
                        out.complete = true;
                        let sample = Sample {
                            index: s.sample,
                            time: s.time,
                            state: &rb.state,
                            piston: drive.map(|d| d.state(s.time)),
                            phase: drive.map(|d| d.phase(s.time)),
                        };
                        sink.end(&sample)?;
                    } else {
                        next_k = s.sample + 1;
                        if emit(rb, s.sample, s.time, sink) == Flow::Stop {
                            out.stopped = true;
                            break;
                        }
                    }
                }
                Item::Collisions(b) => {
                    out.collision_messages += 1;
                    let Some(rb) = rebuild.as_mut() else {
                        return Err(inconsistent("collisions before the first snapshot".into()));
                    };
                    if b.first_index != rb.next_index {
                        return Err(inconsistent(format!(
                            "batch starts at collision {}, expected {}",
                            b.first_index, rb.next_index
                        )));
                    }
                    for k in 0..b.len() {
                        let te = b.time[k];
                        while next_probe < probes.len() && probes[next_probe] < te {
                            probe(rb, probes[next_probe], sink);
                            next_probe += 1;
                        }
                        if catch_up!(rb, |_k: u64, t: f64| t <= te) {
                            out.stopped = true;
                            return Ok(out);
                        }
                        let c = rb.apply(&b, k).map_err(inconsistent)?;
                        out.collisions += 1;
                        if sink.collision(&c) == Flow::Stop {
                            out.stopped = true;
                            return Ok(out);
                        }
                    }
                }
                Item::Stats(..) => out.stats += 1,
            }
        }
        Ok(out)
    })
}

/// What a whole damaged file still holds: every damaged part, and the messages in the intact
/// chunks after the first damage (which a replay, stopping at the first damage, leaves out).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Survey {
    /// Each damaged part, as the reader reported it.
    pub damaged: Vec<String>,
    /// Collisions and snapshots in the intact chunks after the first damaged part.
    pub collisions_after: u64,
    pub snapshots_after: u64,
    /// The simulated time span those messages cover (s).
    pub after_start: f64,
    pub after_end: f64,
}

/// Read a whole file, past every damaged part, without rebuilding: what is damaged and what
/// is intact after it.
pub fn survey(path: &Path) -> Result<Survey, RecordError> {
    let mut reader = Reader::open(path)?;
    let mut out = Survey {
        after_start: f64::NAN,
        after_end: f64::NAN,
        ..Default::default()
    };
    let seen = |out: &mut Survey, t: f64| {
        if !out.damaged.is_empty() {
            if out.after_start.is_nan() {
                out.after_start = t;
            }
            out.after_end = t;
        }
    };
    while let Some(item) = reader.next_item() {
        match item {
            Err(e) => out.damaged.push(e.to_string()),
            Ok(Item::Collisions(b)) => {
                if !out.damaged.is_empty() {
                    out.collisions_after += b.len() as u64;
                }
                if let (Some(&a), Some(&z)) = (b.time.first(), b.time.last()) {
                    seen(&mut out, a);
                    seen(&mut out, z);
                }
            }
            Ok(Item::Snapshot(sn)) => {
                if !out.damaged.is_empty() {
                    out.snapshots_after += 1;
                }
                seen(&mut out, sn.time);
            }
            Ok(Item::Stats(..)) => {}
        }
    }
    Ok(out)
}

/// Every disk at time `t`: the last snapshot at or before `t`, the collisions after it up to
/// `t`, then ballistic flight to `t`. Also returns the time of the snapshot it started from.
/// Damage before `t` costs nothing when an intact snapshot lies between it and `t`; otherwise
/// the damage is the error.
pub fn state_at(path: &Path, t: f64) -> Result<(State, f64), RecordError> {
    let mut reader = Reader::open(path)?;
    let (geometry, drive) = geometry_of(&reader.info);
    let lid = reader.info.lid;
    let mut rebuild: Option<Rebuild> = None;
    let mut from = f64::NAN;
    let dt = reader.info.sample_interval;
    let mut next_k: u64 = 0;
    let inconsistent = |why: String| RecordError::Inconsistent {
        path: path.into(),
        why,
    };
    // The latest instant the recording covers, and whether an event past `t` was seen: if
    // not, `t` may lie beyond the recording, where the flights would run through the walls.
    let mut last = f64::NEG_INFINITY;
    let mut passed = false;
    // Damage before `t`: the rebuild must start again from the next snapshot after it.
    let mut damage: Option<RecordError> = None;
    'outer: while let Some(item) = reader.next_item() {
        let item = match item {
            Ok(item) => item,
            Err(e @ RecordError::Damaged { .. }) => {
                rebuild = None;
                damage = Some(e);
                continue;
            }
            Err(e) => return Err(e),
        };
        match item {
            Item::Snapshot(s) => {
                if s.time > t {
                    passed = true;
                    break;
                }
                last = last.max(s.time);
                rebuild = Some(Rebuild::from_snapshot(geometry, drive, lid, &s));
                from = s.time;
                next_k = s.sample + 1;
            }
            Item::Collisions(b) => {
                if let Some(rb) = rebuild.as_mut() {
                    for k in 0..b.len() {
                        let te = b.time[k];
                        if te > t {
                            passed = true;
                            break 'outer;
                        }
                        last = last.max(te);
                        // The engine synchronised every disk at each sample instant.
                        while (next_k as f64) * dt <= te {
                            rb.synchronise(next_k as f64 * dt);
                            next_k += 1;
                        }
                        rb.apply(&b, k).map_err(inconsistent)?;
                    }
                }
            }
            Item::Stats(..) => {}
        }
    }
    let mut rb = match (rebuild, damage) {
        (Some(rb), _) => rb,
        // `t` falls in (or after) a damaged part, with no intact snapshot between it and `t`.
        (None, Some(e)) => return Err(e),
        (None, None) => return Err(inconsistent(format!("no snapshot at or before t = {t} s"))),
    };
    if !passed && t > last {
        return Err(RecordError::PastTheEnd {
            path: path.into(),
            at: t,
            end: last,
        });
    }
    rb.synchronise(t);
    Ok((rb.state, from))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The case that made a complete file read as damaged: an interrupted sweep point of
    /// 219 445 bytes whose first chunk holds a 222 973-byte collision batch (the Python `mcap`
    /// reader read it whole). A limit at the file's size refused that record.
    #[test]
    fn a_message_may_be_longer_than_its_compressed_file() {
        assert!(record_limit(219_445) >= 222_973);
        assert_eq!(record_limit(u64::MAX), RECORD_LIMIT as usize);
    }
}
