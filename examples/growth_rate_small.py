# # Does a small swelling grow? The growth-rate analysis on the coarse mesh
#
# Phonotrauma makes the cover swell (eq. 12, d mu/dt = K dbar - H (mu - 1)), swelling
# changes the damage, and the speaker raises p_sub to keep the SPL. Linearised about the
# unswollen fold, a small swelling b d grows or heals at the rate lambda(K) = K D - H.
#
# ## Model (paper Sec. II C, eqs. 13-17)
# * direction d: the a-priori swelling, cover only, proportional to the unswollen damage
#   field dbar_0 and scaled to raise the cover volume by 1%;
# * D = d . (ddbar/dmu d) + d . (ddbar/dp_sub) (dp_sub/dmu d): the damage's own response
#   to swelling plus that of the compensating p_sub, with
#   dp_sub/dmu d = -(dp_rms/dmu d) / (dp_rms/dp_sub) (the SPL held);
# * the critical K_c = H / D (lambda = 0), K_fast for lambda = 1/h, K_slow for
#   lambda = -0.1/h; H = ln 2 / 5 h (a 5-hour healing half-life).
#
# ## Discretisation
# Forward differences between three voicing runs: (mu = 1, p_0), (mu = 1, p_0 + 10 Pa),
# (mu = 1 + dmu*, p_0); a fourth run gives the other damage measure's swollen state.
#
# ## Parameters
# The ``coarse`` preset (2,088 tets) at p_0 = 400 Pa with nu = 0.4, shortened to 400
# steps (0.02 s, the onset of oscillation; the damage means are taken over its latter
# half), one voicing run at a time: a quick look, not the paper's numbers. Runs this
# short end in the transient, so each starts from rest (the paper's protocol): a warm
# start would carry one run's transient into the next.

from vfedema.tissue.growth import growth_rate_case

# ## Implementation
report = growth_rate_case(
    "coarse",
    overrides=["time.n_steps=400", "output.field_every=0", "solid.nu=0.4", "voicing.start=rest"],
    workers=1,
)
vd = report["measures"]["viscous_dissipation"]
print(f"D = {vd['D']:.4g} erg cm^-3 s^-1 per unit swelling")
print(f"K_c = {vd['K_c']:.3g}, K_fast = {vd['K_fast']:.3g}, K_slow = {vd['K_slow']:.3g} cm^3/erg")
print(f"compensation: dp_sub/dmu d = {vd['dpsub_dmu_d_pa']:.3g} Pa")

# ## Check
# With viscous dissipation as the damage measure a swelling raises the damage (D > 0),
# so there is a critical K, and since H > 0.1/h the three K are ordered and positive.
assert vd["D"] == vd["D"] and abs(vd["D"]) < float("inf"), vd["D"]  # finite
assert vd["K_fast"] > vd["K_c"] > vd["K_slow"] > 0, vd
