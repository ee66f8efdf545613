"""The Figure 2 state plot: the state profiles of one learner, learning then frozen."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def states_figure(trajectory, plant, learn_s: float, title: str = ""):
    """Figure 2: ``trajectory`` (T, 2n) sampled every ``plant.tau``; learning ends at ``learn_s``.

    One panel per state, named by the plant's ``state_names``; the plant's ``target_band`` is shaded
    and its ``failure_limits`` are dashed red. A frozen part that crosses a limit ends there.
    """
    traj = np.asarray(trajectory, dtype=float)
    t = np.arange(traj.shape[0]) * plant.tau
    names = plant.state_names
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2 * len(names)), sharex=True)
    for i, ax in enumerate(np.atleast_1d(axes)):
        ax.plot(t, traj[:, i], lw=0.8, color="C0")
        ax.axvline(learn_s, color="k", ls=":", lw=0.8)
        ax.set_ylabel(names[i])
        ax.grid(alpha=0.3)
        band = plant.target_band[i] if i < plant.n_coords else None
        if band is not None:
            ax.axhspan(-band, band, color="C2", alpha=0.15, label=rf"target band $\pm${band}")
            ax.legend(loc="upper right", fontsize=8)
        limit = plant.failure_limits[i]
        if limit is not None and np.isfinite(limit):
            for sign in (-1, 1):
                ax.axhline(sign * limit, color="C3", ls="--", lw=0.8)
    axes[0].set_title(title or "State profiles: learning (left of the dotted line), then frozen")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    return fig


def save_states_png(path, trajectory, plant, learn_s: float) -> None:
    fig = states_figure(trajectory, plant, learn_s)
    fig.savefig(path, dpi=120)
    plt.close(fig)
