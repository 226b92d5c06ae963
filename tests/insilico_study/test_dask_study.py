"""A study on a real Dask cluster: a `dask scheduler` and two `dask worker` processes on loopback.

The same 4 subjects as on local processes give the same summary.json, byte for byte, even when a
worker is SIGKILLed in the middle of a subject: the scheduler re-runs that subject on the other
worker, and every subject is counted exactly once.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from rostest_utils import wait_until

ROOT = Path(__file__).resolve().parents[2]
TINY = {"session_manager": {"short": dict(bsln_s=30.0, break_s=5.0, training_s=30.0, n_training=2,
                                          pt_delays_s=(5.0, 15.0), pt_s=10.0, ramp_s=5.0, bsln_window_s=20.0,
                                          pt_window_s=8.0)}}
DASK = str(Path(sys.executable).parent / "dask")
TIMEOUT = 120.0  # a loaded 2-core machine: a worker's start takes seconds, a tiny subject ~5 s


class Cluster:
    """`dask scheduler` and `dask worker` processes (no nanny: a killed worker stays dead)."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.file = tmp / "scheduler.json"
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []

    def _start(self, *args: str) -> subprocess.Popen:
        log = open(self.tmp / f"dask-{len(self.procs)}.log", "wb")
        p = subprocess.Popen([DASK, *args], stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                             env={**os.environ, "PYTHONUNBUFFERED": "1"})
        log.close()
        self.procs.append(p)
        return p

    def start(self, n_workers: int) -> str:
        self._start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                    "--scheduler-file", str(self.file))
        wait_until(lambda: self.file.exists() and self.file.stat().st_size > 0, TIMEOUT, "the scheduler file")
        for i in range(n_workers):
            self.workers.append(self._start("worker", "--scheduler-file", str(self.file), "--nthreads", "1",
                                            "--no-nanny", "--no-dashboard", "--name", f"w{i}",
                                            "--local-directory", str(self.tmp / f"w{i}")))
        return json.loads(self.file.read_text())["address"]

    def logs(self) -> str:
        return "\n".join(p.read_text(errors="replace")[-2000:] for p in sorted(self.tmp.glob("dask-*.log")))

    def stop(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(10)


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    try:
        yield c
    finally:
        c.stop()


@pytest.mark.slow
def test_dask_study_equals_the_local_one_and_survives_a_killed_worker(tmp_path, cluster):
    from insilico_study.engine import DaskEngine
    from insilico_study.study import run_study

    kw = dict(config_dir=ROOT / "config", overrides=TINY, figures=False, progress=False)
    run_study("pi2aan", 4, 3, tmp_path / "local", workers=2, **kw)

    address = cluster.start(2)
    engine = DaskEngine(scheduler=address)
    try:
        wait_until(lambda: len(engine.client.scheduler_info()["workers"]) == 2, TIMEOUT,
                   f"two workers at {address}\n{cluster.logs()}")
        worker_pids = {p.pid: p for p in cluster.workers}
        out = tmp_path / "dask"
        box: dict = {}

        def study() -> None:
            try:
                box["summary"] = run_study("pi2aan", 4, 3, out, engine=engine, **kw)
            except BaseException as exc:  # handed to the test thread
                box["error"] = exc

        th = threading.Thread(target=study)
        th.start()
        # SIGKILL the worker that is writing a subject's bag, mid-subject (its partial bag's name
        # carries the worker's pid)
        victim: dict = {}

        def writing() -> bool:
            for d in (out / "bags").glob(".subject_*.partial-*"):
                m = re.match(r"\.(subject_\d+)\.partial-(\d+)-", d.name)
                if m and int(m.group(2)) in worker_pids and any(d.rglob("*.mcap")):
                    victim.update(subject=m.group(1), pid=int(m.group(2)))
                    return True
            return "summary" in box or "error" in box

        wait_until(writing, TIMEOUT, f"a worker writing a subject\n{cluster.logs()}")
        assert victim, f"the study ended before a worker could be killed: {box}"
        os.kill(victim["pid"], signal.SIGKILL)
        worker_pids[victim["pid"]].wait(10)
        th.join(TIMEOUT * 3)
        assert not th.is_alive(), f"the study did not finish after a worker was killed\n{cluster.logs()}"
        assert "error" not in box, f"{box.get('error')!r}\n{cluster.logs()}"
    finally:
        engine.close()

    assert (out / "summary.json").read_bytes() == (tmp_path / "local" / "summary.json").read_bytes()
    timing = json.loads((out / "timing.json").read_text())
    assert timing["engine"] == "dask" and timing["subjects_run"] == 4
    assert sorted(p["subject"] for p in timing["per_subject"]) == [0, 1, 2, 3]  # each exactly once
    assert sorted(p.name for p in (out / "bags").iterdir()) == [f"subject_{i:02d}" for i in range(4)]
    assert sorted(p.name for p in (out / "subjects").iterdir()) == [f"subject_{i:02d}.json" for i in range(4)]


def test_a_scheduler_nobody_runs_is_a_clear_error(tmp_path):
    proc = subprocess.run([sys.executable, "-c", "import sys; from insilico_study.study import main; "
                           "sys.exit(main(sys.argv[1:]))", "--subjects", "1", "--out", str(tmp_path / "s"),
                           "--scheduler", "tcp://127.0.0.1:9"], capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 2, proc.stderr
    assert "pi2aan-study: --scheduler tcp://127.0.0.1:9: cannot connect" in proc.stderr


def test_cluster_options_are_checked_before_anything_runs(tmp_path):
    from insilico_study.engine import EngineSpec, load_cluster_config

    with pytest.raises(ValueError, match="expected one of them, not both"):
        EngineSpec(scheduler="tcp://x:1", cluster="local")
    with pytest.raises(ValueError, match="--cluster slurm: expected --cluster-config FILE"):
        EngineSpec(cluster="slurm")
    bad = tmp_path / "c.yaml"
    bad.write_text("- a list\n")
    with pytest.raises(ValueError, match="expected a mapping of cluster options, not list"):
        load_cluster_config(bad)
    with pytest.raises(ValueError, match="no such file"):
        load_cluster_config(tmp_path / "missing.yaml")


def test_the_documented_slurm_config_makes_a_job_script(tmp_path):
    """config/cluster_slurm.yaml (docs/study.md) is what dask-jobqueue takes; its job script is
    generated without submitting anything (no SLURM here)."""
    import dask_jobqueue

    from insilico_study.engine import load_cluster_config

    cfg = load_cluster_config(ROOT / "config" / "cluster_slurm.yaml")
    cfg.pop("jobs", None)
    with dask_jobqueue.SLURMCluster(**cfg) as c:
        script = c.job_script()
    assert "#SBATCH" in script and "--nthreads 1" in script, script
    assert "#SBATCH -t 02:00:00" in script and "#SBATCH --mem=" in script, script


@pytest.mark.slow
def test_dask_study_in_batches_equals_the_local_one(tmp_path, cluster):
    """--record strides on Dask workers: the batches (one subject each) go to the workers, which
    write the stride records; the summary is the local run's, byte for byte."""
    from insilico_study.engine import DaskEngine, EngineSpec, make_engine
    from insilico_study.study import run_study

    kw = dict(config_dir=ROOT / "config", overrides=TINY, figures=False, progress=False, record="strides",
              batch_size=1)
    with make_engine(EngineSpec(workers=1)) as eng:
        run_study("pi2aan", 2, 3, tmp_path / "local", engine=eng, **kw)
    address = cluster.start(2)
    engine = DaskEngine(scheduler=address)
    try:
        wait_until(lambda: len(engine.client.scheduler_info()["workers"]) == 2, TIMEOUT,
                   f"two workers at {address}\n{cluster.logs()}")
        run_study("pi2aan", 2, 3, tmp_path / "dask", engine=engine, **kw)
    finally:
        engine.close()
    assert (tmp_path / "dask" / "summary.json").read_bytes() == (tmp_path / "local" / "summary.json").read_bytes()
    assert sorted(p.name for p in (tmp_path / "dask" / "strides").iterdir()) == [f"subject_{i:02d}.npz"
                                                                                for i in range(2)]
