//! The claims of the phase-resolved runs (n = 5, V = 1, 2, 3 m/s): kinetic energy against
//! phase (Fig. 9), against height (Fig. 10), and its hydrodynamic / thermal split (Fig. 11).

use super::claims::{pm, within, Claim};
use super::points::{fit, num, Points, Q};
use crate::observe::profiles::Profile;
use crate::study::sweep::PointResult;

/// The piston's position at `phase` for point `r` (the piston frame of the profiles: its top
/// position is y = 0; every run of the reproduction has the paper's A = 2.5 cm).
pub(super) fn piston_y(r: &PointResult, phase: f64) -> f64 {
    let drive = crate::model::drive::Drive {
        amplitude: 0.025,
        frequency: r.frequency,
    };
    drive.state(phase / r.frequency).0
}

/// "Near the piston": the strips from the piston (at `py`) upward until at least `min_strips`
/// are taken and they hold a share `hold` of the disks. Returns their hydrodynamic / kinetic
/// energy (NaN without energy) and the disks they hold. The hydrodynamic energy is
/// [`Profile::split`]'s unbiased estimator (issue 29, item 1: the per-instant one made a strip
/// of one disk all hydrodynamic).
pub(super) fn near_piston(p: &Profile, py: f64, hold: f64, min_strips: usize) -> (f64, f64) {
    let (hydro, _, _) = p.split();
    let total: f64 = p.density.iter().sum();
    let (mut h, mut k, mut held, mut strips) = (0.0, 0.0, 0.0, 0);
    for (j, &y) in p.y.iter().enumerate() {
        if y + 1e-3 <= py {
            continue;
        }
        if strips >= min_strips && k > 0.0 && held >= hold * total {
            break;
        }
        h += hydro[j];
        k += p.kinetic[j];
        held += p.density[j];
        strips += 1;
    }
    (if k > 0.0 { h / k } else { f64::NAN }, held)
}

/// The cluster's energy per strip: the mean over the strips holding at least half the largest
/// density.
pub(super) fn cluster_energy(kinetic: &[f64], density: &[f64]) -> f64 {
    let dmax = density.iter().cloned().fold(0.0, f64::max);
    let cl: Vec<f64> = density
        .iter()
        .zip(kinetic)
        .filter(|(d, _)| **d >= 0.5 * dmax)
        .map(|(_, e)| *e)
        .collect();
    cl.iter().sum::<f64>() / cl.len().max(1) as f64
}

impl<'a> Points<'a> {
    /// Every phase-resolved claim, in the report's order; none without phase-resolved points.
    pub(super) fn phase_claims(&self, out: &mut Vec<Claim>) {
        if !self.kinetic_claims(out) {
            return;
        }
        self.profile_claims(out);
        // Hydrodynamic share near the piston, V = 3.
        if let Some(c) = self.piston_claim() {
            out.push(c);
        }
    }

    /// Fig. 9: the swing of the kinetic energy over a cycle, the phase of its maximum, and the
    /// collapse of E(φ)/V. False (and no claim) when no point is phase-resolved.
    fn kinetic_claims(&self, out: &mut Vec<Claim>) -> bool {
        let mut swings = Vec::new();
        let mut maxima = Vec::new();
        let mut curves = Vec::new();
        for r in self.profiles {
            let Some(pd) = &r.phase_data else { continue };
            let ke = &pd.kinetic_vs_phase;
            let (mut lo, mut hi, mut at) = (f64::INFINITY, 0.0, 0.0);
            for (k, &e) in ke.iter().enumerate() {
                lo = lo.min(e);
                if e > hi {
                    hi = e;
                    at = pd.phase[k];
                }
            }
            swings.push((r.velocity, hi / lo));
            maxima.push((r.velocity, at));
            curves.push((
                r.velocity,
                ke.iter().map(|e| e / r.velocity).collect::<Vec<f64>>(),
            ));
        }
        if swings.is_empty() {
            return false;
        }
        out.push(Claim {
            figure: "9",
            paper: "The kinetic energy varies by a factor of about six over a cycle for each V (n = 5).",
            measured: swings
                .iter()
                .map(|(v, s)| format!("V = {} m/s: max/min = {}", num(*v), num(*s)))
                .collect::<Vec<_>>()
                .join("; "),
            criterion: "between 4 and 8 for every V",
            holds: Some(swings.iter().all(|(_, s)| (4.0..=8.0).contains(s))),
        });
        out.push(Claim {
            figure: "9",
            paper: "The maximum occurs around φ ≈ 0.3, just after the piston has attained its maximum velocity (φ = 1/4).",
            measured: maxima
                .iter()
                .map(|(v, p)| format!("V = {} m/s: φ_max = {}", num(*v), num(*p)))
                .collect::<Vec<_>>()
                .join("; "),
            criterion: "0.25 ≤ φ_max ≤ 0.4 for every V",
            holds: Some(maxima.iter().all(|(_, p)| (0.25..=0.4).contains(p))),
        });
        // Collapse of E(φ)/V: rms over φ of the relative spread between the V curves.
        let m = curves.iter().map(|c| c.1.len()).min().unwrap_or(0);
        let mut s2 = 0.0;
        for k in 0..m {
            let vals: Vec<f64> = curves.iter().map(|c| c.1[k]).collect();
            let mean = vals.iter().sum::<f64>() / vals.len() as f64;
            let spread = vals.iter().fold(0.0f64, |a, v| a.max((v - mean).abs())) / mean;
            s2 += spread * spread;
        }
        let rms = (s2 / m.max(1) as f64).sqrt();
        let mean_ke: Vec<&PointResult> = self.profiles.iter().collect();
        let t_v = fit(&mean_ke, |r| r.velocity, Q::T);
        out.push(Claim {
            figure: "9 inset",
            paper: "The curves lie on one another if rescaled with V: T(φ) = g(φ)·V.",
            measured: format!(
                "rms over φ of the largest relative deviation of E(φ)/V from the mean over V: {}; cycle-mean T ∝ V^θ with θ = {}",
                num(rms),
                pm(&t_v)
            ),
            criterion: "rms deviation ≤ 0.15 and |θ − 1| ≤ 0.15",
            holds: Some(rms <= 0.15 && within(&t_v, 1.0, 0.15) == Some(true)),
        });
        true
    }

    /// Fig. 11: the hydrodynamic share of the energy next to the piston, at the largest V.
    fn piston_claim(&self) -> Option<Claim> {
        let r = self
            .profiles
            .iter()
            .max_by(|a, b| a.velocity.total_cmp(&b.velocity))?;
        let pd = r.phase_data.as_ref()?;
        // "Near the piston": the strips from the piston upward until they hold 5% of the
        // disks (at least two strips), i.e. the gas the piston acts on.
        let shares: Vec<(f64, f64)> = pd
            .profiles
            .iter()
            .filter(|p| on_panel(p))
            .map(|p| (p.phase, near_piston(p, piston_y(r, p.phase), 0.05, 2).0))
            .collect();
        Some(Claim {
            figure: "11",
            paper: "Near the piston, most of the energy is in the mean motion of the particles, even when the piston is descending (φ = 2/3).",
            measured: format!(
                "hydrodynamic / kinetic energy in the strips next to the piston that hold 5% of the disks, V = {} m/s: {}",
                num(r.velocity),
                shares
                    .iter()
                    .map(|(p, s)| format!("φ = {}: {}", num(*p), num(*s)))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
            criterion: "> 0.5 at every phase",
            holds: Some(shares.iter().all(|(_, s)| *s > 0.5)),
        })
    }

    /// Claims of Sec. 4.3 about the height profiles (Fig. 10), the injection window, and the
    /// thermal cluster at the lid (Fig. 11).
    fn profile_claims(&self, out: &mut Vec<Claim>) {
        let prof = self.phase_resolved();
        if prof.is_empty() {
            return;
        }
        out.push(cold_profile_claim(&prof));
        out.extend(injected_peak_claims(&prof));
        out.push(injection_window_claim(&prof));
        out.push(cluster_arrival_claim(&prof));
        out.push(linear_in_v_claim(&prof));
        out.push(lid_claim(&prof));
    }
}

/// A profile at one of the paper's panel phases ([`super::protocol::PANEL_PHASES`]): Fig. 11's
/// rows are judged there, as the paper draws them.
pub(super) fn on_panel(p: &Profile) -> bool {
    super::protocol::PANEL_PHASES
        .iter()
        .any(|x| (p.phase - x).abs() < 1e-9)
}

/// "unit = a: b; …".
fn list(v: &[(f64, f64)], unit: &str) -> String {
    v.iter()
        .map(|(a, b)| format!("{unit} = {}: {}", num(*a), num(*b)))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Fig. 10 at φ = 0: energy against height resembles density (Pearson correlation of the
/// profiles).
fn cold_profile_claim(prof: &[&PointResult]) -> Claim {
    let mut corr = Vec::new();
    for r in prof {
        for p in &r.phase_data.as_ref().unwrap().profiles {
            if p.phase.abs() < 1e-9 {
                corr.push((r.velocity, pearson(&p.density, &p.kinetic)));
            }
        }
    }
    Claim {
        figure: "10",
        paper: "At φ = 0 the energy is very low and its distribution against height resembles that of the density.",
        measured: format!("correlation of energy and density profiles at φ = 0: {}", list(&corr, "V")),
        criterion: "correlation ≥ 0.8 for every V",
        holds: (!corr.is_empty()).then(|| corr.iter().all(|(_, c)| *c >= 0.8)),
    }
}

/// The profile of `r` at `phase` (to 1e-9), if it was taken.
pub(super) fn profile_at(r: &PointResult, phase: f64) -> Option<&Profile> {
    r.phase_data
        .as_ref()?
        .profiles
        .iter()
        .find(|p| (p.phase - phase).abs() < 1e-9)
}

/// A profile's peak: the height (mm) of its largest strip energy, and that energy over the
/// cluster's ([`cluster_energy`]).
fn peak_of(p: &Profile) -> (f64, f64) {
    let (k, &e) = p
        .kinetic
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.total_cmp(y.1))
        .unwrap_or((0, &0.0));
    (1e3 * p.y[k], e / cluster_energy(&p.kinetic, &p.density))
}

/// The phases of `p`'s window where `ok` holds, as ranges: "0.25–0.31, 0.38".
fn phase_ranges(hits: &[(f64, bool)]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut run: Option<(f64, f64)> = None;
    for &(ph, ok) in hits {
        match (ok, run) {
            (true, None) => run = Some((ph, ph)),
            (true, Some((a, _))) => run = Some((a, ph)),
            (false, Some((a, b))) => {
                out.push(if a == b {
                    num(a)
                } else {
                    format!("{}–{}", num(a), num(b))
                });
                run = None;
            }
            (false, None) => {}
        }
    }
    if let Some((a, b)) = run {
        out.push(if a == b {
            num(a)
        } else {
            format!("{}–{}", num(a), num(b))
        });
    }
    if out.is_empty() {
        "none".into()
    } else {
        out.join(", ")
    }
}

/// Fig. 10 just past the piston's top speed: the peak's height y (above the piston's highest
/// position, the one origin of every output; the paper's 22 mm is from the piston's lowest
/// position, A = 25 mm lower: y = −3 mm), and its energy against the cluster's, judged over
/// the phases the text's words allow (0.25 ≤ φ ≤ 0.4, by 0.01: issue 29, item 4) and given at
/// φ = 0.3, the one phase earlier reports read; with the phase of the cluster's largest energy.
fn injected_peak_claims(prof: &[&PointResult]) -> [Claim; 2] {
    use super::protocol::window_phases;
    let paper_y = 22.0 - 25.0;
    let near = |y: f64| (y - paper_y).abs() <= 4.0;
    let band = |x: f64| (5.0..=20.0).contains(&x);
    // Per V: the peak at 0.3, the window's (phase, y, ratio), the cluster's top phase.
    let mut rows = Vec::new();
    for r in prof {
        let window: Vec<(f64, f64, f64)> = window_phases()
            .into_iter()
            .filter_map(|ph| {
                let (y, ratio) = peak_of(profile_at(r, ph)?);
                Some((ph, y, ratio))
            })
            .collect();
        let at03 = profile_at(r, 0.3).map(peak_of);
        let cluster_top = r.phase_data.as_ref().and_then(|pd| {
            pd.profiles
                .iter()
                .map(|p| (p.phase, cluster_energy(&p.kinetic, &p.density)))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|t| t.0)
        });
        rows.push((r.velocity, at03, window, cluster_top));
    }
    let fine = rows.iter().all(|r| r.2.len() > 1);
    let y_text = rows
        .iter()
        .map(|(v, at03, w, _)| {
            let lo = w.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
            let hi = w.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
            format!(
                "V = {}: {} mm at φ = 0.3; over the window {} to {} mm, within 4 mm of −3 mm at φ = {}",
                num(*v),
                at03.map_or("—".into(), |p| num(p.0)),
                num(lo),
                num(hi),
                phase_ranges(&w.iter().map(|x| (x.0, near(x.1))).collect::<Vec<_>>())
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let ratio_text = rows
        .iter()
        .map(|(v, at03, w, top)| {
            let lo = w.iter().map(|x| x.2).fold(f64::INFINITY, f64::min);
            let hi = w.iter().map(|x| x.2).fold(f64::NEG_INFINITY, f64::max);
            format!(
                "V = {}: {} at φ = 0.3; over the window {} to {}, within 5–20 at φ = {}; the cluster's energy is largest at φ = {}",
                num(*v),
                at03.map_or("—".into(), |p| num(p.1)),
                num(lo),
                num(hi),
                phase_ranges(&w.iter().map(|x| (x.0, band(x.2))).collect::<Vec<_>>()),
                top.map_or("—".into(), num)
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    // The reading: one phase of the window at which the claim holds for every V (Fig. 10
    // draws every V at one phase), where the profiles were taken finely; at φ = 0.3 alone
    // otherwise (a sweep made before the window, or with other phases).
    let common = |ok: &dyn Fn(&(f64, f64, f64)) -> bool| -> Vec<(f64, bool)> {
        window_phases()
            .into_iter()
            .map(|ph| {
                let all = rows
                    .iter()
                    .all(|(_, _, w, _)| w.iter().any(|x| (x.0 - ph).abs() < 1e-9 && ok(x)));
                (ph, all)
            })
            .collect()
    };
    let holds = |ok: &dyn Fn(&(f64, f64, f64)) -> bool, at: &dyn Fn((f64, f64)) -> bool| {
        (!rows.is_empty()).then(|| {
            if fine {
                common(ok).iter().any(|c| c.1)
            } else {
                rows.iter().all(|(_, at03, _, _)| at03.is_some_and(at))
            }
        })
    };
    let y_common = phase_ranges(&common(&|x| near(x.1)));
    let ratio_common = phase_ranges(&common(&|x| band(x.2)));
    [
        Claim {
            figure: "10",
            paper: "Just past the piston's top speed (φ ≈ 0.3) there is a peak near y ≈ 22 mm, due to the energy just injected by the piston.",
            measured: format!(
                "height y of the largest strip energy above the piston's highest position, 0.25 ≤ φ ≤ 0.4 by 0.01: {y_text}; within 4 mm of −3 mm for every V at once at φ = {y_common}"
            ),
            criterion: "within 4 mm (two strips) of y = −3 mm (the paper's 22 mm above the piston's lowest position) for every V at one phase of 0.25 ≤ φ ≤ 0.4, the same for every V as Fig. 10 draws them (the reading of \"just past the piston's top speed\", which the two-parabola piston reaches at φ = 1/4; φ = 0.3 alone, as earlier reports read it, is given too)",
            holds: holds(&|x| near(x.1), &|p| near(p.0)),
        },
        Claim {
            figure: "10",
            paper: "This kinetic energy is ten times larger than the kinetic energy found in the cluster, in spite of the small density.",
            measured: format!(
                "peak strip energy / mean strip energy in the cluster (strips with at least half the largest density), 0.25 ≤ φ ≤ 0.4 by 0.01: {ratio_text}; within 5–20 for every V at once at φ = {ratio_common}"
            ),
            criterion: "between 5 and 20 for every V at one phase of 0.25 ≤ φ ≤ 0.4 (the reading of the row above)",
            holds: holds(&|x| band(x.2), &|p| band(p.1)),
        },
    ]
}

/// Figs. 9–10: where the kinetic energy rises, the share of the cycle's total rise (the sum of
/// positive increments of E(φ)) that falls in 0.2 ≤ φ ≤ 0.4.
fn injection_window_claim(prof: &[&PointResult]) -> Claim {
    let mut windows = Vec::new();
    for r in prof {
        let pd = r.phase_data.as_ref().unwrap();
        let ke = &pd.kinetic_vs_phase;
        let m = ke.len();
        let (mut all, mut inside) = (0.0, 0.0);
        for k in 0..m {
            let d = ke[(k + 1) % m] - ke[k];
            if d > 0.0 {
                all += d;
                let mid = (pd.phase[k] + 0.5 / m as f64) % 1.0;
                if (0.2..=0.4).contains(&mid) {
                    inside += d;
                }
            }
        }
        windows.push((r.velocity, inside / all));
    }
    Claim {
        figure: "9–10",
        paper: "Energy is injected for 0.2 ≤ φ ≤ 0.4, as the piston moves upward; by the time it moves upward again most of the energy has been dissipated.",
        measured: format!("share of the cycle's rise of E(φ) inside 0.2 ≤ φ ≤ 0.4: {}", list(&windows, "V")),
        criterion: "≥ 0.7 for every V",
        holds: (!windows.is_empty()).then(|| windows.iter().all(|(_, w)| *w >= 0.7)),
    }
}

/// Sec. 4.3: the particles the piston injected reach the cluster at φ ≈ 0.5: the phase at
/// which the cluster's energy per strip ([`cluster_energy`]) is largest, over every profile
/// phase (by 0.02 over the cycle in the reproduction's sweep).
fn cluster_arrival_claim(prof: &[&PointResult]) -> Claim {
    let mut tops = Vec::new();
    for r in prof {
        let pd = r.phase_data.as_ref().unwrap();
        if let Some(t) = pd
            .profiles
            .iter()
            .map(|p| (p.phase, cluster_energy(&p.kinetic, &p.density)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
        {
            tops.push((r.velocity, t.0, pd.profiles.len()));
        }
    }
    let fine = tops.iter().all(|t| t.2 >= 10);
    Claim {
        figure: "9–10",
        paper: "The particles injected by the piston collide with the cluster at φ ≈ 0.5, exciting this cluster.",
        measured: format!(
            "phase of the largest energy per strip in the cluster (strips with at least half the largest density), over {} profile phases: {}",
            tops.first().map_or(0, |t| t.2),
            tops.iter()
                .map(|t| format!("V = {}: φ = {}", num(t.0), num(t.1)))
                .collect::<Vec<_>>()
                .join("; ")
        ),
        criterion: "0.4 ≤ φ ≤ 0.6 for every V (needs profiles across the cycle: none with three phases)",
        holds: (!tops.is_empty() && fine).then(|| tops.iter().all(|t| (0.4..=0.6).contains(&t.1))),
    }
}

/// Sec. 4.3: the kinetic energy at fixed (φ, y) is roughly proportional to V: at each of the
/// paper's panel phases, the exponent θ of each strip's energy against V (a power law through
/// the phase-resolved runs' V), averaged over the strips weighted by their energy, and the
/// range over the strips that hold 90% of it.
fn linear_in_v_claim(prof: &[&PointResult]) -> Claim {
    let mut cells = Vec::new();
    let mut ok = Vec::new();
    for &panel in &super::protocol::PANEL_PHASES {
        let profiles: Vec<(f64, &Profile)> = prof
            .iter()
            .filter_map(|r| Some((r.velocity, profile_at(r, panel)?)))
            .collect();
        if profiles.len() < 3 {
            continue;
        }
        let strips = profiles
            .iter()
            .map(|p| p.1.kinetic.len())
            .min()
            .unwrap_or(0);
        // (θ, the strip's energy summed over V)
        let mut th: Vec<(f64, f64)> = Vec::new();
        for j in 0..strips {
            let v: Vec<f64> = profiles.iter().map(|p| p.0).collect();
            let e: Vec<f64> = profiles.iter().map(|p| p.1.kinetic[j]).collect();
            if let Some(f) = crate::observe::fit::power_law(&v, &e) {
                th.push((f.exponent, e.iter().sum()));
            }
        }
        let total: f64 = th.iter().map(|t| t.1).sum();
        if !(total > 0.0) {
            continue;
        }
        let mean = th.iter().map(|t| t.0 * t.1).sum::<f64>() / total;
        // The strips holding 90% of the energy, largest first.
        let mut by_e = th.clone();
        by_e.sort_by(|a, b| b.1.total_cmp(&a.1));
        let (mut held, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for t in by_e {
            if held >= 0.9 * total {
                break;
            }
            held += t.1;
            lo = lo.min(t.0);
            hi = hi.max(t.0);
        }
        ok.push((mean - 1.0).abs() <= 0.2);
        cells.push(format!(
            "φ = {}: θ = {} (energy-weighted mean over {} strips; {} to {} over those holding 90% of the energy)",
            num(panel),
            num(mean),
            th.len(),
            num(lo),
            num(hi)
        ));
    }
    Claim {
        figure: "10",
        paper: "In all panels, the kinetic energy at any point is roughly proportional to V: at fixed φ and y it depends linearly on V.",
        measured: format!("strip energy ∝ V^θ at fixed y: {}", cells.join("; ")),
        criterion: "the energy-weighted mean θ within 1 ± 0.2 at each of the paper's panel phases (\"roughly\")",
        holds: (!ok.is_empty()).then(|| ok.iter().all(|&b| b)),
    }
}

/// Fig. 11 near the lid: the hydrodynamic share of the energy in the strips holding the densest
/// half of the disks, at each phase, at the largest V.
fn lid_claim(prof: &[&PointResult]) -> Claim {
    let mut lid_shares = Vec::new();
    if let Some(r) = prof.last() {
        for p in r
            .phase_data
            .as_ref()
            .unwrap()
            .profiles
            .iter()
            .filter(|p| on_panel(p))
        {
            let (hydro, _, _) = p.split();
            let total: f64 = p.density.iter().sum();
            let (mut h, mut k, mut held) = (0.0, 0.0, 0.0);
            for j in (0..p.y.len()).rev() {
                if held >= 0.5 * total {
                    break;
                }
                h += hydro[j];
                k += p.kinetic[j];
                held += p.density[j];
            }
            lid_shares.push((p.phase, if k > 0.0 { h / k } else { f64::NAN }));
        }
    }
    Claim {
        figure: "11",
        paper: "Near the fixed wall, where most of the particles are located, most of the energy is thermal.",
        measured: format!(
            "hydrodynamic / kinetic energy in the strips next to the lid that hold half the disks, V = {} m/s: {}",
            num(prof.last().map_or(f64::NAN, |r| r.velocity)),
            list(&lid_shares, "φ")
        ),
        criterion: "< 0.5 at every phase",
        holds: (!lid_shares.is_empty()).then(|| lid_shares.iter().all(|(_, s)| *s < 0.5)),
    }
}

/// Pearson correlation of two equally long series.
fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return f64::NAN;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (x, y) = (a[k] - ma, b[k] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    sab / (saa * sbb).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A profile whose strips hold one disk each with random thermal velocities: the
    /// per-instant estimator reads all of their energy as hydrodynamic, the ensemble one
    /// (the strips' mean flow, here zero) none. "Near the piston" is judged by the second:
    /// share 0, not 1. An older result without the ensemble column falls back to the first.
    #[test]
    fn near_the_piston_uses_the_unbiased_split() {
        let n = 6;
        let mut p = Profile {
            phase: 0.3,
            y: (0..n).map(|j| 1e-3 + 2e-3 * j as f64).collect(),
            density: vec![1.0; n],
            kinetic: vec![2e-6; n],
            hydrodynamic: vec![2e-6; n],
            thermal: vec![0.0; n],
            density_err: vec![0.0; n],
            kinetic_err: vec![0.0; n],
            hydrodynamic_err: vec![0.0; n],
            thermal_err: vec![0.0; n],
            hydrodynamic_ensemble: vec![0.0; n],
            hydrodynamic_corrected: vec![0.0; n],
            instants: 100,
        };
        let (share, held) = near_piston(&p, 0.0, 0.5, 2);
        assert_eq!(share, 0.0);
        assert_eq!(held, 3.0, "half of 6 disks");
        p.hydrodynamic_ensemble.clear();
        assert_eq!(near_piston(&p, 0.0, 0.5, 2).0, 1.0);
    }
}
