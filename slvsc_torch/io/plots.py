"""The Figure 2 state plot: the four state profiles of one learner, learning then frozen."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LABELS = (r"$\theta$ (rad)", r"$y$ (m)", r"$\dot\theta$ (rad/s)", r"$\dot y$ (m/s)")


def states_figure(
    trajectory, tau: float, learn_s: float, theta_band: float = 0.1, limits=None, title: str = ""
):
    """Figure 2: ``trajectory`` (T, 4) sampled every ``tau``; learning ends at ``learn_s``.

    ``limits`` (per state component, dashed red) marks the failure limits; the frozen part is drawn
    as it runs, also past a limit.
    """
    traj = np.asarray(trajectory, dtype=float)
    t = np.arange(traj.shape[0]) * tau
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(t, traj[:, i], lw=0.8, color="C0")
        ax.axvline(learn_s, color="k", ls=":", lw=0.8)
        ax.set_ylabel(LABELS[i])
        ax.grid(alpha=0.3)
    axes[0].axhspan(-theta_band, theta_band, color="C2", alpha=0.15, label=rf"$\pm${theta_band} rad")
    for i, limit in enumerate(limits or ()):
        if limit is not None and np.isfinite(limit):
            for sign in (-1, 1):
                axes[i].axhline(sign * limit, color="C3", ls="--", lw=0.8)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(title or "State profiles: learning (left of the dotted line), then frozen")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    return fig


def save_states_png(
    path, trajectory, tau: float, learn_s: float, theta_band: float = 0.1, limits=None
) -> None:
    fig = states_figure(trajectory, tau, learn_s, theta_band, limits)
    fig.savefig(path, dpi=120)
    plt.close(fig)
