"""``growth_rate.h5``: the voicing runs behind a growth-rate analysis."""

from __future__ import annotations

from pathlib import Path

import h5py

from .files import atomic_path


def write_growth_h5(path: Path, outcomes: dict) -> None:
    """The runs behind a growth-rate analysis: swelling, damage fields and waveforms."""
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            for name, (mu, o) in outcomes.items():
                g = f.create_group(name)
                g["mu"] = mu
                g["viscous_dissipation"] = o.viscous_dissipation
                g["strain_energy_rate"] = o.strain_energy_rate
                if o.impact_stress is not None:
                    g["impact_stress"] = o.impact_stress
                g["flow_latter"] = o.flow_latter
                g["q_mid_latter"] = o.q_mid_latter
                g.attrs["psub_pa"] = o.psub_pa
                g.attrs["p_rms_pa"] = o.p_rms_pa
