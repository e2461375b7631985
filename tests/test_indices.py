"""Tests of profiles.indices: IRI, straightedge and Boeing bump analysis, against closed forms."""
import numpy as np
import pytest

from profiles.indices import (
    STRAIGHTEDGE_PRESETS,
    BumpCriteria,
    BumpCriteriaError,
    IndexInputError,
    IndexLengthError,
    bump_analysis,
    iri,
    read_bump_criteria,
    straightedge,
)
from profiles.profile_io import Profile, ProfileLengthError

V_IRI = 80.0 / 3.6  # m/s
K1, K2, C, MU = 653.0, 63.3, 6.0, 0.15  # golden car, ASTM E1926 (typed here, not imported)


def golden_car_deflection_rate(wavelength_m, amplitude_m):
    """Steady-state amplitude of zs' - zu' [m/s] for z = a sin(2 pi x / lambda) at 80 km/h.

    Per unit sprung mass: zs'' + c(zs' - zu') + k2(zs - zu) = 0,
    mu zu'' - c(zs' - zu') - k2(zs - zu) + k1 zu = k1 y; solved for the complex amplitudes.
    """
    w = 2 * np.pi * V_IRI / wavelength_m
    M = np.array([[-w**2 + 1j * w * C + K2, -(1j * w * C + K2)],
                  [-(1j * w * C + K2), -MU * w**2 + 1j * w * C + K2 + K1]])
    zs, zu = np.linalg.solve(M, np.array([0.0, K1 * amplitude_m]))
    return w * abs(zs - zu)


def image_bound(wavelength_m, dx_m, amplitude_m=1.0):
    """Bound on |delta IRI / IRI| from the images of a linearly interpolated sampled sinusoid.

    The interpolant of samples every dx of a sin(2 pi x/lambda) is the fundamental at a sinc^2(dx/lambda)
    plus images at n/lambda, n = m N +- 1 (N = lambda/dx), of elevation a sinc^2(n dx/lambda). To first
    order an image of deflection-rate amplitude r_n changes mean|f| by mean(sign(f_1) r_n cos(...)) and the
    square wave sign(f_1) has harmonic amplitudes 4/(pi n) at odd n only, so |delta| <= r_n 2/(pi n);
    relative to mean|f_1| = (2/pi) r_1 that is r_n / (n r_1). Summed over m = 1..5 (the rest is smaller).
    """
    N = round(wavelength_m / dx_m)
    r1 = golden_car_deflection_rate(wavelength_m, amplitude_m * np.sinc(dx_m / wavelength_m) ** 2)
    total = 0.0
    for m in range(1, 6):
        for n in (m * N - 1, m * N + 1):
            rn = golden_car_deflection_rate(wavelength_m / n, amplitude_m * np.sinc(n * dx_m / wavelength_m) ** 2)
            total += rn / (n * r1)
    return total


def random_profile(seed, length=300.0, dx=0.5, sigma=0.002):
    rng = np.random.default_rng(seed)
    x = np.arange(0.0, length + dx / 2, dx)
    return x, np.cumsum(rng.normal(0.0, sigma, x.size)), rng


# --------------------------------------------------------------------------------------------- IRI

@pytest.mark.parametrize("wavelength", [2.0, 5.0, 10.0, 20.0])
def test_iri_of_sinusoid_matches_golden_car_frf(wavelength):
    a = 0.005
    dx = wavelength / 400
    x = np.arange(0.0, 600.0 + dx / 2, dx)
    res = iri(x, a * np.sin(2 * np.pi * x / wavelength), segment_m=100.0, method="exact", moving_average=False)
    # mean |A sin| = (2/pi) A over whole periods (every 100 m segment holds whole wavelengths); the
    # rectified slope is |zs' - zu'| / v. The piecewise-linear interpolant of the samples carries the
    # fundamental at a * sinc^2(dx/lambda) (linear interpolation = triangle kernel) plus images, bounded
    # by image_bound (below 1e-8 here).
    expected = 1000 * (2 / np.pi) * golden_car_deflection_rate(wavelength, a) / V_IRI * np.sinc(dx / wavelength) ** 2
    # segments from 200 m: the slowest mode decays as exp(-2.59 t), exp(-2.59 * 200/22.2) < 1e-10, so the
    # start transient is gone; left are the images and rounding (1e-10).
    assert res.start_m[2] == pytest.approx(200.0)
    np.testing.assert_allclose(res.iri_m_per_km[2:], expected, rtol=image_bound(wavelength, dx) + 1e-10)


def test_iri_moving_average_attenuates_like_its_kernel():
    wavelength, a, dx = 2.0, 0.005, 0.05
    x = np.arange(0.0, 600.0 + dx / 2, dx)
    z = a * np.sin(2 * np.pi * x / wavelength)
    raw = iri(x, z, segment_m=100.0, method="exact", moving_average=False)
    smooth = iri(x, z, segment_m=100.0, method="exact")  # spacing 50 mm < 250 mm: averaged by default
    assert smooth.moving_average_m == 0.25 and raw.moving_average_m == 0.0
    # no station dropped: within 0.25 m of the end the window shrinks to the last station
    assert smooth.analysed_to_m == 600.0 and smooth.remainder_m == 0.0 and smooth.iri_m_per_km.size == 6
    # The exact average of the linear interpolant over b = k dx (k = 5) at the stations is the
    # trapezoid-weighted k-sample average (1/k)[1/2, 1, 1, 1, 1, 1/2], whose gain at theta = pi dx/lambda is
    # sin(k theta)/(k tan theta) (not sinc(b/lambda), 0.2 % away); the samples stay a sampled sinusoid, so
    # the two interpolants differ by that gain and a phase. Steady-state segments (from 200 m) only; each
    # result carries the image error of image_bound (4e-7 at lambda/dx = 40), hence twice that.
    k, theta = 5, np.pi * dx / wavelength
    gain = np.sin(k * theta) / (k * np.tan(theta))
    np.testing.assert_allclose(smooth.iri_m_per_km[2:5], raw.iri_m_per_km[2:5] * gain,
                               rtol=2 * image_bound(wavelength, dx) + 1e-10)


@pytest.mark.parametrize("method", ["astm", "exact"])
def test_iri_constant_slope_is_zero(method):
    x = np.linspace(0.0, 100.0, 201)
    res = iri(x, 0.01 * x - 0.3, segment_m=25.0, method=method)
    # initialised at the slope, the car is in its steady state from the start: only rounding (1e-12 m/km)
    np.testing.assert_allclose(res.iri_m_per_km, 0.0, atol=1e-10)
    assert res.initial_slope == pytest.approx(0.01)


def test_iri_irregular_stations_on_straight_pieces_change_nothing():
    x, z, rng = random_profile(1)
    regular = iri(x, z, segment_m=50.0, method="exact", moving_average=False)
    xi = np.sort(np.concatenate([x, rng.uniform(0.0, 300.0, 2000)]))
    irregular = iri(xi, np.interp(xi, x, z), segment_m=50.0, method="exact", moving_average=False)
    # exact state transition per interval: the inserted stations only split intervals of constant input.
    # What can differ is rounding (1e-15 per step over 2600 steps) and the sub-step search missing a pair
    # of roots, which the 0.05 m sub-step (10x finer than the 0.5 m spacing) makes vanish here: rtol 1e-9.
    np.testing.assert_allclose(irregular.iri_m_per_km, regular.iri_m_per_km, rtol=1e-9)
    assert irregular.overall_m_per_km == pytest.approx(regular.overall_m_per_km, rel=1e-9)
    np.testing.assert_array_equal(regular.start_m, np.arange(6) * 50.0)


@pytest.mark.parametrize("method", ["astm", "exact"])
def test_iri_segments_add_up_and_remainder_is_reported(method):
    x, z, _ = random_profile(2, length=250.0)
    fifty = iri(x, z, segment_m=50.0, method=method, moving_average=False)
    hundred = iri(x, z, segment_m=100.0, method=method, moving_average=False)
    assert hundred.remainder_m == pytest.approx(50.0) and fifty.remainder_m == pytest.approx(0.0)
    np.testing.assert_allclose(hundred.end_m, [100.0, 200.0])
    # the integral is additive over segments: a 100 m IRI is the mean of its two 50 m IRIs (rounding only)
    np.testing.assert_allclose(hundred.iri_m_per_km, fifty.iri_m_per_km[:4].reshape(2, 2).mean(axis=1),
                               rtol=1e-12)
    assert fifty.overall_m_per_km == pytest.approx(np.mean(fifty.iri_m_per_km), rel=1e-12)
    assert hundred.overall_m_per_km == pytest.approx(fifty.overall_m_per_km, rel=1e-12)
    whole = iri(x, z, method=method, moving_average=False)
    assert whole.iri_m_per_km.size == 1 and whole.iri_m_per_km[0] == pytest.approx(whole.overall_m_per_km)
    d = whole.as_dict()
    assert d["start_m"] == [0.0] and d["remainder_m"] == 0.0
    # issue 21: the 50 m remainder of the 100 m segmentation is a segment of its own (SEGMENT_RULE): its IRI
    # is the 200-250 m segment of the 50 m segmentation, and the segments' integrals add up to the whole
    start, end, values = hundred.segments()
    np.testing.assert_allclose(start, [0.0, 100.0, 200.0])
    np.testing.assert_allclose(end, [100.0, 200.0, 250.0])
    assert values[-1] == pytest.approx(fifty.iri_m_per_km[4], rel=1e-12)
    assert np.sum(values * (end - start)) == pytest.approx(hundred.overall_m_per_km * 250.0, rel=1e-12)
    assert np.isnan(fifty.remainder_m_per_km) and fifty.segments()[0].size == 5


@pytest.mark.parametrize("method", ["astm", "exact"])
def test_iri_accepts_a_profile_track(method):
    x, z, _ = random_profile(3, length=100.0, dx=0.25)
    p = Profile(x=x, tracks=np.vstack([z, 2 * z]), y_offsets=[0.0, 1.0])
    a = iri(p, track=1, segment_m=20.0, method=method)
    b = iri(x, 2 * z, segment_m=20.0, method=method)
    np.testing.assert_array_equal(a.iri_m_per_km, b.iri_m_per_km)
    # linear in the profile: twice the elevations, twice the IRI
    np.testing.assert_allclose(iri(p, segment_m=20.0, method=method).iri_m_per_km * 2, a.iri_m_per_km, rtol=1e-12)


def test_iri_errors():
    x = np.linspace(0.0, 10.0, 41)
    with pytest.raises(IndexLengthError, match="initialisation needs 11 m"):
        iri(x, np.zeros_like(x), moving_average=False)
    x = np.linspace(0.0, 50.0, 201)
    with pytest.raises(ProfileLengthError, match="segment_m=60 m is longer"):
        iri(x, np.zeros_like(x), segment_m=60.0)
    with pytest.raises(IndexInputError, match="segment_m: expected a positive number"):
        iri(x, np.zeros_like(x), segment_m=-1.0)
    with pytest.raises(IndexInputError, match="strictly increasing"):
        iri(x[::-1], np.zeros_like(x))
    with pytest.raises(IndexInputError, match="does not match"):
        iri(x, np.zeros(5))
    with pytest.raises(IndexInputError, match="z: elevations"):
        iri(x)
    p = Profile(x=x, tracks=np.zeros_like(x), y_offsets=[0.0])
    with pytest.raises(IndexInputError, match="either a Profile"):
        iri(p, np.zeros_like(x))
    with pytest.raises(IndexInputError, match="track: expected an index below 1"):
        iri(p, track=3)
    with pytest.raises(IndexInputError, match="method: expected one of astm, exact, got 'proval'"):
        iri(x, np.zeros_like(x), method="proval")


# --------------------------------------------------------------------------------------- straightedge

def v_dip(x, centre, half_width, depth):
    return -depth * np.clip(1 - np.abs(x - centre) / half_width, 0.0, None)


def test_rolling_straightedge_on_a_triangular_dip():
    x = np.round(np.arange(0.0, 20.0 + 1e-9, 0.05), 12)
    d = 0.004
    res = straightedge(x, v_dip(x, 10.0, 0.5, d), preset="icao")
    assert res.length_m == 3.0 and res.limit_m == 0.003 and res.mode == "rolling"
    # both ends on the flat with the dip inside: placements starting in [7.5, 9.5] read the full depth
    full = (res.start_m >= 7.5 - 1e-9) & (res.start_m <= 9.5 + 1e-9)
    np.testing.assert_allclose(res.deviation_m[full], d, rtol=1e-12)
    np.testing.assert_allclose(res.location_m[full], 10.0, atol=1e-9)
    # one end on the dip's flank: with t the distance of that end into the dip from its outer edge,
    # dev = d [1 - 2 t (2.5 + t)/3] > 0.75 d  <=>  2t^2 + 5t - 0.75 < 0  <=>  t < (-5 + sqrt(31))/4 = 0.142;
    # so the run of placements over 3 mm starts at the first station above 7.5 - 0.142 = 7.358 (7.40) and
    # its last placement starts at the last station below 9.5 + 0.142 = 9.642 (9.60), ending 3 m later.
    assert len(res.exceedances) == 1
    e = res.exceedances[0]
    assert e.start_m == pytest.approx(7.40) and e.end_m == pytest.approx(12.60)
    assert e.max_deviation_m == pytest.approx(d, rel=1e-12) and e.location_m == pytest.approx(10.0)
    assert straightedge(x, v_dip(x, 10.0, 0.5, d), preset="faa").exceedances == ()
    assert res.as_dict()["exceedances"][0]["end_m"] == pytest.approx(12.60)


def test_rolling_and_midpoint_on_a_parabola_read_c_half_length_squared():
    x = np.round(np.arange(0.0, 30.0 + 1e-9, 0.05), 12)
    c = 0.002  # z = c (x - 15)^2 [m], curvature 2c
    z = c * (x - 15.0) ** 2
    for mode in ("rolling", "midpoint"):
        res = straightedge(x, z, length_m=3.0, mode=mode)
        # chord of a parabola over [s, s + L] lies c (L/2)^2 above it at the centre, for every s; the centre
        # is a station (L/2 = 30 spacings), where the sampled profile is exact: rounding only
        np.testing.assert_allclose(res.deviation_m, c * 1.5**2, rtol=1e-9)
        np.testing.assert_allclose(res.location_m, res.start_m + 1.5, atol=1e-9)


def test_physical_straightedge_rests_on_the_flat_beside_a_dip():
    x = np.round(np.arange(0.0, 20.0 + 1e-9, 0.05), 12)
    d = 0.004
    z = v_dip(x, 10.0, 0.5, d)
    i = int(np.argmin(np.abs(x - 10.0)))  # placement starting at the bottom of the dip
    rolling = straightedge(x, z, length_m=3.0, mode="rolling")
    phys = straightedge(x, z, length_m=3.0, mode="physical")
    between = straightedge(x, z, length_m=3.0, mode="physical_between_supports")
    # rolling: the chord from the bottom rises 4 mm over 3 m, the flank 4 mm over 0.5 m: profile above it
    assert rolling.deviation_m[i] == 0.0
    # physical: the centre (11.5 m) is on the flat, the straightedge rests on it, the end hangs over the
    # dip bottom: type 1 reads the depth at the cantilevered end, type 2 nothing between the supports
    assert phys.deviation_m[i] == pytest.approx(d, rel=1e-12) and phys.location_m[i] == pytest.approx(10.0)
    assert between.deviation_m[i] == 0.0
    # with the dip fully inside, all three read the depth
    j = int(np.argmin(np.abs(x - 8.5)))
    for r in (rolling, phys, between):
        assert r.deviation_m[j] == pytest.approx(d, rel=1e-12)


def test_physical_straightedge_matches_brute_force_supporting_line():
    x, z, _ = random_profile(5, length=12.0, dx=0.1, sigma=0.001)
    Ls = 1.0
    phys = straightedge(x, z, length_m=Ls, mode="physical")
    between = straightedge(x, z, length_m=Ls, mode="physical_between_supports")
    for i in range(phys.start_m.size):
        s = x[i]
        inside = (x > s + 1e-9) & (x < s + Ls - 1e-9)
        px = np.concatenate([[s], x[inside], [s + Ls]])
        pz = np.concatenate([[z[i]], z[inside], [np.interp(s + Ls, x, z)]])
        m = s + Ls / 2
        # the resting line: the pair (p left of the centre, q right of it) whose line is above every point
        best = None
        for p in np.flatnonzero(px <= m):
            for q in np.flatnonzero(px > m):
                line = pz[p] + (pz[q] - pz[p]) * (px - px[p]) / (px[q] - px[p])
                if np.all(line >= pz - 1e-12):
                    best = (p, q, line)
                    break
            if best:
                break
        p, q, line = best
        assert phys.deviation_m[i] == pytest.approx(np.max(line - pz), abs=1e-12)
        sup = (px >= px[p]) & (px <= px[q])
        assert between.deviation_m[i] == pytest.approx(max(0.0, np.max((line - pz)[sup])), abs=1e-12)


def test_straightedge_presets_and_errors():
    assert STRAIGHTEDGE_PRESETS["faa"].length_m == pytest.approx(3.6576)
    assert STRAIGHTEDGE_PRESETS["faa"].limit_m == pytest.approx(0.00635)
    x = np.linspace(0.0, 10.0, 101)
    z = np.zeros_like(x)
    r = straightedge(x, z, preset="faa", limit_m=0.001)
    assert r.length_m == pytest.approx(3.6576) and r.limit_m == 0.001
    assert r.start_m[-1] <= 10.0 - 3.6576 + 1e-9 and r.max_deviation_m == 0.0
    with pytest.raises(IndexLengthError, match="two station spacings"):
        straightedge(x, z, length_m=0.15)
    with pytest.raises(IndexLengthError, match="length_m=12 m is longer than the profile"):
        straightedge(x, z, length_m=12.0)
    with pytest.raises(IndexInputError, match="preset: expected one of icao, faa"):
        straightedge(x, z, preset="nasa")
    with pytest.raises(IndexInputError, match="mode: expected one of"):
        straightedge(x, z, length_m=3.0, mode="floating")
    with pytest.raises(IndexInputError, match="length_m: a straightedge length"):
        straightedge(x, z)


# -------------------------------------------------------------------------------------------- bump

def parabolic_bump(x, centre, half_width, height):
    return height * np.clip(1 - ((x - centre) / half_width) ** 2, 0.0, None)


def test_bump_height_and_length_of_a_single_parabolic_bump():
    x = np.round(np.arange(0.0, 100.0 + 1e-9, 0.1), 12)
    h, hw = 0.02, 5.0
    z = parabolic_bump(x, 50.0, hw, h)
    flat = BumpCriteria([0.1, 200.0], [0.01, 0.01], source="flat 10 mm")
    res = bump_analysis(x, z, flat, lengths_m=[4.0, 10.0, 20.0, 40.0])
    foot = int(np.argmin(np.abs(x - 45.0)))
    # straightedges from the foot at 45 m over the crest (lengths >= 10 m = bump width): chord on the flat,
    # H = h at the crest (a station), L = distance from the crest to the nearer end = 5 m
    np.testing.assert_allclose(res.deviation_m[foot, 1:], h, rtol=1e-12)
    np.testing.assert_allclose(res.location_m[foot, 1:], 50.0, atol=1e-9)
    np.testing.assert_allclose(res.bump_length_m[foot, 1:], 5.0, atol=1e-9)
    # a 4 m chord centred on the crest, both ends on the parabola: H = h (2/5)^2, L = 2 m
    s = int(np.argmin(np.abs(x - 48.0)))
    assert res.deviation_m[s, 0] == pytest.approx(h * (2.0 / hw) ** 2, rel=1e-9)
    assert res.bump_length_m[s, 0] == pytest.approx(2.0)
    # no chord between two points of this profile deviates by more than h (concave bump on a flat), so with a
    # flat 10 mm criterion the worst BBI is 2, at the crest
    worst = res.worst()
    assert worst["bbi"] == pytest.approx(2.0, rel=1e-12) and worst["location_m"] == pytest.approx(50.0)
    assert np.nanmax(res.bbi_max) == pytest.approx(2.0)
    assert res.as_dict()["n_start_bbi_over_1"] > 0
    # a 40 m straightedge does not fit after 60 m: NaN there
    assert np.isnan(res.deviation_m[x > 60.0 + 1e-9, 3]).all()


def test_bump_default_lengths_are_geometric_from_two_spacings_to_120_m():
    x = np.round(np.arange(0.0, 300.0 + 1e-9, 0.25), 12)
    res = bump_analysis(x, np.zeros_like(x), criteria=None)
    L = res.straightedge_m
    assert L[0] == pytest.approx(0.5) and L[-1] == pytest.approx(120.0)
    np.testing.assert_allclose(L[1:] / L[:-1], (120.0 / 0.5) ** (1 / (L.size - 1)))
    assert L[1] / L[0] <= 10 ** (1 / 20) + 1e-12
    assert res.bbi is None and res.worst()["height_m"] == 0.0


def test_bump_criteria_interpolation():
    c_lin = BumpCriteria([1.0, 100.0], [0.01, 0.1])
    c_log = BumpCriteria([1.0, 100.0], [0.01, 0.1], interpolation="loglog")
    # linear: H(50.5) = the mean of the ends; log-log: H(10) = the geometric mean of the ends
    assert c_lin.acceptable_height_m(50.5) == pytest.approx(0.055)
    assert c_log.acceptable_height_m(10.0) == pytest.approx(np.sqrt(0.01 * 0.1))
    assert np.isnan(c_lin.acceptable_height_m([0.5, 101.0])).all()
    with pytest.raises(BumpCriteriaError, match="strictly increasing"):
        BumpCriteria([1.0, 1.0], [0.01, 0.02])
    with pytest.raises(BumpCriteriaError, match="interpolation must be"):
        BumpCriteria([1.0, 2.0], [0.01, 0.02], interpolation="spline")


def test_read_bump_criteria(tmp_path):
    good = tmp_path / "curve.csv"
    good.write_text("# my curve\nL_m, H_m\n1.0, 0.01\n\n10; 0.03\n100\t0.1\n")
    c = read_bump_criteria(good, interpolation="loglog")
    np.testing.assert_array_equal(c.length_m, [1.0, 10.0, 100.0])
    assert c.interpolation == "loglog" and c.source == str(good)
    # the wording of every table reader (profiles.tables, issue 21): file, line, column (number and name),
    # what was expected, what was found
    cases = [("1.0, 0.01\n2.0, abc\n", r"line 2, column 2 \('H \[m\]'\): expected a number, got 'abc'"),
             ("1.0, 0.01\n2.0, inf\n", r"line 2, column 2 \('H \[m\]'\): expected a finite number, got 'inf'"),
             ("1.0, 0.01\n0.5, 0.02\n", r"line 2, column 1 \('L \[m\]'\): expected a length greater than 1 on "
                                         r"line 1 \(L strictly increasing\), got 0.5"),
             ("1.0, 0.01, 7\n", r"line 1: expected 2 columns \(L \[m\], H \[m\]\), found 3"),
             ("1.0, -0.01\n2.0, 0.02\n", r"line 1, column 2 \('H \[m\]'\): expected a value > 0, got -0.01"),
             ("# only\n1.0, 0.01\n", r"expected at least 2 data lines")]
    for k, (text, msg) in enumerate(cases):
        p = tmp_path / f"bad{k}.txt"
        p.write_text(text)
        with pytest.raises(BumpCriteriaError, match=msg):
            read_bump_criteria(p)
    with pytest.raises(BumpCriteriaError, match="missing.txt: cannot read"):
        read_bump_criteria(tmp_path / "missing.txt")


def test_read_bump_criteria_binary_and_latin1_files(tmp_path):
    """Issue 19 item 9: a binary file is a one-line input error naming it (was a UnicodeDecodeError); a
    Latin-1 file (a degree sign in a comment) is read, as the profile reader reads one."""
    binary = tmp_path / "curve.bin"
    binary.write_bytes(b"\x00\x01\xff\xfe" * 16)
    with pytest.raises(BumpCriteriaError, match=r"curve.bin: binary file; expected a text table of bump criteria"):
        read_bump_criteria(binary)
    latin = tmp_path / "latin.txt"
    latin.write_bytes("# H at 20 \xb0C, L [m]; H [m]\n1.0 0.01\n10 0.03\n".encode("latin-1"))
    c = read_bump_criteria(latin)
    np.testing.assert_array_equal(c.length_m, [1.0, 10.0])
    np.testing.assert_array_equal(c.height_m, [0.01, 0.03])


def test_bump_errors():
    x = np.linspace(0.0, 10.0, 101)
    z = np.zeros_like(x)
    with pytest.raises(IndexLengthError, match="12 m straightedge is longer"):
        bump_analysis(x, z, lengths_m=[1.0, 12.0])
    with pytest.raises(BumpCriteriaError, match=r"\(2, n\) table"):
        bump_analysis(x, z, criteria=[1.0, 2.0, 3.0])
    with pytest.raises(IndexLengthError, match="two station"):
        bump_analysis(x[:2], z[:2], max_length_m=0.1)


def test_chunked_evaluation_gives_the_same_numbers(monkeypatch):
    from profiles import indices

    x, z, _ = random_profile(9, length=120.0, dx=0.25)
    crit = BumpCriteria([0.5, 120.0], [0.01, 0.05])
    before = (iri(x, z, segment_m=20.0, method="exact").iri_m_per_km,
              [straightedge(x, z, length_m=7.0, mode=m).deviation_m for m in ("rolling", "physical")],
              bump_analysis(x, z, crit, lengths_per_decade=5).bbi)
    monkeypatch.setattr(indices, "_CHUNK_ELEMENTS", 800)  # many small blocks instead of one
    after = (iri(x, z, segment_m=20.0, method="exact").iri_m_per_km,
             [straightedge(x, z, length_m=7.0, mode=m).deviation_m for m in ("rolling", "physical")],
             bump_analysis(x, z, crit, lengths_per_decade=5).bbi)
    np.testing.assert_array_equal(after[0], before[0])
    for a, b in zip(after[1], before[1]):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(after[2], before[2])


def test_bump_analysis_is_the_plain_window_scan_to_the_last_bit():
    """Issue 20 part 6: the compiled, pruned bump scan (profiles._bump_kernel) must find, for every start and
    length, the same station (the first on a tie) and the same deviation as a plain scan of every station of
    the window, written here with numpy one window at a time. 2001 stations at 0.05 m, a rough walk, a
    bump and an exactly flat stretch (ties at zero), lengths up to 95 m: windows of 1900 stations, where
    the pruning skips most blocks and superblocks."""
    rng = np.random.default_rng(17)
    x = np.round(np.arange(0.0, 100.0 + 0.025, 0.05), 12)
    z = np.cumsum(rng.normal(0.0, 3e-4, x.size))
    z[600:900] = 0.0
    z += np.where((x > 40) & (x < 50), 0.02 * (1 - np.cos(2 * np.pi * (x - 40) / 10)), 0.0)
    lengths = [0.15, 3.3, 26.0, 61.0, 95.0]
    res = bump_analysis(x, z, criteria=None, lengths_m=lengths)
    for j, Ls in enumerate(lengths):
        for i in range(x.size):
            end = x[i] + Ls
            if end > x[-1] + 1e-9:
                assert np.isnan(res.deviation_m[i, j])
                continue
            inside = np.flatnonzero((x > x[i]) & (x < end - 1e-9 * max(1.0, abs(end))))
            ze = np.interp(end, x, z)
            d = z[inside] - (z[i] + (ze - z[i]) * (x[inside] - x[i]) / Ls)
            k = int(np.argmax(np.abs(d)))
            assert res.deviation_m[i, j] == d[k] and res.location_m[i, j] == x[inside[k]], (i, Ls)
            assert res.bump_length_m[i, j] == min(x[inside[k]] - x[i], end - x[inside[k]])


@pytest.mark.parametrize("mode", ["rolling", "physical", "physical_between_supports"])
def test_compiled_straightedge_is_the_window_matrix_form_to_the_last_bit(mode):
    """Issue 20 part 6: the compiled straightedge (one window at a time) must give, for every placement, the
    same deviation and location as the numpy window-matrix form it replaced (kept as
    ``profiles.indices._straightedge_vectorised`` for the midpoint mode): a rough walk with a bump, an exactly
    flat stretch (ties at zero, where the location is the start) with two equal one-station dips (ties of the
    largest gap: the first wins) and a plateau of equal highs (ties between supports), at 0.05 m and on irregular stations, for the ICAO and FAA lengths and a 7 m one."""
    import profiles.indices as I

    rng = np.random.default_rng(5)
    x_reg = np.round(np.arange(0.0, 60.0 + 0.025, 0.05), 12)
    x_irr = np.cumsum(rng.uniform(0.03, 0.08, 1200))
    for x in (x_reg, x_irr):
        z = np.cumsum(rng.normal(0.0, 4e-4, x.size))
        z[800:1100] = 0.0
        z[850] = z[870] = -1e-3  # two equal dips on the flat: equal gaps under a level straightedge (the first wins)
        z[600:640] = z[600:640].max()
        z += np.where((x > 20) & (x < 25), 0.01 * (1 - np.cos(2 * np.pi * (x - 20) / 5)), 0.0)
        for Ls in (3.0, 3.6576, 7.0):
            res = straightedge(x, z, length_m=Ls, mode=mode)
            nwin = res.deviation_m.size
            width = int(np.max(np.searchsorted(x, x[:nwin] + Ls) - np.arange(nwin))) + 2
            dev, loc = np.empty(nwin), np.empty(nwin)
            I._straightedge_vectorised(x, z, Ls, nwin, width, mode, dev, loc)
            np.testing.assert_array_equal(res.deviation_m, dev)
            np.testing.assert_array_equal(res.location_m, loc)
            assert np.any(dev == 0.0) and np.any(dev > 1e-3)  # the flat stretch and the bump are both there


def test_group_argmax_is_the_last_index_of_each_group_maximum():
    """Issue 20 part 6: the compiled per-group argmax (mbs.studies.assess._group_argmax) against a plain loop
    over the groups: the largest finite value of each group, the last index on a tie, -1 for an empty group;
    groups outside 0..n-1 and NaN / inf values skipped."""
    from mbs.studies.assess import _group_argmax

    rng = np.random.default_rng(3)
    n = 7
    group = rng.integers(-2, n + 2, 5000)
    values = rng.integers(0, 40, 5000).astype(float)  # many ties
    values[rng.random(5000) < 0.05] = np.nan
    values[rng.random(5000) < 0.02] = np.inf
    group[group == 4] = 5  # group 4 empty
    got = _group_argmax(group, values, n)
    for g in range(n):
        idx = [i for i in range(values.size) if group[i] == g and np.isfinite(values[i])]
        if not idx:
            assert got[g] == -1
            continue
        vmax = max(values[i] for i in idx)
        assert got[g] == max(i for i in idx if values[i] == vmax), g
