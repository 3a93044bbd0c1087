"""The voicing time scale (paper Sec. II A): flow, contact, Newmark stepping, the coupled
model of one step, the voicing run, phonotrauma (eqs. 7-8) and voice outputs (eqs. 9-10)."""
