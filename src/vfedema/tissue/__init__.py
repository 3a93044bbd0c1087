"""The tissue time scale (paper Sec. II B-C): the swelling ODE (eq. 12), p_sub
compensation, voicing runs for a swelling field, the tissue run and the growth-rate
analysis (eqs. 13-17)."""
