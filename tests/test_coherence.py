import numpy as np
import pytest
from scipy.special import gamma, kv

from profiles.coherence import coherence, track_csd, wheel_input_csd
from profiles.psd_models import get_preset
from psd_reference.aircraft import load_aircraft

N = np.logspace(-2, 1, 200)


def test_isotropic_closed_form_for_nu_one_half():
    # w = 1 -> nu = 1/2: rho = exp(-x) (the exponential covariance), K_{1/2}(x) = sqrt(pi/2x) e^-x
    m = get_preset("iso-c").__class__(gd0=1e-4, w=1.0)
    B = 2.0
    np.testing.assert_allclose(coherence(m, N, B), np.exp(-2 * np.pi * N * B), rtol=1e-10, atol=1e-300)


def test_isotropic_matches_scipy_kv_and_limits():
    m = get_preset("asphalt-china")
    B = 2.86
    nu = m.local_slope(N) / 2
    x = 2 * np.pi * N * B
    ref = 2 ** (1 - nu) / gamma(nu) * x**nu * kv(nu, x)
    np.testing.assert_allclose(coherence(m, N, B), ref, rtol=1e-10)
    # x -> 0 at a fixed exponent: rho -> 1 (ISO, nu = 1: rho = x K_1(x))
    assert coherence(get_preset("iso-c"), np.array([1e-7]), B)[0] == pytest.approx(1.0, abs=1e-6)
    rho = coherence(m, N, B)
    assert np.all(np.diff(rho) <= 1e-15) and np.all(rho >= 0) and np.all(rho <= 1)


def test_full_and_independent():
    m = get_preset("cement-china")
    assert np.all(coherence(m, N, 3.0, "full") == 1.0)
    assert np.all(coherence(m, N, 3.0, "independent") == 0.0)
    assert np.all(coherence(m, N, 0.0, "independent") == 1.0)
    with pytest.raises(ValueError, match="valid: isotropic, full, independent"):
        coherence(m, N, 1.0, "partial")


@pytest.mark.parametrize("kind", ["isotropic", "full", "independent"])
@pytest.mark.parametrize("preset", ["asphalt-china", "cement-abroad", "iso-d"])
def test_wheel_input_matrix_hermitian_psd(kind, preset):
    ac = load_aircraft()
    freq = np.linspace(0.1, 30, 500)
    S = wheel_input_csd(get_preset(preset), freq, 27.8, ac.wheel_y, ac.wheel_x, kind)
    np.testing.assert_allclose(S, np.conj(np.swapaxes(S, 1, 2)), rtol=0, atol=1e-14 * np.abs(S).max())
    lam = np.linalg.eigvalsh(S)
    scale = np.abs(S).max(axis=(1, 2))
    assert np.all(lam >= -1e-12 * scale[:, None])


def test_wheelbase_lag_phase():
    ac = load_aircraft()
    v = 20.0
    freq = np.array([0.7, 3.1])
    S = wheel_input_csd(get_preset("asphalt-china"), freq, v, ac.wheel_y, ac.wheel_x, "full")
    # the mains see the nose's track (d+e)/v later: S_nr = S_nn exp(+i w (d+e)/v)
    lag = (ac.d + ac.e) / v
    np.testing.assert_allclose(S[:, 0, 1], S[:, 0, 0] * np.exp(1j * 2 * np.pi * freq * lag), rtol=1e-12)
    assert track_csd(get_preset("iso-a"), freq, [0.0, 1.0]).shape == (2, 2, 2)
