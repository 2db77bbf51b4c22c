"""One evaluation across a Ray cluster, written as one run directory.

:func:`evaluate` takes the options of :func:`rememnav.evaluate` and runs the selected episodes
on Ray workers (actors, one per ``workers``), in small chunks handed out as workers free up: a
worker that finishes early takes the next chunk. Each worker runs the evaluation library of the
wheel (``import rememnav`` on the worker) on its chunk and sends the chunk's lines, maps and
recordings back; the driver alone writes the run directory (``config.json``, ``episodes.jsonl``,
``summary.json``, ``maps/``, ``recordings/``), the same as a run in one process of the same
options except the timings and the manifest's ``run.execution`` (which names Ray, the workers
and their hosts).

* A chunk whose task fails, or whose worker dies, runs again (``max_task_retries`` times; the
  dead worker is replaced); an episode is written once. A chunk that keeps failing is written
  as ``internal`` errors, which run again on resume.
* A driver killed and started again with the same ``out`` resumes: the episodes with a result
  are kept, the others run.
* ``max_requests`` and ``max_usd`` hold across the cluster: each chunk gets a lease of what is
  left, its worker's requests pass a gate of that size, and the driver stops handing out chunks
  when nothing is left.
* ``vlm_urls`` / ``ram_urls``: a list (assigned to workers round-robin), a dict from a node's IP
  address or host name to the URL (each worker uses its node's server), or a string: one server
  for every worker, or, with ``{node_ip}`` or ``{hostname}``, formatted on each worker. The client settings are the
  options' (``OpenAiReasoner``, ``RamTagger``, ``api_key_env`` read on each worker).

Needs ``ray`` (``pip install 'rememnav[ray]'``); ``import rememnav`` does not. Episode files and
scene directories must be at the same path on every node (a shared file system or the container
image); the built-in episodes need nothing.
"""

from __future__ import annotations

import collections
import json
import logging
import math
import os
import re
import socket
import tempfile
import urllib.parse
from typing import Any, Callable, Deque, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from . import (
    EvalReport,
    PathLike,
    SetupError,
    _eval_options,
    _native,
    _option_lines,
    _print_progress,
)

__all__ = ["evaluate"]

_log = logging.getLogger("rememnav.ray")

#: Test hook: ``<stage>:<action>:<marker>`` makes the first chunk task that finds no file at
#: ``<marker>`` create it and fail at ``<stage>`` (``before`` or ``after`` running its episodes)
#: by ``<action>`` (``raise``: an exception; ``exit``: the worker process dies).
FAULT_ENV = "REMEMNAV_RAY_FAULT"

#: Episodes in flight per worker by default: one with the oracle (each worker is a CPU), and
#: this many with a model server (the worker waits on the network).
HTTP_WORKER_CONCURRENCY = 16

ServerSpec = Union[None, str, Sequence[str], Mapping[str, str]]
Lease = Optional[Tuple[Optional[int], Optional[float]]]


def _import_ray() -> Any:
    try:
        import ray  # noqa: PLC0415 (an optional dependency)
    except ImportError as e:
        raise ImportError(
            "rememnav.ray needs Ray: pip install 'rememnav[ray]'"
        ) from e
    return ray


def _redact(url: str) -> str:
    """A URL without its credentials and query (as the manifest keeps URLs)."""
    parts = urllib.parse.urlsplit(url)
    host = parts.hostname or ""
    if parts.port is not None:
        host = f"{host}:{parts.port}"
    return urllib.parse.urlunsplit((parts.scheme, host, parts.path, "", ""))


def _server_plan(spec: ServerSpec, what: str) -> Tuple[Optional[str], List[str], Optional[str]]:
    """The URL the driver's manifest names, the URLs the execution section lists, and the
    assignment mode."""
    if spec is None:
        return None, [], None
    if isinstance(spec, str):
        mode = "template" if ("{node_ip}" in spec or "{hostname}" in spec) else "one"
        first = None if mode == "template" else spec
        return first, [_redact(spec)], mode
    if isinstance(spec, Mapping):
        if not spec:
            raise ValueError(f"{what}: an empty dict")
        urls = [str(spec[k]) for k in sorted(spec)]
        return urls[0], [_redact(u) for u in urls], "node"
    urls = [str(u) for u in spec]
    if not urls:
        raise ValueError(f"{what}: an empty list")
    return urls[0], [_redact(u) for u in urls], "round-robin"


def _for_worker(spec: ServerSpec, index: int) -> Any:
    """What worker ``index`` is given of ``spec`` (it resolves dicts and templates itself)."""
    if spec is None or isinstance(spec, (str, Mapping)):
        return None if spec is None else (dict(spec) if isinstance(spec, Mapping) else spec)
    urls = list(spec)
    return urls[index % len(urls)]


def _resolve(spec: Any, what: str, hostname: str, node_ip: str) -> Optional[str]:
    """The URL a worker on ``hostname`` / ``node_ip`` uses."""
    if spec is None:
        return None
    if isinstance(spec, dict):
        for key in (node_ip, hostname):
            if key in spec:
                return str(spec[key])
        raise ValueError(
            f"{what}: no server for this worker's node (IP {node_ip}, host {hostname}); "
            f"the dict names {sorted(spec)}"
        )
    return str(spec).replace("{node_ip}", node_ip).replace("{hostname}", hostname)


def _fault(stage: str) -> None:
    """The test hook of :data:`FAULT_ENV`."""
    value = os.environ.get(FAULT_ENV)
    if not value:
        return
    want, action, marker = value.split(":", 2)
    if want != stage:
        return
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.close(fd)
    if action == "exit":
        os._exit(1)
    raise RuntimeError(f"{FAULT_ENV}: a deliberate failure {stage} the chunk")


class _Worker:
    """A Ray actor: one ``ChunkRunner`` (the options' backends and episodes), running chunks
    on threads of its own."""

    def __init__(self, options_json: str, vlm: Any, ram: Any) -> None:
        import ray  # noqa: PLC0415 (on the worker)

        self.hostname = socket.gethostname()
        self.node_ip = ray.util.get_node_ip_address()
        options = _native.EvalOptions.from_json(options_json)
        self.vlm_url = _resolve(vlm, "vlm_urls", self.hostname, self.node_ip)
        self.ram_url = _resolve(ram, "ram_urls", self.hostname, self.node_ip)
        options = options.with_servers(vlm_url=self.vlm_url, ram_url=self.ram_url)
        self.runner = _native.ChunkRunner(options)

    def ready(self) -> Dict[str, Any]:
        return {
            "host": self.hostname,
            "node_ip": self.node_ip,
            "pid": os.getpid(),
            "vlm_url": None if self.vlm_url is None else _redact(self.vlm_url),
            "selected": self.runner.selected,
        }

    def run(self, manifest_json: str, ids: List[str], lease: Lease) -> Tuple[str, bytes]:
        _fault("before")
        with tempfile.TemporaryDirectory(prefix="rememnav-chunk-") as scratch:
            data = self.runner.run(manifest_json, ids, lease, scratch)
        _fault("after")
        return self.hostname, data

    def cancel(self) -> None:
        self.runner.cancel()


def _actor_class(ray: Any, slots: int) -> Any:
    """:class:`_Worker` as a Ray actor class running ``slots`` chunks at once, with a separate
    thread for ``ready`` and ``cancel``."""
    groups = {"ready": "control", "cancel": "control", "run": "chunks"}
    methods = {
        name: ray.method(concurrency_group=group)(getattr(_Worker, name))
        for name, group in groups.items()
    }
    cls = type("RememnavWorker", (_Worker,), methods)
    return ray.remote(concurrency_groups={"control": 1, "chunks": slots})(cls)


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _describe(ray: Any, error: BaseException) -> str:
    """One line on why a task failed: the exception the task raised, or how its worker died."""
    cause = getattr(error, "cause", None)
    if isinstance(error, ray.exceptions.RayTaskError) and cause is not None:
        text = f"{type(cause).__name__}: {cause}"
    elif isinstance(error, ray.exceptions.RayActorError):
        lines = [l.strip() for l in _ANSI.sub("", str(error)).splitlines() if l.strip()]
        if "creation task" in str(error) and lines:
            # The worker's constructor raised: its exception is the traceback's last line.
            text = "its worker could not start: " + lines[-1]
        else:
            text = "its worker died: " + (lines[0] if lines else "")
    else:
        text = f"{type(error).__name__}: {error}"
    lines = _ANSI.sub("", text).strip().splitlines()
    return (lines[0] if lines else type(error).__name__)[:500]


def _chunks(ids: Sequence[str], size: int) -> List[List[str]]:
    return [list(ids[i : i + size]) for i in range(0, len(ids), size)]


def evaluate(
    episodes: Any = None,
    config: Any = None,
    *,
    out: PathLike,
    address: Optional[str] = None,
    workers: Optional[int] = None,
    worker_cpus: float = 1.0,
    vlm_urls: ServerSpec = None,
    ram_urls: ServerSpec = None,
    chunk_size: Optional[int] = None,
    max_task_retries: int = 3,
    runtime_env: Optional[Dict[str, Any]] = None,
    progress: Optional[Callable[[Dict[str, Any]], None]] = None,
    quiet: bool = True,
    **options: Any,
) -> EvalReport:
    """Evaluates on a Ray cluster; returns the :class:`rememnav.EvalReport` of the one run
    directory ``out`` (kept; an existing one is resumed).

    * ``episodes``, ``config`` and ``**options``: as :func:`rememnav.evaluate` (not
      ``record_answers`` or ``replay``, whose log is one process's). ``concurrency`` is the
      episodes in flight on each worker (default: 1 with the oracle, 16 with a VLM).
    * ``address``: the cluster (``ray.init(address=...)``; ``None``: the one Ray is connected
      to, or a local one it starts and stops). ``runtime_env``: the workers' (environment
      variables, such as the API key ``api_key_env`` names where the nodes lack it; a ``pip``
      list), as Ray's actor option.
    * ``workers``: actors running chunks (default: the cluster's CPUs / ``worker_cpus``), each
      reserving ``worker_cpus`` CPUs.
    * ``vlm_urls``, ``ram_urls``: the model servers (see the module's help).
    * ``chunk_size``: episodes per task (default: a few tasks per episode slot, at most 16).
    * ``max_task_retries``: how often a failed chunk runs again.
    * ``progress``: called with each event dict, as for :func:`rememnav.evaluate`.

    Ctrl-C stops handing out chunks, cancels the workers' (the episodes running finish and are
    written) and raises ``KeyboardInterrupt``; the run directory resumes with the same options.
    The options of :func:`rememnav.evaluate`, with their ``rememnav eval`` flags and defaults:

    """
    ray = _import_ray()
    if max_task_retries < 0:
        raise ValueError(f"max_task_retries: at least 0, got {max_task_retries}")
    if chunk_size is not None and not 1 <= chunk_size <= 10_000:
        raise ValueError(f"chunk_size: 1 to 10000 episodes, got {chunk_size}")
    if workers is not None and workers < 1:
        raise ValueError(f"workers: at least 1, got {workers}")
    if options.get("record_answers") or options.get("replay") is not None:
        raise ValueError(
            "record_answers and replay run in one process (rememnav.evaluate), not on Ray"
        )
    if "vlm_url" in options or "ram_url" in options:
        raise ValueError("rememnav.ray.evaluate takes vlm_urls and ram_urls (lists, dicts, templates)")
    vlm_first, vlm_listed, vlm_mode = _server_plan(vlm_urls, "vlm_urls")
    ram_first, ram_listed, ram_mode = _server_plan(ram_urls, "ram_urls")
    if vlm_urls is not None:
        options.setdefault("reasoner", "openai")
    if ram_urls is not None:
        options.setdefault("tagger", "ram")
    run_dir = os.fspath(out)
    base = _eval_options(run_dir, episodes, config, **options)
    if progress is None and not quiet:
        progress = _print_progress

    started_ray = not ray.is_initialized()
    if started_ray:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        # The manifest names one server: the first, or a template as the driver's node fills it
        # in; the execution section lists them all.
        here = (socket.gethostname(), ray.util.get_node_ip_address())
        if vlm_mode == "template":
            vlm_first = _resolve(vlm_urls, "vlm_urls", *here)
        if ram_mode == "template":
            ram_first = _resolve(ram_urls, "ram_urls", *here)
        base = base.with_servers(vlm_url=vlm_first, ram_url=ram_first)
        return _drive(ray, base, workers, worker_cpus, vlm_urls, ram_urls, chunk_size,
                      max_task_retries, runtime_env, progress,
                      execution={
                          "engine": "ray",
                          "vlm_urls": vlm_listed,
                          "ram_urls": ram_listed,
                          "url_assignment": vlm_mode or ram_mode,
                      })
    finally:
        if started_ray:
            ray.shutdown()


def _drive(
    ray: Any,
    base: Any,
    workers: Optional[int],
    worker_cpus: float,
    vlm_urls: ServerSpec,
    ram_urls: ServerSpec,
    chunk_size: Optional[int],
    max_task_retries: int,
    runtime_env: Optional[Dict[str, Any]],
    progress: Optional[Callable[[Dict[str, Any]], None]],
    execution: Dict[str, Any],
) -> EvalReport:
    if workers is None:
        cpus = float(ray.cluster_resources().get("CPU", 1.0))
        workers = max(1, int(cpus // max(worker_cpus, 1e-3)))
    per_worker = base.concurrency or (1 if base.reasoner == "oracle" else HTTP_WORKER_CONCURRENCY)

    # The run directory first: bad options or a locked directory fail before any worker starts.
    execution = dict(execution, workers=workers, max_task_retries=max_task_retries)
    collector = _native.Collector(base, json.dumps(execution))
    pending = collector.pending()
    if chunk_size is None:
        chunk_size = max(1, min(16, math.ceil(len(pending) / (workers * per_worker * 4))))
    threads = min(chunk_size, per_worker)
    slots = max(1, math.ceil(per_worker / threads))
    execution["chunk_episodes"] = chunk_size
    worker_options = base.with_concurrency(threads).to_json()
    manifest = collector.manifest_json()

    actor_class = _actor_class(ray, slots)

    def start(i: int) -> Any:
        return actor_class.options(
            num_cpus=worker_cpus, max_restarts=0, runtime_env=runtime_env
        ).remote(
            worker_options, _for_worker(vlm_urls, i), _for_worker(ram_urls, i)
        )

    actors = [start(i) for i in range(workers)]
    hosts: set = set()
    try:
        try:
            infos = ray.get([a.ready.remote() for a in actors])
        except ray.exceptions.RayError as e:
            raise SetupError(f"a Ray worker: {_describe(ray, e)}") from e
        execution["hosts"] = sorted({i["host"] for i in infos})
        interrupted = _schedule(ray, collector, actors, start, manifest, pending, chunk_size,
                                slots, max_task_retries, progress, hosts)
    finally:
        for a in actors:
            ray.kill(a)
    execution["hosts"] = sorted(hosts) or execution["hosts"]
    final = collector.finish(json.dumps(execution))
    if interrupted is not None:
        raise interrupted
    final.ensure_complete()
    return final


def _schedule(
    ray: Any,
    collector: Any,
    actors: List[Any],
    start: Callable[[int], Any],
    manifest: str,
    pending: List[str],
    chunk_size: int,
    slots: int,
    max_task_retries: int,
    progress: Optional[Callable[[Dict[str, Any]], None]],
    hosts: set,
) -> Optional[BaseException]:
    """Hands out chunks and writes their results until none is left or the run stops; returns
    the exception that interrupted it (Ctrl-C, a progress callback's), if any."""
    queue: Deque[List[str]] = collections.deque(_chunks(pending, chunk_size))
    failures: Dict[Tuple[str, ...], int] = collections.defaultdict(int)
    inflight: Dict[Any, Tuple[int, Any, List[str], Lease]] = {}
    load = [0] * len(actors)
    # As many chunks at a worker as it runs at once: one more waiting there would start late
    # (Ray runs a threaded actor's queued calls behind the running ones), a tail of its own.
    depth = slots
    capacity = depth * len(actors)
    replacements = 0
    interrupted: Optional[BaseException] = None

    def emit(events: Sequence[Optional[Dict[str, Any]]]) -> None:
        for event in events:
            if event is None or progress is None or interrupted is not None:
                continue
            try:
                progress(event)
            except BaseException as e:  # noqa: BLE001 (re-raised once the run is written)
                interrupt(e)

    def interrupt(e: BaseException) -> None:
        nonlocal interrupted
        if interrupted is None:
            interrupted = e
            queue.clear()
            collector.stop("cancelled")  # the callback gets no event after the exception
            for a in actors:
                a.cancel.remote()

    def failed(i: int, actor: Any, ids: List[str], lease: Lease, error: BaseException) -> None:
        nonlocal replacements
        key = tuple(ids)
        failures[key] += 1
        # A dead worker is replaced once: its other chunks in flight fail too, after the new
        # one has taken its place.
        if (isinstance(error, ray.exceptions.RayActorError) and actors[i] is actor
                and replacements < max(1, max_task_retries) * len(actors)):
            replacements += 1
            actors[i] = start(i)
        message = f"the Ray task failed {failures[key]} times: {_describe(ray, error)}"
        _log.warning("a chunk of %d episodes (first %s): %s", len(ids), ids[0], message)
        if failures[key] <= max_task_retries and not collector.stopping:
            emit(collector.fail_chunk([], lease, ""))  # the lease counts as spent
            queue.appendleft(ids)
        else:
            emit(collector.fail_chunk(ids, lease, message))

    emit([collector.started()])
    while True:
        try:
            while queue and not collector.stopping:
                i = min(range(len(actors)), key=lambda k: load[k])
                if load[i] >= depth:
                    break
                lease = None
                if collector.budgeted:
                    lease = collector.lease(capacity - len(inflight), len(queue[0]))
                    if lease is None:
                        if not inflight:
                            emit([collector.stop("budget")])
                        break
                ids = queue.popleft()
                ref = actors[i].run.remote(manifest, ids, lease)
                inflight[ref] = (i, actors[i], ids, lease)
                load[i] += 1
            if not inflight:
                break
            done, _ = ray.wait(list(inflight), num_returns=1, timeout=0.1)
            for ref in done:
                i, actor, ids, lease = inflight.pop(ref)
                load[i] -= 1
                try:
                    host, data = ray.get(ref)
                except ray.exceptions.RayError as e:
                    failed(i, actor, ids, lease, e)
                    continue
                try:
                    events, retry = collector.accept_chunk(ids, data, lease)
                except ValueError as e:
                    failed(i, actor, ids, None, e)  # accept_chunk counted the lease as spent
                    continue
                hosts.add(host)
                emit(events)
                if retry and not collector.stopping:
                    queue.appendleft(retry)
        except KeyboardInterrupt as e:
            if interrupted is not None:
                raise  # a second Ctrl-C: stop waiting
            interrupt(e)
    return interrupted


evaluate.__doc__ = (evaluate.__doc__ or "") + _option_lines()
