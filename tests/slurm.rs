//! `sweep --slurm` on a real Slurm: a one-node cluster on localhost (Debian `slurm-wlm` and
//! `munge`), started and stopped by this test by PID. A sweep run through Slurm with `--wait`
//! gives the local run's table cell for cell (all but the timing columns); a submission whose
//! array task is cancelled mid-run fails its `--wait` naming that task, leaves the cancelled
//! task's points incomplete and everything else complete, and a second submission runs exactly
//! the missing points (the others' results untouched), to the local run's table again.
//!
//! Where `sbatch` is absent the test prints that it was skipped; under CI (`CI=true`) it fails.

mod common;
use common::physics;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use vibrobox::study::slurm::Plan;
use vibrobox::study::sweep::{self, Sweep};

fn vibrobox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrobox"))
}

/// A program on the PATH, or in /usr/sbin or /sbin (daemons, not on every user's PATH).
fn which(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin"].map(PathBuf::from))
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// A daemon this test started: stopped by its PID (SIGTERM, then SIGKILL after 10 s).
struct Daemon {
    name: &'static str,
    child: Child,
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let pid = self.child.id() as i32;
        // SAFETY: signalling a child process of ours by its PID.
        unsafe {
            libc::kill(pid, libc::SIGTERM);
        }
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(_)) = self.child.try_wait() {
                eprintln!("stopped {} (pid {pid})", self.name);
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        eprintln!("killed {} (pid {pid})", self.name);
    }
}

fn munge_works() -> bool {
    Command::new("sh")
        .args(["-c", "munge -n | unmunge"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn id_of(flag: &str, user: &str) -> u32 {
    let out = Command::new("id").args([flag, user]).output().unwrap();
    String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
}

/// munged, unless one already answers (then it is not ours to stop).
fn start_munge() -> Option<Daemon> {
    if munge_works() {
        eprintln!("munged already running; using it");
        return None;
    }
    let (uid, gid) = (id_of("-u", "munge"), id_of("-g", "munge"));
    for d in [
        "/etc/munge",
        "/run/munge",
        "/var/lib/munge",
        "/var/log/munge",
    ] {
        std::fs::create_dir_all(d).unwrap();
        std::os::unix::fs::chown(d, Some(uid), Some(gid)).unwrap();
    }
    let key = Path::new("/etc/munge/munge.key");
    if !key.exists() {
        let mut bytes = vec![0u8; 1024];
        std::io::Read::read_exact(
            &mut std::fs::File::open("/dev/urandom").unwrap(),
            &mut bytes,
        )
        .unwrap();
        std::fs::write(key, &bytes).unwrap();
        std::os::unix::fs::chown(key, Some(uid), Some(gid)).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(key, std::fs::Permissions::from_mode(0o400)).unwrap();
    }
    use std::os::unix::process::CommandExt;
    let child = Command::new(which("munged").expect("munged"))
        .arg("-F")
        .uid(uid)
        .gid(gid)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start munged");
    let d = Daemon {
        name: "munged",
        child,
    };
    let start = Instant::now();
    while !munge_works() {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "munged did not answer within 20 s"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    Some(d)
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The cluster: munged (if we started it), slurmctld and slurmd, in the foreground as our
/// children; `conf` is its slurm.conf.
struct Cluster {
    conf: PathBuf,
    // Dropped in reverse order of start: slurmd, slurmctld, munged.
    _daemons: Vec<Daemon>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Jobs left by a failed assertion: cancel every job of this private cluster (the
        // test's own slurm.conf), so no task outlives it.
        let _ = self.cmd("scancel").arg("--user=root").status();
        std::thread::sleep(Duration::from_millis(500));
        while let Some(d) = self._daemons.pop() {
            drop(d);
        }
    }
}

fn start_cluster(dir: &Path) -> Cluster {
    let start = Instant::now();
    let mut daemons = Vec::new();
    if let Some(m) = start_munge() {
        daemons.push(m);
    }
    let host = String::from_utf8(Command::new("hostname").output().unwrap().stdout)
        .unwrap()
        .trim()
        .to_string();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    for d in ["state", "spool"] {
        std::fs::create_dir_all(dir.join(d)).unwrap();
    }
    let p = |n: &str| dir.join(n).display().to_string();
    let conf = dir.join("slurm.conf");
    let text = format!(
        "ClusterName=vibrobox-test\nSlurmctldHost={host}\nSlurmUser=root\nSlurmdUser=root\n\
         AuthType=auth/munge\nStateSaveLocation={}\nSlurmdSpoolDir={}\n\
         SlurmctldPidFile={}\nSlurmdPidFile={}\nSlurmctldLogFile={}\nSlurmdLogFile={}\n\
         SlurmctldPort={}\nSlurmdPort={}\n\
         ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSchedulerType=sched/backfill\n\
         SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nReturnToService=2\n\
         NodeName={host} CPUs={cpus} State=UNKNOWN\n\
         PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
        p("state"),
        p("spool"),
        p("slurmctld.pid"),
        p("slurmd.pid"),
        p("slurmctld.log"),
        p("slurmd.log"),
        free_port(),
        free_port(),
    );
    std::fs::write(&conf, text).unwrap();
    for name in ["slurmctld", "slurmd"] {
        let child = Command::new(which(name).unwrap_or_else(|| panic!("{name} not found")))
            .args(["-D", "-f"])
            .arg(&conf)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}"));
        daemons.push(Daemon { name, child });
        std::thread::sleep(Duration::from_millis(500));
    }
    let cluster = Cluster {
        conf,
        _daemons: daemons,
    };
    loop {
        let out = cluster
            .cmd("sinfo")
            .args(["-h", "-o", "%T"])
            .output()
            .unwrap();
        let state = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if state == "idle" {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the node is not idle after 60 s (sinfo: {state:?}); see {}",
            dir.join("slurmctld.log").display()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    eprintln!("cluster up in {:.1} s", start.elapsed().as_secs_f64());
    cluster
}

impl Cluster {
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }
    fn vibrobox(&self) -> Command {
        let mut c = vibrobox();
        c.env("SLURM_CONF", &self.conf);
        c
    }
    /// `scontrol show job -o ID`: (ArrayTaskId, JobState, Reason) of each line.
    fn states(&self, job: &str) -> Vec<(String, String, String)> {
        let out = self
            .cmd("scontrol")
            .args(["show", "job", "-o", job])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| {
                let f = |k: &str| {
                    l.split_whitespace()
                        .find_map(|w| w.strip_prefix(k))
                        .unwrap_or("")
                        .to_string()
                };
                (f("ArrayTaskId="), f("JobState="), f("Reason="))
            })
            .collect()
    }
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobox-slurm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run a sweep file locally and return its table.
fn local_table(d: &Path, name: &str, text: &str) -> String {
    let f = d.join(format!("{name}.toml"));
    std::fs::write(&f, text).unwrap();
    let out = vibrobox()
        .args(["sweep", "--quiet", "--jobs", "2"])
        .arg(&f)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read_to_string(d.join(name).join("results.csv")).unwrap()
}

const SMALL: &str = r#"
cycles = 12
skip_cycles = 2
record = "all"
[[grid]]
key = "particles.layers"
values = [1, 2]
[[grid]]
key = "drive.velocity"
values = [1.0, 2.0, 3.0]
"#;

/// Heavier points (a few seconds for n = 6), so that a task can be cancelled mid-run.
const LONGER: &str = r#"
cycles = 400
skip_cycles = 20
record = "snapshots"
[[grid]]
key = "particles.layers"
values = [6, 1, 2]
[[grid]]
key = "drive.velocity"
values = [1.0, 2.0]
"#;

#[test]
fn sweeps_through_slurm_match_local_runs_and_resume_only_what_is_missing() {
    let have = [
        "sbatch",
        "scontrol",
        "sinfo",
        "slurmctld",
        "slurmd",
        "munged",
    ]
    .iter()
    .all(|p| which(p).is_some());
    if !have {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but Slurm is not installed (sbatch, slurmctld, slurmd, munged): .ci/run installs slurm-wlm and munge"
        );
        eprintln!("skipped: sbatch (Slurm) is not installed; apt-get install slurm-wlm munge to run this test");
        return;
    }
    let t0 = Instant::now();
    let root = dir("cluster");
    let cluster = start_cluster(&root);

    // 1. A small sweep through Slurm, with --wait: the local run's table.
    let local = dir("local");
    let remote = dir("remote");
    let want = local_table(&local, "small", SMALL);
    let f = remote.join("small.toml");
    std::fs::write(&f, SMALL).unwrap();
    // --dry-run writes and submits nothing.
    let out = cluster
        .vibrobox()
        .arg("sweep")
        .arg(&f)
        .args(["--slurm", "--tasks", "3", "--dry-run"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("#SBATCH --array=1-3"), "{text}");
    assert!(!remote.join("small").exists(), "a dry run wrote files");
    let out = cluster
        .vibrobox()
        .arg("sweep")
        .arg(&f)
        .args(["--slurm", "--tasks", "3", "--wait", "--sbatch=--time=10"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprint!("{text}");
    assert!(text.contains("predicted longest: task"), "{text}");
    assert!(text.contains("measured: longest task"), "{text}");
    let got = std::fs::read_to_string(remote.join("small/results.csv")).unwrap();
    assert_eq!(physics(&got), physics(&want), "Slurm table ≠ local table");
    // Every point ran once, in the task the plan gave it.
    let plan_path = remote.join("small/slurm/plan-1.json");
    let plan = Plan::load(&plan_path).unwrap();
    assert_eq!((plan.tasks.len(), plan.to_run()), (3, 6));
    for t in &plan.tasks {
        let r: vibrobox::study::slurm::TaskReport = serde_json::from_str(
            &std::fs::read_to_string(
                remote.join(format!("small/slurm/tasks/1-{}-small.json", t.task)),
            )
            .unwrap(),
        )
        .unwrap();
        let planned: Vec<&str> = t.points.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            r.ran, planned,
            "task {} ran other points than planned",
            t.task
        );
    }
    eprintln!(
        "small sweep through Slurm: same table ({:.1} s)",
        t0.elapsed().as_secs_f64()
    );

    // 2. A submission whose task 1 (the heaviest point, n = 6) is cancelled mid-run.
    let want = local_table(&local, "longer", LONGER);
    let f = remote.join("longer.toml");
    std::fs::write(&f, LONGER).unwrap();
    let sw = Sweep::load(&f).unwrap();
    let slurm_dir = sw.out.join("slurm");
    let waiting = cluster
        .vibrobox()
        .arg("sweep")
        .arg(&f)
        .args(["--slurm", "--tasks", "3", "--wait"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let submitted = slurm_dir.join("submitted-1.json");
    let start = Instant::now();
    while !submitted.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "nothing submitted in 30 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let ids: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&submitted).unwrap()).unwrap();
    let array = ids["array"].as_str().unwrap().to_string();
    let collect = ids["collect"].as_str().unwrap().to_string();
    let plan1 = Plan::load(&slurm_dir.join("plan-1.json")).unwrap();
    let cancelled: Vec<String> = plan1.tasks[0]
        .points
        .iter()
        .map(|p| p.name.clone())
        .collect();
    assert!(cancelled[0].contains("layers6"), "{cancelled:?}");
    // Wait until task 1 runs (its point's recording has begun), then cancel it.
    let part = sw
        .out
        .join("points")
        .join(&cancelled[0])
        .join("recording.mcap.part");
    let start = Instant::now();
    while !part.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "task 1 did not start within 60 s: {:?}",
            cluster.states(&array)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let st = cluster
        .cmd("scancel")
        .arg(format!("{array}_1"))
        .status()
        .unwrap();
    assert!(st.success());
    let out = waiting.wait_with_output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(
        !out.status.success(),
        "--wait succeeded although task 1 was cancelled:\n{stdout}"
    );
    assert!(
        stderr.contains("task 1 of job") && stderr.contains("CANCELLED"),
        "{stdout}\n{stderr}"
    );
    let states = cluster.states(&collect);
    assert_eq!(states[0].1, "CANCELLED", "collect job: {states:?}");
    // The cancelled task's points are not complete; every other point is.
    let sw = Sweep::load(&f).unwrap();
    for p in &sw.points {
        let done = sweep::completed(&sw, p).is_some();
        assert_eq!(
            done,
            !cancelled.contains(&p.name),
            "{}: complete = {done} after task 1 was cancelled",
            p.name
        );
    }
    assert!(!sw.out.join("results.csv").exists());
    let before: Vec<(String, Vec<u8>, std::time::SystemTime)> = sw
        .points
        .iter()
        .filter(|p| !cancelled.contains(&p.name))
        .map(|p| {
            let r = sw.point_dir(p).join("result.json");
            (
                p.name.clone(),
                std::fs::read(&r).unwrap(),
                std::fs::metadata(&r).unwrap().modified().unwrap(),
            )
        })
        .collect();

    // 3. Submitted again: only the missing points run, and the table is the local one.
    let out = cluster
        .vibrobox()
        .arg("sweep")
        .arg(&f)
        .args(["--slurm", "--tasks", "3", "--wait"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let resumed = format!("resuming: {} of 6 points are complete", 6 - cancelled.len());
    eprint!("{text}");
    assert!(text.contains(&resumed), "{text}");
    let plan2 = Plan::load(&slurm_dir.join("plan-2.json")).unwrap();
    let mut rerun: Vec<String> = plan2
        .tasks
        .iter()
        .flat_map(|t| t.points.iter().map(|p| p.name.clone()))
        .collect();
    rerun.sort();
    let mut missing = cancelled.clone();
    missing.sort();
    assert_eq!(rerun, missing, "the second submission planned other points");
    let mut ran: Vec<String> = Vec::new();
    for t in &plan2.tasks {
        let r: vibrobox::study::slurm::TaskReport = serde_json::from_str(
            &std::fs::read_to_string(slurm_dir.join(format!("tasks/2-{}-longer.json", t.task)))
                .unwrap(),
        )
        .unwrap();
        ran.extend(r.ran);
    }
    ran.sort();
    assert_eq!(ran, missing, "the second submission ran other points");
    for (name, bytes, mtime) in &before {
        let p = sw.points.iter().find(|p| &p.name == name).unwrap();
        let r = sw.point_dir(p).join("result.json");
        assert_eq!(&std::fs::read(&r).unwrap(), bytes, "{name} was rewritten");
        assert_eq!(
            &std::fs::metadata(&r).unwrap().modified().unwrap(),
            mtime,
            "{name} was rewritten"
        );
    }
    let got = std::fs::read_to_string(sw.out.join("results.csv")).unwrap();
    assert_eq!(
        physics(&got),
        physics(&want),
        "resumed Slurm table ≠ local table"
    );
    let _ = std::io::stderr().flush();
    eprintln!(
        "cancelled task resumed: {} points rerun, {} kept; test took {:.1} s",
        missing.len(),
        before.len(),
        t0.elapsed().as_secs_f64()
    );
    drop(cluster);
    let _ = std::fs::remove_dir_all(&root);
}
