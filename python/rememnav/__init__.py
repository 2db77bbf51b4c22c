"""rememnav: the ReMemNav object-navigation agent and its deterministic voxel simulator.

The classes come from the native module ``rememnav._native`` (Rust, pyo3); this package adds
:func:`evaluate`'s keyword arguments and the Habitat helpers in :mod:`rememnav.habitat`.

Conventions (the same as the Rust crates): metres, seconds and radians; world frame right-handed
with +Z up and the floor at z = 0; yaw counter-clockwise from +X; the six views
α = 30, 90, 150, 210, 270, 330 degrees clockwise from the heading; depth is z-depth along the
optical axis in metres (0 = no hit).
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
import threading
from typing import Any, Dict, Optional, Sequence, Union

from . import _native, habitat
from ._native import (
    Agent,
    AgentConfig,
    AgentError,
    BackendError,
    BackendTransientError,
    Episode,
    EpisodeSet,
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
]

# The `error_kind` of `rememnav eval` that each exception stands for.
RememnavError.kind = "rememnav"
SimulatorError.kind = "environment"
AgentError.kind = "agent"
BackendError.kind = "backend"
BackendTransientError.kind = "backend_transient"
SetupError.kind = "setup"

PathLike = Union[str, "os.PathLike[str]"]


def _flag(args: list, name: str, value: Any) -> None:
    if value is not None:
        args += [name, str(value)]


def evaluate(
    episodes: Union[PathLike, EpisodeSet, None] = None,
    config: Optional[AgentConfig] = None,
    *,
    concurrency: Optional[int] = None,
    limit: Optional[int] = None,
    categories: Optional[Sequence[str]] = None,
    scenes: Optional[Sequence[str]] = None,
    scene_dir: Optional[PathLike] = None,
    seed: Optional[int] = None,
    reasoner: Optional[str] = None,
    tagger: Optional[str] = None,
    oracle_noise: Optional[str] = None,
    vlm_url: Optional[str] = None,
    vlm_model: Optional[str] = None,
    api_key_env: Optional[str] = None,
    ram_url: Optional[str] = None,
    success_distance_m: Optional[float] = None,
    out: Optional[PathLike] = None,
    record: Optional[bool] = None,
    maps: Optional[bool] = None,
    quiet: bool = True,
    extra_args: Sequence[str] = (),
) -> Dict[str, Any]:
    """Runs ``rememnav eval`` and returns its summary (the run's ``summary.json``) as a dict.

    This is the command line's own evaluation, not a re-implementation: the same episodes and
    options give the same summary as ``rememnav eval`` (its ``latency_ms`` aside, which is wall
    clock). Each keyword is the ``rememnav eval`` option of the same name (``rememnav eval
    --help``); ``extra_args`` passes any other option verbatim (``["--max-requests", "100"]``).

    * ``episodes``: None or ``"builtin"`` for the 1,000 built-in episodes, a path to an episode
      file, or an :class:`EpisodeSet` (written to the run directory as ``episodes.json.gz``;
      ``builtin-NN`` scenes are the built-in houses, others need ``scene_dir``).
    * ``config``: the agent's settings; ``rememnav eval`` has options for K, τθ, the step limit
      and the three ablation switches only, so a config with another ``stop_distance_m`` or
      ``sampling`` raises ``ValueError``.
    * ``reasoner``: ``"oracle"`` (default) or ``"openai"`` (with ``vlm_url``, ``vlm_model``,
      ``api_key_env``); ``tagger``: ``"oracle"``, ``"ram"`` (with ``ram_url``) or ``"none"``.
    * ``out``: the run directory (kept; an existing one is resumed). Without it the run goes to a
      temporary directory that is removed afterwards, and recordings and maps default to off.

    It prints nothing on stdout (the summary is the return value); progress goes to stderr unless
    ``quiet``. The GIL is released while it runs. Errors raise a :class:`RememnavError`
    subclass (a setup problem, such as an unknown option value, raises :class:`SetupError`).
    """
    args: list = []
    temporary = None
    if out is None:
        temporary = tempfile.mkdtemp(prefix="rememnav-eval-")
        run_dir = os.path.join(temporary, "run")
        record = False if record is None else record
        maps = False if maps is None else maps
    else:
        run_dir = os.fspath(out)
    try:
        if isinstance(episodes, EpisodeSet):
            os.makedirs(run_dir, exist_ok=True)
            path = os.path.join(run_dir, "episodes.json.gz")
            episodes.save(path)
            args += ["--episodes", path]
        elif episodes is not None:
            args += ["--episodes", os.fspath(episodes)]
        if config is not None:
            if not isinstance(config, AgentConfig):
                raise TypeError(f"config must be an AgentConfig, got {type(config).__name__}")
            default = AgentConfig()
            if (config.to_dict()["sampling"] != default.to_dict()["sampling"]
                    or config.stop_distance_m != default.stop_distance_m):
                raise ValueError(
                    "config: rememnav eval has no options for stop_distance_m or sampling; "
                    "leave them at their defaults to evaluate"
                )
            args += ["--memory-capacity", str(config.memory_capacity),
                     "--tau-theta-deg", repr(config.tau_theta_deg),
                     "--max-steps", str(config.max_steps)]
            if not config.semantic_grounding:
                args.append("--no-grounding")
            if not config.memory_correction:
                args.append("--no-memory")
            if not config.target_verification:
                args.append("--no-verification")
        _flag(args, "--scene-dir", None if scene_dir is None else os.fspath(scene_dir))
        _flag(args, "--concurrency", concurrency)
        _flag(args, "--limit", limit)
        if categories is not None:
            args += ["--categories", ",".join(categories)]
        if scenes is not None:
            args += ["--scenes", ",".join(scenes)]
        _flag(args, "--seed", seed)
        _flag(args, "--reasoner", reasoner)
        _flag(args, "--tagger", tagger)
        _flag(args, "--oracle-noise", oracle_noise)
        _flag(args, "--vlm-url", vlm_url)
        _flag(args, "--vlm-model", vlm_model)
        _flag(args, "--api-key-env", api_key_env)
        _flag(args, "--ram-url", ram_url)
        _flag(args, "--success-distance", success_distance_m)
        if record is not None:
            args.append("--record" if record else "--no-record")
        if maps is not None:
            args.append("--maps" if maps else "--no-maps")
        if quiet:
            args.append("--quiet")
        args += [os.fspath(a) for a in extra_args]
        args += ["--out", run_dir]
        return _run_keeping_sigint(args)
    finally:
        if temporary is not None:
            shutil.rmtree(temporary, ignore_errors=True)


def _run_keeping_sigint(args: list) -> Dict[str, Any]:
    # `rememnav eval` installs a Ctrl-C handler (finish the episodes in flight, then stop); put
    # Python's back afterwards so that KeyboardInterrupt works again.
    main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGINT) if main else None
    try:
        return _native.evaluate_cli(args)
    finally:
        if main and previous is not None:
            signal.signal(signal.SIGINT, previous)
