"""What each entry point imports: the compiled core (numba) only where something is simulated or computed.

Each check runs in a fresh interpreter, so the modules already imported by other tests do not count.
"""

import subprocess
import sys

import pytest

import tsm_pipeline


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
                         capture_output=True, text=True, check=True).stdout
    return set(out.split())


def test_help_imports_neither_the_core_nor_the_libraries_behind_it():
    mods = _modules_after("from tsm_pipeline.cli import build_parser\nbuild_parser().format_help()")
    assert not {"numba", "pandas", "h5py", "pydantic", "matplotlib", "scipy"} & mods


@pytest.mark.parametrize("module", ["tsm_pipeline.report", "tsm_pipeline.store", "tsm_pipeline.pipeline.study"])
def test_reading_and_reporting_import_no_numba(module):
    assert "numba" not in _modules_after(f"import {module}")


def test_simulating_imports_the_core_and_the_module_that_chooses_its_cache():
    mods = _modules_after("from tsm_pipeline import simulate")
    assert {"numba", "tsm_pipeline._jit_cache", "tsm_pipeline.sim.loop"} <= mods


def test_the_package_exports_its_names_on_first_use():
    assert set(tsm_pipeline.__all__) <= set(dir(tsm_pipeline))
    for name in tsm_pipeline.__all__:
        assert getattr(tsm_pipeline, name) is not None
    assert tsm_pipeline.simulate.__module__ == "tsm_pipeline.sim.simulate"
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        tsm_pipeline.simulat  # noqa: B018
