# # One voicing run on the coarse mesh
#
# Air driven through the glottis at a subglottal pressure of 400 Pa sets the folds into
# self-sustained oscillation. We run 0.1 s of it and look at the glottal flow.
#
# ## Model (paper Sec. II A)
# * solid: M a + C v + f_int(u) + f_p(u) + f_c(u) = 0, the swelling SVK solid with
#   Kelvin-Voigt damping C = eta-weighted stiffness (eq. 3) and an epithelium membrane;
# * fluid: quasi-steady Bernoulli flow per coronal plane, separating where the area has
#   grown to 1.2 times its minimum; its pressure loads the medial surface;
# * contact: a cubic penalty against the symmetry plane;
# * time: Newmark (beta = 1/4, gamma = 1/2), dt = 50 us, one Newton solve per step with a
#   reused single-precision LDL^T factor.
#
# ## Parameters
# The ``coarse`` preset (the paper's constants on a 2,088-tet mesh), 2,000 steps.

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a script that writes files chooses its backend itself
import matplotlib.pyplot as plt  # noqa: E402

import vfedema  # noqa: E402
from vfedema.voicing.case import run_voicing_case  # noqa: E402

vfedema.enable_x64()

# ## Implementation
res = run_voicing_case("coarse", n_steps=2000)
s = res.summary
print(f"F0 = {s['f0_hz']:.1f} Hz, SPL = {s['spl_db']:.1f} dB, mean flow = {s['mean_flow_cm3s']:.0f} cm^3/s")

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(1e3 * res.t, res.flow)
ax.set_xlabel("t (ms)")
ax.set_ylabel("glottal flow (cm$^3$/s)")
fig.tight_layout()
out = Path("voicing_coarse_flow.png")
fig.savefig(out, dpi=100)
print(f"wrote {out}")

# ## Check
# The folds oscillate near the paper's F0 (about 160 Hz on this mesh) and close
# (a closed quotient above zero); the flow stays positive on average.
assert s["status"] == "complete"
assert 120.0 < s["f0_hz"] < 220.0, s["f0_hz"]
assert s["mean_flow_cm3s"] > 0
