"""What the figures share."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def finish(fig, axes, path, xlabel="tissue time (h)"):
    for ax in np.ravel(axes):
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
