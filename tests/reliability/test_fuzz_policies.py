"""Fuzzing policy and checkpoint files: every outcome is a correct load or a one-line error.

A real small policy (``Actor(8, 8, (16, 16))`` exported by
:func:`agent.checkpoint.export_policy`) and a real checkpoint
(:func:`agent.checkpoint.save_checkpoint`) are damaged in the ways a disk, a copy or a
person damages them (:class:`PolicyCase`): truncated (at drawn offsets and at 0, 1, the
header boundary and the end - 1), one byte flipped, tensors of other shapes, fields of
other types, torch archive records of another torch version, metadata that does not fit
the task (checked by :func:`agent.evaluation.check_fits` against an
:class:`agent.env.EnvConfig`), and pickle payloads that run code when unpickled (which the
weights-only loader must refuse, without running them). :func:`run_policy_case` loads
the result through :func:`agent.checkpoint.load_policy` or
:func:`agent.checkpoint.load_checkpoint`, or through ``laelaps evaluate``, and classifies
the outcome: a correct load (the same actions as the original, or a loaded copy whose
changed weights were checked), a one-line error naming the file, or anything else. The
loaded file must be left as it was, with no temporary file beside it.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import pickle
import zipfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.errors import ConfigurationError

CORRECT, ERROR, OTHER = "correct", "one-line error", "other"

#: The observation and agent period of ``scenarios/ramp_up_10.toml``.
TASK_OBSERVE = ("roll", "pitch", "yaw", "wx", "wy", "wz", "y", "vy")
TASK_PERIOD = 1.0
PROJECT = Path(__file__).resolve().parents[2]

#: Names of the pickle-payload marker: unpickling the payload would create this folder.
MARKER = "unpickled-marker"


@dataclass(frozen=True)
class PolicyCase:
    """One damaged file: ``target`` (policy or checkpoint), the damage and its parameters.

    ``via`` is ``"load"`` (the Python loader, and :func:`check_fits` for a policy) or
    ``"cli"`` (``laelaps evaluate FILE scenarios/ramp_up_10.toml --plant minimal``).
    """

    target: str
    damage: str
    params: tuple[Any, ...] = ()
    via: str = "load"

    def __repr__(self) -> str:
        shown = ", ".join(_short(p) for p in self.params)
        return f"{self.target}/{self.damage}({shown}) via {self.via}"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# ------------------------------------------------------------------------ the base files
@cache
def base_policy() -> bytes:
    """The exported policy's bytes (seeded: the same in every process)."""
    import tempfile

    import torch

    from agent.checkpoint import export_policy
    from agent.ddpg import Actor

    torch.manual_seed(0)
    with tempfile.TemporaryDirectory() as tmp:
        path = export_policy(Actor(8, 8, (16, 16)), Path(tmp) / "policy.pt",
                             {"observation": list(TASK_OBSERVE), "agent_period": TASK_PERIOD,
                              "step": 1000})
        return path.read_bytes()


@cache
def base_blob() -> dict[str, Any]:
    """The policy file's dictionary."""
    import torch

    return torch.load(io.BytesIO(base_policy()), weights_only=True)


def base_payload() -> dict[str, Any]:
    """A small training checkpoint's payload (the actor's weights, counters, a config)."""
    import torch

    return {"kind": "ddpg-training", "obs_dim": 8, "act_dim": 8,
            "config": {"hidden": [16, 16]}, "agent": {"actor": dict(base_blob()["state_dict"])},
            "step": 1000, "rng": torch.ByteTensor(list(range(16)))}


@cache
def base_checkpoint() -> bytes:
    """The bytes of :func:`base_payload` saved by :func:`agent.checkpoint.save_checkpoint`."""
    import tempfile

    from agent.checkpoint import save_checkpoint

    with tempfile.TemporaryDirectory() as tmp:
        return save_checkpoint(Path(tmp) / "checkpoint.pt", base_payload()).read_bytes()


def header_boundaries(target: str) -> tuple[int, ...]:
    """Offsets where a truncation cuts at a header: the checkpoint's magic and digest
    lines, the policy archive's first record header and first data record."""
    from agent.checkpoint import CHECKPOINT_MAGIC

    if target == "checkpoint":
        head = len(CHECKPOINT_MAGIC)
        return (head, head + 64, head + 65)
    infos = zipfile.ZipFile(io.BytesIO(base_policy())).infolist()
    return (30, infos[1].header_offset, infos[-1].header_offset)


def torch_bytes(obj: Any) -> bytes:
    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


class _Payload:
    """Unpickling this creates the marker folder: code run by a loader that trusts pickles."""

    def __init__(self, folder: str) -> None:
        self.folder = folder

    def __reduce__(self) -> tuple[Any, ...]:
        return (os.mkdir, (self.folder,))


def rezip(data: bytes, replace: dict[str, bytes]) -> bytes:
    """The torch archive ``data`` with the records whose name ends in a key replaced."""
    src = zipfile.ZipFile(io.BytesIO(data))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as dst:
        for info in src.infolist():
            body = src.read(info)
            for suffix, new in replace.items():
                if info.filename.endswith(suffix):
                    body = new
            dst.writestr(info.filename, body)
    return out.getvalue()


def damaged_bytes(case: PolicyCase, folder: Path) -> bytes:
    """The bytes of the case's file (``folder`` names the marker of a pickle payload)."""
    import torch

    base = base_policy() if case.target == "policy" else base_checkpoint()
    if case.damage == "none":
        return base
    if case.damage == "truncate":
        return base[: case.params[0] % (len(base) + 1)]
    if case.damage == "flip":
        offset, bit = case.params[0] % len(base), case.params[1] % 8
        return base[:offset] + bytes([base[offset] ^ (1 << bit)]) + base[offset + 1:]
    if case.damage == "archive-record":          # another torch version's records
        record, value = case.params
        if case.target == "policy":
            return rezip(base, {record: value})
        from agent.checkpoint import CHECKPOINT_MAGIC

        return _wrap_checkpoint(rezip(base[len(CHECKPOINT_MAGIC) + 65:], {record: value}))
    if case.damage == "pickle":
        kind = case.params[0]
        payload = _Payload(str(folder / MARKER))
        body = (pickle.dumps({"format": "laelaps-ddpg-policy", "x": payload}) if kind == "raw"
                else torch_bytes({"format": "laelaps-ddpg-policy", "version": 1,
                                  "x": payload}))
        return _wrap_checkpoint(body) if case.target == "checkpoint" else body
    if case.damage == "field":                   # one policy field of another value
        key, value, rehash = case.params
        blob = dict(base_blob())
        if value == "<delete>":
            blob.pop(key, None)
        else:
            blob[key] = _materialise(value)
        if rehash and isinstance(blob.get("state_dict"), dict):
            from agent.checkpoint import _weights_digest

            with contextlib.suppress(Exception):
                blob["sha256"] = _weights_digest(blob["state_dict"])
        body = torch_bytes(blob)
        return _wrap_checkpoint(body) if case.target == "checkpoint" else body
    if case.damage == "payload-field":           # a checkpoint field, digest redone
        keys, value = case.params
        payload = {**base_payload(), "version": 1}     # as save_checkpoint writes it
        table = payload
        for k in keys[:-1]:
            table = table[k]
        if value == "<delete>":
            table.pop(keys[-1], None)
        else:
            table[keys[-1]] = _materialise(value)
        return _wrap_checkpoint(torch_bytes(payload))
    if case.damage == "shape":                   # a tensor of other sizes, digest redone
        from agent.checkpoint import _weights_digest

        name_index, shape = case.params
        blob = dict(base_blob())
        state = dict(blob["state_dict"])
        name = sorted(state)[name_index % len(state)]
        state[name] = torch.zeros(shape)
        blob["state_dict"] = state
        blob["sha256"] = _weights_digest(state)
        return torch_bytes(blob)
    if case.damage == "metadata":                # the weights as written, other metadata
        blob = {**base_blob(), "metadata": _materialise(case.params[0])}
        return torch_bytes(blob)
    raise ValueError(f"unknown damage {case.damage!r}")


def load_policy_bytes(data: bytes, folder: Path) -> Any:
    from agent.checkpoint import load_policy

    path = folder / "original.pt"
    path.write_bytes(data)
    try:
        return load_policy(path)
    finally:
        path.unlink()


def _wrap_checkpoint(body: bytes) -> bytes:
    """``body`` as a checkpoint with a correct digest: only the payload is wrong."""
    import hashlib

    from agent.checkpoint import CHECKPOINT_MAGIC

    return CHECKPOINT_MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body


def _materialise(value: Any) -> Any:
    """Drawn plain data with ``("tensor", shape)`` and ``("nan-tensor", n)`` made tensors."""
    import torch

    if isinstance(value, tuple) and value and value[0] == "tensor":
        return torch.zeros(value[1])
    if isinstance(value, tuple) and value and value[0] == "nan-tensor":
        return torch.full((value[1],), math.nan)
    if isinstance(value, list):
        return [_materialise(v) for v in value]
    if isinstance(value, dict):
        return {k: _materialise(v) for k, v in value.items()}
    return value


# ------------------------------------------------------------------------ strategies
FIELD_KEYS = ("format", "version", "obs_dim", "act_dim", "hidden", "state_dict", "sha256",
              "metadata", "torch_version", "ünïcode")
PAYLOAD_KEYS = (("kind",), ("version",), ("obs_dim",), ("act_dim",), ("config",),
                ("config", "hidden"), ("agent",), ("agent", "actor"), ("step",))
_shapes = st.lists(st.integers(0, 20), min_size=0, max_size=3).map(tuple)
_plain = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**63), 2**63 - 1),
    st.sampled_from((0, 1, 2, 8, 16, -1, 10**6)),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=10),
    st.sampled_from(("laelaps-ddpg-policy", "8", "16", "2.4.0", "1.13.1+cu117")),
    _shapes.map(lambda s: ("tensor", s)), st.integers(1, 4).map(lambda n: ("nan-tensor", n)),
)
_values = st.recursive(_plain, lambda inner: st.one_of(
    st.lists(inner, max_size=3),
    st.dictionaries(st.sampled_from(("0.weight", "0.bias", "net.0.weight", "a", "ü")), inner,
                    max_size=3)), max_leaves=6)
_metadata = st.one_of(
    st.fixed_dictionaries({}, optional={
        "observation": st.one_of(st.just(list(TASK_OBSERVE)), st.just(list(TASK_OBSERVE[:6])),
                                 st.lists(st.sampled_from(TASK_OBSERVE + ("z", "ü")),
                                          max_size=9), _plain),
        "agent_period": st.one_of(st.sampled_from((1.0, 0.5, 0.0, -1.0, 1e300, math.nan,
                                                   math.inf, "1.0", "fast", True)), _plain),
        "card": st.one_of(_values, st.fixed_dictionaries({
            "name": st.sampled_from(("p", "", 3)), "task": st.just("ramp_up_10"),
            "observation": st.sampled_from((list(TASK_OBSERVE), ["roll"], "roll", [])),
            "agent_period": st.sampled_from((1.0, 0.0, "1", math.nan)),
            "summary": st.just("s")})),
        "torch_version": st.sampled_from(("1.0.0", "9.9.9")),
    }),
    _values,
)


def policy_cases(via: str = "load") -> st.SearchStrategy[PolicyCase]:
    """Damaged policy and checkpoint files of every kind."""
    target = st.sampled_from(("policy", "checkpoint"))
    big = st.integers(0, 10**6)
    special_truncations = st.sampled_from(("policy", "checkpoint")).flatmap(
        lambda t: st.sampled_from((0, 1, len(_base(t)) - 1, *header_boundaries(t))).map(
            lambda n: PolicyCase(t, "truncate", (n,), via)))
    records = st.sampled_from(("/version", "/.format_version", "/byteorder",
                               "/.storage_alignment", "/data.pkl"))
    record_values = st.sampled_from((b"1", b"2", b"3", b"99", b"-1", b"abc", b"", b"big",
                                     b"\xff\xfe", b"\x80\x02}q\x00."))
    return st.one_of(
        st.builds(lambda t, n: PolicyCase(t, "truncate", (n,), via), target, big),
        special_truncations,
        st.builds(lambda t, n, b: PolicyCase(t, "flip", (n, b), via), target, big,
                  st.integers(0, 7)),
        st.builds(lambda t, r, v: PolicyCase(t, "archive-record", (r, v), via), target,
                  records, record_values),
        st.builds(lambda t, k: PolicyCase(t, "pickle", (k,), via), target,
                  st.sampled_from(("raw", "torch"))),
        st.builds(lambda t, k, v, r: PolicyCase(t, "field", (k, v, r), via), target,
                  st.sampled_from(FIELD_KEYS), st.one_of(_values, st.just("<delete>")),
                  st.booleans()),
        st.builds(lambda k, v: PolicyCase("checkpoint", "payload-field", (k, v), via),
                  st.sampled_from(PAYLOAD_KEYS), st.one_of(_values, st.just("<delete>"))),
        st.builds(lambda i, s: PolicyCase("policy", "shape", (i, s), via), st.integers(0, 9),
                  _shapes),
        st.builds(lambda m: PolicyCase("policy", "metadata", (m,), via), _metadata),
    )


def _base(target: str) -> bytes:
    return base_policy() if target == "policy" else base_checkpoint()


# ------------------------------------------------------------------------ running a case
@dataclass
class Outcome:
    """How a case ended: ``kind`` (CORRECT, ERROR or OTHER) and a one-line detail."""

    kind: str
    detail: str = ""


def run_policy_case(case: PolicyCase, folder: Path) -> Outcome:
    """Write the damaged file into ``folder``, load it, and classify what happened."""
    folder.mkdir(parents=True, exist_ok=True)
    data = damaged_bytes(case, folder)
    path = folder / ("checkpoint.pt" if case.target == "checkpoint" else "ünï policy.pt")
    path.write_bytes(data)
    before = set(folder.iterdir())
    outcome = (_through_cli(case, path, folder) if case.via == "cli"
               else _through_loader(case, path, data))
    if (folder / MARKER).exists():
        return Outcome(OTHER, f"the pickle payload ran ({outcome.kind}: {outcome.detail})")
    if not path.exists() or path.read_bytes() != data:
        return Outcome(OTHER, "the loaded file was changed or removed")
    left = sorted(p.name for p in set(folder.iterdir()) - before if p.name != "runs")
    if left:
        return Outcome(OTHER, f"files left beside it: {left}")
    return outcome


def _through_loader(case: PolicyCase, path: Path, data: bytes) -> Outcome:
    from agent.checkpoint import (
        CheckpointError,
        check_compatible,
        load_checkpoint,
        load_policy,
        load_training_state,
    )
    from agent.env import EnvConfig
    from agent.evaluation import check_fits

    try:
        if case.target == "checkpoint":
            payload = load_checkpoint(path)
            checked = _check_checkpoint(case, payload)
            if checked.kind == CORRECT and payload.get("kind") == "ddpg-training":
                payload, _state = load_training_state(path, ("actor",))
                check_compatible(path, payload, 8, 8, (16, 16))
            return checked
        policy = load_policy(path)
        checked = _check_policy(case, policy)
        if checked.kind != CORRECT:
            return checked
        check_fits(str(path), EnvConfig(observe=TASK_OBSERVE, agent_period=TASK_PERIOD))
        return checked
    except (CheckpointError, ConfigurationError) as exc:
        return _one_line(str(exc), path, type(exc).__name__)
    except Exception as exc:  # noqa: BLE001 - the point: any other exception is a finding
        lines = str(exc).strip().splitlines()
        return Outcome(OTHER, f"{type(exc).__name__}: {lines[0] if lines else ''}")


def _one_line(message: str, path: Path, kind: str) -> Outcome:
    if "\n" in message or "\r" in message:
        return Outcome(OTHER, f"multi-line {kind}: {message!r}")
    if str(path) not in message:
        return Outcome(OTHER, f"{kind} not naming the file: {message}")
    return Outcome(ERROR, message)


def _check_policy(case: PolicyCase, policy: Any) -> Outcome:
    """A loaded policy must act as the original, or differ only where weights did."""
    obs = np.linspace(-1.0, 1.0, policy.obs_dim, dtype=np.float32)
    action = policy(obs)
    if action.shape != (policy.act_dim,) or not np.all(np.isfinite(action)):
        return Outcome(OTHER, f"loaded, but acts {action!r}")
    if case.damage in ("none", "metadata", "archive-record", "field") or (
            case.damage == "flip" and policy.obs_dim == 8):
        original = load_policy_bytes(base_policy(), policy.path.parent)
        if policy.obs_dim == original.obs_dim and policy.act_dim == original.act_dim \
                and not np.array_equal(action, original(obs)):
            return Outcome(OTHER, "loaded with other weights than were written")
    return Outcome(CORRECT, f"loaded {policy!r}")


def _check_checkpoint(case: PolicyCase, payload: dict[str, Any]) -> Outcome:
    import torch

    original = base_blob()["state_dict"]
    actor = (payload.get("agent") or {}).get("actor") if isinstance(payload.get("agent"),
                                                                   dict) else None
    if case.damage in ("none", "flip", "truncate") and (
            actor is None or any(not torch.equal(actor[k], original[k]) for k in original)):
        return Outcome(OTHER, "checkpoint loaded with other weights than were written")
    return Outcome(CORRECT, "loaded checkpoint")


def _through_cli(case: PolicyCase, path: Path, folder: Path) -> Outcome:
    from laelaps.cli import main

    err, out = io.StringIO(), io.StringIO()
    argv = ["evaluate", str(path), str(PROJECT / "scenarios" / "ramp_up_10.toml"),
            "--plant", "minimal", "--episodes", "1", "--time-limit", "0.1", "--no-progress",
            "--out", str(folder / "runs")]
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(argv)
    except SystemExit as exc:
        return Outcome(OTHER, f"SystemExit {exc.code}: {err.getvalue().strip()[-200:]!r}")
    except Exception as exc:  # noqa: BLE001 - a traceback from the CLI is the finding
        lines = str(exc).strip().splitlines()
        return Outcome(OTHER, f"traceback {type(exc).__name__}: {lines[0] if lines else ''}")
    text = err.getvalue().strip()
    if code == 0:
        return Outcome(CORRECT, f"evaluated: {out.getvalue().strip().splitlines()[0]}")
    runs = folder / "runs"
    if runs.exists() and any(runs.iterdir()):
        return Outcome(OTHER, f"a refused evaluation left {sorted(runs.iterdir())}")
    lines = text.splitlines()
    if code != 2 or len(lines) != 1 or not lines[0].startswith("laelaps: error: "):
        return Outcome(OTHER, f"exit {code}, stderr {text[-300:]!r}")
    return _one_line(lines[0], path, "CLI error")


# ------------------------------------------------------------------------ tests
_SETTINGS = dict(database=None, suppress_health_check=[HealthCheck.too_slow,
                                                      HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    """Make the base files and import the loaders once, outside the per-example deadline."""
    import laelaps.cli  # noqa: F401
    from agent import evaluation  # noqa: F401

    base_policy()
    base_checkpoint()


def test_the_base_files_load(tmp_path: Path) -> None:
    for target in ("policy", "checkpoint"):
        outcome = run_policy_case(PolicyCase(target, "none"), tmp_path / target)
        assert outcome.kind == CORRECT, outcome.detail


@pytest.mark.parametrize("target", ["policy", "checkpoint"])
def test_truncations_at_the_boundaries_are_refused(tmp_path: Path, target: str) -> None:
    size = len(_base(target))
    for n in sorted({0, 1, size - 1, *header_boundaries(target)}):
        outcome = run_policy_case(PolicyCase(target, "truncate", (n,)), tmp_path / str(n))
        assert outcome.kind == ERROR, f"truncated at {n}: {outcome.detail}"


@pytest.mark.parametrize("target", ["policy", "checkpoint"])
@pytest.mark.parametrize("kind", ["raw", "torch"])
def test_pickle_payloads_are_refused_unrun(tmp_path: Path, target: str, kind: str) -> None:
    outcome = run_policy_case(PolicyCase(target, "pickle", (kind,)), tmp_path)
    assert outcome.kind == ERROR, outcome.detail


@settings(max_examples=300, deadline=5000, **_SETTINGS)
@given(case=policy_cases())
def test_fuzzed_files_load_or_fail_in_one_line(tmp_path_factory: pytest.TempPathFactory,
                                               case: PolicyCase) -> None:
    outcome = run_policy_case(case, tmp_path_factory.mktemp("case"))
    assert outcome.kind in (CORRECT, ERROR), f"{case!r}: {outcome.detail}"


@pytest.mark.parametrize("case", [
    PolicyCase("policy", "truncate", (1000,), "cli"),
    PolicyCase("policy", "flip", (2100, 3), "cli"),
    PolicyCase("policy", "pickle", ("torch",), "cli"),
    PolicyCase("policy", "shape", (0, (8, 9)), "cli"),
    PolicyCase("policy", "metadata", ({"observation": ["roll", "pitch"]},), "cli"),
    PolicyCase("policy", "metadata", ({"agent_period": "fast"},), "cli"),
], ids=repr)
def test_damaged_policies_through_the_cli(tmp_path: Path, case: PolicyCase) -> None:
    outcome = run_policy_case(case, tmp_path)
    assert outcome.kind == ERROR, outcome.detail
