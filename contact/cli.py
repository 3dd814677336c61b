"""``railcosim contact-table``: contact geometry functions and equivalent conicity of a wheelset on a rail pair.

The defaults are the Manchester contact benchmark setup: S1002 on UIC60 canted 1:40, gauge 1435 mm, flange-back
spacing 1360 mm, r0 = 0.46 m, lateral displacement 0 to 10 mm in 0.5 mm steps, 10 kN vertical load per wheel.
All options in SI units (m, rad, N). The gauge is measured as EN 13848-1 and the benchmark do: 14 mm below the top
of the laid (inclined) rails, horizontally in the track plane. Writes ``contact_table.csv``, ``conicity.csv`` and
``contact_table.png`` into ``--out``.

contact_table.csv, one row per lateral displacement (side = left / right):

* rigid contact (both wheels just touching): ``y_m, yaw_rad, z_m`` (wheelset centre over the rail heads' mean),
  ``roll_rad``; per side ``u_wheel_<side>_m`` (from the tape circle, field side positive), ``u_rail_<side>_m`` (from
  the crown, field side positive), ``angle_axle_<side>_rad`` (contact angle relative to the axle, i.e. in the
  wheelset frame), ``angle_track_<side>_rad`` (relative to the track plane), ``radius_<side>_m``, ``flange_<side>``,
  ``two_point_<side>``; ``delta_r_m``;
* elastic contact of the conformal model under ``--wheel-load`` on each wheel (contact.elastic_table
  .elastic_patches): ``elastic_z_m, elastic_roll_rad``; per side ``Q_<side>_N`` (vertical load reached),
  ``patches_<side>`` (number of patches), and per patch slot i = 0 .. NPATCH-1 (by decreasing normal load; empty
  slots nan) ``patch<i>_u_wheel_<side>_m``, ``patch<i>_u_rail_<side>_m``, ``patch<i>_angle_axle_<side>_rad``,
  ``patch<i>_angle_track_<side>_rad``, ``patch<i>_N_<side>_N`` (normal load), ``patch<i>_Q_<side>_N`` (vertical load).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from railcore.safe_files import check_output_tree, save_figure, write_new_text


def register(subparsers) -> None:
    p = subparsers.add_parser("contact-table", help="contact geometry functions and equivalent conicity (CSV + PNG)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--wheel", default="S1002", help="wheel profile: 'S1002' or a .prw/.csv file in mm (default S1002)")
    p.add_argument("--rail", default="UIC60", help="rail profile: 'UIC60' (benchmark file, canted 1:40) or a file")
    p.add_argument("--rail-file-cant", type=float, default=None,
                   help="cant contained in the rail file (rad); default atan(1/40) for UIC60, 0 for files")
    p.add_argument("--gauge", type=float, default=1.435,
                   help="track gauge (m), EN 13848-1: 14 mm below the top of the laid rails, in the track plane "
                   "(1.435)")
    p.add_argument("--flange-back", type=float, default=1.360, help="flange-back spacing (m) (1.360)")
    p.add_argument("--inclination", default="1/40", help="rail inclination of the track, e.g. 1/40, 1/20, 0 (1/40)")
    p.add_argument("--r0", type=float, default=0.46, help="nominal rolling radius (m) (0.46)")
    p.add_argument("--y-max", type=float, default=0.010, help="largest lateral displacement (m) (0.010)")
    p.add_argument("--dy", type=float, default=0.0005, help="lateral displacement step (m) (0.0005)")
    p.add_argument("--yaw", type=float, default=0.0, help="wheelset yaw angle (rad) (0)")
    p.add_argument("--wheel-load", type=float, default=10e3,
                   help="vertical load per wheel for the elastic patches (N) (10000, the Manchester benchmark's)")
    p.add_argument("--amplitudes", default="0.001,0.002,0.003,0.004,0.005,0.006",
                   help="conicity amplitudes (m), comma separated")
    p.add_argument("--out", default="runs/contact-table", help="output directory (runs/contact-table)")
    p.set_defaults(func=_run)


def _check(args) -> None:
    from railcore.strict import ConfigError

    for name, lo, hi in (("gauge", 0.5, 3.0), ("flange_back", 0.5, 3.0), ("r0", 0.1, 1.5), ("y_max", 0.0, 0.05),
                         ("dy", 1e-6, 0.01)):
        v = getattr(args, name)
        if not (math.isfinite(v) and lo < v <= hi):
            raise ConfigError(f"--{name.replace('_', '-')} = {v!r} must be in ({lo}, {hi}] (SI units: m).")
    if not abs(args.yaw) < 0.1:
        raise ConfigError(f"--yaw = {args.yaw!r} rad must satisfy |yaw| < 0.1 rad.")
    if not (math.isfinite(args.wheel_load) and 0 < args.wheel_load <= 1e6):
        raise ConfigError(f"--wheel-load = {args.wheel_load!r} must be in (0, 1e6] N.")
    check_output_tree(args.out)  # --out naming a file (or a folder with links) refused before the computation


def _run(args) -> int:
    import numpy as np

    from railcore.strict import ConfigError

    from . import _kernels as K
    from .conformal import ConformalParams
    from .elastic_table import elastic_patches
    from .geometry_table import contact_table, equivalent_conicity, straight_track
    from .wheelset import ContactConfig, WheelsetContactModel

    _check(args)
    try:
        amps = [float(a) for a in args.amplitudes.split(",") if a.strip()]
    except ValueError:
        raise ConfigError(f"--amplitudes = {args.amplitudes!r}: give comma-separated numbers in m.") from None
    cfg = ContactConfig(wheel_profile=args.wheel, rail_profile=args.rail, rail_file_cant=args.rail_file_cant,
                        flange_back_spacing=args.flange_back, nominal_radius=args.r0, normal_model="conformal",
                        conformal=ConformalParams(window_gap=2e-3))   # see elastic_table._conformal_model
    model = WheelsetContactModel.from_config(cfg)
    geo = straight_track(model, args.gauge, args.inclination)
    n = int(round(args.y_max / args.dy))
    ys = np.arange(n + 1) * args.dy
    rows = contact_table(model, geo, ys, psi=args.yaw)
    elastic = elastic_patches(model, geo, rows, wheel_load=args.wheel_load)
    # conicity needs Delta r on a symmetric grid
    ymax_c = max(max(amps), args.dy)
    if max(amps) > 0.012:
        raise ConfigError("--amplitudes must not exceed 0.012 m.")
    yc = np.linspace(-ymax_c, ymax_c, 2 * int(math.ceil(ymax_c / 2.5e-4)) + 1)
    dr = np.array([r.delta_r for r in contact_table(model, geo, yc, psi=args.yaw)])
    gam = equivalent_conicity(yc, dr, amps)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    hdr = ["y_m", "yaw_rad", "z_m", "roll_rad"]
    for side in ("left", "right"):
        hdr += [f"u_wheel_{side}_m", f"u_rail_{side}_m", f"angle_axle_{side}_rad", f"angle_track_{side}_rad",
                f"radius_{side}_m", f"flange_{side}", f"two_point_{side}"]
    hdr += ["delta_r_m", "elastic_z_m", "elastic_roll_rad"]
    for side in ("left", "right"):
        hdr += [f"Q_{side}_N", f"patches_{side}"]
        for i in range(K.NPATCH):
            hdr += [f"patch{i}_{q}_{side}_{u}" for q, u in (("u_wheel", "m"), ("u_rail", "m"), ("angle_axle", "rad"),
                                                             ("angle_track", "rad"), ("N", "N"), ("Q", "N"))]
    lines = [",".join(hdr)]
    nan = float("nan")
    for r, e in zip(rows, elastic):
        vals = [r.y, r.psi, r.z, r.phi]
        for k in range(2):
            vals += [r.u_wheel[k], r.u_rail[k], r.angle[k], r.angle_track[k], r.radius[k], int(r.flange[k]),
                     int(r.two_point[k])]
        vals += [r.delta_r, e.z, e.phi]
        for k in range(2):
            vals += [e.Q[k], len(e.patches[k])]
            for i in range(K.NPATCH):
                if i < len(e.patches[k]):
                    pt = e.patches[k][i]
                    vals += [pt.u_wheel, pt.u_rail, pt.angle, pt.angle_track, pt.N, pt.Q]
                else:
                    vals += [nan] * 6
        lines.append(",".join(f"{v:.9g}" for v in vals))
    write_new_text(out / "contact_table.csv", "\n".join(lines) + "\n")
    write_new_text(out / "conicity.csv",
                   "# EN 15302 linearization: first-harmonic slope of Delta r / 2 over y = A sin(theta)\n"
                   "amplitude_m,equivalent_conicity\n" + "".join(f"{a:.6g},{g:.6g}\n" for a, g in zip(amps, gam)))
    _plot(rows, elastic, yc, dr, amps, gam, out / "contact_table.png", args)
    print(f"contact-table: {len(rows)} poses -> {out / 'contact_table.csv'}, {out / 'contact_table.png'}")
    for a, g in zip(amps, gam):
        print(f"  equivalent conicity at {a * 1e3:.1f} mm: {g:.4f}")
    return 0


def _plot(rows, elastic, yc, dr, amps, gam, path, args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    y = np.array([r.y for r in rows]) * 1e3
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    ax[0, 0].plot(y, [r.delta_r * 1e3 for r in rows], "o-")
    ax[0, 0].set(xlabel="lateral displacement y (mm)", ylabel="rolling radius difference (mm)", title="Delta r")
    for k, lab in ((0, "left"), (1, "right")):
        ax[0, 1].plot(y, [r.u_wheel[k] * 1e3 for r in rows], "o-", label=f"wheel {lab}")
        ax[0, 1].plot(y, [r.u_rail[k] * 1e3 for r in rows], "s--", label=f"rail {lab}")
        ax[1, 0].plot(y, [math.degrees(r.angle[k]) for r in rows], "o-", label=lab)
        pu = [(e.y * 1e3, p.u_wheel * 1e3, math.degrees(p.angle)) for e in elastic for p in e.patches[k]]
        if pu:
            pu = np.array(pu)
            ax[0, 1].plot(pu[:, 0], pu[:, 1], "x", label=f"wheel {lab}, elastic patch centres")
            ax[1, 0].plot(pu[:, 0], pu[:, 2], "x", label=f"{lab}, elastic patches")
    ax[0, 1].set(xlabel="y (mm)", ylabel="lateral profile coordinate (mm, field side +)",
                 title=f"contact points (rigid; x: elastic at {args.wheel_load / 1e3:g} kN)")
    ax[0, 1].legend(fontsize=7)
    ax[1, 0].set(xlabel="y (mm)", ylabel="contact angle to the axle (deg)", title="contact angles")
    ax[1, 0].legend()
    ax[1, 1].plot(np.array(amps) * 1e3, gam, "o-")
    ax[1, 1].set(xlabel="amplitude (mm)", ylabel="equivalent conicity (-)", title="EN 15302 linearization")
    fig.suptitle(f"{args.wheel} on {args.rail}, gauge {args.gauge * 1e3:.0f} mm, flange-back "
                 f"{args.flange_back * 1e3:.0f} mm, inclination {args.inclination}, r0 {args.r0} m, yaw {args.yaw} rad")
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
