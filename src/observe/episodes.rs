//! Contact episodes with the piston, beside its bounces (issue 29, item 5). A disk carried by
//! the accelerating piston bounces ever lower and ever faster, infinitely often in finite time
//! with a constant r (the inelastic collapse of a ball on a plate); a collapse guard turns the
//! sequence into finitely many bounces, more as the guard shrinks. So the piston's bounce
//! rate C_low has no rigid limit where the piston carries disks, while the number of times a
//! disk comes to the piston does: a soft-contact (DEM) model counts one contact there, not
//! the bounces. An **episode** is a maximal run of consecutive piston impacts of one disk with
//! no other collision of that disk (with a disk or the lid) in between.
//!
//! What it cannot separate: a disk that leaves the piston and is caught again without touching
//! anything else (in free flight the piston overtakes it) continues its episode; at the
//! densities where this matters the disk meets another first.

use crate::math::Real;
use crate::model::event::{Collision, CollisionKind, WALL};
use crate::sink::{Flow, Sink};

/// Counts piston bounces and episodes after the transient (an episode begun in the transient
/// and continued after it is not counted).
#[derive(Debug, Clone)]
pub struct PistonEpisodes {
    skip: Real,
    on_piston: Vec<bool>,
    /// Piston impacts, and episodes begun, after `skip`.
    pub bounces: u64,
    pub episodes: u64,
    /// The longest episode after `skip`, in bounces, and the bounces of the episode under way
    /// for each disk.
    pub longest: u64,
    run: Vec<u64>,
}

impl PistonEpisodes {
    /// For `count` disks, counting from time `skip` (s).
    pub fn new(count: usize, skip: Real) -> PistonEpisodes {
        PistonEpisodes {
            skip,
            on_piston: vec![false; count],
            bounces: 0,
            episodes: 0,
            longest: 0,
            run: vec![0; count],
        }
    }

    fn leave(&mut self, i: usize) {
        if let Some(f) = self.on_piston.get_mut(i) {
            *f = false;
            self.run[i] = 0;
        }
    }
}

impl Sink for PistonEpisodes {
    fn collision(&mut self, c: &Collision) -> Flow {
        let i = c.i as usize;
        if i >= self.on_piston.len() {
            return Flow::Continue;
        }
        match c.kind {
            CollisionKind::Piston => {
                let counted = c.time >= self.skip;
                if !self.on_piston[i] {
                    self.on_piston[i] = true;
                    self.run[i] = 0;
                    if counted {
                        self.episodes += 1;
                    }
                }
                self.run[i] += 1;
                if counted {
                    self.bounces += 1;
                    self.longest = self.longest.max(self.run[i]);
                }
            }
            _ => {
                self.leave(i);
                if c.j != WALL {
                    self.leave(c.j as usize);
                }
            }
        }
        Flow::Continue
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hit(time: Real, kind: CollisionKind, i: u32, j: u32) -> Collision {
        Collision {
            time,
            kind,
            i,
            j,
            ..Default::default()
        }
    }

    /// A known stream: disk 0 bounces three times on the piston, meets disk 1, bounces twice;
    /// disk 1 bounces once, hits the lid, bounces once; one bounce of disk 2 in the transient
    /// begins an episode that its later bounce continues (not counted). 8 bounces after the
    /// transient, 4 episodes, the longest 3.
    #[test]
    fn episodes_are_runs_of_piston_impacts_between_other_collisions() {
        use CollisionKind::{Disk, Lid, Piston};
        let mut e = PistonEpisodes::new(3, 1.0);
        let stream = [
            hit(0.5, Piston, 2, WALL),
            hit(1.0, Piston, 0, WALL),
            hit(1.1, Piston, 0, WALL),
            hit(1.2, Piston, 1, WALL),
            hit(1.3, Piston, 0, WALL),
            hit(1.4, Disk, 0, 1),
            hit(1.5, Piston, 0, WALL),
            hit(1.6, Piston, 0, WALL),
            hit(1.7, Lid, 1, WALL),
            hit(1.8, Piston, 1, WALL),
            hit(1.9, Piston, 2, WALL),
        ];
        for c in &stream {
            e.collision(c);
        }
        assert_eq!((e.bounces, e.episodes, e.longest), (8, 4, 3));
    }
}
