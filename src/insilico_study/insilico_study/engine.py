"""Where a study's subjects run: local processes, or the workers of a Dask cluster.

Every subject is an independent task of a plain function and its picklable job, seeded by the job
alone, so its result is the same bits whichever worker runs it and in whatever order the tasks
finish. An engine only distributes the tasks and hands each outcome back to the caller as it
arrives:

- :class:`LocalProcesses`: a pool of spawned processes on this machine (the default; what the
  study did before there was a choice). The pool lives as long as the engine, so a sweep of many
  studies pays for starting its workers once.
- :class:`DaskEngine`: the workers of a Dask distributed cluster, reached through a running
  scheduler (``--scheduler tcp://host:8786``), a :class:`distributed.LocalCluster`
  (``--cluster local``), or a SLURM/PBS allocation through dask-jobqueue (``--cluster slurm
  --cluster-config FILE``). A worker that dies mid-task has its task re-run elsewhere by the
  scheduler (up to ``distributed.scheduler.allowed-failures`` times); each task's key is unique, so
  a result is received once.

A task that raises does not stop the others: its outcome carries the error text, and the study
reports the subject by name and says it is incomplete (:class:`TaskOutcome`). Exceptions are
caught inside the task, so Dask never retries a deterministic failure.

An engine also says how much memory each of its workers has, where it knows it
(``memory_per_worker``: this machine's memory shared over the local workers, or the smallest Dask
worker's memory limit), so that a batch of subjects (``--record strides``, insilico_study.batch_study)
is sized to fit it.

Progress within a task: the task function receives a ``report(sim_s)`` callable; local workers send
reports through a queue, Dask workers as structured events (``Worker.log_event``, received by the
client's ``subscribe_topic``). Reports are best effort: a lost one only delays the progress line.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import threading
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from gait_common.config import ConfigError

__all__ = ["EngineSpec", "TaskOutcome", "Engine", "LocalProcesses", "DaskEngine", "make_engine", "CLUSTER_KINDS"]

#: --cluster values: a LocalCluster on this machine, or dask-jobqueue's SLURM or PBS cluster
CLUSTER_KINDS = ("local", "slurm", "pbs")
PROGRESS_TOPIC = "pi2aan-progress"

#: a task: fn(job, report) -> result, report(key, simulated_seconds_done)
TaskFn = Callable[[Any, Callable[[float], None]], Any]


@dataclass(frozen=True)
class EngineSpec:
    """How to run tasks (the CLI's --workers, --scheduler, --cluster and --cluster-config)."""

    workers: int | None = None
    scheduler: str | None = None
    cluster: str | None = None
    cluster_config: str | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ConfigError(f"workers = {self.workers}: expected >= 1")
        if self.scheduler and self.cluster:
            raise ConfigError("--scheduler and --cluster: expected one of them, not both")
        if self.cluster is not None and self.cluster not in CLUSTER_KINDS:
            raise ConfigError(f"--cluster = {self.cluster!r}: expected one of {', '.join(CLUSTER_KINDS)}")
        if self.cluster in ("slurm", "pbs") and not self.cluster_config:
            raise ConfigError(f"--cluster {self.cluster}: expected --cluster-config FILE (docs/study.md)")
        if self.cluster_config and self.cluster not in ("slurm", "pbs", "local"):
            raise ConfigError("--cluster-config: expected together with --cluster")


@dataclass(frozen=True)
class TaskOutcome:
    """What came back for one job: its result, or the error that ended it (traceback text)."""

    key: str
    result: Any = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _run_task(fn: TaskFn, key: str, job: Any, report: Callable[[str, float], None]) -> TaskOutcome:
    try:
        return TaskOutcome(key, fn(job, lambda sim_s: report(key, sim_s)))
    except Exception as exc:  # reported by name by the caller; never retried
        return TaskOutcome(key, error=f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}")


class Engine:
    """Runs ``fn(job, report)`` for every job; calls ``on_progress(key, sim_s)`` as tasks report."""

    name = "engine"
    workers = 1
    #: bytes of memory per worker, None where unknown
    memory_per_worker: float | None = None

    def run(self, fn: TaskFn, jobs: Iterable[tuple[str, Any]],
            on_progress: Callable[[str, float], None] | None = None) -> Iterator[TaskOutcome]:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --- local processes -------------------------------------------------------------------------

_progress_queue: Any = None  # set in each pool worker by _init_worker


def _init_worker(q: Any) -> None:
    global _progress_queue
    _progress_queue = q


def _queue_report(key: str, sim_s: float) -> None:
    if _progress_queue is not None:
        _progress_queue.put((key, sim_s))


def _pool_task(args: tuple[TaskFn, str, Any]) -> TaskOutcome:
    fn, key, job = args
    return _run_task(fn, key, job, _queue_report)


def _drain(q: Any, on_progress: Callable[[str, float], None] | None, stop: threading.Event) -> None:
    while not stop.is_set():
        try:
            key, sim_s = q.get(timeout=0.2)
        except (queue.Empty, EOFError, OSError):
            continue
        if on_progress is not None:
            on_progress(key, sim_s)


def physical_memory() -> float | None:
    """This machine's memory in bytes (None where the platform does not say)."""
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


class LocalProcesses(Engine):
    """A pool of ``workers`` spawned processes (one task runs in the caller when workers is 1)."""

    name = "local processes"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.memory_per_worker = physical_memory() / self.workers if physical_memory() else None
        self._pool: Any = None
        self._queue: Any = None

    def _start(self) -> None:
        if self._pool is None:
            ctx = multiprocessing.get_context("spawn")
            self._queue = ctx.Queue()
            self._pool = ctx.Pool(self.workers, initializer=_init_worker, initargs=(self._queue,))

    def run(self, fn, jobs, on_progress=None):
        jobs = list(jobs)
        if self.workers == 1 or len(jobs) == 1:
            for key, job in jobs:
                yield _run_task(fn, key, job, on_progress or (lambda k, s: None))
            return
        self._start()
        stop = threading.Event()
        drain = threading.Thread(target=_drain, args=(self._queue, on_progress, stop), daemon=True)
        drain.start()
        try:
            yield from self._pool.imap_unordered(_pool_task, [(fn, key, job) for key, job in jobs])
        finally:
            stop.set()
            drain.join(timeout=1.0)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None


# --- Dask -------------------------------------------------------------------------------------

def _dask_report(key: str, sim_s: float) -> None:
    try:
        from distributed import get_worker

        get_worker().log_event(PROGRESS_TOPIC, (key, sim_s))
    except (ValueError, OSError):  # not on a worker (a test calling the task directly), or its comm closed
        pass  # progress only: the task's result still reaches the client


def _dask_task(fn: TaskFn, key: str, job: Any) -> TaskOutcome:
    return _run_task(fn, key, job, _dask_report)


def load_cluster_config(path: str | Path) -> dict[str, Any]:
    """The keyword arguments of the cluster class, from a YAML mapping (docs/study.md)."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"--cluster-config {p}: no such file") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"--cluster-config {p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"--cluster-config {p}: expected a mapping of cluster options, not {type(data).__name__}")
    return data


def make_cluster(kind: str, config: dict[str, Any], workers: int | None) -> Any:
    """A Dask cluster object: LocalCluster, or dask-jobqueue's SLURMCluster/PBSCluster, scaled."""
    config = dict(config)
    if kind == "local":
        from distributed import LocalCluster

        config.setdefault("n_workers", workers or os.cpu_count() or 1)
        config.setdefault("threads_per_worker", 1)  # the closed loop is single-threaded Python
        config.setdefault("processes", True)
        config.setdefault("dashboard_address", None)
        return LocalCluster(**config)
    import dask_jobqueue

    jobs = config.pop("jobs", None)
    cls = dask_jobqueue.SLURMCluster if kind == "slurm" else dask_jobqueue.PBSCluster
    try:
        cluster = cls(**config)
    except TypeError as exc:
        raise ConfigError(f"--cluster {kind}: {exc}") from None
    cluster.scale(jobs=jobs or 1) if workers is None else cluster.scale(workers)
    return cluster


#: how long the scheduler's address may take to accept a connection, and then to greet (a Dask
#: scheduler sends its handshake as soon as it accepts: microseconds on a LAN)
CONNECT_S = 10.0
HANDSHAKE_S = 10.0


def probe_scheduler(address: str, connect_s: float = CONNECT_S, handshake_s: float = HANDSHAKE_S) -> None:
    """Check that a Dask scheduler answers at ``tcp://HOST:PORT`` before distributed's Client is
    made (which waits forever on a server that accepts and says nothing, e.g. an HTTP port):
    ValueError in one line, within ``connect_s + handshake_s``. Other schemes are left to Dask."""
    import socket

    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme != "tcp":
        return
    host, _, port_text = rest.rpartition(":")
    host = host.strip("[]")
    if not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise ConfigError(f"--scheduler {address}: expected a Dask scheduler's address tcp://HOST:PORT")
    where = f"--scheduler {address}"
    try:
        sock = socket.create_connection((host, int(port_text)), timeout=connect_s)
    except socket.gaierror as exc:
        raise ConfigError(f"{where}: unknown host {host!r} ({exc.strerror}); "
                         "expected a Dask scheduler's address") from None
    except TimeoutError:
        raise ConfigError(f"{where}: no answer within {connect_s:.0f} s (unroutable or filtered); "
                         "expected a running Dask scheduler") from None
    except OSError as exc:
        raise ConfigError(f"{where}: cannot connect ({exc.strerror or exc}); "
                         "expected a running Dask scheduler") from None
    with sock:
        sock.settimeout(handshake_s)
        try:
            greeting = sock.recv(256)
        except TimeoutError:
            greeting = None
        except OSError as exc:
            raise ConfigError(f"{where}: the connection failed ({exc.strerror or exc}); "
                             "expected a Dask scheduler") from None
    if greeting is None:
        raise ConfigError(f"{where}: something listens there but sent no Dask handshake within {handshake_s:.0f} s "
                         "(another server, e.g. HTTP or the dashboard); expected a Dask scheduler's port (8786)")
    if b"pickle-protocol" not in greeting and b"compression" not in greeting:
        raise ConfigError(f"{where}: it answered, but not as a Dask scheduler ({greeting[:16]!r}); "
                         "expected a Dask scheduler's port (8786)")


class DaskEngine(Engine):
    """The workers of a Dask cluster, through a scheduler address or a cluster object."""

    name = "dask"

    def __init__(self, scheduler: str | None = None, cluster: Any = None, timeout_s: float = 60.0) -> None:
        from distributed import Client

        self._cluster = cluster
        if scheduler:
            probe_scheduler(scheduler)
        try:
            self.client = Client(scheduler if scheduler else cluster, timeout=timeout_s)
        except OSError as exc:
            raise ConfigError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        info = self.client.scheduler_info()
        self.workers = max(1, len(info.get("workers", {})))
        limits = [w.get("memory_limit") or 0 for w in info.get("workers", {}).values()]
        self.memory_per_worker = float(min(limits)) if limits and min(limits) > 0 else None
        self.address = self.client.scheduler.address
        self._on_progress: Callable[[str, float], None] | None = None
        self.client.subscribe_topic(PROGRESS_TOPIC, self._event)

    def _event(self, event: Any) -> None:
        _, (key, sim_s) = event
        if self._on_progress is not None:
            self._on_progress(key, sim_s)

    def run(self, fn, jobs, on_progress=None):
        from distributed import as_completed

        self._on_progress = on_progress
        futures = {}
        for key, job in jobs:
            # pure=False and a key of our own: the same subject in two studies is two tasks
            fut = self.client.submit(_dask_task, fn, key, job, key=f"{key}-{os.urandom(6).hex()}", pure=False,
                                     retries=0)
            futures[fut] = key
        try:
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except Exception as exc:  # e.g. KilledWorker: the task killed every worker it ran on
                    yield TaskOutcome(futures[fut], error=f"{type(exc).__name__}: {exc}")
        finally:
            self._on_progress = None
            for fut in futures:
                fut.release()

    def close(self) -> None:
        try:
            self.client.unsubscribe_topic(PROGRESS_TOPIC)
        except (ValueError, OSError):  # never subscribed (no task ran), or the scheduler is gone
            pass
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_engine(spec: EngineSpec) -> Engine:
    """The engine the spec names: a scheduler, a cluster, or local processes (the default)."""
    if spec.scheduler:
        return DaskEngine(scheduler=spec.scheduler)
    if spec.cluster:
        config = load_cluster_config(spec.cluster_config) if spec.cluster_config else {}
        return DaskEngine(cluster=make_cluster(spec.cluster, config, spec.workers))
    return LocalProcesses(spec.workers)
