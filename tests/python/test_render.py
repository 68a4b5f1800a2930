"""lfsim.render: analytic radiance, AOV arrays, seeds, errors, progress, the GIL."""
import sys
import threading
import time

import numpy as np
import pytest

import lfsim

# A camera inside a constant environment: `direct` sees the emitter in every
# pixel, so every sample is the radiance, exactly.
ENV = """<scene version="3.0.0">
  <default name="spp" value="4"/>
  <integrator type="$integrator"/>
  <sensor type="perspective">
    <float name="fov" value="60"/>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="32"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="0.25, 0.5, 0.75"/></emitter>
  $extra
</scene>
"""

# A plane across the view at distance 2 (the camera looks along +z) under the same environment.
PLANE = """<shape type="rectangle"><transform name="to_world"><scale x="10" y="10"/><rotate y="1" angle="180"/><translate z="2"/></transform>
  <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>"""


def scene(tmp, integrator="direct", extra=""):
    p = tmp / "scene.xml"
    p.write_text(ENV.replace("$integrator", integrator).replace("$extra", extra))
    return str(p)


def test_constant_environment_renders_its_radiance(scratch):
    img = lfsim.render(scene(scratch), spp=2)
    assert img.shape == (32, 48, 3) and img.dtype == np.float32
    np.testing.assert_array_equal(img[..., 0], np.float32(0.25))
    np.testing.assert_array_equal(img[..., 1], np.float32(0.5))
    np.testing.assert_array_equal(img[..., 2], np.float32(0.75))


def test_aov_channels_come_as_named_arrays_with_the_exact_depth(scratch):
    aov = lfsim.render(scene(scratch, "aov", PLANE))
    assert isinstance(aov, dict) and "depth" in aov and "position.Z" in aov
    assert aov["depth"].shape == (32, 48)
    # the camera sits at the origin looking along +z: every hit lies on z = 2
    np.testing.assert_allclose(aov["position.Z"], 2.0, atol=1e-6)
    assert np.all(aov["depth"] > 1.99)


def test_seed_and_threads(scratch):
    s = scene(scratch, "path", PLANE)
    a = lfsim.render(s, spp=4, seed=3, threads=1)
    b = lfsim.render(s, spp=4, seed=3, threads=2)
    c = lfsim.render(s, spp=4, seed=4, threads=2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # a diffuse plane of albedo 0.5 lit by the whole environment reflects 0.5 L
    np.testing.assert_allclose(a.mean(axis=(0, 1)), [0.125, 0.25, 0.375], rtol=0.01)
    # the same image as the command line's defines give
    d = lfsim.render(s, defines={"spp": 4}, seed=3)
    np.testing.assert_array_equal(a, d)


def test_input_errors_become_value_errors_naming_file_and_line(scratch):
    bad = scratch / "bad.xml"
    bad.write_text('<scene version="3.0.0">\n  <integrator type="direct"/>\n  <shape type="no_such_shape"/>\n</scene>\n')
    with pytest.raises(ValueError) as e:
        lfsim.render(str(bad))
    assert "bad.xml" in str(e.value) and ":3" in str(e.value)
    with pytest.raises(ValueError, match="no_such_parameter"):
        lfsim.render(scene(scratch), defines={"no_such_parameter": 1})
    with pytest.raises(ValueError, match="positive"):
        lfsim.render(scene(scratch), spp=0)


def test_progress_reaches_the_total_and_its_errors_propagate(scratch):
    s = scene(scratch, "path", PLANE)
    calls = []
    lfsim.render(s, spp=2, progress=lambda d, t: calls.append((d, t)))
    assert calls and calls[-1][0] == calls[-1][1] > 0
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:]))

    def fail(done, total):
        raise KeyError("stop")
    with pytest.raises(KeyError):
        lfsim.render(s, spp=2, progress=fail)


def test_the_gil_is_released_while_rendering(scratch):
    """A Python thread runs during the render only if the render let go of
    the GIL: with a switch interval longer than the test, the main thread
    would otherwise keep it until the call returns."""
    s = scene(scratch, "path", PLANE)
    rendering = False
    during = 0
    stop = threading.Event()

    def watch():
        nonlocal during
        while not stop.is_set():
            if rendering:
                during += 1
            time.sleep(0.0005)
    old = sys.getswitchinterval()
    sys.setswitchinterval(60)
    try:
        t = threading.Thread(target=watch)
        t.start()
        rendering = True
        lfsim.render(s, spp=1024, threads=1)
        rendering = False
        stop.set()
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert during > 0
