import math

import numpy as np
import pytest

from profiles.psd_models import ScaledPSD, get_preset
from psd_reference.aircraft import DATA_DIR, GearLaw, load_aircraft
from psd_reference.statlin import (
    StatLinError,
    calibrate_gear_laws,
    equivalent_damping,
    equivalent_stiffness,
    mean_stroke,
    nonlinear_toml_section,
    replace_nonlinear_section,
    statistical_linearisation,
)
from tests.canonical import SPEED_REF

ROAD = get_preset("asphalt-china")


def test_gaussian_closure_by_monte_carlo():
    """E[dF/dx] and E[dF/du] of the laws, and the mean force, against sampled Gaussian strokes."""
    law = GearLaw(k1=1e5, k2=2e5, k3=3e7, Cc=1e6, Ce=2e6)
    rng = np.random.default_rng(7)
    mu, sx, su = 0.004, 0.01, 0.05
    x = rng.normal(mu, sx, 2_000_000)
    u = rng.normal(0.0, su, 2_000_000)
    dFdx = law.k1 + 2 * law.k2 * x + 3 * law.k3 * x**2
    dFdu = 2 * np.where(u >= 0, law.Cc, law.Ce) * np.abs(u)
    # 99.9 % two-sided normal interval of a sample mean: 3.29 standard errors
    for sample, exact in ((dFdx, equivalent_stiffness(law, mu, sx)), (dFdu, equivalent_damping(law, su))):
        assert abs(sample.mean() - exact) < 3.29 * sample.std() / math.sqrt(sample.size)
    force = law.k1 * x + law.k2 * x**2 + law.k3 * x**3 + np.where(u >= 0, law.Cc, law.Ce) * u * np.abs(u)
    mu0 = mean_stroke(law, sx, su)
    xs = rng.normal(mu0, sx, x.size)
    force0 = law.k1 * xs + law.k2 * xs**2 + law.k3 * xs**3 + np.where(u >= 0, law.Cc, law.Ce) * u * np.abs(u)
    assert abs(force0.mean()) < 3.29 * force0.std() / math.sqrt(force0.size)
    assert abs(force.mean()) > 10 * force.std() / math.sqrt(force.size)  # mu = 0.004 is not the root


def test_calibration_reproduces_table2_at_reference():
    ac = load_aircraft()
    res = statistical_linearisation(ac, ROAD, SPEED_REF)
    np.testing.assert_allclose(res.K_eq, ac.strut_stiffness, rtol=1e-6)
    np.testing.assert_allclose(res.C_eq, ac.strut_damping, rtol=1e-6)
    laws, _ = calibrate_gear_laws(ac, ROAD, SPEED_REF)
    for key in ("nose", "main"):
        for f in ("k1", "k3", "Cc", "Ce"):
            assert getattr(laws[key], f) == pytest.approx(getattr(ac.nonlinear[key], f), rel=1e-9)
        assert laws[key].k3 == pytest.approx(laws[key].k1 / (3 * 0.1**2))
        assert laws[key].Ce == pytest.approx(2 * laws[key].Cc)


def test_rougher_runway_stiffens_and_converges():
    ac = load_aircraft()
    soft = statistical_linearisation(ac, ScaledPSD(ROAD, 0.25), SPEED_REF)
    hard = statistical_linearisation(ac, ScaledPSD(ROAD, 4.0), SPEED_REF)
    assert soft.rel_change < 1e-6 and hard.rel_change < 1e-6
    assert hard.K_eq[0] > ac.Kn > soft.K_eq[0]
    assert hard.C_eq[1] > ac.Cr > soft.C_eq[1]  # C_eq grows with the stroke velocity
    assert hard.mu[0] > soft.mu[0] > 0  # rebound damping twice compression: the strut sinks


def test_non_convergence_is_an_error():
    with pytest.raises(StatLinError, match="did not converge in 2 iterations"):
        statistical_linearisation(load_aircraft(), ScaledPSD(ROAD, 4.0), SPEED_REF, max_iter=2)


def test_toml_section_round_trip(tmp_path):
    ac = load_aircraft()
    laws, stats = calibrate_gear_laws(ac, ROAD, SPEED_REF)
    laws = {k: GearLaw(**{**v.__dict__, "Cc": 2 * v.Cc}) for k, v in laws.items()}
    text = replace_nonlinear_section((DATA_DIR / "b737-800.toml").read_text(),
                                     nonlinear_toml_section(laws, stats, "test"))
    p = tmp_path / "x.toml"
    p.write_text(text)
    back = load_aircraft(p)
    assert back.nonlinear == laws and back.Kn == ac.Kn and back.nonlinear_meta["calibration"] == "test"
    assert text.count("[nonlinear.nose]") == 1


def test_calibration_takes_law_values_through_the_protocol_only():
    """A law's own calibration values reach calibrate_gear_laws as its SHAPE keys (no cubic keywords): the
    cubic law with xc_m = 0.2 m has k3 = k1 / (3 xc^2) (SPEC section 5: dF/dx doubles at x = xc) and its
    linearisation at the reference returns Table 2's K; a key no law of the calibration has is refused."""
    import inspect

    from psd_reference.aircraft import static_strut_loads

    assert not {"xc", "rebound_ratio"} & set(inspect.signature(calibrate_gear_laws).parameters)
    ac = load_aircraft()
    laws, stats = calibrate_gear_laws(ac, ROAD, SPEED_REF, shape={"xc_m": 0.2, "rebound_ratio": 3.0})
    for key, i in (("nose", 0), ("main", 1)):
        law = laws[key]
        assert law.k3 == pytest.approx(law.k1 / (3 * 0.2**2), rel=1e-12)
        assert law.Ce == pytest.approx(3.0 * law.Cc, rel=1e-12)
        lin = law.linearised(stats[key]["sx_m"], stats[key]["su_mps"], 0.0, static_strut_loads(ac)[i])
        assert lin[0] == pytest.approx(ac.strut_stiffness[i], rel=1e-9)
        assert lin[1] == pytest.approx(ac.strut_damping[i], rel=1e-9)
    assert stats["calibrated_from"]["xc_m"] == 0.2 and stats["calibrated_from"]["rebound_ratio"] == 3.0
    with pytest.raises(ValueError, match=r"shape: 'xc' is no shape parameter of the laws calibrated \(cubic: "
                                         r"xc_m, rebound_ratio\)"):
        calibrate_gear_laws(ac, ROAD, SPEED_REF, shape={"xc": 0.2})
