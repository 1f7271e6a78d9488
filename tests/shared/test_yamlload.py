"""Safe, located YAML reading."""

import pytest

from fmcc.errors import SpecError
from fmcc.spec.yamlload import MAX_FILE_BYTES, read_yaml, read_yaml_text


def test_marks_every_node():
    doc = read_yaml_text("a: 1\nb:\n  - x\n  - {c: 2.5}\n", "f.yaml")
    assert doc.data == {"a": 1, "b": ["x", {"c": 2.5}]}
    assert (doc.marks[("b", 1, "c")].line, doc.marks[("b", 1, "c")].column) == (4, 9)
    assert doc.key_marks[("b",)].line == 2


@pytest.mark.parametrize("text, words, line", [
    ("a: !!python/object/apply:os.system ['true']\n", "tag", 1),
    ("a: !custom 3\n", "tag", 1),
    ("a: [1\n", "syntax", 2),
    ("a: 1\na: 2\n", "duplicate key", 2),
    # an unquoted expression in {…} or […] is cut at its commas: quote it
    ("r: {move: 0.1*min(max(t - 0.5, 0), 1), m: min(max(t, 0), 1)}\n", "quote the expression", 1),
    ("r:\n  desired: [0.0, max(t,\n      1)]\n", "quote the expression", 2),
    ("a: &x [1]\n" + "".join(f"b{i}: *x\n" for i in range(100)), "aliases", 66),
    ("a: " + "[" * 40 + "]" * 40 + "\n", "nesting", 1),
])
def test_refuses(text, words, line):
    with pytest.raises(SpecError) as info:
        read_yaml_text(text, "f.yaml")
    assert words in str(info.value)
    assert info.value.location.line == line


def test_alias_bomb_is_refused_quickly():
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 8):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    with pytest.raises(SpecError, match="aliases|nodes"):
        read_yaml_text("\n".join(lines) + "\n", "bomb.yaml")


def test_huge_file_is_refused(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("a: " + "x" * (MAX_FILE_BYTES + 10) + "\n")
    with pytest.raises(SpecError, match="larger than"):
        read_yaml(path)


def test_quoted_expressions_and_balanced_pieces_in_flow_collections_are_kept():
    doc = read_yaml_text('r: {move: "min(max(t - 0.5, 0), 1)", k: sin(t), l: [1, cos(t)]}\n', "f.yaml")
    assert doc.data == {"r": {"move": "min(max(t - 0.5, 0), 1)", "k": "sin(t)", "l": [1, "cos(t)"]}}
