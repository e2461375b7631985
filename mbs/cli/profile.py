"""``taxisim profile synth|psd|fit|iri``: synthesise track profiles, estimate and fit roughness PSDs, IRI."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from profiles.estimation import band_average, check_band, welch_psd
from profiles.fitting import FIT_MODELS, fit_psd
from profiles.preprocess import DEFAULT_HIGHPASS_M, detrend, highpass
from profiles.profile_io import ProfileLengthError, save_profile
from profiles.psd_models import get_preset
from profiles.synthesis import AMPLITUDE_KINDS, DEFAULT_BAND, DEFAULT_DX, DEFAULT_TAPER, synthesize

from . import command_help
from .common import UsageError, choice, load_aircraft_arg, positive
from .options import (
    add_aircraft,
    add_coherence,
    add_out,
    add_pavement,
    add_profile_reading,
    add_renamed,
    add_seed,
    read_profile_arg,
)
from .output import check_out_file, safe_file, safe_output, write_csv, write_json


def _tracks(text: str):
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"--tracks: expected comma-separated lateral offsets [m], got {text!r}") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise UsageError(f"--tracks: expected comma-separated lateral offsets [m], got {text!r}")
    return values


def _default_tracks(aircraft: str):
    return list(load_aircraft_arg(aircraft).wheel_y)


def _add_input_options(p):
    p.add_argument("file", help="profile file: taxisim CSV/NPZ, UMTRI ERD, or delimited text "
                                "(distance, then one elevation column per track)")
    add_profile_reading(p)
    p.add_argument("--highpass", type=float, metavar="WAVELENGTH",
                   help=f"zero-phase Butterworth high-pass cutoff wavelength [m] after the linear detrend "
                        f"(default {DEFAULT_HIGHPASS_M:g}: removes the vertical alignment; 0 for none)")
    add_renamed(p, "--welch-segment-m", "--segment", "the Welch segment length in metres", type=float, metavar="M",
                help="Welch segment length [m] (default: profile/8, longer if the band needs it)")
    p.add_argument("--confidence", type=float, default=0.95, help="confidence level of the chi-square band")


def register(sub):
    prof = sub.add_parser("profile", help=command_help("profile"),
                          description="Runway profiles: synthesis (synth), PSD estimation (psd), model fitting "
                                      "(fit), International Roughness Index per segment (iri).")
    psub = prof.add_subparsers(dest="profile_command", metavar="ACTION", parser_class=type(prof))
    psub.required = True

    s = psub.add_parser("synth", help="synthesise correlated wheel-track profiles",
                        description="Correlated tracks by the spectral representation (SPEC section 6, 11).")
    add_pavement(s)
    s.add_argument("--length", type=float, default=3000.0, help="profile length [m] (default 3000)")
    s.add_argument("--dx", type=float, default=DEFAULT_DX, help=f"station spacing [m] (default {DEFAULT_DX:g})")
    add_seed(s, 0, "random seed (default 0)")
    s.add_argument("--tracks", type=str, default=None, metavar="Y1,Y2,...",
                   help="lateral track offsets [m] (default: the aircraft's wheels y = 0, +b, -a)")
    add_aircraft(s, "; the default tracks are its wheels'")
    s.add_argument("--band", nargs=2, type=float, default=DEFAULT_BAND, metavar=("NMIN", "NMAX"),
                   help="spatial band [cycles/m] (default 0.01 10)")
    s.add_argument("--amplitudes", default="random-phase", help="random-phase (default) or gaussian")
    add_coherence(s)
    s.add_argument("--taper", type=float, default=DEFAULT_TAPER, help="cosine lead-in length [m] (default 50)")
    s.add_argument("--out", required=True, help="output file, .csv or .npz")
    s.add_argument("--force", action="store_true", help="replace an existing --out file taxisim did not write")
    s.set_defaults(func=run_synth)

    p = psub.add_parser("psd", help="Welch PSD of a measured or synthesised profile",
                        description="Spatial PSD (Welch, Hann, 50 % overlap) with chi-square bands; writes "
                                    "psd.csv, bands.csv and psd.png.")
    _add_input_options(p)
    add_out(p, None)
    p.set_defaults(func=run_psd)

    f = psub.add_parser("fit", help="fit a roughness model to a profile's PSD",
                        description="Least squares in log10 space on third-octave band means; writes fit.json "
                                    "and fit.png.")
    _add_input_options(f)
    f.add_argument("--model", required=True, help="asphalt, cement or iso")
    f.add_argument("--band", nargs=2, type=float, metavar=("NMIN", "NMAX"),
                   help="fit band [cycles/m] (default: lowest usable Welch bin to 0.8 x Nyquist, within 0.01-10)")
    f.add_argument("--fraction", type=int, default=3, help="bands per octave (default 3)")
    f.add_argument("--fit-alpha", choices=["auto", "yes", "no"], default="auto",
                   help="fit the corner frequency alpha (default auto: only when the band reaches it)")
    f.add_argument("--track", type=int, default=0, help="track (elevation column) to fit (default 0)")
    add_out(f, None)
    f.set_defaults(func=run_fit)
    _register_iri(psub)


#: the largest number of samples a command builds in memory (8 bytes each: 1.6 GB)
MAX_SAMPLES = 2e8


def _check_size(samples: float, flags: str) -> None:
    """Refuse a problem that would not fit in memory, with the figure and the limit."""
    if samples > MAX_SAMPLES:
        raise UsageError(f"{flags}: {samples:.3g} samples ({8 * samples / 1e9:.3g} GB) exceed the limit of "
                         f"{MAX_SAMPLES:.3g} ({8 * MAX_SAMPLES / 1e9:.3g} GB); shorten the profile or coarsen the spacing")


def _is_taxisim_profile(path: Path) -> bool:
    """A profile file taxisim wrote (its CSV header tag, or an NPZ with taxisim's metadata)."""
    from profiles.profile_io import FORMAT_TAG
    try:
        if path.suffix.lower() == ".npz":
            with np.load(path, allow_pickle=False) as z:
                return "format" in z.files and str(z["format"]) == FORMAT_TAG
        with open(path, encoding="utf-8", errors="replace") as fh:
            return fh.readline().strip() == f"# {FORMAT_TAG}"
    except (OSError, ValueError):
        return False


def run_synth(args) -> int:
    choice(args.amplitudes, AMPLITUDE_KINDS, "amplitudes")
    out = Path(args.out)
    if out.suffix.lower() not in (".csv", ".npz"):
        raise UsageError(f"--out {args.out}: expected a .csv or .npz file name")
    positive(args.length, "--length", "m")
    positive(args.dx, "--dx", "m")
    _check_size(args.length / args.dx * (3 if args.tracks is None else len(_tracks(args.tracks))), "--length/--dx")
    check_out_file(out, force=args.force, taxisim_file=_is_taxisim_profile)  # before the synthesis
    tracks = _tracks(args.tracks) if args.tracks is not None else _default_tracks(args.aircraft)
    prof = synthesize(get_preset(args.pavement), tracks, length=args.length, dx=args.dx,
                      band=tuple(args.band), seed=args.seed, amplitudes=args.amplitudes,
                      coherence=args.coherence, taper_length=args.taper)
    with safe_file(out, force=args.force, taxisim_file=_is_taxisim_profile) as tmp:
        save_profile(prof, tmp)
    rms = np.sqrt(np.mean(prof.tracks[:, prof.x >= args.taper] ** 2, axis=1))
    print(f"{out}: {prof.ntracks} tracks x {prof.x.size} stations, {args.pavement}, seed {args.seed}; "
          f"rms after the taper [mm]: {', '.join(f'{1e3 * r:.3f}' for r in rms)}; "
          f"target {1e3 * math.sqrt(prof.provenance['variance_target_m2']):.3f}")
    return 0


#: default high-pass cutoff of `profile psd` and `profile fit` [m]: the synthesis band's longest wavelength, so
#: that a measured profile's vertical alignment (grades, vertical curves) is not estimated as roughness
#: a fit band starts at least this many times the high-pass cutoff frequency (power gain > 99 % there)
HIGHPASS_BAND_FACTOR = 2.0


def _highpass_cutoff(args) -> float | None:
    """The high-pass cutoff wavelength [m] to apply: the default unless given, None for ``--highpass 0``."""
    if args.highpass is None:
        return DEFAULT_HIGHPASS_M
    if not math.isfinite(args.highpass) or args.highpass < 0:
        raise UsageError(f"--highpass must be a wavelength >= 0 [m] (0: no high-pass), got {args.highpass:g}")
    return args.highpass or None


def _load_and_prepare(args):
    """Read the profile (despiked on reading with ``--despike``) and preprocess it: linear detrend, high-pass
    (default DEFAULT_HIGHPASS_M).

    The steps applied are recorded in ``provenance["processing"]`` (:func:`profiles.plots.processing_label`).
    """
    if not math.isfinite(args.confidence) or not 0 < args.confidence < 1:
        raise UsageError(f"--confidence must be between 0 and 1, got {args.confidence:g}")
    if not Path(args.file).is_file():
        raise UsageError(f"{args.file}: no such file")
    cutoff = _highpass_cutoff(args)
    prof = detrend(read_profile_arg(args, args.file))
    if cutoff is not None:
        try:
            prof = highpass(prof, cutoff)
        except ProfileLengthError as exc:
            if args.highpass is not None:
                raise
            raise UsageError(f"{exc} (the default --highpass {DEFAULT_HIGHPASS_M:g}); give --highpass 0 for none "
                             f"or a shorter cutoff wavelength") from None
    return prof


def _psd_columns(psd):
    cols = {"n_cpm": psd.n}
    for j in range(psd.gd.shape[0]):
        cols[f"gd{j}_m3"] = psd.gd[j]
        cols[f"lower{j}_m3"] = psd.lower[j]
        cols[f"upper{j}_m3"] = psd.upper[j]
    cols["dof"] = psd.dof
    return cols


def run_psd(args) -> int:
    prof = _load_and_prepare(args)
    if args.welch_segment_m is not None and args.welch_segment_m > prof.length:
        raise UsageError(f"profile {args.file} is {prof.length:g} m long; --welch-segment-m {args.welch_segment_m:g} needs a "
                         f"profile at least {args.welch_segment_m:g} m long")
    psd = welch_psd(prof, args.welch_segment_m, args.confidence)
    bands = band_average(psd, 3)
    from profiles.plots import plot_psd, processing_label
    processing = processing_label(prof.provenance)
    with safe_output(args.out, "profile psd", args.force) as tmp:
        header = (f"Welch PSD of {args.file}, preprocessing: {processing}. Hann, 50% overlap, "
                  f"{psd.segment_length:g} m segments, {psd.n_segments} segments, {psd.confidence:.0%} chi-square "
                  f"band; Gd one-sided [m^3]")
        write_csv(tmp / "psd.csv", _psd_columns(psd), header)
        bcols = {"n_center_cpm": bands.n_center, "n_lower_cpm": bands.n_lower, "n_upper_cpm": bands.n_upper}
        for j in range(bands.gd.shape[0]):
            bcols[f"gd{j}_m3"] = bands.gd[j]
        bcols["bins"] = bands.count
        write_csv(tmp / "bands.csv", bcols, f"third-octave band means of psd.csv; preprocessing: {processing}")
        fig = plot_psd(psd, bands, provenance=prof.provenance)
        fig.savefig(tmp / "psd.png", dpi=120)
    print(f"{args.out}: psd.csv, bands.csv, psd.png ({psd.n.size} bins, {psd.segment_length:g} m segments, "
          f"rms {', '.join(f'{1e3 * s:.3g}' for s in np.std(prof.tracks, axis=1))} mm after preprocessing)")
    print(f"preprocessing: {processing}")
    return 0


def run_fit(args) -> int:
    choice(args.model, FIT_MODELS, "fit model")
    if args.fraction < 1:
        raise UsageError(f"--fraction must be a positive integer, got {args.fraction}")
    prof = _load_and_prepare(args)
    if not 0 <= args.track < prof.ntracks:
        raise UsageError(f"--track {args.track}: {args.file} has {prof.ntracks} track(s)")
    cutoff = _highpass_cutoff(args)
    n_pass = 0.0 if cutoff is None else HIGHPASS_BAND_FACTOR / cutoff  # lowest frequency the high-pass keeps
    if args.band is None:
        seg = args.welch_segment_m or prof.length / 8.0
        band = (max(DEFAULT_BAND[0], 3.0 / seg, n_pass), min(DEFAULT_BAND[1], 0.8 * 0.5 / prof.dx))
    else:
        band = tuple(args.band)
    seg = check_band(prof, band, args.welch_segment_m)
    if band[0] < n_pass * (1 - 1e-9):
        raise UsageError(f"--band {band[0]:g} {band[1]:g}: the high-pass at {cutoff:g} m attenuates Gd below "
                         f"{n_pass:g} cycles/m ({HIGHPASS_BAND_FACTOR:g}/cutoff); start the band there, or give a "
                         f"cutoff of at least {HIGHPASS_BAND_FACTOR / band[0]:g} m or --highpass 0")
    psd = welch_psd(prof, seg, args.confidence)
    fit_alpha = {"auto": None, "yes": True, "no": False}[args.fit_alpha]
    fit = fit_psd(psd, args.model, band=band, fraction=args.fraction, track=args.track, fit_alpha=fit_alpha)
    from profiles.plots import plot_fit, processing_label
    processing = processing_label(prof.provenance)
    with safe_output(args.out, "profile fit", args.force) as tmp:
        write_json(tmp / "fit.json", {**fit.as_dict(), "source": str(args.file), "segment_m": psd.segment_length,
                                      "n_segments": psd.n_segments, "processing": prof.provenance.get("processing", []),
                                      "preprocessing": processing, "r2_space": "log10 Gd over band means"})
        fig = plot_fit(psd, fit, fit.bands, provenance=prof.provenance)
        fig.savefig(tmp / "fit.png", dpi=120)
    params = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in fit.params.items())
    print(f"{args.out}: {fit.model} fit over {band[0]:g}-{band[1]:g} cycles/m: {params}; R^2 = {fit.r2:.4f} "
          f"(log10, {fit.n_center.size} bands); fixed: {', '.join(fit.fixed) or 'none'}")
    print(f"preprocessing: {processing}")
    return 0


# --- profile iri (issue 14) --------------------------------------------------------------------------------
def _register_iri(psub):
    from ..studies.assess import DEFAULT_SEGMENT_M

    i = psub.add_parser("iri", help="International Roughness Index per segment (ASTM E1926)",
                        description="IRI of complete segments from the first station (golden quarter car at "
                                    "80 km/h; the ASTM E1926 reference algorithm by default, docs/INDICES.md); "
                                    "writes iri.csv, iri.png and summary.json.")
    i.add_argument("file", help="profile file: taxisim CSV/NPZ, UMTRI ERD, or delimited text")
    add_profile_reading(i)
    add_renamed(i, "--segment-m", "--segment", "the IRI segment length in metres", type=float,
                default=DEFAULT_SEGMENT_M, metavar="M",
                help=f"segment length [m] (default {DEFAULT_SEGMENT_M:g}); complete segments from the first "
                     "station, the remainder as a shorter last segment with its own row (as assess's sections)")
    i.add_argument("--track", type=int, default=0, help="track (elevation column) to analyse (default 0)")
    add_iri_method(i)
    add_out(i, "taxisim-out/iri")
    i.set_defaults(func=run_iri)


def run_iri(args) -> int:
    from profiles.indices import SEGMENT_RULE, iri

    positive(args.segment_m, "--segment-m", "m")
    if not Path(args.file).is_file():
        raise UsageError(f"{args.file}: no such file")
    prof = read_profile_arg(args, args.file)
    if not 0 <= args.track < prof.ntracks:
        raise UsageError(f"--track {args.track}: {args.file} has {prof.ntracks} track(s)")
    res = iri(prof, segment_m=args.segment_m, track=args.track, method=args.iri_method)
    start, end, values = res.segments()  # the remainder, if any, last (SEGMENT_RULE, as assess)
    reading = {k: prof.provenance[k] for k in ("filled", "gaps", "resampled", "processing") if k in prof.provenance}
    summary = {"file": str(args.file), "track": args.track, "segment_m": args.segment_m, "reading": reading,
               "n_segments": int(res.iri_m_per_km.size), **res.as_dict(),
               "mean_segment_m_per_km": float(np.mean(res.iri_m_per_km)),
               "max_segment_m_per_km": float(np.max(values)),  # the remainder included, as in assess
               "max_segment_start_m": float(start[int(np.argmax(values))]),
               "remainder_rule": SEGMENT_RULE, "n_rows": int(values.size),
               "definition": res.definition(), "stations": grid_note(prof)}
    from ..plots.assess import plot_iri
    with safe_output(args.out, "profile iri", args.force) as tmp:
        write_csv(tmp / "iri.csv", {"start_m": start, "end_m": end, "length_m": end - start, "iri_m_per_km": values},
                  f"IRI of {args.file} track {args.track} [m/km]: complete {args.segment_m:g} m segments from the first "
                  f"station" + (f", then the remainder {res.remainder_m:g} m, a shorter segment of its own (last row)"
                                if res.remainder_m > 0 else "") + f"; overall {res.overall_m_per_km:.4g} m/km")
        write_json(tmp / "summary.json", summary)
        plot_iri(res, f"IRI ({res.method}) of {Path(args.file).name}, {args.segment_m:g} m segments").savefig(tmp / "iri.png", dpi=110)
    print(f"{args.out}: iri.csv, iri.png, summary.json; {res.iri_m_per_km.size} segments of {args.segment_m:g} m"
          + (f" + the remainder {res.remainder_m:g} m ({res.remainder_m_per_km:.3f} m/km, its own row)"
             if res.remainder_m > 0 else ", no remainder")
          + f", overall {res.overall_m_per_km:.3f} m/km, max {summary['max_segment_m_per_km']:.3f} m/km at "
          f"{summary['max_segment_start_m']:g} m")
    print(res.definition())
    print(grid_note(prof))
    return 0


def add_iri_method(p) -> None:
    """``--iri-method astm|exact`` (``profile iri`` and ``assess``)."""
    from profiles.indices import DEFAULT_IRI_METHOD, IRI_METHODS

    p.add_argument("--iri-method", choices=IRI_METHODS, default=DEFAULT_IRI_METHOD,
                   help="IRI algorithm: astm, the ASTM E1926 reference (rectified slope sampled at the stations, "
                        "moving average of nint(250 mm / spacing) samples; default), or exact, the exact integral "
                        "of the rectified slope between stations (docs/INDICES.md section 1)")


def grid_note(prof) -> str:
    """One line saying on which stations the indices are computed: the file's, or a uniform grid the reading
    made of irregular stations (the indices are then those of the resampled profile)."""
    prov = prof.provenance
    steps = []
    if "gaps" in prov:
        steps.append(f"{len(prov['gaps']['gaps'])} gap(s) bridged by straight lines")
    if "resampled" in prov:
        r = prov["resampled"]
        steps.append(f"irregular stations ({r.get('spacing_min_m', float('nan')):g}-{r.get('spacing_max_m', float('nan')):g} m"
                     f" apart) resampled to a uniform {prof.dx:g} m grid by {r.get('method', 'cubic spline')}")
    if not steps:
        return f"stations: the file's, {prof.x.size} at {prof.dx:g} m"
    return ("stations: " + "; ".join(steps) + " on reading; the indices are those of this resampled profile, not of "
            "the file's piecewise-linear stations (docs/INDICES.md)")
