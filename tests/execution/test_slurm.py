"""The SLURM route for real (issue 12 §4): a one-node SLURM (Debian's slurmctld, slurmd and
munge, started by the fixture as root), a two-run toy campaign through dask-jobqueue
(``executor: {kind: dask, cluster: slurm}``), one SLURM job cancelled mid-run
(``scancel``): the campaign finishes in the same ``wetshear run`` and its merged dataset
equals a local run's bit for bit.

Needs root, ``apt-get install slurm-wlm munge`` and ``pip install 'wetshear[slurm]'``; the
fixture skips with the reason otherwise. Everything (munge socket and key, SLURM
configuration, state, spool, logs, ports) is private to the test; the Dask scheduler and
workers listen on the loopback interface only. ~2 minutes on a loaded 2-core machine.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from .helpers import wait_for, wetshear

DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "squeue", "scancel", "sinfo")
STEP_SLEEP = 0.2  # wall seconds per toy step: 100 steps = strain 1 = ~20 s per run


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _stop_pid(pid_file: Path) -> None:
    """SIGTERM the daemon named by ``pid_file``, SIGKILL after 10 s."""
    try:
        pid = int(pid_file.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    end = time.monotonic() + 10
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _tail(path: Path, n: int = 5) -> str:
    try:
        return " | ".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return "(no log)"


@pytest.fixture
def slurm(monkeypatch):
    """A one-node SLURM cluster of this machine; yields the ``SLURM_CONF`` path (also set
    in the environment, so ``sbatch`` and the jobs find it). Stops every job and daemon at
    the end."""
    if os.name != "posix" or os.geteuid() != 0:
        pytest.skip("a private SLURM needs root (slurmd starts jobs as their user)")
    missing = [b for b in DAEMONS + CLIENTS if not shutil.which(b)]
    if missing:
        pytest.skip(f"SLURM/munge not installed ({', '.join(missing)} missing): "
                    "apt-get install slurm-wlm munge")
    pytest.importorskip("dask_jobqueue", reason="pip install 'wetshear[slurm]'")

    # short, private paths (the munge socket path must stay below ~100 characters)
    root = Path(tempfile.mkdtemp(prefix="wetshear-slurm-"))
    os.chmod(root, 0o755)  # munged wants its socket directory reachable
    munge = root / "munge"
    munge.mkdir()
    munge.chmod(0o711)  # munged: "execute permissions for all required" on the socket dir
    key = munge / "key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o600)
    for d in ("state", "spool", "log"):
        (root / d).mkdir()
    node = subprocess.run(["slurmd", "-C"], capture_output=True, text=True)
    if node.returncode != 0 or not node.stdout.startswith("NodeName="):
        pytest.skip(f"slurmd -C failed: {node.stderr.strip()}")
    hw = node.stdout.splitlines()[0].split()  # NodeName=H CPUs=.. ... RealMemory=..
    host = hw[0].split("=", 1)[1]
    ctld_port, slurmd_port = _free_ports(2)
    conf = root / "slurm.conf"
    conf.write_text(f"""ClusterName=wetshear-test
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={munge / 'sock'}
StateSaveLocation={root / 'state'}
SlurmdSpoolDir={root / 'spool'}
SlurmctldPidFile={root / 'slurmctld.pid'}
SlurmdPidFile={root / 'slurmd.pid'}
SlurmctldLogFile={root / 'log' / 'slurmctld.log'}
SlurmdLogFile={root / 'log' / 'slurmd.log'}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
KillWait=5
InactiveLimit=0
{' '.join(hw)} NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP
""")
    monkeypatch.setenv("SLURM_CONF", str(conf))
    env = dict(os.environ, SLURM_CONF=str(conf))
    pid_files = [root / "slurmd.pid", root / "slurmctld.pid", munge / "pid"]

    def start(cmd: list[str], log: Path) -> None:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)
        if proc.returncode != 0:
            pytest.skip(f"cannot start {cmd[0]}: {proc.stderr.strip() or proc.stdout.strip()}"
                        f" ({_tail(log)})")

    try:
        start(["munged", f"--socket={munge / 'sock'}", f"--key-file={key}",
               f"--pid-file={munge / 'pid'}", f"--log-file={munge / 'log'}",
               f"--seed-file={munge / 'seed'}"], munge / "log")
        start(["slurmctld"], root / "log" / "slurmctld.log")
        wait_for(lambda: subprocess.run(["sinfo", "-h"], env=env, capture_output=True)
                 .returncode == 0, timeout=30, what="slurmctld")
        start(["slurmd"], root / "log" / "slurmd.log")

        def node_idle() -> bool:
            out = subprocess.run(["sinfo", "-h", "-N", "-o", "%T"], env=env,
                                 capture_output=True, text=True).stdout
            return out.strip().startswith("idle")

        try:
            wait_for(node_idle, timeout=60, what="an idle SLURM node")
        except AssertionError:
            pytest.skip("the SLURM node did not come up: "
                        f"{_tail(root / 'log' / 'slurmd.log')} / "
                        f"{_tail(root / 'log' / 'slurmctld.log')}")
        yield conf
    finally:
        subprocess.run(["scancel", "--full", "--partition=test"], env=env,
                       capture_output=True, timeout=30)
        end = time.monotonic() + 30  # let slurmd reap the job steps
        while time.monotonic() < end and subprocess.run(
                ["squeue", "-h"], env=env, capture_output=True, text=True).stdout.strip():
            time.sleep(0.5)
        for pid_file in pid_files:
            _stop_pid(pid_file)
        shutil.rmtree(root, ignore_errors=True)


def _campaign(path: Path, output: Path, executor: str) -> Path:
    path.write_text(f"""name: twin
engine: toy
output: {output}
base: {{N: 32, sleep: {STEP_SLEEP}}}
grid: {{mean: [0.1, 0.2]}}
stop: {{strain: 1.0}}
sample: {{every_strain: 0.05, microstructure_every_strain: 0.25}}
checkpoint: {{every_strain: 0.1, every_seconds: 300}}
executor: {executor}
""")
    return path


def _variables(path: Path) -> dict[str, np.ndarray]:
    """Every variable and coordinate of a dataset, undecoded (raw bits), except the
    wall-clock ones."""
    import xarray as xr

    with xr.open_dataset(path, decode_cf=False, mask_and_scale=False) as ds:
        return {name: ds[name].values for name in list(ds.variables)
                if "wall_time" not in name}


def _progress(run_dir: Path) -> dict:
    import json

    try:
        return json.loads((run_dir / "progress.json").read_text())
    except (OSError, ValueError):
        return {}


def _job_of(pid: int) -> str | None:
    """The SLURM job id of a worker process (its environment's ``SLURM_JOB_ID``)."""
    try:
        environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    except OSError:
        return None
    for item in environ:
        if item.startswith(b"SLURM_JOB_ID="):
            return item.split(b"=", 1)[1].decode()
    return None


@pytest.mark.slow
@pytest.mark.timeout(900)
@pytest.mark.parametrize("jobs", [2, 1], ids=["two-jobs", "one-job"])
def test_slurm_campaign_survives_a_cancelled_job_bitwise(tmp_path, toy_env, slurm, jobs):
    """Two jobs: Dask gives the killed run to the other job's worker. One job: wetshear
    starts a replacement job (before, the queued runs waited for a worker for ever)."""
    jobs_dir = tmp_path / "jobs"
    slurm_yaml = _campaign(tmp_path / "slurm.yaml", tmp_path / "out-slurm", f"""
  kind: dask
  cluster: slurm
  options:
    cores: 1
    processes: 1
    memory: 500MB
    walltime: "00:10:00"
    interface: lo                           # scheduler and workers on loopback only
    scheduler_options: {{dashboard_address: null}}
    local_directory: {tmp_path / 'dask'}
    log_directory: {jobs_dir}
    jobs: {jobs}""")
    proc = wetshear("run", slurm_yaml, wait=False)
    try:
        runs = tmp_path / "out-slurm" / "runs"

        def running_mid_way():
            for run_dir in sorted(runs.glob("*")) if runs.is_dir() else []:
                p = _progress(run_dir)
                if 0.25 <= p.get("strain", 0.0) <= 0.6 and _job_of(p.get("pid", -1)):
                    return run_dir, p
            return None

        wait_for(running_mid_way, timeout=300, what="a run half-way on a SLURM job")
        victim, progress = running_mid_way()
        job = _job_of(progress["pid"])
        subprocess.run(["scancel", job], check=True, timeout=30)
        out, _ = proc.communicate(timeout=400)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 0, out
    assert "2 done, 0 already done, 0 done by another process, 0 failed" in out, out
    # the job was killed, not stopped cleanly: the run restarted from a checkpoint elsewhere
    assert f"JOB {job} ON" in (jobs_dir / f"dask-worker-{job}.err").read_text()
    log = (victim / "log.txt").read_text()
    assert "took over stale lock" in log and "resuming from checkpoint" in log, log
    if jobs == 1:  # nothing else could have finished the campaign: a replacement job
        assert len(list(jobs_dir.glob("dask-worker-*.err"))) >= 2

    local_yaml = _campaign(tmp_path / "local.yaml", tmp_path / "out-local",
                           "{kind: local, jobs: 2}")
    done = wetshear("run", local_yaml, timeout=300)
    assert done.returncode == 0, done.output
    for yaml in (slurm_yaml, local_yaml):
        merged = wetshear("merge", yaml, timeout=300)
        assert merged.returncode == 0, merged.output
    a = _variables(tmp_path / "out-slurm" / "dataset.nc")
    b = _variables(tmp_path / "out-local" / "dataset.nc")
    assert sorted(a) == sorted(b)
    for name in a:
        assert a[name].dtype == b[name].dtype and a[name].shape == b[name].shape, name
        if a[name].dtype.kind in "fc":
            assert a[name].tobytes() == b[name].tobytes(), f"{name} differs"
        else:
            assert np.array_equal(a[name], b[name]), f"{name} differs"
