"""Matplotlib figures in the style of the paper's Figs. 4-7 (imported lazily; Agg backend)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["plot_comparison", "plot_tracking"]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_tracking(result, path: str | Path, title: str | None = None) -> Path:
    """Per-leg length tracking (top, cf. Fig. 4) and per-leg error in [mm] (bottom, cf. Figs.
    5-7), plus actuator forces in [kN]; written to ``path``."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True, constrained_layout=True)
    t = result.t
    colors = plt.cm.tab10(np.arange(6))
    # Errors in mm, or in um when they are far below a millimetre (INDI on an ideal plant).
    small = result.steps > 0 and np.abs(result.error).max() < 1e-5
    escale, eunit = (1e6, "um") if small else (1e3, "mm")
    for i in range(6):
        axes[0].plot(t, result.L[:, i], color=colors[i], lw=1.2, label=f"leg {i}")
        axes[0].plot(t, result.L_ref[:, i], color=colors[i], lw=0.8, ls="--")
        axes[1].plot(t, escale * result.error[:, i], color=colors[i], lw=0.9)
        axes[2].plot(t, 1e-3 * result.F[:, i], color=colors[i], lw=0.9)
    axes[0].set_ylabel("leg length L [m]\n(solid: actual, dashed: reference)")
    axes[0].legend(ncol=6, fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    axes[1].set_ylabel(f"tracking error L_ref - L [{eunit}]")
    if result.steps and np.abs(result.error).max() > 0.5e-3:  # show the paper's 2 mm bound when in range
        axes[1].axhline(2.0, color="k", lw=0.6, ls=":")
        axes[1].axhline(-2.0, color="k", lw=0.6, ls=":")
    axes[2].set_ylabel("actuator force F [kN]")
    axes[2].set_xlabel("time t [s]")
    s = result.summary()
    head = title or f"{result.scenario}: {result.meta.get('controller', '')}"
    fig.suptitle(f"{head}\nmax |error| {1e3 * s['max_abs_leg_error_m']:.3g} mm, rms {1e3 * s['rms_leg_error_m']:.3g} mm"
                 + ("  (DIVERGED)" if result.diverged else ""), fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_comparison(results: Sequence, path: str | Path) -> Path:
    """Max |leg error| over the run, one curve per scenario, log scale [mm]."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    for r in results:
        if r.steps:
            ax.semilogy(r.t, 1e3 * np.maximum(np.abs(r.error).max(axis=1), 1e-9), lw=1.0, label=r.scenario)
    ax.axhline(2.0, color="k", lw=0.8, ls=":", label="paper bound 2 mm")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("max over legs |L_ref - L| [mm]")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3, which="both")
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
