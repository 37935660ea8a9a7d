"""``taichi-pend slurm-template`` against a real SLURM: the generated job array submitted in an
empty folder, one task cancelled and rerun with ``sbatch --array=i``, the shards merged and
compared bit for bit with the scan run in-process.

The fixture starts its own munged, slurmctld and slurmd (one node named after ``hostname -s``,
the node line from ``slurmd -C``) on private ports, sockets and state folders, and stops them
by process at the end.  Marked ``slurm``; it needs root and Debian's ``slurm-wlm`` and
``munge`` (``.ci/run`` installs them); without them the tests skip, saying why, unless
``TAICHI_PEND_REQUIRE_SLURM`` is set (CI sets it), when they fail.
"""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import same_data

import taichi_pend as tp
from taichi_pend._scan._scanfile import load_scan_file

pytestmark = pytest.mark.slurm

#: 3 shards of 9 cells (chunks of one cell each, so that a cancelled task has saved some), long
#: enough per task (9 cells x 400 runs x 1e5 steps of standing members: seconds) to cancel one
#: midway
SCAN_TOML = """\
omega_min = {start = 200, stop = 280, step = 10}
omega_max = [450, 500, 550]
n_sines = 10
length = 9.8
n_runs = 400
seed = 21
chunk_members = 400
"""
SHARDS = 3


def _unavailable() -> str | None:
    missing = [b for b in ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "scontrol")
               if shutil.which(b) is None and not Path("/usr/sbin", b).exists()]
    if missing:
        return f"SLURM is not installed (missing {', '.join(missing)}: Debian's slurm-wlm and munge)"
    if os.geteuid() != 0:
        return "starting slurmd needs root"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _binary(name: str) -> str:
    return shutil.which(name) or str(Path("/usr/sbin", name))


def _wait(predicate, timeout: float, what: str, poll: float = 0.2):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


class Slurm:
    """A private single-node SLURM: its environment, and helpers to submit and watch jobs."""

    def __init__(self, root: Path):
        self.root = root
        self.procs = []
        self.env = dict(os.environ, SLURM_CONF=str(root / "slurm.conf"))

    def start(self):
        r = self.root
        key = r / "munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o600)
        sock = r / "munge.socket"
        self._spawn([_binary("munged"), "--force", "-F", f"--socket={sock}", f"--key-file={key}",
                     f"--pid-file={r / 'munged.pid'}", f"--seed-file={r / 'munged.seed'}",
                     f"--log-file={r / 'munged.log'}"], "munged")
        _wait(sock.exists, 20, "munged's socket")
        host = socket.gethostname().split(".")[0]
        node = subprocess.run([_binary("slurmd"), "-C"], capture_output=True, text=True,
                              check=True).stdout.splitlines()[0]
        for d in ("state", "spool"):
            (r / d).mkdir()
        (r / "slurm.conf").write_text("\n".join([
            "ClusterName=taichipend", f"SlurmctldHost={host}", "SlurmUser=root", "SlurmdUser=root",
            "AuthType=auth/munge", f"AuthInfo=socket={sock}",
            f"StateSaveLocation={r / 'state'}", f"SlurmdSpoolDir={r / 'spool'}",
            f"SlurmctldPidFile={r / 'slurmctld.pid'}", f"SlurmdPidFile={r / 'slurmd.pid'}",
            f"SlurmctldLogFile={r / 'slurmctld.log'}", f"SlurmdLogFile={r / 'slurmd.log'}",
            f"SlurmctldPort={_free_port()}", f"SlurmdPort={_free_port()}",
            "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none", "SelectType=select/cons_tres",
            "SelectTypeParameters=CR_Core", "MpiDefault=none", "ReturnToService=2", "SchedulerType=sched/backfill",
            "JobAcctGatherType=jobacct_gather/none", "MinJobAge=3600",
            f"{node} State=UNKNOWN", f"PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP", ""]))
        self._spawn([_binary("slurmctld"), "-D", "-f", str(r / "slurm.conf")], "slurmctld")
        self._spawn([_binary("slurmd"), "-D", "-f", str(r / "slurm.conf")], "slurmd")
        _wait(lambda: "idle" in self.run("sinfo", "-h", "-o", "%T", check=False).stdout, 60, "an idle node")

    def _spawn(self, cmd, name):
        log = open(self.root / f"{name}.out", "w")  # noqa: SIM115 (closed with the process)
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env, start_new_session=True)
        self.procs.append((name, proc, log))

    def stop(self):
        for _, proc, log in reversed(self.procs):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
                try:
                    proc.wait(15)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
            log.close()

    def run(self, *cmd, check=True, cwd=None):
        return subprocess.run(cmd, capture_output=True, text=True, env=self.env, check=check, cwd=cwd)

    def states(self, job: str) -> dict:
        """{task id: state} of an array job (states of ended tasks included)."""
        out = self.run("scontrol", "-o", "show", "job", job, check=False).stdout
        states = {}
        for line in out.splitlines():
            fields = dict(f.split("=", 1) for f in line.split() if "=" in f)
            if "ArrayTaskId" in fields and fields["ArrayTaskId"].isdigit():
                states[int(fields["ArrayTaskId"])] = fields["JobState"]
        return states

    def wait_ended(self, job: str, tasks, timeout=300) -> dict:
        ended = {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY", "BOOT_FAIL"}
        return _wait(lambda: (s := self.states(job)) and set(tasks) <= set(s) and all(s[t] in ended for t in tasks)
                     and s, timeout, f"the tasks {sorted(tasks)} of job {job} to end", poll=0.5)

    def diagnostics(self) -> str:
        return "\n".join(f"--- {p.name}:\n{p.read_text()[-3000:]}" for p in sorted(self.root.glob("*.log")))


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    why = _unavailable()
    if why:
        if os.environ.get("TAICHI_PEND_REQUIRE_SLURM"):
            pytest.fail(f"TAICHI_PEND_REQUIRE_SLURM is set but {why}")
        pytest.skip(why)
    cluster = Slurm(tmp_path_factory.mktemp("slurm"))
    try:
        cluster.start()
        yield cluster
    finally:
        cluster.stop()


def _sbatch(slurm, script, *args, cwd) -> str:
    out = slurm.run("sbatch", "--parsable", *args, str(script), cwd=cwd).stdout.strip()
    return out.split(";")[0]


def test_the_array_runs_on_first_submit_and_a_rerun_task_resumes(slurm, tmp_path):
    work = tmp_path / "empty"
    work.mkdir()
    (work / "scan.toml").write_text(SCAN_TOML)
    template = subprocess.run([sys.executable, "-m", "taichi_pend", "slurm-template", "scan.toml", "--shards",
                               str(SHARDS), "--cpus", "1", "--time", "00:30:00"], cwd=work, capture_output=True,
                              text=True, check=True)
    script = work / "scan.sbatch"
    script.write_text(template.stdout)
    assert sorted(p.name for p in work.iterdir()) == ["scan.sbatch", "scan.toml"], "the template wrote files"

    job = _sbatch(slurm, script, cwd=work)
    checkpoint = work / "shards" / "shard-1.nc.checkpoint"
    # cancel task 1 once it has saved a chunk (a cell) and before it is done
    _wait(lambda: list(checkpoint.glob("chunk-*.npz")) or slurm.states(job).get(1) not in (None, "PENDING", "RUNNING"),
          240, "task 1's first chunk", poll=0.05)
    assert slurm.states(job).get(1) == "RUNNING", f"task 1 ended before it could be cancelled: {slurm.states(job)}"
    slurm.run("scancel", f"{job}_1")
    states = slurm.wait_ended(job, range(SHARDS))
    assert states[0] == states[2] == "COMPLETED", f"first submit: {states}\n{slurm.diagnostics()}"
    assert states[1] == "CANCELLED", states
    saved = len(list(checkpoint.glob("chunk-*.npz")))
    assert 0 < saved < 9 and not (work / "shards" / "shard-1.nc").exists(), f"{saved} of 9 cells saved"

    rerun = _sbatch(slurm, script, "--array=1", cwd=work)
    assert slurm.wait_ended(rerun, [1])[1] == "COMPLETED", slurm.diagnostics()
    logs = {p.name: p.read_text() for p in work.glob("*.out")}
    assert len(logs) == 4, f"one log per task and run, none overwritten: {sorted(logs)}"
    resumed = f"resuming with {saved * 400:,} of 3,600 members already done"
    assert any("shard 1/3" in text and resumed in text for name, text in logs.items()
               if name.startswith(f"scan-{rerun}")), f"the rerun did not resume from its checkpoint: {logs}"
    assert not checkpoint.exists(), "the checkpoint stays behind after the shard is written"

    # the whole array again: every shard is done, so each task says so and neither fails nor
    # replaces its shard (a scan refuses an --out that exists)
    stamps = {p.name: p.stat().st_mtime_ns for p in (work / "shards").glob("shard-*.nc")}
    again = _sbatch(slurm, script, cwd=work)
    assert set(slurm.wait_ended(again, range(SHARDS)).values()) == {"COMPLETED"}, slurm.diagnostics()
    done = [p.read_text() for p in work.glob(f"scan-{again}_*.out")]
    assert len(done) == SHARDS and all("is done" in text for text in done), done
    assert {p.name: p.stat().st_mtime_ns for p in (work / "shards").glob("shard-*.nc")} == stamps

    merged = work / "scan.nc"
    shards = sorted(str(p) for p in (work / "shards").glob("shard-*.nc"))
    subprocess.run([sys.executable, "-m", "taichi_pend", "merge", *shards, "--out", str(merged)], cwd=work,
                   check=True, capture_output=True)
    same_data(tp.load(merged), tp.scan(**load_scan_file(work / "scan.toml")))


def test_the_script_outside_slurm_says_so_and_does_nothing(tmp_path):
    (tmp_path / "scan.toml").write_text(SCAN_TOML)
    script = subprocess.run([sys.executable, "-m", "taichi_pend", "slurm-template", "scan.toml", "--cpus", "1"],
                            cwd=tmp_path, capture_output=True, text=True, check=True).stdout
    (tmp_path / "scan.sbatch").write_text(script)
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
    out = subprocess.run(["bash", "scan.sbatch"], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "sbatch" in lines[0], out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scan.sbatch", "scan.toml"]


def test_a_dask_cluster_on_slurm_gives_the_in_process_results(slurm, tmp_path, monkeypatch):
    # dask-jobqueue's SLURMCluster as the executor: its workers are SLURM jobs of this node; a scan
    # and a threshold search through it are the in-process ones bit for bit
    if os.environ.get("TAICHI_PEND_REQUIRE_SLURM"):
        import dask_jobqueue  # the "dask" extra has it: CI must not skip this test
    else:
        dask_jobqueue = pytest.importorskip("dask_jobqueue")
    from distributed import Client

    monkeypatch.setenv("SLURM_CONF", slurm.env["SLURM_CONF"])
    scan = dict(omega_min=[200.0, 250.0], omega_max=[450.0, 550.0], n_sines=10, length=0.5, n_runs=40,
                n_steps=20_000, seed=31, chunk_members=40)
    search = dict(omega_min=300.0, omega_max=[500.0, 600.0], n_sines=10, length=0.5, n_runs=20, n_steps=20_000,
                  seed=32, chunk_members=20)
    cluster = dask_jobqueue.SLURMCluster(cores=1, processes=1, memory="2GB", walltime="00:20:00", queue="test",
                                         python=sys.executable, log_directory=str(tmp_path / "logs"),
                                         local_directory=str(tmp_path / "dask"))
    try:
        cluster.scale(jobs=2)
        with Client(cluster) as client:
            client.wait_for_workers(2, timeout=180)
            through = tp.scan(**scan, executor=client.get_executor())
            searched = tp.thresholds(**search, executor=client.get_executor())
            hosts = {w["host"] for w in client.scheduler_info()["workers"].values()}
            assert len(client.scheduler_info()["workers"]) == 2 and hosts, "two SLURM jobs, one worker each"
    finally:
        cluster.close()
    same_data(through, tp.scan(**scan))
    same_data(searched, tp.thresholds(**search))
