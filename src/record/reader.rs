//! Reading recordings back: a linear reader that checks every chunk's CRC before using it,
//! skips a damaged chunk (saying which time span it lost) and goes on, and the chunk index of
//! a complete file (the seek index). The rebuild is [`super::source`].

use super::schema::{self, CollisionBatch, Snapshot};
use super::{RecordError, RecordMode, RunInfo, MESSAGE_ENCODING};
use crate::model::scene::Scene;
use std::io::{BufReader, Read, Seek, SeekFrom};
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
    Stats(super::cycle::CycleRecord, u64),
    /// A `/checkpoint` message (`schemas/checkpoint.md`).
    Checkpoint(Box<schema::CheckpointRecord>),
}

/// The MCAP magic that opens (and closes) a file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

// Opcodes of the MCAP records the reader acts on (the others are skipped by their length).
const OP_FOOTER: u8 = 0x02;
const OP_CHANNEL: u8 = 0x04;
const OP_CHUNK_INDEX: u8 = 0x08;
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
const WRITER_CHANNELS: [(u16, &str, &str); 5] = [
    (1, "/run", "json"),
    (2, "/collisions", MESSAGE_ENCODING),
    (3, "/snapshots", MESSAGE_ENCODING),
    (4, "/stats", "json"),
    (5, "/checkpoint", MESSAGE_ENCODING),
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
    /// False for damage outside the messages (an attachment, the footer, the summary): every
    /// message was still read.
    messages_lost: bool,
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
/// not use (metadata, indexes) are skipped by their length; an attachment's CRC is checked, and
/// a damaged one is reported as damage that lost no message, as bytes after the footer and a
/// summary that fails its CRC are. A file cut short ends at its last complete record; a chunk
/// cut short is reported and lost.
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
    /// The chunk index of a complete file, and the entry the next chunk read must be: chunks
    /// dropped, repeated or swapped are damage even when each one's CRC holds.
    index: Option<Vec<ChunkEntry>>,
    next_chunk: usize,
    /// The cycle of the last `/stats` record read.
    last_cycle: Option<u64>,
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
            index: chunk_index(path).ok(),
            next_chunk: 0,
            last_cycle: None,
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
                if let Some(why) = r.info.fault() {
                    return Err(RecordError::Inconsistent {
                        path: path.into(),
                        why: format!("the /run message: {why}"),
                    });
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
        info.keyframe_work = meta
            .get("keyframe_work")
            .and_then(|v| v.parse().ok())
            .unwrap_or(0);
        info.keyframe_collisions = meta
            .get("keyframe_collisions")
            .and_then(|v| v.parse().ok())
            .unwrap_or(0);
        info.format_version = meta.get("format_version")?.parse().ok()?;
        info.program_version = meta.get("program_version")?.clone();
        info.git_revision = meta.get("git_revision")?.clone();
        info.continues = match meta.get("continues") {
            Some(c) => Some(serde_json::from_str(c).ok()?),
            None => None,
        };
        info.start = match meta.get("start") {
            Some(c) => Some(serde_json::from_str(c).ok()?),
            None => None,
        };
        Some(info)
    }

    /// File size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The chunk index of a complete file (read once, when the reader opened it), in file
    /// order; `None` for a file cut short or whose summary fails its CRC.
    pub fn chunk_index(&self) -> Option<&[ChunkEntry]> {
        self.index.as_deref()
    }

    /// The id of the channel on `topic`, once its Channel record was read.
    pub fn channel_id(&self, topic: &str) -> Option<u16> {
        self.channels
            .iter()
            .find(|(_, (t, _))| t == topic)
            .map(|(&id, _)| id)
    }

    /// Go on reading at the chunk record that starts at byte `at` (from the chunk index),
    /// dropping what is queued of the current chunk.
    pub fn seek_chunk(&mut self, at: u64) -> Result<(), RecordError> {
        self.file
            .seek(SeekFrom::Start(at))
            .map_err(|e| RecordError::io(&self.path, e))?;
        self.offset = at;
        self.pending.clear();
        self.last_cycle = None;
        if let Some(index) = &self.index {
            self.next_chunk = index.partition_point(|c| c.offset < at);
        }
        // Damage found while opening lies before `at`, outside what is read from here.
        self.held.clear();
        self.done = false;
        Ok(())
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
                    messages_lost: true,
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
                if let Some(f) = self.missing_at_end(start) {
                    self.held.push(f);
                }
                self.footer(start, &body)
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
            OP_ATTACHMENT => self.attachment(start, &body),
            OP_METADATA if self.info_pending() => {
                self.metadata = metadata(&body);
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// After the footer record (at `start`): the closing magic must end the file, and the
    /// summary section must match the footer's CRC. Either failing is damage after every
    /// message was read: bytes appended (a second recording written onto the end), or an
    /// index that cannot be trusted (readers then read the file linearly).
    fn footer(&mut self, start: u64, body: &[u8]) -> Result<(), Fault> {
        let fault = |why: String| Fault {
            offset: start,
            why,
            lost: None,
            messages_lost: false,
        };
        let mut tail = Vec::new();
        if let Err(e) = self.file.read_to_end(&mut tail) {
            return Err(fault(format!("read error after the footer: {e}")));
        }
        if tail.get(..8) != Some(MAGIC.as_slice()) {
            return Err(fault(
                "the footer is not followed by the closing magic".into(),
            ));
        }
        if tail.len() > 8 {
            return Err(fault(format!(
                "{} bytes after the recording's end (a second recording appended?)",
                tail.len() - 8
            )));
        }
        let (Some(summary), Some(crc)) = (u64_at(body, 0), u32_at(body, 16)) else {
            return Err(fault("the footer is too short".into()));
        };
        if summary == 0 || crc == 0 {
            return Ok(());
        }
        match summary_bytes(&self.path, summary, start) {
            Some(mut bytes) => {
                bytes.push(OP_FOOTER);
                bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
                bytes.extend_from_slice(&body[..16]);
                let actual = crc32fast::hash(&bytes);
                if actual != crc {
                    return Err(fault(format!(
                        "the summary's CRC does not match (stored {crc:#010x}, computed {actual:#010x}): its index is not used"
                    )));
                }
                Ok(())
            }
            None => Err(fault(format!(
                "the footer points to a summary at byte {summary}, which cannot be read"
            ))),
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

    /// An attachment: its CRC is checked (a mismatch is damage, reported and read past); the
    /// scene's is kept while `/run` is missing.
    fn attachment(&mut self, start: u64, body: &[u8]) -> Result<(), Fault> {
        let parsed = (|| {
            let (name, at) = str_at(body, 16)?;
            let (_media, at) = str_at(body, at)?;
            let n = u64_at(body, at)? as usize;
            let data = body.get(at + 8..(at + 8).checked_add(n)?)?;
            let crc = u32_at(body, at + 8 + n)?;
            let whole = crc32fast::hash(&body[..at + 8 + n]);
            Some((name.to_string(), data, crc == 0 || crc == whole))
        })();
        match parsed {
            Some((name, data, true)) => {
                if name == "scene.toml" && self.info_pending() {
                    self.attachment_scene = String::from_utf8(data.to_vec()).ok();
                }
                Ok(())
            }
            Some((name, _, false)) => Err(Fault {
                offset: start,
                why: format!("the attachment {name:?} does not match its CRC"),
                lost: None,
                messages_lost: false,
            }),
            None => Err(Fault {
                offset: start,
                why: "an attachment record is malformed".into(),
                lost: None,
                messages_lost: false,
            }),
        }
    }

    /// Where the chunk at `start` stands in the chunk index, when the file has one. Entries are
    /// matched by their length and either their offset or their time span (a dropped chunk
    /// shifts every later offset; a damaged header changes the span): the next entry is in order; a later one means the entries between are
    /// missing (damage that lost their messages, after which this chunk is read); none from
    /// the next on means a chunk repeated or moved ahead of its place, skipped (its messages
    /// were read, or are reported lost, at its place in the index).
    fn place(&mut self, start: u64, body: &[u8]) -> Result<(), Fault> {
        let Some(index) = &self.index else {
            return Ok(());
        };
        let (t0, t1, length) = (u64_at(body, 0), u64_at(body, 8), body.len() as u64 + 9);
        // At its place, or with its span elsewhere (the header's times are outside the CRC:
        // a chunk at its place whose content passes its CRC is read).
        let matches = |e: &ChunkEntry| {
            e.length == length
                && (e.offset == start || (Some(e.start_ns) == t0 && Some(e.end_ns) == t1))
        };
        let next = self.next_chunk;
        match (next..index.len()).find(|&k| matches(&index[k])) {
            Some(k) if k == next => {
                self.next_chunk += 1;
                Ok(())
            }
            Some(k) => {
                let (from, to) = (&index[next], &index[k]);
                self.held.push(Fault {
                    offset: start,
                    why: format!(
                        "{} chunk(s) the index lists before this one (from byte {}) are missing or out of order",
                        k - next,
                        from.offset
                    ),
                    lost: Some((ns_to_s(from.start_ns), ns_to_s(to.start_ns))),
                    messages_lost: true,
                });
                self.next_chunk = k + 1;
                Ok(())
            }
            None if index.get(next).is_some_and(|e| e.offset == start) => {
                // At its place, but not the chunk the index put there: a damaged header.
                let e = &index[next];
                let lost = Some((ns_to_s(e.start_ns), ns_to_s(e.end_ns)));
                self.next_chunk += 1;
                Err(Fault {
                    offset: start,
                    why: "a chunk's header disagrees with the chunk index".into(),
                    lost,
                    messages_lost: true,
                })
            }
            None => Err(Fault {
                offset: start,
                why: match (t0, t1) {
                    (Some(a), Some(b)) => format!(
                        "a chunk (t = {} … {} s) that the index does not list here: repeated, or out of order; skipped",
                        crate::model::scene::num(ns_to_s(a)),
                        crate::model::scene::num(ns_to_s(b))
                    ),
                    _ => "a chunk that the index does not list here; skipped".into(),
                },
                lost: None,
                messages_lost: false,
            }),
        }
    }

    /// At the footer: the chunks the index lists after the last one read, if any, are lost.
    fn missing_at_end(&self, start: u64) -> Option<Fault> {
        let index = self.index.as_ref()?;
        let (first, last) = (index.get(self.next_chunk)?, index.last()?);
        Some(Fault {
            offset: start,
            why: format!(
                "{} chunk(s) the index lists (from byte {}) are missing before the footer",
                index.len() - self.next_chunk,
                first.offset
            ),
            lost: Some((ns_to_s(first.start_ns), ns_to_s(last.end_ns))),
            messages_lost: true,
        })
    }

    /// Decompress a chunk, check its CRC, and queue its messages.
    fn chunk(&mut self, start: u64, body: &[u8]) -> Result<(), Fault> {
        self.place(start, body)?;
        let fault = |(why, span): (String, Option<(f64, f64)>)| Fault {
            offset: start,
            why,
            lost: span.or(Some((self.last_time, f64::INFINITY))),
            messages_lost: true,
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
            messages_lost: true,
        }
    }

    /// After a record whose length is impossible: search the bytes after `start` for the next
    /// chunk whose CRC holds, and stand there.
    fn resync(&mut self, start: u64, why: String) -> Fault {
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
                    // The chunks skipped are this damage's: the index goes on from here, so
                    // they are not reported a second time as missing.
                    if let Some(index) = &self.index {
                        self.next_chunk = index.partition_point(|c| c.offset < at);
                    }
                    return Fault {
                        offset: start,
                        why: format!("{why}; reading resumed at byte {at}"),
                        lost: self.lost_from_here(next_t0),
                        messages_lost: true,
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
            messages_lost: true,
        }
    }

    /// True when a chunk record starting at `at` reads whole with its CRC holding.
    fn chunk_is_whole(&mut self, at: u64) -> bool {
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

    /// Why a `/stats` record cannot be this run's (`schemas/stats.md`), if it cannot: its
    /// time is its log time and the cycles count up by one; every rate, pressure and energy
    /// is finite, and those that cannot be negative are not.
    fn stats_fault(&self, v: &super::cycle::CycleRecord, log_time: u64) -> Option<String> {
        if super::writer::to_ns(v.time) != log_time || !v.time.is_finite() {
            return Some(format!(
                "cycle {} ends at t = {} s, logged at {log_time} ns",
                v.cycle,
                crate::model::scene::num(v.time)
            ));
        }
        if let Some(c) = self.last_cycle {
            if v.cycle != c.wrapping_add(1) {
                return Some(format!("cycle {} follows cycle {c}", v.cycle));
            }
        }
        let fields = [
            ("pressure_lid", v.pressure_lid, true),
            ("pressure_piston", v.pressure_piston, true),
            ("rate_lid", v.rate_lid, true),
            ("rate_piston", v.rate_piston, true),
            ("kinetic_energy", v.kinetic_energy, true),
            ("energy_injected", v.energy_injected, false),
            ("energy_dissipated", v.energy_dissipated, true),
        ];
        fields
            .iter()
            .find(|(_, x, positive)| !x.is_finite() || (*positive && *x < 0.0))
            .map(|(name, x, _)| {
                format!(
                    "cycle {}: {name} = {}",
                    v.cycle,
                    crate::model::scene::num(*x)
                )
            })
    }

    /// Damage whose lost span has no known end, when reading goes on after it: the span ends
    /// at the next message read (issue 32, row 13: "lost everything after" for a chunk in the
    /// middle, when every chunk after it was read). Reads ahead, holding any damage it meets.
    fn settle(&mut self, mut f: Fault) -> Fault {
        if f.messages_lost {
            self.last_cycle = None; // the cycles go on after a gap
        }
        let Some((from, to)) = f.lost else {
            return f;
        };
        if to.is_finite() {
            return f;
        }
        while self.pending.is_empty() && !self.done {
            if let Err(g) = self.advance() {
                self.held.push(g);
            }
        }
        if let Some(m) = self.pending.front() {
            f.lost = Some((from, ns_to_s(m.log_time).max(from)));
        }
        f
    }

    fn damaged(&self, f: Fault) -> RecordError {
        RecordError::Damaged {
            path: self.path.clone(),
            offset: f.offset.min(self.size),
            size: self.size,
            messages: self.messages,
            why: f.why,
            lost: f.lost,
            messages_lost: f.messages_lost,
        }
    }

    /// The next message, decoded; `None` at the end. Damage is an `Err`, after which the
    /// reader goes on with the next intact chunk (callers that need every event up to some
    /// time stop at the first `Err`; see [`Reader`]).
    pub fn next_item(&mut self) -> Option<Result<Item, RecordError>> {
        loop {
            if !self.held.is_empty() {
                let f = self.held.remove(0);
                let f = self.settle(f);
                return Some(Err(self.damaged(f)));
            }
            let m = match self.pending.pop_front() {
                Some(m) => m,
                None if self.done => return None,
                None => match self.advance() {
                    Ok(()) => continue,
                    // Damage held while reading this record lies before it in the file.
                    Err(f) if !self.held.is_empty() => {
                        self.held.push(f);
                        continue;
                    }
                    Err(f) => {
                        let f = self.settle(f);
                        return Some(Err(self.damaged(f)));
                    }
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
                "/checkpoint" if binary => {
                    schema::decode_checkpoint(&m.data).map(|c| Item::Checkpoint(Box::new(c)))
                }
                "/stats" => match serde_json::from_slice::<super::cycle::CycleRecord>(&m.data) {
                    Ok(v) => match self.stats_fault(&v, m.log_time) {
                        None => {
                            self.last_cycle = Some(v.cycle);
                            Ok(Item::Stats(v, m.log_time))
                        }
                        Some(why) => Err(schema::CodecError::Decode { what: "stats", why }),
                    },
                    Err(e) => Err(schema::CodecError::Decode {
                        what: "stats",
                        why: e.to_string(),
                    }),
                },
                _ => continue, // unknown channels are skipped: files may gain channels
            };
            self.last_time = ns_to_s(m.log_time);
            // A batch's messages reach its last collision (what a lost span starts after).
            if let Ok(Item::Collisions(b)) = &item {
                if let Some(&t) = b.time.last().filter(|t| t.is_finite()) {
                    self.last_time = self.last_time.max(t);
                }
            }
            return Some(item.map_err(|e| {
                self.damaged(Fault {
                    offset: self.offset,
                    why: format!("a message that passed its chunk's CRC does not decode: {e}"),
                    lost: None,
                    messages_lost: true,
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
        // The chunk is intact, only in a compression this reader does not decode (LZ4 from
        // other MCAP writers): say so, rather than calling it damage of unknown kind.
        other => {
            return Err(bad(format!(
                "unsupported compression {other:?} (vibrobox reads zstd and uncompressed chunks; rewrite the file with zstd, e.g. `mcap convert --compression zstd`)"
            )))
        }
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

/// The bytes of the summary section, from `from` to the footer at `footer`.
fn summary_bytes(path: &Path, from: u64, footer: u64) -> Option<Vec<u8>> {
    if from >= footer || footer - from > RECORD_LIMIT {
        return None;
    }
    let mut f = std::fs::File::open(path).ok()?;
    f.seek(SeekFrom::Start(from)).ok()?;
    let mut bytes = vec![0u8; (footer - from) as usize];
    f.read_exact(&mut bytes).ok()?;
    Some(bytes)
}

/// One entry of the MCAP chunk index: a chunk's time span, where it starts, and the channels
/// it holds messages of.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkEntry {
    pub start_ns: u64,
    pub end_ns: u64,
    pub offset: u64,
    /// The chunk record's length, opcode and length field included.
    pub length: u64,
    pub channels: Vec<u16>,
}

/// The chunk index of a complete file, from its summary section (checked against the
/// footer's CRC), in file order. An error when the file has no footer, no summary, or a
/// summary that does not match its CRC: such a file is read linearly.
pub fn chunk_index(path: &Path) -> Result<Vec<ChunkEntry>, String> {
    let mut f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let size = f.metadata().map_err(|e| e.to_string())?.len();
    const FOOTER: u64 = 1 + 8 + 20 + 8;
    if size < FOOTER + 8 {
        return Err("too short for a footer".into());
    }
    let mut end = [0u8; FOOTER as usize];
    f.seek(SeekFrom::Start(size - FOOTER))
        .and_then(|_| f.read_exact(&mut end))
        .map_err(|e| e.to_string())?;
    if end[0] != OP_FOOTER || u64_at(&end, 1) != Some(20) || &end[29..] != MAGIC {
        return Err("no footer (the file was cut short)".into());
    }
    let summary = u64_at(&end, 9).unwrap_or(0);
    let crc = u32_at(&end, 25).unwrap_or(0);
    if summary == 0 {
        return Err("no summary section".into());
    }
    let footer = size - FOOTER;
    let mut bytes = summary_bytes(path, summary, footer).ok_or("no summary section")?;
    let records_end = bytes.len();
    if crc != 0 {
        bytes.extend_from_slice(&end[..25]);
        if crc32fast::hash(&bytes) != crc {
            return Err("the summary's CRC does not match".into());
        }
    }
    let mut out = Vec::new();
    let mut at = 0usize;
    while at + 9 <= records_end {
        let op = bytes[at];
        let len = u64_at(&bytes, at + 1).ok_or("summary record")? as usize;
        let body = bytes
            .get(at + 9..(at + 9).saturating_add(len).min(records_end))
            .filter(|b| b.len() == len)
            .ok_or("a summary record runs past its section")?;
        if op == OP_CHUNK_INDEX {
            let entry = (|| {
                let start_ns = u64_at(body, 0)?;
                let end_ns = u64_at(body, 8)?;
                let offset = u64_at(body, 16)?;
                let length = u64_at(body, 24)?;
                let map_len = u32_at(body, 32)? as usize;
                let map = body.get(36..36usize.checked_add(map_len)?)?;
                let channels = map.chunks_exact(10).filter_map(|e| u16_at(e, 0)).collect();
                Some(ChunkEntry {
                    start_ns,
                    end_ns,
                    offset,
                    length,
                    channels,
                })
            })()
            .ok_or("a chunk index record is malformed")?;
            out.push(entry);
        }
        at += 9 + len;
    }
    out.sort_by_key(|c| c.offset);
    Ok(out)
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
            Ok(Item::Stats(..)) | Ok(Item::Checkpoint(_)) => {}
        }
    }
    Ok(out)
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
