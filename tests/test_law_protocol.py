"""The law protocol (issue 21, SPEC section 15): a toy strut law and a toy tyre law added through the
registry alone (registered here, no other file edited) run on both engines, the PEM reference
(statistical linearisation), a nonlinear Monte Carlo study and ``taxisim calibrate``.

Expected values come from outside the code under test: Table 2's K, C of the aircraft file, the toy
laws' formulas written again below in numpy, and the closed-form rest deflection and linearisation of the
toy tyre (a quadratic).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from psd_reference import laws as registry
from psd_reference.aircraft import DATA_DIR, KMH, load_aircraft, static_loads
from psd_reference.laws import StrutLaw, TyreLaw
from psd_reference.statlin import NONLINEAR_MARKER

#: SPEC section 12: the engines agree to 0.1 % relative rms on the same input
ENGINE_RTOL = 1e-3
SPEED_REF = 100.0 * KMH


def toy_strut_force(x, u, preload, k, cc, ce):
    """A bilinear strut: ``max(0, W + k x)`` plus a linear damper, cc in compression, ce in extension."""
    spring = maximum(preload + k * x, 0.0 * x)  # noqa: F821 (bound by mbs.gear.bind)
    return spring + if_then_else(u > 0.0, cc * u, ce * u)  # noqa: F821


@dataclass(frozen=True)
class ToyStrut(StrutLaw):
    """Toy strut law: k [N/m], cc, ce [N s/m]; generic (quadrature) expectations and calibration."""

    k: float
    cc: float
    ce: float

    name: ClassVar[str] = "toy-bilinear"
    UNITS: ClassVar[dict] = {"k": "N/m", "cc": "N s/m", "ce": "N s/m"}
    STIFFNESS_FIELDS: ClassVar[tuple] = ("k",)
    DAMPING_FIELDS: ClassVar[tuple] = ("cc", "ce")
    SHAPE: ClassVar[dict] = {"toy_ratio": 1.5}
    force = staticmethod(toy_strut_force)

    @classmethod
    def initial(cls, K, C, shape):
        r = shape["toy_ratio"]
        return cls(k=K, cc=2.0 * C / (1.0 + r), ce=2.0 * r * C / (1.0 + r))


def toy_tyre_force(y, rate, k, c, y2):
    """A stiffening tyre: ``max(0, k y (1 + y/y2) + c y')`` while deflected, else 0."""
    f = k * y * (1.0 + y / y2) + c * rate
    return if_then_else(y > 0.0, maximum(f, 0.0 * f), 0.0 * f)  # noqa: F821


@dataclass(frozen=True)
class ToyTyre(TyreLaw):
    """Toy tyre law: k [N/m], c [N s/m] from [tyre]; y2 [m] (stiffening length) from [tyre_law.*]."""

    k: float
    c: float
    y2: float

    name: ClassVar[str] = "toy-stiffening"
    UNITS: ClassVar[dict] = {"k": "N/m", "c": "N s/m", "y2": "m"}
    STIFFNESS_FIELDS: ClassVar[tuple] = ("k",)
    DAMPING_FIELDS: ClassVar[tuple] = ("c",)
    force = staticmethod(toy_tyre_force)

    @classmethod
    def from_aircraft(cls, k, c, tab=None, where="", prefix=""):
        return cls(k=float(k), c=float(c), y2=float(tab["y2"]))


Y2 = {"nose": 0.05, "main": 0.08}


@pytest.fixture(scope="module")
def toy_laws():
    registry.register_strut_law(ToyStrut)
    registry.register_tyre_law(ToyTyre)
    yield
    registry.unregister(ToyStrut.name, "strut")
    registry.unregister(ToyTyre.name, "tyre")


@pytest.fixture(scope="module")
def uncalibrated(toy_laws, tmp_path_factory):
    """The B737-800 file naming the toy laws per gear, with rough (uncalibrated) strut parameters."""
    text = (DATA_DIR / "b737-800.toml").read_text()
    head = text[:text.index(NONLINEAR_MARKER)]
    tyres = "".join(f'[tyre_law.{g}]\nlaw = "toy-stiffening"\ny2 = {y2!r}\n\n' for g, y2 in Y2.items())
    struts = ("[nonlinear]\ncalibration = \"none yet\"\n\n"
              "[nonlinear.nose]\nlaw = \"toy-bilinear\"\nk = 5.0e4\ncc = 1.0e5\nce = 1.5e5\n\n"
              "[nonlinear.main]\nlaw = \"toy-bilinear\"\nk = 9.0e5\ncc = 5.0e5\nce = 7.0e5\n")
    path = tmp_path_factory.mktemp("toy") / "toy-laws.toml"
    path.write_text(head + tyres + struts)
    return path


@pytest.fixture(scope="module")
def calibrated(uncalibrated):
    """``taxisim calibrate --write`` on the toy-law file: the protocol's generic calibration."""
    from mbs.cli import main
    out = uncalibrated.with_name("toy-calibrated.toml")
    assert main(["calibrate", "--aircraft", str(uncalibrated), "--write", str(out)]) == 0
    return out


def test_registry_names_and_refuses(toy_laws):
    assert registry.strut_law("toy-bilinear") is ToyStrut and registry.tyre_law("toy-stiffening") is ToyTyre
    with pytest.raises(ValueError, match="already registered"):
        registry.register_strut_law(type("Other", (ToyStrut,), {"name": "toy-bilinear"}))
    with pytest.raises(ValueError, match="unknown strut law 'nope'; valid: .*toy-bilinear"):
        registry.strut_law("nope")


def test_file_names_the_laws_per_gear(uncalibrated):
    ac = load_aircraft(uncalibrated)
    assert type(ac.nonlinear["nose"]) is ToyStrut and ac.nonlinear["main"] == ToyStrut(k=9.0e5, cc=5.0e5, ce=7.0e5)
    tyres = registry.tyre_laws(ac)
    assert [type(t) for t in tyres] == [ToyTyre] * 3
    assert tyres[1] == ToyTyre(k=ac.kr, c=ac.cr, y2=Y2["main"])
    assert [type(t) for t in registry.tyre_laws(ac, "linear")] == [registry.LINEAR_TYRE] * 3


def _rest_deflection(W, k, y2):
    """Closed form: k y (1 + y/y2) = W."""
    return 0.5 * y2 * (-1.0 + math.sqrt(1.0 + 4.0 * W / (k * y2)))


def test_calibrate_and_the_pem_reference_return_table2(calibrated):
    """The calibrated toy laws linearise to the file's [strut] values at the reference condition."""
    from profiles.psd_models import get_preset
    from psd_reference.statlin import _equivalent_tyres, resolve_gear_laws, statistical_linearisation

    ac = load_aircraft(calibrated)
    assert {type(v) for v in ac.nonlinear.values()} == {ToyStrut}
    assert ac.nonlinear_meta["toy_ratio"] == 1.5 and ac.nonlinear_meta["calibrated_from"]["toy_ratio"] == 1.5
    for law in ac.nonlinear.values():
        assert law.ce == pytest.approx(1.5 * law.cc, rel=1e-12)  # the shape survives the scaling
    res = statistical_linearisation(ac, get_preset("asphalt-china"), SPEED_REF)
    np.testing.assert_allclose(res.K_eq, ac.strut_stiffness, rtol=1e-6)
    np.testing.assert_allclose(res.C_eq, ac.strut_damping, rtol=1e-6)
    # the file's laws are its calibrated ones: a run takes them as they are
    assert resolve_gear_laws(ac).source == "file"
    # the toy tyre is linearised about its own rest deflection: k (1 + 2 y0/y2), c (linear in y, no clip)
    tyres = registry.tyre_laws(ac)
    lin, _ = _equivalent_tyres(ac, ac, tyres, np.array(res.K_eq), np.array(res.C_eq),
                               *_pseudo(ac), band=(0.1, 30.0), lift=0.0)
    for i, g in enumerate("nrl"):
        y0 = _rest_deflection(static_loads(ac)[i], ac.tyre_stiffness[i], tyres[i].y2)
        assert tyres[i].rest_deflection(static_loads(ac)[i]) == pytest.approx(y0, rel=1e-12)
        assert getattr(lin, "k" + g) == pytest.approx(ac.tyre_stiffness[i] * (1 + 2 * y0 / tyres[i].y2), rel=1e-9)
        assert getattr(lin, "c" + g) == pytest.approx(ac.tyre_damping[i], rel=1e-9)


def _pseudo(ac):
    from profiles.psd_models import get_preset
    from psd_reference.pem import frequency_grid, input_csd, pseudo_excitations
    freq = frequency_grid((0.1, 30.0), 0.01)
    return pseudo_excitations(input_csd(ac, get_preset("asphalt-china"), freq, SPEED_REF, "isotropic")), freq


@pytest.fixture(scope="module")
def runs(calibrated):
    from mbs import excitation, scenarios, simulate
    from profiles.psd_models import get_preset
    ac = load_aircraft(calibrated)
    sc = scenarios.taxi(SPEED_REF, 6.0)
    exc = excitation.synthesised(ac, get_preset("asphalt-china"), sc.distance, seed=3, taper_length=5.0)
    return ac, {e: simulate.run(ac, sc, exc, engine=e) for e in ("exudyn", "fast")}


def test_both_engines_run_the_toy_laws_and_agree(runs):
    from mbs.outputs import SERIES
    ac, res = runs
    ex, fa = res["exudyn"], res["fast"]
    for name in SERIES:
        a, b = ex.series[name], fa.series[name]
        assert np.sqrt(np.mean((a - b) ** 2)) <= ENGINE_RTOL * np.sqrt(np.mean(a ** 2)), name
    laws = ac.nonlinear
    for run in (ex, fa):
        s = run.series
        for i, g in enumerate("nrl"):
            law = laws["nose" if g == "n" else "main"]
            W = static_loads(ac)[i] - ac.unsprung_masses[i] * 9.80665
            x, u = s[f"stroke_{g}"], s[f"stroke_vel_{g}"]
            expect = np.maximum(W + law.k * x, 0.0) + np.where(u > 0, law.cc, law.ce) * u
            np.testing.assert_allclose(s[f"strut_force_{g}"], expect, rtol=1e-12, atol=1e-6)
            y, k, y2 = s[f"tyre_deflection_{g}"], ac.tyre_stiffness[i], Y2["nose" if g == "n" else "main"]
            assert y[0] == pytest.approx(_rest_deflection(static_loads(ac)[i], k, y2), rel=1e-9)
            rate = run.dq[:, i] - run.V[:, 3 + i]
            f = k * y * (1 + y / y2) + ac.tyre_damping[i] * rate
            expect = np.where(y > 0, np.maximum(f, 0.0), 0.0)
            np.testing.assert_allclose(s[f"tyre_force_{g}"], expect, rtol=1e-12, atol=1e-6)
    # the toy tyre is not the point tyre: the static deflection differs from Wt/k
    assert ex.series["tyre_deflection_n"][0] < static_loads(ac)[0] / ac.kn


def test_nonlinear_monte_carlo_scales_the_toy_laws(calibrated, tmp_path):
    from mbs.gear import gear_laws
    from mbs.studies import montecarlo as nl
    ac = load_aircraft(calibrated)
    f = {"Kn": 1.1, "Cmain": 0.9}
    base, scaled = gear_laws(ac), nl.scaled_gear_laws(ac, f)
    assert scaled[0] == ToyStrut(k=base[0].k * 1.1, cc=base[0].cc, ce=base[0].ce)
    assert scaled[1] == ToyStrut(k=base[1].k, cc=base[1].cc * 0.9, ce=base[1].ce * 0.9)
    s = nl.NonlinearStudy(samples=2, seed=1, cases=("Kn",),
                          run={**nl.DEFAULT_RUN, "duration_s": 11.0}, aircraft=ac)
    one = nl.run_nonlinear_study(s, nl.run_sample, tmp_path / "one.jsonl")
    two = nl.run_nonlinear_study(s, nl.run_sample, tmp_path / "two.jsonl", batch_fn=nl.run_sample_batch,
                                 batch_size=2)
    assert np.all(np.isfinite(one.variance)) and np.all(one.variance > 0)
    np.testing.assert_allclose(two.variance, one.variance, rtol=1e-12)
