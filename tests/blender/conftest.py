"""In-process Blender tests: ``bpy`` from PyPI (or Blender's own Python) with the add-on."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

if importlib.util.find_spec("bpy") is None:
    pytest.skip("bpy is not installed (scripts/install_blender_deps.sh)", allow_module_level=True)

ROOT = Path(__file__).resolve().parents[2]
# The installed package (``pip install .`` puts bendit and its native module in
# site-packages) is the one under test, so addon/ is never put on sys.path here; scripts/
# only holds the example scene builders.
sys.path.insert(0, str(ROOT / "scripts"))

import bendit  # noqa: E402
import bpy  # noqa: E402

bendit.register()


@pytest.fixture
def scene() -> bpy.types.Scene:
    """An empty scene (factory settings) with the add-on registered."""
    import example_scenes

    return example_scenes.empty_scene()


def core_available() -> bool:
    """The imported bendit package has its native module (it is not the bare source tree)."""
    return importlib.util.find_spec("bendit._native") is not None


needs_core = pytest.mark.skipif(not core_available(),
                                reason=f"bendit at {Path(bendit.__file__).parent} has no native "
                                       "module (pip install . or scripts/dev_build.sh)")


def assert_close(actual: object, expected: object, atol: float) -> None:
    import numpy as np

    np.testing.assert_allclose(np.asarray(actual, float), np.asarray(expected, float),
                               rtol=0.0, atol=atol)
