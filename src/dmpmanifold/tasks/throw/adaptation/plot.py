"""A picture of a planned throw: the arm's path, the release, the flight and the target."""

from __future__ import annotations

from pathlib import Path

# no matplotlib.use() here: choosing a backend at import would change the user's own
# (savefig works with whichever is active; pyplot falls back to Agg without a display)
import matplotlib.pyplot as plt
import numpy as np

from ..constants import GRAVITY_MPS2, LANDING_HEIGHT_M


def plot_plan(plan, path: str | Path) -> Path:
    """Side view (radial distance vs height) and top view of ``plan``; saved as PNG."""
    pos = plan.trajectory.position  # (n_steps, 3)
    p0, v0 = plan.release_position_m, plan.release_velocity_mps
    t_fly = np.linspace(0.0, 1.0, 200)
    # the plotted flight is ballistic from the release; the prediction marker uses the plan's model
    tf = (v0[2] + np.sqrt(v0[2] ** 2 + 2 * GRAVITY_MPS2 * (p0[2] - LANDING_HEIGHT_M))) / GRAVITY_MPS2
    s = t_fly * tf
    fly = p0 + v0 * s[:, None]
    fly[:, 2] -= 0.5 * GRAVITY_MPS2 * s**2
    tgt_r, tgt_a = plan.target["r_m"], plan.target["alpha_rad"]
    tgt = np.array([tgt_r * np.cos(tgt_a), tgt_r * np.sin(tgt_a)])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    ax = axes[0]
    rad = lambda p: np.hypot(p[..., 0], p[..., 1])  # noqa: E731
    ax.plot(rad(pos), pos[:, 2], lw=2, label="ball holder path")
    ax.plot(rad(fly), fly[:, 2], "--", color="tab:red", label="ball flight")
    ax.plot(rad(p0), p0[2], "r*", ms=12, label="release")
    ax.plot(tgt_r, 0.0, "kx", ms=10, mew=2, label="target")
    ax.plot(plan.predicted_r_m, 0.0, "o", mfc="none", color="tab:green", ms=10, label=f"predicted landing ({plan.flight})")
    ax.axhline(0, color="k", lw=0.8)
    ax.set(xlabel="distance from the base axis [m]", ylabel="height [m]", title="side view")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(pos[:, 0], pos[:, 1], lw=2, label="ball holder path")
    ax.plot(fly[:, 0], fly[:, 1], "--", color="tab:red", label="ball flight")
    ax.plot(*tgt, "kx", ms=10, mew=2, label="target")
    ax.plot(*plan.predicted_landing_m[:2], "o", mfc="none", color="tab:green", ms=10, label="predicted landing")
    ax.plot(0, 0, "ks", label="robot base")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"top view: r {tgt_r:.3f} m, alpha {np.rad2deg(tgt_a):.2f} deg", aspect="equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
