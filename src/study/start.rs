//! A run that starts from a given configuration (`simulate --start`): the disks' positions and
//! velocities at t = 0 from a CSV table (the columns `vibrobox state --csv` prints) or from a
//! recording at an instant (`RUN.mcap@T`), checked against the scene before the run
//! ([`crate::engine::init::check_state`]).

use crate::math::Vec2;
use crate::record::RecordError;
use std::path::{Path, PathBuf};

/// Why a starting configuration could not be read.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("cannot read the starting state {}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}, line {line}: {why}", path.display())]
    Csv {
        path: PathBuf,
        line: usize,
        why: String,
    },
    #[error("--start {spec}: the time after @ must be a number of seconds ≥ 0, found `{time}`")]
    Time { spec: String, time: String },
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// A starting configuration and where it came from.
#[derive(Debug, Clone)]
pub struct Start {
    pub pos: Vec<Vec2>,
    pub vel: Vec<Vec2>,
    /// The `--start` argument, as given.
    pub source: String,
}

impl Start {
    /// FNV-1a (64 bits, hex) of every position and velocity bit, in disk order: what `/run`
    /// records, so that a file says which configuration it started from.
    pub fn fnv1a(&self) -> String {
        let bytes: Vec<u8> = self
            .pos
            .iter()
            .zip(&self.vel)
            .flat_map(|(p, v)| [p.x, p.y, v.x, v.y])
            .flat_map(|c| c.to_bits().to_le_bytes())
            .collect();
        format!("{:016x}", crate::hash::fnv1a(&bytes))
    }
}

/// Read `spec`: `RUN.mcap@T` (every disk at T s, rebuilt from the recording as `vibrobox
/// state --at T` does) or a CSV file with the header `id,x,y,vx,vy` and one row per disk, ids
/// 0 to N − 1 each once, in any order (SI units; y from the piston's highest position).
pub fn read_start(spec: &str) -> Result<Start, StartError> {
    if let Some((file, time)) = spec.rsplit_once('@').filter(|(f, _)| f.ends_with(".mcap")) {
        let t: f64 = time
            .trim()
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite() && *t >= 0.0)
            .ok_or_else(|| StartError::Time {
                spec: spec.into(),
                time: time.into(),
            })?;
        let (state, _) = crate::record::state_at(Path::new(file), t)?;
        let (pos, vel) = (0..state.len()).map(|i| state.wrapped_at(i, t)).unzip();
        return Ok(Start {
            pos,
            vel,
            source: spec.into(),
        });
    }
    let path = PathBuf::from(spec);
    let text = std::fs::read_to_string(&path).map_err(|source| StartError::Read {
        path: path.clone(),
        source,
    })?;
    let bad = |line: usize, why: String| StartError::Csv {
        path: path.clone(),
        line,
        why,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h.split(',').map(str::trim).eq(["id", "x", "y", "vx", "vy"]) => {}
        Some((k, h)) => {
            return Err(bad(
                k + 1,
                format!("expected the header `id,x,y,vx,vy` (as `vibrobox state --csv` prints), found `{h}`"),
            ))
        }
        None => return Err(bad(1, "the file is empty".into())),
    }
    let mut rows: Vec<(usize, usize, Vec2, Vec2)> = Vec::new();
    for (k, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != 5 {
            return Err(bad(
                k + 1,
                format!(
                    "expected 5 comma-separated values id,x,y,vx,vy, found {}",
                    f.len()
                ),
            ));
        }
        let id: usize = f[0].parse().map_err(|_| {
            bad(
                k + 1,
                format!("the id `{}` is not a whole number ≥ 0", f[0]),
            )
        })?;
        let mut v = [0.0; 4];
        for (c, (name, s)) in ["x", "y", "vx", "vy"].iter().zip(&f[1..]).enumerate() {
            v[c] = s
                .parse()
                .map_err(|_| bad(k + 1, format!("{name} = `{s}` is not a number")))?;
        }
        rows.push((id, k + 1, Vec2::new(v[0], v[1]), Vec2::new(v[2], v[3])));
    }
    let n = rows.len();
    let mut slot: Vec<Option<(Vec2, Vec2)>> = vec![None; n];
    for &(id, line, p, v) in &rows {
        if id >= n {
            return Err(bad(
                line,
                format!(
                    "id {id}: the {n} rows must have the ids 0 to {}",
                    n.saturating_sub(1)
                ),
            ));
        }
        if slot[id].replace((p, v)).is_some() {
            return Err(bad(line, format!("id {id} appears twice")));
        }
    }
    let (pos, vel) = slot.into_iter().map(|s| s.expect("every id once")).unzip();
    Ok(Start {
        pos,
        vel,
        source: spec.into(),
    })
}
