//! The push-model consumer interface (after ripgrep's `Sink`): defaulted methods, an early-stop
//! return, a no-op sink, fan-out, and a digest sink for determinism tests.

use crate::model::event::{Collision, Sample};
use crate::model::state::Checkpoint;
use std::sync::Arc;

/// Why a sink failed (a recorder that could not write, a viewer that lost its connection):
/// the sink's own typed error, kept whole with its source chain. Cheap to clone, so that a
/// sink can report the same failure at [`Sink::end`] and again when its owner asks.
#[derive(Debug, Clone, thiserror::Error)]
#[error(transparent)]
pub struct SinkError(Arc<dyn std::error::Error + Send + Sync + 'static>);

impl SinkError {
    /// Wrap a sink's error.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        SinkError(Arc::new(e))
    }

    /// The sink's own error, to downcast to its type.
    pub fn inner(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.0
    }
}

/// Whether the producer should go on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

/// A consumer of the event stream. Every method has a default, so a sink implements only what
/// it needs.
pub trait Sink {
    /// A physical collision.
    #[inline]
    fn collision(&mut self, _c: &Collision) -> Flow {
        Flow::Continue
    }
    /// A state sample (all disks synchronised at `s.time`).
    #[inline]
    fn sample(&mut self, _s: &Sample) -> Flow {
        Flow::Continue
    }
    /// The end of the run, with the final state. A sink that failed during the run (and
    /// stopped it with [`Flow::Stop`]) reports why here; the hot [`Sink::collision`] path keeps
    /// its plain [`Flow`].
    #[inline]
    fn end(&mut self, _s: &Sample) -> Result<(), SinkError> {
        Ok(())
    }
    /// A probe: the exact state at an instant a consumer asked for (replays only). Unlike a
    /// sample, the disks are *not* synchronised: read them with `State::wrapped_at(i, time)`
    /// and `State::kinetic_energy_at(time)`.
    #[inline]
    fn probe(&mut self, _s: &Sample) {}
    /// The engine's checkpoint at the end of a run, before its final synchronisation (just
    /// before [`Sink::end`]): what a recorder stores so that the run can be continued. A sink
    /// that wraps another must hand it on.
    #[inline]
    fn checkpoint(&mut self, _c: &Checkpoint) -> Result<(), SinkError> {
        Ok(())
    }
}

impl Sink for () {}

/// Every collision of a run, kept in order (for tests and short runs: 80 bytes a collision).
impl Sink for Vec<Collision> {
    fn collision(&mut self, c: &Collision) -> Flow {
        self.push(*c);
        Flow::Continue
    }
}

impl<S: Sink + ?Sized> Sink for &mut S {
    #[inline]
    fn collision(&mut self, c: &Collision) -> Flow {
        (**self).collision(c)
    }
    #[inline]
    fn sample(&mut self, s: &Sample) -> Flow {
        (**self).sample(s)
    }
    fn end(&mut self, s: &Sample) -> Result<(), SinkError> {
        (**self).end(s)
    }
    fn probe(&mut self, s: &Sample) {
        (**self).probe(s)
    }
    fn checkpoint(&mut self, c: &Checkpoint) -> Result<(), SinkError> {
        (**self).checkpoint(c)
    }
}

impl<S: Sink + ?Sized> Sink for Box<S> {
    #[inline]
    fn collision(&mut self, c: &Collision) -> Flow {
        (**self).collision(c)
    }
    #[inline]
    fn sample(&mut self, s: &Sample) -> Flow {
        (**self).sample(s)
    }
    fn end(&mut self, s: &Sample) -> Result<(), SinkError> {
        (**self).end(s)
    }
    fn probe(&mut self, s: &Sample) {
        (**self).probe(s)
    }
    fn checkpoint(&mut self, c: &Checkpoint) -> Result<(), SinkError> {
        (**self).checkpoint(c)
    }
}

/// Two sinks fed the same stream; stops when either asks to.
pub struct Fanout<A, B>(pub A, pub B);

impl<A: Sink, B: Sink> Sink for Fanout<A, B> {
    #[inline(always)]
    fn collision(&mut self, c: &Collision) -> Flow {
        let a = self.0.collision(c);
        let b = self.1.collision(c);
        if a == Flow::Stop || b == Flow::Stop {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
    #[inline]
    fn sample(&mut self, s: &Sample) -> Flow {
        let a = self.0.sample(s);
        let b = self.1.sample(s);
        if a == Flow::Stop || b == Flow::Stop {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
    /// Both sinks see the end; the first error is reported.
    fn end(&mut self, s: &Sample) -> Result<(), SinkError> {
        let a = self.0.end(s);
        let b = self.1.end(s);
        a.and(b)
    }
    fn probe(&mut self, s: &Sample) {
        self.0.probe(s);
        self.1.probe(s);
    }
    /// Both sinks see the checkpoint; the first error is reported.
    fn checkpoint(&mut self, c: &Checkpoint) -> Result<(), SinkError> {
        let a = self.0.checkpoint(c);
        let b = self.1.checkpoint(c);
        a.and(b)
    }
}

/// A sink whose accumulators merge (issue 30, item 1): a run's stream cut into consecutive
/// parts at instants the sink allows ([`Merge::cut`]), each part fed to a sink of its own and
/// the sinks merged in order, leaves the sink that saw the whole stream, bit for bit. So an
/// analysis can split a recording at its keyframes and run the parts on every core
/// ([`crate::record::parts`]).
pub trait Merge: Sink + Sized {
    /// The earliest instant at or after `t` at which the stream may be cut (the events before
    /// it go to one part, the rest to the next), or `None` if there is none near `t`. A sink whose
    /// sums are exact may be cut anywhere ([`crate::math::ExactSum`]); one whose accumulators
    /// are per block, summed in floating point event by event (the observer's cycles), only
    /// between blocks, so that each block sees its events in the sequential order.
    fn cut(&self, t: f64) -> Option<f64>;

    /// Append `later`, the sink of the part that follows this one's.
    fn merge(&mut self, later: Self);
}

/// The no-op sink merges trivially, at any instant.
impl Merge for () {
    fn cut(&self, t: f64) -> Option<f64> {
        Some(t)
    }

    fn merge(&mut self, _later: ()) {}
}

impl<A: Merge, B: Merge> Merge for Fanout<A, B> {
    /// The first instant at or after `t` where both may be cut.
    fn cut(&self, t: f64) -> Option<f64> {
        let mut at = t;
        for _ in 0..16 {
            let a = self.0.cut(at)?;
            let b = self.1.cut(a)?;
            if b == a {
                return Some(a);
            }
            at = b;
        }
        None
    }

    fn merge(&mut self, later: Self) {
        self.0.merge(later.0);
        self.1.merge(later.1);
    }
}

/// FNV-1a digest of every bit of every collision and sample: two runs are identical exactly
/// when their digests are (up to a 2⁻⁶⁴ accident).
#[derive(Debug, Clone)]
pub struct Digest {
    pub hash: u64,
    pub collisions: u64,
    pub samples: u64,
}

impl Default for Digest {
    fn default() -> Self {
        Digest {
            hash: crate::hash::OFFSET,
            collisions: 0,
            samples: 0,
        }
    }
}

impl Digest {
    /// FNV-1a's constants ([`crate::hash`]) over 64-bit words, not bytes, with an xor-shift
    /// after each multiply so that high bits reach low ones: 8× fewer steps than bytes.
    #[inline]
    fn eat(&mut self, x: u64) {
        self.hash ^= x;
        self.hash = self.hash.wrapping_mul(crate::hash::PRIME);
        self.hash ^= self.hash >> 29;
    }
}

impl Sink for Digest {
    fn collision(&mut self, c: &Collision) -> Flow {
        self.collisions += 1;
        self.eat(c.index);
        self.eat(c.time.to_bits());
        self.eat(c.kind as u64);
        self.eat(((c.i as u64) << 32) | c.j as u64);
        for v in [c.pos_i, c.vel_i, c.pos_j, c.vel_j, c.impulse] {
            self.eat(v.x.to_bits());
            self.eat(v.y.to_bits());
        }
        self.eat(c.restitution.to_bits());
        self.eat(c.delta_ke.to_bits());
        Flow::Continue
    }
    fn sample(&mut self, s: &Sample) -> Flow {
        self.samples += 1;
        self.eat(s.time.to_bits());
        for d in &s.state.disks {
            for x in [d.pos.x, d.pos.y, d.vel.x, d.vel.y, d.t] {
                self.eat(x.to_bits());
            }
        }
        Flow::Continue
    }
}

/// An optional sink: `None` consumes nothing.
impl<S: Sink> Sink for Option<S> {
    #[inline(always)]
    fn collision(&mut self, c: &Collision) -> Flow {
        match self {
            Some(s) => s.collision(c),
            None => Flow::Continue,
        }
    }
    #[inline]
    fn sample(&mut self, s: &Sample) -> Flow {
        match self {
            Some(k) => k.sample(s),
            None => Flow::Continue,
        }
    }
    fn end(&mut self, s: &Sample) -> Result<(), SinkError> {
        match self {
            Some(k) => k.end(s),
            None => Ok(()),
        }
    }
    fn probe(&mut self, s: &Sample) {
        if let Some(k) = self {
            k.probe(s)
        }
    }
    fn checkpoint(&mut self, c: &Checkpoint) -> Result<(), SinkError> {
        match self {
            Some(k) => k.checkpoint(c),
            None => Ok(()),
        }
    }
}
