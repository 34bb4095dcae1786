"""`railcorr track` sub-commands: receptances of the cyclic track model.

``railcorr track receptance [CONFIG.toml] --x 0.0 --x 0.3 [--load symmetric|single]
--fmin-Hz 20 --fmax-Hz 3000 --points 400 [--json] [--csv FILE] [--plot FILE.png]``

With ``--json``, stdout holds exactly one JSON object
``{"f_Hz": [...], "receptance": {"<x>": {"re": [...], "im": [...]}, ...}, ...}`` where ``<x>``
is each position as typed, and the values are the point receptance (m/N, e^{iωt}, w down +) of
the loaded rail at x; extra keys: ``receptance_unit``, ``load``, ``track`` (characteristic
frequencies) and ``provenance``.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from railcorr._io import provenance, write_atomic
from railcorr.errors import ConfigError


def register(sub: Any) -> None:
    """Add ``track`` and its ``receptance`` sub-command to the CLI's subparsers."""
    track = sub.add_parser("track", help="cyclic track model (paper §2.1)")
    tsub = track.add_subparsers(dest="track_command", metavar="TRACK_COMMAND", required=True)
    rec = tsub.add_parser(
        "receptance",
        help="point receptances of the loaded rail at positions x",
        description="Point receptance w(x)/F(x) of the loaded rail (m/N, complex).",
    )
    rec.add_argument("config", nargs="?", help="TOML file with a [track] table (Table 1 if absent)")
    rec.add_argument(
        "--x",
        dest="x",
        action="append",
        metavar="X_M",
        help="position along the track in m, in [0, L); repeat for several (default 0 and "
        "spacing/2: mid-span and above a sleeper)",
    )
    rec.add_argument(
        "--load",
        choices=("symmetric", "single"),
        default="symmetric",
        help="equal in-phase forces on both rails (default) or one rail loaded",
    )
    rec.add_argument("--fmin-Hz", dest="fmin_Hz", type=float, default=20.0)
    rec.add_argument("--fmax-Hz", dest="fmax_Hz", type=float, default=3000.0)
    rec.add_argument(
        "--points", type=int, default=400, help="log-spaced frequencies from fmin to fmax"
    )
    rec.add_argument("--json", action="store_true", help="one JSON object on stdout")
    rec.add_argument("--csv", metavar="FILE", help="write f_Hz and re/im per x (m/N)")
    rec.add_argument(
        "--plot", metavar="FILE.png", help="magnitude and phase on log axes (PNG + SVG beside)"
    )
    rec.set_defaults(func=_receptance)


def _positions(raw: list[str] | None, spacing_m: float) -> tuple[list[str], list[float]]:
    if not raw:
        raw = ["0.0", repr(0.5 * spacing_m)]
    values = []
    for text in raw:
        try:
            values.append(float(text))
        except ValueError:
            raise ConfigError("--x", f"expected a position in m, got {text!r}") from None
    if len(set(raw)) != len(raw):
        raise ConfigError("--x", f"positions must be distinct, got {raw!r}")
    return raw, values


def _frequencies(args: argparse.Namespace) -> np.ndarray:
    fmin = args.fmin_Hz
    fmax = args.fmax_Hz
    if not (math.isfinite(fmin) and fmin > 0.0):
        raise ConfigError("--fmin-Hz", f"must be finite and > 0, got {fmin!r}")
    if not (math.isfinite(fmax) and fmax > fmin):
        raise ConfigError("--fmax-Hz", f"must be finite and > --fmin-Hz ({fmin:g}), got {fmax!r}")
    if args.points < 2:
        raise ConfigError("--points", f"must be >= 2, got {args.points!r}")
    return np.geomspace(fmin, fmax, args.points)


def _receptance(args: argparse.Namespace) -> int:
    from railcorr.track import CyclicTrack, TrackParameters
    from railcorr.track.results import Receptance

    params = TrackParameters.from_toml(args.config) if args.config else TrackParameters()
    labels, xs = _positions(args.x, params.sleeper_spacing_m)
    for lab, x in zip(labels, xs, strict=True):
        if not (0.0 <= x < params.length_m):  # False for NaN too
            raise ConfigError("--x", f"must be in [0, {params.length_m:g}) m, got {lab!r}")
    f = _frequencies(args)
    track = CyclicTrack(params)
    H = track.point_receptance(f, xs, load=args.load)
    summary = track.summary()

    if args.csv:
        cols = ["f_Hz"]
        for lab in labels:
            cols += [f"re_m_per_N@x={lab}", f"im_m_per_N@x={lab}"]
        rows = [",".join(cols)]
        for i, fi in enumerate(f):
            vals = [f"{fi:.9g}"]
            for c in range(len(xs)):
                vals += [f"{H[i, c].real:.9e}", f"{H[i, c].imag:.9e}"]
            rows.append(",".join(vals))
        write_atomic(args.csv, "\n".join(rows) + "\n")
    result = Receptance(f, tuple(labels), np.asarray(xs), H, args.load, summary)
    if args.plot:
        from railcorr.plotting import save_figure

        save_figure(result.figure(), args.plot, dpi=120)

    if args.json:
        out = result.to_dict()
        del out["x_m"]
        out["provenance"] = provenance(
            {"config": args.config, "track": params.to_dict(), "x_m": xs, "load": args.load}
        )
        print(json.dumps(out, allow_nan=False))
        return 0

    print(
        f"cyclic track: L = {summary['length_m']:g} m, {summary['n_rail_modes_per_rail']} rail "
        f"modes per rail, pinned-pinned {summary['pinned_pinned_Hz']:.0f} Hz, sleeper "
        f"{summary['sleeper_symmetric_Hz']:.0f} Hz (in phase) / "
        f"{summary['sleeper_antisymmetric_Hz']:.0f} Hz (anti-phase); load {args.load}"
    )
    for c, lab in enumerate(labels):
        mag = np.abs(H[:, c])
        i = int(np.argmax(mag))
        print(
            f"x = {lab} m: |H({f[0]:g} Hz)| = {mag[0]:.4g} m/N, max |H| = {mag[i]:.4g} m/N "
            f"at {f[i]:.1f} Hz, |H({f[-1]:g} Hz)| = {mag[-1]:.4g} m/N"
        )
    return 0
