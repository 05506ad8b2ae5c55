"""The compiled core is cached once per machine and core version: clones share it, a change invalidates it.

``tsm_pipeline/_jit_cache.py`` keys the cache directory by a hash of every module that defines
kernels; numba itself would key each entry by its own file only and miss a change in an inlined
kernel of another module.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tsm_pipeline import _jit_cache

PACKAGE = _jit_cache.PACKAGE


def _defines_kernels(path: Path) -> bool:
    tree = ast.parse(path.read_text())
    return any(isinstance(node, ast.FunctionDef) and any(isinstance(d, ast.Name) and d.id in ("kernel", "leaf", "entry")
                                                         for d in node.decorator_list) for node in ast.walk(tree))


def _clone(dest: Path) -> Path:
    shutil.copytree(PACKAGE, dest / "tsm_pipeline", ignore=shutil.ignore_patterns("__pycache__"))
    return dest / "tsm_pipeline"


def test_every_module_that_defines_kernels_keys_the_cache():
    defining = {p for p in PACKAGE.rglob("*.py") if _defines_kernels(p)}
    assert defining and defining <= set(_jit_cache.core_sources())


def test_the_cache_directory_depends_on_the_core_source_not_on_the_clone(tmp_path):
    clone = _clone(tmp_path)
    assert _jit_cache.core_hash(clone) == _jit_cache.core_hash(PACKAGE)  # same source elsewhere: shared
    for source in _jit_cache.core_sources(clone):
        text = source.read_text()
        source.write_text(text + "\n# changed\n")
        assert _jit_cache.core_hash(clone) != _jit_cache.core_hash(PACKAGE), source.name
        source.write_text(text)
    (clone / "report" / "build.py").write_text("# not a kernel module\n")
    assert _jit_cache.core_hash(clone) == _jit_cache.core_hash(PACKAGE)


PROBE = """
import json
from tsm_pipeline.model.vec3 import norm3
assert norm3((1.0, 2.0, 2.0)) == 3.0
s = norm3.stats
print(json.dumps({"path": s.cache_path, "hits": sum(s.cache_hits.values()), "misses": sum(s.cache_misses.values())}))
"""


def _probe(clone: Path, cache: Path) -> dict:
    env = {**os.environ, "TSM_NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(clone.parent)}
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True,
                         cwd=clone.parent)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_clone_loads_what_another_clone_compiled_and_a_changed_kernel_recompiles(tmp_path):
    cache = tmp_path / "cache"
    first, second = _clone(tmp_path / "a"), _clone(tmp_path / "b")
    compiled = _probe(first, cache)
    assert compiled["misses"] == 1 and Path(compiled["path"]).is_relative_to(cache / _jit_cache.core_hash(first))
    loaded = _probe(second, cache)
    assert loaded == {**compiled, "hits": 1, "misses": 0}
    vec3 = second / "model" / "vec3.py"
    vec3.write_text(vec3.read_text().replace('"""||x||."""', '"""||x|| (changed)."""'))
    changed = _probe(second, cache)
    assert changed["misses"] == 1 and changed["path"] != compiled["path"]


def test_gc_compiled_cache_deletes_other_core_versions_only(tmp_path, monkeypatch, capsys):
    """`tsm gc --compiled-cache` removes the hash directories of other core versions and keeps the current one
    and anything that is not a cache directory; --dry-run changes nothing."""
    from tsm_pipeline.cli import main

    root = tmp_path / "numba"
    current, old = root / "fedcba9876543210", root / "0123456789abcdef"
    for d in (current, old):
        (d / "model").mkdir(parents=True)
        (d / "model" / "kernels.nbc").write_bytes(b"x" * 1000)
    (root / "notes").mkdir()
    (root / "README").write_text("mine")
    monkeypatch.setenv("TSM_NUMBA_CACHE_DIR", str(root))
    monkeypatch.setattr(_jit_cache, "CACHE_DIR", current)
    assert main(["gc", "--compiled-cache", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "would delete 1 " in out and str(old) in out and old.is_dir()
    assert main(["gc", "--compiled-cache"]) == 0
    assert "deleted 1 " in capsys.readouterr().err
    assert not old.exists() and current.is_dir() and (root / "notes").is_dir() and (root / "README").exists()
