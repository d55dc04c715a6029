//! Per-cycle statistics: the accumulators of one block of time ([`CycleStats`]), shared by the
//! recorder, the observer and the viewer's live mode, and the record of one closed cycle
//! ([`CycleRecord`]), the message of a recording's `/stats` channel (`schemas/stats.md`).
//!
//! They live in `record` because `/stats` is part of the file format: the recorder writes them
//! and the reader decodes them, and `observe` (above `record`) re-exports them. (They sat in
//! `observe` until 2026-12-24, the one arrow that ran up the layers.)

use crate::math::Real;
use crate::model::event::{Collision, CollisionKind, Sample};
use crate::model::state::Geometry;
use serde::{Deserialize, Serialize};

/// JSON has no NaN: serde_json writes NaN (an error estimate from fewer than two blocks, a
/// quantity a snapshots-only recording cannot give) as `null`. These read `null` back as NaN,
/// so a result written by vibrobox always reads back.
pub mod nan {
    use serde::{Deserialize, Deserializer};

    pub fn scalar<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }

    pub fn vec<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?
            .into_iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect())
    }
}

/// Accumulators for one block of time (a drive cycle, or a sample interval in periodic boxes).
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct CycleStats {
    /// Block number (cycle index for vibrated boxes).
    pub cycle: u64,
    /// Momentum received by the lid (kg·m/s).
    pub lid_momentum: Real,
    /// Momentum given by the piston (kg·m/s).
    pub piston_momentum: Real,
    pub lid_hits: u64,
    pub piston_hits: u64,
    pub disk_collisions: u64,
    /// Σ r_ij·Δp_i over disk–disk collisions (kg·m²/s), for the virial pressure.
    pub virial: Real,
    pub energy_injected: Real,
    pub energy_dissipated: Real,
    /// Sum over the block's samples of the total kinetic energy of all disks (J); divided by
    /// `samples`, the mean total kinetic energy, and by the number of disks too, the temperature.
    pub kinetic_energy_sum: Real,
    /// Samples accounted in `kinetic_energy_sum`.
    pub samples: u64,
}

impl CycleStats {
    /// Account one collision: wall momenta and hits, disk–disk count and virial, energies.
    #[inline]
    pub fn add(&mut self, c: &Collision, geometry: &Geometry) {
        match c.kind {
            CollisionKind::Disk => self.add_disk(c, geometry.separation(c.pos_i, c.pos_j)),
            CollisionKind::Lid => {
                self.lid_hits += 1;
                self.lid_momentum -= c.impulse.y;
                self.energy_dissipated -= c.delta_ke;
            }
            CollisionKind::Piston => {
                self.piston_hits += 1;
                self.piston_momentum += c.impulse.y;
                self.energy_injected += c.delta_ke;
            }
        }
    }

    /// [`CycleStats::add`] for a disk–disk collision whose separation `d` =
    /// `geometry.separation(c.pos_i, c.pos_j)` the caller has already computed (the observer
    /// needs it for the overlap too).
    #[inline(always)]
    pub fn add_disk(&mut self, c: &Collision, d: crate::math::Vec2) {
        self.disk_collisions += 1;
        self.energy_dissipated -= c.delta_ke;
        self.virial += d.dot(&c.impulse);
    }

    /// Account one sample: its total kinetic energy (J).
    #[inline]
    pub fn add_sample(&mut self, s: &Sample) {
        self.kinetic_energy_sum += s.kinetic_energy();
        self.samples += 1;
    }

    /// The record of the closed block `cycle`, ending at `end_time` (s), of length `duration`
    /// (s; the drive period, or the sample interval in periodic boxes), in a box of width
    /// `width` (m). The one place a `/stats` message is computed.
    pub fn record(&self, cycle: u64, end_time: Real, width: Real, duration: Real) -> CycleRecord {
        CycleRecord {
            cycle,
            time: end_time,
            pressure_lid: self.lid_momentum / (duration * width),
            pressure_piston: self.piston_momentum / (duration * width),
            rate_lid: self.lid_hits as Real / duration,
            rate_piston: self.piston_hits as Real / duration,
            disk_collisions: self.disk_collisions,
            kinetic_energy: if self.samples > 0 {
                self.kinetic_energy_sum / self.samples as Real
            } else {
                0.0
            },
            energy_injected: self.energy_injected,
            energy_dissipated: self.energy_dissipated,
        }
    }
}

/// One closed drive cycle (periodic boxes: one sample interval): a message of the `/stats`
/// channel, JSON schema `vibrobox.CycleStats` version 1 (`schemas/stats.md`). The fields, their
/// order and names are the file format: serialised with `serde_json`, they give the recorded
/// bytes. Quantities cover that cycle only. Built by [`CycleStats::record`]; read back by
/// [`crate::record::reader`] (`Item::Stats`).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct CycleRecord {
    /// Cycle number.
    pub cycle: u64,
    /// End of the cycle (s).
    #[serde(deserialize_with = "crate::record::cycle::nan::scalar")]
    pub time: Real,
    /// Momentum received by the lid / (cycle time · L) (N/m).
    #[serde(deserialize_with = "crate::record::cycle::nan::scalar")]
    pub pressure_lid: Real,
    /// Momentum given by the piston / (cycle time · L) (N/m).
    #[serde(deserialize_with = "crate::record::cycle::nan::scalar")]
    pub pressure_piston: Real,
    /// Lid hits / cycle time (1/s).
    #[serde(deserialize_with = "crate::record::cycle::nan::scalar")]
    pub rate_lid: Real,
    /// Piston hits / cycle time (1/s).
    #[serde(deserialize_with = "crate::record::cycle::nan::scalar")]
    pub rate_piston: Real,
    /// Disk–disk collisions in the cycle.
    pub disk_collisions: u64,
    /// Mean over the cycle's samples of the total kinetic energy of all disks (J); 0 without
    /// samples.
    #[serde(deserialize_with = "crate::record::cycle::nan::scalar")]
    pub kinetic_energy: Real,
    /// Kinetic energy given by the piston in the cycle (J).
    #[serde(deserialize_with = "crate::record::cycle::nan::scalar")]
    pub energy_injected: Real,
    /// Kinetic energy lost in disk–disk and lid collisions in the cycle (J).
    #[serde(deserialize_with = "crate::record::cycle::nan::scalar")]
    pub energy_dissipated: Real,
}

#[cfg(test)]
mod tests {
    use super::{CycleRecord, CycleStats};

    /// The `/stats` JSON text is the file format: fixed values give exactly this text (field
    /// order and names of schemas/stats.md, serde_json's shortest round-trip floats), and it
    /// reads back to the same record.
    #[test]
    fn cycle_record_json_is_pinned_and_round_trips() {
        let r = CycleRecord {
            cycle: 7,
            time: 0.4,
            pressure_lid: 0.3307,
            pressure_piston: 1.0 / 3.0,
            rate_lid: 1250.0,
            rate_piston: 2.5e-7,
            disk_collisions: 123456,
            kinetic_energy: 1e-6,
            energy_injected: 0.0,
            energy_dissipated: -0.125,
        };
        let json = serde_json::to_string(&r).unwrap();
        assert_eq!(
            json,
            r#"{"cycle":7,"time":0.4,"pressure_lid":0.3307,"pressure_piston":0.3333333333333333,"rate_lid":1250.0,"rate_piston":2.5e-7,"disk_collisions":123456,"kinetic_energy":1e-6,"energy_injected":0.0,"energy_dissipated":-0.125}"#
        );
        assert_eq!(serde_json::from_str::<CycleRecord>(&json).unwrap(), r);
        assert_eq!(
            serde_json::from_slice::<CycleRecord>(json.as_bytes()).unwrap(),
            r
        );
    }

    /// `null` (how serde_json writes a NaN) reads back as NaN; a missing field is an error.
    #[test]
    fn cycle_record_reads_null_as_nan_and_needs_every_field() {
        let json = r#"{"cycle":0,"time":0.05,"pressure_lid":null,"pressure_piston":0.0,"rate_lid":0.0,"rate_piston":0.0,"disk_collisions":0,"kinetic_energy":0.0,"energy_injected":0.0,"energy_dissipated":0.0}"#;
        let r = serde_json::from_str::<CycleRecord>(json).unwrap();
        assert!(r.pressure_lid.is_nan() && r.time == 0.05);
        assert!(serde_json::from_str::<CycleRecord>(r#"{"cycle":0,"time":0.05}"#).is_err());
    }

    /// The record divides the block's sums by its length and the box width; the mean kinetic
    /// energy is 0 without samples.
    #[test]
    fn record_of_known_sums() {
        let a = CycleStats {
            lid_momentum: 2.0,
            piston_momentum: 3.0,
            lid_hits: 10,
            piston_hits: 20,
            disk_collisions: 5,
            energy_injected: 0.5,
            energy_dissipated: 0.25,
            kinetic_energy_sum: 6.0,
            samples: 4,
            ..Default::default()
        };
        let r = a.record(3, 0.2, 4.0, 0.05);
        assert_eq!(r.cycle, 3);
        assert_eq!(r.time, 0.2);
        assert_eq!(r.pressure_lid, 2.0 / (0.05 * 4.0));
        assert_eq!(r.pressure_piston, 3.0 / (0.05 * 4.0));
        assert_eq!(r.rate_lid, 10.0 / 0.05);
        assert_eq!(r.rate_piston, 20.0 / 0.05);
        assert_eq!(r.disk_collisions, 5);
        assert_eq!(r.kinetic_energy, 1.5);
        assert_eq!((r.energy_injected, r.energy_dissipated), (0.5, 0.25));
        assert_eq!(
            CycleStats::default()
                .record(0, 0.05, 1.0, 0.05)
                .kinetic_energy,
            0.0
        );
    }
}
