"""The one content digest (fmcc.codegen.fingerprint): ``fmcc.hash`` covers
the spec and every file of the package that is rendered or copied into a
generated directory, not fmcc's Python; a cache entry's key covers the
spec file, its overrides, the whole package with its Python, and the
toolchain."""

from __future__ import annotations

from fmcc.codegen.fingerprint import entry_key, package_digest, package_files


def test_the_hash_of_a_generated_directory_covers_every_file_copied_into_it_but_no_python():
    covered = package_files(python=False)
    # fmcc_targets.mk is copied into every generated directory with a
    # simulation: an edit of it must make ``fmcc compile`` rebuild
    assert "runtime/fmcc_targets.mk" in covered and "runtime/fmcc_trajectory.h" in covered
    assert any(name.endswith(".jinja") for name in covered)
    assert not [name for name in covered if name.endswith((".py", ".pyc"))]


def test_the_cache_key_covers_the_python_too():
    everything = package_files(python=True)
    assert "codegen/casadi_c.py" in everything and "cli.py" in everything
    assert set(package_files(python=False)) < set(everything)
    assert package_digest(python=True) != package_digest(python=False)
    assert not [name for name in everything if "__pycache__" in name]


def test_the_cache_key_changes_with_each_of_its_inputs_and_only_with_them():
    key = entry_key(b"spec", ["a=1"], "gcc -O2")
    assert key == entry_key(b"spec", ["a=1"], "gcc -O2")
    assert len({key, entry_key(b"spec!", ["a=1"], "gcc -O2"), entry_key(b"spec", ["a=2"], "gcc -O2"),
                entry_key(b"spec", [], "gcc -O2"), entry_key(b"spec", ["a=1"], "clang -O2")}) == 5
