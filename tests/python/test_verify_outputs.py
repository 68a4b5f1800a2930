"""lfsim.verify refuses an output that is one of its inputs, as `lfsim verify`
does: ValueError with the command line's message, before anything is
written, the input unchanged."""
import pathlib
import shutil
import subprocess

import pytest

import lfsim

# Two views of the tag room at 64x48, one sample: a dataset in a fraction of
# a second (the refusal comes before any verification).
TINY_RIG = """scene: tagroom
render: {spp: 1, integrator: direct, seed: 3}
camera: {width: 64, height: 48, fx: 60, fy: 60}
path: {type: grid, rows: 1, columns: 2, spacing: 0.1, centre: [0, 1.4, 1.2], target: [0, 1.0, -1.5], aim: target}
"""

REFUSED = "is one of this command's inputs"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("tiny")
    (d / "rig.yaml").write_text(TINY_RIG)
    lfsim.simulate(str(d / "rig.yaml"), d / "ds")
    return d / "ds"


def lfsim_cli():
    """The command line built beside the module (<build>/python/lfsim*.so)."""
    exe = pathlib.Path(lfsim.__file__).resolve().parents[1] / "apps" / "lfsim" / "lfsim"
    return exe if exe.exists() else None


def expect_refused(victim, **kwargs):
    before = victim.read_bytes()
    with pytest.raises(ValueError, match=REFUSED) as e:
        lfsim.verify(**kwargs)
    assert victim.name in str(e.value)
    assert victim.read_bytes() == before
    return str(e.value)


def test_an_output_onto_an_input_is_refused(tiny, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    # A calibration given as the file the output would be.
    cal = out / "verification.json"
    cal.write_text('{"not": "verified yet"}')
    msg = expect_refused(cal, dataset=tiny, calibrations=[cal], output_dir=out)
    assert msg == (f"{out / 'verification.json'} (output_dir): {REFUSED} ({cal}); "
                   "refusing to overwrite it, expected another output path")
    # The same folder by another spelling, and another program's poses or
    # detections as verification.md.
    expect_refused(cal, dataset=tiny, calibrations=[cal], output_dir=out / ".." / "out")
    poses = out / "verification.md"
    poses.write_text("0 0 0 0 0 0 0 1\n")
    expect_refused(poses, dataset=tiny, calibrations=[tmp_path / "none.json"], poses=poses, output_dir=out)
    expect_refused(poses, dataset=tiny, detections=poses, output_dir=out)
    assert sorted(p.name for p in out.iterdir()) == ["verification.json", "verification.md"]


def test_the_default_output_refused_with_the_command_lines_message(tiny, tmp_path):
    ds = tmp_path / "ds"
    shutil.copytree(tiny, ds)
    cal = ds / "verification.json"  # the default output: the dataset folder
    cal.write_text('{"not": "verified yet"}')
    msg = expect_refused(cal, dataset=ds, calibrations=[cal])
    assert "(the default output)" in msg
    exe = lfsim_cli()
    if exe is None:
        pytest.skip("the lfsim command line is not built beside the module")
    r = subprocess.run([str(exe), "verify", str(ds), "--calibration", str(cal), "-q"], capture_output=True, text=True)
    assert r.returncode == 2
    assert msg in r.stderr
    assert cal.read_text() == '{"not": "verified yet"}'


def test_another_output_is_not_refused_as_an_input(tiny, tmp_path):
    # The same call with a fresh output folder goes on to read the (missing)
    # calibration: another ValueError, not the refusal.
    with pytest.raises(ValueError) as e:
        lfsim.verify(tiny, calibrations=[tmp_path / "missing.json"], output_dir=tmp_path / "fresh")
    assert REFUSED not in str(e.value)
    assert "missing.json" in str(e.value)


@pytest.mark.parametrize("kwargs, message", [
    ({"format": "tum"}, "format=tum: expected poses=FILE with it"),
    ({"pixel_convention": "plus-half"}, "pixel_convention=plus-half: expected detections=FILE with it"),
    ({"corner_order": "aruco"}, "corner_order=aruco: expected detections=FILE with it"),
    ({"rpe_unit": "km"}, "rpe_unit=km: expected frames or m"),
])
def test_options_without_their_file_are_refused_in_pythons_spelling(tiny, tmp_path, kwargs, message):
    with pytest.raises(ValueError) as e:
        lfsim.verify(str(tiny), output_dir=str(tmp_path / "out"), **kwargs)
    assert message in str(e.value)
    assert not (tmp_path / "out").exists()
