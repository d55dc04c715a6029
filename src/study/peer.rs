//! Side-by-side speed against a peer program, built and run on this machine in the same call
//! (`vibrobox bench --vs-peer`): a rate quoted from another machine is not a ratio.
//!
//! The peer is the 2-D port of Smallenburg's cell-list EDMD (`edmd-2d`, MIT; the project
//! keeps no copy: it is read from a folder given on the command line, by default
//! `../shared/peers/edmd-2d`). Both programs run the same workload as whole processes, with the
//! command their users run: elastic disks in a periodic square box at area fraction 0.5,
//! Gaussian velocities of rms speed 1, for about the same number of collisions; both pinned to
//! one core (`taskset -c 0`) when `taskset` exists. The start states differ in form (the peer
//! reads a square lattice from a file; `vibrobox` draws its own), which after the first few
//! collisions per disk changes nothing in the rate.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Why a side-by-side run could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    #[error("the peer's source folder {} is missing (give --peer DIR)", path.display())]
    Missing { path: PathBuf },
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("could not build the peer with `make 2d` in {}: {stderr}", dir.display())]
    Build { dir: PathBuf, stderr: String },
    #[error("{program} failed: {stderr}")]
    Run { program: String, stderr: String },
    #[error("could not read {what} from the output of {program}: {text}")]
    Output {
        program: String,
        what: &'static str,
        text: String,
    },
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> PeerError {
    let what = what.into();
    move |source| PeerError::Io { what, source }
}

/// One side-by-side measurement.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PeerRatio {
    pub n: usize,
    pub peer_collisions: u64,
    pub peer_seconds: f64,
    pub vibrobox_collisions: u64,
    pub vibrobox_seconds: f64,
}

impl PeerRatio {
    pub fn peer_rate(&self) -> f64 {
        self.peer_collisions as f64 / self.peer_seconds
    }
    pub fn vibrobox_rate(&self) -> f64 {
        self.vibrobox_collisions as f64 / self.vibrobox_seconds
    }
    /// vibrobox's collisions per second over the peer's.
    pub fn ratio(&self) -> f64 {
        self.vibrobox_rate() / self.peer_rate()
    }
}

/// The peer, built once in a scratch folder.
pub struct Peer {
    dir: PathBuf,
    exe: PathBuf,
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Cells per side the peer may use: its default of 100 silently coarsens the grid above about
/// 6 400 disks at area fraction 0.5, so it is raised, as `../shared/peers/vs-edmd2d.sh` does.
const PEER_MAXCEL: usize = 1100;

impl Peer {
    /// Copy the peer's sources from `source` to a scratch folder and build them (`make 2d`).
    pub fn build(source: &Path) -> Result<Peer, PeerError> {
        if !source.join("mdCell.c").exists() {
            return Err(PeerError::Missing {
                path: source.to_path_buf(),
            });
        }
        let dir = std::env::temp_dir().join(format!("vibrobox-peer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(io(format!("create {}", dir.display())))?;
        for e in std::fs::read_dir(source).map_err(io(format!("read {}", source.display())))? {
            let e = e.map_err(io(format!("read {}", source.display())))?;
            if e.path().is_file() {
                std::fs::copy(e.path(), dir.join(e.file_name()))
                    .map_err(io(format!("copy {}", e.path().display())))?;
            }
        }
        let main = dir.join("mdCell.c");
        let text = std::fs::read_to_string(&main).map_err(io("read mdCell.c"))?;
        let text = text.replace(
            "#define MAXCEL 100",
            &format!("#define MAXCEL {PEER_MAXCEL}"),
        );
        std::fs::write(&main, text).map_err(io("write mdCell.c"))?;
        let out = Command::new("make")
            .args(["-s", "2d"])
            .current_dir(&dir)
            .output()
            .map_err(io("run make"))?;
        let exe = dir.join("2d");
        if !out.status.success() || !exe.exists() {
            return Err(PeerError::Build {
                dir,
                stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
            });
        }
        Ok(Peer { dir, exe })
    }

    /// Run the peer and `vibrobox` (the executable `vibrobox`) for about `collisions`
    /// collisions each on `n` disks.
    pub fn measure(
        &self,
        vibrobox: &Path,
        n: usize,
        collisions: u64,
    ) -> Result<PeerRatio, PeerError> {
        // Enskog: about 4.99 collisions per disk per unit time at area fraction 0.5 (d = 1, rms
        // speed 1), so N·4.99/2 collisions per unit time; vibrobox's d = 2 mm makes its unit of
        // time 500 times shorter.
        let peer_time = collisions as f64 / (n as f64 * 4.99 / 2.0);
        let vb_time = peer_time * 0.002;
        let init = self.dir.join(format!("init-{n}.txt"));
        std::fs::write(&init, lattice_start(n, 1)).map_err(io("write the peer's start"))?;
        let out_dir = self.dir.join("out");
        std::fs::create_dir_all(&out_dir).map_err(io("create the peer's output folder"))?;
        let pinned = |program: &Path| {
            let mut c = if which("taskset") {
                let mut c = Command::new("taskset");
                c.args(["-c", "0"]).arg(program);
                c
            } else {
                Command::new(program)
            };
            c.stdin(std::process::Stdio::null());
            c
        };
        let t0 = Instant::now();
        let peer = pinned(&self.exe)
            .arg("-f")
            .arg(&init)
            .arg("-o")
            .arg(format!("{}/", out_dir.display()))
            .args(["-m", &peer_time.to_string(), "-d", "0", "-i", "1e9"])
            .current_dir(&self.dir)
            .output()
            .map_err(io("run the peer"))?;
        let peer_seconds = t0.elapsed().as_secs_f64();
        let text = String::from_utf8_lossy(&peer.stdout).into_owned()
            + &String::from_utf8_lossy(&peer.stderr);
        if !peer.status.success() {
            return Err(PeerError::Run {
                program: "edmd-2d".into(),
                stderr: text,
            });
        }
        // The last progress line's count: "Simtime: …, Collisions: 123, Press: …".
        let peer_collisions = text
            .rfind("Collisions: ")
            .map(|at| &text[at + "Collisions: ".len()..])
            .map(|t| {
                t.chars()
                    .take_while(char::is_ascii_digit)
                    .collect::<String>()
            })
            .and_then(|w| w.parse::<u64>().ok())
            .ok_or_else(|| PeerError::Output {
                program: "edmd-2d".into(),
                what: "its collision count",
                text: text.chars().take(400).collect(),
            })?;
        let scene = self.dir.join(format!("scene-{n}.toml"));
        std::fs::write(
            &scene,
            format!(
                "seed = 1\n[particles]\ncount = {n}\ninit_speed = 1.0\n[box]\nkind = \"periodic\"\narea_fraction = 0.5\n\
                 [restitution]\nlaw = \"elastic\"\n[collapse_guard]\nenabled = false\n\
                 [run]\ntime = {vb_time}\nskip_time = 0\nsample_interval = {vb_time}\n"
            ),
        )
        .map_err(io("write the scene"))?;
        let t1 = Instant::now();
        let vb = pinned(vibrobox)
            .arg("simulate")
            .arg(&scene)
            .args(["--quiet", "--json", "--record", "none"])
            .output()
            .map_err(io("run vibrobox simulate"))?;
        let vibrobox_seconds = t1.elapsed().as_secs_f64();
        if !vb.status.success() {
            return Err(PeerError::Run {
                program: "vibrobox simulate".into(),
                stderr: String::from_utf8_lossy(&vb.stderr).into_owned(),
            });
        }
        let json: serde_json::Value =
            serde_json::from_slice(&vb.stdout).map_err(|e| PeerError::Output {
                program: "vibrobox simulate".into(),
                what: "its JSON",
                text: e.to_string(),
            })?;
        let vibrobox_collisions =
            json["engine"]["collisions_total"]
                .as_u64()
                .ok_or_else(|| PeerError::Output {
                    program: "vibrobox simulate".into(),
                    what: "engine.collisions_total",
                    text: json.to_string().chars().take(400).collect(),
                })?;
        Ok(PeerRatio {
            n,
            peer_collisions,
            peer_seconds,
            vibrobox_collisions,
            vibrobox_seconds,
        })
    }
}

fn which(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok()
}

/// The peer's input: `n` disks of diameter 1 on a square lattice in a periodic square box at
/// area fraction 0.5, Gaussian velocities (ChaCha8, `seed`) with the mean removed and the rms
/// speed scaled to exactly 1.
pub fn lattice_start(n: usize, seed: u64) -> String {
    let side = (n as f64 * std::f64::consts::PI / 4.0 / 0.5).sqrt();
    let k = (n as f64).sqrt().ceil() as usize;
    let a = side / k as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut v: Vec<(f64, f64)> = (0..n)
        .map(|_| {
            (
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            )
        })
        .collect();
    let (mx, my) = v.iter().fold((0.0, 0.0), |(x, y), &(a, b)| {
        (x + a / n as f64, y + b / n as f64)
    });
    let s = (v
        .iter()
        .map(|&(x, y)| (x - mx).powi(2) + (y - my).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    for p in &mut v {
        *p = ((p.0 - mx) / s, (p.1 - my) / s);
    }
    let mut out = format!("{n}\n{side} {side}\n");
    for (c, (vx, vy)) in v.iter().enumerate() {
        let (i, j) = (c / k, c % k);
        out += &format!(
            "a {} {} {vx} {vy} 0.5\n",
            (i as f64 + 0.5) * a,
            (j as f64 + 0.5) * a
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The peer's start: N disks, no two closer than a diameter (lattice spacing ≥ 1 at area
    /// fraction 0.5: a = √(π/2) ≈ 1.25 when N is a square), zero mean velocity and rms speed 1
    /// (1e-12).
    #[test]
    fn the_peer_start_is_valid() {
        let text = lattice_start(4096, 1);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("4096"));
        let side: f64 = lines
            .next()
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!((side * side * 0.5 - 4096.0 * std::f64::consts::PI / 4.0).abs() < 1e-6);
        let disks: Vec<[f64; 4]> = lines
            .map(|l| {
                let w: Vec<f64> = l
                    .split(' ')
                    .skip(1)
                    .take(4)
                    .map(|x| x.parse().unwrap())
                    .collect();
                [w[0], w[1], w[2], w[3]]
            })
            .collect();
        assert_eq!(disks.len(), 4096);
        let a = side / 64.0;
        assert!(a > 1.0, "lattice spacing {a}");
        let (sx, sy, s2) = disks.iter().fold((0.0, 0.0, 0.0), |(x, y, s), d| {
            (x + d[2], y + d[3], s + d[2] * d[2] + d[3] * d[3])
        });
        assert!(sx.abs() < 1e-9 && sy.abs() < 1e-9);
        assert!((s2 / 4096.0 - 1.0).abs() < 1e-12);
    }
}
