"""rememnav: the ReMemNav object-navigation agent and its deterministic voxel simulator.

The classes come from the native module ``rememnav._native`` (Rust, pyo3); this package adds
:func:`evaluate`'s keyword arguments (over the typed evaluation library) and the Habitat helpers in :mod:`rememnav.habitat`.

Conventions (the same as the Rust crates): metres, seconds and radians; world frame right-handed
with +Z up and the floor at z = 0; yaw counter-clockwise from +X; the six views
α = 30, 90, 150, 210, 270, 330 degrees clockwise from the heading; depth is z-depth along the
optical axis in metres (0 = no hit).
"""

from __future__ import annotations

import numbers
import os
import shutil
import sys
import tempfile
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from . import _native, habitat
from ._native import (
    Agent,
    AgentConfig,
    AgentError,
    BackendError,
    BackendTransientError,
    Episode,
    EpisodeSet,
    EvalReport,
    MoveAction,
    Observation,
    OpenAiReasoner,
    OracleReasoner,
    OracleTagger,
    Pose,
    RamTagger,
    RememnavError,
    Scene,
    SceneFileError,
    SetupError,
    Simulator,
    SimulatorError,
    StopAction,
    View,
    builtin_episodes,
    episode_metrics,
    load_episodes,
    soft_spl,
    spl,
    success,
)

__version__: str = _native.__version__

__all__ = [
    "Agent",
    "AgentConfig",
    "AgentError",
    "BackendError",
    "BackendTransientError",
    "Episode",
    "EpisodeSet",
    "EvalReport",
    "MoveAction",
    "Observation",
    "OpenAiReasoner",
    "OracleReasoner",
    "OracleTagger",
    "Pose",
    "RamTagger",
    "RememnavError",
    "Scene",
    "SceneFileError",
    "SetupError",
    "Simulator",
    "SimulatorError",
    "StopAction",
    "View",
    "builtin_episodes",
    "episode_metrics",
    "evaluate",
    "load_episodes",
    "soft_spl",
    "spl",
    "success",
    "sweep",
]

# The `error_kind` of `rememnav eval` that each exception stands for.
RememnavError.kind = "rememnav"
SimulatorError.kind = "environment"
AgentError.kind = "agent"
BackendError.kind = "backend"
BackendTransientError.kind = "backend_transient"
SetupError.kind = "setup"

PathLike = Union[str, "os.PathLike[str]"]


def evaluate(
    episodes: Union[PathLike, EpisodeSet, None] = None,
    config: Optional[AgentConfig] = None,
    *,
    reasoner: Union[str, OracleReasoner, OpenAiReasoner, None] = None,
    tagger: Union[str, OracleTagger, RamTagger, None] = None,
    oracle_noise: Optional[str] = None,
    vlm_url: Optional[str] = None,
    vlm_model: Optional[str] = None,
    api_key_env: Optional[str] = None,
    ram_url: Optional[str] = None,
    scene_dir: Optional[PathLike] = None,
    concurrency: Optional[int] = None,
    limit: Optional[int] = None,
    categories: Optional[Sequence[str]] = None,
    scenes: Optional[Sequence[str]] = None,
    seed: Optional[int] = None,
    success_distance_m: Optional[float] = None,
    resolution: Optional[Tuple[int, int]] = None,
    shard: Union[Tuple[int, int], str, None] = None,
    max_requests: Optional[int] = None,
    max_usd: Optional[float] = None,
    prices: Optional[PathLike] = None,
    record_answers: bool = False,
    replay: Optional[PathLike] = None,
    replay_missing: Optional[str] = None,
    out: Optional[PathLike] = None,
    record: Optional[bool] = None,
    maps: Optional[bool] = None,
    fsync: bool = False,
    record_depth: bool = False,
    noise: Optional[Dict[str, Any]] = None,
    actuation_noise: Union[float, str, None] = None,
    odometry_drift: Union[float, str, None] = None,
    depth_noise: Union[float, str, None] = None,
    noise_seed: Optional[int] = None,
    progress: Optional[Callable[[Dict[str, Any]], None]] = None,
    quiet: bool = True,
) -> EvalReport:
    """Evaluates the agent on an episode set, as ``rememnav eval`` does, and returns an
    :class:`EvalReport` (``.summary``: the ``summary.json`` dict; ``.episodes``: one dict per
    episode, its ``episodes.jsonl`` line; ``.manifest``: ``config.json``; ``.table()``).

    This calls the evaluation library under ``rememnav eval`` directly (no command line in
    between): the same options give the same summary (its ``latency_ms`` aside, which is wall
    clock). It can be called any number of times in one process.

    * ``episodes``: None for the 1,000 built-in episodes, a path to an episode file, or an
      :class:`EpisodeSet` (written to the run directory as ``episodes.json.gz``, where a resumed
      run finds it again).
    * ``config``: the agent's :class:`AgentConfig`, every field of it (its ``max_steps`` is the
      run's step limit).
    * ``reasoner``: ``"oracle"`` (default), ``"openai"``, or a backend object
      (:class:`OpenAiReasoner`: its configuration; :class:`OracleReasoner`: its noise preset,
      seeded by the run seed). ``vlm_url``, ``vlm_model``, ``api_key_env`` make an
      ``OpenAiReasoner`` (the key is read from that environment variable, never passed).
    * ``tagger``: ``"oracle"``, ``"ram"``, ``"none"`` or a backend object (:class:`RamTagger`,
      :class:`OracleTagger`); ``ram_url`` makes a ``RamTagger``. Default: the oracle's with the
      oracle reasoner, RAM with a VLM.
    * ``noise``: a dict laid out as the ``[noise]`` table of ``rememnav eval --config``
      (``seed``, ``actuation``, ``odometry``, ``depth``); ``actuation_noise``,
      ``odometry_drift``, ``depth_noise``: a level (a float) or ``"field=value,…"``, over it, as
      their flags.
    * ``resolution``: ``(width, height)``; ``shard``: ``(index, count)``, 1-based, or
      ``"auto"``: from the environment of a SLURM array task or a Kubernetes Indexed Job pod
      (``REMEMNAV_SHARD_COUNT`` giving the Job's count), as ``rememnav eval --shard auto``.
    * ``out``: the run directory (kept; an existing one is resumed). Without it the run goes to a
      temporary directory that is removed afterwards, and recordings and maps default to off.
    * ``progress``: called with a dict per event (``{"event": "started", "total", "done",
      ...}``, ``{"event": "episode", "episode": {...}, "done", "successes", "total"}``,
      ``{"event": "stopping", "cause"}``) on the calling thread; an exception it raises stops
      the run (the episodes in flight are written) and is raised. Without it, and unless
      ``quiet``, a progress line goes to stderr.

    Ctrl-C (``KeyboardInterrupt``) stops starting episodes, waits for the ones in flight to be
    written and raises ``KeyboardInterrupt``; the run directory then resumes with the same
    options. The GIL is released while episodes run. Errors raise a :class:`RememnavError`
    subclass (a setup problem, such as an unknown option value, raises :class:`SetupError`;
    a value out of its bounds, ``ValueError`` naming the option). The options, with their
    ``rememnav eval`` flags and defaults:

    """
    temporary = None
    if out is None:
        temporary = tempfile.mkdtemp(prefix="rememnav-eval-")
        run_dir = os.path.join(temporary, "run")
        record = False if record is None else record
        maps = False if maps is None else maps
    else:
        run_dir = os.fspath(out)
    if progress is None and not quiet:
        progress = _print_progress
    try:
        options = _eval_options(
            run_dir,
            episodes,
            config,
            reasoner=reasoner,
            tagger=tagger,
            oracle_noise=oracle_noise,
            vlm_url=vlm_url,
            vlm_model=vlm_model,
            api_key_env=api_key_env,
            ram_url=ram_url,
            scene_dir=scene_dir,
            concurrency=concurrency,
            limit=limit,
            categories=categories,
            scenes=scenes,
            seed=seed,
            success_distance_m=success_distance_m,
            resolution=resolution,
            shard=shard,
            max_requests=max_requests,
            max_usd=max_usd,
            prices=prices,
            record_answers=record_answers,
            replay=replay,
            replay_missing=replay_missing,
            record=record,
            maps=maps,
            fsync=fsync,
            record_depth=record_depth,
            noise=noise,
            actuation_noise=actuation_noise,
            odometry_drift=odometry_drift,
            depth_noise=depth_noise,
            noise_seed=noise_seed,
        )
        return _native.evaluate(options, progress=progress)
    finally:
        if temporary is not None:
            shutil.rmtree(temporary, ignore_errors=True)


def _eval_options(
    run_dir: str,
    episodes: Union[PathLike, EpisodeSet, None] = None,
    config: Optional[AgentConfig] = None,
    *,
    reasoner: Union[str, OracleReasoner, OpenAiReasoner, None] = None,
    tagger: Union[str, OracleTagger, RamTagger, None] = None,
    vlm_url: Optional[str] = None,
    vlm_model: Optional[str] = None,
    api_key_env: Optional[str] = None,
    ram_url: Optional[str] = None,
    categories: Optional[Sequence[str]] = None,
    scenes: Optional[Sequence[str]] = None,
    **options: Any,
) -> "_native.EvalOptions":
    """The native options of :func:`evaluate`'s keywords, for the run directory ``run_dir``
    (where an :class:`EpisodeSet` is saved)."""
    if config is not None and not isinstance(config, AgentConfig):
        raise TypeError(f"config must be an AgentConfig, got {type(config).__name__}")
    if any(v is not None for v in (vlm_url, vlm_model, api_key_env)):
        if reasoner not in (None, "openai"):
            raise ValueError("vlm_url, vlm_model and api_key_env only apply with reasoner='openai'")
        reasoner = OpenAiReasoner(base_url=vlm_url, model=vlm_model, api_key_env=api_key_env)
    if ram_url is not None:
        if tagger not in (None, "ram"):
            raise ValueError("ram_url only applies with tagger='ram'")
        tagger = RamTagger(url=ram_url)
    if isinstance(episodes, EpisodeSet):
        os.makedirs(run_dir, exist_ok=True)
        path = os.path.join(run_dir, "episodes.json.gz")
        episodes.save(path)
        episodes = path
    elif episodes == "builtin":
        episodes = None
    # Paths go as they are (str or os.PathLike); the native options read both.
    return _native.EvalOptions(
        out=run_dir,
        episodes=episodes,
        config=config,
        reasoner=reasoner,
        tagger=tagger,
        categories=None if categories is None else list(categories),
        scenes=None if scenes is None else list(scenes),
        **options,
    )


def sweep(
    params: Mapping[str, Sequence[Union[int, float, bool, str]]],
    episodes: Union[PathLike, EpisodeSet, None] = None,
    config: Optional[AgentConfig] = None,
    *,
    out: PathLike,
    progress: Optional[Callable[[Dict[str, Any]], None]] = None,
    quiet: bool = True,
    **options: Any,
) -> List[Dict[str, Any]]:
    """A parameter sweep, as ``rememnav eval sweep`` runs it: every cell of the grid of
    ``params`` (an ordered mapping from a parameter name to its values; the first is the plots'
    x axis) is evaluated into its own run directory under ``out``, which a rerun resumes; then
    ``sweep.json``, ``sweep.csv``, ``sweep.png`` and ``sweep.svg`` are written in ``out``.
    Returns the rows, one dict per cell: ``cell``, each parameter's value under its name,
    ``episodes``, ``errors``, ``sr``/``spl``/``soft_spl`` with their ``…_ci95`` intervals,
    ``complete`` and ``run_dir`` (``pandas.DataFrame(rows)`` makes a table of them).

    Names: ``memory_capacity``, ``tau_theta_deg``, ``max_steps``, ``success_distance``,
    ``width``, ``height``,
    ``seed``, ``noise_seed``, ``actuation_noise``, ``odometry_drift``, ``depth_noise`` (levels),
    or a dotted numeric or boolean field of the ``[agent]`` or ``[noise]`` table
    (``"agent.sampling.ray_count"``, ``"noise.odometry.yaw_bias_rad_per_m"``). Every cell's
    options are checked before anything runs (a bad name or value raises ``ValueError``);
    cells whose options are equal run once. The other keywords are :func:`evaluate`'s, the
    base of every cell. ``progress`` gets ``{"event": "cell", "cell", "index", "cells"}`` before
    each cell, then the cell's :func:`evaluate` events. Ctrl-C stops the cell in flight as
    :func:`evaluate` does; a rerun continues from there.
    """
    if not isinstance(params, Mapping):
        raise TypeError(f"params must be a mapping from names to values, got {type(params).__name__}")
    pairs = []
    for name, values in params.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
            values = [values]
        texts = []
        for v in values:
            if isinstance(v, bool):
                texts.append("true" if v else "false")
            elif isinstance(v, numbers.Integral):  # int, numpy integers
                texts.append(str(int(v)))
            elif isinstance(v, numbers.Real):  # float, numpy floats
                texts.append(repr(float(v)))
            elif isinstance(v, str):
                texts.append(v)
            else:
                raise TypeError(f"params[{name!r}]: {v!r} is not a number, a bool or a str")
        pairs.append((str(name), texts))
    if progress is None and not quiet:
        progress = _print_progress
    run_dir = os.fspath(out)
    native = _eval_options(run_dir, episodes, config, **options)
    report = _native.sweep(native, pairs, progress=progress)
    rows = []
    for row in report["rows"]:
        flat: Dict[str, Any] = {"cell": row["cell"]}
        for v in row["values"]:
            flat[v["name"]] = v["value"]
        flat.update({k: v for k, v in row.items() if k not in ("cell", "values")})
        rows.append(flat)
    return rows


def _print_progress(event: Dict[str, Any]) -> None:
    if event["event"] == "cell":
        print(f"sweep cell {event['index']}/{event['cells']}: {event['cell']}", file=sys.stderr,
              flush=True)
    if event["event"] == "episode":
        sr = event["successes"] / event["done"] if event["done"] else 0.0
        end = "\n" if event["done"] == event["total"] else ""
        print(f"\r{event['done']}/{event['total']} episodes  SR {sr:.3f}", end=end,
              file=sys.stderr, flush=True)


def _option_lines() -> str:
    lines = []
    for o in _native.eval_options():
        default = "" if o["default"] is None else f" [default: {o['default']}]"
        lines.append(f"    * ``{o['python']}`` (``--{o['key']}``): {o['help']}{default}.")
    return "\n".join(lines) + "\n"


evaluate.__doc__ = (evaluate.__doc__ or "") + _option_lines()
