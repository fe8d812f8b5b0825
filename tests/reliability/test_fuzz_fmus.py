"""Fuzzing FMU files: every outcome is a usable FMU or a one-line error naming the file.

The first-order-lag test FMUs (FMI 2.0 and 3.0, compiled from ``tests/cosim/fmu_sources``
by ``tests/cosim/fmu_build.py``) are damaged (:class:`FmuCase`): not a zip (drawn bytes),
a truncated or byte-flipped archive, a zip without ``modelDescription.xml``, another
``fmiVersion``, model exchange only, no binary for this platform (or a broken one), and
drawn bytes written into ``modelDescription.xml``. :func:`run_fmu_case` opens the result
with :class:`cosim.FmuComponent` or with ``laelaps info FILE.fmu`` and classifies the
outcome; it also requires that no extracted folder is left behind. Skipped without a C
compiler.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import re
import shutil
import tempfile
import traceback
import zipfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.cosim import fmu_build

CORRECT, ERROR, OTHER = "correct", "one-line error", "other"

#: An exception of the zip reader (``zlib.error`` of a corrupt deflate stream, ...) that
#: escapes ``cosim.fmu.model.read_fmi_version``: a finding of docs/reliability.md, not
#: yet fixed there. Counted apart so that the fuzz test keeps guarding everything else;
#: ``test_corrupt_model_description_stream_is_a_one_line_error`` fails once it is fixed.
KNOWN = "other (known: zip reader error escapes read_fmi_version)"

#: The same function writes the ``fmiVersion`` it refuses into its message as is, so a
#: version holding a newline makes a message of two lines (a finding, not yet fixed).
KNOWN_VERSION = "other (known: fmiVersion with a newline in the message)"

NO_COMPILER = "no C compiler ($CC, cc or gcc): the test FMUs cannot be built"

pytestmark = pytest.mark.skipif(fmu_build.c_compiler() is None, reason=NO_COMPILER)


@dataclass(frozen=True)
class FmuCase:
    """One damaged FMU: the FMI version of the base FMU, the damage, its parameters,
    and ``via`` (``"component"``: :class:`cosim.FmuComponent`; ``"cli"``: ``laelaps
    info``)."""

    fmi: int
    damage: str
    params: tuple[Any, ...] = ()
    via: str = "component"

    def __repr__(self) -> str:
        shown = ", ".join(repr(p) if len(repr(p)) <= 50 else repr(p)[:47] + "..."
                          for p in self.params)
        return f"fmi{self.fmi}/{self.damage}({shown}) via {self.via}"


@cache
def _build_dir() -> Path:
    """Where this process compiles the base FMUs (removed when it exits)."""
    folder = Path(tempfile.mkdtemp(prefix="fuzz-fmu-build-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


@cache
def base_fmu(fmi: int) -> bytes:
    """The bytes of the valid FMI ``fmi`` C FMU (compiled once per process)."""
    return fmu_build.build_first_order(_build_dir() / f"fmi{fmi}", fmi).read_bytes()


def base_files(fmi: int) -> dict[str, bytes]:
    """The base FMU's archive members."""
    with zipfile.ZipFile(io.BytesIO(base_fmu(fmi))) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def _zip(files: dict[str, bytes | str]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, content in files.items():
            zf.writestr(name, content)
    return out.getvalue()


def damaged_bytes(case: FmuCase) -> bytes:
    """The bytes of the case's ``.fmu`` file."""
    base = base_fmu(case.fmi)
    files = base_files(case.fmi)
    md = files["modelDescription.xml"]
    binaries = {k: v for k, v in files.items() if k.startswith("binaries/")}
    if case.damage == "none":
        return base
    if case.damage == "not-zip":
        prefix, body = case.params
        return prefix + body
    if case.damage == "truncate":
        return base[: case.params[0] % (len(base) + 1)]
    if case.damage == "flip":
        offset, bit = case.params[0] % len(base), case.params[1] % 8
        return base[:offset] + bytes([base[offset] ^ (1 << bit)]) + base[offset + 1:]
    if case.damage == "no-model-description":
        return _zip({**binaries, **{name: b"x" for name in case.params[0]}})
    if case.damage == "fmi-version":
        version = case.params[0]
        new = md.replace(f'fmiVersion="{case.fmi}.0"'.encode(),
                         f"fmiVersion={_attr(version)}".encode(), 1)
        return _zip({**files, "modelDescription.xml": new})
    if case.damage == "model-exchange-only":
        if case.fmi == 2:
            xml = fmu_build.model_description_fmi2("FirstOrder2", co_simulation=False,
                                                   model_exchange=True)
            return _zip({"modelDescription.xml": xml, **binaries})
        new = md.replace(b"<CoSimulation ", b"<ModelExchange ", 1)
        new = new.replace(b' canHandleVariableCommunicationStepSize="true"', b"", 1)
        return _zip({**files, "modelDescription.xml": new})
    if case.damage == "binary":
        platform, content = case.params
        name = next(iter(binaries)).rsplit("/", 1)[1]
        others = {} if platform is None else {f"binaries/{platform}/{name}": content
                                             or next(iter(binaries.values()))}
        return _zip({"modelDescription.xml": md, **others})
    if case.damage == "deflate-garbage":        # a member's compressed data overwritten
        member = case.params[0]
        data = bytearray(_zip(files))
        with zipfile.ZipFile(io.BytesIO(bytes(data))) as zf:
            info = next(i for i in zf.infolist()
                        if i.filename == member or (member == "binary"
                                                    and i.filename.startswith("binaries/")))
        start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
        data[start:start + info.compress_size] = case.params[1] * info.compress_size
        return bytes(data)
    if case.damage == "model-description-bytes":
        offset, junk, replace = case.params
        offset %= len(md) + 1
        new = md[:offset] + junk + md[offset + (len(junk) if replace else 0):]
        return _zip({**files, "modelDescription.xml": new})
    raise ValueError(f"unknown damage {case.damage!r}")


def _attr(text: str) -> str:
    from xml.sax.saxutils import quoteattr

    return quoteattr(text)


# ------------------------------------------------------------------------ strategies
def fmu_cases(via: str = "component") -> st.SearchStrategy[FmuCase]:
    """Damaged FMUs of every kind, from the FMI 2.0 and 3.0 base FMUs."""
    fmi = st.sampled_from((2, 3))
    big = st.integers(0, 10**6)
    platforms = st.sampled_from((None, "win64", "darwin64", "linux32", "x86_64-windows",
                                 "aarch64-darwin", "aarch64-linux", "linux64", "x86_64-linux"))
    contents = st.sampled_from((None, b"", b"not an ELF file", b"\x7fELF\x02\x01\x01"))

    def make(damage: str, *params: st.SearchStrategy[Any]) -> st.SearchStrategy[FmuCase]:
        return st.builds(lambda f, *p: FmuCase(f, damage, tuple(p), via), fmi, *params)

    return st.one_of(
        make("not-zip", st.sampled_from((b"", b"PK", b"PK\x03\x04", b"PK\x05\x06")),
             st.binary(max_size=64)),
        make("truncate", big),
        make("flip", big, st.integers(0, 7)),
        make("no-model-description", st.lists(st.sampled_from((
            "readme.txt", "modeldescription.xml", "ModelDescription.xml",
            "sources/modelDescription.xml", "documentation/index.html")), max_size=3,
            unique=True)),
        make("fmi-version", st.one_of(st.sampled_from((
            "1.0", "2.0", "3.0", "2.0.1", "3.0-beta.2", "4.0", "2", "", "ü", "3.0 ")),
            st.text(max_size=6))),
        make("model-exchange-only"),
        make("binary", platforms, contents),
        make("model-description-bytes", big, st.binary(min_size=1, max_size=8),
             st.booleans()),
        make("deflate-garbage", st.sampled_from(("modelDescription.xml", "binary")),
             st.sampled_from((b"\xff", b"\x00", b"\x5a"))),
    )


# ------------------------------------------------------------------------ running a case
@dataclass
class Outcome:
    """How a case ended: ``kind`` (CORRECT, ERROR or OTHER) and a one-line detail."""

    kind: str
    detail: str = ""


def run_fmu_case(case: FmuCase, folder: Path) -> Outcome:
    """Write the damaged FMU into ``folder``, open it, and classify what happened.

    The FMU's extracted files go to a temporary folder inside ``folder`` (so that one
    left behind is seen); the FMU is terminated after a correct open.
    """
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "ünï test.fmu"
    path.write_bytes(damaged_bytes(case))
    scratch = folder / "tmp"
    scratch.mkdir()
    saved = tempfile.tempdir
    tempfile.tempdir = str(scratch)
    try:
        outcome = _through_cli(path) if case.via == "cli" else _through_component(path)
    finally:
        tempfile.tempdir = saved
    left = sorted(p.name for p in scratch.iterdir())
    if left:
        return Outcome(OTHER, f"left behind in the temporary folder: {left} "
                       f"({outcome.kind}: {outcome.detail})")
    return outcome


def _through_component(path: Path) -> Outcome:
    from cosim import CosimError, FmuComponent

    try:
        fmu = FmuComponent(path)
    except CosimError as exc:
        return _one_line(str(exc), path, type(exc).__name__)
    except Exception as exc:  # noqa: BLE001 - the point: any other exception is a finding
        return _escaped(exc, "")
    try:
        names = fmu.model_description.names()
        return Outcome(CORRECT, f"opened, {len(names)} variables")
    finally:
        fmu.terminate()


def _escaped(exc: Exception, prefix: str) -> Outcome:
    """The outcome of an exception that is not a cosim error (KNOWN or OTHER)."""
    lines = str(exc).strip().splitlines()
    detail = f"{prefix}{type(exc).__name__}: {lines[0] if lines else ''}"
    frames = {f.name for f in traceback.extract_tb(exc.__traceback__)}
    return Outcome(KNOWN if "read_fmi_version" in frames else OTHER, detail)


def _one_line(message: str, path: Path, kind: str) -> Outcome:
    if "\n" in message or "\r" in message:
        known = re.search(r" is an FMI .* FMU; FmuComponent supports", message, re.DOTALL)
        return Outcome(KNOWN_VERSION if known else OTHER, f"multi-line {kind}: {message!r}")
    if path.name not in message:
        return Outcome(OTHER, f"{kind} not naming the file: {message}")
    return Outcome(ERROR, message)


def _through_cli(path: Path) -> Outcome:
    from laelaps.cli import main

    err, out = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(["info", str(path)])
    except SystemExit as exc:
        return Outcome(OTHER, f"SystemExit {exc.code}: {err.getvalue().strip()[-200:]!r}")
    except Exception as exc:  # noqa: BLE001 - a traceback from the CLI is the finding
        return _escaped(exc, "traceback ")
    text = err.getvalue().strip()
    if code == 0:
        return Outcome(CORRECT, "described")
    lines = text.splitlines()
    if code != 2 or len(lines) != 1 or not lines[0].startswith("laelaps: error: "):
        return Outcome(OTHER, f"exit {code}, stderr {text[-300:]!r}")
    return _one_line(lines[0], path, "CLI error")


# ------------------------------------------------------------------------ tests
@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    """Compile the base FMUs and import the CLI once, outside the per-example deadline."""
    if fmu_build.c_compiler() is None:
        return
    import laelaps.cli  # noqa: F401

    base_fmu(2)
    base_fmu(3)


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("via", ["component", "cli"])
def test_the_base_fmus_open(tmp_path: Path, fmi: int, via: str) -> None:
    outcome = run_fmu_case(FmuCase(fmi, "none", (), via), tmp_path)
    assert outcome.kind == CORRECT, outcome.detail


KNOWN_BAD = [
    FmuCase(2, "not-zip", (b"", b"hello")),
    FmuCase(2, "no-model-description", (("readme.txt",),)),
    FmuCase(2, "fmi-version", ("1.0",)),
    FmuCase(3, "fmi-version", ("4.0",)),
    FmuCase(2, "model-exchange-only"),
    FmuCase(3, "model-exchange-only"),
    FmuCase(2, "binary", ("win64", None)),
    FmuCase(3, "binary", ("x86_64-windows", None)),
    FmuCase(2, "binary", (None, None)),
    FmuCase(2, "model-description-bytes", (0, b"\xff\xfe\x00", True)),
]


@pytest.mark.parametrize("via", ["component", "cli"])
@pytest.mark.parametrize("case", KNOWN_BAD, ids=repr)
def test_known_bad_fmus_are_one_line_errors(tmp_path: Path, case: FmuCase, via: str) -> None:
    case = FmuCase(case.fmi, case.damage, case.params, via)
    outcome = run_fmu_case(case, tmp_path)
    assert outcome.kind == ERROR, outcome.detail


@settings(max_examples=150, deadline=10000, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(case=fmu_cases("component") | fmu_cases("cli"))
def test_fuzzed_fmus_open_or_fail_in_one_line(tmp_path_factory: pytest.TempPathFactory,
                                              case: FmuCase) -> None:
    outcome = run_fmu_case(case, tmp_path_factory.mktemp("case"))
    assert outcome.kind in (CORRECT, ERROR), f"{case!r}: {outcome.detail}"


@pytest.mark.parametrize("via", ["component", "cli"])
def test_corrupt_model_description_stream_is_a_one_line_error(tmp_path: Path,
                                                              via: str) -> None:
    case = FmuCase(2, "deflate-garbage", ("modelDescription.xml", b"\xff"), via)
    outcome = run_fmu_case(case, tmp_path)
    assert outcome.kind == ERROR, outcome.detail


def test_a_version_with_a_newline_is_a_one_line_error(tmp_path: Path) -> None:
    outcome = run_fmu_case(FmuCase(2, "fmi-version", ("2.0\n3.0",)), tmp_path)
    assert outcome.kind == ERROR, outcome.detail


@pytest.mark.parametrize("via", ["component", "cli"])
def test_corrupt_binary_stream_is_a_one_line_error(tmp_path: Path, via: str) -> None:
    outcome = run_fmu_case(FmuCase(3, "deflate-garbage", ("binary", b"\xff"), via), tmp_path)
    assert outcome.kind == ERROR, outcome.detail
