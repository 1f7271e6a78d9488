"""The NumPy frequency responses and damping ratios (analysis/frequency.py)
against python-control, their oracle, on random stable and unstable
discrete systems and on a mode loop of the analysis."""

import math

import control  # the oracle (a test dependency: pyproject.toml's test extra)
import numpy as np
import pytest

from fmcc.schemes.function_modes.analysis.frequency import damping_ratios, frequency_response, siso_response


@pytest.mark.parametrize("seed", range(6))
def test_the_response_is_python_controls(seed):
    rng = np.random.default_rng(seed)
    n, outputs, inputs = 3 + seed, 1 + seed % 3, 1 + seed % 2
    A = rng.normal(size=(n, n)) * (0.4 + 0.2 * seed) / math.sqrt(n)
    B, C, D = rng.normal(size=(n, inputs)), rng.normal(size=(outputs, n)), rng.normal(size=(outputs, inputs))
    T = 1e-3 * (1 + seed)
    omega = np.logspace(-1, math.log10(math.pi / T * 0.99), 97)
    ours = frequency_response(A, B, C, D, T, omega)
    theirs = np.asarray(control.frequency_response(control.ss(A, B, C, D, T), omega).complex)
    assert ours.shape == (len(omega), outputs, inputs)
    np.testing.assert_allclose(ours, np.moveaxis(theirs.reshape(outputs, inputs, -1), -1, 0),
                               rtol=1e-9, atol=1e-12)


def test_a_siso_response_reads_a_mode_loop_as_python_control_does():
    # a sampled mass under PD through a one-sample filter: resonant, lightly damped
    T = 1e-3
    A = np.array([[1, T, 0], [0, 1, T], [-40.0, -3.0, 0.2]])
    B, C, D = np.array([[0.0], [0.0], [1.0]]), np.array([[1.0, 0.5, 0.0]]), np.zeros((1, 1))
    omega = np.logspace(-2, math.log10(math.pi / T * 0.999), 600)
    theirs = np.asarray(control.frequency_response(control.ss(A, B, C, D, T), omega).complex).ravel()
    np.testing.assert_allclose(siso_response(A, B, C, D, T, omega), theirs, rtol=1e-9)


def test_damping_ratios_are_python_controls():
    rng = np.random.default_rng(7)
    T = 5e-4
    A = rng.normal(size=(7, 7)) * 0.5    # real, with complex pairs and real poles of both signs
    _, theirs, _ = control.damp(control.ss(A, np.ones((7, 1)), np.ones((1, 7)), 0, T), doprint=False)
    ours = damping_ratios(np.linalg.eigvals(A), T)
    np.testing.assert_allclose(np.sort(ours), np.sort(theirs), rtol=1e-9, atol=1e-12)
    assert np.isnan(damping_ratios(np.array([0.0]), T)[0])


def test_a_pole_on_the_grid_is_an_infinite_response_not_an_error():
    """An undamped rotation at exactly a grid frequency: zI − A is singular
    there (python-control gives inf for that point; one batched solve would
    raise for all)."""
    T, w = 1e-3, 100.0
    c, s = math.cos(w * T), math.sin(w * T)
    A = np.array([[c, -s], [s, c]])
    H = siso_response(A, np.array([[1.0], [0.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)), T,
                      np.array([10.0, w, 1000.0]))
    assert np.isinf(H[1]) and np.all(np.isfinite(H[[0, 2]]))


def test_the_grid_in_chunks_is_the_grid_at_once(monkeypatch):
    import fmcc.schemes.function_modes.analysis.frequency as frequency
    rng = np.random.default_rng(11)
    A, B, C = rng.normal(size=(8, 8)) * 0.3, rng.normal(size=(8, 2)), rng.normal(size=(3, 8))
    omega = np.logspace(0, 3, 101)
    whole = frequency_response(A, B, C, np.zeros((3, 2)), 1e-3, omega)
    monkeypatch.setattr(frequency, "STACK_BYTES", 16 * 8 * 8 * 7)     # 7 frequencies a chunk
    np.testing.assert_array_equal(frequency_response(A, B, C, np.zeros((3, 2)), 1e-3, omega), whole)


def test_the_modal_response_is_the_solved_one():
    """modal_frequency_response (one eigendecomposition) against
    frequency_response (one solve a frequency) on a random stable system of
    3 inputs and 2 outputs, and on a defective one (a Jordan block of a
    repeated pole), where it falls back to the solve."""
    from fmcc.schemes.function_modes.analysis.frequency import frequency_response, modal_frequency_response
    rng = np.random.default_rng(7)
    A = rng.normal(size=(12, 12))
    A *= 0.9 / max(abs(np.linalg.eigvals(A)))
    B, C, D = rng.normal(size=(12, 3)), rng.normal(size=(2, 12)), rng.normal(size=(2, 3))
    omega = np.logspace(-2, math.log10(math.pi / 1e-3 * 0.99), 200)
    solved = frequency_response(A, B, C, D, 1e-3, omega)
    assert np.allclose(modal_frequency_response(A, B, C, D, 1e-3, omega), solved, rtol=1e-9, atol=1e-12)
    jordan = np.array([[0.5, 1.0], [0.0, 0.5]])
    b, c, d = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    assert np.array_equal(modal_frequency_response(jordan, b, c, d, 1e-3, omega),
                          frequency_response(jordan, b, c, d, 1e-3, omega))
