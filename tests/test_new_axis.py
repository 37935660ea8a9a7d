"""A grid axis that reaches the kernels is four package files (docs/contributing.rst): this test
adds one to a copy of the package, a constant torque per unit inertia c in theta'' = (omega0^2 -
f) theta - gamma theta' + c, by editing those four files alone, and checks in a fresh process
that it reaches the kernels of both layouts and the direct method (against the reference that
the same edit changed) and a scan (a dimension of the result, and pendulums that fall under it).
A change that makes a kernel's parameter need a fifth file fails here."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys
import textwrap

import pytest

import taichi_pend
from taichi_pend._scan._plan import plan_scan

#: file -> (text that is there, text it becomes): the whole of adding the axis ``torque``
EDITS = {
    "_config/_grid.py": [
        ('    "damping": "1/s",\n', '    "damping": "1/s",\n    "torque": "1/s^2",\n'),
        ('        Default 0, the paper\'s undamped pendulum (its results and fingerprints unchanged).\n',
         '        Default 0, the paper\'s undamped pendulum (its results and fingerprints unchanged).\n'
         '    torque : float or 1-D sequence\n        A constant torque per unit inertia c in 1/s^2 (default 0).\n'),
        ('    damping: Any = dataclasses.field(default=0.0, metadata=toml_key("grid"))\n',
         '    damping: Any = dataclasses.field(default=0.0, metadata=toml_key("grid"))\n'
         '    torque: Any = dataclasses.field(default=0.0, metadata=toml_key("grid"))\n'),
        ('    "damping": PendulumAxis(check=check_damping, linear=True),\n',
         '    "damping": PendulumAxis(check=check_damping, linear=True),\n'
         '    "torque": PendulumAxis(check=lambda value: None),\n'),
    ],
    "_engine/_tifuncs.py": [
        ('            a = a - pend.damping * pt\n',
         '            a = a - pend.damping * pt\n'
         '        if ti.static(term["torque"]):\n            a = a + pend.torque\n'),
    ],
    "_engine/_reference.py": [
        ('_restoring(th, model) - pend["damping"] * pt\n',
         '_restoring(th, model) - pend["damping"] * pt + pend["torque"]\n'),
    ],
    "_engine/_simulate.py": [
        ('    numerics : Numerics, optional\n',
         '    torque : float or array_like, shape (M,)\n        A constant torque per unit inertia, 1/s^2.\n'
         '    numerics : Numerics, optional\n'),
    ],
}

CHECK = textwrap.dedent("""
    import sys
    import numpy as np
    import taichi_pend as tp
    from taichi_pend._engine._policy import using
    from taichi_pend._engine._reference import simulate_reference
    from taichi_pend._scan._plan import plan_scan

    tp.init("cpu")
    rng = np.random.default_rng(3)
    M, N = 8, 3
    omega, phi = rng.uniform(10.0, 40.0, (M, N)), rng.uniform(-np.pi, np.pi, (M, N))
    amp = rng.uniform(150.0, 250.0, M)
    # every set of the two axes: neither, damping, torque, both
    torque = np.array([0.0, 0.0, 3.0, -3.0, 100.0, -300.0, 0.0, 100.0])
    damping = np.array([0.0, 0.0, 0.0, 0.8, 0.0, 0.8, 0.8, 0.8])
    numerics = tp.Numerics(n_steps=3000, theta0=0.2, model="linear", resync_every=1000)
    fallen, theta, _ = simulate_reference(omega, phi, amp, 9.8, numerics, torque=torque, damping=damping)
    free, theta_free, _ = simulate_reference(omega, phi, amp, 9.8, numerics, damping=damping)
    assert np.all(fallen[4:6] > 0) and np.any(fallen == 0), f"the check needs falls and survivors: {fallen}"
    pushed = torque != 0
    assert np.all(theta[pushed] != theta_free[pushed]) and np.array_equal(theta[~pushed], theta_free[~pushed])
    for method, layout in (("recurrence", "lanes"), ("recurrence", "member"), ("direct", "member")):
        fallen, theta, _ = simulate_reference(omega, phi, amp, 9.8, numerics.replace(method=method), torque=torque,
                                              damping=damping)
        with using(layout=layout):
            res = tp.simulate(omega, phi, amp, 9.8, torque=torque, damping=damping, numerics=numerics,
                              method=method, return_state=True)
            # the pendulums without torque as in a call without the axis, bit for bit
            alone = tp.simulate(omega[~pushed], phi[~pushed], amp[~pushed], 9.8, damping=damping[~pushed],
                                numerics=numerics, method=method, return_state=True)
        assert np.array_equal(res.tau, np.where(fallen > 0, fallen, numerics.n_steps)), (method, layout, res.tau)
        np.testing.assert_allclose(res.theta, theta, rtol=1e-9, atol=1e-12, err_msg=f"{method} {layout}")
        assert np.array_equal(res.theta[~pushed], alone.theta), f"{method} {layout}: torque = 0 moved"
    for refused in (lambda: tp.lyapunov(omega, phi, amp, 9.8, torque=torque, n_steps=100),
                    lambda: tp.thresholds(omega_min=10.0, omega_max=40.0, n_sines=3, torque=1.0, n_runs=4,
                                          criterion="exponent", progress=False),
                    lambda: tp.predict_thresholds(omega_min=10.0, omega_max=40.0, n_sines=3, torque=1.0, n_runs=4)):
        try:
            refused()
        except ValueError as exc:
            assert "torque" in str(exc), exc
        else:
            raise AssertionError("an exponent run or a prediction took the torque, whose term they do not have")
    ds = tp.scan(omega_min=10.0, omega_max=40.0, n_sines=3, amplitude_ratio=1.3, torque=(0.0, 200.0), n_runs=16,
                 seed=1, n_steps=3000, progress=False)
    assert ds.p.dims == ("torque",), ds.p.dims
    assert float(ds.p.sel(torque=0.0)) > 0.8 and float(ds.p.sel(torque=200.0)) == 0.0, ds.p.values
    grid = tp.Grid(omega_min=10.0, omega_max=40.0, n_sines=3, torque=0.0, damping=0.5, seed=7)
    print("fingerprint", plan_scan(grid, tp.Numerics()).fingerprint())
    print("the torque reaches the kernels")
""")


def _copy_with_axis(root: pathlib.Path) -> pathlib.Path:
    package = pathlib.Path(taichi_pend.__file__).parent
    copy = root / "taichi_pend"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__"))
    for name, edits in EDITS.items():
        path = copy / name
        text = path.read_text()
        for there, becomes in edits:
            assert text.count(there) == 1, (f"{name} no longer holds {there!r} once: update this test's EDITS "
                                            "(and the contributor notes, if adding an axis changed)")
            text = text.replace(there, becomes)
        path.write_text(text)
    return root


def test_a_new_kernel_axis_is_four_package_files(tmp_path):
    assert len(EDITS) <= 4, f"adding an axis edits {len(EDITS)} package files: {sorted(EDITS)}"
    root = _copy_with_axis(tmp_path)
    env = dict(os.environ, PYTHONPATH=str(root))
    run = subprocess.run([sys.executable, "-c", CHECK], env=env, cwd=tmp_path, capture_output=True, text=True,
                         timeout=900)
    assert run.returncode == 0, f"the copy with a torque axis failed:\n{run.stdout[-3000:]}\n{run.stderr[-6000:]}"
    assert "the torque reaches the kernels" in run.stdout
    # a torque of 0 leaves the configuration, and so every fingerprint and checkpoint, as it was
    grid = taichi_pend.Grid(omega_min=10.0, omega_max=40.0, n_sines=3, damping=0.5, seed=7)
    assert f"fingerprint {plan_scan(grid, taichi_pend.Numerics()).fingerprint()}" in run.stdout


@pytest.mark.parametrize("name", sorted(EDITS))
def test_the_contributor_notes_name_the_files(name):
    notes = (pathlib.Path(__file__).parents[1] / "docs" / "contributing.rst").read_text()
    assert f"``{name}``" in notes, f"docs/contributing.rst does not name {name}, one of the files an axis edits"
