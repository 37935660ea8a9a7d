import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("TI_LOG_LEVEL", "error")


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """Every default test runs on the CPU backend; a test asking for a GPU cannot fall back."""
    import taichi_pend as tp

    assert tp.init("cpu") == "cpu"
    yield


def random_ensemble(seed, M=48, n_values=(9,), *, wmin=100.0, wmax=600.0, falling=True):
    """Random member-level inputs in which a good share of members fall within ~3000 steps.

    Returns omega, phi (M, Nmax), amplitude (M,), omega0_sq (M,), n_sines (M,).
    """
    rng = np.random.default_rng(seed)
    n_max = max(n_values)
    n_sines = rng.choice(np.asarray(n_values), size=M).astype(np.int32)
    omega = rng.uniform(wmin, wmax, (M, n_max))
    phi = rng.uniform(-np.pi, np.pi, (M, n_max))
    omega0_sq = rng.uniform(100.0, 400.0, M) if falling else np.full(M, 1.0)
    a_c = np.sqrt(2 * omega0_sq * wmin * wmax / n_sines)
    amplitude = rng.uniform(0.0, 1.6, M) * a_c
    return omega, phi, amplitude, omega0_sq, n_sines


def ragged_amp(amplitude, n_sines, n_max):
    """(M, Nmax) amplitudes with the unused columns of a ragged ensemble zeroed."""
    cols = np.arange(n_max)[None, :] < np.asarray(n_sines)[:, None]
    return np.where(cols, np.asarray(amplitude)[:, None], 0.0)


SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def load_script(name: str):
    """``scripts/<name>.py`` loaded as a module (its ``main(argv)`` is what the tests call)."""
    spec = importlib.util.spec_from_file_location(f"script_{name}", SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
