"""Unit factors (CGS throughout: cm, g, s, dyn/cm^2, poise, erg). One place for each.

Names with a unit suffix (``_pa``, ``_hz``, ``_db``, ``_h``) hold that unit; multiply by
the factor here to get CGS, divide to get back.
"""

PA = 10.0  # dyn/cm^2 per Pa
