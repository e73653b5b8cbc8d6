"""Figure of an online DMP bending around a sphere (run: python benchmarks/plot_obstacle_avoidance.py).

Writes docs/figures/obstacle_avoidance.png: a straight 0.58 m, 5 s reach (minimum jerk, fitted
with 30 basis functions) stepped online at 1 kHz, without coupling (through the sphere) and
with :func:`dmpmanifold.dmp.coupling.sphere_avoidance` (Park et al. 2008 dynamic potential,
barrier at radius + clearance). Left: 3-D view; right: the side view in the plane of the
detour, with the sphere and the clearance shell drawn; below, the clearance along the path.
Built with an Agg canvas, no pyplot.

``--table`` draws nothing and prints docs/online_dmp.md's clearance table instead: the sphere's
centre on the path, 15 mm above it and 30 mm below it, the closest distance to its surface
with and without coupling (the README's "21-26 mm measured", "34-60 mm into the sphere").
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

import mpl_toolkits.mplot3d  # noqa: F401  (registers the "3d" projection)

from dmpmanifold.dmp import DMP, minimum_jerk_arc
from dmpmanifold.dmp.coupling import sphere_avoidance, sphere_clearance
from dmpmanifold.dmp.online import OnlineDMP

TAU, DT, T_END = 5.0, 0.001, 15.0
RADIUS, CLEARANCE, OFFSET = 0.06, 0.02, 0.015  # [m]; the centre sits OFFSET above the path
TABLE_OFFSETS_M = (0.0, 0.015, -0.03)  # the sphere centres of docs/online_dmp.md's clearance table


def straight_reach() -> DMP:
    """The figure's motion: a straight 0.58 m, 5 s minimum-jerk reach fitted with 30 basis functions."""
    t, y = minimum_jerk_arc(duration=TAU, dt=DT, arc_height=0.0)
    return DMP(3, 30).fit(t, y)


def clearance_table(dmp: DMP, offsets_m=TABLE_OFFSETS_M) -> list[dict[str, float]]:
    """Closest distance to the sphere's surface [m] without and with coupling, per centre offset.

    The centre sits ``offset`` above the free path's sample at 1.5 s, as in the figure.
    """
    free = OnlineDMP(dmp).run(DT, until=T_END)
    rows = []
    for offset in offsets_m:
        centre = free.position[1500] + np.array([0.0, 0.0, offset])
        coupled = OnlineDMP(dmp, couplings=[sphere_avoidance(centre, RADIUS, CLEARANCE)]).run(DT, until=T_END)
        rows.append({"offset_m": float(offset),
                     "free_min_m": float(sphere_clearance(free.position, centre, RADIUS).min()),
                     "coupled_min_m": float(sphere_clearance(coupled.position, centre, RADIUS).min()),
                     "end_error_m": float(np.linalg.norm(coupled.position[-1] - dmp.goal_))})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs/figures/obstacle_avoidance.png")
    parser.add_argument("--table", action="store_true",
                        help="print the clearance table of docs/online_dmp.md (three sphere centres) and draw nothing")
    args = parser.parse_args()

    dmp = straight_reach()
    if args.table:
        print(f"sphere radius {RADIUS * 1e3:.0f} mm, clearance asked {CLEARANCE * 1e3:.0f} mm, 1 kHz to {T_END:g} s")
        print("sphere centre | closest distance to the surface: with coupling | without | |x(15 s) - g|")
        for row in clearance_table(dmp):
            where = "on the path" if row["offset_m"] == 0 else (
                f"{abs(row['offset_m']) * 1e3:.0f} mm {'above' if row['offset_m'] > 0 else 'below'} the path")
            print(f"{where} | {row['coupled_min_m'] * 1e3:.1f} mm | {row['free_min_m'] * 1e3:+.1f} mm | {row['end_error_m']:.1e} m")
        return
    free = OnlineDMP(dmp).run(DT, until=T_END)
    centre = free.position[1500] + np.array([0.0, 0.0, OFFSET])
    coupled = OnlineDMP(dmp, couplings=[sphere_avoidance(centre, RADIUS, CLEARANCE)]).run(DT, until=T_END)
    cl_free = sphere_clearance(free.position, centre, RADIUS)
    cl = sphere_clearance(coupled.position, centre, RADIUS)
    k_min = int(np.argmin(cl))
    end_err = float(np.linalg.norm(coupled.position[-1] - dmp.goal_))
    print(f"min clearance without coupling {cl_free.min() * 1e3:+.1f} mm, with {cl.min() * 1e3:+.1f} mm "
          f"(asked {CLEARANCE * 1e3:.0f} mm) at t = {coupled.t[k_min]:.3f} s; |x(15 s) - g| = {end_err:.2e} m; "
          f"peak |acc| {np.abs(free.acceleration).max():.3f} -> {np.abs(coupled.acceleration).max():.3f} m/s^2")

    # side view: the plane through the straight path and the detour's farthest point
    u = (dmp.goal_ - dmp.start_) / np.linalg.norm(dmp.goal_ - dmp.start_)  # along the reach
    dev = coupled.position - dmp.start_
    dev -= np.outer(dev @ u, u)
    w = dev[np.argmax(np.linalg.norm(dev, axis=1))]
    w /= np.linalg.norm(w)  # across, towards the detour

    def plane(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = np.atleast_2d(p) - dmp.start_
        return q @ u, q @ w

    fig = Figure(figsize=(11.0, 7.5), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, height_ratios=[2.2, 1.0])
    ax3 = fig.add_subplot(grid[0, 0], projection="3d")
    uu, vv = np.mgrid[0 : 2 * np.pi : 40j, 0 : np.pi : 20j]
    for r, alpha, colour in ((RADIUS, 0.35, "tab:gray"), (RADIUS + CLEARANCE, 0.08, "tab:orange")):
        ax3.plot_surface(centre[0] + r * np.cos(uu) * np.sin(vv), centre[1] + r * np.sin(uu) * np.sin(vv),
                         centre[2] + r * np.cos(vv), color=colour, alpha=alpha, linewidth=0)
    ax3.plot(*free.position.T, "--", color="tab:blue", label="without coupling")
    ax3.plot(*coupled.position.T, color="tab:red", label="with sphere_avoidance")
    ax3.scatter(*dmp.start_, color="k", marker="o", label="start")
    ax3.scatter(*dmp.goal_, color="k", marker="*", s=80, label="goal")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_box_aspect(np.ptp(np.vstack([free.position, centre + RADIUS, centre - RADIUS]), axis=0))
    ax3.legend(fontsize=8, loc="upper left")
    ax3.set_title("3-D view", fontsize=10)

    ax = fig.add_subplot(grid[0, 1])
    cu, cw = plane(centre)
    ax.add_patch(Circle((cu[0], cw[0]), RADIUS, color="tab:gray", alpha=0.5, label=f"sphere r = {RADIUS * 1e3:.0f} mm"))
    ax.add_patch(Circle((cu[0], cw[0]), RADIUS + CLEARANCE, fill=False, linestyle=":", color="tab:orange",
                        label=f"clearance {CLEARANCE * 1e3:.0f} mm"))
    ax.plot(*plane(free.position), "--", color="tab:blue", label="without coupling")
    ax.plot(*plane(coupled.position), color="tab:red", label="with coupling")
    pu, pw = plane(coupled.position[k_min])
    ax.annotate(f"closest: {cl[k_min] * 1e3:.1f} mm\nfrom the surface", (pu[0], pw[0]), xytext=(20, 25),
                textcoords="offset points", fontsize=8, arrowprops={"arrowstyle": "->"})
    ax.set_aspect("equal")
    ax.set_xlabel("along the reach [m]")
    ax.set_ylabel("across, towards the detour [m]")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("side view, in the plane of the detour", fontsize=10)

    ax2 = fig.add_subplot(grid[1, :])
    ax2.plot(free.t, cl_free * 1e3, "--", color="tab:blue", label="without coupling")
    ax2.plot(coupled.t, cl * 1e3, color="tab:red", label="with coupling")
    ax2.axhline(CLEARANCE * 1e3, color="tab:orange", linestyle=":", label="asked clearance")
    ax2.axhline(0.0, color="0.3", linewidth=0.8)
    ax2.set_xlim(0, 2 * TAU)
    ax2.set_ylim(-80, 150)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("distance to the surface [mm]")
    ax2.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Online DMP (1 kHz) around a sphere: min clearance {cl.min() * 1e3:.1f} mm "
                 f"(asked {CLEARANCE * 1e3:.0f} mm), goal reached to {end_err:.0e} m at 3 tau", fontsize=11)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
