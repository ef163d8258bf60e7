//! A one-node Slurm cluster in a scratch folder: Debian's `slurm-wlm` and `munge` installed
//! when absent, then `munged`, `slurmctld` and `slurmd` started as children of this process
//! with their own key, socket, configuration, state and spool folders, and stopped by their
//! process ids when the cluster is dropped.
//!
//! Nothing outside the scratch folder is changed but the packages: the daemons listen on
//! ports picked free on 127.0.0.1 and every Slurm command is pointed at the scratch
//! configuration by `SLURM_CONF`.

use std::ffi::OsString;
use std::fmt::Write as _;
use std::fs;
use std::io::Read as _;
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail, ensure};

/// The programs the check runs, from the packages that hold them.
const PROGRAMS: [&str; 8] = [
    "munged",
    "slurmctld",
    "slurmd",
    "sbatch",
    "scontrol",
    "squeue",
    "scancel",
    "sinfo",
];

/// Debian's packages for [`PROGRAMS`].
const PACKAGES: [&str; 2] = ["slurm-wlm", "munge"];

/// The partition of the test cluster.
const PARTITION: &str = "check";

/// How long the daemons get to bring the node up.
const START_TIMEOUT: Duration = Duration::from_secs(60);

/// Why the cluster cannot run here (no root, no packages, a daemon that does not start).
#[derive(Debug)]
pub(crate) struct Unavailable(pub(crate) String);

/// Makes sure the programs are there, installing the packages with apt-get if they are not.
/// `Err(Unavailable)` when this machine cannot run the cluster.
pub(crate) fn install() -> std::result::Result<(), Unavailable> {
    if !cfg!(target_os = "linux") {
        return Err(Unavailable("the test cluster runs on Linux only".into()));
    }
    let uid = output(Command::new("id").arg("-u"))
        .map_err(|e| Unavailable(format!("cannot tell the user id: {e:#}")))?;
    if uid.trim() != "0" {
        return Err(Unavailable(format!(
            "slurmctld, slurmd and munged are started as root, and this runs as uid {}",
            uid.trim()
        )));
    }
    let missing: Vec<&str> = PROGRAMS
        .into_iter()
        .filter(|p| program(p).is_none())
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    if program("apt-get").is_none() {
        return Err(Unavailable(format!(
            "{} not installed and there is no apt-get to install {}",
            missing.join(", "),
            PACKAGES.join(" and ")
        )));
    }
    eprintln!(
        "{} not found: installing {} with apt-get",
        missing.join(", "),
        PACKAGES.join(" and ")
    );
    apt_install().map_err(|e| Unavailable(format!("{e:#}")))?;
    match PROGRAMS.into_iter().find(|p| program(p).is_none()) {
        Some(p) => Err(Unavailable(format!(
            "{p} is still missing after installing {}",
            PACKAGES.join(" and ")
        ))),
        None => Ok(()),
    }
}

/// `apt-get update` and `apt-get install` of [`PACKAGES`], with the packages' own services
/// kept from starting (a `policy-rc.d` that refuses them, removed again if it was not
/// there before): the check starts its own daemons.
fn apt_install() -> Result<()> {
    let policy = Path::new("/usr/sbin/policy-rc.d");
    let ours = !policy.exists();
    if ours {
        fs::write(
            policy,
            "#!/bin/sh\n# no service starts while packages install\nexit 101\n",
        )
        .with_context(|| format!("writing {}", policy.display()))?;
        fs::set_permissions(policy, fs::Permissions::from_mode(0o755))?;
    }
    let result = (|| {
        let status = Command::new("apt-get")
            .args(["update", "-qq"])
            .status()
            .context("running apt-get update")?;
        ensure!(status.success(), "apt-get update failed ({status})");
        let status = Command::new("apt-get")
            .args(["install", "-y", "-qq", "--no-install-recommends"])
            .args(PACKAGES)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .context("running apt-get install")?;
        ensure!(
            status.success(),
            "apt-get install {} failed ({status})",
            PACKAGES.join(" ")
        );
        Ok(())
    })();
    if ours {
        fs::remove_file(policy).with_context(|| format!("removing {}", policy.display()))?;
    }
    result
}

/// The path of `name` on `PATH` or in the system folders, where Debian puts the daemons.
fn program(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/usr/bin", "/sbin", "/bin"].map(PathBuf::from))
        .map(|dir| dir.join(name))
        .find(|p| p.is_file())
}

/// A daemon this process started, and the file its output goes to.
struct Daemon {
    name: &'static str,
    child: Child,
    log: PathBuf,
}

/// The running cluster. Dropping it cancels its jobs and stops its daemons.
pub(crate) struct Cluster {
    conf: PathBuf,
    /// Started in order: munged, slurmctld, slurmd; stopped in reverse.
    daemons: Vec<Daemon>,
    /// The Slurm version, as `sbatch --version` prints it.
    pub(crate) version: String,
}

impl Cluster {
    /// Starts munged, slurmctld and slurmd in `dir` and waits until the node takes jobs.
    /// `Err(Unavailable)` when a daemon does not come up.
    pub(crate) fn start(dir: &Path) -> std::result::Result<Self, Unavailable> {
        let mut cluster = Self {
            conf: dir.join("slurm.conf"),
            daemons: Vec::new(),
            version: String::new(),
        };
        match cluster.boot(dir) {
            Ok(()) => Ok(cluster),
            Err(e) => {
                let logs = cluster.log_tails();
                Err(Unavailable(format!(
                    "the cluster did not start: {e:#}{logs}"
                )))
            }
        }
    }

    fn boot(&mut self, dir: &Path) -> Result<()> {
        let munge = dir.join("munge");
        let log = dir.join("log");
        for d in [&munge, &log, &dir.join("state"), &dir.join("spool")] {
            fs::create_dir_all(d)?;
        }
        // munged refuses a key or a socket folder that others may write.
        fs::set_permissions(&munge, fs::Permissions::from_mode(0o711))?;
        let key = munge.join("munge.key");
        let mut bytes = [0u8; 1024];
        fs::File::open("/dev/urandom")
            .and_then(|mut f| f.read_exact(&mut bytes))
            .context("reading /dev/urandom for the munge key")?;
        fs::write(&key, bytes)?;
        fs::set_permissions(&key, fs::Permissions::from_mode(0o400))?;
        let socket = munge.join("munge.socket");
        // sun_path holds 108 bytes with its terminating zero.
        ensure!(
            socket.as_os_str().len() < 100,
            "the munge socket path {} is too long for a Unix socket; use a shorter target folder",
            socket.display()
        );
        let mut munged = Command::new(program("munged").context("munged")?);
        munged
            .args(["--foreground", "--force"])
            .arg(flag("--key-file", &key))
            .arg(flag("--socket", &socket))
            .arg(flag("--pid-file", &munge.join("munged.pid")))
            .arg(flag("--seed-file", &munge.join("munged.seed")))
            .arg(flag("--log-file", &log.join("munged.log")));
        self.spawn("munged", munged, &log)?;
        wait_until("munged's socket", START_TIMEOUT, || Ok(socket.exists()))?;

        let node = hostname()?;
        let cpus = std::thread::available_parallelism().map_or(1, usize::from);
        fs::write(&self.conf, conf(dir, &socket, &node, cpus)?)?;
        let mut ctld = Command::new(program("slurmctld").context("slurmctld")?);
        ctld.arg("-D").arg("-f").arg(&self.conf);
        self.spawn("slurmctld", ctld, &log)?;
        let mut slurmd = Command::new(program("slurmd").context("slurmd")?);
        slurmd
            .arg("-D")
            .arg("-N")
            .arg(&node)
            .arg("-f")
            .arg(&self.conf);
        self.spawn("slurmd", slurmd, &log)?;

        let conf = self.conf.clone();
        wait_until("the node to take jobs", START_TIMEOUT, || {
            for d in &mut self.daemons {
                if let Some(status) = d.child.try_wait()? {
                    bail!("{} exited ({status})", d.name);
                }
            }
            let state = output(slurm_command(&conf, "sinfo").args(["-h", "-o", "%t"]));
            Ok(state.is_ok_and(|s| s.trim() == "idle"))
        })?;
        self.version = self.run("sbatch", &["--version"])?.trim().into();
        Ok(())
    }

    fn spawn(&mut self, name: &'static str, mut cmd: Command, log_dir: &Path) -> Result<()> {
        let log = log_dir.join(format!("{name}.out"));
        let out = fs::File::create(&log)?;
        let child = cmd
            .stdin(Stdio::null())
            .stdout(out.try_clone()?)
            .stderr(out)
            .spawn()
            .with_context(|| format!("starting {name}"))?;
        eprintln!("started {name} (pid {})", child.id());
        self.daemons.push(Daemon { name, child, log });
        Ok(())
    }

    /// A command of this cluster: `SLURM_CONF` set, and no `SLURM_*` or `SBATCH_*` variable
    /// of a job this check might itself run in.
    pub(crate) fn command(&self, program: &str) -> Command {
        slurm_command(&self.conf, program)
    }

    /// Runs `program ARGS` against this cluster and returns its stdout; fails with its
    /// stderr.
    pub(crate) fn run(&self, program: &str, args: &[&str]) -> Result<String> {
        output(self.command(program).args(args))
    }

    /// The fields of `scontrol show job ID`, one map per job (an array gives one per task).
    pub(crate) fn jobs(&self, id: &str) -> Result<Vec<Vec<(String, String)>>> {
        let text = self.run("scontrol", &["-o", "show", "job", id])?;
        Ok(text
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                l.split_whitespace()
                    .filter_map(|kv| kv.split_once('='))
                    .map(|(k, v)| (k.to_owned(), v.to_owned()))
                    .collect()
            })
            .collect())
    }

    /// One field of the one job `id`, e.g. `JobState`.
    pub(crate) fn job_field(&self, id: &str, field: &str) -> Result<String> {
        let jobs = self.jobs(id)?;
        let [job] = jobs.as_slice() else {
            bail!("`scontrol show job {id}` shows {} jobs", jobs.len())
        };
        job.iter()
            .find(|(k, _)| k == field)
            .map(|(_, v)| v.clone())
            .with_context(|| format!("job {id} has no {field}"))
    }

    /// The queue, for error messages.
    pub(crate) fn queue(&self) -> String {
        self.run("squeue", &["-a", "-t", "all"])
            .unwrap_or_else(|e| format!("squeue failed: {e:#}"))
    }

    /// The last lines of every daemon's output, for error messages.
    pub(crate) fn log_tails(&self) -> String {
        let mut text = String::new();
        for d in &self.daemons {
            let log = fs::read_to_string(&d.log).unwrap_or_default();
            let lines: Vec<&str> = log.lines().collect();
            let _ = write!(text, "\n--- {} ({}):", d.name, d.log.display());
            for l in &lines[lines.len().saturating_sub(8)..] {
                let _ = write!(text, "\n{l}");
            }
        }
        text
    }

    /// Stops the daemons by their process ids, newest first: SIGTERM, then SIGKILL for one
    /// still running after ten seconds.
    fn stop(&mut self) {
        if self.daemons.iter().any(|d| d.name == "slurmctld") {
            // Jobs left by a failed check: their slurmstepd outlives slurmd otherwise.
            let _ = self.run("scancel", &["--partition", PARTITION]);
            let _ = wait_until("the jobs to end", Duration::from_secs(20), || {
                let q = self.run("squeue", &["-h", "-p", PARTITION])?;
                Ok(q.trim().is_empty())
            });
        }
        while let Some(mut d) = self.daemons.pop() {
            let pid = d.child.id();
            let _ = Command::new("kill")
                .args(["-TERM", &pid.to_string()])
                .status();
            let deadline = Instant::now() + Duration::from_secs(10);
            let status = loop {
                match d.child.try_wait() {
                    Ok(Some(status)) => break Some(status),
                    Ok(None) if Instant::now() < deadline => sleep(Duration::from_millis(100)),
                    _ => {
                        let _ = d.child.kill();
                        break d.child.wait().ok();
                    }
                }
            };
            match status {
                Some(s) => eprintln!("stopped {} (pid {pid}, {s})", d.name),
                None => eprintln!("could not stop {} (pid {pid})", d.name),
            }
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The cluster's `slurm.conf`: one node of `cpus` CPUs, the plugins a container allows
/// (no cgroups), no accounting, finished jobs kept in `scontrol` for the whole check.
fn conf(dir: &Path, socket: &Path, node: &str, cpus: usize) -> Result<String> {
    let [ctld_port, slurmd_port] = free_ports()?;
    let d = dir.display();
    Ok(format!(
        "# The slurm check's one-node cluster (written by cargo xtask slurm-check).
ClusterName=seekcheck
SlurmctldHost={node}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire also sets how long a requeued job waits before it may start again (120 s).
AuthInfo=socket={socket},cred_expire=10
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
KillWait=5
MinJobAge=3600
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
NodeName={node} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName={PARTITION} Nodes={node} Default=YES MaxTime=INFINITE State=UP
",
        socket = socket.display(),
    ))
}

/// Two TCP ports free on 127.0.0.1 at the time of asking.
fn free_ports() -> Result<[u16; 2]> {
    let a = std::net::TcpListener::bind("127.0.0.1:0")?;
    let b = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok([a.local_addr()?.port(), b.local_addr()?.port()])
}

/// This machine's short host name, the node's name.
fn hostname() -> Result<String> {
    let name = fs::read_to_string("/proc/sys/kernel/hostname")
        .context("reading /proc/sys/kernel/hostname")?;
    let short = name.trim().split('.').next().unwrap_or_default().to_owned();
    ensure!(!short.is_empty(), "this machine has no host name");
    Ok(short)
}

/// `program` run against the cluster of `conf`, without the `SLURM_*` and `SBATCH_*`
/// variables of a job this check might itself run in.
fn slurm_command(conf: &Path, program: &str) -> Command {
    let mut cmd = Command::new(program);
    for (name, _) in std::env::vars_os() {
        let n = name.to_string_lossy();
        if n.starts_with("SLURM_") || n.starts_with("SBATCH_") {
            cmd.env_remove(&name);
        }
    }
    cmd.env("SLURM_CONF", conf);
    cmd
}

/// `--name=PATH`.
fn flag(name: &str, path: &Path) -> OsString {
    let mut f = OsString::from(format!("{name}="));
    f.push(path);
    f
}

/// The stdout of `cmd`; fails with its stderr on a non-zero exit.
pub(crate) fn output(cmd: &mut Command) -> Result<String> {
    let out = cmd
        .stdin(Stdio::null())
        .output()
        .with_context(|| format!("running {}", cmd.get_program().to_string_lossy()))?;
    ensure!(
        out.status.success(),
        "`{} {}` failed ({}): {}",
        cmd.get_program().to_string_lossy(),
        cmd.get_args()
            .map(|a| a.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr).trim()
    );
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Polls `ready` every 200 ms until it holds; fails after `timeout`, naming `what`.
pub(crate) fn wait_until(
    what: &str,
    timeout: Duration,
    mut ready: impl FnMut() -> Result<bool>,
) -> Result<()> {
    let deadline = Instant::now() + timeout;
    loop {
        if ready()? {
            return Ok(());
        }
        ensure!(
            Instant::now() < deadline,
            "timed out after {} s waiting for {what}",
            timeout.as_secs()
        );
        sleep(Duration::from_millis(200));
    }
}
