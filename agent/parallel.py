"""Deterministic evaluation episodes, in this process or in a second one.

Training and evaluation share nothing but the actor's weights: the evaluator owns its
own environment and consumes none of the training's random numbers, so a run trains
exactly the same whether evaluation runs inline (:class:`SerialEvaluator`) or in a
spawned worker process on the other core (:class:`EvalWorker`) while training goes on.

The worker is started with the ``spawn`` method (safe with torch and with simulators
that hold threads), builds its environment once from the picklable ``env_fn`` and then
answers one evaluation job at a time over a pipe. Weights travel as numpy arrays.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import pickle
import signal
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from cosim.errors import ConfigurationError, CosimError

from .ddpg import Actor

EnvFactory = Callable[[], Any]


class EvaluationError(CosimError):
    """The evaluation could not be carried out (worker failed or died)."""


@dataclass(frozen=True)
class EpisodeResult:
    """One evaluation episode.

    Attributes
    ----------
    reward : float
        Undiscounted return of the episode.
    length : int
        Agent steps taken.
    terminated, truncated : bool
        How it ended (a terminal state, or the time limit).
    info : dict
        Scalar entries of the last step's ``info`` (e.g. a failure reason).
    """

    reward: float
    length: int
    terminated: bool
    truncated: bool
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class EvalResult:
    """An evaluation of the actor as it was at training step ``step``."""

    step: int
    episodes: tuple[EpisodeResult, ...]
    wall_s: float

    @property
    def mean_reward(self) -> float:
        """Mean return over the episodes."""
        return float(np.mean([e.reward for e in self.episodes]))


def map_in_processes(fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]], workers: int,
                     on_result: Callable[[Any], None] | None = None) -> list[Any]:
    """``[fn(*job) for job in jobs]``, spread over ``workers`` spawned processes.

    The one place the project spreads work over processes (evaluation, selection, the
    results plan). ``fn`` and the jobs must be picklable; results come back in the jobs'
    order, and ``on_result`` sees each as it finishes. With ``workers`` <= 1 (or one
    job) everything runs here. A worker's exception is raised here, with its message.
    """
    if workers <= 1 or len(jobs) < 2:
        results = []
        for job in jobs:
            results.append(fn(*job))
            if on_result is not None:
                on_result(results[-1])
        return results
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=mp.get_context("spawn")) as pool:
        futures = {pool.submit(fn, *job): k for k, job in enumerate(jobs)}
        results: list[Any] = [None] * len(jobs)
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            if on_result is not None:
                on_result(results[futures[future]])
    return results


def import_ray() -> Any:
    """The ``ray`` module; a one-line ConfigurationError when Ray is not installed."""
    try:
        import ray
    except ImportError:
        raise ConfigurationError(
            "--ray needs Ray, which is not installed: pip install .[ray]") from None
    return ray


@contextlib.contextmanager
def ray_session(workers: int, address: str | None = None) -> Iterator[Any]:
    """Ray, initialised for the work inside the ``with`` block.

    Parameters
    ----------
    workers : int
        CPUs of the local cluster started for the block (``address`` None).
    address : str, optional
        A running cluster to join (``ray.init(address=...)``, e.g. ``auto`` or
        ``ray://host:10001``); its nodes must have this project installed.

    Yields
    ------
    module
        ``ray``. A cluster this call started is shut down at the block's end; one that
        was already initialised is left as it was.
    """
    ray = import_ray()
    started = not ray.is_initialized()
    if started:
        kwargs: dict[str, Any] = ({"address": address} if address else
                                  {"num_cpus": workers, "include_dashboard": False})
        ray.init(**kwargs, logging_level="error", log_to_driver=False)
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def ray_map(fn: Callable[..., Any], jobs: Sequence[tuple[Any, ...]], workers: int,
            address: str | None = None,
            on_result: Callable[[Any], None] | None = None) -> list[Any]:
    """``[fn(*job) for job in jobs]`` as Ray remote tasks, in the jobs' order.

    :func:`map_in_processes` on a Ray cluster (:func:`ray_session`'s ``workers`` and
    ``address``). ``fn`` must be a module-level function (the workers import it by name);
    a task's exception is raised here.
    """
    with ray_session(workers, address) as ray:
        task = ray.remote(num_cpus=1)(fn)
        refs = [task.remote(*job) for job in jobs]
        index = {ref: k for k, ref in enumerate(refs)}
        results: list[Any] = [None] * len(refs)
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                results[index[ref]] = ray_get(ray, ref)
                if on_result is not None:
                    on_result(results[index[ref]])
        return results


def ray_get(ray: Any, ref: Any) -> Any:
    """``ray.get(ref)``, raising a failed task's own exception rather than Ray's wrapper."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        cause = getattr(exc, "cause", None)
        if isinstance(cause, Exception):
            raise cause from None
        raise


def run_episodes(env: Any, policy: Callable[[np.ndarray], np.ndarray], seeds: Sequence[int],
                 max_steps: int | None = None) -> list[EpisodeResult]:
    """Run one deterministic episode per seed with ``policy`` and return their results.

    Parameters
    ----------
    env : gymnasium.Env
        Reset with ``reset(seed=s)`` for each seed ``s``.
    policy : callable
        ``obs -> action`` (no exploration noise).
    seeds : sequence of int
        One episode per seed; the same seeds give the same starts.
    max_steps : int, optional
        Safety cap on an episode's length, in agent steps (the env's own time limit
        normally ends it).
    """
    from .evaluation import play

    results = []
    for seed in seeds:
        total, n, terminated, truncated, info = play(env, policy, seed, max_steps=max_steps)
        results.append(EpisodeResult(total, n, terminated, truncated, _scalars(info)))
    return results


def _scalars(info: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in dict(info).items():
        if isinstance(v, bool | int | float | str | np.number | np.bool_):
            out[str(k)] = v.item() if isinstance(v, np.generic) else v
    return out


def actor_policy(actor: Actor) -> Callable[[np.ndarray], np.ndarray]:
    """Deterministic ``obs -> action`` of an actor network, float32 in [-1, 1]."""

    @torch.no_grad()
    def policy(obs: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(np.asarray(obs, dtype=np.float32))
        return actor(x).numpy()

    return policy


def _actor_from_arrays(obs_dim: int, act_dim: int, hidden: tuple[int, int],
                       weights: Mapping[str, np.ndarray]) -> Actor:
    actor = Actor(obs_dim, act_dim, hidden)
    actor.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in weights.items()})
    return actor.eval()


def actor_weights(actor: Actor) -> dict[str, np.ndarray]:
    """A detached numpy copy of the actor's weights (what travels to the evaluator)."""
    return {k: v.detach().cpu().numpy().copy() for k, v in actor.state_dict().items()}


class SerialEvaluator:
    """Evaluates inline, in the training process (one core).

    Parameters
    ----------
    env_fn : callable
        Factory of the evaluation environment (built once).
    obs_dim, act_dim : int
        Sizes of the actor.
    hidden : tuple of int
        Hidden layer sizes of the actor.
    seeds : sequence of int
        One deterministic episode per seed, the same at every evaluation.
    """

    def __init__(self, env_fn: EnvFactory, obs_dim: int, act_dim: int,
                 hidden: tuple[int, int], seeds: Sequence[int]) -> None:
        self._env = env_fn()
        self._dims = (int(obs_dim), int(act_dim), tuple(hidden))
        self.seeds = [int(s) for s in seeds]
        self._done: list[EvalResult] = []

    @property
    def busy(self) -> bool:
        return False

    def submit(self, step: int, weights: Mapping[str, np.ndarray]) -> None:
        """Evaluate the weights of training step ``step`` now."""
        t0 = time.perf_counter()
        actor = _actor_from_arrays(*self._dims, weights)
        episodes = run_episodes(self._env, actor_policy(actor), self.seeds)
        self._done.append(EvalResult(int(step), tuple(episodes), time.perf_counter() - t0))

    def poll(self) -> list[EvalResult]:
        """Finished evaluations since the last call."""
        done, self._done = self._done, []
        return done

    def drain(self) -> list[EvalResult]:
        """Wait for all pending evaluations (none here) and return the finished ones."""
        return self.poll()

    def close(self) -> None:
        close = getattr(self._env, "close", None)
        if close is not None:
            close()


def _worker_main(conn: Any, env_fn: EnvFactory, obs_dim: int, act_dim: int,
                 hidden: tuple[int, int], seeds: list[int]) -> None:
    """Body of the evaluation process: build the env once, answer jobs until told to stop.

    The parent owns the interrupt: this process ignores SIGINT (a Ctrl-C reaches the whole
    process group; the parent then stops it politely) and ends quietly when the parent is
    gone (the pipe closes), so that a killed training leaves no traceback behind.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    torch.set_num_threads(1)
    try:
        evaluator = SerialEvaluator(env_fn, obs_dim, act_dim, hidden, seeds)
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises
        conn.send(("error", -1, _describe(exc)))
        return
    try:
        conn.send(("ready", -1, None))
        while True:
            job = conn.recv()
            if job is None:
                break
            step, weights = job
            try:
                evaluator.submit(step, weights)
                reply = ("result", step, evaluator.poll()[0])
            except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises
                reply = ("error", step, _describe(exc))
            conn.send(reply)
    except (EOFError, OSError):     # the parent is gone (killed): nobody to answer
        pass
    finally:
        evaluator.close()
        conn.close()


def _describe(exc: BaseException) -> str:
    last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    where = f" (at {last[0].filename}:{last[0].lineno})" if last else ""
    return f"{type(exc).__name__}: {exc}{where}"


class EvalWorker:
    """Evaluates in a second process while training continues (both cores).

    Same interface as :class:`SerialEvaluator`. At most one job is in flight: a
    :meth:`submit` while the worker is still busy first waits for that job.

    Raises
    ------
    EvaluationError
        When ``env_fn`` cannot be pickled (use a module-level function or a
        ``functools.partial`` of one), when building the env in the worker fails, or when
        the worker fails or dies.
    """

    def __init__(self, env_fn: EnvFactory, obs_dim: int, act_dim: int,
                 hidden: tuple[int, int], seeds: Sequence[int],
                 start_timeout_s: float = 300.0) -> None:
        try:
            pickle.dumps(env_fn)
        except Exception as exc:  # noqa: BLE001
            raise EvaluationError(
                f"parallel evaluation needs a picklable env factory (a module-level function "
                f"or functools.partial of one); {env_fn!r} is not: {exc}"
            ) from None
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_worker_main, name="ddpg-eval",
            args=(child, env_fn, int(obs_dim), int(act_dim), tuple(hidden),
                  [int(s) for s in seeds]),
            daemon=True,
        )
        self._proc.start()
        child.close()
        self._pending: int | None = None
        self._done: list[EvalResult] = []
        self._closed = False
        self._started = False
        if not self._conn.poll(start_timeout_s):
            self.close()
            raise EvaluationError(f"evaluation worker did not start within {start_timeout_s} s")
        self._receive()

    @property
    def busy(self) -> bool:
        """True while a job is in flight."""
        return self._pending is not None

    def _receive(self) -> None:
        try:
            kind, step, value = self._conn.recv()
        except (EOFError, OSError):
            self._proc.join(5.0)
            code = self._proc.exitcode
            pending, self._pending = self._pending, None
            self.close()
            if not self._started:
                raise EvaluationError(
                    f"evaluation worker died while starting (exit code {code}); a script that "
                    "trains with parallel_eval must guard its entry point with "
                    "`if __name__ == '__main__':` (multiprocessing 'spawn')"
                ) from None
            raise EvaluationError(
                f"evaluation worker died (exit code {code}) while evaluating step {pending}"
            ) from None
        if kind == "error":
            self.close()
            where = "starting" if step < 0 else f"evaluating step {step}"
            raise EvaluationError(f"evaluation worker failed {where}: {value}")
        if kind == "ready":
            self._started = True
        if kind == "result":
            self._done.append(value)
            self._pending = None

    def submit(self, step: int, weights: Mapping[str, np.ndarray]) -> None:
        """Send the weights of training step ``step``; returns at once unless busy."""
        if self._closed:
            raise EvaluationError("evaluation worker is closed")
        if self._pending is not None:
            self._receive()
        self._conn.send((int(step), dict(weights)))
        self._pending = int(step)

    def poll(self) -> list[EvalResult]:
        """Finished evaluations since the last call (never blocks)."""
        if self._pending is not None and self._conn.poll():
            self._receive()
        done, self._done = self._done, []
        return done

    def drain(self) -> list[EvalResult]:
        """Wait for the job in flight, if any, and return the finished evaluations."""
        if self._pending is not None:
            self._receive()
        return self.poll()

    def close(self, timeout_s: float = 10.0) -> None:
        """Stop the worker (politely, then by force after ``timeout_s``)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._conn.send(None)
        except (OSError, ValueError, BrokenPipeError):
            pass
        self._proc.join(timeout_s)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout_s)
        self._conn.close()

    def __del__(self) -> None:
        if not getattr(self, "_closed", True):
            self.close(timeout_s=1.0)
