"""Shared fixtures of the Python module's tests (run by ctest: tests/python)."""
import pathlib
import tempfile

import pytest


@pytest.fixture
def scratch():
    """A fresh folder, removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="lfsim-py-") as d:
        yield pathlib.Path(d)


# A 3x2 grid of the tag room at 640x480, direct lighting, 4 spp: a small
# capture that calibrates and verifies in seconds.
SMALL_RIG = """scene: tagroom
render: {spp: 4, integrator: direct, seed: 5}
camera: {width: 640, height: 480, fx: 500, fy: 500, dist: [-0.05, 0.01, 0, 0, 0]}
path: {type: grid, rows: 2, columns: 3, spacing: 0.15, centre: [0, 1.4, 1.2], target: [0, 1.0, -1.5], aim: target}
"""


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    import lfsim
    d = tmp_path_factory.mktemp("ds")
    (d / "rig.yaml").write_text(SMALL_RIG)
    calls = []
    report = lfsim.simulate(str(d / "rig.yaml"), d / "ds", progress=lambda done, total: calls.append((done, total)))
    return d / "ds", report, calls
