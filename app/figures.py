"""The paper's figures 3–7 from a walk record, as PNG files (matplotlib, Agg backend).

Angles are the paper's stance-relative coordinates ``(q31, q41, q32, q42, q1)`` (leg 1 the
stance leg, so the curves jump at each relabeling, as in the paper); torques are those of
the true joints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rabbit_pin.exceptions import ResultFileError

FIGURES = {
    "fig3_femurs.png": "Fig. 3 - femur positions and velocities",
    "fig4_tibias.png": "Fig. 4 - tibia positions and velocities",
    "fig5_torso.png": "Fig. 5 - torso position and velocity",
    "fig6_hip_height.png": "Fig. 6 - hip height and its velocity",
    "fig7_torques.png": "Fig. 7 - joint torques",
}


def write_figures(result: Any, folder: str | Path) -> list[Path]:
    """Write figures 3–7 of the paper for ``result`` into ``folder``.

    Parameters
    ----------
    result
        A walk record with ``time``, ``paper_q``, ``paper_v`` and ``torque``.
    folder
        Output folder; created if missing.

    Returns
    -------
    list of Path
        The files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(folder)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultFileError(f"cannot create the plots folder {str(out)!r}: {exc}") from None
    t = np.asarray(result.time)
    pq, pv = np.asarray(result.paper_q), np.asarray(result.paper_v)
    tau = np.asarray(result.torque)
    written = []

    def pair(name: str, idx: tuple[int, ...], labels: tuple[str, ...], unit: str) -> None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        for i, lab in zip(idx, labels, strict=True):
            axes[0].plot(t, pq[:, i], label=lab)
            axes[1].plot(t, pv[:, i], label=f"d{lab}/dt")
        axes[0].set_ylabel(f"position [{unit}]")
        axes[1].set_ylabel(f"velocity [{unit}/s]")
        axes[1].set_xlabel("time [s]")
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
        fig.suptitle(FIGURES[name])
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    pair("fig3_femurs.png", (0, 2), ("q31", "q32"), "rad")
    pair("fig4_tibias.png", (1, 3), ("q41", "q42"), "rad")
    pair("fig5_torso.png", (4,), ("q1",), "rad")
    pair("fig6_hip_height.png", (6,), ("y",), "m")
    fig, ax = plt.subplots(figsize=(8, 4))
    for j, lab in enumerate(("hip leg 0", "knee leg 0", "hip leg 1", "knee leg 1")):
        ax.plot(t, tau[:, j], label=lab)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torque [N m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(FIGURES["fig7_torques.png"])
    fig.tight_layout()
    path = out / "fig7_torques.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written
