"""Tools users expect (issue 7, item 4) and atomic output (item 1): the JSON
Schema and the specs' schema line, ``fmcc report``, the progress bar,
rebuild avoidance (``fmcc.hash``, ``--force``), compile's all-or-nothing
output, and the generated CMakeLists.txt through ``add_subdirectory``."""

from __future__ import annotations

import base64
import contextlib
import io
import json
import re
import shutil
import subprocess

import pytest

from fmcc.cli import main
from fmcc.codegen.fingerprint import HASH_FILE
from fmcc.codegen.write import OutputError, write_directory
from fmcc.progress import progress
from fmcc.schemes.function_modes.spec import Spec
from fmcc.spec.schema import SCHEMA_COMMENT, SCHEMA_FILE, json_schema

from conftest import ROOT, SPECS, require_tool

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def snapshot(directory):
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(directory.iterdir())}


# ---------------------------------------------------------------- schema

def test_committed_schema_is_what_fmcc_schema_prints():
    code, out, _ = run(["schema"])
    assert code == 0
    committed = (ROOT / SCHEMA_FILE).read_text()
    assert committed == out, "schema/ is stale: fmcc schema > schema/fmcc-spec.schema.json"


def test_schema_is_built_from_the_models():
    """One of the two schemes; each definition is its model's, closed to
    unknown keys; the virtual-arm one requires ``scheme``, the function-mode
    one takes it optionally, as ``function_modes`` only."""
    from fmcc.schemes import all_schemes
    from fmcc.schemes.virtual_arms.spec import VarmSpec
    schema = json_schema([scheme.spec_model for scheme in all_schemes()])
    assert schema["$schema"].endswith("/draft/2020-12/schema")
    assert schema["oneOf"] == [{"$ref": "#/$defs/Spec"}, {"$ref": "#/$defs/VarmSpec"}]
    for model in (Spec, VarmSpec):
        definition = schema["$defs"][model.__name__]
        assert set(definition["properties"]) == set(model.model_fields)
        assert "fmcc" in definition["required"] and definition["additionalProperties"] is False
    assert "scheme" in schema["$defs"]["VarmSpec"]["required"]
    assert "scheme" not in schema["$defs"]["Spec"].get("required", [])
    assert schema["$defs"]["Spec"]["properties"]["scheme"]["const"] == "function_modes"


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
def test_every_example_spec_names_the_schema_on_its_first_line(spec):
    assert spec.read_text().splitlines()[0] == SCHEMA_COMMENT
    assert (spec.parent / SCHEMA_COMMENT.split("$schema=")[1]).resolve() == (ROOT / SCHEMA_FILE)


# ---------------------------------------------------------------- report

def test_report_is_one_self_contained_page_with_its_plots(tmp_path):
    page = tmp_path / "report.html"
    code, out, err = run(["report", str(TWO_ROBOT), "-o", str(page)])
    assert code == 0, err
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]
    text = page.read_text()
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    images = re.findall(r'<img alt="[^"]*" src="data:image/png;base64,([A-Za-z0-9+/=]+)">', text)
    # a Bode figure per role (two_robot_1d has one), an interference figure
    # per role interval that rests stably (one), then the run's two plots
    assert len(images) == 4
    assert all(base64.b64decode(data).startswith(b"\x89PNG\r\n\x1a\n") for data in images)
    # nothing loaded from elsewhere
    assert not re.search(r'(src|href)="(?!data:)', text) and "<script" not in text
    for words in ("Rank per role", "fTr", "Fallback table", "B_position", "grasp", "move",
                  "Frequency responses", "Modal interference", "Closed-loop simulation", "interference ratio"):
        assert words in text, words


def test_report_of_a_bad_spec_is_a_located_error_and_writes_nothing(tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_text(TWO_ROBOT.read_text().replace("\nmotors:", "\nmotorz:"))
    code, _, err = run(["report", str(spec), "-o", str(tmp_path / "r.html")])
    assert code == 2 and err.startswith(f"{spec}:") and not (tmp_path / "r.html").exists()
    code, _, err = run(["report", str(TWO_ROBOT), "-o", str(tmp_path / "missing" / "r.html")])
    assert code == 2 and "does not exist" in err and "Traceback" not in err and len(err.splitlines()) == 1


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_draws_only_on_a_terminal():
    terminal, pipe = _Terminal(), io.StringIO()
    assert list(progress(range(5), "sweep", terminal)) == list(range(5))
    assert "sweep [" in terminal.getvalue() and "0/5" in terminal.getvalue()
    assert terminal.getvalue().endswith("\r")
    assert list(progress(iter(range(5)), "sweep", pipe)) == list(range(5))
    assert pipe.getvalue() == ""


def test_a_simulation_s_bar_waits_a_second_and_never_draws_into_a_pipe():
    from fmcc.progress import progress_bar
    terminal, pipe = _Terminal(), io.StringIO()
    quick = progress_bar(100, "run", terminal)
    quick.update(100)
    quick.close()
    assert terminal.getvalue() == ""          # done within the second: nothing drawn
    slow = progress_bar(100, "run", terminal)
    slow.start_t -= 2.0                       # as if the run had taken two seconds
    slow.update(50)
    slow.refresh()
    slow.close()
    assert "run [" in terminal.getvalue() and "50/100" in terminal.getvalue()
    silent = progress_bar(100, "run", pipe)
    silent.update(100)
    silent.close()
    assert pipe.getvalue() == ""


# ---------------------------------------------------------------- compile

def test_compile_skips_an_unchanged_spec_unless_forced(tmp_path):
    out = tmp_path / "gen"
    code, text, _ = run(["compile", str(TWO_ROBOT), "-o", str(out)])
    assert code == 0 and text.startswith("wrote") and (out / HASH_FILE).is_file()
    before = snapshot(out)
    code, text, _ = run(["compile", str(TWO_ROBOT), "-o", str(out)])
    assert code == 0 and "up to date" in text and snapshot(out) == before
    # comments and formatting are not the spec: still up to date
    spec = tmp_path / "two_robot_1d.yaml"
    spec.write_text("# a comment\n" + TWO_ROBOT.read_text().replace("fmcc: 1", "fmcc:   1"))
    code, text, _ = run(["compile", str(spec), "-o", str(out)])
    assert "up to date" in text and snapshot(out) == before
    code, text, _ = run(["compile", str(TWO_ROBOT), "-o", str(out), "--force"])
    assert code == 0 and text.startswith("wrote")
    after = snapshot(out)
    assert {k: v[0] for k, v in after.items()} == {k: v[0] for k, v in before.items()}
    assert after != before   # written again
    # a changed field is a changed spec
    code, text, _ = run(["compile", str(TWO_ROBOT), "-o", str(out), "--set", "observers.velocity.cutoff=2100"])
    assert code == 0 and text.startswith("wrote")
    assert (out / HASH_FILE).read_bytes() != before[HASH_FILE][0]


def test_an_error_leaves_an_earlier_output_untouched(tmp_path):
    out = tmp_path / "gen"
    assert run(["compile", str(TWO_ROBOT), "-o", str(out)])[0] == 0
    before = snapshot(out)
    bad = tmp_path / "bad.yaml"
    bad.write_text(TWO_ROBOT.read_text().replace("current_limit: 25.0", "current_limit: -1", 1))
    code, _, err = run(["compile", str(bad), "-o", str(out)])
    assert code == 2 and err.startswith(f"{bad}:")
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "gen"], "leftovers beside -o"


def test_a_failing_write_leaves_the_earlier_output_and_no_staging(tmp_path, monkeypatch):
    out = tmp_path / "gen"
    write_directory({"a.c": "1", "b.c": "2", HASH_FILE: "old"}, out)
    before = snapshot(out)
    import os
    real = os.write
    calls = []

    def failing(fd, data):
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(fd, data)
    monkeypatch.setattr(os, "write", failing)
    with pytest.raises(OutputError, match="No space left on device"):
        write_directory({"a.c": "new", "b.c": "new", HASH_FILE: "x"}, out)
    monkeypatch.undo()
    assert snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["gen"]


def test_compile_refuses_to_replace_what_fmcc_did_not_write(tmp_path):
    mine = tmp_path / "project"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    code, _, err = run(["compile", str(TWO_ROBOT), "-o", str(mine)])
    assert code == 2 and "refusing to replace" in err
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    a_file = tmp_path / "file"
    a_file.write_text("precious")
    code, _, err = run(["compile", str(TWO_ROBOT), "-o", str(a_file)])
    assert code == 2 and "not a directory" in err and a_file.read_text() == "precious"
    for name in ("../x.c", ".hidden", "sub/x.c"):
        with pytest.raises(OutputError):
            write_directory({name: ""}, tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- cmake

_PARENT_CMAKE = """cmake_minimum_required(VERSION 3.13)
project(parent C)
add_subdirectory(third_party/controller)
add_executable(app main.c)
target_link_libraries(app PRIVATE fmcc::{P})
"""

_PARENT_MAIN = """#include "{P}.h"
#include <math.h>
#include <stdio.h>

int main(void)
{{
    {P}_state state;
    {P}_input input;
    {P}_output out;
    int k, status = 0;
    {P}_init(&state, 0);
    {P}_default_input(&input);
    input.q_r[1] = 0.1;
    for (k = 0; k < 100; ++k) {{
        status = {P}_step(&state, &input, &out);
    }}
    printf("status %d current %g\\n", status, (double)out.current[0]);
    return !isfinite(out.current[0]);
}}
"""


def test_generated_cmakelists_works_through_add_subdirectory(built, tmp_path):
    require_tool("cmake")
    from fmcc.codegen.render import prefix_of
    from fmcc.build import STRICT_FLAGS
    analysed, directory = built("two_robot_1d")
    P = prefix_of(analysed.ir.name)
    parent = tmp_path / "parent"
    shutil.copytree(directory, parent / "third_party" / "controller",
                    ignore=shutil.ignore_patterns("harness", "*.o"))
    (parent / "CMakeLists.txt").write_text(_PARENT_CMAKE.format(P=P))
    (parent / "main.c").write_text(_PARENT_MAIN.format(P=P))
    build = tmp_path / "build"
    for command in (["cmake", "-S", str(parent), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                     "-DCMAKE_C_FLAGS=" + " ".join(STRICT_FLAGS)], ["cmake", "--build", str(build)]):
        result = subprocess.run(command, capture_output=True, text=True)
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    app = subprocess.run([str(build / "app")], capture_output=True, text=True, timeout=60)
    assert app.returncode == 0 and app.stdout.startswith("status "), app.stdout
    # the harness is the controller project's own, not the parent's
    assert not list(build.rglob(f"{P}_harness"))


def test_fingerprint_sees_every_field_of_an_arm_instance():
    """grasp18's arms are instances of an arm type: their parameters count."""
    import warnings
    from fmcc.codegen.fingerprint import fingerprint
    from fmcc.schemes import load
    spec = ROOT / "specs" / "grasp18.yaml"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nominal = fingerprint(load(spec).spec)
        turned = fingerprint(load(spec, ["arms[1].parameters.phi=2.1"]).spec)
    assert nominal != turned and nominal == fingerprint(load(spec).spec)


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
def test_every_example_spec_validates_against_the_committed_schema(spec):
    """What an editor checks against the schema line: the spec as YAML data
    is valid under the committed schema, and a misspelt key is not."""
    import jsonschema
    import yaml
    schema = json.loads((ROOT / SCHEMA_FILE).read_text())
    data = yaml.safe_load(spec.read_text())
    jsonschema.validate(data, schema)
    data["sample_tiem"] = 1.0
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, schema)
