//! A live run to Rerun: a [`Sink`] on the engine's event stream that keeps a mirror of every
//! disk (position and velocity at its last event, from the collision events themselves) and
//! hands it to the [`Streamer`] before each event, so a live run shows the same frames as the
//! replay of its recording. Per-cycle statistics are accumulated exactly as the recorder
//! writes them to `/stats`.

use crate::error::ViewError;
use crate::stream::Streamer;
use std::sync::atomic::{AtomicBool, Ordering};
use vibrobox::model::event::{Collision, CollisionKind, Sample, WALL};
use vibrobox::model::state::{Disk, State};
use vibrobox::observe::{CycleRecord, CycleStats};
use vibrobox::sink::{Flow, Sink, SinkError};

/// Per-cycle accumulators, closed at the sample on each cycle boundary (the recorder's rule).
struct CycleAccumulator {
    block: f64,
    width: f64,
    cycle: u64,
    acc: CycleStats,
}

impl CycleAccumulator {
    fn close(&mut self, end: f64) -> CycleRecord {
        let record = self.acc.record(self.cycle, end, self.width, self.block);
        self.acc = CycleStats::default();
        self.cycle += 1;
        record
    }
}

/// The live sink.
pub struct LiveSink<'a> {
    streamer: &'a mut Streamer,
    mirror: Option<State>,
    cycles: CycleAccumulator,
    stop: &'a AtomicBool,
    /// The first streaming error; the run stops on it, and [`Sink::end`] reports it.
    error: Option<ViewError>,
    pub collisions: u64,
    pub end: f64,
}

impl<'a> LiveSink<'a> {
    pub fn new(streamer: &'a mut Streamer, block: f64, stop: &'a AtomicBool) -> LiveSink<'a> {
        let width = streamer.spec().geometry.width;
        LiveSink {
            streamer,
            mirror: None,
            cycles: CycleAccumulator {
                block,
                width,
                cycle: 0,
                acc: CycleStats::default(),
            },
            stop,
            error: None,
            collisions: 0,
            end: 0.0,
        }
    }

    fn check(&mut self, r: Result<(), ViewError>) -> Flow {
        match r {
            Ok(()) if self.stop.load(Ordering::Relaxed) => Flow::Stop,
            Ok(()) => Flow::Continue,
            Err(e) => {
                if self.error.is_none() {
                    self.error = Some(e);
                }
                Flow::Stop
            }
        }
    }
}

impl Sink for LiveSink<'_> {
    fn collision(&mut self, c: &Collision) -> Flow {
        let Some(mirror) = self.mirror.as_mut() else {
            return Flow::Continue; // the engine samples t = 0 before any collision
        };
        let r = self.streamer.before(c.time, mirror);
        if r.is_err() {
            return self.check(r);
        }
        let geometry = mirror.geometry;
        mirror.disks[c.i as usize] = Disk {
            pos: c.pos_i,
            vel: c.vel_i,
            t: c.time,
        };
        if c.kind == CollisionKind::Disk && c.j != WALL {
            mirror.disks[c.j as usize] = Disk {
                pos: c.pos_j,
                vel: c.vel_j,
                t: c.time,
            };
        }
        self.cycles.acc.add(c, &geometry);
        self.streamer.collision(c);
        self.collisions += 1;
        self.end = c.time;
        if self.collisions & 0xfff == 0 {
            return self.check(Ok(()));
        }
        Flow::Continue
    }

    fn sample(&mut self, s: &Sample) -> Flow {
        if let Some(m) = &self.mirror {
            if let Err(e) = self.streamer.before(s.time, m) {
                return self.check(Err(e));
            }
        }
        // Every disk is synchronised at a sample.
        match &mut self.mirror {
            Some(m) => m.disks.clone_from(&s.state.disks),
            None => self.mirror = Some(s.state.clone()),
        }
        self.end = s.time;
        let b = (s.time / self.cycles.block + 1e-9).floor() as u64;
        while self.cycles.cycle < b {
            let end = (self.cycles.cycle + 1) as f64 * self.cycles.block;
            let row = self.cycles.close(end);
            if let Err(e) = self.streamer.cycle(row) {
                return self.check(Err(e));
            }
        }
        self.cycles.acc.add_sample(s);
        self.check(Ok(()))
    }

    fn end(&mut self, s: &Sample) -> Result<(), SinkError> {
        let r = match &self.mirror {
            Some(m) => self.streamer.before(s.time, m),
            None => Ok(()),
        };
        if r.is_ok() {
            self.mirror = Some(s.state.clone());
            self.end = s.time;
            let r = self
                .streamer
                .finish(s.time, self.mirror.as_ref().expect("set above"));
            self.check(r);
        } else {
            self.check(r);
        }
        match self.error.take() {
            Some(e) => Err(SinkError::new(e)),
            None => Ok(()),
        }
    }
}
