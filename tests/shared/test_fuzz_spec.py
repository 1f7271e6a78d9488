"""Input hardening (issue 7, item 1): property-based fuzzing of the loader and
the command line with random YAML and mutated example specs.

Every case must end with exit 0, 1 or 2, and with 2 print only located lines
``FILE:LINE:COL: PATH: message``; never a traceback, never a hang (each case
runs under an alarm), never a file outside ``-o``.

The suite's run is derandomised and bounded (FUZZ_EXAMPLES per property).
A long run: ``FMCC_FUZZ_LONG=20 pytest tests/shared/test_fuzz_spec.py`` (20 times
as many examples), or ``python tests/shared/test_fuzz_spec.py 20``, which also
prints how many inputs were tried and how each ended.

grasp18 takes ~5 s to analyse, so its mutants go through the loader and the
resolver (where every user-input error is raised) in the suite, and through
the whole ``check`` only in the long run; two_robot_1d's mutants go through
``compile -o`` in full.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import io
import math
import os
import re
import signal
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from conftest import ROOT  # noqa: E402

from fmcc.cli import main  # noqa: E402
from fmcc.errors import SpecError, SpecErrors, VerificationError  # noqa: E402

LONG = int(os.environ.get("FMCC_FUZZ_LONG", "1"))
FUZZ_EXAMPLES = 150 * LONG
CASE_SECONDS = 60
LOCATED = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?P<col>\d+): (?P<path>.+?): \S.*$")
#: how the cases ended, by property: outcome → count (printed by the long run)
OUTCOMES: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)


class CaseTimeout(Exception):
    pass


@contextlib.contextmanager
def time_bound(seconds: int):
    def expire(signum, frame):
        raise CaseTimeout(f"a case ran longer than {seconds} s")
    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``fmcc.cli.main`` in-process: exit code, stdout, stderr. An exception
    escaping ``main`` is a traceback the user would see: it propagates."""
    out, err = io.StringIO(), io.StringIO()
    with time_bound(CASE_SECONDS), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def assert_clean_ending(code: int, stderr: str, spec: Path) -> None:
    assert code in (0, 1, 2), f"exit {code}"
    assert "Traceback" not in stderr
    if code == 2:
        lines = stderr.splitlines()
        assert lines, "exit 2 without a message"
        for line in lines:
            match = LOCATED.match(line)
            assert match, f"not a located message: {line!r}"
            assert match["file"] == str(spec), line
            assert int(match["line"]) >= 1 and int(match["col"]) >= 1, line
    if code == 1:
        assert stderr.startswith("error: ") or stderr == "", stderr


def files_under(directory: Path) -> set[Path]:
    return {p.relative_to(directory) for p in directory.rglob("*")}


def check_spec_text(text: str | bytes, workdir: Path, label: str, command: str = "compile") -> int:
    """Write ``text`` as a spec in ``workdir``, run the command line on it
    from ``workdir`` and check that it ended cleanly and wrote only into -o."""
    for old in workdir.iterdir():
        if old.is_dir():
            import shutil
            shutil.rmtree(old)
        else:
            old.unlink()
    spec = workdir / "spec.yaml"
    spec.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    before = files_under(workdir)
    argv = ["compile", str(spec), "-o", str(workdir / "out")] if command == "compile" else \
        ["check", str(spec)]
    cwd = os.getcwd()
    os.chdir(workdir)
    try:
        code, _, stderr = run_cli(argv)
    finally:
        os.chdir(cwd)
    assert_clean_ending(code, stderr, spec)
    new = {p for p in files_under(workdir) - before if p.parts[0] != "out"}
    assert not new, f"files outside -o: {sorted(map(str, new))}"
    if code != 0:
        assert not (workdir / "out").exists(), "partial output after an error"
    OUTCOMES[label][f"exit {code}"] += 1
    return code


def check_loader(text: str, workdir: Path, label: str) -> None:
    """Load and resolve ``text``: it is accepted, or refused with located errors."""
    from fmcc.schemes.function_modes.resolve.resolve import resolve
    from fmcc.schemes import load
    spec = workdir / "spec.yaml"
    spec.write_text(text, encoding="utf-8")
    try:
        with time_bound(CASE_SECONDS):
            loaded = load(spec)
            try:
                resolve(loaded.spec)
            except (SpecError, SpecErrors) as error:
                # as the pipeline locates them (several collected: SpecErrors)
                raise loaded.locate(error) from None
    except SpecErrors as errors:
        messages = [str(e) for e in errors.errors]
    except SpecError as error:
        messages = [str(error)]
    except VerificationError:
        messages = []
    else:
        messages = []
    for message in messages:
        for line in message.splitlines() or [""]:
            assert LOCATED.match(line) and line.startswith(f"{spec}:"), f"not located: {line!r}"
    OUTCOMES[label]["refused" if messages else "accepted"] += 1


# ---------------------------------------------------------------- strategies

NAMES = ["fmcc", "name", "motors", "arms", "functions", "roles", "limits", "simulation", "x", "q_L",
         "type", "mode", "priority", "kind", "gains", "K_p", "K_v", "reference", "position"]
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.sampled_from(NAMES),
    st.sampled_from(["sin(", "q_L + ", "1/0", "__import__('os').system('true')", "x**x**x**x**x",
                     "(" * 200 + "1" + ")" * 200, "exp(1e308)", "sqrt(-1)", "q_L - q_R", "1e999",
                     "-.inf", ".nan", "0x1F", "1_000", "~", "''", "\u00e9\u4e2d"]))
yaml_data = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4)
                         | st.dictionaries(st.one_of(st.sampled_from(NAMES), st.text(max_size=8)),
                                           inner, max_size=4), max_leaves=30)


@functools.cache
def spec_text(name: str) -> str:
    """Read once: a strategy must not see the file change during a run."""
    return (ROOT / "specs" / f"{name}.yaml").read_text()


def _paths(data, prefix=()):
    yield prefix
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _paths(value, prefix + (key,))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield from _paths(value, prefix + (i,))


def _mutate_data(data, draw):
    """One structural mutation at a random node: delete, replace, rename,
    add an unknown key, duplicate or empty."""
    paths = [p for p in _paths(data) if p]
    if not paths:
        return draw(yaml_data)
    path = draw(st.sampled_from(paths))
    parent = data
    for part in path[:-1]:
        parent = parent[part]
    last = path[-1]
    operation = draw(st.sampled_from(["delete", "replace", "replace", "rename", "add", "duplicate",
                                      "empty", "scale"]))
    if operation == "delete":
        del parent[last]
    elif operation == "replace":
        parent[last] = draw(yaml_data)
    elif operation == "rename" and isinstance(parent, dict):
        parent[draw(st.sampled_from(NAMES)) + draw(st.sampled_from(["", "_", "2"]))] = parent.pop(last)
    elif operation == "add" and isinstance(parent[last], dict):
        parent[last][draw(st.sampled_from(NAMES))] = draw(scalars)
    elif operation == "duplicate" and isinstance(parent, list):
        parent.insert(last, parent[last])
    elif operation == "empty":
        parent[last] = type(parent[last])() if isinstance(parent[last], (dict, list, str)) else None
    elif operation == "scale" and isinstance(parent[last], (int, float)) and not isinstance(parent[last], bool):
        parent[last] = parent[last] * draw(st.sampled_from([-1, 0, 1e-300, 1e300, math.nan, 1.5]))
    return data


@st.composite
def mutated_spec(draw, name: str) -> str:
    """An example spec after 1-3 structural or textual mutations."""
    text = spec_text(name)
    if draw(st.booleans()):
        data = yaml.safe_load(text)
        for _ in range(draw(st.integers(1, 3))):
            data = _mutate_data(data, draw)
        return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    lines = text.splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 3))):
        operation = draw(st.sampled_from(["delete", "insert", "duplicate", "swap", "truncate", "char",
                                          "indent"]))
        i = draw(st.integers(0, len(lines) - 1))
        if operation == "delete":
            del lines[i:i + draw(st.integers(1, 5))]
        elif operation == "insert":
            lines.insert(i, draw(st.text(max_size=30)) + "\n")
        elif operation == "duplicate":
            lines.insert(i, lines[i])
        elif operation == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif operation == "truncate":
            lines = lines[:i]
        elif operation == "char" and lines[i].strip():
            k = draw(st.integers(0, len(lines[i]) - 1))
            lines[i] = lines[i][:k] + draw(st.sampled_from(list(":-[]{}&*!|>'\"#%@`\t,?x0") + [""])) \
                + lines[i][k + 1:]
        elif operation == "indent":
            lines[i] = draw(st.sampled_from(["", " ", "  ", "    ", "\t"])) + lines[i].lstrip(" ")
        if not lines:
            lines = [""]
    return "".join(lines)


random_documents = st.one_of(
    st.builds(lambda d: yaml.safe_dump(d, allow_unicode=True), yaml_data),
    st.builds(lambda d: yaml.safe_dump({**{"fmcc": 1, "name": "x"}, **d}, allow_unicode=True),
              st.dictionaries(st.sampled_from(NAMES), yaml_data, max_size=6)),
    st.text(max_size=300),
    st.binary(max_size=200),
    st.builds(lambda t, n: (t + "\n") * n, st.text(max_size=40), st.integers(0, 50)),
)

FUZZ = settings(max_examples=FUZZ_EXAMPLES, derandomize=True, deadline=None, database=None,
                suppress_health_check=list(HealthCheck))


# ---------------------------------------------------------------- properties

@FUZZ
@given(document=random_documents)
def test_random_yaml_ends_cleanly(document, tmp_path_factory):
    check_spec_text(document, _workdir(tmp_path_factory, "random"), "random YAML")


@FUZZ
@given(text=mutated_spec("two_robot_1d"))
def test_mutated_two_robot_spec_ends_cleanly_and_writes_only_into_output(text, tmp_path_factory):
    check_spec_text(text, _workdir(tmp_path_factory, "two_robot"), "mutated two_robot_1d (compile)")


@settings(FUZZ, max_examples=FUZZ_EXAMPLES // 3)
@given(text=mutated_spec("grasp18"))
def test_mutated_grasp18_spec_is_accepted_or_refused_with_located_errors(text, tmp_path_factory):
    workdir = _workdir(tmp_path_factory, "grasp18")
    if LONG > 1:
        check_spec_text(text, workdir, "mutated grasp18 (check)", command="check")
    else:
        check_loader(text, workdir, "mutated grasp18 (load, resolve)")


_WORKDIRS: dict[str, Path] = {}


def _workdir(factory, name: str) -> Path:
    if name not in _WORKDIRS:
        _WORKDIRS[name] = factory.mktemp(f"fuzz-{name}")
    return _WORKDIRS[name]


def test_the_fuzzers_reach_past_the_yaml_parser(tmp_path):
    """Not vacuous: mutants of the example specs both pass and fail validation."""
    example = settings(max_examples=60, derandomize=True, deadline=None, database=None,
                       suppress_health_check=list(HealthCheck))
    codes = collections.Counter()

    @example
    @given(text=mutated_spec("two_robot_1d"))
    def probe(text):
        codes[check_spec_text(text, tmp_path, "probe")] += 1
    probe()
    assert codes[0] > 0 and codes[2] > 0, codes


# ---------------------------------------------------------------- limits

def _cli_on(tmp_path: Path, text: str | bytes) -> tuple[int, str]:
    spec = tmp_path / "spec.yaml"
    spec.write_bytes(text if isinstance(text, bytes) else text.encode())
    code, _, stderr = run_cli(["check", str(spec)])
    assert_clean_ending(code, stderr, spec)
    return code, stderr


@pytest.mark.parametrize("text, words", [
    # a billion laughs: 9 ** 8 nodes after expansion
    ("a0: &a0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]\n" for i in range(1, 9)), "aliases"),
    # few aliases, many nodes
    ("a: &a [" + ", ".join(["0"] * 5000) + "]\n" + "".join(f"b{i}: *a\n" for i in range(20)), "nodes"),
    ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nesting"),
    ("a:\n" + "".join("  " * i + f"k{i}:\n" for i in range(1, 200)), "nesting"),
    ("a: " + "{b: " * 100 + "1" + "}" * 100 + "\n", "nesting"),
    ("a: !!python/object/apply:os.system ['echo pwned']\n", "tag"),
    ("a: !!binary aGVsbG8=\n", "tag"),
    ("<<: {a: 1}\n", "plain names"),
])
def test_hostile_yaml_is_refused_with_a_clear_message(tmp_path, text, words):
    code, stderr = _cli_on(tmp_path, text)
    assert code == 2 and words in stderr, stderr


def test_huge_file_is_refused_without_reading_it(tmp_path):
    code, stderr = _cli_on(tmp_path, "a: [" + "1, " * 600_000 + "1]\n")
    assert code == 2 and "larger than" in stderr, stderr


@pytest.mark.parametrize("content, words", [
    (b"\xff\xfe\x00a", "not UTF-8"),
    (b"", "empty"),
    (b"---\n...\n", "mapping"),
    (b"a: 1\n---\nb: 2\n", "YAML syntax error"),
    (b"- 1\n- 2\n", "mapping"),
    (b"\xef\xbb\xbffmcc: 1\n", "name"),
])
def test_odd_files_are_refused_with_a_located_message(tmp_path, content, words):
    code, stderr = _cli_on(tmp_path, content)
    assert code == 2 and words in stderr, stderr


def test_a_directory_or_missing_file_is_refused(tmp_path):
    for target in (tmp_path, tmp_path / "missing.yaml"):
        code, _, stderr = run_cli(["check", str(target)])
        assert code == 2 and "cannot read" in stderr and "Traceback" not in stderr, stderr


def test_tracebacks_never_reach_the_user_in_a_subprocess(tmp_path):
    """The installed command on a sample of hostile and mutated inputs."""
    import subprocess
    samples = [b"a: [1\n", b"\xff\xfe", b"a: !!python/name:os.system\n",
               spec_text("two_robot_1d").replace("motors:", "motor:", 1).encode(),
               spec_text("two_robot_1d").replace("\nname: ", "\nname: [", 1).encode()]
    for i, content in enumerate(samples):
        spec = tmp_path / f"s{i}.yaml"
        spec.write_bytes(content)
        run = subprocess.run([sys.executable, "-m", "fmcc", "check", str(spec)], capture_output=True,
                             text=True, timeout=120, cwd=tmp_path)
        assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
        assert all(LOCATED.match(line) for line in run.stderr.splitlines()), run.stderr


if __name__ == "__main__":
    # the long run: python tests/shared/test_fuzz_spec.py [K]  (K times the suite's examples)
    factor = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    os.environ["FMCC_FUZZ_LONG"] = str(factor)
    code = pytest.main(["-q", "-p", "no:cacheprovider", __file__, "-k", "ends_cleanly or located_errors"])
    outcomes = sys.modules["test_fuzz_spec"].OUTCOMES
    total = sum(sum(c.values()) for c in outcomes.values())
    for label, counter in outcomes.items():
        print(f"{label}: {sum(counter.values())} inputs, " + ", ".join(
            f"{k} {v}" for k, v in sorted(counter.items())))
    print(f"{total} inputs in all, pytest exit {code}")
    sys.exit(code)
